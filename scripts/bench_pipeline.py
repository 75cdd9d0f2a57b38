"""The whole pipeline's cost against bare MuJoCo stepping of the same model, measured in one run.

    python scripts/bench_pipeline.py [--hours 1] [--scenario swing-four-position] [--threads 1 2]

Prints, each as a ratio to the baseline measured here just before and just after that run (their
mean: the machine's speed drifts by 10-30 % within an hour, and the two baselines either side
show by how much; one before each run and one after the last):
- baseline: ``mujoco.rollout`` of the scenario's model for the run's number of physics steps, in
  the pipeline's blocks, the servo commands computed outside the timed calls (no Python in the
  stepping); twice over: MuJoCo as shipped (its stage timers on), and with its stage timers off
  as the pipeline steps (physics.stage_timers_off), each block both ways from the same state in
  alternating order, so that the machine's drift hits both alike;
- ``rotsins run`` in a fresh process on one core (physics, ideal IMU, errors, every scheme,
  evaluation, the playback file, report: the main job as shipped, without --dataset), and with
  --threads 2 (the physics parallel in time);
- each run's ratio free of the drift: its wall time against the untimed baseline at the speed of
  the run's own rollout calls (timed inside it, so at the same moments), times the baselines'
  untimed / shipped (see _say_in_run); it differs from the bracketed ratio by how far the
  machine's speed during the run was from its speed during the baselines (10-50 % on a 2-core
  VM);
- peak resident memory of each run (a fresh process each, so the peaks are the run's own);
- navigation updates per second per scheme, and of pyins (PyPI python-ins, if installed) on 0.1 h
  of the same analytic stream (scripts/bench_nav.py has the details);
- ``rotsins --help`` start-up time.
"""

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from contextlib import nullcontext
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from rotsins_mj.sim import physics
from rotsins_mj import scenario
from rotsins_mj.chunks import CHUNK_EPOCHS
from rotsins_mj.sim.model import open_rig


def baseline(sc):
    """Seconds of bare rollout stepping for the run's physics steps, in the pipeline's blocks:
    (MuJoCo as shipped, with its stage timers off)."""
    rig = open_rig(sc)
    m = rig.model
    m.opt.timestep = 1.0 / sc.physics_rate
    data = physics.settle(rig, physics.controls(sc, rig, 0, 1)[0][0], 1.0)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, data, state, spec)
    total, block, k, wall = sc.n_epochs * sc.substeps, CHUNK_EPOCHS * sc.substeps, 0, [0.0, 0.0]
    while k < total:
        n = min(block, total - k)
        ctrl = physics.controls(sc, rig, k, n)[0][None]
        for untimed in (0, 1) if k // block % 2 else (1, 0):
            with physics.stage_timers_off() if untimed else nullcontext():
                t0 = time.perf_counter()
                out, _ = rollout.rollout(m, data, state[None], ctrl)
                wall[untimed] += time.perf_counter() - t0
        state = out[0, -1]
        k += n
    return tuple(wall)


# The child: `rotsins run` with its MuJoCo rollout calls timed (a perf_counter pair around each
# 20 000-step call: 1 in 10^5 of it), printing wall s, peak RSS MB, and the rollout calls' s and
# steps (summed over the segment threads with threads > 1, their warm-ups included).
_CHILD = """
import resource, sys, time
from mujoco import rollout
from rotsins_mj import scenario
from rotsins_mj.jobs.run import run
stepping, bare = [], rollout.rollout
def timed(model, data, state, control, **kwargs):
    t0 = time.perf_counter()
    try:
        return bare(model, data, state, control, **kwargs)
    finally:       # one append a call: atomic across the segment threads
        stepping.append((time.perf_counter() - t0, control.shape[1]))
rollout.rollout = timed
sc = scenario.load(sys.argv[1], hours=float(sys.argv[2]))
t0 = time.perf_counter()
run(sc, sys.argv[3], progress=False, threads=int(sys.argv[4]))
print(time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, *map(sum, zip(*stepping)))
"""


def timed_run(name, hours, threads, out):
    """Wall seconds, peak RSS (MB), and the seconds and steps inside MuJoCo's rollout of
    `rotsins run` in a fresh process."""
    res = subprocess.run([sys.executable, "-c", _CHILD, name, str(hours), str(out), str(threads)],
                         capture_output=True, text=True, check=True)
    return tuple(map(float, res.stdout.split()[-4:]))


def nav_rate(hours=1.0, pyins_hours=0.1):
    sys.path.insert(0, str(Path(__file__).parent))
    import bench_nav
    dth, dv, angle = bench_nav.stream(hours)
    bench_nav.run_scheme("improved", dth[:4000], dv[:4000], angle[:4000])      # compile
    rates = {name: len(dth) / bench_nav.run_scheme(name, dth, dv, angle) for name in ("improved", "conventional")}
    try:
        m = int(pyins_hours * 3600 * bench_nav.RATE_HZ)
        rates["pyins"] = m / bench_nav.run_pyins(dth[:m], dv[:m])
    except ImportError:
        print("(pyins not installed: pip install python-ins pandas for the peer figure)")
    return rates


