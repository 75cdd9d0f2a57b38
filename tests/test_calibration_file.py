"""The calibration file (docs/calibration-format.md): real files in tmp_path written and read
back bit-exact; each refusal one line naming the file, nothing written; an edited value caught
by the checksum, a re-indented file not; another model or axis set refused, another unit noted."""

import dataclasses
import json

import numpy as np
import pytest

from rotsins_mj.io import calibration_file as cf
from rotsins_mj.io.calibration_file import Calibration, Made, ModelId, UnitId
from rotsins_mj.refusal import UserError
from rotsins_mj.sensors.compensation import Compensation
from rotsins_mj.sensors.unit import Unit, UnitSheet
from rotsins_mj.sim.model import MODELS_DIR, load_rig


def _arrays(seed):
    """A Compensation's worth of arrays with every float's last bits in use, a negative zero
    and a subnormal among them: what a round trip through text would lose if it could."""
    rng = np.random.default_rng(seed)
    out = {name: rng.standard_normal(shape) * 10.0 ** rng.integers(-12, 2) for name, (shape, _) in cf.FIELDS.items()}
    out["gyro_matrix"] = np.eye(3) + out["gyro_matrix"] * 1e-5
    out["accel_matrix"] = np.eye(3) + out["accel_matrix"] * 1e-5
    out["gyro_bias"][0] = -0.0
    out["accel_bias"][1] = 5e-324
    out["time_skew"] = float(abs(out["time_skew"]))
    return out


def _unit(seed, sheet=UnitSheet(gyro_scale=1e-5, time_skew=1e-3)):
    return Unit.draw(sheet, seed)


@pytest.fixture(scope="module")
def dual():
    return load_rig(MODELS_DIR / "dual_axis.xml")


def calibration(rig, seed=0, unit_seed=3, source="<calibration>"):
    a = _arrays(seed)
    comp = Compensation(**a)
    sigma = {n: np.abs(np.asarray(v)) * 1e-3 for n, v in a.items()}
    observable = {n: np.asarray(v) > 0 for n, v in a.items()}
    return Calibration(comp, sigma, observable, ModelId.of(rig), UnitId.of(_unit(unit_seed)),
                       Made("static-four-position", "dual_axis", 7200.0), source=source)


def _same(a, b):
    """Every array of two Calibrations the same bytes, and their identities equal."""
    for name in cf.FIELDS:
        x, y = np.asarray(getattr(a.compensation, name)), np.asarray(getattr(b.compensation, name))
        assert x.dtype == y.dtype == np.float64 and x.tobytes() == y.tobytes(), name
        assert a.sigma[name].tobytes() == b.sigma[name].tobytes(), name
        assert np.array_equal(a.observable[name], b.observable[name]), name
    assert (a.model, a.unit, a.meta) == (b.model, b.unit, b.meta)


def test_the_fields_are_the_compensations():
    """The file carries every Compensation field, no more: a new field is a new version."""
    assert [f.name for f in dataclasses.fields(Compensation)] == list(cf.FIELDS)


def test_a_round_trip_is_bit_exact(tmp_path, dual):
    """Read back, every float is the same double (negative zero and a subnormal included), and
    the file written again from what was read is the same bytes."""
    cal = calibration(dual)
    p = tmp_path / "cal.json"
    digest = cf.write(p, cal)
    back = cf.read(p)
    _same(cal, back)
    assert digest == back.sha256 == json.loads(p.read_text())["sha256"] == cal.sha256
    assert np.signbit(back.compensation.gyro_bias[0]) and back.compensation.accel_bias[1] == 5e-324
    cf.write(tmp_path / "again.json", back)
    assert (tmp_path / "again.json").read_bytes() == p.read_bytes()
    assert sorted(x.name for x in tmp_path.iterdir()) == ["again.json", "cal.json"]


def test_layout_is_not_content(tmp_path, dual):
    """The checksum is over the canonical JSON: the same document re-indented, its keys in
    another order, still reads."""
    p = tmp_path / "cal.json"
    cf.write(p, calibration(dual))
    doc = json.loads(p.read_text())
    p.write_text(json.dumps(dict(reversed(list(doc.items()))), indent=4, sort_keys=False))
    _same(cf.read(p), calibration(dual))


def test_an_existing_file_is_not_replaced_unless_asked(tmp_path, dual):
    p = tmp_path / "cal.json"
    p.write_text("mine")
    with pytest.raises(UserError, match="exists; a calibration file is not replaced unless asked"):
        cf.write(p, calibration(dual))
    assert p.read_text() == "mine"
    cf.write(p, calibration(dual), overwrite=True)
    assert cf.read(p).sha256 == calibration(dual).sha256 and [x.name for x in tmp_path.iterdir()] == ["cal.json"]


def test_a_failed_write_leaves_nothing(tmp_path, dual):
    """A value the format cannot hold (NaN) is refused before any file, and a directory that is
    not there is one line, no .part left."""
    a = _arrays(0)
    a["gyro_bias"] = np.array([0.0, np.nan, 0.0])
    with pytest.raises(UserError, match="'estimates.gyro_bias' must hold finite numbers"):
        dataclasses.replace(calibration(dual), compensation=Compensation(**a))
    with pytest.raises(UserError, match="cannot write"):
        cf.write(tmp_path / "no" / "cal.json", calibration(dual))
    assert list(tmp_path.iterdir()) == []


