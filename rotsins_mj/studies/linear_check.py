"""The nonlinear chain (physics, every scheme) against the linear error model, on a scenario
with only constant biases and the initial errors (no noise, no scale factors, no rate
instability).

Each turntable case is one physics pass feeding several error variants, each a pipeline of the
driver with its own sensors and navigation:

- ``biases``: the scenario's gyro and accelerometer biases;
- ``z-drift``: only the rotation-axis (z) gyro drift, the one rotation cannot modulate;
- ``initial``: no sensor error, the initial level and heading errors alone.

Every variant starts with the scenario's initial errors.

:func:`turntable_cases` checks the paper's conventional scheme (the commanded rotation removed)
against its model with the angle's and the turntable's own errors, case by case (TURNTABLE_CASES:
an encoder offset, a once-per-revolution harmonic at two phases, a rate instability, all
together), on the scenario's constant biases; the linear model takes the turntable's realized
lag from the truth (evaluation.track.TurntableLag), what the servo and the rate instability made.

Attitude is compared for the frame each scheme integrates (Scheme.integrated_frame), so the
mount's deflection, which the linear model does not carry, is not counted.
"""

import copy
import time

import numpy as np

from ..evaluation.track import SchemePeaks, TurntableLag
from ..evaluation.linear import predict
from ..nav.schemes import SCHEMES
from ..pipeline import default_navigation, error_models, feed, Pipeline
from ..scenario import from_dict
from ..sim.sequential import ideal_stream

NOISE_AND_SCALE = ["gyro.arw", "accel.vrw", "gyro.scale", "accel.scale", "gyro.quantization",
                   "accel.quantization", "encoder.harmonics", "encoder.noise", "turntable.rate_instability"]
#: What turntable_cases switch off: the sensors' noise and scale factors, the encoder's noise.
TURNTABLE_OFF = [t for t in NOISE_AND_SCALE if t.startswith(("gyro.", "accel."))] + ["encoder.noise"]
COMPONENTS = ["phi_E", "phi_N", "phi_U", "v_E", "v_N", "d_N", "d_E"]


def _from_initial_errors(sc):
    """The scenario started from its [nav] initial errors, a self-alignment taken out."""
    table = copy.deepcopy(sc.resolved)
    table.pop("alignment", None)
    return from_dict(table, source=sc.source)


def variants(sc):
    """{variant: scenario} with the errors of each variant (see the module docstring)."""
    def with_errors(gyro_bias, accel_bias):
        return sc.updated({"errors": {"gyro": {"bias_dph": gyro_bias}, "accel": {"bias_ug": accel_bias}}})
    g = sc.errors["gyro"]["bias_dph"]
    return {"biases": sc, "z-drift": with_errors([0.0, 0.0, g[2]], [0.0] * 3),
            "initial": with_errors([0.0] * 3, [0.0] * 3)}


def run(sc, every_s=10.0, progress=True, scs=None, off=NOISE_AND_SCALE):
    """One physics pass (the physics of the first variant); per variant and scheme, rows
    (t, phi(3), v_E, v_N, d_N, d_E) every ``every_s``. Returns (rows, the variants' ErrorModels,
    the turntable's lag function). ``scs``: {variant: scenario}, default variants(sc). The
    scenarios start from their initial errors: a self-alignment is taken out."""
    sc = _from_initial_errors(sc)
    scs = variants(sc) if scs is None else {k: _from_initial_errors(v) for k, v in scs.items()}
    models = {v: error_models(s, 0, off) for v, s in scs.items()}
    peaks = {v: SchemePeaks(SCHEMES, frame="integrated", every=int(every_s * sc.imu_rate)) for v in scs}
    lag = TurntableLag(sc, every=sc.imu_rate)
    first = next(iter(scs))
    base = models[first]
    feed(ideal_stream(scs[first], base.rig, progress=progress, drive=base.drive, seed=base.seed),
          *(Pipeline([peaks[v], lag] if v == first else [peaks[v]], models[v].sensors, default_navigation(s),
                     models[v].compensation) for v, s in scs.items()))
    hist = {v: {name: _rows(p.series(), sc.imu_rate) for name, p in ps.items()} for v, ps in peaks.items()}
    return hist, models, lag.function()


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
    return sc.updated({"turntable": {"schedule": "parked"}})


def check(sc, every_s=10.0, progress=True):
    """One case: {"wall_s", variant: {scheme: compare(...)}} for the scenario ``sc``."""
    t0 = time.perf_counter()
    hist, models, lag = run(sc, every_s, progress)
    return {"wall_s": time.perf_counter() - t0, **_compared(sc, hist, models, lag)}


def _compared(sc, hist, models, lag):
    """{variant: {scheme: compare(...)}} of the rows ``hist`` against each variant's prediction."""
    out = {}
    for v, hv in hist.items():
        gyro, accel = models[v].sensors.gyro, models[v].sensors.accel
        g, a, M = gyro.bias_fixed, accel.bias_fixed, gyro.spec.matrix - np.eye(3)
        out[v] = {name: compare(h, predict(sc, name, g, a, M, encoder=models[v].sensors.encoder, lag=lag,
                                           accel_scale=accel.spec.matrix - np.eye(3))[0])
                  for name, h in hv.items()}
    return out


