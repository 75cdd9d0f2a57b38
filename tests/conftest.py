"""Shared test helpers: the command line run as a user runs it (a subprocess) or in-process
(where a subprocess proves nothing more: argument and input checks), the shipped model, and the
short run directory and dataset that the tests which only read them share."""

import contextlib
import io
import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pytest

from rotsins_mj import earth
from rotsins_mj.cli import main
from rotsins_mj.sim.model import DEFAULT_MODEL, load_rig

#: The installed command, as a user runs it.
ROTSINS = [sys.executable, "-m", "rotsins_mj.cli"]
#: The shared run directory's and dataset's simulated hours.
RUN_HOURS = 0.01                # 36 s of swing-four-position
DATASET_HOURS = 0.003           # 10.8 s of swing-four-position


def rotsins(*args, cwd=None, timeout=300):
    """``rotsins ARGS`` in a subprocess: a CompletedProcess with text stdout and stderr."""
    return subprocess.run(ROTSINS + [str(a) for a in args], capture_output=True, text=True, cwd=cwd,
                          timeout=timeout)


@dataclass
class Result:
    """What ``cli`` returns: the fields of a CompletedProcess that the tests read."""

    returncode: int
    stdout: str
    stderr: str


def cli(*args):
    """``rotsins ARGS`` in this process through rotsins_mj.cli.main, its output captured."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:                  # argparse's usage errors
            code = exc.code
    return Result(code, out.getvalue(), err.getvalue())


@pytest.fixture(scope="session")
def rig():
    """The shipped swing-table model with gravity at 30 deg latitude."""
    return load_rig(DEFAULT_MODEL, gravity=earth.gravity(np.deg2rad(30.0), 0.0))


def _run_dir(tmp_path_factory, *flags):
    out = tmp_path_factory.mktemp("run") / "run"
    r = cli("run", "swing-four-position", "--hours", RUN_HOURS, "--alignment-hours", 0, "--out", out, "--quiet", *flags)
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="session")
def run_dir(tmp_path_factory):
    """A finished run directory of swing-four-position, RUN_HOURS long, seed 0, as ``rotsins run``
    writes it by default (no full-rate dataset)."""
    return _run_dir(tmp_path_factory)


@pytest.fixture(scope="session")
def dataset_run_dir(tmp_path_factory):
    """The same run with its full-rate dataset (``--dataset``): run.h5 beside the rest."""
    return _run_dir(tmp_path_factory, "--dataset")


@pytest.fixture(scope="session")
def aligned_run(tmp_path_factory):
    """(scenario, run directory, summary) of a run with a self-alignment: static-reversal with the
    turntable parked, 0.05 h of alignment (60 s coarse), then 0.01 h of navigation."""
    from rotsins_mj import scenario
    from rotsins_mj.jobs.run import run
    sc = scenario.load("static-reversal", hours=0.01).updated(
        {"alignment": {"duration_h": 0.05, "coarse_s": 60.0}, "turntable": {"schedule": "parked"}})
    out = tmp_path_factory.mktemp("aligned") / "run"
    return sc, out, run(sc, out, progress=False)


@pytest.fixture(scope="session")
def short_dataset(tmp_path_factory):
    """A dataset of swing-four-position, DATASET_HOURS long, seed 0, every error on."""
    out = tmp_path_factory.mktemp("dataset") / "short.h5"
    r = cli("dataset", "swing-four-position", "--hours", DATASET_HOURS, "--alignment-hours", 0, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    return out


def write_calibration(path, sc, unit_seed=None, **fields):
    """A calibration file for scenario ``sc`` made on its model and unit (``unit_seed``: on that
    seed's unit of its data sheet instead): the nominal compensation (the drawing's lever arms)
    with ``fields`` of sensors.compensation.Compensation replaced, every sigma 0 and every element
    observed. Returns the Calibration written."""
    import dataclasses

    from rotsins_mj.io import calibration_file as cf
    from rotsins_mj.sensors.compensation import Compensation
    from rotsins_mj.sensors.unit import Unit

    rig = load_rig(sc.model_path)
    unit = sc.unit if unit_seed is None else Unit.draw(sc.unit.sheet, unit_seed)
    comp = dataclasses.replace(Compensation.nominal(rig.lever_arms), **fields)
    shapes = {n: s for n, (s, _) in cf.FIELDS.items()}
    cal = cf.Calibration(comp, {n: np.zeros(s) for n, s in shapes.items()}, {n: np.ones(s, bool) for n, s in shapes.items()},
                         cf.ModelId.of(rig), cf.UnitId.of(unit), cf.Made(sc.name, "made by the tests", 0.0),
                         source=str(path))
    cf.write(path, cal)
    return cal
