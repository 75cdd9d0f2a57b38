"""The 72 h voyage (issue 31): free inertial, damped and aided navigation on the single-axis model
turning through four positions against the dual-axis model's sixteen, with the linear model's
budget of what remains; the entry point is scripts/voyage.py:

    python scripts/voyage.py [--hours 72] [--out runs/voyage] [--seed 0]

Each voyage (VOYAGES: built-in scenarios with the paper's errors, a speed log and GNSS, the GNSS
out for OUTAGE_S from OUTAGE_AFTER_H into the navigation where the run is that long) is one
physics pass feeding a pipeline per navigation mode (MODES: the scenario's ``[nav] modes`` from
the navigation's start), the improved scheme, each mode after its own self-alignment at the
mooring: the same increments, the same noise. Out of each its maxima (jobs.montecarlo.maxima)
and, for the modes the linear model covers (free inertial and damped: nav.modes), the budget of
what the alignment left (studies.calibrated.residual_budget: the drifts and biases less its
estimates, its attitude error), each term alone. The linear model is the still base's at the
voyage's start (its latitude, no transport rate): on a voyage it is the budget's order, not the
run's prediction; the aided filter it does not model.
"""

import json
import time

from .. import scenario as scenarios
from ..evaluation.track import SchemePeaks
from ..io.atomic import write_text_atomic
from ..jobs.montecarlo import maxima
from ..pipeline import Pipeline, default_navigation, error_models, feed, ideal_chunks
from ..units import NMI
from .calibrated import residual_budget

VOYAGES = {"single-axis, four positions": "voyage-four-position",
           "dual-axis, sixteen positions": "voyage-sixteen-position"}
#: mode label -> the [nav] modes from the navigation's start (empty: free inertial throughout).
MODES = {"free inertial": [],
         "damped (log)": [{"from_h": 0.0, "mode": "horizontal-damping", "reference": "log"}],
         "damped (GNSS velocity)": [{"from_h": 0.0, "mode": "horizontal-damping", "reference": "gnss"}],
         "aided (GNSS)": [{"from_h": 0.0, "mode": "aided", "reference": "gnss"}]}
LINEAR = ("free inertial", "damped (GNSS velocity)")     # the modes the linear budget is given for
SCHEME = "improved"
OUTAGE_AFTER_H, OUTAGE_S = 24.0, 1800.0     # a GNSS outage of half an hour, a day into the navigation


def navigate(sc, modes=MODES, seed=0, threads=None, progress=False):
    """One physics pass of ``sc`` navigated in each of ``modes`` ({label: [nav] modes}), the
    improved scheme: ({label: maxima}, {label: what its self-alignment left, as
    studies.calibrated.residual_budget's ``aligned``, or None}, {label: the mode's scenario}, wall s)."""
    t0 = time.perf_counter()
    variants = {label: sc.updated({"nav": {"schemes": [SCHEME], "modes": m}}) for label, m in modes.items()}
    models = {label: error_models(v, seed) for label, v in variants.items()}
    peaks = {label: SchemePeaks((SCHEME,)) for label in modes}
    navs = {label: default_navigation(v) for label, v in variants.items()}
    feed(ideal_chunks(sc, next(iter(models.values())), threads, progress),
         *(Pipeline([peaks[k]], m.sensors, navs[k], m.compensation) for k, m in models.items()))
    inits = {k: n.initialisers[SCHEME] for k, n in navs.items()}
    aligned = {k: None if sc.alignment is None or i.result is None else (i.end_error, i.gyro_bias, i.accel_bias)
               for k, i in inits.items()}
    return {k: maxima(p)[SCHEME] for k, p in peaks.items()}, aligned, variants, time.perf_counter() - t0


def study(hours=72.0, seed=0, threads=None, progress=False, report=print):
    """Every voyage of VOYAGES ``hours`` long in every mode of MODES: {voyage label: {"scenario",
    "hours", "physics_wall_s", "navigation": {mode: maxima}, "budget": {mode of LINEAR: {term:
    {"pos_m", "vel_mps"}}}}}."""
    out = {}
    for label, name in VOYAGES.items():
        sc = scenarios.load(name, hours=hours)
        if hours * 3600.0 >= OUTAGE_AFTER_H * 3600.0 + OUTAGE_S:
            sc = sc.updated({"aiding": {"gnss": {"outages": [{"start_s": sc.nav_start + OUTAGE_AFTER_H * 3600.0,
                                                              "duration_s": OUTAGE_S}]}}})
        nav, aligned, variants, wall = navigate(sc, seed=seed, threads=threads, progress=progress)
        report(f"{name}: {hours:g} h, physics and navigation {wall:.0f} s")
        models = error_models(sc, seed)
        budget = {m: residual_budget(variants[m], models.sensors, aligned=aligned[m])[0] for m in LINEAR}
        out[label] = {"scenario": name, "hours": hours, "physics_wall_s": wall, "navigation": nav, "budget": budget}
    return out


def markdown(results):
    """The table of results (study's) and, per voyage and linear mode, its budget's three largest terms."""
    lines = ["| voyage | navigation | level max (arcsec) | heading max (arcsec) | velocity max (m/s) | position max (nmi) |",
             "| --- | --- | --- | --- | --- | --- |"]
    for label, r in results.items():
        for mode, m in r["navigation"].items():
            lines.append(f"| {label} | {mode} | {m['level_arcsec']:.1f} | {m['heading_arcsec']:.1f} | "
                         f"{m['vel_mps']:.3f} | {m['pos_m'] / NMI:.3f} |")
    lines += ["", "| voyage | navigation | linear budget of what remains: the largest terms, position max (nmi) |",
              "| --- | --- | --- |"]
    for label, r in results.items():
        for mode, b in r["budget"].items():
            top = sorted(b.items(), key=lambda kv: -kv[1]["pos_m"])[:3]
            lines.append(f"| {label} | {mode} | " + ", ".join(f"{t} {v['pos_m'] / NMI:.3f}" for t, v in top) + " |")
    return "\n".join(lines) + "\n"


def write(out, results):
    """results.json and report.md into the directory ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "results.json", json.dumps(results, indent=1))
    write_text_atomic(out / "report.md", "# The voyage\n\n" + markdown(results))
