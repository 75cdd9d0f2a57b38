"""Wiring of the stages over chunks: scenario -> physics -> truth and ideal IMU -> errors.

Later stages (navigation, evaluation) attach to the same stream of chunks.
"""

from typing import NamedTuple

import numpy as np

from tqdm import tqdm

from . import earth, physics
from .disturbance import TurntableDrive, apply_wobble
from .errors import SensorErrors, switched_off
from .imu import MARGIN, IdealImu
from .model import load_rig
from .nav.schemes import SCHEMES, SchemeOutput
from .stream import Increments, MeasuredChunk, Truth

CHUNK_EPOCHS = 4000          # IMU intervals per chunk: 20 s at 200 Hz, about 30 MB of work arrays


def open_rig(scenario, errors=None):
    """The scenario's MJCF model with gravity set to WGS-84 normal gravity at its site, and the
    axis wobble of ``errors`` (a resolved [errors] table) built into it."""
    rig = load_rig(scenario.model_path, gravity=earth.gravity(scenario.latitude, scenario.height))
    if errors is not None:
        apply_wobble(rig, errors["turntable"])
    return rig


class _SimBar(tqdm):
    """A progress bar over simulated seconds that shows simulated hours and the speed as a
    multiple of real time."""

    @property
    def format_dict(self):
        d = super().format_dict
        d.update(sim_h=d["n"] / 3600.0, total_h=d["total"] / 3600.0, speed=d["n"] / max(d["elapsed"], 1e-9))
        return d


def progress_bar(scenario, progress):
    """A progress bar over the scenario's simulated seconds (shown if ``progress``)."""
    return _SimBar(total=round(scenario.duration), disable=not progress, smoothing=0.1,
                   bar_format="{l_bar}{bar}| {sim_h:.2f}/{total_h:.2f} sim h, {speed:.0f}x real time "
                              "[{elapsed}<{remaining}]")


def ideal_stream(scenario, rig=None, chunk=CHUNK_EPOCHS, progress=False, drive=None, start=0, stop=None):
    """Yield the scenario's IdealChunks in order, with a progress bar if asked (simulated hours,
    speed as a multiple of real time, time left); or those of IMU epochs ``start`` .. ``stop``
    only, a segment simulated from a warm-up before it (physics.knots).
    ``drive`` (a TurntableDrive) puts the turntable's rate instability into the physics."""
    rig = rig or open_rig(scenario)
    ideal = IdealImu(scenario, rig, chunk)
    sub = scenario.substeps
    blocks = physics.knots(scenario, rig, MARGIN, chunk * sub, drive, start * sub,
                           None if stop is None else stop * sub)
    with progress_bar(scenario, progress) as bar:
        for c in ideal.run(blocks, start, stop):
            bar.update(len(c.imu) / scenario.imu_rate)
            yield c


class ErrorModels(NamedTuple):
    """A run's error models: the resolved [errors] table (terms switched off zeroed), the
    measurement errors, the turntable drive, the rig with the axis wobble built in, and the
    (seed, off) they were built from."""

    resolved: dict
    sensors: SensorErrors
    drive: TurntableDrive
    rig: object
    seed: int
    off: tuple


def error_models(scenario, seed, off=()):
    """Build a run's ErrorModels; ``off`` names terms to switch off (errors.TERMS), or is "all"."""
    resolved = switched_off(scenario.errors, off)
    rig = open_rig(scenario, resolved)
    return ErrorModels(resolved, SensorErrors(resolved, seed, 1.0 / scenario.imu_rate),
                       turntable_drive(scenario, resolved, seed), rig, seed,
                       off if off == "all" else tuple(off))


def turntable_drive(scenario, resolved, seed):
    """The turntable drive's rate instability of a resolved [errors] table."""
    return TurntableDrive(resolved["turntable"], seed, scenario.physics_rate, scenario.turntable_rate)


def measure(chunk, sensors):
    """One IdealChunk -> MeasuredChunk through a run's SensorErrors, realized terms recorded."""
    dtheta, gyro = sensors.gyro.apply(chunk.imu.i0, chunk.imu.dtheta)
    dvel, accel = sensors.accel.apply(chunk.imu.i0, chunk.imu.dvel)
    encoder = sensors.encoder.read(chunk.truth.i0, chunk.truth.turntable_angle)
    realized = {f"gyro/{k}": v for k, v in gyro.items()}
    realized.update({f"accel/{k}": v for k, v in accel.items()})
    realized["encoder/error"] = encoder - chunk.truth.turntable_angle
    return MeasuredChunk(chunk, Increments(chunk.imu.i0, dtheta, dvel), encoder, realized)


def measured_stream(scenario, models, chunk=CHUNK_EPOCHS, progress=False, workers=1):
    """Yield MeasuredChunks: physics with the errors that enter it, then the measurement errors;
    with ``workers`` > 1 the physics runs parallel in time (rotsins_mj.parallel), same stream."""
    if workers > 1:
        from .parallel import parallel_ideal_stream
        ideal = parallel_ideal_stream(scenario, models.seed, models.off, workers, chunk=chunk, progress=progress)
    else:
        ideal = ideal_stream(scenario, models.rig, chunk, progress, models.drive)
    for c in ideal:
        yield measure(c, models.sensors)


class Navigation:
    """The navigation schemes as one streaming step over MeasuredChunks in order.

    ``step`` returns {name: SchemeOutput}; the first chunk's outputs start at epoch 0 (the
    initial state), later ones at the epoch after their first interval.
    """

    def __init__(self, scenario, schemes=("conventional", "improved")):
        self.navs = {name: SCHEMES[name](scenario) for name in schemes}

    def step(self, c):
        tr, outs = c.ideal.truth, {}
        j = 0
        if tr.i0 == 0:
            j = 1
            first = {name: nav.start(_epoch(tr, 0), c.encoder[0]) for name, nav in self.navs.items()}
        for name, nav in self.navs.items():
            out = nav.step(c.imu, c.encoder[j:])
            outs[name] = _join(first[name], out) if j else out
        return outs


def navigate(scenario, models, schemes=("conventional", "improved"), chunk=CHUNK_EPOCHS, progress=False):
    """Yield (MeasuredChunk, {name: SchemeOutput}) per chunk of the scenario (see Navigation)."""
    nav = Navigation(scenario, schemes)
    for c in measured_stream(scenario, models, chunk, progress):
        yield c, nav.step(c)


def _epoch(truth, k):
    """Row k of a Truth, as a one-row Truth."""
    return Truth(truth.i0 + k, *(getattr(truth, f)[k:k + 1] for f in
                                 ("q_ns", "q_nb", "vel_enu", "lla", "turntable_angle", "mount", "drive")))


def _join(a, b):
    cat = lambda x, y: None if x is None else np.concatenate([x, y])
    return SchemeOutput(a.i0, cat(a.q_nb, b.q_nb), cat(a.q_ns, b.q_ns), cat(a.vel_enu, b.vel_enu), cat(a.lla, b.lla))
