"""``rotsins calibrate``: the model's calibration schedule run through the physics and the
scenario's sensors and unit (the swing table still, or swinging with ``swing``), the
system-level filter over it (rotsins_mj.calibration), the
calibration file written (io.calibration_file) and a report beside it: each estimate against the
value the unit was drawn with (in the filter's frame convention, calibration.filter.canonical),
the filter's 1-sigma against time, and the terms the schedule left at their prior marked
unobservable, never claimed.

The report directory is ``<FILE stem>-report/`` next to the file: estimates.png, sigma.png,
summary.json, summary.md.
"""

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import units
from ..calibration.calibrator import Calibrator, prior
from ..calibration.filter import OBSERVED, STATES, canonical, fields_of, sigma_fields, state_of
from ..calibration.schedule import calibration_scenario
from ..io.atomic import write_text_atomic
from ..io.calibration_file import Calibration, Made, ModelId, UnitId, write
from ..pipeline import Pipeline, error_models, feed, ideal_chunks
from ..refusal import UserError
from ..sensors.compensation import Compensation

#: Per state group (STATES' prefix): label, engineering unit, SI -> unit divisor, the acceptance's
#: budget on the residual in that unit (None: none set).
GROUPS = {
    "eps": ("gyro bias", "deg/h", units.DEG_PER_H, 0.001),
    "nabla": ("accelerometer bias", "micro-g", units.MICRO_G, 3.0),
    "Kg_d": ("gyro scale factor", "ppm", units.PPM, 1.0),
    "Kg_o": ("gyro misalignment", "arcsec", units.ARCSEC, 1.0),
    "Ka_d": ("accelerometer scale factor", "ppm", units.PPM, 5.0),
    "Ka_o": ("accelerometer misalignment", "arcsec", units.ARCSEC, 3.0),
    "ka2": ("accelerometer quadratic term", "micro-g/g^2", units.MICRO_G / units.G0 ** 2, None),
    "r": ("lever arm", "mm", 1e-3, 2.0),
    "tau": ("time skew", "ms", 1e-3, None),
}
PARAMETERS = slice(6, len(STATES))          # the states reported: all but phi and dv


def group_of(name):
    """The GROUPS key of a state's name."""
    head = name.split("_")[0]
    if head in ("Kg", "Ka"):
        tail = name.split("_")[1]
        return f"{head}_{'d' if tail[0] == tail[1] else 'o'}"
    return head


@dataclass
class CalibrationRun:
    """What a calibration produced: the Calibration written, the drawn and estimated state
    vectors (40,), the final and prior 1-sigma, which states were observed, the filter's history,
    the summary (dict) and the wall times (s) of the whole run and of the filter alone."""

    calibration: Calibration
    drawn: np.ndarray
    estimate: np.ndarray
    sigma: np.ndarray
    prior: np.ndarray
    observable: np.ndarray
    history: object
    summary: dict
    wall_s: float
    filter_s: float


def report_dir(out):
    """The report's directory of the calibration file ``out``."""
    out = Path(out)
    return out.with_name(out.stem + "-report")


def _check_out(out, overwrite):
    """Refuse, before any physics, a file or report directory already there (unless overwrite)."""
    for p in (Path(out), report_dir(out)):
        if p.exists() and not overwrite:
            raise UserError(f"{p}: exists; rotsins calibrate does not replace it unless asked (--overwrite)")


def drawn_state(models):
    """The unit as built, in the filter's states and frame convention (40,): the run's realized
    constants (sensors.error_models.SensorErrors.per_run: the typed values plus the unit's draws,
    the accelerometers' true lever arms and skew)."""
    r = models.sensors.per_run()
    Kg, Ka = canonical(r["gyro/matrix"], r["accel/matrix"])
    return state_of({"gyro_matrix": Kg, "accel_matrix": Ka, "gyro_bias": r["gyro/bias_fixed"],
                     "accel_bias": r["accel/bias_fixed"], "accel_quadratic": r["accel/quadratic"],
                     "lever_arms": r["accel/lever_arms"], "time_skew": float(r["accel/time_skew"])})


