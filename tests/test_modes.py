"""The navigation modes' schedule (nav.modes): the [nav] modes keys and their refusals, the plan of a
chunk's intervals (modes, reference velocities, a sampled reference held and dropped), and the
navigation switching mid-run on the physics (a short run: the schemes' outputs equal the free
run's to the switch and move off it after)."""

from types import SimpleNamespace

import numpy as np
import pytest

from rotsins_mj import scenario
from rotsins_mj.chunks import CHUNK_EPOCHS
from rotsins_mj.nav.damping import AZIMUTH, FREE, HORIZONTAL
from rotsins_mj.nav.modes import HOLD_S, References
from rotsins_mj.refusal import UserError


def _with(modes, hours=2.0):
    return scenario.load("static-four-position", hours=hours).updated({"nav": {"modes": modes}})


@pytest.mark.parametrize("modes, words", [
    ([{"from_h": 0.0, "mode": "coast"}], "nav.modes[0].mode' = 'coast' is not allowed: one of 'free'"),
    ([{"from_h": 2.0, "mode": "free"}], "nav.modes[0].from_h' = 2 is out of range: allowed [0, 2)"),
    ([{"from_h": -1.0, "mode": "free"}], "nav.modes[0].from_h' = -1.0 is out of range"),
    ([{"from_h": 1.0, "mode": "free"}, {"from_h": 0.5, "mode": "horizontal-damping"}],
     "nav.modes[1].from_h' = 0.5 is not after the entry before (1)"),
    ([{"from_h": 0.0, "mode": "horizontal-damping", "reference": "sextant"}],
     "nav.modes[0].reference' = 'sextant' is not allowed: one of 'truth', 'log', 'gnss'"),
    ([{"from_h": 0.0, "mode": "azimuth-damping", "reference": "gnss"}], "needs the scenario's [aiding.gnss] table"),
    ([{"from_h": 0.0, "mode": "horizontal-damping", "reference": "log"}], "needs the scenario's [aiding.log] table"),
    ([{"mode": "free"}], "nav.modes[0].from_h' is required"),
    ([{"from_h": 0.0, "mode": "aided", "reference": "log"}], "'log' is not allowed with mode 'aided'"),
])
def test_bad_modes_are_refused_in_one_line(modes, words):
    with pytest.raises(UserError) as e:
        _with(modes)
    assert words in str(e.value) and "\n" not in str(e.value)


def test_damping_keys_have_ranges():
    with pytest.raises(UserError, match=r"nav.damping.ratio' = 5.0 is out of range: allowed \[0.05, 2\]"):
        scenario.load("static-four-position").updated({"nav": {"damping": {"ratio": 5.0}}})


def _chunk(i0, n, lat=0.5):
    """A chunk-like view of the truth (epochs i0 .. i0 + n) a plan reads: vel_enu (n + 1, 3)."""
    vel = np.column_stack([np.arange(n + 1) + i0, -(np.arange(n + 1) + i0), np.zeros(n + 1)]) * 1e-3
    truth = SimpleNamespace(i0=i0, vel_enu=vel)
    return SimpleNamespace(ideal=SimpleNamespace(truth=truth), encoder=np.zeros((n + 1, 1)))


def test_the_plan_follows_the_schedule_with_the_truths_velocity():
    sc = _with([{"from_h": 0.0, "mode": "free"}, {"from_h": 0.5, "mode": "horizontal-damping"},
                {"from_h": 1.0, "mode": "azimuth-damping"}])
    refs = References(sc)
    switch = round(0.5 * 3600 * sc.imu_rate)
    p = refs.plan(_chunk(switch - 10, 20), switch - 10, 20, None, ("z",))
    np.testing.assert_array_equal(p.mode, [FREE] * 10 + [HORIZONTAL] * 10)
    np.testing.assert_array_equal(p.v_ref[10:, 0], (switch + 1 + np.arange(10)) * 1e-3)   # at the intervals' ends
    assert not p.in_x.any()
    p = refs.plan(_chunk(2 * switch - 1, 2), 2 * switch - 1, 2, None, ("z",))
    np.testing.assert_array_equal(p.mode, [HORIZONTAL, AZIMUTH])


