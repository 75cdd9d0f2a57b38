"""Monte Carlo batches: N datasets that share one truth, each with its own error realization.

``rotsins dataset SCENARIO --monte-carlo N --out DIR``:

- ``DIR/truth.h5``: the physics, run once, with the errors that enter it (turntable rate
  instability, axis wobble) drawn from the base seed and every measurement error off; a dataset of
  the ordinary format whose /imu equals /imu_ideal.
- ``DIR/member-NNNN.h5``: member i replays truth.h5's ideal stream chunk by chunk through its own
  SensorErrors (seed :func:`member_seed` (base, i)) and, with ``nav``, every navigation scheme.
  With ``vary_physics`` there is no truth.h5: each member runs the physics with its own seed.
- ``DIR/index.json``: the batch's parameters, and per member its file, seeds, sha256 and (with
  ``nav``) its maximum errors; rewritten (.part, renamed) after every member that finishes.
- with ``nav``: ``DIR/summary.md``, ``summary.json``, ``summary.png``: mean, standard deviation and
  95th percentile over the members of each scheme's maximum errors.

Members run in parallel on a local process pool, or as Dask tasks (``scheduler`` address, or a
LocalCluster of ``dask_workers``), each retried on failure without losing the others. A rerun
into the same DIR resumes: a member whose file's sha256 matches the index is not redone.
"""

import contextlib
import hashlib
import json
import shutil
import time
from concurrent.futures import FIRST_COMPLETED, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .. import units
from ..chunks import CHUNK_EPOCHS
from ..evaluation.track import SchemePeaks
from ..io import open_dataset
from ..io.atomic import write_atomic, write_text_atomic
from ..io.calibration_file import recorded_attrs
from ..io.dataset_writer import DatasetWriter, scenario_bytes
from ..io.streamed_h5 import check_free
from ..pipeline import default_navigation, error_models, feed, ideal_chunks, Pipeline
from ..refusal import UserError
from ..sensors.error_models import TERMS
from ..sim.parallel import default_threads
from .cluster import LOCAL, Cluster, message
from .interrupt import Pool

INDEX = "index.json"
TRUTH = "truth.h5"
RETRIES = 2                                         # extra attempts of a failing member
_SENSOR_TERMS = tuple(t for t in TERMS if not t.startswith("turntable."))
METRICS = {"level_arcsec": "max level (tilt) error, arcsec", "heading_arcsec": "max heading error, arcsec",
            "vel_mps": "max horizontal velocity error, m/s", "pos_m": "max horizontal position error, m"}


def member_seed(base_seed, index):
    """Member ``index``'s seed: 63 bits of numpy's SeedSequence(base_seed) spawned child ``index``."""
    ss = np.random.SeedSequence(int(base_seed), spawn_key=(int(index),))
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


@dataclass(frozen=True)
class Batch:
    """What defines a batch (a rerun into the same directory must match it)."""

    scenario_toml: str
    base_seed: int
    off: tuple
    nav: bool
    vary_physics: bool
    calibration: str | None = None                  # the calibration file's sha256, None: nominal


@dataclass(frozen=True)
class Member:
    """One member's job: everything a worker needs (picklable)."""

    index: int
    seed: int
    physics_seed: int
    path: str
    truth: str | None                               # the shared truth file, or None: own physics
    calibration: object = None                      # the io.calibration_file.Calibration, or None