class _Timed:
    """A consumer that times another's ``add`` (the filter's cost beside the physics')."""

    def __init__(self, inner):
        self.inner, self.seconds = inner, 0.0

    def add(self, navigated):
        t0 = time.process_time()
        self.inner.add(navigated)
        self.seconds += time.process_time() - t0


def run_calibration(scenario, *, seed=0, unit_seed=None, schedule=None, swing=False, threads=None, progress=False):
    """Run the calibration of ``scenario`` (module docstring) without writing anything: returns
    (the calibration scenario, its schedule's path, the ErrorModels, the Calibrator, the filter's
    CPU time (s), the wall time (s))."""
    if unit_seed is not None:
        scenario = scenario.updated({"unit": {"seed": int(unit_seed)}}, source=f"--unit-seed {unit_seed}")
    sc, path = calibration_scenario(scenario, schedule, swing)
    models = error_models(sc, seed)
    cal = Calibrator(sc, models.rig, prior(sc, sc.unit.sheet, models.rig.lever_arms))
    timed = _Timed(cal)
    t0 = time.perf_counter()
    feed(ideal_chunks(sc, models, threads, progress), Pipeline([timed], models.sensors))
    return sc, path, models, cal, timed.seconds, time.perf_counter() - t0


def calibration_of(sc, path, models, cal):
    """The Calibration (io.calibration_file) of a finished Calibrator: the estimates as a
    Compensation (the prior's mean where the schedule did not observe a state:
    SystemCalibration.claimed), their 1-sigma and observed elements per field."""
    f = cal.filter
    obs = sigma_fields(f.observable().astype(float))
    sigma = sigma_fields(f.sigma())
    fixed = {"accel_matrix": np.array([[0, 1, 1], [0, 0, 0], [0, 1, 0]], bool)}   # by the convention: exact
    observable = {k: (np.asarray(v) > 0.5) | fixed.get(k, False) for k, v in obs.items()}
    return Calibration(Compensation(**fields_of(f.claimed())), sigma, observable, ModelId.of(models.rig),
                       UnitId.of(sc.unit), Made(sc.name, path.stem, sc.duration))


def summary(sc, path, drawn, estimate, sigma, prior_sigma, observable, wall_s, filter_s, seed):
    """The summary's content: per parameter state its drawn value, estimate, residual, 1-sigma,
    prior, whether observed and its budget, in engineering units (GROUPS)."""
    rows = []
    for i in range(PARAMETERS.start, PARAMETERS.stop):
        name = STATES[i]
        label, unit, div, budget = GROUPS[group_of(name)]
        res = (estimate[i] - drawn[i]) / div
        rows.append({"state": name, "term": label, "unit": unit, "drawn": drawn[i] / div,
                     "estimate": estimate[i] / div, "residual": res, "sigma": sigma[i] / div,
                     "prior": prior_sigma[i] / div, "observable": bool(observable[i]),
                     "normalized": float(abs(estimate[i] - drawn[i]) / sigma[i]), "budget": budget,
                     "within_budget": None if budget is None or not observable[i] else bool(abs(res) <= budget)})
    return {"scenario": sc.name, "schedule": str(path), "duration_s": sc.duration, "seed": seed,
            "unit_seed": sc.unit.seed, "wall_s": wall_s, "filter_cpu_s": filter_s,
            "unobservable": [r["state"] for r in rows if not r["observable"]], "states": rows}