def test_a_sampled_reference_is_held_then_dropped():
    """A 1 Hz GNSS velocity held up to HOLD_S: an outage longer than that runs free inertial; an
    absent aiding record is refused in one line."""
    sc = SimpleNamespace(modes=(SimpleNamespace(start=0.0, code=HORIZONTAL, reference="gnss"),), imu_rate=200, aided={})
    refs = References(sc)
    epochs = np.arange(0, 4001, 200)
    valid = epochs < 1000                                  # the fix lost after 5 s (epoch 800 the last)
    series = SimpleNamespace(epoch=epochs, value=np.tile([1.0, 2.0, 0.0], (len(epochs), 1)), valid=valid,
                             sigma=np.full(3, 0.05))
    chunk = _chunk(0, 4000)
    chunk.aiding = {"gnss_vel": series}
    p = refs.plan(chunk, 0, 4000, None, ("z",))
    held = 800 + HOLD_S * 200
    assert np.all(p.mode[: int(held)] == HORIZONTAL) and np.all(p.mode[int(held):] == FREE)
    np.testing.assert_array_equal(p.v_ref[:10], np.tile([1.0, 2.0, 0.0], (10, 1)))
    del chunk.aiding
    with pytest.raises(UserError, match="needs the aiding sensors' measurements"):
        References(sc).plan(chunk, 0, 10, None, ("z",))


def test_navigation_switches_mid_run_on_the_physics():
    """60 s of static-four-position, horizontal damping with the truth switched on at 30 s (the
    second chunk), every scheme: to the switch the outputs equal the free run's to the bit; after
    it they differ, finite; the network of each scheme ran (its state is not zero)."""
    from rotsins_mj.pipeline import Pipeline, default_navigation, error_models, ideal_chunks

    hours = 60.0 / 3600
    free = scenario.load("static-four-position", hours=hours)
    switched = free.updated({"nav": {"modes": [{"from_h": 0.0, "mode": "free"},
                                               {"from_h": 30.0 / 3600, "mode": "horizontal-damping"}]}})
    models = error_models(free, 0)
    chunks = list(ideal_chunks(free, models))                  # one physics pass for both navigations
    outs = {}
    for label, sc in (("free", free), ("switched", switched)):
        nav = default_navigation(sc)
        pipeline = Pipeline(sensors=models.sensors, navigation=nav, compensation=models.compensation)
        outs[label] = [pipeline.add(c).nav for c in chunks]
        if label == "switched":
            assert all(np.any(f.damper.net[:2]) for f in nav.feedback.values())
    switch = round(30.0 * free.imu_rate)
    for name in free.schemes:
        a = np.concatenate([o[name].vel_enu for o in outs["free"]])
        b = np.concatenate([o[name].vel_enu for o in outs["switched"]])
        np.testing.assert_array_equal(a[:switch + 1], b[:switch + 1])
        assert np.all(np.isfinite(b)) and np.any(a[switch + 2:] != b[switch + 2:])
    assert CHUNK_EPOCHS < switch < 2 * CHUNK_EPOCHS            # inside the second chunk


def test_a_log_reference_is_turned_into_the_schemes_frame():
    """The log's (forward, lateral) water speed is v^b = (lateral, forward, 0) (b: x right, y
    forward); the improved scheme integrates s, so the plan carries C_sb v^b by the measured angle:
    5 m/s forward with the turntable at 90 deg is (5, 0, 0) in s (C_sb = Rz(-90 deg)), in_x set."""
    sc = SimpleNamespace(modes=(SimpleNamespace(start=0.0, code=HORIZONTAL, reference="log"),), imu_rate=200, aided={})
    chunk = _chunk(0, 10)
    chunk.encoder = np.full((11, 1), np.pi / 2)
    chunk.aiding = {"log": SimpleNamespace(epoch=np.arange(11), value=np.tile([5.0, 0.0], (11, 1)),
                                           valid=np.ones(11, bool), sigma=np.full(2, 0.1))}
    p = References(sc).plan(chunk, 0, 10, None, ("z",))
    assert p.in_x.all()
    np.testing.assert_allclose(p.v_ref, np.tile([5.0, 0.0, 0.0], (10, 1)), atol=1e-12)


def test_gnss_measurements_land_on_their_epochs_for_the_aided_filter():
    """Aided on GNSS: each valid fix at the end epoch it was taken, NaN elsewhere; the variances
    from the series' sigma, the receiver spec's own (m north, east, up; m/s east, north, up). A
    position sigma taken for radians and scaled by the Earth's radius (as before) makes the
    position variance 4e13 times too large: the filter then ignores the fixes, and on the 72 h
    voyage its position wandered to 945 m."""
    from rotsins_mj.sensors.aiding import GnssSpec
    sc = SimpleNamespace(modes=(SimpleNamespace(start=0.0, code=3, reference="gnss"),), imu_rate=200, aided={})
    chunk = _chunk(0, 600)
    chunk.ideal.truth.lla = np.tile([0.5, 1.9, 0.0], (601, 1))
    fix = lambda value, sigma: SimpleNamespace(epoch=np.array([200, 400, 600]), value=np.tile(value, (3, 1)),
                                               valid=np.array([True, False, True]), sigma=np.asarray(sigma))
    pos_sigma, vel_sigma = GnssSpec.from_table(scenario.load("voyage-four-position").aiding["gnss"]).sigma()
    chunk.aiding = {"gnss_vel": fix([1.0, 2.0, 0.0], vel_sigma), "gnss_pos": fix([0.5, 1.9, 3.0], pos_sigma)}
    p = References(sc).plan(chunk, 0, 600, None, ("z",))
    measured = np.flatnonzero(~np.isnan(p.z_vel[:, 0]))
    np.testing.assert_array_equal(measured + 1, [200, 600])           # rows are the intervals; ends are row + 1
    np.testing.assert_array_equal(np.flatnonzero(~np.isnan(p.z_pos[:, 0])), measured)
    np.testing.assert_allclose(p.r_diag, np.tile([vel_sigma[0] ** 2, vel_sigma[1] ** 2, pos_sigma[1] ** 2,
                                                  pos_sigma[0] ** 2], (600, 1)), rtol=1e-15)
    np.testing.assert_allclose(np.sqrt(p.r_diag[:, 2:]), np.hypot(2.0, 1.0), rtol=1e-15)   # the voyage's 2 m white, 1 m slow


