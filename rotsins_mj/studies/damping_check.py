"""Horizontal damping on the physics against free inertial and against the linear model.

One physics pass of a still base with no sensor error feeds two navigations started with the
scenario's initial level error: free inertial, and a schedule of [nav] modes (default: horizontal
damping with the truth's velocity from the start). The Schuler oscillation the tilt rings is
measured by the horizontal velocity error's amplitude (max |v_E|, |v_N|) in each Schuler period;
the damped run's rows are compared with evaluation.linear.predict of the damped loop.
"""

import numpy as np

from ..earth import schuler_period
from .linear_check import COMPONENTS, compare, run

QUIET = {"errors": {"gyro": {"bias_dph": 0.0, "turnon_dph": 0.0}, "accel": {"bias_ug": 0.0, "turnon_ug": 0.0}}}
HORIZONTAL = [{"from_h": 0.0, "mode": "horizontal-damping", "reference": "truth"}]


def check(sc, modes=HORIZONTAL, scheme="improved", progress=False):
    """{"free", "damped": per-Schuler-period velocity amplitudes (m/s), "ratio": damped / free
    amplitude per period, "linear": compare(...) of the damped rows with the linear model}."""
    from ..evaluation.linear import predict

    sc = sc.updated(QUIET)
    damped = sc.updated({"nav": {"modes": modes}})
    hist, _, _ = run(sc, progress=progress, scs={"free": sc, "damped": damped})
    period = schuler_period(sc.latitude, sc.height)
    amp = {v: _amplitudes(hist[v][scheme], sc.nav_start, period) for v in ("free", "damped")}
    lin = compare(hist["damped"][scheme], predict(damped, scheme, np.zeros(3), np.zeros(3))[0])
    return {**amp, "ratio": amp["damped"] / amp["free"], "linear": {c: lin[c] for c in COMPONENTS}}


def _amplitudes(rows, t0, period):
    """max(|v_E|, |v_N|) of rows (t, phi(3), v_E, v_N, ...) in each whole Schuler period from t0."""
    k = np.floor((rows[:, 0] - t0) / period).astype(int)
    v = np.abs(rows[:, 4:6]).max(1)
    return np.array([v[k == i].max() for i in range(k.max()) if np.any(k == i)])
