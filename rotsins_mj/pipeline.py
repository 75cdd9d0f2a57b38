"""The streaming driver: a producer of chunks, the sensors, the navigation schemes, and the
consumers attached to them, over the run's chunks in order.

    producer -> IdealChunk -> sensors -> MeasuredChunk -> compensation -> navigation -> NavigatedChunk -> consumers

A producer yields IdealChunks: the physics (:func:`ideal_chunks`, parallel in time,
the same bytes on any number of threads) or a stored truth (a dataset's ``ideal_chunks``).
A :class:`Pipeline` measures each chunk through a run's SensorErrors (or passes the ideal increments
through as measured, with the true turntable angle as the encoder's), removes what the run knows
of the unit (a sensors.compensation.Compensation: by default the size effect of the drawing's
lever arms, :func:`default_compensation`, the one place a run chooses it) from the increments the
navigation sees (the consumers get the measured ones: a dataset stores the raw output), navigates it with a
:class:`~rotsins_mj.nav.navigation.Navigation` (or not), and hands the :class:`NavigatedChunk` to each of its consumers. A consumer is any object with
``add(navigated)``: the evaluation's tracks and peaks, the motion window, the dataset writer, a job's
own bookkeeping. :func:`feed` gives one producer to one or more pipelines: several error variants
of one physics pass are several pipelines.
"""

from dataclasses import dataclass
from typing import Iterable, NamedTuple, Protocol

import numpy as np

from .alignment.initialiser import Aligned
from .chunks import CHUNK_EPOCHS, IdealChunk, MeasuredChunk
from .nav.initial import FromTruth
from .nav.navigation import Navigation
from .sensors.aiding import AidingSensors
from .sensors.compensation import Compensation
from .sensors.error_models import SensorErrors, switched_off
from .sim.disturbances import TurntableDrive, turntable_drive
from .sim.model import open_rig
from .sim.parallel import parallel_ideal_stream


class ErrorModels(NamedTuple):
    """A run's error models: the resolved [errors] table (terms switched off zeroed), the
    measurement errors, the turntable drive, the rig with the axis wobble built in, the seed
    they were drawn from, and the Compensation the schemes' increments get (default_compensation)."""

    resolved: dict
    sensors: SensorErrors
    drive: TurntableDrive
    rig: object
    seed: int
    compensation: Compensation


def error_models(scenario, seed, off=(), calibration=None):
    """Build a run's ErrorModels; ``off`` names terms to switch off (sensors.error_models.TERMS),
    or is "all" (the unit's sensor errors too: its accelerometers stay where it has them, the
    ideal IMU's points, sensors.unit.Unit.geometry; the aiding sensors' errors too, the current
    stays: sensors.aiding); ``calibration`` as default_compensation's.
    The unit is the scenario's (its [unit] table): the physics of every segment simulates it."""
    resolved = switched_off(scenario.errors, off)
    rig = open_rig(scenario, resolved)
    unit = scenario.unit.geometry() if off == "all" else scenario.unit
    sensors = SensorErrors(resolved, seed, 1.0 / scenario.imu_rate, scenario.turntable.axes, unit,
                           rig.lever_arms + scenario.unit.lever_deviation,
                           AidingSensors(scenario.aiding, seed, scenario.imu_rate, exact=off == "all"))
    return ErrorModels(resolved, sensors, turntable_drive(scenario, resolved, seed), rig, seed,
                       default_compensation(scenario, rig, calibration))


def ideal_chunks(scenario, models, threads=None, progress=False, chunk=CHUNK_EPOCHS, cluster=None):
    """The physics as a producer: the scenario's IdealChunks in order, with the errors of
    ``models`` that enter the physics, simulated parallel in time on ``threads`` threads (default
    the cores available; rotsins_mj.sim.parallel) or on a Dask ``cluster`` (jobs.cluster.Cluster):
    the same bytes for every ``threads`` and every cluster."""
    return parallel_ideal_stream(scenario, models.resolved, models.seed, threads, chunk=chunk, progress=progress,
                                 cluster=cluster)


