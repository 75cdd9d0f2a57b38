"""The self-alignment's cost against the physics of the same time, measured in one run.

    python scripts/bench_alignment.py [--hours 1] [--scenario swing-aligned]

Simulates ``--hours`` of the scenario's alignment (physics, ideal IMU, the sensors' errors: the
stream the alignment sees), timed, keeping the measured chunks; then feeds them to the Aligned
initialiser (coarse, then the Kalman filter), timed alone. Prints both wall times, their ratio
(bound: the filter at most 10 % of the physics), the filter's samples per second, and the memory
its history keeps per hour (what grows with the alignment's length: one row per update).
"""

import argparse
import time

from rotsins_mj import scenario
from rotsins_mj.alignment.initialiser import Aligned
from rotsins_mj.pipeline import error_models, ideal_chunks


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--scenario", default="swing-aligned")
    a = ap.parse_args()
    sc = scenario.load(a.scenario, hours=0.001)
    sc = sc.updated({"alignment": {"duration_h": a.hours, "coarse_s": min(300.0, a.hours * 1800)}})
    models = error_models(sc, 0)
    t0 = time.perf_counter()
    chunks = [models.sensors.measure(c) for c in ideal_chunks(sc, models)]
    physics = time.perf_counter() - t0
    init = Aligned(sc)
    Aligned(sc).imu_state(chunks[0])                     # compiled kernels, caches
    t0 = time.perf_counter()
    for c in chunks:
        if init.imu_state(c) is not None:
            break
    fil = time.perf_counter() - t0
    n = round(sc.nav_start * sc.imu_rate)
    rows = init.rows()
    print(f"{sc.name}, {a.hours:g} h of alignment: physics and sensors {physics:.1f} s, alignment {fil:.2f} s = "
          f"{fil / physics:.1%} of it (bound 10 %); {n / fil / 1e6:.2f} M samples/s; its history "
          f"{rows.nbytes / a.hours / 1e6:.2f} MB per hour ({len(rows)} updates)")


if __name__ == "__main__":
    main()
