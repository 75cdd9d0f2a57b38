"""Signals stop every process a command started (rotsins_mj.jobs.interrupt): real commands in
their own sessions, real signals, sent once the workers are in the physics; the parent alone
signalled as well as the group."""

import json
import os
import signal
import subprocess
import time

import pytest

from conftest import ROTSINS

READY_S = 300                   # a command's start-up under load, to the workers in the physics
GONE_S = 5                      # every process of the command's group gone this long after the signal
QUIET_S = 30                    # and its outputs unchanged this much longer


class Command:
    """``rotsins ARGS`` in a new session (its process group), stderr to a file; SIGINT and
    SIGHUP at their defaults, as from a terminal (a shell's background job would ignore SIGINT)."""

    def __init__(self, tmp_path, name, *args):
        self.out_path, self.err_path = tmp_path / f"{name}.stdout", tmp_path / f"{name}.stderr"
        with open(self.out_path, "w") as out, open(self.err_path, "w") as err:
            self.p = subprocess.Popen(ROTSINS + [str(a) for a in args], stdout=out, stderr=err,
                                      start_new_session=True, preexec_fn=_default_signals)

    def group(self):
        """The live processes of the command's process group (zombies are not alive)."""
        return _group(self.p.pid)

    def signal(self, sig, group=False):
        (os.killpg if group else os.kill)(self.p.pid, sig)
        self.signalled = time.monotonic()

    def stderr(self):
        return self.err_path.read_text()


def _default_signals():
    for s in (signal.SIGINT, signal.SIGHUP):
        signal.signal(s, signal.SIG_DFL)


def _group(pgid):
    alive = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/stat") as fh:
                state, _, pgrp = fh.read().rsplit(")", 1)[1].split()[:3]
        except OSError:
            continue
        if int(pgrp) == pgid and state != "Z":
            alive.append(int(pid))
    return alive


def _wait(ready, what, timeout=READY_S):
    deadline = time.monotonic() + timeout
    while not ready():
        assert time.monotonic() < deadline, f"not within {timeout} s: {what}"
        time.sleep(0.2)


def _held(check, hold_s=1.0):
    """A predicate true once ``check`` has held for ``hold_s`` (a file being created is not yet
    a file being written)."""
    since = []

    def ready():
        if not check():
            since.clear()
            return False
        since[:] = since or [time.monotonic()]
        return time.monotonic() - since[0] >= hold_s
    return ready


def _files(d):
    """{relative path: (size, mtime)} of every file under ``d``."""
    return {str(f.relative_to(d)): (f.stat().st_size, f.stat().st_mtime_ns) for f in d.rglob("*") if f.is_file()}


def _gone_then_quiet(commands, outs):
    """Each command exits; no process of its group is alive GONE_S after its signal; its outputs
    are unchanged QUIET_S later (no orphaned worker writing). Returns the commands' statuses."""
    codes = [c.p.wait(timeout=60) for c in commands]
    for c in commands:
        time.sleep(max(0.0, c.signalled + GONE_S - time.monotonic()))
        assert c.group() == [], (c.p.args, c.group())
    before = [_files(d) for d in outs]
    time.sleep(QUIET_S)
    assert [_files(d) for d in outs] == before
    return codes


def _cleanup(commands):
    for c in commands:
        for pid in c.group():
            os.kill(pid, signal.SIGKILL)


