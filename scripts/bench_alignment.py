"""The self-alignment's cost against the physics of the same time, measured in one run.

    python scripts/bench_alignment.py [--hours 1] [--scenario swing-four-position]

Simulates ``--hours`` of the scenario's alignment (physics, ideal IMU, the sensors' errors: the
stream the alignment sees), timed, keeping the measured chunks; then feeds them to the navigation
stage, every scheme aligning on its own resolved increments (coarse, then the Kalman filter), timed
alone. Prints the physics' wall time, the alignments' own (coarse and fine, in the initialisers:
the three filters, bound at most 3 % of the physics together; the exit status is 1 above it), the
whole navigation stage's through the alignment (with the schemes' resolving, frames and NaN
outputs while they align, which are the navigation's work, not the filters'), the samples per second, and the memory the alignments' histories keep per hour
(what grows with the alignment's length: one row per update).
"""

import argparse
import sys
import time

from rotsins_mj import scenario
from rotsins_mj.pipeline import default_navigation, error_models, ideal_chunks


BOUND = 0.03            # the three schemes' alignments against the physics of the same time


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--scenario", default="swing-four-position")
    a = ap.parse_args()
    sc = scenario.load(a.scenario, hours=0.001)
    sc = sc.updated({"alignment": {"duration_h": a.hours, "coarse_s": min(300.0, a.hours * 1800)}})
    models = error_models(sc, 0)
    t0 = time.perf_counter()
    # the physics' cost on one thread: the default runs it on every core, which shortens its wall
    # time but not its cost, while the filters run on the navigation's one thread
    chunks = [models.sensors.measure(c) for c in ideal_chunks(sc, models, threads=1)]
    physics = time.perf_counter() - t0
    end = round(sc.nav_start * sc.imu_rate)
    warm, fine = default_navigation(sc), round(sc.alignment["coarse_s"] * sc.imu_rate)
    for c in chunks:                                   # compiled kernels, caches: through the first fine update
        warm.step(c)
        if c.imu.i0 > fine or c.imu.i0 + len(c.imu) >= end:
            break
    nav = default_navigation(sc)
    own = _timed(nav.initialisers.values())
    t0 = time.perf_counter()
    for c in chunks:
        nav.step(c)
        if c.imu.i0 + len(c.imu) >= end:
            break
    rows = sum(init.rows().nbytes for init in nav.initialisers.values())    # the record's errors are taken here
    fil = time.perf_counter() - t0
    print(f"{sc.name}, {a.hours:g} h of alignment, {len(nav.navs)} schemes each aligning on its own increments: "
          f"physics and sensors {physics:.1f} s; the alignments themselves (coarse and fine, the initialisers' state "
          f"and record) {own[0]:.2f} s = {own[0] / physics:.1%} of it (bound {BOUND:.0%} for the {len(nav.navs)}); "
          f"the navigation stage through the alignment {fil:.2f} s = {fil / physics:.1%}, with the schemes' own "
          f"resolving and frames and their outputs while aligning; "
          f"{end * len(nav.navs) / fil / 1e6:.2f} M scheme-samples/s; "
          f"the histories {rows / a.hours / 1e6:.2f} MB per hour")
    return 0 if own[0] <= BOUND * physics else 1


def _timed(initialisers):
    """Time each initialiser's state and rows calls: a one-element list that adds them up (s)."""
    spent = [0.0]

    def timing(method):
        def timed(*args):
            t0 = time.perf_counter()
            out = method(*args)
            spent[0] += time.perf_counter() - t0
            return out
        return timed

    for init in initialisers:
        init.state, init.rows = timing(init.state), timing(init.rows)
    return spent


if __name__ == "__main__":
    sys.exit(main())
