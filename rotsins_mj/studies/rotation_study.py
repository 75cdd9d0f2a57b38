"""Rotation schemes compared on the physical swing table (issue "rotation schemes").

Every entry of STUDY is a built-in scenario (its turntable schedule, on the still base or under
the swing), changed where the label says. Per entry one physics pass feeds ``draws`` members:
member i measures with the sensor errors of seed montecarlo.member_seed(seed, i), the same draws
on every entry (the still entries share the paper's simulation's error preset, the swinging ones
its test's), and navigates ``schemes``. Out of each member come its maxima (the Monte Carlo
batch's metrics: level, heading, horizontal velocity and position); over the members their mean
and 95th percentile. Draw 0 is also set beside the linear model (evaluation.linear.predict_track, with
the turntable's realized lag) and its error budget for the improved scheme (evaluation.linear.
error_budget: each term alone, so the largest is what the schedule leaves). Entries run on
``jobs`` processes. Writes OUT/rotation-schemes.json, .md and .png.
"""

import json
import time
from concurrent.futures import as_completed
from pathlib import Path

import numpy as np

from .. import scenario, units
from ..evaluation.track import SchemePeaks, TurntableLag
from ..io.atomic import write_atomic, write_text_atomic
from ..evaluation.linear import error_budget, predict_track
from ..pipeline import default_navigation, error_models, feed, ideal_chunks, Pipeline
from ..jobs.interrupt import Pool
from ..jobs.montecarlo import METRICS, maxima, member_seed
from ..sim.parallel import default_threads
from . import calibrated

PARKED = {"turntable": {"schedule": "parked"}}
#: label: (built-in scenario, its changes). Each starts from the truth with the paper's initial
#: errors (no self-alignment), so that the schedules differ in nothing else.
STUDY = {"still, parked": ("static-four-position", PARKED),
         "still, reversal": ("static-reversal", {}),
         "still, four-position": ("static-four-position", {}),
         "still, eight-position": ("static-eight-position", {}),
         "still, continuous": ("static-continuous", {}),
         "still, dual-axis sixteen-position": ("static-sixteen-position", {}),
         "swing, parked": ("swing-no-rotation", {}),
         "swing, four-position": ("swing-four-position", {}),
         "swing, eight-position": ("swing-eight-position", {}),
         "swing, continuous": ("swing-continuous", {}),
         "swing, dual-axis sixteen-position": ("swing-sixteen-position", {})}
SCHEMES = ("improved",)
OUT = "rotation-schemes"


def entry_scenario(label, hours=None):
    """The scenario of a STUDY entry, ``hours`` long (default its own)."""
    name, changes = STUDY[label]
    sc = scenario.load(name, hours=hours, alignment_hours=0)
    return sc.updated(changes) if changes else sc


def run_entry(label, hours, draws, seed, schemes=SCHEMES):
    """One entry: {"scenario", "wall_s", "members": [{scheme: maxima}] (draws), "linear": {scheme:
    maxima of draw 0's prediction}, "budget": {term: {"pos_m", "vel_mps"}}}."""
    t0 = time.perf_counter()
    sc = entry_scenario(label, hours).updated({"nav": {"schemes": list(schemes)}})
    base = error_models(sc, seed)                       # the physics' own errors (the turntable's)
    models = [error_models(sc, member_seed(seed, i)) for i in range(draws)]
    peaks = [SchemePeaks(schemes) for _ in range(draws)]
    lag = TurntableLag(sc, every=sc.imu_rate)
    pipelines = [Pipeline([p, lag] if i == 0 else [p], m.sensors, default_navigation(sc), m.compensation)
                 for i, (m, p) in enumerate(zip(models, peaks))]
    feed(ideal_chunks(sc, base), *pipelines)
    first = models[0]
    linear = {s: predict_track(sc, s, first.sensors, lag.function()) for s in schemes}
    g = first.sensors.gyro
    budget = error_budget(sc, "improved", g.bias_fixed, first.sensors.accel.bias_fixed, g.spec.matrix - np.eye(3))
    return {"scenario": sc.name, "hours": (sc.duration - sc.nav_start) / units.HOUR, "wall_s": time.perf_counter() - t0,
            "members": [maxima(p) for p in peaks], "linear": {s: _linear_maxima(r) for s, r in linear.items()},
            "budget": {term: {"pos_m": float(np.abs(r[:, 8]).max()), "vel_mps": float(np.abs(r[:, 4:6]).max())}
                       for term, r in budget.items()}}


