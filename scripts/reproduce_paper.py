"""Reproduce the seed's results (Zhang et al. 2012) and set our numbers beside what it states.

    python scripts/reproduce_paper.py [--hours 24] [--out runs/paper] [--jobs 2]
                                      [--reuse NAME=RUN_DIR ...]

Runs ``static-reversal`` (its Table 1 and Fig. 4), ``swing-four-position`` (Fig. 7) and
``swing-no-rotation`` (Fig. 8) in parallel on the local cores (``--reuse`` takes a finished run
directory instead, e.g. the README's default run), then writes OUT/report.md with the linear
model's error budget of each run's own drawn errors. The seed's Table 1
is an image without numbers in its text; what its text states is checked claim by claim, and
where our physics disagrees the report says why from the error budget. No parameter is tuned to
the seed's figures.
"""

import argparse
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from rotsins_mj.jobs import report
from rotsins_mj import scenario, units
from rotsins_mj.io.run_dir import RunDir
from rotsins_mj.pipeline import error_models
from rotsins_mj.nav.linear import error_budget
from rotsins_mj.jobs.run import run_resolved

RUNS = {"static-reversal": "Table 1, Fig. 4 (simulation)", "swing-four-position": "Fig. 7 (rotation, swing table)",
        "swing-no-rotation": "Fig. 8 (no rotation, swing table)"}


def claims(s):
    """(the seed's statement, our figure, agrees) for each claim its text makes."""
    rot, park, sim = (s[k]["schemes"] for k in ("swing-four-position", "swing-no-rotation", "static-reversal"))
    pos = lambda x: x["improved"]["max_abs"]["pos_nmi"]
    h = lambda k: f" in {s[k]['hours']:g} h"
    vmax = lambda x: max(x["improved"]["max_abs"]["vel_east_mps"], x["improved"]["max_abs"]["vel_north_mps"])
    imp, conv = sim["improved"]["max_abs"], sim["conventional"]["max_abs"]
    better = [k for k in imp if imp[k] is not None and conv[k] is not None and imp[k] < conv[k] * (1 - 1e-6)]
    return [
        ("Fig. 7: with rotation, north and east velocity errors under 0.6 m/s", f"{vmax(rot):.3f} m/s", vmax(rot) < 0.6),
        ("Fig. 7: with rotation, position error about 0.6 nmi in the day",
         f"{pos(rot):.2f} nmi{h('swing-four-position')}", 0.3 <= pos(rot) <= 1.2),
        ("Fig. 8: without rotation, velocity errors over 2.5 m/s", f"{vmax(park):.3f} m/s", vmax(park) > 2.5),
        ("Fig. 8: without rotation, position error about 38 nmi in the day",
         f"{pos(park):.1f} nmi{h('swing-no-rotation')}", 19 <= pos(park) <= 76),
        ("Table 1: the improved scheme much better than the conventional one (static-reversal)",
         f"improved smaller (beyond 1e-6 relative) in {len(better)} of {len(imp)} maxima; horizontal position {imp['pos_nmi']:.3f} vs "
         f"{conv['pos_nmi']:.3f} nmi", len(better) == len(imp) and imp["pos_nmi"] < 0.5 * conv["pos_nmi"]),
    ]


