"""The self-alignment in the physics against its theoretical limits (issue "Self-alignment").

On a still base, aligned with constant biases and no noise, zero velocity cannot tell a tilt from
an accelerometer bias nor a heading error from an east drift, so the alignment ends at the
static limits (evaluation/linear.py's equations with every rate zero; tests/test_alignment.py derives
them and their signs):

    phi_E = -nabla_N / g,   phi_N = nabla_E / g,   phi_U = -eps_E / (W cos L) + tan L nabla_E / g,

nabla and eps the biases resolved in n at the end. Indexing the turntable turns the horizontal
drifts' n-frame projection, so they become observable and the heading beats its parked limit.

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


class _EndAttitude:
    """The truth's C_ns at one epoch; a consumer."""

    def __init__(self, epoch):
        self.epoch, self.C_ns = epoch, None

    def add(self, navigated):
        tr = navigated.truth
        if tr.i0 <= self.epoch < tr.i0 + len(tr):
            self.C_ns = quat_to_dcm(tr.q_ns[self.epoch - tr.i0])


def aligned(sc, schemes=("improved",)):
    """Simulate ``sc`` through its alignment and beyond: ({scheme: its Aligned initialiser}, the
    truth's C_ns (3, 3) at the alignment's end)."""
    end = _EndAttitude(round(sc.nav_start * sc.imu_rate))
    nav = default_navigation(sc, schemes)
    models = error_models(sc, 0)
    feed(ideal_chunks(sc, models), Pipeline([end], models.sensors, nav))
    return nav.initialisers, end.C_ns


def check(cases=CASES, hours=1.0, schemes=("improved", "conventional-encoder", "conventional")):
    """{case: {scheme: (the final phi of the frame it integrates (3,), the static limit (3,), the
    estimated gyro drift (3,)), SI}}, each scheme aligned on its own increments (one physics pass
    per case)."""
    out = {}
    for case, (name, turntable, settings) in cases.items():
        inits, C_ns = aligned(constant_only(name, turntable, hours, **settings), schemes)
        out[case] = {s: (init.rows()[-1, 1:4], static_limits(C_ns), init.result.gyro_bias) for s, init in inits.items()}
    return out
