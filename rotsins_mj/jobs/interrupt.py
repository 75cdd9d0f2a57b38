"""Signals stop a command and every process it started.

In the command's process, SIGINT, SIGTERM and SIGHUP each raise :class:`Interrupted` (a
KeyboardInterrupt) in the main thread, so every output is closed and marked as after Ctrl-C: a
run directory's INCOMPLETE says "interrupted", a dataset's .part is kept or removed as its
writer says. A signal the process inherited as ignored (nohup's SIGHUP, a background job's
SIGINT) stays ignored. A signal that comes while a finalizer (__del__) runs, where Python would
print the exception and lose it, is sent again a moment later. The stop a signal starts is
bounded (Pool.stop).

A :class:`Pool` is the local process pool of the sweep, the Monte Carlo batch and the rotation-
schemes study. Leaving it on an exception (an interrupt, a failure) stops its workers: the jobs
not started are cancelled, each worker gets SIGTERM and STOP_S to exit, then SIGKILL. In a worker
the first signal interrupts the running job likewise (its outputs marked) and the worker then
exits at once, sending nothing back (its parent is stopping or gone: the pool's result pipe may
never be read again); an idle worker exits at once. A worker whose parent dies without stopping
it (SIGKILL) gets SIGTERM from the kernel (Linux's PR_SET_PDEATHSIG; elsewhere a thread watching
the parent) and stops the same way, so no worker writes after its command has gone.
"""

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
import weakref
import _weakrefset
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

from tqdm import tqdm

STOPS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
STOP_S = 10.0                   # a worker's time to mark its outputs and exit before it is killed
_PR_SET_PDEATHSIG = 1           # linux/prctl.h


class Interrupted(KeyboardInterrupt):
    """A stop asked by the signal ``signum``."""

    def __init__(self, signum):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def signal_name(exc):
    """The signal that raised a KeyboardInterrupt: SIGINT unless it is an Interrupted."""
    return signal.Signals(getattr(exc, "signum", signal.SIGINT)).name


def exit_status(exc):
    """The conventional exit status of a process stopped by the signal of ``exc``: 128 + N."""
    return 128 + getattr(exc, "signum", signal.SIGINT)


def _raise(signum, frame):
    if _in_finalizer(frame):    # an exception there is printed and lost: the signal again, just after
        threading.Timer(0.1, os.kill, (os.getpid(), signum)).start()
        return
    raise Interrupted(signum)


_WEAKREF_FILES = {weakref.__file__, _weakrefset.__file__}


def _in_finalizer(frame):
    """Whether ``frame`` runs inside a __del__ (llvmlite's, numba compiling at the signal) or a
    weak reference's callback (a WeakValueDictionary's entry removed as its value goes): there
    Python prints an exception as "Exception ignored" and goes on."""
    while frame is not None:
        if frame.f_code.co_name == "__del__" or frame.f_code.co_filename in _WEAKREF_FILES:
            return True
        frame = frame.f_back
    return False


def stop_on_signals():
    """Make every signal of STOPS that this process does not ignore raise Interrupted (call from
    the main thread)."""
    for s in STOPS:
        if signal.getsignal(s) is not signal.SIG_IGN:
            signal.signal(s, _raise)


class Pool(ProcessPoolExecutor):
    """A pool of ``workers`` spawned processes (no inherited HDF5 or MuJoCo state) that stop with
    the command (the module's docstring)."""

    def __init__(self, workers):
        super().__init__(max(1, int(workers)), mp_context=get_context("spawn"), initializer=_worker_start,
                         initargs=(os.getpid(),))

    def submit(self, fn, /, *args, **kwargs):
        return super().submit(_job, fn, *args, **kwargs)

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            self.stop()
        return super().__exit__(exc_type, exc, tb)

    def stop(self):
        """SIGTERM every worker, wait up to STOP_S for them, kill those left, and shut the pool down
        (the jobs not started cancelled, its queues released)."""
        workers = list((self._processes or {}).values())
        for p in workers:
            p.terminate()
        deadline = time.monotonic() + STOP_S
        for p in workers:
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
                p.join()
        self.shutdown(wait=True, cancel_futures=True)


# -- in a worker process --------------------------------------------------------------------------

_running = False                # a job is running in this worker


def _worker_start(parent):
    """A Pool worker's initializer: stop on the signals of STOPS and when ``parent`` dies."""
    _thread_lock_for_tqdm()
    for s in STOPS:
        signal.signal(s, _worker_signal)
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    else:
        threading.Thread(target=_watch, args=(parent,), daemon=True).start()
    if os.getppid() != parent:  # gone before the kernel was told
        _exit(128 + signal.SIGTERM)


def _watch(parent, poll_s=0.5):
    while os.getppid() == parent:
        time.sleep(poll_s)
    os.kill(os.getpid(), signal.SIGTERM)


_stopping = threading.Event()   # a worker's first signal came


def _worker_signal(signum, frame):
    if _stopping.is_set():
        return
    if not _running:
        _exit(128 + signum)
    if not _in_finalizer(frame):
        _stopping.set()             # a later signal (the parent's after a group's) must not break the marking
    _raise(signum, frame)


def _job(fn, *args, **kwargs):
    """Run one job; on an interrupt, once its outputs are closed and marked, exit."""
    global _running
    try:
        _running = True
        try:
            return fn(*args, **kwargs)
        finally:
            _running = False
    except KeyboardInterrupt as exc:
        _exit(exit_status(exc))


def _exit(status):
    """Exit now: no result sent, no interpreter teardown (numba's and MuJoCo's take seconds)."""
    with contextlib.suppress(Exception):
        sys.stdout.flush()
        sys.stderr.flush()
    os._exit(status)


def dask_setup(worker):
    """Dask's preload hook, in each worker process of a LocalCluster the command starts: the
    signals of STOPS ignored, since the command stops its cluster itself (a group's Ctrl-C would
    otherwise tear each worker down on its own); Dask's own parent watch ends a worker whose
    command died."""
    _thread_lock_for_tqdm()
    for s in STOPS:
        signal.signal(s, signal.SIG_IGN)


def _thread_lock_for_tqdm():
    """tqdm's bars (even disabled ones) share a multiprocessing lock by default, a semaphore that a
    worker stopped without its interpreter's teardown leaves registered (the resource tracker then
    warns on the terminal); a worker's bars need a thread lock only."""
    tqdm.set_lock(threading.RLock())
