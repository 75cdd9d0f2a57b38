"""Where a run's time goes, stage by stage: `rotsins run` in-process with each stage timed.

    python scripts/profile_stages.py [--hours 1] [--scenario swing-four-position]

Wraps the pipeline's stage functions with wall-clock timers (nothing else changes) and prints
each one's seconds and share of the MuJoCo rollout's own time, the run's wall time against it,
largest first. Stages nest: the IMU kernel and the spline are inside imu._chunk, the drive, the
swing and the turntable schedule inside controls, the triads and the encoder inside measure, and
the Philox blocks inside the drive and the triads. With --tenths, each stage's seconds in each
tenth of the run as well (tenths of its rollout calls): a stage whose cost grows with the run's
length shows as a rising row, the machine's drift as every row moving together. A sampling
profile of the same run:
py-spy record -r 100 -f raw -o prof.txt -- python -m rotsins_mj.cli run swing-four-position --hours 1
"""

import argparse
import functools
import tempfile
import time
from collections import defaultdict

import numpy as np
from mujoco import rollout

from rotsins_mj import scenario
from rotsins_mj.evaluation import track
from rotsins_mj.io import dataset_writer
from rotsins_mj.jobs import report
from rotsins_mj.jobs import run as runner
from rotsins_mj.nav.navigation import Navigation
from rotsins_mj.sensors import error_models as sensor_errors
from rotsins_mj import noise
from rotsins_mj.sim import disturbances, ideal_imu, physics, profiles

STAGES = [  # (owner, attribute, label)
    (rollout, "rollout", "rollout"), (physics, "controls", "controls"), (physics, "_check", "divergence check"),
    (disturbances.TurntableDrive, "perturb", "drive"), (profiles.SwingProfile, "at_steps", "swing"),
    (profiles.AxisSchedule, "at_steps", "turntable schedule"), (ideal_imu.IdealImu, "_chunk", "imu._chunk"),
    (ideal_imu, "_kernel", "imu kernel"), (ideal_imu.spline, "second_derivatives", "spline"),
    (sensor_errors.SensorErrors, "measure", "measure"), (sensor_errors.Triad, "apply", "triads"),
    (sensor_errors.Encoder, "read", "encoder"),
    (noise.RandomStream, "_block", "Philox blocks"), (Navigation, "step", "navigation"),
    (track.SchemeTracks, "add", "evaluation"), (track.MotionWindow, "add", "motion record"),
    (dataset_writer.DatasetWriter, "write", "dataset"),
    (dataset_writer.DatasetWriter, "write_nav", "dataset (navigation)"), (runner, "predict_track", "linear model"),
    (report, "figures", "figures"),
]


def timed(calls, label, f):
    """f, appending (label, end time, seconds) to ``calls`` at each call."""
    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return f(*args, **kwargs)
        finally:
            t1 = time.perf_counter()
            calls.append((label, t1, t1 - t0))
    return wrapper


def by_tenth(calls):
    """{label: seconds in each tenth of the run}, the tenths cut at every tenth rollout call."""
    ends = np.array([t for label, t, _ in calls if label == "rollout"])
    cuts = np.quantile(ends, np.linspace(0.1, 0.9, 9))
    rows = defaultdict(lambda: np.zeros(10))
    for label, t, s in calls:
        rows[label][np.searchsorted(cuts, t)] += s
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--scenario", default="swing-four-position")
    ap.add_argument("--tenths", action="store_true", help="each stage's seconds by tenth of the run too")
    args = ap.parse_args()
    calls = []
    for owner, name, label in STAGES:
        setattr(owner, name, timed(calls, label, getattr(owner, name)))
    sc = scenario.load(args.scenario, hours=args.hours)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        runner.run(sc, f"{d}/run", progress=False)
        wall = time.perf_counter() - t0
    seconds = defaultdict(float)
    for label, _, s in calls:
        seconds[label] += s
    base = seconds["rollout"]
    steps = sc.n_epochs * sc.substeps
    print(f"{sc.name}, {args.hours:g} h: wall {wall:.2f} s = {wall / base:.3f} x the rollout's "
          f"{base:.2f} s ({base / steps * 1e6:.2f} us per step)")
    tenths = by_tenth(calls) if args.tenths else {}
    if tenths:
        print(f"  {'':59s}seconds in each tenth of the run")
    for label, s in sorted(seconds.items(), key=lambda kv: -kv[1]):
        row = " ".join(f"{x:6.2f}" for x in tenths.get(label, ()))
        print(f"  {label:22s} {s:8.3f} s  {100 * s / base:6.2f} % of the rollout  {row}")


if __name__ == "__main__":
    main()
