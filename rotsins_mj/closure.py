"""Closure of the ideal chain: the strapdown fed with the ideal increments must reproduce the truth.

This is the proof that the ideal IMU data are consistent with the truth to far below the sensor
errors under study (engineering notes, "precision budget"). The vertical channel is slaved to the
true height and vertical rate (the role a height aid plays), so what is measured is the attitude
and the horizontal channels, where the Schuler loop would amplify any inconsistency.
"""

from .evaluate import RunningMax, errors
from .nav.strapdown import NavState, Strapdown
from .pipeline import ideal_stream


def run_closure(scenario, progress=False, every=200):
    """Stream the scenario through physics, ideal IMU and a strapdown; return the RunningMax."""
    acc = RunningMax(every=every)
    nav = None
    for c in ideal_stream(scenario, progress=progress):
        tr = c.truth
        if nav is None:
            nav = Strapdown(NavState.start(tr.q_ns[0], tr.vel_enu[0], tr.lla[0]), 1.0 / scenario.imu_rate)
        j = nav.i + 1 - tr.i0
        out = nav.step(c.imu.dtheta, c.imu.dvel, tr.lla[j:, 2], tr.vel_enu[j:, 2])
        acc.add(errors(out.i0, out.q, out.vel_enu, out.lla, tr, tr.q_ns))
    return acc
