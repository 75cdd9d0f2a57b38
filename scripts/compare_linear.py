"""Nonlinear (physics, both schemes) against the linear error model, on a scenario with only
constant biases and the initial errors (no noise): the two-schemes issue's acceptance 2.

    python scripts/compare_linear.py [--scenario static-reversal] [--hours 24] [--parked] [--json OUT]

Prints, per scheme and error component, the maximum of the nonlinear and linear curves, their
ratio and the time of each peak. Attitude is compared for the frame each scheme integrates
(improved: the IMU; conventional: s Rz(-alpha), the case as the encoder sees it), so the mount's
deflection, which the linear model does not carry, is not counted.
"""

import argparse
import json
import time

import numpy as np

from rotsins_mj import scenario, units
from rotsins_mj.evaluate import errors
from rotsins_mj.nav.linear import predict
from rotsins_mj.pipeline import error_models, navigate
from rotsins_mj.rotations import quat_about_z, quat_mul

NOISE_AND_SCALE = ["gyro.arw", "accel.vrw", "gyro.scale", "accel.scale", "gyro.quantization",
                   "accel.quantization", "encoder.harmonics", "encoder.noise", "turntable.rate_instability"]
COMPONENTS = ["phi_E", "phi_N", "phi_U", "v_E", "v_N", "d_N", "d_E"]


def run(sc, every_s=10.0):
    models = error_models(sc, 0, NOISE_AND_SCALE)
    every = int(every_s * sc.imu_rate)
    rows = {"conventional": [], "improved": []}
    for c, outs in navigate(sc, models, progress=True):
        tr = c.ideal.truth
        for name, o in outs.items():
            keep = (np.arange(o.i0, o.i0 + len(o)) % every) == 0
            if not keep.any():
                continue
            if name == "improved":
                q, q_true = o.q_ns, tr.q_ns
            else:
                q, q_true = o.q_nb, quat_mul(tr.q_ns, quat_about_z(-tr.turntable_angle))
            e = errors(o.i0, q, o.vel_enu, o.lla, tr, q_true)
            t = np.arange(o.i0, o.i0 + len(o))[keep] / sc.imu_rate
            rows[name].append(np.column_stack([t, e.att[keep], e.vel[keep, :2], e.pos_ne[keep]]))
    return {k: np.concatenate(v) for k, v in rows.items()}, models


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="static-reversal")
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--parked", action="store_true", help="the same with the turntable parked")
    ap.add_argument("--json")
    args = ap.parse_args()
    sc = scenario.load(args.scenario, hours=args.hours)
    if args.parked:
        sc = scenario.from_dict({**sc.resolved, "turntable": {**sc.resolved["turntable"], "scheme": "parked"}},
                                source=sc.source)
    t0 = time.perf_counter()
    hist, models = run(sc)
    wall = time.perf_counter() - t0
    g, a = models.sensors.gyro.bias_fixed, models.sensors.accel.bias_fixed
    out = {"scenario": sc.name, "parked": args.parked, "hours": args.hours, "wall_s": wall, "schemes": {}}
    print(f"{sc.name}{' (parked)' if args.parked else ''}, {args.hours:g} h: physics + navigation {wall:.0f} s")
    for name, h in hist.items():
        lin, _ = predict(sc, name, g, a, encoder=models.resolved["encoder"])
        k = np.clip(np.searchsorted(lin.t, h[:, 0]), 0, len(lin.t) - 1)
        pred = np.column_stack([lin.phi[k], lin.dv[k], lin.dpos[k]])
        res = {}
        for j, comp in enumerate(COMPONENTS):
            nl, li = np.abs(h[:, 1 + j]), np.abs(pred[:, j])
            res[comp] = {"max_nonlinear": float(nl.max()), "max_linear": float(li.max()),
                         "ratio": float(nl.max() / li.max()),
                         "t_peak_nonlinear_h": float(h[np.argmax(nl), 0] / 3600),
                         "t_peak_linear_h": float(h[np.argmax(li), 0] / 3600)}
            scale = units.ARCSEC if comp.startswith("phi") else 1.0
            r = res[comp]
            print(f"  {name:12s} {comp:6s} max {r['max_nonlinear'] / scale:11.4f} vs linear {r['max_linear'] / scale:11.4f}"
                  f" ({'arcsec' if scale != 1 else 'm/s or m'})  ratio {r['ratio']:.4f}  peak at {r['t_peak_nonlinear_h']:6.2f} h vs {r['t_peak_linear_h']:6.2f} h")
        out["schemes"][name] = res
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
