"""The streaming driver: consumers see every step in order, several chains share one physics
pass bit for bit, a stored truth replays as the physics' producer, and a step's schemes are the
registered ones. Bit-exact comparisons: the driver only routes arrays, it computes nothing. A
calibration file's compensation, before the navigation, takes out what it knows of the errors."""

import numpy as np
import pytest

from rotsins_mj import scenario
from rotsins_mj.io import open_dataset
from rotsins_mj.io.dataset_writer import DatasetWriter
from rotsins_mj.nav.schemes import SCHEMES
from rotsins_mj.pipeline import default_navigation, error_models, feed, ideal_chunks, Pipeline, stream

CHUNK = 700                     # several chunks in a short run, none of the default size


class Recorder:
    """A consumer that keeps what it is given."""

    def __init__(self):
        self.steps = []

    def add(self, navigated):
        self.steps.append(navigated)


@pytest.fixture(scope="module")
def sc():
    return scenario.load("swing-four-position", hours=0.004, alignment_hours=0)


@pytest.fixture(scope="module")
def chunks(sc):
    """The ideal chunks of one physics pass, kept."""
    return list(ideal_chunks(sc, error_models(sc, 3), chunk=CHUNK))


def _pipeline(consumers, sc, seed):
    """A run's Pipeline: the sensors of ``seed``, the default navigation and compensation."""
    models = error_models(sc, seed)
    return Pipeline(consumers, models.sensors, default_navigation(sc), models.compensation)


def _nav(steps, name, field):
    return np.concatenate([getattr(s.nav[name], field) for s in steps])


def test_consumers_get_every_step_in_order(sc, chunks):
    a, b = Recorder(), Recorder()
    feed(iter(chunks), _pipeline([a, b], sc, 3))
    assert [s.truth.i0 for s in a.steps] == [c.truth.i0 for c in chunks]
    assert all(x is y for x, y in zip(a.steps, b.steps))          # one NavigatedChunk, handed to each consumer
    assert all(set(s.nav) == set(SCHEMES) for s in a.steps)
    for name in SCHEMES:                                           # one output row per epoch 0 .. N
        assert len(_nav(a.steps, name, "lla")) == sc.n_epochs + 1
    assert a.steps[0].nav[next(iter(SCHEMES))].i0 == 0


def test_chains_on_one_pass_equal_separate_passes(sc, chunks):
    """Two error variants on one producer give, bit for bit, what each gives alone."""
    seeds = (3, 4)
    together = [Recorder() for _ in seeds]
    feed(iter(chunks), *(_pipeline([r], sc, s) for r, s in zip(together, seeds)))
    for r, s in zip(together, seeds):
        alone = list(stream(sc, error_models(sc, s), chunk=CHUNK))
        for name in SCHEMES:
            for field in ("q_nb", "vel_enu", "lla"):
                np.testing.assert_array_equal(_nav(r.steps, name, field), _nav(alone, name, field))
    assert not np.array_equal(_nav(together[0].steps, "improved", "lla"), _nav(together[1].steps, "improved", "lla"))


def test_a_stored_truth_replays_as_the_physics(sc, chunks, tmp_path):
    """A dataset's ideal stream, replayed as the producer, navigates to the same bytes as the
    physics that wrote it."""
    models = error_models(sc, 3)
    path = tmp_path / "truth.h5"
    with DatasetWriter(path, sc, 3, models) as w:
        feed(iter(chunks), Pipeline([w], models.sensors))
    live, replayed = Recorder(), Recorder()
    feed(iter(chunks), _pipeline([live], sc, 3))
    with open_dataset(path) as ds:
        feed(ds.ideal_chunks(CHUNK), _pipeline([replayed], sc, 3))
    for name in SCHEMES:
        np.testing.assert_array_equal(_nav(replayed.steps, name, "lla"), _nav(live.steps, name, "lla"))
        np.testing.assert_array_equal(_nav(replayed.steps, name, "q_nb"), _nav(live.steps, name, "q_nb"))


def test_the_navigation_sees_the_compensated_increments_the_consumers_the_measured(sc, chunks):
    """The compensation is a stage before the navigation only: the consumers (a dataset) get the
    measured increments as the sensors gave them; the schemes navigate the compensated ones, so
    that switching nav.size_effect off changes the navigation and nothing the consumers store."""
    on, off = Recorder(), Recorder()
    feed(iter(chunks[:2]), _pipeline([on], sc, 3), _pipeline([off], sc.updated({"nav": {"size_effect": False}}), 3))
    for a, b in zip(on.steps, off.steps):
        np.testing.assert_array_equal(a.chunk.imu.dvel, b.chunk.imu.dvel)
    np.testing.assert_array_equal(on.steps[0].chunk.imu.dvel, error_models(sc, 3).sensors.measure(chunks[0]).imu.dvel)
    assert not np.array_equal(_nav(on.steps, "improved", "vel_enu"), _nav(off.steps, "improved", "vel_enu"))


def test_without_sensors_the_measured_stream_is_the_ideal_one(sc, chunks):
    r = Recorder()
    feed(iter(chunks[:2]), Pipeline([r]))
    for s, c in zip(r.steps, chunks):
        assert s.chunk.imu is c.imu and s.nav == {}
        np.testing.assert_array_equal(s.chunk.encoder, c.truth.turntable_angle)


def test_a_navigation_of_an_aligning_scenario_needs_its_initialiser():
    """The navigation stage does not import the alignment (the layers run one way): a scenario
    with an [alignment] table is refused without an initialiser, and default_navigation gives
    every scheme the self-alignment."""
    from rotsins_mj.alignment.initialiser import Aligned
    from rotsins_mj.nav.navigation import Navigation
    aligning = scenario.load("swing-four-position", hours=0.001, alignment_hours=0.1)
    with pytest.raises(ValueError, match="needs its initialiser"):
        Navigation(aligning)
    assert all(isinstance(i, Aligned) for i in default_navigation(aligning).initialisers.values())


