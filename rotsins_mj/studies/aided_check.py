"""The aided filter (nav.aided) on the physics: its errors against its own 1-sigma, its drift and
bias estimates against the run's.

A scenario's run with the aided mode from the navigation's start on the truth's velocity and
position plus the [nav.aided] noise (seeded), the scenario's sensor errors less what the filter
does not model (``off``: the scale factors by default). Per state of the navigation (phi of the
frame the scheme integrates, v_E, v_N, p_E, p_N) the errors every update are divided by the
filter's 1-sigma there; the drift and bias estimates at the end are set against the run's
constant ones (SensorErrors' bias_fixed, the IMU's axes) with their 1-sigma.
"""

import numpy as np

from ..evaluation.track import SchemePeaks
from ..pipeline import Pipeline, default_navigation, error_models, feed, ideal_chunks

OFF = ("gyro.scale", "accel.scale")
AIDED = [{"from_h": 0.0, "mode": "aided", "reference": "truth"}]
NAV_STATES = ("phi_E", "phi_N", "phi_U", "v_E", "v_N", "p_E", "p_N")


def check(sc, scheme="improved", off=OFF, seed=0, progress=False):
    """{"normalized": (K, 7) errors / 1-sigma at the updates, "over_3": the share beyond 3 per
    state, "rms": the RMS of each, "gyro", "accel": (estimate, truth, 1-sigma) at the end (3,) SI,
    "track": the filter's record (nav.aided.Aided.track)}."""
    sc = sc.updated({"nav": {"modes": AIDED}})
    models = error_models(sc, seed, off)
    nav = default_navigation(sc, [scheme])
    every = max(1, round(sc.aided["update_s"] * sc.imu_rate))
    peaks = SchemePeaks([scheme], frame="integrated", every=every)
    feed(ideal_chunks(sc, models, progress=progress), Pipeline([peaks], models.sensors, nav, models.compensation))
    rows = peaks[scheme].series()                        # epoch, phi (3), v (3), d_N, d_E
    track = nav.feedback[scheme].aided.track()            # epoch, gyro (3), accel (3), sigma (13)
    k = np.searchsorted(track[:, 0], rows[:, 0])
    keep = (k < len(track)) & (track[np.minimum(k, len(track) - 1), 0] == rows[:, 0])
    rows, t = rows[keep], track[k[keep]]
    err = np.column_stack([rows[:, 1:6], rows[:, 8], rows[:, 7]])
    z = err / t[:, 7:14]
    g, a = models.sensors.gyro.bias_fixed, models.sensors.accel.bias_fixed
    last = track[-1]
    return {"normalized": z, "over_3": (np.abs(z) > 3).mean(0), "rms": np.sqrt((z * z).mean(0)),
            "gyro": (last[1:4], g, last[14:17]), "accel": (last[4:7], a, last[17:20]), "track": track}
