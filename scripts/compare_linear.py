"""Nonlinear (physics, both schemes) against the linear error model: the two-schemes issue's
acceptance 2 (error curves overlay) and 3 (the rotation factor and what remains of it).

    python scripts/compare_linear.py [--scenario static-reversal] [--hours 24]
                                     [--turntable rotating|parked|both] [--json OUT]

Each turntable case is one physics pass feeding several error variants, each with only constant
biases and the initial errors (no noise, no scale factors, no rate instability):

- ``biases``: the scenario's gyro and accelerometer biases (acceptance 2, both schemes);
- ``z-drift``: only the rotation-axis (z) gyro drift, the one rotation cannot modulate;
- ``initial``: no sensor error, the initial level and heading errors alone.

Prints, per scheme and error component, the maximum of the nonlinear and linear curves, their
ratio and the time of each peak; then the improved scheme's horizontal position error rotating
against parked, nonlinear and linear. Attitude is compared for the frame each scheme integrates
(improved: the IMU; conventional: s Rz(-alpha), the case as the encoder sees it), so the mount's
deflection, which the linear model does not carry, is not counted.
"""

import argparse
import copy
import json
import time

import numpy as np

from rotsins_mj import scenario, units
from rotsins_mj.evaluate import errors
from rotsins_mj.nav.linear import predict
from rotsins_mj.pipeline import Navigation, error_models, ideal_stream, measure
from rotsins_mj.rotations import quat_about_z, quat_mul

NOISE_AND_SCALE = ["gyro.arw", "accel.vrw", "gyro.scale", "accel.scale", "gyro.quantization",
                   "accel.quantization", "encoder.harmonics", "encoder.noise", "turntable.rate_instability"]
COMPONENTS = ["phi_E", "phi_N", "phi_U", "v_E", "v_N", "d_N", "d_E"]


def variants(sc):
    """{variant: scenario} with the errors of each variant (see the module docstring)."""
    def with_errors(gyro_bias, accel_bias):
        t = copy.deepcopy(sc.resolved)
        t["errors"]["gyro"]["bias_dph"], t["errors"]["accel"]["bias_ug"] = gyro_bias, accel_bias
        return scenario.from_dict(t, source=sc.source)
    g = sc.errors["gyro"]["bias_dph"]
    return {"biases": sc, "z-drift": with_errors([0.0, 0.0, g[2]], [0.0] * 3),
            "initial": with_errors([0.0] * 3, [0.0] * 3)}


def run(sc, every_s=10.0):
    """One physics pass; per variant and scheme, rows (t, phi(3), v_E, v_N, d_N, d_E) every ``every_s``."""
    scs = variants(sc)
    models = {v: error_models(s, 0, NOISE_AND_SCALE) for v, s in scs.items()}
    navs = {v: Navigation(s) for v, s in scs.items()}
    every = int(every_s * sc.imu_rate)
    rows = {v: {"conventional": [], "improved": []} for v in scs}
    base = models["biases"]
    for c in ideal_stream(sc, base.rig, progress=True, drive=base.drive):
        tr = c.truth
        for v in scs:
            for name, o in navs[v].step(measure(c, models[v].sensors)).items():
                keep = (np.arange(o.i0, o.i0 + len(o)) % every) == 0
                if not keep.any():
                    continue
                if name == "improved":
                    q, q_true = o.q_ns, tr.q_ns
                else:
                    q, q_true = o.q_nb, quat_mul(tr.q_ns, quat_about_z(-tr.turntable_angle))
                e = errors(o.i0, q, o.vel_enu, o.lla, tr, q_true)
                t = np.arange(o.i0, o.i0 + len(o))[keep] / sc.imu_rate
                rows[v][name].append(np.column_stack([t, e.att[keep], e.vel[keep, :2], e.pos_ne[keep]]))
    hist = {v: {k: np.concatenate(r) for k, r in rs.items()} for v, rs in rows.items()}
    return hist, models


def compare(sc, h, lin):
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


def print_case(label, name, res):
    for comp in COMPONENTS:
        r = res[comp]
        scale, unit = (units.ARCSEC, "arcsec") if comp.startswith("phi") else (1.0, "m/s" if comp[0] == "v" else "m")
        print(f"  {label:8s} {name:12s} {comp:6s} max {r['max_nonlinear'] / scale:11.4f} vs linear "
              f"{r['max_linear'] / scale:11.4f} {unit:6s} ratio {r['ratio']:.4f}  peak at "
              f"{r['t_peak_nonlinear_h']:6.2f} h vs {r['t_peak_linear_h']:6.2f} h")


def parked(sc):
    t = copy.deepcopy(sc.resolved)
    t["turntable"]["scheme"] = "parked"
    return scenario.from_dict(t, source=sc.source)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="static-reversal")
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--turntable", choices=["rotating", "parked", "both"], default="both")
    ap.add_argument("--json")
    args = ap.parse_args()
    sc0 = scenario.load(args.scenario, hours=args.hours)
    cases = {"rotating": sc0, "parked": parked(sc0)}
    if args.turntable != "both":
        cases = {args.turntable: cases[args.turntable]}
    out = {"scenario": sc0.name, "hours": args.hours, "cases": {}}
    for label, sc in cases.items():
        t0 = time.perf_counter()
        hist, models = run(sc)
        wall = time.perf_counter() - t0
        print(f"{sc.name} ({label}), {args.hours:g} h: one physics pass, three variants, {wall:.0f} s")
        case = out["cases"][label] = {"wall_s": wall}
        for v, hv in hist.items():
            g, a = models[v].sensors.gyro.bias_fixed, models[v].sensors.accel.bias_fixed
            case[v] = {}
            for name, h in hv.items():
                lin, _ = predict(sc, name, g, a, encoder=models[v].resolved["encoder"])
                case[v][name] = compare(sc, h, lin)
                if v == "biases":
                    print_case(label, name, case[v][name])
    if len(cases) == 2:
        c = out["cases"]
        dh = lambda label, v: c[label][v]["improved"]["d_H"]
        nl = dh("parked", "biases")["max_nonlinear"] / dh("rotating", "biases")["max_nonlinear"]
        li = dh("parked", "biases")["max_linear"] / dh("rotating", "biases")["max_linear"]
        out["rotation_factor"] = {"nonlinear": nl, "linear": li, "ratio": nl / li}
        print(f"improved, max horizontal position error: parked {dh('parked', 'biases')['max_nonlinear']:.1f} m, "
              f"rotating {dh('rotating', 'biases')['max_nonlinear']:.1f} m; factor {nl:.3f} (linear {li:.3f}, "
              f"ratio {nl / li:.4f})")
        for v in ("z-drift", "initial"):
            print(f"  rotating, {v} alone: {dh('rotating', v)['max_nonlinear']:.1f} m "
                  f"(linear {dh('rotating', v)['max_linear']:.1f} m)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
