"""Dask's own CPU beside a run's work on a local cluster, thread by thread, measured in one run.

    python scripts/bench_dask_overhead.py [--scenario voyage-30-day] [--hours 1] [--workers 2]

Runs ``rotsins run SCENARIO --hours H --alignment-hours 0 --scheduler local:N`` and polls every
thread of the command and of its workers (``/proc/PID/task/TID/stat``, user + system ticks)
until it ends. Prints, for the workers, their task threads' CPU (the segments: the baseline)
and their event loops' (heartbeats, monitors, the tasks' profile, the transfers), and for the
command its main thread's (the navigation and the files) and its other threads' (the client's
and the scheduler's event loop, the results unpickled): the event loops as a share of the
work beside them. Start-up is in both (imports, the kernels loaded): runs of an hour or more
show the steady state.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil


def _ticks(pid):
    """{tid: user + system clock ticks} of the threads of process ``pid``."""
    out = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            fields = Path(f"/proc/{pid}/task/{tid}/stat").read_text().rsplit(")", 1)[1].split()
            out[int(tid)] = int(fields[11]) + int(fields[12])
        except OSError:
            pass
    return out


def measure(argv, poll_s=0.5):
    """CPU seconds {(role, kind): s} of the command ``argv`` and its workers, role "command" or
    "worker", kind "main thread" or "other threads", polled until it ends; and its wall time."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    root, last = psutil.Process(proc.pid), {}
    try:
        while proc.poll() is None:
            try:
                for p in [root] + root.children(recursive=True):
                    role = "command" if p.pid == proc.pid else ("worker" if "spawn_main" in " ".join(p.cmdline()) else None)
                    if role:
                        for tid, ticks in _ticks(p.pid).items():
                            last[(role, p.pid, tid)] = ticks
            except (psutil.Error, OSError):
                pass
            time.sleep(poll_s)
    finally:
        if proc.poll() is None:          # this script stopped: the run stops its workers on SIGTERM
            proc.terminate()
            proc.wait()
    if proc.returncode:
        sys.exit(f"the run failed: {proc.stderr.read().strip().splitlines()[-1:]}")
    hz = os.sysconf("SC_CLK_TCK")
    cpu = {}
    for (role, pid, tid), ticks in last.items():
        key = (role, "main thread" if pid == tid else "other threads")
        cpu[key] = cpu.get(key, 0.0) + ticks / hz
    return cpu, time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="voyage-30-day")
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cpu, wall = measure(["rotsins", "run", args.scenario, "--hours", str(args.hours), "--alignment-hours", "0",
                             "--scheduler", f"local:{args.workers}", "--quiet", "--out", str(Path(tmp) / "run")])
    tasks, loops = cpu.get(("worker", "other threads"), 0.0), cpu.get(("worker", "main thread"), 0.0)
    own, client = cpu.get(("command", "main thread"), 0.0), cpu.get(("command", "other threads"), 0.0)
    print(f"{args.scenario}, {args.hours:g} h on local:{args.workers}, {wall:.1f} s wall: workers' tasks "
          f"{tasks:.1f} s, their event loops {loops:.1f} s ({loops / tasks:.1%}); the command's own work "
          f"{own:.1f} s, its Dask threads {client:.1f} s ({client / own:.1%})")


if __name__ == "__main__":
    main()
