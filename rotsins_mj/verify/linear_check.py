"""The nonlinear chain (physics, every scheme) against the linear error model, on a scenario
with only constant biases and the initial errors (no noise, no scale factors, no rate
instability).

Each turntable case is one physics pass feeding several error variants, each a chain of the
driver with its own sensors and navigation:

- ``biases``: the scenario's gyro and accelerometer biases;
- ``z-drift``: only the rotation-axis (z) gyro drift, the one rotation cannot modulate;
- ``initial``: no sensor error, the initial level and heading errors alone.

Every variant starts with the scenario's initial errors.

Attitude is compared for the frame each scheme integrates (Scheme.integrated_frame), so the
mount's deflection, which the linear model does not carry, is not counted.
"""

import time

import numpy as np

from ..evaluation.track import SchemePeaks
from ..nav.linear import predict
from ..nav.navigation import Navigation
from ..nav.schemes import SCHEMES
from ..pipeline import Chain, drive, error_models
from ..sim.sequential import ideal_stream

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
    peaks = {v: SchemePeaks(SCHEMES, frame="integrated", every=int(every_s * sc.imu_rate)) for v in scs}
    base = models["biases"]
    drive(ideal_stream(sc, base.rig, progress=progress, drive=base.drive),
          *(Chain([peaks[v]], models[v].sensors, Navigation(s)) for v, s in scs.items()))
    hist = {v: {name: _rows(p.series(), sc.imu_rate) for name, p in ps.items()} for v, ps in peaks.items()}
    return hist, models


def _rows(series, rate):
    """RunningMax.series rows (epoch, phi(3), v(3), d_N, d_E) as (t, phi(3), v_E, v_N, d_N, d_E)."""
    return np.column_stack([series[:, 0] / rate, series[:, 1:6], series[:, 7:9]])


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

