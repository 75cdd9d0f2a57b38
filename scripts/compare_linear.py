"""Nonlinear (physics, every scheme) against the linear error model: the error curves overlay, and
the rotation factor and what remains of it; the comparison itself is rotsins_mj.studies.linear_check.

    python scripts/compare_linear.py [--scenario static-reversal] [--hours 24] [--dual-axis]
                                     [--turntable rotating|parked|both] [--json OUT]
    python scripts/compare_linear.py --turntable-cases [--hours 24] [--dual-axis] [--json OUT]

Prints, per case, scheme and error component of the ``biases`` variant, the maximum of the
nonlinear and linear curves, their ratio and the time of each peak; then the improved scheme's
horizontal position error rotating against parked, nonlinear and linear, and what the z-drift and
the initial errors alone give. With ``--turntable-cases``: the same per case of
linear_check.TURNTABLE_CASES (the angle's and the turntable's errors, each alone and together),
the paper's conventional scheme first. ``--dual-axis`` puts the scenario on the dual-axis model
and its schedule turning both axes (rotsins_mj/studies/dual_axis.toml).
"""

import argparse
import json

from rotsins_mj import scenario, units
from rotsins_mj.studies import DUAL_AXIS
from rotsins_mj.studies.linear_check import COMPONENTS, check, parked, turntable_cases


def print_case(label, name, res):
    for comp in COMPONENTS:
        r = res[comp]
        scale, unit = (units.ARCSEC, "arcsec") if comp.startswith("phi") else (1.0, "m/s" if comp[0] == "v" else "m")
        print(f"  {label:8s} {name:12s} {comp:6s} max {r['max_nonlinear'] / scale:11.4f} vs linear "
              f"{r['max_linear'] / scale:11.4f} {unit:6s} ratio {r['ratio']:.4f}  peak at "
              f"{r['t_peak_nonlinear_h']:6.2f} h vs {r['t_peak_linear_h']:6.2f} h")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="static-reversal")
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--turntable", choices=["rotating", "parked", "both"], default="both")
    ap.add_argument("--turntable-cases", action="store_true")
    ap.add_argument("--dual-axis", action="store_true", help="the dual-axis model, both axes turning")
    ap.add_argument("--json")
    args = ap.parse_args()
    sc0 = scenario.load(args.scenario, hours=args.hours, changes=[DUAL_AXIS] if args.dual_axis else ())
    if args.turntable_cases:
        res = turntable_cases(sc0)
        print(f"{sc0.name}, {args.hours:g} h, turntable cases: {res['wall_s']:.0f} s")
        for case, schemes in res.items():
            if case != "wall_s":
                for name, r in schemes.items():
                    print_case(case[:8], name, r)
                worst = max(abs(r["ratio"] - 1) for rs in schemes.values() for r in rs.values())
                print(f"  {case}: largest deviation of any maximum from the linear model {worst:.2%}")
        if args.json:
            with open(args.json, "w") as f:
                json.dump(res, f, indent=1)
        return
    labels = ["rotating", "parked"] if args.turntable == "both" else [args.turntable]
    out = {"scenario": sc0.name, "hours": args.hours, "cases": {}}
    for label in labels:
        case = out["cases"][label] = check(parked(sc0) if label == "parked" else sc0)
        print(f"{sc0.name} ({label}), {args.hours:g} h: one physics pass, three variants, {case['wall_s']:.0f} s", flush=True)
        for name, res in case["biases"].items():
            print_case(label, name, res)
    if len(labels) == 2:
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