def _written(tmp_path, dual, edit):
    """A good file with its document changed by ``edit(doc)``, the checksum recomputed over it
    (so that what is refused is the change itself, not the checksum)."""
    p = tmp_path / "cal.json"
    cf.write(p, calibration(dual))
    doc = json.loads(p.read_text())
    doc.pop("sha256")
    edit(doc)
    p.write_text(json.dumps(doc | {"sha256": cf.hashlib.sha256(cf.canonical(doc)).hexdigest()}))
    return p


def _refused(p, *words):
    with pytest.raises(UserError) as e:
        cf.read(p)
    line = str(e.value)
    assert line.startswith(f"{p}: ") and "\n" not in line and all(w in line for w in words), line
    return line


@pytest.mark.parametrize("edit, words", [
    (lambda d: d.update(version=2), ["version 2 is not one this rotsins reads", "allowed: 1"]),
    (lambda d: d.update(version="1"), ["version '1'"]),
    (lambda d: d.update(version=True), ["version True"]),
    (lambda d: d.update(format="rotsins-dataset"), ["not a calibration file", "'rotsins-dataset'"]),
    (lambda d: d.pop("sigma"), ["the document has missing sigma"]),
    (lambda d: d.update(extra=1), ["unknown extra"]),
    (lambda d: d["estimates"].update(lever_arms=[[0.0] * 3] * 2), ["'estimates.lever_arms'", "(3, 3)", "(2, 3)"]),
    (lambda d: d["estimates"].update(gyro_bias=[[1.0], [2.0, 3.0]]), ["'estimates.gyro_bias'", "ragged"]),
    (lambda d: d["observable"].update(time_skew=1), ["'observable.time_skew' must hold true or false"]),
    (lambda d: d["sigma"]["gyro_bias"].__setitem__(0, -1.0), ["'sigma.gyro_bias' holds a negative 1-sigma"]),
    (lambda d: d["units"].update(gyro_bias="deg/h"), ["'units.gyro_bias' = 'deg/h'", "'rad/s'"]),
    (lambda d: d["model"].update(turntable_axes=["z", "w"]), ["'model.turntable_axes'"]),
    (lambda d: d["unit"].update(seed=1.5), ["'unit.seed' must be int"]),
])
def test_a_wrong_document_is_one_line(tmp_path, dual, edit, words):
    _refused(_written(tmp_path, dual, edit), *words)


def test_an_edited_value_is_caught(tmp_path, dual):
    """One digit of one estimate changed in the text, the recorded checksum left: refused."""
    p = tmp_path / "cal.json"
    cf.write(p, calibration(dual))
    doc = json.loads(p.read_text())
    text = p.read_text()
    old = json.dumps(doc["estimates"]["time_skew"])
    new = old[:-1] + ("1" if old[-1] != "1" else "2")
    assert text.count(old) >= 1
    p.write_text(text.replace(old, new, 1))
    _refused(p, "checksum mismatch", "edited or damaged")


@pytest.mark.parametrize("cut", [0.5, 0.99])
def test_a_truncated_file_is_refused(tmp_path, dual, cut):
    p = tmp_path / "cal.json"
    cf.write(p, calibration(dual))
    data = p.read_bytes()
    p.write_bytes(data[:int(len(data) * cut)])
    _refused(p, "not valid JSON", "truncated")


def test_not_json_and_no_file(tmp_path):
    p = tmp_path / "cal.json"
    _refused(p, "no such calibration file")
    p.write_bytes(b"\xff\xfe binary")
    _refused(p, "not UTF-8")
    p.write_text("[1, 2]")
    _refused(p, "not a calibration file", "format 'list'")
    p.write_text('{"format": "rotsins-calibration", "format": "x"}')
    _refused(p, "'format' is given twice")


def test_a_missing_checksum_or_nan_is_a_mismatch(tmp_path, dual):
    p = _written(tmp_path, dual, lambda d: None)
    doc = json.loads(p.read_text())
    p.write_text(json.dumps({k: v for k, v in doc.items() if k != "sha256"}))
    _refused(p, "checksum mismatch", "recorded sha256 None")
    doc["estimates"]["time_skew"] = float("nan")
    p.write_text(json.dumps(doc))
    _refused(p, "checksum mismatch")


# -- check: the model and the unit ------------------------------------------------------------------

def test_another_model_or_axis_set_is_refused(rig, dual):
    """A dual-axis file on the single-axis model, and the other way round: both axis sets named."""
    with pytest.raises(UserError, match=r"made on the model dual_axis \(turntable axes z, x\), this run's is "
                                        r"swing_table \(turntable axes z\)"):
        cf.check(calibration(dual, source="d.json"), rig, _unit(3))
    with pytest.raises(UserError, match=r"swing_table \(turntable axes z\), this run's is dual_axis"):
        cf.check(calibration(rig, source="s.json"), dual, _unit(3))


def test_an_edited_model_is_refused(tmp_path, dual):
    """The same model's name and axes, other MJCF bytes (a comment added): refused, both checksums said."""
    edited = tmp_path / "dual_axis.xml"
    edited.write_text((MODELS_DIR / "dual_axis.xml").read_text() + "<!-- edited -->\n")
    with pytest.raises(UserError, match="the model was edited since"):
        cf.check(calibration(dual), load_rig(edited), _unit(3))


def test_another_unit_is_a_note(dual):
    cal = calibration(dual, unit_seed=3, source="cal.json")
    assert cf.check(cal, dual, _unit(3)) is None
    note = cf.check(cal, dual, _unit(4))
    assert note == "cal.json: made on unit seed 3, this run's is 4: navigating with another unit's calibration"
    note = cf.check(cal, dual, _unit(3, UnitSheet(gyro_scale=2e-5)))
    assert note == "cal.json: made on unit seed 3 with another data sheet: navigating with another unit's calibration"