def test_rotsins_run_refuses_a_bad_schedule_in_one_line(tmp_path):
    """The command line: a scenario whose modes go backwards is one line, exit 2, nothing written."""
    from conftest import cli

    bad = tmp_path / "bad.toml"
    text = (scenario.BUILTIN_DIR / "static-four-position.toml").read_text()
    bad.write_text(text + 'modes = [{ from_h = 2.0, mode = "free" }, { from_h = 1.0, mode = "horizontal-damping" }]\n')
    r = cli("run", bad, "--hours", 3, "--out", tmp_path / "out", "--quiet")
    assert r.returncode == 2 and not (tmp_path / "out").exists()
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "nav.modes[1].from_h' = 1 is not after the entry before (2)" in lines[0], r.stderr


def test_entries_meeting_in_one_chunk_keep_their_own_frames_and_variances():
    """Two switches inside one chunk: the log's damping (its v^b turned into the scheme's frame,
    in_x) then the GNSS velocity's (ENU, not turned), and the truth-aided filter then the GNSS-aided
    one (each with its own variances). A flag or a variance set once for the chunk (as before) turned
    the GNSS's ENU velocity by the INS's attitude, up to 2 |v| off, and gave the truth's rows the
    GNSS's variances."""
    ok = lambda k: np.ones(k, bool)
    sc = SimpleNamespace(modes=(SimpleNamespace(start=0.0, code=HORIZONTAL, reference="log"),
                                SimpleNamespace(start=0.025, code=HORIZONTAL, reference="gnss")),
                         imu_rate=200, aided={})
    chunk = _chunk(0, 10)
    chunk.encoder = np.full((11, 1), np.pi / 2)
    chunk.aiding = {"log": SimpleNamespace(epoch=np.arange(11), value=np.tile([5.0, 0.0], (11, 1)), valid=ok(11),
                                           sigma=np.full(2, 0.1)),
                    "gnss_vel": SimpleNamespace(epoch=np.arange(11), value=np.tile([1.0, 2.0, 0.0], (11, 1)),
                                                valid=ok(11), sigma=np.full(3, 0.05))}
    p = References(sc).plan(chunk, 0, 10, None, ("z",))
    np.testing.assert_array_equal(p.in_x, [True] * 5 + [False] * 5)
    np.testing.assert_allclose(p.v_ref[:5], np.tile([5.0, 0.0, 0.0], (5, 1)), atol=1e-12)
    np.testing.assert_array_equal(p.v_ref[5:], np.tile([1.0, 2.0, 0.0], (5, 1)))
    assert not p.since(5).in_x.any()

    aided = {"update_s": 0.005, "velocity_sigma_mps": 0.5, "position_sigma_m": 7.0, "seed": 0}
    sc = SimpleNamespace(modes=(SimpleNamespace(start=0.0, code=3, reference="truth"),
                                SimpleNamespace(start=0.025, code=3, reference="gnss")), imu_rate=200, aided=aided)
    chunk.ideal.truth.lla = np.tile([0.5, 1.9, 0.0], (11, 1))
    fix = lambda sigma: SimpleNamespace(epoch=np.arange(11), value=np.tile([0.5, 1.9, 0.0], (11, 1)),
                                        valid=ok(11), sigma=np.asarray(sigma))
    chunk.aiding = {"gnss_vel": fix([0.05, 0.05, 0.1]), "gnss_pos": fix([2.0, 3.0, 4.0])}
    p = References(sc).plan(chunk, 0, 10, None, ("z",))
    np.testing.assert_allclose(p.r_diag[:5], np.tile([0.25, 0.25, 49.0, 49.0], (5, 1)), rtol=1e-15)
    np.testing.assert_allclose(p.r_diag[5:], np.tile([0.0025, 0.0025, 9.0, 4.0], (5, 1)), rtol=1e-15)
