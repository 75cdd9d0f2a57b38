"""Navigation after calibration (issue 30): one unit as built, navigated with the nominal
compensation (the drawing's lever arms only) and with its turntable calibration, side by side,
with the linear model's error budget of what each leaves.

The unit: the scenario's typed errors (the paper's biases, scale factors) plus manufacturing
errors drawn at the calibration acceptance's data sheet (studies.calibration_draws.SHEET: 10 ppm
scale factors, 10 arcsec misalignments, 5 mm lever arms, 1 ms skew) from ``unit_seed``. Its
calibrations (jobs.calibrate.run_calibration, the API of ``rotsins calibrate``, on a run seed of
their own: another turn-on than the navigation's):

- "single-axis": on the scenario's own model and schedule (the swing table's z turns);
- "dual-axis": the same unit (the same typed errors and draws) calibrated on the dual-axis model
  (static-sixteen-position's site and schedule), its estimates carried to the single-axis model:
  the accelerometers' points as the drawing of the navigated model plus the deviations the
  dual-axis calibration found (the unit's deviation is the unit's; the drawings differ).

What a calibration leaves (evaluation.linear.residual_errors) is in the frame it navigates, s'
(calibration.filter's convention: the three rotations common to both triads absorbed, fixed by
the accelerometers): the budget is taken there (calibration.filter.canonical of the residual
matrices), and the rotation of s' from the site's axes is the budget's term "frame" (an initial
attitude error a self-alignment takes out; from the truth it rings like one). Uncalibrated, the
navigation integrates the site's own axes and the budget is of the raw errors.

The physics: one pass of the scenario feeds a pipeline per compensation (the same increments,
the same noise), the improved scheme; out of each its maxima (jobs.montecarlo.maxima).
"""

import dataclasses
import json
import time

import numpy as np

from .. import scenario as scenarios, units
from ..calibration.filter import canonical
from ..evaluation.linear import error_budget, residual_errors, start_attitude
from ..evaluation.track import SchemePeaks
from ..jobs.calibrate import calibration_of, run_calibration
from ..jobs.montecarlo import maxima
from ..pipeline import default_navigation, error_models, feed, ideal_chunks, Pipeline
from .calibration_draws import SHEET

DUAL_AXIS = "static-sixteen-position"       # the dual-axis model's scenario a unit is calibrated on
UNIT_SEED = 1
CALIBRATION_SEED = 101                      # the calibration's turn-on: not the navigation's
NAV_SEED = 0
#: The budget's terms the calibration acceptance asks to fall 10 x.
MATRIX_TERMS = ("gyro scale", "gyro misalignment", "accel scale", "accel misalignment")
SCHEME = "improved"


def unit_scenario(sc, unit_seed=UNIT_SEED):
    """``sc`` with the acceptance's data sheet as its [unit] table, unit ``unit_seed``."""
    return sc.updated({"unit": dict(SHEET, seed=int(unit_seed))}, source=f"{sc.name} with the acceptance's unit sheet")


def on_dual_axis(sc):
    """The dual-axis model's still scenario carrying ``sc``'s unit: its [unit] table and the
    gyros' and accelerometers' typed errors (the same unit, the same draws)."""
    e = sc.resolved["errors"]
    return scenarios.load(DUAL_AXIS).updated({"unit": sc.resolved["unit"], "errors": {"gyro": e["gyro"], "accel": e["accel"]}},
                                             source=f"{sc.name}'s unit on {DUAL_AXIS}")


def calibrate(sc, seed=CALIBRATION_SEED, threads=None, progress=False):
    """The Calibration (io.calibration_file) of ``sc``'s unit on ``sc``'s model's schedule, and
    the wall time (s)."""
    csc, path, models, cal, _, wall = run_calibration(sc, seed=seed, threads=threads, progress=progress)
    return calibration_of(csc, path, models, cal), wall


def carried(calibration, from_rig, to_rig):
    """A Calibration's compensation carried from the model of rig ``from_rig`` to ``to_rig``:
    the accelerometers' points moved by the difference of the drawings (what it estimated of the
    unit's deviation kept); the rest as estimated."""
    c = calibration.compensation
    return dataclasses.replace(calibration, compensation=dataclasses.replace(
        c, lever_arms=c.lever_arms - from_rig.lever_arms + to_rig.lever_arms))


def observed_only(calibration, nominal):
    """A Calibration whose compensation keeps the estimates of the elements the schedule observed
    and takes the Compensation ``nominal``'s (identity, zero, the drawing's lever arms) for the
    others: a file used with its unobservable terms left out."""
    c = calibration.compensation
    fields = {k: np.where(np.asarray(calibration.observable[k], bool), getattr(c, k), getattr(nominal, k))
              for k in calibration.observable}
    fields["time_skew"] = float(fields["time_skew"])
    return dataclasses.replace(calibration, compensation=dataclasses.replace(c, **fields))


