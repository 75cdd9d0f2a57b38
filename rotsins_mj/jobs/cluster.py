"""A Dask cluster for a command: an existing scheduler, or a local cluster the command starts and stops.

``--scheduler tcp://HOST:PORT`` (any address distributed connects to) is a running cluster; this
module's :class:`Cluster` connects a client to it, refusing an unreachable one in one line (exit
2, before the command writes anything). ``--scheduler local:N`` is a LocalCluster of N worker
processes of one thread each, started here and stopped when the command ends.

The local workers are spawned with this process's environment, so they use the package's numba
cache (rotsins_mj.numba_cache_dir, keyed by the sources' hash, or the user's NUMBA_CACHE_DIR):
kernels compiled once are loaded by every worker and every later command. Their preload
(interrupt.dask_setup) makes them ignore the stop signals: the command stops its cluster itself.
On an exception (an interrupt, a failure) the command's tasks are cancelled and a local
cluster's workers killed at once (their running tasks cannot be interrupted, and closing would
wait 4 s for each before killing it). distributed's logging, here and in the local workers, goes
to a file (``log``) or nowhere, never to the terminal: its warnings and tracebacks at a
cluster's closing are not the user's business.

The Monte Carlo batch runs its members as tasks (jobs.montecarlo), a single run its physics'
segments (sim.parallel: ``slots``, ``submit`` and ``cancel`` are what it uses).
"""

import contextlib
import logging
import logging.config
import os
import signal
import socket
from concurrent.futures import CancelledError

from ..refusal import UserError

LOCAL = "local:"
MAX_LOCAL = 1024                    # workers of a local cluster
CONNECT_S = 5                       # the time a scheduler has to answer
ADDRESS_HELP = "tcp://HOST:PORT (a running Dask scheduler) or local:N (a local cluster of N worker processes)"

#: distributed's settings for the command's client, and a local cluster's scheduler and workers
#: (read as they are made; a local cluster's workers are handed them):
_SETTINGS = {
    # developer logs off: the client's stream to the scheduler keeps its last 1000 batches sent,
    # every task's pickled arguments with them (a segment's scenario: 13 kB), the scheduler and
    # the workers their last 1000 transitions and messages, so a command's memory grew with its
    # tasks until those logs were full (tests/test_cluster.py)
    "distributed.admin.low-level-log-length": 0,
    # no statistical profile of the tasks (samples of their stacks every 10 ms, for a dashboard
    # a local cluster does not serve), the event loops' watchdog every second instead of 20 ms and
    # the system monitor every 2 s instead of 0.5 s: the workers' event loops took 16-18 % beside
    # their tasks' CPU with them, 11 % without (docs/performance.md)
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}

#: The loggers distributed sets up to print on stderr (distributed.config.initialize_logging).
_DASK_LOGGERS = {"distributed": "INFO", "distributed.client": "WARNING", "distributed.gc": "WARNING",
                 "bokeh": "ERROR", "tornado": "WARNING", "tornado.application": "ERROR",
                 "py.warnings": "WARNING"}     # warnings too (the scheduler's "port already in use")
_DASK_LOGGING_ENV = "DASK_DISTRIBUTED__LOGGING"     # read by distributed at import: the worker processes


def local_workers(address, flag="--scheduler"):
    """The N of ``local:N`` (1 .. MAX_LOCAL), or None for a scheduler's address; anything else is
    refused in one line naming ``flag``."""
    if address.startswith(LOCAL):
        text = address[len(LOCAL):]
        if not (text.isdigit() and 1 <= int(text) <= MAX_LOCAL):
            raise UserError(f"{flag} {address}: local:N takes N from 1 to {MAX_LOCAL} (worker processes)")
        return int(text)
    if "://" not in address:
        raise UserError(f"{flag} {address}: give {ADDRESS_HELP}")
    return None