def run_batch(scenario, out, n, base_seed=0, off=(), nav=False, vary_physics=False, scheduler=None,
              dask_workers=None, workers=None, report=print, calibration=None):
    """Make (or complete) the batch of ``n`` members in directory ``out``; returns the index dict.
    ``calibration`` (io.calibration_file.Calibration) compensates every member's schemes.
    Raises UserError if a member still fails after its retries (the others are kept)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: --out is a file; a Monte Carlo batch needs a directory")
    batch = Batch(scenario.to_toml(), int(base_seed), tuple(sorted(off)), bool(nav), bool(vary_physics),
                  None if calibration is None else calibration.sha256)
    index = _load_index(out, batch)
    done_files = sum((out / m["file"]).stat().st_size for m in index["members"] if (out / m["file"]).is_file())
    member = scenario_bytes(scenario, scenario.schemes if nav else ())
    check_free(out, (n + (0 if vary_physics else 1)) * member - done_files)          # what is left to write
    made = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{out}: cannot create the batch directory ({exc.strerror})") from None
    if scheduler or dask_workers:
        pool = (_DaskPool(out, scheduler, "--scheduler", made) if scheduler else
                _DaskPool(out, f"{LOCAL}{_capped(dask_workers, n, report)}", "--workers", made))
    else:
        pool = _LocalPool(out, workers or default_threads())
    with pool:
        truth = None
        if not vary_physics:
            truth = out / TRUTH
            if not _verified(truth, index["truth"]):
                report(f"physics: {scenario.name}, {scenario.duration / 3600:g} h, once for all members -> {truth}")
                index["truth"] = pool.run_one(make_truth, scenario, batch, str(truth))
                _save_index(out, index)
        done = {m["index"]: m for m in index["members"] if _verified(out / m["file"], m)}
        seeds = {i: member_seed(base_seed, i) for i in range(n) if i not in done}
        jobs = [Member(i, s, s if vary_physics else int(base_seed), str(out / _name(i)),
                       None if truth is None else str(truth), calibration) for i, s in seeds.items()]
        if done:
            report(f"resuming: {len(done)} member(s) complete (checksums verified), {len(jobs)} to make")
        failed = index["failed"] = {}
        t0 = time.perf_counter()
        for job, result, err in pool.map(make_member, scenario, batch, jobs):
            if err is None:
                done[job.index] = result
                report(f"member {job.index}: {Path(job.path).name} sha256 {result['sha256'][:12]} "
                       f"({len(done)}/{n}, {time.perf_counter() - t0:.1f} s)")
            else:
                failed[str(job.index)] = err
                report(f"member {job.index} failed after {RETRIES} retries: {err}")
            index["members"] = [done[i] for i in sorted(done)]
            _save_index(out, index)
    if nav and any(i < n for i in done):
        write_summary(out, [done[i] for i in sorted(done) if i < n], n)
    if failed:
        raise UserError(f"{out}: {len(failed)} of {n} members failed (members {sorted(map(int, failed))}; "
                        f"see {INDEX}); rerun the same command to make them")
    return index


def _name(i):
    return f"member-{i:04d}.h5"


def make_truth(scenario, batch, path):
    """The shared truth: physics with the base seed's turntable errors, measurement errors off."""
    models = error_models(scenario, batch.base_seed, list(batch.off) + list(_SENSOR_TERMS))
    attrs = {"mc_base_seed": batch.base_seed, "physics_seed": batch.base_seed}
    with DatasetWriter(path, scenario, batch.base_seed, models, attrs=attrs) as w:
        feed(ideal_chunks(scenario, models), Pipeline([w], models.sensors))
    return {"file": Path(path).name, "sha256": sha256(path), "physics_seed": batch.base_seed}


def make_member(scenario, batch, job):
    """Write one member file; returns its index entry (file, seeds, sha256, maxima with nav)."""
    schemes = scenario.schemes if batch.nav else ()
    attrs = {"mc_index": job.index, "mc_base_seed": batch.base_seed, "physics_seed": job.physics_seed,
             **(recorded_attrs(job.calibration) if schemes else {})}
    # the physics' part unused with a truth
    models = error_models(scenario, job.seed, list(batch.off), job.calibration if schemes else None)
    peaks = SchemePeaks(schemes)
    with contextlib.ExitStack() as stack:
        if job.truth is None:
            producer = ideal_chunks(scenario, models, threads=1)    # members run side by side on the cores
        else:
            producer = stack.enter_context(open_dataset(job.truth)).ideal_chunks(CHUNK_EPOCHS)
        w = stack.enter_context(DatasetWriter(job.path, scenario, job.seed, models, schemes=schemes, attrs=attrs))
        feed(producer, Pipeline([w, peaks], models.sensors, default_navigation(scenario, schemes) if schemes else None,
                                models.compensation))
    entry = {"index": job.index, "file": Path(job.path).name, "seed": job.seed, "physics_seed": job.physics_seed,
             "sha256": sha256(job.path)}
    if schemes:
        entry["maxima"] = maxima(peaks)
    return entry