# -- the compensation of a calibration file -------------------------------------------------------

#: Continuous rotation at 6 deg/s about z for 36 s, the typed constant errors only (no noise, no
#: quantum, an exact encoder, no initial error, no self-alignment).
TYPED = """name = "typed-constant-errors"
duration_h = 0.01
[site]
latitude_deg = 30.0
longitude_deg = 110.0
[turntable]
schedule = "steps"
steps = [{ angle_deg = 3600.0, rate_dps = 6.0, accel_dps2 = 10.0 }]
[errors.gyro]
bias_dph = 0.1
scale_ppm = [100.0, -100.0, 1000.0]
misalignment_arcsec = [30.0, -20.0, 10.0, 25.0, -15.0, 20.0]
[errors.accel]
bias_ug = 100.0
scale_ppm = [100.0, -50.0, 200.0]
misalignment_arcsec = [20.0, -30.0, 15.0, 10.0, -25.0, 30.0]
"""


def _known(sc, models, f):
    """The Compensation fields of a calibration that knows the fraction ``f`` of each of the
    run's constant errors (f = 1: the truth) and the accelerometers' true lever arms."""
    true, I = models.sensors.per_run(), np.eye(3)
    return dict(gyro_matrix=I + f * (true["gyro/matrix"] - I), gyro_bias=f * true["gyro/bias_fixed"],
                accel_matrix=I + f * (true["accel/matrix"] - I), accel_bias=f * true["accel/bias_fixed"],
                lever_arms=models.rig.lever_arms + sc.unit.lever_deviation, time_skew=sc.unit.time_skew)


def test_a_calibration_of_the_true_errors_navigates_as_an_ideal_unit(tmp_path):
    """One physics pass, four navigations of its increments: uncalibrated, and with calibration
    files that know the fraction f = 0, 0.9 and 1 of each constant error (f = 0: the drawing's
    lever arms only; f = 1: the truth).

    Uncalibrated, the z gyro's 1000 ppm scale factor turns the 3.7 rad the IMU turns in 36 s into
    765 arcsec of heading error of the integrated frame, the 0.1 deg/h drift 3.6 arcsec more (769;
    measured 771). The file of the truth is inverted exactly by the compensation: what remains is
    the chain's closure (measured 3.8e-9 arcsec and 8.6e-8 m/s, the size effect's first interval,
    which has no past, among it; bounds 1e-4 arcsec and 1e-4 m/s, against 771 arcsec and 0.052 m/s
    uncalibrated). The file of f = 0 is the nominal compensation: it navigates as no file at all,
    to the bit. A file that knows f of each
    error leaves (1 - f) of it, and the navigation error is linear in these small errors up to
    second-order terms of relative size the largest error (1e-3): the file of f = 0.9 leaves 0.1
    of the errors of f = 0 within 1 % (measured 0.0999 in heading, 0.1000 in velocity). The
    conventional scheme, turned back by the commanded angle, keeps the turntable's lag whatever
    the file, and is left out."""
    from conftest import write_calibration
    from rotsins_mj import units
    from rotsins_mj.evaluation.track import SchemePeaks
    from rotsins_mj.io import calibration_file

    toml = tmp_path / "typed.toml"
    toml.write_text(TYPED)
    sc = scenario.load(toml)
    models = error_models(sc, 0)
    schemes = ("conventional-encoder", "improved")
    peaks, pipelines = {}, []
    for name, f in (("none", None), ("f0", 0.0), ("f09", 0.9), ("f1", 1.0)):
        cal = None
        if f is not None:
            write_calibration(tmp_path / f"{name}.json", sc, **_known(sc, models, f))
            cal = calibration_file.read(tmp_path / f"{name}.json")
        peaks[name] = SchemePeaks(schemes, frame="integrated")
        pipelines.append(Pipeline([peaks[name]], models.sensors, default_navigation(sc, schemes),
                                  error_models(sc, 0, calibration=cal).compensation))
    feed(ideal_chunks(sc, models), *pipelines)

    def err(name, scheme):
        p = peaks[name][scheme]
        return p.att[2] / units.ARCSEC, p.vel[:2].max()

    angle = 6.0 * units.DEG * (36.0 - 0.6)                      # 6 deg/s, less its 0.6 s ramp at 10 deg/s^2
    for scheme in schemes:
        heading, vel = err("none", scheme)
        assert heading == pytest.approx(1000e-6 * angle / units.ARCSEC + 0.1 * 36.0 / 3.6, rel=0.02)
        true_h, true_v = err("f1", scheme)
        assert true_h < 1e-4 and true_v < 1e-4
        (h0, v0), (h9, v9) = err("f0", scheme), err("f09", scheme)
        assert (h0, v0) == (heading, vel)
        assert h9 / h0 == pytest.approx(0.1, rel=0.01) and v9 / v0 == pytest.approx(0.1, rel=0.01)


def test_feeding_that_stops_closes_its_producer():
    """A pipeline that raises stops the feed, and the producer is closed then, while the
    exception is still held (a physics stream's cleanup cancels its segments on the cluster it
    runs on, which a command closes as the exception passes: closed any later, the stream found
    no client and printed a traceback on a run stopped by SIGTERM)."""
    closed = []

    def producer():
        try:
            yield from range(10)
        finally:
            closed.append(True)

    class Failing:
        def add(self, chunk):
            if chunk == 3:
                raise RuntimeError("stop")

    with pytest.raises(RuntimeError, match="stop") as info:
        feed(producer(), Failing())
    assert closed == [True] and info.value is not None
