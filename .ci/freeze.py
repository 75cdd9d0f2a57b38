"""Write .ci/constraints.txt: the exact installed version of every distribution the package needs
with its test extra, their requirements followed down (markers evaluated here), sorted by name.

    python .ci/freeze.py        # after `pip install -e ".[test]"` on the machine whose numbers the docs give
"""

import sys
import tomllib
from importlib import metadata
from pathlib import Path

from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parent.parent


def _wanted(req, extras):
    """Whether requirement ``req`` applies here with the extras ``extras`` of its parent."""
    if req.marker is None:
        return True
    return any(req.marker.evaluate({**default_environment(), "extra": e}) for e in (extras or {""}))


def closure(roots):
    """{canonical name: version} of the installed distributions ``roots`` (Requirements) need."""
    found, todo = {}, [(r, set(r.extras)) for r in roots]
    while todo:
        req, extras = todo.pop()
        name = canonicalize_name(req.name)
        dist = metadata.distribution(req.name)
        seen = found.get(name)
        if seen is not None and extras <= seen[1]:
            continue
        found[name] = (dist.version, extras | (seen[1] if seen else set()))
        for line in dist.requires or ():
            sub = Requirement(line)
            if _wanted(sub, extras):
                todo.append((sub, set(sub.extras)))
    return {n: v for n, (v, _) in found.items()}


def main():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    roots = [Requirement(r) for r in project["dependencies"] + project["optional-dependencies"]["test"]]
    pins = closure(roots)
    lines = [f"# the versions the documented numbers were measured with (python {sys.version.split()[0]}),",
             "# written by `python .ci/freeze.py`; .ci/run installs with `-c .ci/constraints.txt`"]
    lines += [f"{n}=={v}" for n, v in sorted(pins.items())]
    (ROOT / ".ci" / "constraints.txt").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
