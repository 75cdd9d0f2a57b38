"""The streaming driver: consumers see every step in order, several chains share one physics
pass bit for bit, a stored truth replays as the physics' producer, and a step's schemes are the
registered ones. Bit-exact comparisons: the driver only routes arrays, it computes nothing."""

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
