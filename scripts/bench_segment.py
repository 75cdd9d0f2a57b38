"""One segment of a run's physics, the task a cluster's worker runs, against bare MuJoCo stepping
of the same steps, measured in one run.

    python scripts/bench_segment.py [--scenario voyage-30-day] [--at-hours 100] [--seconds 600] [--repeat 3]

The segment (sim.parallel._segment: the model loaded, the route planned on the worker's own copy
of the scenario, the warm-up, the physics, the ideal IMU) starts ``--at-hours`` into the
scenario's full run with the turntable drive's state handed over, as the command hands it; the
baseline is ``mujoco.rollout`` of its steps (the warm-up's too) in the pipeline's blocks from
the same state, the controls and the ship's forces computed outside the timed calls. Each is
timed ``--repeat`` times, alternating, and the ratio of their median CPU times printed: what
the segment costs beyond MuJoCo's own stepping.
"""

import argparse
import pickle
import statistics
import time

import mujoco
import numpy as np
from mujoco import rollout

from rotsins_mj import scenario
from rotsins_mj.chunks import CHUNK_EPOCHS
from rotsins_mj.pipeline import error_models
from rotsins_mj.sim import parallel, physics
from rotsins_mj.sim.model import open_rig


def bare(sc, k0, total):
    """CPU seconds of bare rollout stepping of ``total`` steps from step k0, in the pipeline's blocks."""
    rig = open_rig(sc)
    m = rig.model
    m.opt.timestep = 1.0 / sc.physics_rate
    data = physics.settle(rig, physics.controls(sc, rig, k0, 1)[0][0], 1.0, posed=True)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, data, state, spec)
    block, k, cpu = CHUNK_EPOCHS * sc.substeps, k0, 0.0
    while k < k0 + total:
        n = min(block, k0 + total - k)
        ctrl = physics.controls(sc, rig, k, n)[0]
        xfrc = physics.excitation(sc, rig, k, n)
        control = ctrl[None] if xfrc is None else np.hstack([ctrl, xfrc])[None]
        kw = {} if xfrc is None else {"control_spec": physics._XFRC_SPEC}
        with physics.stage_timers_off():
            t = time.process_time()
            out, _ = rollout.rollout(m, data, state[None], control, **kw)
            cpu += time.process_time() - t
        state = out[0, -1]
        k += n
    return cpu


def segment(sc, models, seed, a, b, drive):
    """CPU seconds of the segment of epochs a .. b on a copy of the scenario as a worker gets it."""
    copy = pickle.loads(pickle.dumps(sc))
    t = time.process_time()
    parallel._segment(copy, models.resolved, seed, a, b, CHUNK_EPOCHS, physics.WARMUP_S, drive)
    return time.process_time() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="voyage-30-day")
    ap.add_argument("--at-hours", type=float, default=100.0)
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sc, seed = scenario.load(args.scenario), 5
    models = error_models(sc, seed)
    a = round(args.at_hours * 3600 * sc.imu_rate / CHUNK_EPOCHS) * CHUNK_EPOCHS
    b = a + round(args.seconds * sc.imu_rate / CHUNK_EPOCHS) * CHUNK_EPOCHS
    k0 = physics.warmup_start(sc, a * sc.substeps)
    lead = models.drive
    physics.fast_forward(sc, lead, k0)
    drive = lead.state()
    parallel._segment(sc, models.resolved, seed, a, a + CHUNK_EPOCHS, CHUNK_EPOCHS, physics.WARMUP_S, drive)  # kernels
    seg, base = [], []
    for _ in range(args.repeat):
        seg.append(segment(sc, models, seed, a, b, drive))
        base.append(bare(sc, k0, b * sc.substeps - k0))
    s, r = statistics.median(seg), statistics.median(base)
    print(f"{args.scenario}, {(b - a) / sc.imu_rate:.0f} s from {a / sc.imu_rate / 3600:.1f} h: segment "
          f"{s:.2f} s CPU ({', '.join(f'{x:.2f}' for x in seg)}), bare rollout {r:.2f} s "
          f"({', '.join(f'{x:.2f}' for x in base)}): {s / r:.2f} x; "
          f"{s * 3600 / ((b - a) / sc.imu_rate):.1f} s of a core per simulated hour")


if __name__ == "__main__":
    main()
