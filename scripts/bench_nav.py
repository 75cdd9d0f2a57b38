"""Navigation throughput: updates per second of each scheme on a 24 h stream, and of pyins.

    python scripts/bench_nav.py [--hours 24] [--pyins-hours 1]

The stream is the exact analytic one of a level IMU turning at 6 deg/s on a static base at 30 deg
(rotsins_mj.studies.synthetic), 200 Hz, generated once and held in memory (not timed). Each scheme runs it
chunk by chunk as the pipeline does; pyins (PyPI python-ins) integrates the same increments,
mapped to its forward-right-down body frame and NED, with its own coning/sculling step
(compute_increments_from_imu) and Integrator, over --pyins-hours of the stream (its DataFrame
interface holds the whole stream several times in memory). The ratio is per update.
"""

import argparse
import time

import numpy as np

from rotsins_mj import scenario
from rotsins_mj.rotations import quat_mul
from rotsins_mj.nav.schemes import SCHEMES
from rotsins_mj.chunks import Increments
from rotsins_mj.studies.synthetic import spin_attitude, spinning_increments

RATE_HZ, LAT, LON, H, SPIN = 200, np.deg2rad(30.0), np.deg2rad(110.0), 0.0, np.deg2rad(6.0)
CHUNK = 4000


def stream(hours):
    n = int(hours * 3600 * RATE_HZ)
    dth, dv = spinning_increments(0, n, 1.0 / RATE_HZ, LAT, H, SPIN)
    angle = SPIN * np.arange(1, n + 1)[:, None] / RATE_HZ          # (n, 1): the single z axis
    return dth, dv, angle


def run_scheme(name, dth, dv, angle):
    sc = scenario.load("static-reversal")
    nav = SCHEMES[name](sc)
    nav.reset(0, np.zeros(1))
    q_sx = nav.frame_of_imu(np.zeros((1, 1)), sc.turntable.axes)
    q_ns = spin_attitude(np.zeros(1), SPIN)
    nav.start(0, (q_ns if q_sx is None else quat_mul(q_ns, q_sx))[0], np.zeros(3), np.array([LAT, LON, H]), np.zeros(1))
    t0 = time.perf_counter()
    for i in range(0, len(dth), CHUNK):
        n = len(dth[i:i + CHUNK])                 # the vertical channel held, as Navigation holds it
        a = angle[i:i + CHUNK]
        nav.step(nav.resolve(Increments(i, dth[i:i + CHUNK], dv[i:i + CHUNK]), a), a, np.full(n, H), np.zeros(n))
    return time.perf_counter() - t0


def run_pyins(dth, dv):
    import pandas as pd
    from pyins.strapdown import Integrator, compute_increments_from_imu
    n = len(dth)
    # ours: s = (right, forward, up); pyins body: (forward, right, down)
    frd = lambda v: np.column_stack([v[:, 1], v[:, 0], -v[:, 2]])
    g, a = np.vstack([np.zeros((1, 3)), frd(dth)]), np.vstack([np.zeros((1, 3)), frd(dv)])
    imu = pd.DataFrame(np.hstack([g, a]), index=np.arange(n + 1) / RATE_HZ,
                       columns=["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"])
    pva = pd.Series({"lat": np.rad2deg(LAT), "lon": np.rad2deg(LON), "alt": H, "VN": 0.0, "VE": 0.0, "VD": 0.0,
                     "roll": 0.0, "pitch": 0.0, "heading": 0.0})
    t0 = time.perf_counter()
    inc = compute_increments_from_imu(imu, "increment")
    Integrator(pva, with_altitude=False).integrate(inc)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--pyins-hours", type=float, default=1.0)
    args = ap.parse_args()
    dth, dv, angle = stream(args.hours)
    n = len(dth)
    run_scheme("improved", dth[:CHUNK], dv[:CHUNK], angle[:CHUNK])       # compile (cached to disk)
    rates = {}
    for name in ("improved", "conventional"):
        wall = run_scheme(name, dth, dv, angle)
        rates[name] = n / wall
        print(f"{name:12s} {n / 1e6:6.2f} M updates ({args.hours:g} h at {RATE_HZ} Hz) in {wall:6.1f} s: "
              f"{rates[name] / 1e6:5.2f} M updates/s")
    m = int(args.pyins_hours * 3600 * RATE_HZ)
    try:
        wall = run_pyins(dth[:m], dv[:m])
    except ImportError as exc:
        print(f"(the peer figure needs pyins and pandas: pip install python-ins pandas; {exc})")
        return
    py = m / wall
    print(f"{'pyins':12s} {m / 1e6:6.2f} M updates ({args.pyins_hours:g} h) in {wall:6.1f} s: {py / 1e6:5.2f} M updates/s")
    for name, r in rates.items():
        print(f"ratio {name} / pyins: {r / py:.2f} x per update")


if __name__ == "__main__":
    main()