def _encoder(offset=0.0, phases=()):
    return {"offset_arcsec": offset, "harmonics": [{"order": 1, "amplitude_arcsec": 60.0, "phase_deg": p} for p in phases]}


#: The cases of the paper's conventional scheme's check: (the [errors] changes, the turntable's
#: rate instability in deg/s, a physics setting): an encoder offset of 60 arcsec, a 60 arcsec
#: once-per-revolution harmonic at phase 0 and at 90 deg, a rate instability of 0.0002 deg/s, and
#: all of them together (the two harmonics add to one of 85 arcsec at 45 deg).
TURNTABLE_CASES = {"offset": (_encoder(60.0), 0.0), "harmonic 0 deg": (_encoder(0.0, [0.0]), 0.0),
                   "harmonic 90 deg": (_encoder(0.0, [90.0]), 0.0), "rate instability": (_encoder(), 0.0002),
                   "all": (_encoder(60.0, [0.0, 90.0]), 0.0002)}


def turntable_cases(sc, every_s=10.0, progress=True):
    """The TURNTABLE_CASES on ``sc`` (its constant biases and initial errors; no noise, no scale
    factors): one physics pass per rate instability; {"wall_s", case: {scheme: compare(...)}}."""
    t0 = time.perf_counter()
    out = {}
    for rate in sorted({r for _, r in TURNTABLE_CASES.values()}):
        scs = {name: sc.updated({"errors": {"encoder": enc, "turntable": {"rate_instability_dps": r}}})
               for name, (enc, r) in TURNTABLE_CASES.items() if r == rate}
        hist, models, lag = run(sc, every_s, progress, scs, TURNTABLE_OFF)
        out.update(_compared(sc, hist, models, lag))
    return {"wall_s": time.perf_counter() - t0, **{name: out[name] for name in TURNTABLE_CASES}}


#: The gyro triad's error matrix cases: the rotation axis's scale factor (10 ppm), and the
#: horizontal gyros misaligned toward it (10 arcsec each, xz and yz), which sense the rotation rate.
GYRO_MATRIX_CASES = {"z scale factor": {"scale_ppm": [0.0, 0.0, 10.0]},
                     "x, y toward z": {"misalignment_arcsec": [0.0, 10.0, 0.0, 10.0, 0.0, 0.0]}}


def gyro_matrix_cases(sc, every_s=10.0, progress=True):
    """The GYRO_MATRIX_CASES on ``sc`` (its constant biases and initial errors, no noise): one
    physics pass; {"wall_s", case: {scheme: compare(...)}}."""
    t0 = time.perf_counter()
    scs = {name: sc.updated({"errors": {"gyro": change}}) for name, change in GYRO_MATRIX_CASES.items()}
    hist, models, lag = run(sc, every_s, progress, scs, [t for t in NOISE_AND_SCALE if t != "gyro.scale"])
    return {"wall_s": time.perf_counter() - t0, **_compared(sc, hist, models, lag)}


#: The accelerometer triad's error matrix: the horizontal accelerometers misaligned toward z (they
#: read gravity: a tilt the turntable turns; on a still level base the only misalignment that acts).
ACCEL_MATRIX_CASES = {"x, y toward z": {"misalignment_arcsec": [0.0, 10.0, 0.0, 10.0, 0.0, 0.0]}}


def accel_matrix_cases(sc, every_s=10.0, progress=True):
    """The ACCEL_MATRIX_CASES on ``sc`` (its constant biases and initial errors, no noise, no
    scale factors): one physics pass; {"wall_s", case: {scheme: compare(...)}}."""
    t0 = time.perf_counter()
    scs = {name: sc.updated({"errors": {"accel": change}}) for name, change in ACCEL_MATRIX_CASES.items()}
    hist, models, lag = run(sc, every_s, progress, scs)
    return {"wall_s": time.perf_counter() - t0, **_compared(sc, hist, models, lag)}


#: The paper's constant biases on every axis (the rotation schemes' acceptance), nothing else.
PAPER_BIASES = {"errors": {"gyro": {"bias_dph": [0.004] * 3, "turnon_dph": 0.0},
                          "accel": {"bias_ug": [10.0] * 3, "turnon_ug": 0.0}},
               "nav": {"initial_level_arcsec": 0.0, "initial_heading_arcmin": 0.0}}


def paper_biases_case(sc, every_s=10.0, progress=True):
    """``sc`` with PAPER_BIASES only (no noise, scale factors, encoder or turntable errors, no
    initial error): {"wall_s", scheme: compare(...)} of one physics pass."""
    t0 = time.perf_counter()
    case = sc.updated(PAPER_BIASES)
    hist, models, lag = run(case, every_s, progress, {"biases": case})
    return {"wall_s": time.perf_counter() - t0, **_compared(case, hist, models, lag)["biases"]}
