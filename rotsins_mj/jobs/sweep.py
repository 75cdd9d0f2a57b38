"""``rotsins sweep``: one scenario key over several values, one table and one plot of the maximum
errors of every scheme against the value. A key of the measurement errors or of the navigation
simulates the physics once for all values; a key that enters the physics runs the values in
parallel on the local cores."""

import contextlib
import copy
import json
import multiprocessing
import os
import time
import tomllib
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from tqdm import tqdm

from . import report
from .. import scenario as scenario_mod
from ..pipeline import drive, error_models, ideal_chunks
from .run import RunOutputs, run_resolved
from ..io.atomic import write_text_atomic
from ..nav.schemes import SCHEMES
from ..refusal import UserError

#: Summary keys plotted against the swept value.
PLOTTED = ("heading_arcmin", "vel_east_mps", "vel_north_mps", "pos_nmi")


def parse_param(text):
    """'KEY=V1,V2,...' -> (KEY, [values]); values read as TOML literals (numbers, strings, booleans)."""
    key, sep, vals = text.partition("=")
    if not sep or not key or not vals:
        raise UserError(f"--param {text!r}: expected KEY=V1,V2,..., e.g. "
                        "errors.encoder.harmonics.0.amplitude_arcsec=10,60,600")
    values = []
    for v in vals.split(","):
        try:
            values.append(tomllib.loads(f"v = {v.strip()}")["v"])
        except tomllib.TOMLDecodeError:
            values.append(v.strip())
    return key, values


def with_value(sc, key, value):
    """The scenario with the dotted ``key`` (list items by index) set to ``value``, validated."""
    table = copy.deepcopy(sc.resolved)
    node, parts = table, key.split(".")
    for i, part in enumerate(parts):
        where = ".".join(parts[:i]) or "the scenario"
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise UserError(f"--param {key}: {where} is a list of {len(node)}, index {part!r} is out of range")
            part = int(part)
        elif not isinstance(node, dict) or part not in node:
            allowed = ", ".join(node) if isinstance(node, dict) else "none"
            raise UserError(f"--param {key}: no key {part!r} in {where} (allowed: {allowed})")
        if i == len(parts) - 1:
            node[part] = value
        else:
            node = node[part]
    return scenario_mod.from_dict(table, source=f"--param {key}={value}")


#: Keys that do not enter the physics: the measurement errors and the navigation's own settings.
NAVIGATION_ONLY = ("errors.gyro.", "errors.accel.", "errors.encoder.", "nav.")


def enters_physics(key):
    """Whether a scenario key changes the simulated motion (and so needs the physics per value)."""
    return not key.startswith(NAVIGATION_ONLY)


def sweep(sc, key, values, out, seed=0, jobs=None, progress=True):
    """Run every value of ``key`` (each a run directory under ``out``); write sweep.json, sweep.md
    and sweep.png; return {value: summary} in the order of ``values``. A key that does not enter
    the physics (NAVIGATION_ONLY) is swept on one physics pass that feeds every value's sensors,
    schemes and outputs; any other key runs the values on ``jobs`` processes."""
    points = [with_value(sc, key, v) for v in values]        # validate every value before any physics
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    dirs = [out / f"{k:02d}-{str(v).replace('/', '_')}" for k, v in enumerate(values)]
    if enters_physics(key):
        summaries, pids = _in_processes(points, dirs, seed, jobs or min(len(points), multiprocessing.cpu_count()), key,
                                        progress)
        passes = len(points)
    else:
        summaries, pids, passes = _on_one_pass(sc, points, dirs, seed, progress), [os.getpid()] * len(points), 1
    _write(out, sc, key, values, summaries, pids, passes)
    return dict(zip(map(str, values), summaries))


def _on_one_pass(sc, points, dirs, seed, progress):
    """One physics pass of the base scenario (the key does not change it), every value a chain."""
    t0 = time.perf_counter()
    with contextlib.ExitStack() as stack:
        runs = [stack.enter_context(RunOutputs(p, d, seed, False, (), playback=False)) for p, d in zip(points, dirs)]
        drive(ideal_chunks(sc, error_models(sc, seed), progress=progress), *(r.chain() for r in runs))
    wall = time.perf_counter() - t0
    return [r.finish(wall) for r in runs]


def _in_processes(points, dirs, seed, jobs, key, progress):
    """Each value a whole run on its own process: (summaries, the workers' pids)."""
    results = {}
    with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(run_resolved, p.resolved, p.source, d, seed): k for k, (p, d) in enumerate(zip(points, dirs))}
        try:
            for f in tqdm(as_completed(futures), total=len(futures), unit="run", desc=f"sweep {key}",
                          disable=not progress):
                results[futures[f]] = f.result()
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
    return [results[k][0] for k in range(len(points))], [results[k][1] for k in range(len(points))]


def _write(out, sc, key, values, summaries, pids, passes):
    write_text_atomic(out / "sweep.json", json.dumps({"scenario": sc.name, "key": key, "values": values,
                                                      "physics_passes": passes, "runs": summaries,
                                                      "worker_pids": pids}, indent=1))
    fields = {k: (label, unit) for k, label, unit, _ in report.FIELDS}
    schemes = list(summaries[0]["schemes"])
    head = [key] + [f"{name} {fields[f][0]} ({fields[f][1]})" for f in PLOTTED for name in schemes]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for v, s in zip(values, summaries):
        cells = [f"{s['schemes'][name]['max_abs'][f]:.4g}" for f in PLOTTED for name in schemes]
        lines.append(f"| {v} | " + " | ".join(cells) + " |")
    table = "\n".join(lines)
    print(table)
    write_text_atomic(out / "sweep.md", f"# Sweep of {key} on {sc.name} ({sc.duration / 3600:g} h): maximum absolute "
                                  f"errors\n\n{table}\n\n![sweep](sweep.png)\n")
    _plot(out / "sweep.png", key, values, summaries, fields)


def _plot(path, key, values, summaries, fields):
    import matplotlib
    matplotlib.use("Agg")
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    x = values if numeric else list(range(len(values)))
    fig, axes = report.axes_grid(len(PLOTTED), "Maximum errors against the swept parameter", width=7)
    for ax, f in zip(axes, PLOTTED):
        for name in summaries[0]["schemes"]:
            ax.plot(x, [s["schemes"][name]["max_abs"][f] for s in summaries], "o-", label=name,
                    color=SCHEMES[name].colour)
        ax.set_ylabel(f"max {fields[f][0]}\n({fields[f][1]})")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    if numeric and min(values) > 0 and max(values) / min(values) >= 10:
        axes[-1].set_xscale("log")
    if not numeric:
        axes[-1].set_xticks(x, [str(v) for v in values])
    axes[-1].set_xlabel(f"{key} (as in the scenario file)")
    report.save(fig, path)
