"""The self-alignment in the physics against its theoretical limits (issue "Self-alignment").

On a still base, aligned with constant biases and no noise, zero velocity cannot tell a tilt from
an accelerometer bias nor a heading error from an east drift, so the alignment ends at the
static limits (evaluation/linear.py's equations with every rate zero; tests/test_alignment.py derives
them and their signs):

    phi_E = -nabla_N / g,   phi_N = nabla_E / g,   phi_U = -eps_E / (W cos L) + tan L nabla_E / g,

nabla and eps the biases resolved in n at the end. Under the swing the IMU's attitude moves, and
the reference is the mean attitude over the alignment's last part (MEAN_S) with the residual
biases, drawn less estimated (residual_limits): the swing's tilts make part of the horizontal
biases observable, so the filter estimates that part and the limit takes what is left. Indexing
the turntable turns the horizontal drifts' n-frame projection, so they become observable and the
heading beats its parked limit.

CASES are the issue's: parked and four-position on the still table, and under the swing with the
turntable parked, measuring the swing table's centre (through the lever arm) or the IMU site.
"""

import numpy as np

from .. import earth, units
from ..pipeline import default_navigation, error_models, feed, ideal_chunks, Pipeline
from ..rotations import quat_to_dcm
from ..scenario import load

#: The biases of the checks (s axes): the paper's sizes, signs varied.
EPS = np.array([0.004, -0.004, 0.004]) * units.DEG_PER_H
NAB = np.array([-10.0, 10.0, 10.0]) * units.MICRO_G
#: The alignment's last part whose mean attitude the limits under the swing take (s): eight
#: periods of the swing's slowest component (75 s).
MEAN_S = 600.0
FOUR_POSITIONS = {"schedule": "positions", "angles_deg": [0.0, 180.0, 270.0, 90.0], "rate_dps": 9.0, "dwell_s": 300.0}
#: case: (built-in scenario, its turntable, the [alignment] settings)
CASES = {"still, parked": ("static-reversal", {"schedule": "parked"}, {}),
         "still, four positions": ("static-reversal", FOUR_POSITIONS, {}),
         "swing, parked, pivot measured": ("swing-four-position", {"schedule": "parked"}, {"velocity": "pivot"}),
         "swing, parked, IMU measured": ("swing-four-position", {"schedule": "parked"}, {"velocity": "imu"})}


def static_limits(C_ns, eps_s=EPS, nab_s=NAB, lat=np.deg2rad(30.0), h=0.0):
    """The static limits (phi_E, phi_N, phi_U) (rad) for biases in s resolved through C_ns (3, 3)."""
    eps_n, nab_n, g = C_ns @ eps_s, C_ns @ nab_s, earth.gravity(lat, h)
    return np.array([-nab_n[1] / g, nab_n[0] / g,
                     -eps_n[0] / (earth.OMEGA_IE * np.cos(lat)) + np.tan(lat) * nab_n[0] / g])


def constant_only(name, turntable=None, alignment_h=1.0, coarse_s=120.0, **alignment):
    """A built-in scenario with the constant biases EPS, NAB only (no noise, scale factors,
    encoder or turntable errors, so the filter's own process noise is zero too) and a
    self-alignment of ``alignment_h``, navigating 36 s after."""
    sc = load(name, hours=0.01)
    z = [0.0, 0.0, 0.0]
    ch = {"errors": {"gyro": {"bias_dph": list(EPS / units.DEG_PER_H), "turnon_dph": 0.0, "arw_dpsh": 0.0,
                              "scale_ppm": z, "quantum_arcsec": 0.0},
                     "accel": {"bias_ug": list(NAB / units.MICRO_G), "turnon_ug": 0.0, "vrw_ug_per_sqrthz": 0.0,
                               "scale_ppm": z},
                     "encoder": {"harmonics": []}, "turntable": {"rate_instability_dps": 0.0}},
          "alignment": {"duration_h": alignment_h, "coarse_s": coarse_s, **alignment}}
    if turntable:
        ch["turntable"] = turntable
    return sc.updated(ch)