def residual_budget(sc, sensors, compensation=None, aligned=None, step=10.0):
    """The linear budget of what ``compensation`` (None: the nominal one) leaves of the unit's
    constant errors (SensorErrors ``sensors``), the improved scheme: {term: {"pos_m", "vel_mps"}}
    (each term alone, its maxima), and the residuals (gyro bias, accel bias, Kg - I, Ka - I, theta)
    in the frame navigated (module docstring). ``aligned``: (the attitude error a self-alignment
    left (3,) rad, its drift and bias estimates (3,) each, SI) as nav.initial's Aligned gives
    them: the initial term is its error (the frame's offset within it) and the biases are less
    its estimates."""
    g, a, Kg, Ka = residual_errors(sensors, compensation)
    theta = None
    if compensation is not None:
        theta = np.array([-Ka[2, 1], -Ka[0, 2], Ka[0, 1]])
        Kg, Ka = canonical(Kg, Ka)
    phi0 = None
    if aligned is not None:                 # its error against the site's axes, s' off them by theta
        phi0 = np.asarray(aligned[0]) + (0.0 if theta is None else start_attitude(sc) @ theta)
        g, a, theta = g - aligned[1], a - aligned[2], None
    I = np.eye(3)
    rows = error_budget(sc, SCHEME, g, a, Kg - I, phi0=phi0, step=step, accel_scale=Ka - I, frame=theta)
    budget = {term: {"pos_m": float(np.abs(r[:, 8]).max()), "vel_mps": float(np.abs(r[:, 4:6]).max())}
              for term, r in rows.items()}
    return budget, {"gyro_bias": g, "accel_bias": a, "gyro_matrix": Kg - I, "accel_matrix": Ka - I, "frame": theta}


def navigate(sc, calibrations, seed=NAV_SEED, threads=None, progress=False):
    """One physics pass of ``sc`` navigated with each of ``calibrations`` ({label: a Calibration
    or None for the nominal compensation}), the improved scheme: ({label: maxima}, {label: what
    its self-alignment left, as residual_budget's ``aligned``, or None}, wall s)."""
    t0 = time.perf_counter()
    sc = sc.updated({"nav": {"schemes": [SCHEME]}})
    models = {label: error_models(sc, seed, calibration=c) for label, c in calibrations.items()}
    peaks = {label: SchemePeaks((SCHEME,)) for label in calibrations}
    navs = {label: default_navigation(sc) for label in calibrations}
    stream = ideal_chunks(sc, next(iter(models.values())), threads, progress)
    feed(stream,
         *(Pipeline([peaks[k]], m.sensors, navs[k], m.compensation) for k, m in models.items()))
    inits = {k: n.initialisers[SCHEME] for k, n in navs.items()}
    aligned = {k: None if sc.alignment is None or i.result is None else (i.end_error, i.gyro_bias, i.accel_bias)
               for k, i in inits.items()}
    return {k: maxima(p)[SCHEME] for k, p in peaks.items()}, aligned, time.perf_counter() - t0


def unit_key(sc):
    """What a unit's calibration depends on: the model, the [unit] table and the [errors] table."""
    return json.dumps([sc.model_path.stem, sc.resolved["unit"], sc.resolved["errors"]], sort_keys=True)


def calibrations(sc, cache=None, progress=False, report=print):
    """{label: Calibration or None}: "uncalibrated" (None), "single-axis", "single-axis, observed
    only" (observed_only) and "dual-axis" (module docstring) of ``sc``'s unit, the wall times added to ``cache["wall_s"]``; ``cache`` (a dict)
    keeps them per unit_key, so that scenarios of one unit calibrate it once."""
    cache = {} if cache is None else cache
    key = unit_key(sc)
    if key not in cache:
        dual_sc = on_dual_axis(sc)
        single, w1 = calibrate(sc, progress=progress)
        report(f"{sc.name}: single-axis calibration {w1:.0f} s")
        dual, w2 = calibrate(dual_sc, progress=progress)
        report(f"{sc.name}: dual-axis calibration (the same unit) {w2:.0f} s")
        models = error_models(sc, NAV_SEED)
        dual = carried(dual, error_models(dual_sc, NAV_SEED).rig, models.rig)
        cache[key] = {"uncalibrated": None, "single-axis": single,
                      "single-axis, observed only": observed_only(single, models.compensation), "dual-axis": dual}
        cache["wall_s"] = cache.get("wall_s", 0.0) + w1 + w2
    return cache[key]


