"""Closure of the ideal chain: the strapdown fed with the ideal increments must reproduce the truth.

This is the proof that the ideal IMU data are consistent with the truth to far below the sensor
errors under study (the precision budget in docs/validation.md). The improved scheme navigates
the IMU frame on the ideal increments from the exact initial state, with the vertical channel
set from the true height and vertical rate (the role a height aid plays), so what is measured is
the attitude and the horizontal channels, where the Schuler loop would amplify any
inconsistency.
"""

from ..evaluation.track import SchemePeaks
from ..nav.initial import FromTruth
from ..nav.navigation import Navigation
from ..pipeline import Pipeline, default_compensation, feed
from ..sim.model import open_rig
from ..sim.sequential import ideal_stream

SCHEME = "improved"


def run_closure(scenario, progress=False, every=200):
    """Stream the scenario through physics, ideal IMU (each accelerometer at its own point), the
    scenario's compensation (nav.size_effect: the drawing's lever arms, or none) and a strapdown;
    return the RunningMax of the IMU frame's errors (history every ``every`` epochs)."""
    peaks = SchemePeaks([SCHEME], frame="integrated", every=every)
    nav = Navigation(scenario, [SCHEME], initialiser=lambda sc: FromTruth((0.0, 0.0, 0.0)), vertical="truth")
    rig = open_rig(scenario)
    feed(ideal_stream(scenario, rig, progress=progress),
         Pipeline([peaks], navigation=nav, compensation=default_compensation(scenario, rig)))
    return peaks[SCHEME]
