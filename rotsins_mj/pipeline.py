"""Wiring of the stages over chunks: scenario -> physics -> truth and ideal IMU.

Later stages (errors, navigation, evaluation) attach to the same stream of IdealChunks.
"""

from tqdm import tqdm

from . import earth, physics
from .imu import MARGIN, IdealImu
from .model import load_rig

CHUNK_EPOCHS = 4000          # IMU intervals per chunk: 20 s at 200 Hz, about 30 MB of work arrays


def open_rig(scenario):
    """The scenario's MJCF model with gravity set to WGS-84 normal gravity at its site."""
    return load_rig(scenario.model_path, gravity=earth.gravity(scenario.latitude, scenario.height))


def ideal_stream(scenario, rig=None, chunk=CHUNK_EPOCHS, progress=False):
    """Yield the scenario's IdealChunks in order, with a progress bar in simulated seconds if asked."""
    rig = rig or open_rig(scenario)
    ideal = IdealImu(scenario, rig, chunk)
    blocks = physics.knots(scenario, rig, MARGIN, chunk * scenario.substeps)
    with tqdm(total=round(scenario.duration), unit="sim s", disable=not progress, smoothing=0.1,
              bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} sim s [{elapsed}<{remaining}, {rate_fmt}]") as bar:
        for c in ideal.run(blocks):
            bar.update(len(c.imu) / scenario.imu_rate)
            yield c