WHY = """\
## Where we differ, and why (from the error budget above)

- **Improved against conventional.** The seed's conventional scheme resolves the increments with
  the measured angle and removes the rotation the turntable is commanded to make (its section 3):
  the difference between the two angles (the encoder's error, the servo's tracking lag, the rate
  instability) enters the strapdown as a rate. The conventional-encoder scheme removes the
  encoder's own rotation instead: it navigates the frame s Rz(-alpha_m) exactly, so its velocity
  and position equal the improved scheme's but for the resolving's residual, and an encoder error
  only offsets its vehicle attitude, as in the improved scheme (docs/internals.md, "Navigation
  schemes").
- **Position with rotation.** Rotation modulates the horizontal drifts (their term is small in the
  budget) but not the rotation-axis drift: a vertical drift eps_U makes the longitude error grow
  as eps_U tan(L) t, whatever the turntable does: 2.5 nmi in the day for 0.004 deg/h at 30 deg N
  in the budget of static-reversal. The seed's 0.6 nmi a day would need a vertical drift about
  four times smaller than the 0.004 deg/h it quotes and initial errors smaller than its 15 arcsec
  and 1 arcmin (which alone give 1.4 nmi here), as a 4 h self-alignment might.
- **Position without rotation.** The north drift then adds eps_N sec(L) t to the longitude error:
  with drifts of 0.004 deg/h that is the few nmi a day of our parked run (the budget of
  swing-no-rotation); the seed's 38 nmi a day corresponds to drifts about six times larger than
  it quotes for its hardware.
- **Velocity.** The 15 arcsec initial level errors of the seed's simulation settings are not
  consistent with 10 micro-g accelerometer biases (those would level to 2 arcsec), so they excite
  a Schuler oscillation of g phi / omega_s, about 0.6 m/s, from the start; the seed's Fig. 7 starts
  from a self-alignment, which does not. Beyond the linear model (which has no noise), the angle
  random walk, read as 0.001 deg/sqrt(h), walks the attitude by about 18 arcsec (1 sigma) in 24 h,
  and the velocity error grows with it after a few hours (the solid curves leave the dashed ones).
- **Vehicle attitude** holds the shock absorber's deflection under the swing (tens of arcsec),
  which neither scheme can see; `integrated_frame_max_arcsec` in each summary leaves it out.
- **Sizes drawn per run.** The swing-table scenarios draw their turn-on drifts per run (the seed
  given); the seed's hardware is one draw we do not know.
"""


def budget(name, run_dir):
    """The linear model's budget of the improved scheme for the run's own constant errors:
    Markdown rows of each term's maximum velocity and horizontal position error."""
    summ = RunDir(run_dir).summary()
    sc = scenario.load(name, hours=summ["hours"])
    sensors = error_models(sc, summ["seed"], summ.get("off", [])).sensors    # the run's own draw: its seed
    g, a, M = sensors.gyro.bias_fixed, sensors.accel.bias_fixed, sensors.gyro.spec.matrix
    rows = [f"drifts drawn (deg/h): {', '.join(f'{x / units.DEG_PER_H:+.4f}' for x in g)}; accelerometer "
            f"biases (micro-g): {', '.join(f'{x / units.MICRO_G:+.1f}' for x in a)}", "",
            "| term alone (linear model) | max east velocity (m/s) | max north velocity (m/s) | max horizontal position (nmi) |",
            "|---|---|---|---|"]
    for term, tr in error_budget(sc, "improved", g, a, np.diag(M) - 1.0).items():
        m = np.abs(tr[:, 1:]).max(0)
        rows.append(f"| {term} | {m[3]:.3f} | {m[4]:.3f} | {m[7] / units.NMI:.3f} |")
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--out", default="runs/paper")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=multiprocessing.cpu_count())
    ap.add_argument("--reuse", action="append", default=[], metavar="NAME=RUN_DIR")
    args = ap.parse_args()
    out = Path(args.out)
    dirs = {name: out / name for name in RUNS}
    dirs.update({k: Path(v) for k, v in (r.split("=", 1) for r in args.reuse)})
    todo = [n for n in RUNS if not (dirs[n] / "summary.json").exists()]
    with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(run_resolved, scenario.load(n, hours=args.hours).resolved, n, dirs[n], args.seed)
                   for n in todo]
        for n, f in zip(todo, futures):
            f.result()
            print(f"finished {n}")
    s = {n: RunDir(d).summary() for n, d in dirs.items()}
    lines = ["# The seed's results reproduced (Zhang et al. 2012)", "",
             "| the seed states | we get | agrees |", "|---|---|---|"]
    lines += [f"| {c} | {ours} | {'yes' if ok else '**no**'} |" for c, ours, ok in claims(s)]
    lines += ["", "## Maximum errors of the vehicle", ""]
    for n, what in RUNS.items():
        lines += [f"### {n}: the seed's {what}, {s[n]['hours']:g} h", "", report.table([s[n]]), "",
                  "Error budget of the improved scheme:", "", *budget(n, dirs[n]), "",
                  *(f"![{fig}]({Path(dirs[n]).resolve() / (fig + '.png')})" for fig in ("attitude", "velocity", "position")), ""]
    lines.append(WHY)
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.md").write_text("\n".join(lines))
    (out / "claims.json").write_text(json.dumps([{"seed": c, "ours": o, "agrees": bool(ok)} for c, o, ok in claims(s)], indent=1))
    print("\n".join(lines[:9]))
    print(f"wrote {out / 'report.md'}")


if __name__ == "__main__":
    main()