def _linear_maxima(rows):
    """The Monte Carlo metrics of a linear prediction's Track rows (t, roll, pitch, heading, v_E,
    v_N, d_N, d_E, d_H, phi)."""
    a = np.abs(rows)
    return {"level_arcsec": float(a[:, 1:3].max() / units.ARCSEC), "heading_arcsec": float(a[:, 3].max() / units.ARCSEC),
            "vel_mps": float(a[:, 4:6].max()), "pos_m": float(a[:, 8].max())}


def run_study(out, labels=tuple(STUDY), hours=24.0, draws=20, seed=0, jobs=None, schemes=SCHEMES, report=print):
    """Every entry of ``labels`` on ``jobs`` processes; writes OUT/rotation-schemes.* and returns
    the results {label: run_entry(...) with "stats": {scheme: {metric: {mean, p95}}}}."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    with Pool(jobs or default_threads()) as pool:          # stops its workers on an exception
        futures = {pool.submit(run_entry, label, hours, draws, seed, schemes): label for label in labels}
        for f in as_completed(futures):
            label = futures[f]
            results[label] = r = f.result()
            r["stats"] = _stats(r["members"])
            report(f"{label}: {r['scenario']}, {draws} draws, {r['wall_s']:.0f} s")
    results = {label: results[label] for label in labels}
    write_text_atomic(out / f"{OUT}.json", json.dumps({"seed": seed, "draws": draws, "hours": hours,
                                                        "metrics": METRICS, "entries": results}, indent=1) + "\n")
    write_text_atomic(out / f"{OUT}.md", markdown(results, draws, hours))
    figure(out / f"{OUT}.png", results, schemes[0])
    return results


def _stats(members):
    """{scheme: {metric: {"mean", "p95"}}} over the members' maxima."""
    return {s: {m: {"mean": float(np.mean([e[s][m] for e in members])),
                    "p95": float(np.percentile([e[s][m] for e in members], 95))} for m in METRICS}
            for s in members[0]}


def markdown(results, draws, hours):
    """The table: per entry and scheme, the maxima's mean / 95th percentile over the draws, draw 0
    and its linear prediction, and the budget's largest terms."""
    lines = [f"# Rotation schemes compared: {hours:g} h, {draws} sensor draws each (the same on every schedule)", "",
             "| schedule | scheme | horizontal position (nmi): mean / p95 | draw 0 / linear model | velocity (m/s): "
             "mean / p95 | draw 0 / linear | heading (arcmin): mean / p95 | what remains (linear budget, draw 0) |",
             "|---|---|---|---|---|---|---|---|"]
    for label, r in results.items():
        for s, st in r["stats"].items():
            d0, lin = r["members"][0][s], r["linear"][s]
            top = sorted(r["budget"].items(), key=lambda kv: -kv[1]["pos_m"])[:2]
            remains = "; ".join(f"{t} {v['pos_m'] / units.NMI:.3g} nmi" for t, v in top)
            lines.append(f"| {label} | {s} | {st['pos_m']['mean'] / units.NMI:.3g} / {st['pos_m']['p95'] / units.NMI:.3g} | "
                         f"{d0['pos_m'] / units.NMI:.3g} / {lin['pos_m'] / units.NMI:.3g} | "
                         f"{st['vel_mps']['mean']:.3g} / {st['vel_mps']['p95']:.3g} | {d0['vel_mps']:.3g} / "
                         f"{lin['vel_mps']:.3g} | {st['heading_arcsec']['mean'] / 60:.3g} / "
                         f"{st['heading_arcsec']['p95'] / 60:.3g} | {remains} |")
    return "\n".join(lines) + "\n"


