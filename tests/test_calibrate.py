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


def test_a_short_schedule_writes_the_file_and_its_report(tmp_path, capsys):
    """The whole command on a short schedule of the single-axis model (300 s at rest, one whole
    turn, 60 s at rest: 6.5 min of physics): the calibration file reads back (io.calibration_file)
    with the model, unit and schedule named; the report has both figures, and its summary marks
    what one turn about z cannot show as unobservable (the z accelerometer's scale factor: it
    reads g throughout) while the turn's own gyro scale factor is observed."""
    from rotsins_mj.io.calibration_file import read
    import json

    short = tmp_path / "short.toml"
    short.write_text('[turntable]\nschedule = "steps"\nsteps = [{ axis = "z", angle_deg = 360.0, rate_dps = 30.0, '
                     'accel_dps2 = 30.0, dwell_before_s = 300.0, dwell_after_s = 60.0 }]\n')
    out = tmp_path / "cal.json"
    code, err = _run(["calibrate", "static-four-position", "--schedule", str(short), "--out", str(out),
                      "--unit-seed", "7", "--quiet", "--threads", "1"], capsys)
    assert code == 0, err
    cal = read(out)
    assert (cal.model.name, cal.unit.seed, cal.meta.schedule) == ("swing_table", 7, "short")
    report = tmp_path / "cal-report"
    assert {p.name for p in report.iterdir()} == {"estimates.png", "sigma.png", "summary.json", "summary.md"}
    summary = json.loads((report / "summary.json").read_text())
    assert "Ka_zz" in summary["unobservable"] and "Kg_zz" not in summary["unobservable"]
    assert not cal.observable["accel_matrix"][2, 2] and cal.observable["gyro_matrix"][2, 2]
