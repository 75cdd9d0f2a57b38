"""rotsins calibrate's refusals (jobs.calibrate, calibration.schedule): one line, exit 2, nothing
written, before any physics."""

from pathlib import Path

from rotsins_mj import cli
from rotsins_mj.calibration.schedule import SCHEDULES_DIR


def _run(argv, capsys):
    code = cli.main(argv)
    err = capsys.readouterr().err.strip()
    return code, err


def test_a_schedule_turning_an_axis_the_model_lacks(tmp_path, capsys):
    """The dual-axis schedule on the single-axis model: its first step about x is refused, the
    file and the key named, and neither the calibration file nor its report is written."""
    out = tmp_path / "cal.json"
    code, err = _run(["calibrate", "static-four-position", "--schedule", str(SCHEDULES_DIR / "dual_axis.toml"),
                      "--out", str(out), "--quiet"], capsys)
    assert code == 2
    assert len(err.splitlines()) == 1
    assert "dual_axis.toml" in err and "'turntable.steps[5].axis' = 'x'" in err
    assert list(tmp_path.iterdir()) == []


def test_an_existing_file_is_not_replaced(tmp_path, capsys):
    """An existing output is refused before the physics, unless --overwrite."""
    out = tmp_path / "cal.json"
    out.write_text("mine")
    code, err = _run(["calibrate", "static-sixteen-position", "--out", str(out), "--quiet"], capsys)
    assert code == 2 and len(err.splitlines()) == 1 and "--overwrite" in err
    assert out.read_text() == "mine" and sorted(Path(tmp_path).iterdir()) == [out]


def test_a_schedule_longer_than_two_hours(tmp_path, capsys):
    """A schedule of one cycle over MAX_S (2 h) is refused naming the file."""
    long = tmp_path / "long.toml"
    long.write_text('[turntable]\nschedule = "steps"\nsteps = [{ axis = "z", angle_deg = 90.0, rate_dps = 9.0, '
                    'dwell_before_s = 300.0, dwell_after_s = 7200.0 }]\n')
    code, err = _run(["calibrate", "static-four-position", "--schedule", str(long), "--out",
                      str(tmp_path / "cal.json"), "--quiet"], capsys)
    assert code == 2 and len(err.splitlines()) == 1 and "long.toml" in err and "7200" in err
    assert sorted(tmp_path.iterdir()) == [long]
