"""The rooms of the package import one way: a module imports only from its own room or from a
room of a lower layer, never upward and never from a sibling of its own layer (base modules
excepted: they are the leaves everything shares).

Every import is read from the source with ast (module level and inside functions alike,
absolute and relative), so an import that a function defers to run time counts as much as one
at the top. A room is a top-level module or subpackage of rotsins_mj; LAYERS names each one
once, lowest first.
"""

import ast
from pathlib import Path

import rotsins_mj

PACKAGE = Path(rotsins_mj.__file__).resolve().parent

#: The layers, lowest first; a room imports from lower layers only (and within itself). The
#: first layer's modules may import one another.
LAYERS = [
    {"__init__", "units", "earth", "rotations", "keys", "refusal", "chunks", "noise"},
    {"sim", "sensors"},
    {"nav"},
    {"alignment", "evaluation", "scenario"},
    {"calibration"},
    {"pipeline"},
    {"io"},
    {"jobs"},
    {"studies", "viewer"},
    {"cli"},
]
LAYER = {room: i for i, rooms in enumerate(LAYERS) for room in rooms}


def _module_name(path):
    """The dotted name of a source file of the package, and the package its relative imports
    start from."""
    parts = ("rotsins_mj",) + path.relative_to(PACKAGE).with_suffix("").parts
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), ".".join(parts[:-1])
    return ".".join(parts), ".".join(parts[:-1])


def _targets(tree, package):
    """The rotsins_mj modules (dotted) a parsed module imports, with the line of each."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from ((a.name, node.lineno) for a in node.names if a.name.split(".")[0] == "rotsins_mj")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module.split(".")[0] != "rotsins_mj":
                continue
            if module == "rotsins_mj":            # from rotsins_mj import units, __version__
                yield from ((f"rotsins_mj.{a.name}" if (PACKAGE / f"{a.name}.py").exists()
                             or (PACKAGE / a.name).is_dir() else "rotsins_mj", node.lineno) for a in node.names)
            else:
                yield module, node.lineno


def room(module):
    """The room of a dotted module name: its first part below rotsins_mj ("__init__" for the package)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def violations(source, module, package):
    """(line, importing room, imported room) of every import of ``source`` (the text of
    ``module``) that runs up the layers or across a layer."""
    mine, out = room(module), []
    for target, line in _targets(ast.parse(source), package):
        theirs = room(target)
        if theirs == mine or (LAYER[mine] == 0 and LAYER[theirs] == 0):
            continue
        if LAYER[theirs] >= LAYER[mine]:
            out.append((line, mine, theirs))
    return out


def _sources():
    return sorted(PACKAGE.rglob("*.py"))


def test_every_room_has_a_layer():
    """A new top-level module or subpackage must be placed in LAYERS before it can be checked."""
    rooms = {room(_module_name(p)[0]) for p in _sources()}
    assert rooms <= set(LAYER), sorted(rooms - set(LAYER))


def test_no_import_runs_up_the_layers():
    found = []
    for path in _sources():
        module, package = _module_name(path)
        found += [f"{path.relative_to(PACKAGE.parent)}:{line}: {mine} (layer {LAYER[mine]}) imports {theirs} "
                  f"(layer {LAYER[theirs]})" for line, mine, theirs in violations(path.read_text(), module, package)]
    assert not found, "\n".join(found)


def test_the_check_sees_an_upward_import_at_any_depth():
    """The checker itself: an import of the alignment from the navigation, inside a function and
    relative, is found; one of a lower layer is not; a sibling of the same layer is."""
    upward = "import numpy\n\ndef f():\n    from ..alignment.initialiser import Aligned\n    return Aligned\n"
    assert violations(upward, "rotsins_mj.nav.navigation", "rotsins_mj.nav") == [(4, "nav", "alignment")]
    assert violations("from ..rotations import quat_mul\n", "rotsins_mj.nav.x", "rotsins_mj.nav") == []
    assert violations("from rotsins_mj.sensors import noise\n", "rotsins_mj.sim.disturbances",
                      "rotsins_mj.sim") == [(1, "sim", "sensors")]