def default_compensation(scenario, rig, calibration=None):
    """The Compensation every scheme's increments get (sensors.compensation), the one place a
    run chooses it: a calibration's (an object with a ``compensation``, e.g. a calibration file
    read) or, without one, the nominal one from the drawing's lever arms of ``rig``; with
    ``nav.size_effect`` false no size effect is removed (nothing at all without a calibration)."""
    c = Compensation.nominal(rig.lever_arms) if calibration is None else calibration.compensation
    if not scenario.size_effect:
        c = Compensation(*(getattr(c, k) for k in Compensation.field_names()[:5]), np.zeros((3, 3)), c.time_skew)
    return c


def default_initialiser(scenario):
    """A new initialiser for one scheme of ``scenario``: with an [alignment] table the
    self-alignment (alignment.initialiser.Aligned), without one the truth with the scenario's
    initial errors (nav.initial.FromTruth)."""
    return FromTruth(scenario.initial_error) if scenario.alignment is None else Aligned(scenario)


def default_navigation(scenario, schemes=None, vertical="held"):
    """The Navigation of ``scenario``'s schemes (or ``schemes``), each started by default_initialiser."""
    return Navigation(scenario, schemes, default_initialiser, vertical)


@dataclass
class NavigatedChunk:
    """What the consumers get for one chunk: the measured chunk (its ``ideal`` inside) and each
    scheme's output, {name: SchemeOutput} (empty when nothing navigates)."""

    chunk: MeasuredChunk
    nav: dict

    @property
    def truth(self):
        return self.chunk.ideal.truth


class Consumer(Protocol):
    """The one interface of everything attached to the stream."""

    def add(self, navigated: NavigatedChunk) -> None: ...


def unmeasured(chunk: IdealChunk):
    """An IdealChunk as a MeasuredChunk with no errors: the ideal increments, the true turntable
    angles (n, k) as the encoders' readings."""
    return MeasuredChunk(chunk, chunk.imu, chunk.truth.turntable_angle, {})


class Pipeline:
    """Sensors (a SensorErrors, or None: ideal), the compensation of the increments the
    navigation gets (a Compensation, e.g. ErrorModels.compensation; None: none), navigation (a
    Navigation, or None) and the consumers of their NavigatedChunks; ``add(ideal_chunk)`` runs one
    chunk through them. The consumers get the measured chunk, not the compensated one."""

    def __init__(self, consumers: Iterable[Consumer] = (), sensors=None, navigation=None, compensation=None):
        self.consumers, self.sensors, self.navigation = list(consumers), sensors, navigation
        self.compensator = (compensation.compensator(navigation.period)
                            if compensation is not None and navigation is not None else None)

    def add(self, chunk):
        measured = self.sensors.measure(chunk) if self.sensors is not None else unmeasured(chunk)
        seen = measured if self.compensator is None else self.compensator.apply(measured)
        navigated = NavigatedChunk(measured, self.navigation.step(seen) if self.navigation is not None else {})
        for c in self.consumers:
            c.add(navigated)
        return navigated


def feed(producer, *pipelines):
    """Feed every IdealChunk of ``producer`` to each pipeline in turn. A generator is closed as
    feeding stops, by an exception too: its cleanup (a physics stream cancelling its running
    segments) runs then, while what it runs on (a Dask cluster) is still there, not when the
    exception's traceback lets it go."""
    try:
        for chunk in producer:
            for pipeline in pipelines:
                pipeline.add(chunk)
    finally:
        if hasattr(producer, "close"):
            producer.close()


def stream(scenario, models, schemes=None, threads=None, progress=False, chunk=CHUNK_EPOCHS):
    """The run's NavigatedChunks as a generator, for code that pulls the chunks itself (a user's own filter,
    a test): the physics, the sensors of ``models`` and a Navigation of ``schemes`` (default
    every registered one; () for none)."""
    nav = None if schemes == () else default_navigation(scenario, schemes)
    pipeline = Pipeline(sensors=models.sensors, navigation=nav, compensation=models.compensation)
    for c in ideal_chunks(scenario, models, threads, progress, chunk):
        yield pipeline.add(c)
