"""The dataset command, and bad input.

A run that writes a dataset, and a simulation that diverges (MuJoCo's own warnings reach the
process's stderr), go through the installed ``rotsins`` entry point in a subprocess, as a user
runs it; the checks of the input and the output path run in-process through ``cli.main``, where
a subprocess proves nothing more.
"""

import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from rotsins_mj.sim.model import DEFAULT_MODEL
from conftest import cli, rotsins




def test_dataset_through_the_four_positions(tmp_path):
    """18 min of swing-four-position, as far as its fourth position (90 deg, from 955 s on)."""
    out = tmp_path / "run.h5"
    r = rotsins("dataset", "swing-four-position", "--hours", 0.3, "--alignment-hours", 0, "--out", out, "--seed", 7, "--quiet")
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / "run.h5.part").exists()
    n = 1080 * 200
    with h5py.File(out) as f:
        assert f["time"].shape == (n + 1,)
        np.testing.assert_array_equal(f["time"][[0, 1, n]], [0.0, 1 / 200, 1080.0])
        assert f["imu_ideal/dtheta"].shape == (n, 3) and f["imu_ideal/dvel"].shape == (n, 3)
        for k, w in (("q_ns", 4), ("q_nb", 4), ("vel_enu", 3), ("lla", 3)):
            assert f["truth/" + k].shape == (n + 1, w)
        assert f["truth/turntable_angle"].shape == (n + 1, 1)         # one column: the single axis z
        q = f["truth/q_ns"][::1000]
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-14)
        a = f.attrs
        assert a["seed"] == 7 and a["imu_rate_hz"] == 200 and a["scenario_name"] == "swing-four-position"
        np.testing.assert_allclose([a["latitude_rad"], a["longitude_rad"]], np.deg2rad([30.0, 110.0]))
        assert "duration_h = 0.3" in a["scenario_toml"] and a["rotsins_version"] and a["mujoco_version"]
        # the turntable really visits the four positions, the swing really swings
        ang = np.rad2deg(f["truth/turntable_angle"][::200, 0])
        for target in (0.0, 180.0, 270.0, 90.0):
            assert np.abs(ang - target).min() < 0.01
        assert np.ptp(f["imu_ideal/dvel"][:, 0]) > 1e-3
        # the recorded errors are the ground truth: measured = M x + k_asym |x| + b T + white + quant
        T = 1 / 200
        for kind, sensor in (("dtheta", "gyro"), ("dvel", "accel")):
            x, y = f["imu_ideal/" + kind][:], f["imu/" + kind][:]
            e = f["errors/" + sensor]
            rebuilt = (x @ e["matrix"][:].T + e["scale_asym"][:] * np.abs(x) + e["bias"][:] * T
                       + e["white"][:] + e["quantization"][:])
            np.testing.assert_allclose(rebuilt, y, rtol=0, atol=1e-15 * np.abs(x).max() + 1e-18)
            assert np.abs(y - x).max() > 0
        np.testing.assert_allclose(f["encoder/angle"][:], f["truth/turntable_angle"][:] + f["errors/encoder/error"][:],
                                   rtol=0, atol=1e-15)
        # the preset's 10 arcsec once-per-revolution encoder error is there
        np.testing.assert_allclose(np.abs(f["errors/encoder/error"][:]).max(), 10 * np.pi / 180 / 3600, rtol=0.01)