@pytest.mark.slow          # the 5 s and 30 s waits the check needs, beside the pools' start: about 50 s
def test_pools_stop_with_their_command_and_write_nothing_after(tmp_path):
    """A sweep of a key that enters the physics (one pass per value on a pool of 2) stopped by
    SIGTERM to its parent, the same by SIGINT to its parent alone and by SIGKILL to its parent
    (the workers then get SIGTERM from the kernel), and a local Monte Carlo pool by SIGTERM to its
    parent: every worker stops, each sweep run says "interrupted" in its INCOMPLETE (not "in
    progress"), no summary.json, no member's .part; one line says what stopped (not for SIGKILL)."""
    sweeps = {name: tmp_path / name for name in ("sweep-term", "sweep-int", "sweep-kill")}
    mc = tmp_path / "mc"
    commands = {name: Command(tmp_path, name, "sweep", "static-reversal", "--param", "turntable.rate_dps=5,7",
                              "--hours", 0.05, "--jobs", 2, "--out", out) for name, out in sweeps.items()}
    # members of 0.5 h, a second each: the .part of 0.05 h ones lasted 0.1 s, too short to be seen
    # on a quiet machine
    commands["mc"] = Command(tmp_path, "mc", "dataset", "static-reversal", "--hours", 0.5, "--monte-carlo", 4,
                             "--out", mc)
    try:
        signals = {"sweep-term": signal.SIGTERM, "sweep-int": signal.SIGINT, "sweep-kill": signal.SIGKILL}
        todo = dict(signals, mc=signal.SIGTERM)
        ready = {name: (lambda out=out: len(list(out.glob("*/INCOMPLETE"))) == 2) for name, out in sweeps.items()}
        ready["mc"] = lambda: any(mc.glob("member-*.h5.part"))
        _wait(lambda: not todo or _send_ready(todo, ready, commands), "every command's workers in the physics")
        codes = dict(zip(commands, _gone_then_quiet(list(commands.values()), [*sweeps.values(), mc])))
    finally:
        _cleanup(commands.values())
    assert codes == {"sweep-term": 143, "sweep-int": 130, "sweep-kill": -signal.SIGKILL, "mc": 143}
    for name, out in sweeps.items():
        marks = [p.read_text() for p in out.glob("*/INCOMPLETE")]
        assert len(marks) == 2 and all("interrupted at" in m for m in marks), (name, marks)
        assert not list(out.rglob("summary.json")) and not (out / "sweep.json").exists()
    for name, says in (("sweep-term", "sweep stopped by SIGTERM"), ("sweep-int", "sweep stopped by SIGINT"),
                       ("mc", "dataset stopped by SIGTERM")):
        err = commands[name].stderr()
        assert says in err and "Traceback" not in err and "leaked" not in err, (name, err)
    assert not list(mc.glob("*.part"))
    json.loads((mc / "index.json").read_text())           # the members made so far: a rerun resumes


def _send_ready(todo, ready, commands):
    """Signal each command of ``todo`` ({name: signal, or (signal, to the group)}) once it is
    ``ready``; True once all are sent."""
    for name in [n for n in todo if ready[n]()]:
        sig = todo.pop(name)
        commands[name].signal(*sig if isinstance(sig, tuple) else (sig,))
    return not todo


def test_sigterm_and_sighup_stop_run_dataset_and_view_as_ctrl_c_does(tmp_path):
    """SIGTERM to run and SIGHUP to dataset's process group, in the physics, and SIGTERM to a live
    viewer serving: exit 128 + N, one line naming the signal and the outputs, INCOMPLETE says
    "interrupted" and run.h5.part is kept (as after Ctrl-C); the dataset's .part is removed; the
    viewer's process (its physics thread, its server) is gone."""
    run_dir, dataset = tmp_path / "run", tmp_path / "d.h5"
    commands = {"run": Command(tmp_path, "run", "run", "static-reversal", "--hours", 0.5, "--dataset", "--quiet",
                               "--out", run_dir),
                "dataset": Command(tmp_path, "dataset", "dataset", "static-reversal", "--hours", 0.5, "--quiet",
                                   "--out", dataset),
                "view": Command(tmp_path, "view", "view", "static-reversal", "--live", "--hours", 0.5)}
    run, ds, view = commands.values()
    ready = {"run": _held(lambda: (run_dir / "run.h5.part").exists()),           # its writer open: the physics
             "dataset": _held(lambda: (tmp_path / "d.h5.part").exists()),
             "view": lambda: "serving" in view.out_path.read_text()}
    todo = {"run": (signal.SIGTERM, True), "dataset": (signal.SIGHUP, True), "view": (signal.SIGTERM, False)}
    try:
        _wait(lambda: not todo or _send_ready(todo, ready, commands), "the .part files and the viewer")
        codes = [c.p.wait(timeout=60) for c in (run, ds, view)]
        time.sleep(max(0.0, view.signalled + GONE_S - time.monotonic()))
        assert view.group() == []
    finally:
        _cleanup((run, ds, view))
    assert codes == [143, 129, 143]
    assert view.stderr().strip().splitlines() == ["rotsins: view stopped by SIGTERM; nothing written"]
    err = run.stderr().strip().splitlines()
    assert err == [f"rotsins: run stopped by SIGTERM; the partial outputs in {run_dir} are marked incomplete "
                   "(INCOMPLETE, *.h5.part), no summary written"]
    assert "interrupted at" in (run_dir / "INCOMPLETE").read_text() and "SIGTERM" in (run_dir / "INCOMPLETE").read_text()
    assert (run_dir / "run.h5.part").exists() and not (run_dir / "summary.json").exists()
    assert ds.stderr().strip().splitlines() == [f"rotsins: dataset stopped by SIGHUP; {dataset} not written "
                                                f"(its partial {dataset}.part removed)"]
    assert not dataset.exists() and not (tmp_path / "d.h5.part").exists()


