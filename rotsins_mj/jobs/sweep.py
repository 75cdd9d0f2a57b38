"""``rotsins sweep``: scenario keys over several values, each key swept alone from the scenario
(a one-at-a-time sensitivity study); per key one table and one plot of the maximum errors of every
scheme against the value. Every value of a key of the measurement errors or of the navigation
rides on one physics pass of the scenario, all such keys together; a value of a key that enters
the physics runs its own pass; the passes run in parallel on the local cores. A value that leaves
the scenario as it is (the scenario's own value) is run once for every key that has it."""

import contextlib
import copy
import json
import os
import time
import tomllib
from concurrent.futures import as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from tqdm import tqdm

from . import report
from .. import scenario as scenario_mod
from ..pipeline import feed, error_models, ideal_chunks
from .interrupt import Pool
from .run import RunOutputs, run_resolved
from ..io.atomic import write_text_atomic
from ..io.calibration_file import recorded
from ..nav.schemes import SCHEMES
from ..refusal import UserError
from ..sim.parallel import default_threads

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


#: Keys that do not enter the physics: the measurement errors, the aiding sensors (they read the
#: truth) and the navigation's and the self-alignment's own settings.
NAVIGATION_ONLY = ("errors.gyro.", "errors.accel.", "errors.encoder.", "aiding.", "nav.", "alignment.")


def enters_physics(key):
    """Whether a scenario key changes the simulated motion (and so needs the physics per value)."""
    return not key.startswith(NAVIGATION_ONLY)


def sweep(sc, params, out, seed=0, jobs=None, progress=True, calibration=None):
    """Sweep each (key, values) of ``params`` alone from ``sc``, every distinct scenario a run
    directory under ``out``; write sweep.json, sweep.md and one sweep-<key>.png per key; return
    {key: [summary per value]}. The points of keys that do not enter the physics (NAVIGATION_ONLY)
    share one physics pass of ``sc`` that feeds every point's sensors, schemes and outputs; every
    other point is a pass of its own; the passes run on ``jobs`` processes (one pass alone runs
    here). ``calibration`` (io.calibration_file.Calibration) compensates every point's schemes."""
    keys = [key for key, _ in params]
    for key in keys:
        if keys.count(key) > 1:
            raise UserError(f"--param {key}: given twice (sweep each key once)")
    points = {}                                   # distinct scenario -> (scenario, run directory, physics)
    where = []                                    # per key, the points of its values
    out = Path(out)
    for i, (key, values) in enumerate(params):     # validate every value before any physics
        scs = [with_value(sc, key, v) for v in values]
        where.append([])
        for k, (v, p) in enumerate(zip(values, scs)):
            ident = json.dumps(p.resolved, sort_keys=True, default=str)
            if ident not in points:                 # a value that changes the simulated time needs its own physics
                own = enters_physics(key) or p.n_epochs != sc.n_epochs
                points[ident] = (p, out / f"{i:02d}-{k:02d}-{_label(key, v)}", own)
            where[-1].append(ident)
    out.mkdir(parents=True, exist_ok=True)
    shared = [i for i, (_, _, phys) in points.items() if not phys]
    own = [i for i, (_, _, phys) in points.items() if phys]
    passes = [shared] * bool(shared) + [[i] for i in own]
    results = _passes(sc, passes, points, seed, jobs, progress, calibration)
    summaries = {key: [results[i][0] for i in idents] for (key, _), idents in zip(params, where)}
    pids = {key: [results[i][1] for i in idents] for (key, _), idents in zip(params, where)}
    dirs = {key: [points[i][1].name for i in idents] for (key, _), idents in zip(params, where)}
    _write(out, sc, params, summaries, pids, dirs, len(passes), calibration)
    return summaries


def _label(key, value):
    """A run directory's name for a key's value: the key's last part and the value."""
    return f"{key.split('.')[-1]}={value}".replace("/", "_")


