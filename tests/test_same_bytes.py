"""Same seed, same bytes, whatever order numba compiles the kernels in.

numba compiles a function that a kernel calls without inlining it (a jitable helper, or one of
numba's own such as ``int_power`` for ``x ** 2``) once per argument types, and a helper that sets
no fastmath flags takes those of the first kernel that compiles it. A kernel with
``fastmath={"contract"}`` (the strapdown, the ideal IMU, the coarse alignment) that links such a
helper fuses its multiply-adds or not by the order its process compiled things in: outputs that
differ by 1e-16 between two fresh kernel caches. So the package's jitable helpers inline into
each caller (lowered with the caller's flags) and a contracted kernel links no separately
compiled arithmetic: only numba's runtime, allocation and min/max, which no flag changes.

Each order runs in its own process with its own empty kernel cache (NUMBA_CACHE_DIR in tmp)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: What a kernel with fastmath flags may link: nothing that computes in floating point.
FLAG_FREE = {"nrt", "ol_np_empty.<locals>.impl", "ol_max.<locals>.impl", "ol_min.<locals>.impl"}

_LINKED = """
def linked(dispatcher):
    return sorted({lib.name for cr in dispatcher.overloads.values() for lib in cr.library._linking_libraries})
"""

#: Compiles the swing reference (``_swing``: int_power, default flags) and the strapdown
#: (``integrate``: contracted, the norm of a quaternion) in the order of argv, then prints the hash of
#: the strapdown's outputs over 2000 random intervals and what ``integrate`` links.
_TWO_KERNELS = _LINKED + """
import hashlib, json, sys
import numpy as np
from rotsins_mj.nav.strapdown import NavState, Strapdown, integrate
from rotsins_mj.sim.profiles import Sinusoid, SwingProfile

def swing():
    SwingProfile((Sinusoid(0.1, 8.0, 0.0),), ramp=5.0)(np.linspace(0.0, 10.0, 50))

def strapdown():
    rng = np.random.default_rng(0)
    n, T = 2000, 0.005
    dth, dv = rng.normal(0.0, 1e-3, (n, 3)), rng.normal(0.0, 1e-2, (n, 3)) + [0.0, 0.0, 9.8 * T]
    o = Strapdown(NavState.start([1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.5, 2.0, 10.0]), T).step(
        dth, dv, np.full(n, 10.0), np.zeros(n))
    return hashlib.sha256(o.q.tobytes() + o.vel_enu.tobytes() + o.lla.tobytes()).hexdigest()

outputs = {}
for name in sys.argv[1:]:
    outputs[name] = globals()[name]()
print(json.dumps({"hash": outputs["strapdown"], "linked": {"integrate": linked(integrate)}}))
"""

#: The short scenario (swing-four-position, 100 s of self-alignment of which 60 s coarse, then
#: 14.4 s, seed 3, every scheme): argv[1] "record FILE" compiles as the pipeline calls the kernels and writes their
#: signatures to FILE; "replay FILE" first compiles FILE's signatures kernel by kernel in the
#: package's module order (alignment, evaluation, nav, ..., sim: nearly the reverse). Prints the
#: hash of every scheme's attitude, velocity and position, and what each kernel with fastmath
#: flags links.
_SCENARIO = _LINKED + """
import hashlib, importlib, json, pkgutil, re, sys
import numpy as np
from numba.core import types
from numba.core.registry import CPUDispatcher
import rotsins_mj
from rotsins_mj import scenario
from rotsins_mj.pipeline import error_models, stream

kernels = {}
for m in pkgutil.walk_packages(rotsins_mj.__path__, "rotsins_mj."):
    for k, v in vars(importlib.import_module(m.name)).items():
        if isinstance(v, CPUDispatcher) and v.py_func.__module__ == m.name:
            kernels[f"{m.name}.{k}"] = v
mode, path = sys.argv[1], sys.argv[2]
if mode == "replay":
    for name, sigs in json.load(open(path)).items():
        for sig in sigs:
            # a constant argument compiles as a literal type, printed Literal[int](k)
            sig = re.sub(r"Literal\\[int\\]\\((-?\\d+)\\)", r"IntegerLiteral(\\1)", sig)
            sig = re.sub(r"Literal\\[bool\\]\\((True|False)\\)", r"BooleanLiteral(\\1)", sig)
            kernels[name].compile(eval(sig, vars(types)))
sc = scenario.load("swing-four-position", hours=0.004).updated(
    {"alignment": {"duration_h": 100.0 / 3600.0, "coarse_s": 60.0}})
h = hashlib.sha256()
for step in stream(sc, error_models(sc, 3)):
    for name in sorted(step.nav):
        for field in ("q_nb", "vel_enu", "lla"):
            h.update(np.ascontiguousarray(getattr(step.nav[name], field)).tobytes())
if mode == "record":
    json.dump({n: [str(s) for s in d.signatures] for n, d in kernels.items() if d.signatures}, open(path, "w"))
print(json.dumps({"hash": h.hexdigest(),
                  "linked": {n: linked(d) for n, d in kernels.items() if d.targetoptions.get("fastmath")}}))
"""


def _start(code, args, cache):
    """``python -c code args`` from the worktree root with its own kernel cache ``cache``."""
    return subprocess.Popen([sys.executable, "-c", code, *map(str, args)], cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "NUMBA_CACHE_DIR": str(cache)})


def _result(proc):
    out, err = proc.communicate(timeout=900)
    assert proc.returncode == 0, err
    return json.loads(out.strip().splitlines()[-1])


def _flag_free(result):
    for name, libs in result["linked"].items():
        assert set(libs) <= FLAG_FREE, (name, libs)


def test_two_kernels_compiled_in_either_order_give_the_same_bytes(tmp_path):
    """The strapdown's outputs, bit for bit, whether the swing reference (a kernel with default
    flags that squares by int_power) or the strapdown (contracted) compiles first. Before the
    helpers inlined, the two hashes differed (int_power and qmul linked into ``integrate``)."""
    procs = [_start(_TWO_KERNELS, order, tmp_path / f"cache{i}")
             for i, order in enumerate([("swing", "strapdown"), ("strapdown", "swing")])]
    first, second = (_result(p) for p in procs)
    assert first["hash"] == second["hash"]
    _flag_free(first)
    _flag_free(second)


@pytest.mark.slow
def test_the_short_scenario_compiled_in_two_orders_gives_the_same_bytes(tmp_path):
    """Every kernel the short scenario runs (physics, sensors, the alignment, every scheme),
    compiled as the pipeline calls them and again in the package's module order, each in a fresh
    cache: the same bytes of every scheme's attitude, velocity and position, and no kernel with
    fastmath flags links separately compiled arithmetic. The compiling is most of its cost."""
    sigs = tmp_path / "signatures.json"
    recorded = _result(_start(_SCENARIO, ("record", sigs), tmp_path / "cache0"))
    replayed = _result(_start(_SCENARIO, ("replay", sigs), tmp_path / "cache1"))
    assert recorded["hash"] == replayed["hash"]
    assert len(recorded["linked"]) >= 3                    # the strapdown, the ideal IMU, the coarse alignment
    _flag_free(recorded)
    _flag_free(replayed)