@pytest.mark.slow          # a Dask LocalCluster started twice
def test_dask_batch_interrupted_then_resumed_without_dask_on_the_terminal(tmp_path):
    """A Monte Carlo batch on a local Dask cluster (--workers 8 capped at the cores and the 3
    members), SIGINT to its group once a member is made: exit 130, one line, no process left, no
    .part; distributed's logging in dask.log, not on the terminal. The same command then makes the
    rest (resuming), again with nothing of Dask's on the terminal."""
    out = tmp_path / "mc"
    args = ("dataset", "static-reversal", "--hours", 0.02, "--monte-carlo", 3, "--workers", 8, "--out", out)
    c = Command(tmp_path, "first", *args)
    try:
        _wait(lambda: (out / "index.json").exists() and json.loads((out / "index.json").read_text())["members"],
              "a member made")
        c.signal(signal.SIGINT, group=True)
        assert c.p.wait(timeout=60) == 130
        time.sleep(max(0.0, c.signalled + GONE_S - time.monotonic()))
        assert c.group() == []
    finally:
        _cleanup([c])
    assert c.stderr().strip().splitlines() == [f"rotsins: dataset stopped by SIGINT; the members finished are in "
                                               f"{out} (index.json); the same command makes the rest"]
    assert not list(out.glob("*.part")) and (out / "dask.log").exists()
    done = len(json.loads((out / "index.json").read_text())["members"])
    again = subprocess.run(ROTSINS + [str(a) for a in args], capture_output=True, text=True, timeout=READY_S)
    assert again.returncode == 0 and again.stderr == ""
    assert f"--workers 8: {min(os.cpu_count(), 3)} Dask workers" in again.stdout
    assert f"resuming: {done} member(s) complete" in again.stdout
    assert len(json.loads((out / "index.json").read_text())["members"]) == 3


@pytest.mark.slow          # two local Dask clusters started, and the 5 s and 30 s waits
@pytest.mark.dask
def test_run_and_dataset_on_a_local_cluster_stop_with_every_worker(tmp_path):
    """run --scheduler local:2 stopped by SIGTERM to its parent alone, a single dataset on
    local:2 by SIGINT to its group (Ctrl-C), once their workers are in the physics (the outputs
    open and the worker processes up for 5 s): exit 128 + N, one line, no process of either
    group left (the workers ignore the signals: the command kills them), nothing written after;
    the run's INCOMPLETE says "interrupted", the dataset's .part is removed."""
    run_dir, dataset = tmp_path / "run", tmp_path / "d.h5"
    commands = {"run": Command(tmp_path, "run", "run", "static-reversal", "--hours", 0.5, "--quiet",
                               "--scheduler", "local:2", "--out", run_dir),
                "dataset": Command(tmp_path, "dataset", "dataset", "static-reversal", "--hours", 0.5, "--quiet",
                                   "--scheduler", "local:2", "--out", dataset)}
    run, ds = commands.values()
    ready = {"run": _held(lambda: (run_dir / "INCOMPLETE").exists() and len(run.group()) >= 3, 5.0),
             "dataset": _held(lambda: (tmp_path / "d.h5.part").exists() and len(ds.group()) >= 3, 5.0)}
    todo = {"run": signal.SIGTERM, "dataset": (signal.SIGINT, True)}
    try:
        _wait(lambda: not todo or _send_ready(todo, ready, commands), "the outputs open and the workers up")
        codes = _gone_then_quiet([run, ds], [run_dir, tmp_path])
    finally:
        _cleanup((run, ds))
    assert codes == [143, 130]
    assert run.stderr().strip().splitlines() == [f"rotsins: run stopped by SIGTERM; the partial outputs in {run_dir} "
                                                 "are marked incomplete (INCOMPLETE, *.h5.part), no summary written"]
    assert "interrupted at" in (run_dir / "INCOMPLETE").read_text() and not (run_dir / "summary.json").exists()
    assert ds.stderr().strip().splitlines() == [f"rotsins: dataset stopped by SIGINT; {dataset} not written "
                                                f"(its partial {dataset}.part removed)"]
    assert not dataset.exists() and not (tmp_path / "d.h5.part").exists()


def test_a_signal_inside_a_weak_reference_s_callback_waits_for_its_end():
    """A worker's signal raises its interrupt, except where Python would print it as
    "Exception ignored" and go on (a __del__, a weak reference's callback: a pool worker stopped
    inside a WeakValueDictionary's removal printed that traceback): interrupt._in_finalizer
    tells those frames, and the signal is sent again just after."""
    import gc
    import sys as _sys
    import weakref
    from rotsins_mj.jobs import interrupt

    class Thing:
        pass

    seen, thing = [], Thing()
    weakref.finalize(thing, lambda: seen.append(interrupt._in_finalizer(_sys._getframe())))
    del thing
    gc.collect()
    assert seen == [True]
    assert not interrupt._in_finalizer(_sys._getframe())