def study(sc, physics=True, threads=None, progress=False, cache=None, report=print):
    """The unit of scenario ``sc`` (unit_scenario's) navigated uncalibrated and with each of its
    calibrations (calibrations()): the budgets of what each leaves and, with ``physics``, the
    maxima of one pass navigated every way (a self-alignment's result then in the budget).
    Returns {"scenario", "hours", "unit_seed",
    "budget": {label: {term: {"pos_m", "vel_mps"}}}, "residuals": {label: ...}, "navigation":
    {label: maxima}, "physics_wall_s" and "alignment" (with physics: per label what the self-
    alignment left against the site's axes, and its estimates, or None), "unobservable": {label: {field: the flat
    indices of its elements the schedule left at the prior}}}."""
    cals = calibrations(sc, cache, progress, report)
    models = error_models(sc, NAV_SEED)
    out = {"scenario": sc.name, "hours": (sc.duration - sc.nav_start) / units.HOUR, "unit_seed": sc.unit.seed,
           "budget": {}, "residuals": {}, "unobservable": {}}
    aligned = dict.fromkeys(cals)
    if physics:
        out["navigation"], aligned, out["physics_wall_s"] = navigate(sc, cals, threads=threads, progress=progress)
        report(f"{sc.name}: physics {out['physics_wall_s']:.0f} s")
        out["alignment"] = {k: None if v is None else {"phi_arcsec": (np.asarray(v[0]) / units.ARCSEC).tolist(),
                                                       "gyro_bias_dph": (np.asarray(v[1]) / units.DEG_PER_H).tolist(),
                                                       "accel_bias_ug": (np.asarray(v[2]) / units.MICRO_G).tolist()}
                            for k, v in aligned.items()}
    for label, c in cals.items():
        out["budget"][label], res = residual_budget(sc, models.sensors, None if c is None else c.compensation,
                                                    aligned[label])
        out["residuals"][label] = {k: None if v is None else np.asarray(v).tolist() for k, v in res.items()}
        if c is not None:
            out["unobservable"][label] = {k: np.flatnonzero(~np.asarray(v, bool)).tolist()    # flat (row-major)
                                          for k, v in c.observable.items() if not np.all(v)}
    return out


FLOOR_M = 1.0          # a budget term below this (m in a day) is nothing to fall from


def falls(result, terms=MATRIX_TERMS, floor_m=FLOOR_M):
    """Per term of ``terms`` that the uncalibrated budget holds above ``floor_m`` (the
    accelerometers' scale factors on a still level base with the height held hold nothing) and
    per calibration: the uncalibrated budget's position maximum over the calibrated one's."""
    b = result["budget"]
    seen = [t for t in terms if b["uncalibrated"].get(t, {"pos_m": 0.0})["pos_m"] > floor_m]
    return {label: {t: b["uncalibrated"][t]["pos_m"] / max(b[label].get(t, {"pos_m": 0.0})["pos_m"], 1e-300)
                    for t in seen} for label in b if label != "uncalibrated"}


#: A calibration field's element names (calibration.filter.STATES' names), by flat index.
_NAMES = {"gyro_matrix": "Kg_{}{}", "accel_matrix": "Ka_{}{}", "lever_arms": "r_{}{}", "gyro_bias": "eps_{}",
          "accel_bias": "nabla_{}", "accel_quadratic": "ka2_{}", "time_skew": "tau"}


def element_names(unobservable):
    """The names of a study's "unobservable" entry ({field: flat indices}), e.g. Kg_zx, eps_z."""
    out = []
    for field, flat in unobservable.items():
        pattern = _NAMES[field]
        out += [pattern.format(*(("xyz"[i // 3], "xyz"[i % 3]) if "{}{}" in pattern else ("xyz"[i],))) for i in flat]
    return out


def markdown(results):
    """The tables: per scenario the budget's terms (nmi) uncalibrated and with each calibration,
    and the physics' maxima."""
    lines = []
    for r in results:
        labels = list(r["budget"])
        terms = list(dict.fromkeys(t for b in r["budget"].values() for t in b))
        lines += [f"### {r['scenario']}: {r['hours']:g} h, unit seed {r['unit_seed']}", "",
                  "| budget term (linear model, max horizontal position, nmi) | " + " | ".join(labels) + " |",
                  "|---|" + "---:|" * len(labels)]
        for t in terms:
            cells = [f"{r['budget'][k][t]['pos_m'] / units.NMI:.3g}" if t in r["budget"][k] else "" for k in labels]
            lines.append(f"| {t} | " + " | ".join(cells) + " |")
        if "navigation" in r:
            nav = r["navigation"]
            lines += ["", "| physics, improved scheme | " + " | ".join(nav) + " |", "|---|" + "---:|" * len(nav),
                      "| max horizontal position (nmi) | " + " | ".join(f"{m['pos_m'] / units.NMI:.3f}" for m in nav.values()) + " |",
                      "| max horizontal velocity (m/s) | " + " | ".join(f"{m['vel_mps']:.3f}" for m in nav.values()) + " |",
                      "| max heading (arcmin) | " + " | ".join(f"{m['heading_arcsec'] / 60:.3f}" for m in nav.values()) + " |"]
        lines.append("")
    return "\n".join(lines)