def _bad(tmp_path, text, name="bad.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


BASE = 'name = "x"\nduration_h = 0.01\n[site]\nlatitude_deg = 30.0\nlongitude_deg = 110.0\n'


@pytest.mark.parametrize("case, text, needle", [
    ("unknown key", BASE + "[rates]\nimu_hzz = 200\n", "unknown key 'rates.imu_hzz'"),
    ("negative rate", BASE + "[rates]\nimu_hz = -200\n", "'rates.imu_hz' = -200 is out of range: allowed [1, 2000]"),
    ("missing MJCF", BASE + '[physics]\nmodel = "no_such_model.xml"\n', "'physics.model' = 'no_such_model.xml': MJCF model file not found"),
    ("broken MJCF", BASE + '[physics]\nmodel = "BROKEN"\n', "MJCF does not compile"),
    ("wrong type", BASE + '[turntable]\nrate_dps = "fast"\n', "'turntable.rate_dps' must be float"),
    ("bad choice", BASE + '[turntable]\nschedule = "spin"\n', "'turntable.schedule' = 'spin' is not allowed"),
    ("negative noise density", BASE + "[errors.gyro]\narw_dpsh = -0.001\n",
     "'errors.gyro.arw_dpsh' = -0.001 is out of range: allowed [0, 10]"),
    ("zero correlation time", BASE + "[errors.accel]\ninstability_tau_s = 0\n",
     "'errors.accel.instability_tau_s' = 0.0 is out of range: allowed (0, 1e+07]"),
    ("unknown error key", BASE + "[errors.gyro]\ndrift_dph = 0.004\n", "unknown key 'errors.gyro.drift_dph'"),
    ("unknown error term off", BASE + '[errors]\noff = ["gyro.noise"]\n', "'errors.off[0]' = 'gyro.noise' is not allowed"),
    ("axes of the wrong length", BASE + "[errors.gyro]\nscale_ppm = [1.0, 2.0]\n",
     "'errors.gyro.scale_ppm' must be a number or a list of 3 numbers"),
    ("encoder rate not positive", BASE + "[errors.encoder]\nrate_hz = 0\n",
     "'errors.encoder.rate_hz' = 0.0 is out of range: allowed (0, inf]"),
    ("encoder rate above the IMU rate", BASE + "[errors.encoder]\nrate_hz = 500\n",
     "'errors.encoder.rate_hz' = 500: allowed (0, 200] (rates.imu_hz), or inf"),
    ("encoder sample offset beyond a period", BASE + "[errors.encoder]\nrate_hz = 10\nsample_offset_ms = 100\n",
     "'errors.encoder.sample_offset_ms' = 100: allowed [0, 100) (one sample period"),
    ("alignment's coarse phase longer than the whole", BASE + "[alignment]\nduration_h = 0.01\ncoarse_s = 300\n",
     "'alignment.coarse_s' = 300: allowed [10, 35] (the rest of alignment.duration_h"),
    ("zero alignment time", BASE + "[alignment]\nduration_h = 0\n",
     "'alignment.duration_h' = 0.0 is out of range: allowed (0, 48]"),
    ("negative alignment noise", BASE + "[alignment]\nvelocity_noise_mps = -0.1\n",
     "'alignment.velocity_noise_mps' = -0.1 is out of range: allowed [0, 10]"),
    ("unknown alignment method", BASE + '[alignment]\ncoarse = "analytic"\n',
     "'alignment.coarse' = 'analytic' is not allowed: one of 'inertial-frame'"),
    ("a step about an unknown axis", BASE + '[turntable]\nschedule = "steps"\nsteps = [{ axis = "w", angle_deg = 90, rate_dps = 6 }]\n',
     "'turntable.steps[0].axis' = 'w' is not allowed: one of 'z'"),
    ("a step about the inner axis on the single-axis model", BASE + '[turntable]\nschedule = "steps"\nsteps = [{ axis = "x", angle_deg = 90, rate_dps = 6 }]\n',
     "'turntable.steps[0].axis' = 'x' is not allowed: one of 'z'"),
    ("a step about an axis the dual-axis model lacks", BASE + '[physics]\nmodel = "dual_axis"\n[turntable]\nschedule = "steps"\n'
     'steps = [{ axis = "x", angle_deg = 90, rate_dps = 6 }, { axis = "y", angle_deg = 90, rate_dps = 6 }]\n',
     "'turntable.steps[1].axis' = 'y' is not allowed: one of 'z', 'x'"),
    ("a step at zero rate", BASE + '[turntable]\nschedule = "steps"\nsteps = [{ angle_deg = 90, rate_dps = 0 }]\n',
     "'turntable.steps[0].rate_dps' = 0.0 is out of range: allowed (0, 360]"),
    ("a step that does not turn", BASE + '[turntable]\nschedule = "steps"\nsteps = [{ angle_deg = 0, rate_dps = 6 }]\n',
     "'turntable.steps[0].angle_deg' = 0: a step turns"),
    ("a step beyond what the axis turns", BASE + '[turntable]\nschedule = "steps"\nsteps = [{ angle_deg = 7200, rate_dps = 6 }]\n',
     "'turntable.steps[0].angle_deg' = 7200.0 is out of range: allowed [-3600, 3600]"),
    ("no steps", BASE + '[turntable]\nschedule = "steps"\n', "'turntable.steps' is empty"),
    ("unknown scheme", BASE + '[nav]\nschemes = ["improved", "classic"]\n',
     "'nav.schemes' = 'classic' is not a navigation scheme: allowed conventional, conventional-encoder, improved"),
])
def test_bad_scenario_is_one_line_and_no_file(tmp_path, case, text, needle):
    broken = tmp_path / "broken.xml"
    broken.write_text(DEFAULT_MODEL.read_text().replace("</worldbody>", "<body><joint type='bogus'/></body></worldbody>"))
    p = _bad(tmp_path, text.replace("BROKEN", str(broken)))
    out = tmp_path / "out.h5"
    r = cli("dataset", p, "--out", out, "--quiet")
    assert r.returncode == 2, (case, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    at_fault = broken if case == "broken MJCF" else p          # the line names the file at fault
    assert needle in lines[0] and str(at_fault) in lines[0], lines[0]
    assert not out.exists() and not Path(str(out) + ".part").exists()


@pytest.mark.parametrize("old, new", [("[turntable]\nscheme = \"positions\"\n", "[turntable]\nschedule = \"positions\"\n"),
                                      ("[alignment]\nfeedback = false\n", "[alignment]\ncompensate_increments = false\n")])
def test_a_renamed_key_reads_as_its_new_name_with_one_note(tmp_path, capsys, old, new):
    """A file with a key's old name gives the scenario of the new name (compared on the resolved
    tree, which holds only the new name) and one line on stderr naming the file and both names,
    once however often that file is read; giving both names is the one-line refusal."""
    from rotsins_mj import scenario
    from rotsins_mj.refusal import UserError
    was, now = (_bad(tmp_path, BASE + t, name) for t, name in ((old, "old.toml"), (new, "new.toml")))
    a = scenario.load(was)
    scenario.load(was)
    lines = capsys.readouterr().err.strip().splitlines()
    key = old.split("\n")[0].strip("[]") + "." + old.split("\n")[1].split(" = ")[0]
    assert len(lines) == 1 and str(was) in lines[0] and f"'{key}' is renamed" in lines[0], lines
    assert a.resolved == scenario.load(now).resolved
    both = _bad(tmp_path, BASE + old + new.split("\n", 1)[1], "both.toml")
    with pytest.raises(UserError, match=f"'{key}' is the old name of"):
        scenario.load(both)


@pytest.mark.parametrize("where", ["a_file/out.h5", "."])
def test_unwritable_output_is_one_line_and_no_file(tmp_path, where):
    (tmp_path / "a_file").write_text("a regular file cannot hold an output file")
    out = tmp_path / where
    r = cli("dataset", "swing-four-position", "--hours", 0.01, "--alignment-hours", 0, "--out", out, "--quiet")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and ("cannot write" in lines[0] or "is a directory" in lines[0]), r.stderr
    assert str(out) in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


@pytest.mark.parametrize("command", [["run", "static-reversal"], ["sweep", "static-reversal", "--param",
                                                                  "errors.encoder.offset_arcsec=1,2"],
                                     ["dataset", "static-reversal", "--monte-carlo", "2", "--nav"]])
def test_an_unknown_scheme_in_an_option_is_one_line_and_no_output(tmp_path, command):
    out = tmp_path / "out"
    r = cli(*command, "--hours", 0.001, "--schemes", "improved,classic", "--out", out)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "--schemes improved,classic: key 'nav.schemes' = 'classic' is not a navigation scheme: allowed " \
           "conventional, conventional-encoder, improved" in r.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("value, needle", [
    ("-1", "--alignment-hours = -1: allowed 0 (none) or (0, 48]"),
    ("49", "--alignment-hours = 49: allowed 0 (none) or (0, 48]"),
    ("0.02", "'alignment.coarse_s' = 300: allowed [10, 71] (the rest of alignment.duration_h"),
])
def test_a_bad_alignment_time_is_one_line_and_no_output(tmp_path, value, needle):
    """--alignment-hours outside 0 or the key's range (argparse's usage, then the line), or too
    short for the scenario's coarse phase (swing-four-position's 300 s in 72 s; the one line):
    exit 2, nothing written, no traceback."""
    out = tmp_path / "out"
    r = cli("run", "swing-four-position", "--hours", 0.001, "--alignment-hours", value, "--out", out, "--quiet")
    assert r.returncode == 2 and needle in r.stderr.strip().splitlines()[-1] and "Traceback" not in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_off_flag_takes_only_known_terms():
    r = cli("dataset", "swing-four-position", "--off", "gyro.noise", "--out", "x.h5")
    assert r.returncode == 2 and "--off gyro.noise: not an error term" in r.stderr


@pytest.mark.parametrize("change, needle", [
    (('name="turntable_inner" type="hinge" axis="1 0 0"', 'name="turntable_inner" type="hinge" axis="1 1 0"'),
     "turntable joint 'turntable_inner' must be a hinge about its body's x, y or z axis"),
    (('<body name="inner_rotor" pos="0 0 0.07">', '<body name="inner_rotor" pos="0 0 0.07" euler="0 0 0.1">'),
     "body 'inner_rotor' is rotated against 'case' at zero angles"),
    (('<jointpos name="encoder_inner" joint="turntable_inner"/>', ''), "no jointpos sensor on turntable joint 'turntable_inner'"),
    (('<velocity name="turntable_inner_vel"', '<velocity name="turntable_inner_rate"'), "no actuator named 'turntable_inner_vel'"),
])
def test_a_model_whose_turntable_axes_cannot_be_named_is_one_line(tmp_path, change, needle):
    """The turntable's axes are read from the MJCF (the hinges between the case and the IMU, each
    about its body's own x, y or z, servo-driven and read by an encoder): a model that breaks that
    is refused when the scenario is read, in one line naming the model file."""
    from rotsins_mj.sim.model import MODELS_DIR
    text = (MODELS_DIR / "dual_axis.xml").read_text()
    model = tmp_path / "bent.xml"
    assert change[0] in text
    model.write_text(text.replace(*change))
    p = _bad(tmp_path, BASE + f'[physics]\nmodel = "{model}"\n')
    r = cli("dataset", p, "--out", tmp_path / "out.h5", "--quiet")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and needle in lines[0] and str(model) in lines[0], r.stderr


def test_unknown_scenario_name_lists_the_builtins():
    r = cli("dataset", "swing-four-positions", "--out", "x.h5")
    assert r.returncode == 2 and "built-in: static-continuous, static-eight-position, static-four-position, static-reversal, static-sixteen-position, swing-continuous, swing-eight-position, swing-four-position, swing-no-rotation, swing-sixteen-position" in r.stderr


def test_scenarios_lists_builtins():
    r = cli("scenarios")
    assert r.returncode == 0
    names = [line.split()[0] for line in r.stdout.splitlines()]
    assert names == ["static-continuous", "static-eight-position", "static-four-position", "static-reversal",
                     "static-sixteen-position", "swing-continuous", "swing-eight-position", "swing-four-position",
                     "swing-no-rotation", "swing-sixteen-position", "voyage-30-day", "voyage-four-position",
                     "voyage-sixteen-position"]
    starts = {len(line) - len(line.split(None, 1)[1]) for line in r.stdout.splitlines()}
    assert starts == {len("static-sixteen-position") + 2}, "every description starts in one column"


def _peak_rss_mb(tmp_path, hours):
    code = ("import resource, sys; from rotsins_mj.cli import main; r = main(sys.argv[1:]); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0); sys.exit(r)")
    r = subprocess.run([sys.executable, "-c", code, "dataset", "swing-four-position", "--hours", str(hours), "--alignment-hours", "0",
                        "--out", str(tmp_path / f"m{hours}.h5"), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return float(r.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_memory_is_independent_of_run_length(tmp_path):
    short, long = _peak_rss_mb(tmp_path, 0.5), _peak_rss_mb(tmp_path, 2.0)
    assert long < 1.2 * short, (short, long)


def test_diverged_simulation_is_one_line_and_no_file(tmp_path):
    """At 100 Hz physics the 60 Hz mount mode has w dt = 3.8, beyond the semi-implicit Euler
    stability limit of 2: the run must stop with a clear error, not write garbage."""
    p = _bad(tmp_path, BASE + "[rates]\nimu_hz = 100\nphysics_hz = 100\n")
    out = tmp_path / "out.h5"
    r = rotsins("dataset", p, "--out", out, "--quiet")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "the simulation diverged by t =" in lines[0], r.stderr
    assert not out.exists() and not Path(str(out) + ".part").exists()


def test_the_old_name_of_threads_is_read_with_one_note(capsys):
    """run --workers (the physics threads' old name) gives what --threads gives, with one line on
    stderr; both at once is a refusal; neither is the sequential stream (1)."""
    from rotsins_mj.cli import _physics_threads, build_parser
    from rotsins_mj.refusal import UserError
    parse = build_parser().parse_args
    assert _physics_threads(parse(["run", "--workers", "2"])) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "--workers is renamed --threads" in lines[0], lines
    assert _physics_threads(parse(["run", "--threads", "2"])) == 2 and not capsys.readouterr().err
    assert _physics_threads(parse(["run"])) == len(os.sched_getaffinity(0))
    with pytest.raises(UserError, match="--workers is the old name of --threads"):
        _physics_threads(parse(["run", "--workers", "2", "--threads", "2"]))


# -- --calibration and --unit-seed ---------------------------------------------------------------

def test_a_run_records_its_calibration_and_unit_and_notes_another_unit(tmp_path):
    """A file made on unit 0 navigating unit 5 (--unit-seed): one note line on stderr, the run
    goes on; its summary (valid against the schema) and run.h5 say which file (its sha256) and
    which unit seed."""
    import json
    from importlib import resources

    import jsonschema

    from conftest import write_calibration
    from rotsins_mj import scenario

    cal = write_calibration(tmp_path / "cal.json", scenario.load("static-reversal"))
    out = tmp_path / "run"
    r = cli("run", "static-reversal", "--hours", 0.002, "--alignment-hours", 0, "--quiet", "--dataset",
            "--unit-seed", 5, "--calibration", tmp_path / "cal.json", "--out", out)
    assert r.returncode == 0, r.stderr
    assert r.stderr.strip().splitlines() == [f"rotsins: note: {tmp_path / 'cal.json'}: made on unit seed 0, this run's "
                                             "is 5: navigating with another unit's calibration"]
    summ = json.loads((out / "summary.json").read_text())
    jsonschema.validate(summ, json.loads(resources.files("rotsins_mj").joinpath("io/summary.schema.json").read_text()))
    assert summ["unit_seed"] == 5 and summ["calibration"] == {"file": str(tmp_path / "cal.json"), "sha256": cal.sha256}
    with h5py.File(out / "run.h5") as f:
        assert (f.attrs["unit_seed"], f.attrs["calibration_sha256"]) == (5, cal.sha256)
        assert "seed = 5" in f.attrs["scenario_toml"]


def _calibrated(tmp_path):
    """A calibration file of static-reversal (io.calibration_file.Calibration) and the options of
    a short command with it."""
    from conftest import write_calibration
    from rotsins_mj import scenario

    cal = write_calibration(tmp_path / "cal.json", scenario.load("static-reversal"))
    return cal, ("--hours", 0.001, "--alignment-hours", 0, "--calibration", tmp_path / "cal.json")


def test_a_batch_records_its_calibration(tmp_path):
    """A Monte Carlo batch with --nav (its member in a worker process: the Calibration travels
    there): its index's batch, the member's attributes. A rerun with another file is refused."""
    import json

    from conftest import write_calibration
    from rotsins_mj import scenario

    cal, common = _calibrated(tmp_path)
    mc = tmp_path / "mc"
    r = cli("dataset", "static-reversal", "--monte-carlo", 1, "--nav", "--out", mc, *common)
    assert r.returncode == 0, r.stderr
    assert json.loads((mc / "index.json").read_text())["batch"]["calibration"] == cal.sha256
    with h5py.File(mc / "member-0000.h5") as f:
        assert (f.attrs["unit_seed"], f.attrs["calibration_sha256"]) == (0, cal.sha256)
    write_calibration(tmp_path / "other.json", scenario.load("static-reversal"), time_skew=1e-4)
    r = cli("dataset", "static-reversal", "--monte-carlo", 1, "--nav", "--out", mc, *common[:-1], tmp_path / "other.json")
    assert r.returncode == 2 and "holds a batch with other calibration" in r.stderr, r.stderr


def test_a_sweep_records_its_calibration(tmp_path):
    """sweep.json and its runs' summaries (one value: one run, on the one physics pass)."""
    import json

    cal, common = _calibrated(tmp_path)
    sw = tmp_path / "sweep"
    r = cli("sweep", "static-reversal", "--param", "errors.encoder.noise_arcsec=10", "--out", sw, *common)
    assert r.returncode == 0, r.stderr
    report = json.loads((sw / "sweep.json").read_text())
    assert report["calibration"]["sha256"] == cal.sha256 and report["unit_seed"] == 0
    assert all(run["calibration"]["sha256"] == cal.sha256 for run in report["params"][0]["runs"])