def _passes(sc, passes, points, seed, jobs, progress, calibration=None):
    """Run the passes (each a list of point identities; a shared pass has the navigation-only
    points): {identity: (summary, pid)}. A pass alone has the cores' physics threads; passes
    side by side share the cores out (the bytes are the same either way: sim.parallel)."""
    def job(idents, threads):
        if points[idents[0]][2]:                    # a physics point: its own scenario's pass
            p, d, _ = points[idents[0]]
            return run_resolved, (p.resolved, p.source, d, seed, threads)
        return _one_pass, (sc.resolved, sc.source, [(points[i][0].resolved, points[i][0].source) for i in idents],
                           [points[i][1] for i in idents], seed, threads)
    if len(passes) == 1:
        fn, args = job(passes[0], None)
        return _results(passes[0], fn(*args, progress=progress, calibration=calibration))
    results, futures = {}, {}
    processes = min(jobs or default_threads(), len(passes))
    with Pool(processes) as pool:       # stops its workers on an exception
        for idents in passes:
            fn, args = job(idents, max(1, default_threads() // processes))
            futures[pool.submit(fn, *args, calibration=calibration)] = idents
        try:
            for f in tqdm(as_completed(futures), total=len(futures), unit="pass", desc="sweep", disable=not progress):
                results.update(_results(futures[f], f.result()))
        except BrokenProcessPool:                   # a worker signalled alone, or killed (out of memory)
            raise UserError("a worker process of the sweep stopped before its pass finished; the runs that "
                            "finished are kept, the others are marked incomplete (INCOMPLETE)") from None
    return results


def _results(idents, res):
    """{identity: (summary, pid)} of one pass's result: run_resolved's (summary, pid) or
    _one_pass's ([summaries], pid)."""
    summaries, pid = res
    if isinstance(summaries, dict):
        summaries = [summaries]
    return {i: (s, pid) for i, s in zip(idents, summaries)}


def _one_pass(table, source, point_tables, dirs, seed, threads=None, progress=False, calibration=None):
    """One physics pass of the scenario ``table`` on ``threads`` physics threads, every point (its
    own resolved table, which differs from it only in keys that do not enter the physics) a
    pipeline: ([summaries], pid)."""
    sc = scenario_mod.from_dict(table, source=source)
    pts = [scenario_mod.from_dict(t, source=s) for t, s in point_tables]
    t0 = time.perf_counter()
    with contextlib.ExitStack() as stack:
        runs = [stack.enter_context(RunOutputs(p, d, seed, False, (), playback=False, calibration=calibration))
                for p, d in zip(pts, dirs)]
        feed(ideal_chunks(sc, error_models(sc, seed), threads, progress), *(r.pipeline() for r in runs))
    wall = time.perf_counter() - t0
    summaries = []
    for k, r in enumerate(runs):
        try:
            summaries.append(r.finish(wall))
        except BaseException as exc:              # the points not finished say so too, not "in progress"
            for rest in runs[k + 1:]:
                rest.abandon(exc)
            raise
    return summaries, os.getpid()


def _write(out, sc, params, summaries, pids, dirs, passes, calibration=None):
    """sweep.json (every run's summary and directory), sweep.md (a table per key) and a
    sweep-<key>.png per key."""
    write_text_atomic(out / "sweep.json", json.dumps({
        "scenario": sc.name, "hours": (sc.duration - sc.nav_start) / 3600, "physics_passes": passes,
        **recorded(calibration, sc.unit.seed),
        "params": [{"key": key, "values": values, "runs": summaries[key], "run_dirs": dirs[key], "worker_pids": pids[key]}
                   for key, values in params]}, indent=1))
    fields = {k: (label, unit) for k, label, unit, _ in report.FIELDS}
    md = [f"# Sweep of {sc.name} ({(sc.duration - sc.nav_start) / 3600:g} h): maximum absolute errors, each key alone", "",
          f"{passes} physics pass{'es' if passes > 1 else ''}.", ""]
    for key, values in params:
        table = _table(key, values, summaries[key], fields)
        print(table)
        md += [f"## {key}", "", table, "", f"![{key}]({figure_name(key)})", ""]
        _plot(out / figure_name(key), key, values, summaries[key], fields)
    write_text_atomic(out / "sweep.md", "\n".join(md))


def figure_name(key):
    """The file of a key's figure in a sweep's directory."""
    return f"sweep-{key}.png"


def _table(key, values, summaries, fields):
    schemes = list(summaries[0]["schemes"])
    head = [key] + [f"{name} {fields[f][0]} ({fields[f][1]})" for f in PLOTTED for name in schemes]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for v, s in zip(values, summaries):
        cells = ["—" if s["schemes"][name]["max_abs"][f] is None else f"{s['schemes'][name]['max_abs'][f]:.4g}"
                 for f in PLOTTED for name in schemes]
        lines.append(f"| {v} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _plot(path, key, values, summaries, fields):
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    x = values if numeric else list(range(len(values)))
    fig, axes = report.axes_grid(len(PLOTTED), f"{summaries[0]['scenario']}: maximum errors against {key}", width=7)
    for ax, f in zip(axes, PLOTTED):
        for name in summaries[0]["schemes"]:
            y = [s["schemes"][name]["max_abs"][f] for s in summaries]
            ax.plot(x, [float("nan") if v is None else v for v in y], "o-", label=name, color=SCHEMES[name].colour)
        ax.set_ylabel(f"max {fields[f][0]}\n({fields[f][1]})")
        ax.grid(alpha=0.3)
    report.legend(fig)
    positive = [v for v in values if numeric and v > 0]
    if numeric and min(values) >= 0 and len(positive) > 1 and max(positive) / min(positive) >= 10:
        if min(values) == 0:
            axes[-1].set_xscale("symlog", linthresh=min(positive))
        else:
            axes[-1].set_xscale("log")
    if not numeric:
        axes[-1].set_xticks(x, [str(v) for v in values])
    axes[-1].set_xlabel(f"{key} (as in the scenario file)")
    report.save(fig, path)
