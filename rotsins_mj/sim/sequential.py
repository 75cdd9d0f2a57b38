"""The simulation as one producer on one thread: physics knots -> ideal IMU chunks, in order."""

from tqdm import tqdm

from ..chunks import CHUNK_EPOCHS
from . import physics
from .ideal_imu import MARGIN, IdealImu
from .model import open_rig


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


def ideal_stream(scenario, rig=None, chunk=CHUNK_EPOCHS, progress=False, drive=None, start=0, stop=None, seed=0):
    """Yield the scenario's IdealChunks in order, with a progress bar if asked (simulated hours,
    speed as a multiple of real time, time left); or those of IMU epochs ``start`` .. ``stop``
    only, a segment simulated from a warm-up before it (physics.knots).
    ``drive`` (a TurntableDrive) puts the turntable's rate instability into the physics;
    ``seed`` is the run's, the scenario's gravity disturbance's draws (sim.gravity_disturbance)."""
    rig = rig or open_rig(scenario)
    ideal = IdealImu(scenario, rig, chunk, seed=seed)
    sub = scenario.substeps
    blocks = physics.knots(scenario, rig, MARGIN, chunk * sub, drive, start * sub,
                           None if stop is None else stop * sub)
    with progress_bar(scenario, progress) as bar:
        for c in ideal.run(blocks, start, stop):
            bar.update(len(c.imu) / scenario.imu_rate)
            yield c