def _say_baseline(base, steps):
    print(f"baseline: {steps:.2f} M rollout steps in {base[0]:.1f} s as shipped ({base[0] / steps:.2f} us/step), "
          f"{base[1]:.1f} s with MuJoCo's stage timers off ({base[1] / steps:.2f} us/step)", flush=True)


def _say_in_run(r, either, steps):
    """The run against its own MuJoCo stepping, timed inside it: both at the same moments, so free
    of the machine's drift. That stepping runs untimed, as the untimed baseline does (the same
    blocks, the same calls): at its seconds per step, the untimed baseline's ``steps`` would have
    taken ``at_run_speed`` s then, and times the baselines' untimed / shipped (each block both ways
    in turn: drift-free too) the baseline as shipped. With two threads this takes two rollouts at
    once to step as fast as one alone (measured: 1.01 x, 0.94-1.12, in 8 alternations),
    and the warm-ups' extra steps count as the run's overhead."""
    untimed_share = sum(b[1] for b in either) / sum(b[0] for b in either)
    at_run_speed = r["rollout_in_run_s"] / r["rollout_in_run_steps"] * steps
    r["ratio_drift_free"] = r["wall_s"] / at_run_speed * untimed_share
    print(f"  inside it: {r['rollout_in_run_s']:.1f} s in MuJoCo's rollout for {r['rollout_in_run_steps'] / 1e6:.2f} M "
          f"steps ({r['rollout_in_run_s'] / r['rollout_in_run_steps'] * 1e6:.2f} us/step); the untimed baseline at that "
          f"speed {at_run_speed:.1f} s, x untimed / shipped {untimed_share:.3f}: the run {r['ratio_drift_free']:.2f} x "
          "the baseline as shipped, free of the machine's drift", flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--scenario", default="swing-four-position")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="the runs to time (default 1 2)")
    ap.add_argument("--json")
    args = ap.parse_args()
    sc = scenario.load(args.scenario, hours=args.hours)
    res = {"scenario": sc.name, "hours": args.hours, "steps": sc.n_epochs * sc.substeps}
    steps = res["steps"] / 1e6
    bases = [baseline(sc)]
    _say_baseline(bases[-1], steps)
    for threads in args.threads:
        with tempfile.TemporaryDirectory() as tmp:          # one run directory at a time
            wall, rss, stepping_s, stepping_steps = timed_run(sc.name, args.hours, threads, Path(tmp) / "run")
        bases.append(baseline(sc))
        _say_baseline(bases[-1], steps)
        r = {"wall_s": wall, "peak_rss_mb": rss, "baselines_s": bases[-2:], "rollout_in_run_s": stepping_s,
             "rollout_in_run_steps": stepping_steps}
        for i, key in enumerate(("ratio", "ratio_untimed")):
            either = (bases[-2][i], bases[-1][i])
            r[key] = wall / (0.5 * sum(either))
            r[key + "_range"] = (wall / max(either), wall / min(either))
        res[f"run_threads{threads}"] = r
        print(f"rotsins run, {threads} thread(s): {wall:.1f} s = {r['ratio']:.2f} x the baseline as shipped "
              f"({r['ratio_range'][0]:.2f}-{r['ratio_range'][1]:.2f}), {r['ratio_untimed']:.2f} x the untimed one "
              f"({r['ratio_untimed_range'][0]:.2f}-{r['ratio_untimed_range'][1]:.2f}), peak RSS {rss:.0f} MB", flush=True)
        _say_in_run(r, bases[-2:], res["steps"])
    for i, key in enumerate(("baseline_s", "baseline_untimed_s")):
        res[key] = float(np.mean([b[i] for b in bases]))
    print(f"mean of the {len(bases)} baselines: {res['baseline_s']:.1f} s as shipped, {res['baseline_untimed_s']:.1f} s "
          f"untimed (untimed / shipped {res['baseline_untimed_s'] / res['baseline_s']:.3f})")
    rates = nav_rate()
    res["nav_updates_per_s"] = rates
    for name, r in rates.items():
        peer = f" = {r / rates['pyins']:.0f} x pyins" if "pyins" in rates and name != "pyins" else ""
        print(f"navigation, {name}: {r / 1e6:.2f} M updates/s{peer}")
    t0 = time.perf_counter()
    subprocess.run(["rotsins", "--help"], capture_output=True, check=True)
    res["help_s"] = time.perf_counter() - t0
    print(f"rotsins --help: {res['help_s']:.2f} s")
    print(f"(this process: peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB)")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