def _markdown(s):
    """summary.md of a summary."""
    lines = [f"# Calibration of {s['scenario']}", "",
             f"Schedule {s['schedule']}, {s['duration_s'] / 60:.1f} min; run seed {s['seed']}, unit seed "
             f"{s['unit_seed']}; {s['wall_s']:.0f} s wall, the filter {s['filter_cpu_s']:.1f} s CPU.", "",
             "Residual = estimate - drawn (the unit as built, in the filter's frame convention). A term the schedule "
             "left near its prior is UNOBSERVABLE: its estimate is the prior's, not a measurement.", "",
             "| state | term | unit | drawn | estimate | residual | 1-sigma | prior | residual/sigma | budget |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in s["states"]:
        flag = "" if r["observable"] else " UNOBSERVABLE"
        lines.append(f"| {r['state']}{flag} | {r['term']} | {r['unit']} | {r['drawn']:.4g} | {r['estimate']:.4g} | "
                     f"{r['residual']:.3g} | {r['sigma']:.3g} | {r['prior']:.3g} | {r['normalized']:.2f} | "
                     f"{'' if r['budget'] is None else r['budget']} |")
    return "\n".join(lines) + "\n"


def _figures(out, s, history, prior_sigma):
    """estimates.png (residual with its 1-sigma per state, the unobservable greyed) and
    sigma.png (each state's 1-sigma over its prior against time)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = list(dict.fromkeys(group_of(r["state"]) for r in s["states"]))
    fig, axes = plt.subplots(len(groups), 1, figsize=(9, 2.0 * len(groups)), layout="constrained")
    for ax, g in zip(axes, groups):
        rows = [r for r in s["states"] if group_of(r["state"]) == g]
        x = np.arange(len(rows))
        for k, r in enumerate(rows):
            colour = "tab:blue" if r["observable"] else "0.7"
            ax.errorbar(k, r["residual"], yerr=r["sigma"] if r["observable"] else 0.0, fmt="o", color=colour, capsize=3)
            if not r["observable"]:
                ax.annotate("unobservable", (k, r["residual"]), textcoords="offset points", xytext=(4, 4),
                            fontsize=7, color="0.4")
        label, unit, _, budget = GROUPS[g]
        if budget is not None:
            ax.axhspan(-budget, budget, color="tab:green", alpha=0.12, lw=0)
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_xticks(x, [r["state"] for r in rows], fontsize=8)
        ax.set_ylabel(unit)
        ax.set_title(f"{label}: estimate - drawn, 1-sigma bars" + ("" if budget is None else f"; green: budget"),
                     fontsize=9, loc="left")
    fig.savefig(out / "estimates.png", dpi=100)
    plt.close(fig)
    fig, axes = plt.subplots(len(groups), 1, figsize=(9, 1.8 * len(groups)), layout="constrained", sharex=True)
    t = history.t / 60.0
    for ax, g in zip(axes, groups):
        for i in range(PARAMETERS.start, PARAMETERS.stop):
            if group_of(STATES[i]) == g:
                ax.semilogy(t, history.sigma[:, i] / prior_sigma[i], lw=0.9, label=STATES[i])
        ax.axhline(OBSERVED, color="0.5", lw=0.6, ls="--")
        ax.set_ylabel("sigma / prior")
        ax.set_title(f"{GROUPS[g][0]} (above the dashed line at the end: unobservable)", fontsize=9, loc="left")
        ax.legend(fontsize=6, ncol=5, loc="lower left")
    axes[-1].set_xlabel("time, min")
    fig.savefig(out / "sigma.png", dpi=100)
    plt.close(fig)


def calibrate(scenario, out, *, seed=0, unit_seed=None, schedule=None, swing=False, overwrite=False, threads=None,
              progress=True):
    """The command: run, write the calibration file ``out`` and its report (module docstring);
    returns the CalibrationRun. Refusals (one line) come before any physics."""
    _check_out(out, overwrite)
    sc, path, models, cal, filter_s, wall_s = run_calibration(scenario, seed=seed, unit_seed=unit_seed,
                                                             schedule=schedule, swing=swing, threads=threads,
                                                             progress=progress)
    f = cal.filter
    calibration = calibration_of(sc, path, models, cal)
    drawn = drawn_state(models)
    s = summary(sc, path, drawn, f.estimate, f.sigma(), f.prior.sigma, f.observable(), wall_s, filter_s, seed)
    rep = report_dir(out)
    rep.mkdir(parents=True, exist_ok=True)
    history = f.history()
    _figures(rep, s, history, f.prior.sigma)
    write_text_atomic(rep / "summary.json", json.dumps(s, indent=1) + "\n")
    write_text_atomic(rep / "summary.md", _markdown(s))
    write(out, calibration, overwrite=overwrite)
    return CalibrationRun(calibration, drawn, f.estimate, f.sigma(), f.prior.sigma, f.observable(), history, s,
                          wall_s, filter_s)