class Cluster:
    """A client on the cluster at ``address`` (``local:N``: a LocalCluster this object starts and
    stops); use as a context manager. ``log``: the file distributed's logging goes to (None:
    discarded). Raises UserError if Dask is not installed or the scheduler cannot be reached."""

    def __init__(self, address, log=None, flag="--scheduler"):
        self.workers = local_workers(address, flag)
        try:
            import dask
            from dask import distributed
        except ImportError:
            raise UserError(f"{flag} needs Dask: pip install 'rotsins-mj[dask]'") from None
        self.dask, self.dd, self.address, self.log, self.flag = dask, distributed, address, log, flag
        self.client = self.cluster = None

    def __enter__(self):
        dd = self.dd
        self.stack = stack = contextlib.ExitStack()
        stack.enter_context(_logged_to(self.log))
        stack.enter_context(self.dask.config.set(_SETTINGS))
        try:
            if self.workers is None:
                try:
                    _probe(self.address)
                    client = dd.Client(self.address, timeout=f"{CONNECT_S}s")
                except (OSError, TimeoutError, ValueError) as exc:
                    raise UserError(f"{self.flag} {self.address}: cannot reach the Dask scheduler "
                                    f"({message(exc)})") from None
            else:
                self.cluster = stack.enter_context(dd.LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, processes=True, dashboard_address=None,
                    preload=["rotsins_mj.jobs.interrupt"]))
                client = dd.Client(self.cluster)
            self.client = stack.enter_context(client)
        except BaseException:
            stack.close()
            raise
        return self

    def __exit__(self, *exc):
        if exc[0] is not None:
            self.kill_local()
        self.stack.__exit__(*exc)               # the client, then the cluster, then the logging
        self.client = self.cluster = None       # their processes' queues released
        return False

    @property
    def local(self):
        """Whether the cluster is one this object started (its workers' files are this machine's)."""
        return self.workers is not None

    @property
    def slots(self):
        """The tasks the cluster runs at once: its workers' threads now."""
        return max(1, sum(self.client.nthreads().values()))

    def submit(self, fn, *args):
        """A :class:`Task` of ``fn(*args)``, never shared with another task's (pure=False)."""
        return Task(self, self.client.submit(fn, *args, pure=False))

    def cancel(self, tasks):
        """Cancel ``tasks`` (their results, if any, released on the workers)."""
        if tasks:
            self.client.cancel([t.future for t in tasks])

    def worker_pids(self):
        """{worker address: pid} of the cluster's workers."""
        return self.client.run(os.getpid)

    def kill_local(self):
        """Kill a local cluster's workers now (not restarted by their nannies)."""
        for nanny in self.cluster.workers.values() if self.cluster is not None else ():
            nanny.close_gracefully(reason="interrupted")        # not restarted
            with contextlib.suppress(ProcessLookupError, TypeError):   # gone, or never started
                os.kill(nanny.pid, signal.SIGKILL)


class Task:
    """A task on the cluster: ``result()`` is its function's value, or raises what the function
    raised, or, if the cluster lost the task (its workers killed time after time: KilledWorker;
    the scheduler gone: the task cancelled or the connection closed), a one-line UserError."""

    __slots__ = ("cluster", "future")

    def __init__(self, cluster, future):
        self.cluster, self.future = cluster, future

    def result(self):
        try:
            return self.future.result()
        except (self.cluster.dd.KilledWorker, CancelledError, OSError) as exc:
            raise UserError(f"{self.cluster.flag} {self.cluster.address}: the Dask cluster lost a task "
                            f"({message(exc)})") from None


@contextlib.contextmanager
def _logged_to(path):
    """distributed's logging, and this process's warnings, into the file ``path`` (None:
    nowhere) instead of stderr, here and in the Dask processes started meanwhile (their
    configuration through the environment)."""
    handler = ({"class": "logging.NullHandler"} if path is None else
               {"class": "logging.FileHandler", "filename": str(path), "formatter": "plain"})
    config = {"version": 1, "disable_existing_loggers": False,
              "formatters": {"plain": {"format": "%(asctime)s %(process)d %(name)s %(levelname)s: %(message)s"}},
              "handlers": {"file": handler},
              "loggers": {name: {"level": level, "handlers": ["file"], "propagate": False}
                          for name, level in _DASK_LOGGERS.items()}}
    loggers = [logging.getLogger(name) for name in _DASK_LOGGERS]
    saved = [(lg.handlers[:], lg.level, lg.propagate) for lg in loggers]
    env = os.environ.get(_DASK_LOGGING_ENV)
    os.environ[_DASK_LOGGING_ENV] = repr(config)
    logging.config.dictConfig(config)
    logging.captureWarnings(True)
    try:
        yield
    finally:
        logging.captureWarnings(False)
        for lg, (handlers, level, propagate) in zip(loggers, saved):
            for h in set(lg.handlers) - set(handlers):
                h.close()
            lg.handlers[:], lg.propagate = handlers, propagate
            lg.setLevel(level)
        if env is None:
            os.environ.pop(_DASK_LOGGING_ENV)
        else:
            os.environ[_DASK_LOGGING_ENV] = env


def _probe(address):
    """Open and close a TCP connection to a scheduler's ``address`` (tcp:// or tls://, HOST:PORT),
    raising the OSError of one that cannot be made: a refused connection fails here at once, where
    distributed's own connect retries it until CONNECT_S. Other addresses are left to distributed."""
    from distributed.comm.addressing import get_address_host_port
    try:
        host, port = get_address_host_port(address)
    except ValueError:
        return
    socket.create_connection((host, port), timeout=CONNECT_S).close()


def message(exc):
    """An exception in one line: its type and its message's first line."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")