def figure(path, results, scheme):
    """Three panels (position, velocity, heading): per entry the draws, their mean and 95th
    percentile, and draw 0's linear prediction, for ``scheme``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (("pos_m", units.NMI, "max horizontal position (nmi)"), ("vel_mps", 1.0, "max horizontal velocity (m/s)"),
              ("heading_arcsec", 60.0, "max heading error (arcmin)"))
    labels = list(results)
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 9), sharex=True)
    for ax, (m, unit, title) in zip(axes, panels):
        for k, label in enumerate(labels):
            r = results[label]
            v = np.array([e[scheme][m] for e in r["members"]]) / unit
            ax.plot(k + np.linspace(-0.2, 0.2, len(v)), v, "o", ms=3, alpha=0.5, color="C0",
                    label="draws" if k == 0 else None)
            ax.plot(k, r["stats"][scheme][m]["mean"] / unit, "s", color="k", label="mean" if k == 0 else None)
            ax.plot(k, r["stats"][scheme][m]["p95"] / unit, "v", color="C3", label="95th percentile" if k == 0 else None)
            ax.plot(k + 0.3, r["linear"][scheme][m] / unit, "x", color="C2", label="draw 0, linear model" if k == 0 else None)
        ax.set_yscale("log")
        ax.set_ylabel(title, fontsize=8)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7, ncol=4)
    axes[0].set_title(f"rotation schemes, {scheme} scheme: the same sensor draws on every schedule")
    axes[-1].set_xticks(range(len(labels)), labels, rotation=30, ha="right", fontsize=8)
    fig.tight_layout()
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110), keep_suffix=True)
    plt.close(fig)


#: The entries navigated after calibration (issue 30): the schedule whose budget ends at the
#: misalignments and the one whose ends at the rotation axis's scale factor.
CALIBRATED = ("still, four-position", "still, continuous")
CALIBRATED_OUT = "rotation-schemes-calibrated"


def run_calibrated(out, labels=CALIBRATED, hours=24.0, unit_seed=1, threads=None, report=print):
    """Each entry of ``labels`` with a unit drawn at the calibration acceptance's sheet (unit
    ``unit_seed``, studies.calibrated), navigated uncalibrated, after its single-axis calibration
    and after a dual-axis one of the same unit, from the paper's initial errors: one physics pass
    per entry. Writes OUT/rotation-schemes-calibrated.json and .md; returns {label: result}."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cache, results = {}, {}
    for label in labels:                    # written after each entry: a later one's failure keeps it
        sc = calibrated.unit_scenario(entry_scenario(label, hours), unit_seed)
        results[label] = calibrated.study(sc, threads=threads, cache=cache, report=report)
        _write_calibrated(out, results, hours, unit_seed, cache.get("wall_s", 0.0))
    return results


def _write_calibrated(out, results, hours, unit_seed, calibration_wall_s):
    """OUT/rotation-schemes-calibrated.json and .md of run_calibrated's results so far."""
    doc = {"hours": hours, "unit_seed": unit_seed, "calibration_wall_s": calibration_wall_s,
           "entries": results, "falls": {k: calibrated.falls(r) for k, r in results.items()}}
    write_text_atomic(out / f"{CALIBRATED_OUT}.json", json.dumps(doc, indent=1) + "\n")
    md = [f"# Rotation schemes after calibration: {hours:g} h, unit seed {unit_seed}", "", calibrated.markdown(
        [dict(r, scenario=label) for label, r in results.items()])]
    write_text_atomic(out / f"{CALIBRATED_OUT}.md", "\n".join(md))
