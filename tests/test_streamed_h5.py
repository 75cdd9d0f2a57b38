"""The machine refusing an output: a filesystem too small for the run is refused before the
physics starts, in one line naming both sizes; a write that fails mid-run (a full disk, a file
size limit) stops the command with one line naming the file and the cause, exit 2, no
traceback, no crash, and no partial file left. Real filesystems: a small tmpfs where this
process may mount one, a file size limit (RLIMIT_FSIZE) on the command's process otherwise."""

import resource
import signal
import subprocess
import sys

import pytest

from conftest import ROTSINS, cli

#: Runs the command with the free-space check off, as if the disk filled after it.
UNCHECKED = ("import sys; import rotsins_mj.io.streamed_h5 as s, rotsins_mj.jobs.run as r; "
             "s.check_free = r.check_free = lambda *a: None; from rotsins_mj.cli import entry; "
             "sys.argv = ['rotsins'] + sys.argv[1:]; entry()")
COMMANDS = {"dataset": ["dataset", "static-reversal", "--hours", "0.02", "--out", "{d}/x.h5", "--quiet"],
            "run": ["run", "static-reversal", "--hours", "0.02", "--out", "{d}/r", "--quiet", "--dataset"]}


@pytest.fixture
def small_fs(tmp_path):
    """A 4 MB tmpfs, or a skip where this process may not mount one."""
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(mnt)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here (the file size limit tests stand in)")
    yield mnt
    subprocess.run(["umount", str(mnt)], check=True)


def _one_line(r):
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0]


def _left(d):
    """The files a command left below d, but a run's INCOMPLETE marker."""
    return sorted(str(p.relative_to(d)) for p in d.rglob("*") if p.is_file() and p.name != "INCOMPLETE")


@pytest.mark.parametrize("command", COMMANDS)
def test_too_small_a_filesystem_is_refused_before_the_physics(small_fs, command):
    args = [a.format(d=small_fs) for a in COMMANDS[command]]
    args[args.index("0.02")] = "1"                                   # an hour: 13 MB even without the dataset
    if command == "run":
        args.remove("--dataset")
    line = _one_line(cli(*args))
    assert "needs" in line and "MB free" in line and str(small_fs) in line, line
    assert list(small_fs.iterdir()) == []


@pytest.mark.parametrize("command", COMMANDS)
def test_a_disk_that_fills_mid_run(small_fs, command):
    r = subprocess.run([sys.executable, "-c", UNCHECKED, *[a.format(d=small_fs) for a in COMMANDS[command]]],
                       capture_output=True, text=True, timeout=300)
    line = _one_line(r)
    assert "No space left on device" in line and "partial file is removed" in line, line
    assert _left(small_fs) == []


def _file_size_limit():
    resource.setrlimit(resource.RLIMIT_FSIZE, (3_000_000, 3_000_000))
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)       # the write then fails with EFBIG instead


@pytest.mark.parametrize("command", COMMANDS)
def test_a_file_size_limit_mid_run(tmp_path, command):
    """The one case in which HDF5 cannot even close the file (no write past the limit succeeds):
    still one line and exit 2, not the segmentation fault of the interpreter's teardown."""
    r = subprocess.run(ROTSINS + [a.format(d=tmp_path) for a in COMMANDS[command]], capture_output=True, text=True,
                       timeout=300, preexec_fn=_file_size_limit)
    line = _one_line(r)
    assert "File too large" in line and str(tmp_path) in line, line
    assert _left(tmp_path) == []


def test_a_monte_carlo_batch_too_large_for_its_filesystem_is_refused_before_the_physics(small_fs):
    line = _one_line(cli("dataset", "static-reversal", "--hours", "0.01", "--monte-carlo", "3",
                         "--out", small_fs / "mc"))
    assert "needs" in line and "MB free" in line and str(small_fs / "mc") in line, line
    assert list(small_fs.iterdir()) == []