class TruthAttitude:
    """The truth's C_ns (3, 3) at the epoch ``end`` and its mean ``C_mean`` (3, 3) over the
    epochs start .. end; a consumer."""

    def __init__(self, start, end):
        self.start, self.end = start, end
        self.C_ns, self._sum, self._count = None, np.zeros((3, 3)), 0

    def add(self, navigated):
        tr = navigated.truth
        lo, hi = max(self.start, tr.i0), min(self.end + 1, tr.i0 + len(tr))
        if lo < hi:
            self._sum += quat_to_dcm(tr.q_ns[lo - tr.i0:hi - tr.i0]).sum(0)
            self._count += hi - lo
        if tr.i0 <= self.end < tr.i0 + len(tr):
            self.C_ns = quat_to_dcm(tr.q_ns[self.end - tr.i0])

    @property
    def C_mean(self):
        return self._sum / self._count


def aligned(sc, schemes=("improved",), mean_s=MEAN_S):
    """Simulate ``sc`` through its alignment and beyond: ({scheme: its Aligned initialiser}, the
    TruthAttitude at the alignment's end, its mean over the last ``mean_s`` seconds)."""
    end = round(sc.nav_start * sc.imu_rate)
    truth = TruthAttitude(end - round(mean_s * sc.imu_rate), end)
    nav = default_navigation(sc, schemes)
    models = error_models(sc, 0)
    feed(ideal_chunks(sc, models), Pipeline([truth], models.sensors, nav, models.compensation))
    return nav.initialisers, truth


def residual_limits(init, truth):
    """The static limits (3,) (rad) of the mean attitude over the alignment's last part with the
    residual biases, drawn (EPS, NAB) less estimated by the initialiser ``init``: what zero
    velocity leaves unseen once the filter has found what it can (module docstring)."""
    r = init.result
    return static_limits(truth.C_mean, EPS - r.gyro_bias, NAB - r.accel_bias)


def check(cases=CASES, hours=1.0, schemes=("improved", "conventional-encoder", "conventional")):
    """{case: {scheme: (the final phi of the frame it integrates (3,), the static limit (3,), the
    estimated gyro drift (3,)), SI}}, each scheme aligned on its own increments (one physics pass
    per case)."""
    out = {}
    for case, (name, turntable, settings) in cases.items():
        inits, truth = aligned(constant_only(name, turntable, hours, **settings), schemes)
        out[case] = {s: (init.rows()[-1, 1:4], static_limits(truth.C_ns), init.result.gyro_bias)
                     for s, init in inits.items()}
    return out


def as_run(hours, schemes=("improved", "conventional-encoder", "conventional"), seed=0):
    """swing-four-position as the paper's test was run (every error term, noise on, indexing under
    the swing), aligned for ``hours``: {scheme: (estimate less truth (9,), the filter's 1-sigma
    (9,))}, the nine being the frame's attitude error phi (E, N, U; rad) at the end, the gyro
    drift (rad/s) and accelerometer bias (m/s^2) in s against the drawn ones (constant plus
    turn-on)."""
    sc = load("swing-four-position", hours=0.001).updated({"alignment": {"duration_h": hours}})
    models = error_models(sc, seed)
    nav = default_navigation(sc, schemes)
    feed(ideal_chunks(sc, models), Pipeline([], models.sensors, nav, models.compensation))
    drawn = np.concatenate([models.sensors.gyro.bias_fixed, models.sensors.accel.bias_fixed])
    out = {}
    for name, init in nav.initialisers.items():
        r = init.result
        out[name] = (np.concatenate([init.end_error, np.concatenate([r.gyro_bias, r.accel_bias]) - drawn]),
                     np.concatenate([r.sigma[:3], r.sigma[5:11]]))
    return out