def maxima(peaks):
    """{scheme: {metric of METRICS: value}} of a SchemePeaks."""
    return {s: {"level_arcsec": float(p.att[:2].max() / units.ARCSEC), "heading_arcsec": float(p.att[2] / units.ARCSEC),
                "vel_mps": float(p.vel[:2].max()), "pos_m": float(p.pos_h)} for s, p in peaks.items()}


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(1 << 22):
            h.update(block)
    return h.hexdigest()


def _verified(path, entry):
    """A file is complete when the index has its checksum and the file still matches it."""
    return bool(entry) and Path(path).is_file() and sha256(path) == entry.get("sha256")


def _load_index(out, batch):
    """The directory's index (checked to be the same batch), or a new one."""
    p = out / INDEX
    if not p.is_file():
        return {"batch": asdict(batch) | {"off": list(batch.off)}, "truth": None, "members": [], "failed": {}}
    try:
        index = json.loads(p.read_text())
        old = index["batch"]
    except (json.JSONDecodeError, KeyError, TypeError):
        raise UserError(f"{p}: not a Monte Carlo index (broken JSON or no 'batch'); use another --out") from None
    new = asdict(batch) | {"off": list(batch.off)}
    diff = [k for k in new if old.get(k) != new[k]]
    if diff:
        raise UserError(f"{out}: holds a batch with other {', '.join(diff)}; rerun with the same scenario, "
                        f"--hours, --unit-seed, --seed, --off, --nav, --vary-physics and --calibration, or use "
                        "another --out")
    return index


def _save_index(out, index):
    write_text_atomic(out / INDEX, json.dumps(index, indent=1) + "\n")


# -- execution: a local process pool or Dask ------------------------------------------------------

def _capped(workers, n, report):
    """A local Dask cluster's size: ``workers`` (None: no local cluster) at most the cores and the
    ``n`` members, said in one line when capped."""
    cap = min(default_threads(), n)
    if workers is not None and workers > cap:
        report(f"--workers {workers}: {cap} Dask workers ({default_threads()} cores, {n} members)")
        return cap
    return workers


def _drop_partial(out):
    """Remove the batch's files left half-written by workers that were stopped (a rerun makes them)."""
    for p in out.glob("*.h5.part"):
        p.unlink(missing_ok=True)


class _LocalPool:
    """Members on local processes (interrupt.Pool: they stop with the command); a failing member
    is resubmitted up to RETRIES times (not for a user mistake, nor once the pool is broken: a
    worker process killed; the members finished before are kept and a rerun makes the rest)."""

    def __init__(self, out, workers):
        self.out, self.workers = out, workers

    def __enter__(self):
        self.ex = Pool(self.workers)
        return self

    def __exit__(self, *exc):
        self.ex.__exit__(*exc)
        if exc[0] is not None:
            _drop_partial(self.out)
        return False

    def run_one(self, fn, *args):
        return fn(*args)                            # in this process: nothing to wait for

    def map(self, fn, scenario, batch, jobs):
        """Yield (job, result, error message or None) as members finish."""
        tries = {}
        pending = {self.ex.submit(fn, scenario, batch, j): j for j in jobs}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                job = pending.pop(f)
                exc = f.exception()
                if exc is None:
                    yield job, f.result(), None
                elif tries.get(job.index, 0) < RETRIES and not isinstance(exc, (UserError, BrokenProcessPool)):
                    tries[job.index] = tries.get(job.index, 0) + 1
                    pending[self.ex.submit(fn, scenario, batch, job)] = job
                else:
                    yield job, None, message(exc)


