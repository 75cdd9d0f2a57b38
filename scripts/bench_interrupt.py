"""Benchmark of Ctrl-C during ``rotsins run``: the time from SIGINT to the process's exit, one core
and ``--threads 2`` (the running segments stop at their next block, the outputs are marked
incomplete). tests/test_run.py checks what the stop leaves; this times it.

The baseline, measured before and after each stop in the same run, is the command's own start-up
(``rotsins --help``: the interpreter and the package's imports), which moves with the machine's
speed as the stop does; the ratio stop / start-up is the figure that carries to another machine.
The requirement is a stop within a second.

    python scripts/bench_interrupt.py [--repeat 2]
"""

import argparse
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROTSINS = [sys.executable, "-m", "rotsins_mj.cli"]


def start_up_s():
    """Wall time of ``rotsins --help``, s."""
    t0 = time.perf_counter()
    subprocess.run(ROTSINS + ["--help"], capture_output=True, check=True)
    return time.perf_counter() - t0


def stop_s(workers, out):
    """Start ``rotsins run`` into ``out``, wait until its dataset is being written and 3 s more
    (into the physics), send SIGINT: the seconds until it exits, and its exit status."""
    p = subprocess.Popen(ROTSINS + ["run", "static-reversal", "--hours", "2", "--threads", str(workers),
                                    "--out", str(out), "--dataset"], stderr=subprocess.DEVNULL,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    while not (out / "run.h5.part").exists():
        if p.poll() is not None:
            raise SystemExit(f"rotsins run ended (status {p.returncode}) before it could be interrupted")
        time.sleep(0.2)
    time.sleep(3.0)
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    p.wait()
    return time.perf_counter() - t0, p.returncode


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2, help="stops per setting")
    args = ap.parse_args(argv)
    print("workers  stop (s)  start-up around it (s)  stop / start-up  status")
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            for i in range(args.repeat):
                before = start_up_s()
                stop, status = stop_s(workers, Path(tmp) / f"w{workers}-{i}")
                base = 0.5 * (before + start_up_s())
                print(f"{workers:7d}  {stop:8.2f}  {base:22.2f}  {stop / base:15.2f}  {status}")


if __name__ == "__main__":
    main()
