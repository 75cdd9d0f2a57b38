"""The nonlinear chain (physics, both schemes) against the linear error model, on a scenario with
only constant biases and the initial errors (no noise, no scale factors, no rate instability):
the oracle of the two-schemes issue's acceptance 2 and 3.

Each turntable case is one physics pass feeding several error variants:

- ``biases``: the scenario's gyro and accelerometer biases;
- ``z-drift``: only the rotation-axis (z) gyro drift, the one rotation cannot modulate;
- ``initial``: no sensor error, the initial level and heading errors alone.

Every variant starts with the scenario's initial errors.

Attitude is compared for the frame each scheme integrates (improved: the IMU; conventional:
s Rz(-alpha), the case as the encoder sees it), so the mount's deflection, which the linear model
does not carry, is not counted.
"""

import time

import numpy as np

from .evaluate import errors, integrated_frame
from .nav.linear import predict
from .pipeline import Navigation, error_models, ideal_stream, measure

NOISE_AND_SCALE = ["gyro.arw", "accel.vrw", "gyro.scale", "accel.scale", "gyro.quantization",
                   "accel.quantization", "encoder.harmonics", "encoder.noise", "turntable.rate_instability"]
COMPONENTS = ["phi_E", "phi_N", "phi_U", "v_E", "v_N", "d_N", "d_E"]


def variants(sc):
    """{variant: scenario} with the errors of each variant (see the module docstring)."""
    def with_errors(gyro_bias, accel_bias):
        return sc.updated({"errors": {"gyro": {"bias_dph": gyro_bias}, "accel": {"bias_ug": accel_bias}}})
    g = sc.errors["gyro"]["bias_dph"]
    return {"biases": sc, "z-drift": with_errors([0.0, 0.0, g[2]], [0.0] * 3),
            "initial": with_errors([0.0] * 3, [0.0] * 3)}


def run(sc, every_s=10.0, progress=True):
    """One physics pass; per variant and scheme, rows (t, phi(3), v_E, v_N, d_N, d_E) every ``every_s``."""
    scs = variants(sc)
    models = {v: error_models(s, 0, NOISE_AND_SCALE) for v, s in scs.items()}
    navs = {v: Navigation(s) for v, s in scs.items()}
    every = int(every_s * sc.imu_rate)
    rows = {v: {"conventional": [], "improved": []} for v in scs}
    base = models["biases"]
    for c in ideal_stream(sc, base.rig, progress=progress, drive=base.drive):
        tr = c.truth
        for v in scs:
            for name, o in navs[v].step(measure(c, models[v].sensors)).items():
                keep = (np.arange(o.i0, o.i0 + len(o)) % every) == 0
                if not keep.any():
                    continue
                q, q_true = integrated_frame(name, o, tr)
                e = errors(o.i0, q, o.vel_enu, o.lla, tr, q_true)
                t = np.arange(o.i0, o.i0 + len(o))[keep] / sc.imu_rate
                rows[v][name].append(np.column_stack([t, e.att[keep], e.vel[keep, :2], e.pos_ne[keep]]))
    hist = {v: {k: np.concatenate(r) for k, r in rs.items()} for v, rs in rows.items()}
    return hist, models


def compare(h, lin):
    """Per component: maxima of the nonlinear rows h and the linear result, their ratio, peak times."""
    k = np.clip(np.searchsorted(lin.t, h[:, 0]), 0, len(lin.t) - 1)
    pred = np.column_stack([lin.phi[k], lin.dv[k], lin.dpos[k]])
    res = {}
    for j, comp in enumerate(COMPONENTS):
        nl, li = np.abs(h[:, 1 + j]), np.abs(pred[:, j])
        res[comp] = {"max_nonlinear": float(nl.max()), "max_linear": float(li.max()),
                     "ratio": float(nl.max() / li.max()),
                     "t_peak_nonlinear_h": float(h[np.argmax(nl), 0] / 3600),
                     "t_peak_linear_h": float(h[np.argmax(li), 0] / 3600)}
    res["d_H"] = {"max_nonlinear": float(np.hypot(h[:, 6], h[:, 7]).max()),
                  "max_linear": float(np.hypot(*pred[:, 5:7].T).max())}
    res["d_H"]["ratio"] = res["d_H"]["max_nonlinear"] / res["d_H"]["max_linear"]
    return res


def parked(sc):
    """The scenario with its turntable parked."""
    return sc.updated({"turntable": {"scheme": "parked"}})


def check(sc, every_s=10.0, progress=True):
    """One case: {"wall_s", variant: {scheme: compare(...)}} for the scenario ``sc``."""
    t0 = time.perf_counter()
    hist, models = run(sc, every_s, progress)
    case = {"wall_s": time.perf_counter() - t0}
    for v, hv in hist.items():
        g, a = models[v].sensors.gyro.bias_fixed, models[v].sensors.accel.bias_fixed
        case[v] = {name: compare(h, predict(sc, name, g, a, encoder=models[v].resolved["encoder"])[0])
                   for name, h in hv.items()}
    return case