class _DaskPool:
    """Members as Dask tasks on the cluster of ``address`` (jobs.cluster: a scheduler, or
    ``local:N`` processes that this pool starts and stops), its logging in DASK_LOG in ``out``.
    Dask retries a failing task RETRIES times. On an exception (an interrupt) the tasks are
    cancelled and a local cluster's workers killed, and their half-written files removed."""

    def __init__(self, out, address, flag, made=False):
        """``made``: ``out`` was made for this batch (removed again if the cluster cannot be had)."""
        self.cluster = Cluster(address, out / DASK_LOG, flag)
        self.out, self.made, self.futures = out, made, []

    def __enter__(self):
        try:
            self.cluster.__enter__()
        except BaseException:
            if self.made:
                shutil.rmtree(self.out, ignore_errors=True)     # its log only: no member begun
            raise
        self.client = self.cluster.client
        return self

    def __exit__(self, *exc):
        if exc[0] is not None and self.futures:
            self.client.cancel(list(self.futures))          # its own futures, submitted on the client
        local = self.cluster.local
        self.cluster.__exit__(*exc)
        if exc[0] is not None and local:
            _drop_partial(self.out)
        return False

    def run_one(self, fn, *args):
        f = self.client.submit(fn, *args, retries=RETRIES, pure=False)
        self.futures.append(f)
        try:
            return f.result()
        except UserError:
            raise
        except Exception as exc:                     # noqa: BLE001  a task's failure, whatever it was
            raise UserError(f"{fn.__name__} failed on the Dask cluster: {message(exc)}") from None

    def map(self, fn, scenario, batch, jobs):
        futures = {}
        for j in jobs:
            futures[self.client.submit(fn, scenario, batch, j, retries=RETRIES, pure=False)] = j
        self.futures += futures
        for f in self.cluster.dd.as_completed(list(futures)):
            job = futures[f]
            if f.status == "finished":
                yield job, f.result(), None
            else:
                yield job, None, "cancelled" if f.cancelled() else message(f.exception())


DASK_LOG = "dask.log"


# -- summary ----------------------------------------------------------------------------------------

def write_summary(out, members, n):
    """Statistics over members of each scheme's maximum errors: summary.json, summary.md, summary.png."""
    schemes = sorted(members[0]["maxima"])
    stats = {}
    for s in schemes:
        stats[s] = {}
        for m in METRICS:
            x = np.array([e["maxima"][s][m] for e in members])
            stats[s][m] = {"mean": float(x.mean()), "std": float(x.std(ddof=1)) if len(x) > 1 else 0.0,
                           "p95": float(np.percentile(x, 95)), "values": x.tolist()}
    write_text_atomic(out / "summary.json", json.dumps({"members": len(members), "of": n, "metrics": METRICS,
                                                  "schemes": stats}, indent=1) + "\n")
    lines = [f"# Monte Carlo summary: maximum errors over {len(members)} of {n} members", "",
             "| scheme | metric | mean | std | 95th percentile |", "| --- | --- | --- | --- | --- |"]
    for s in schemes:
        for m, label in METRICS.items():
            st = stats[s][m]
            lines.append(f"| {s} | {label} | {st['mean']:.4g} | {st['std']:.4g} | {st['p95']:.4g} |")
    write_text_atomic(out / "summary.md", "\n".join(lines) + "\n")
    _plot(out / "summary.png", stats, schemes)


def _plot(path, stats, schemes):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(METRICS), figsize=(4 * len(METRICS), 3.6))
    for ax, (m, label) in zip(axes, METRICS.items()):
        for k, s in enumerate(schemes):
            st = stats[s][m]
            x = np.full(len(st["values"]), k) + np.linspace(-0.15, 0.15, len(st["values"]))
            ax.plot(x, st["values"], "o", ms=3, alpha=0.6, label="members" if k == 0 else None)
            ax.errorbar(k + 0.3, st["mean"], yerr=st["std"], fmt="s", color="k", capsize=3,
                        label="mean ± std" if k == 0 else None)
            ax.plot(k + 0.3, st["p95"], "v", color="C3", label="95th percentile" if k == 0 else None)
        ax.set_xticks(range(len(schemes)), schemes)
        ax.set_title(label, fontsize=9)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110), keep_suffix=True)
    plt.close(fig)
