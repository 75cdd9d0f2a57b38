"""A wheel built from a clean copy of the source tree installs into a fresh virtual environment
and runs the main job from a directory outside the tree: the MJCF model, the scenarios and the
summary schema ship inside the package. The venv sees the machine's site-packages for the
dependencies (mujoco, numba, ...), so nothing is downloaded but the build backend; the package
itself must come from the wheel, which the test checks."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _clean_copy(dest):
    """The tree's files as git knows them (tracked, and new ones it does not ignore)."""
    r = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                       capture_output=True)
    if r.returncode:
        pytest.skip("not a git checkout")
    for name in filter(None, r.stdout.decode().split("\0")):
        src = ROOT / name
        if src.exists() or src.is_symlink():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name, follow_symlinks=False)


@pytest.mark.slow          # a fresh venv's kernel compile and isolated build: about a minute
def test_a_wheel_installs_and_runs_outside_the_tree(tmp_path):
    src, dist, venv, elsewhere = (tmp_path / d for d in ("src", "dist", "venv", "elsewhere"))
    src.mkdir()
    elsewhere.mkdir()
    _clean_copy(src)
    run = lambda *a, **kw: subprocess.run([str(x) for x in a], capture_output=True, text=True, timeout=600, **kw)
    r = run(sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", dist, f"{src}/")
    assert r.returncode == 0, r.stderr
    wheel, = dist.glob("rotsins_mj-*.whl")
    # the venv without its own pip (ensurepip costs more than the rest but the compiling); this
    # interpreter's pip installs into it
    assert run(sys.executable, "-m", "venv", "--without-pip", "--system-site-packages", venv).returncode == 0
    r = run(sys.executable, "-m", "pip", "--python", venv / "bin" / "python", "install", "-q", "--no-deps",
            "--no-index", wheel)
    assert r.returncode == 0, r.stderr
    r = run(venv / "bin" / "python", "-c", "import rotsins_mj.sim.model as m; print(m.DEFAULT_MODEL)", cwd=elsewhere)
    model = Path(r.stdout.strip())
    assert model.is_file() and venv in model.parents, r.stdout + r.stderr      # the wheel's own copy
    r = run(venv / "bin" / "rotsins", "run", "static-reversal", "--hours", "0.01", "--out", "out", "--quiet",
            cwd=elsewhere)
    assert r.returncode == 0, r.stderr
    assert json.loads((elsewhere / "out" / "summary.json").read_text())["scenario"] == "static-reversal"
