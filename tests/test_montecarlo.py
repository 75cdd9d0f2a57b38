"""Monte Carlo batches: members share one truth to the bit and differ in their errors, the same base
seed gives the same bytes on the local pool and on a Dask LocalCluster, a rerun resumes (complete
members, checksum verified, are not redone; a failing member is reported without losing the others),
the summary's statistics are the members' maxima; bad input is one line. Real physics
(static-reversal, 0.02 h), real HDF5 files, a real Dask cluster.
"""

import json
import os
import shutil
import signal
import subprocess

import h5py
import numpy as np
import pytest

from rotsins_mj.io import open_dataset
from rotsins_mj import scenario, units
from rotsins_mj.jobs.montecarlo import INDEX, member_seed, run_batch, sha256
from rotsins_mj.refusal import UserError
from rotsins_mj.nav.schemes import SCHEMES
from conftest import ROTSINS

N, SEED = 3, 5


@pytest.fixture(scope="module")
def sc():
    return scenario.load("static-reversal", hours=0.02)


@pytest.fixture(scope="module")
def local(sc, tmp_path_factory):
    """A 3-member batch with navigation on the local process pool."""
    out = tmp_path_factory.mktemp("mc") / "local"
    lines = []
    index = run_batch(sc, out, N, base_seed=SEED, nav=True, workers=2, report=lines.append)
    return out, index, lines


def _checksums(out):
    index = json.loads((out / INDEX).read_text())
    return index["truth"]["sha256"], [m["sha256"] for m in index["members"]]


def test_members_share_one_truth_and_differ_in_errors(local):
    out, index, lines = local
    assert sum(line.startswith("physics:") for line in lines) == 1        # the physics ran once
    assert [m["index"] for m in index["members"]] == list(range(N)) and index["failed"] == {}
    with h5py.File(out / "truth.h5", "r") as t:
        truth = {k: t[f"truth/{k}"][()] for k in t["truth"]}
        ideal = t["imu_ideal/dvel"][()]
        np.testing.assert_array_equal(t["imu/dtheta"][()], t["imu_ideal/dtheta"][()])   # no sensor errors
        assert np.abs(truth["drive"]).max() > 0                           # the rate instability is in it
    measured = []
    for m in index["members"]:
        path = out / m["file"]
        assert m["seed"] == member_seed(SEED, m["index"]) and m["physics_seed"] == SEED
        assert m["sha256"] == sha256(path)
        with open_dataset(path) as ds:
            assert ds.attrs["seed"] == m["seed"] and ds.attrs["mc_index"] == m["index"]
            assert ds.attrs["mc_base_seed"] == SEED and set(ds.nav) == set(SCHEMES)
            for k, v in truth.items():
                np.testing.assert_array_equal(getattr(ds.truth, k)[()], v, err_msg=k)
            np.testing.assert_array_equal(ds.imu_ideal.dvel[()], ideal)
            measured.append(ds.imu.dtheta[()])
            # each member's measurement is its own realized errors applied to the shared ideal stream
            e = ds.errors.gyro
            rebuilt = (ds.imu_ideal.dtheta[()] @ e.matrix[()].T + e.scale_asym[()] * np.abs(ds.imu_ideal.dtheta[()])
                       + e.bias[()] / 200 + e.white[()] + e.quantization[()])
            np.testing.assert_allclose(rebuilt, measured[-1], rtol=0, atol=1e-18)
    assert len({m["seed"] for m in index["members"]}) == N
    for a in measured[1:]:
        assert np.abs(a - measured[0]).max() > 1e-9                       # different ARW realizations


def test_summary_is_the_statistics_of_the_members_maxima(local):
    out, index, _ = local
    summ = json.loads((out / "summary.json").read_text())
    assert summ["members"] == N and (out / "summary.png").stat().st_size > 10_000
    md = (out / "summary.md").read_text()
    assert "| improved | max horizontal position error, m |" in md and "95th percentile" in md
    for s in ("improved", "conventional"):
        for m in ("level_arcsec", "heading_arcsec", "vel_mps", "pos_m"):
            x = np.array([e["maxima"][s][m] for e in index["members"]])
            st = summ["schemes"][s][m]
            assert st["mean"] == pytest.approx(x.mean()) and st["std"] == pytest.approx(x.std(ddof=1))
            assert st["p95"] == pytest.approx(np.percentile(x, 95)) and st["std"] > 0
    # a member's recorded maximum heading error is the one in its navigation output
    with h5py.File(out / index["members"][1]["file"], "r") as f:
        q, qt = f["nav/improved/q_nb"][()], f["truth/q_nb"][()]
    dq = np.einsum("...ij,...j->...i", _left(qt), q * [1, -1, -1, -1])    # q_true * conj(q_est)
    heading = np.abs(2 * dq[:, 3] * np.sign(dq[:, 0])).max() / units.ARCSEC
    assert heading == pytest.approx(index["members"][1]["maxima"]["improved"]["heading_arcsec"], rel=1e-6)


def _left(p):
    """Matrix of left quaternion multiplication by p (w-first)."""
    w, x, y, z = p.T
    return np.stack([np.stack([w, -x, -y, -z], -1), np.stack([x, w, -z, y], -1),
                     np.stack([y, z, w, -x], -1), np.stack([z, -y, x, w], -1)], -2)


@pytest.mark.dask
def test_dask_local_cluster_gives_the_same_bytes(local, sc, tmp_path):
    """Two Dask workers, started and stopped here: the same files (checksums) as the local pool."""
    pytest.importorskip("dask.distributed")
    out = tmp_path / "dask"
    run_batch(sc, out, N, base_seed=SEED, nav=True, dask_workers=2, report=lambda line: None)
    assert _checksums(out) == _checksums(local[0])


@pytest.mark.dask
def test_killing_a_dask_worker_loses_no_member(local, sc, tmp_path):
    """A cluster this test starts (two workers) and addresses as --scheduler would: one worker is
    SIGKILLed as the first member comes back; Dask reruns its work elsewhere, every member is
    made, and the files are the local pool's (members do not depend on N)."""
    dd = pytest.importorskip("dask.distributed")
    out = tmp_path / "killed"
    killed = []

    def report(line):
        if line.startswith("member") and not killed:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    with dd.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            dd.Client(cluster) as client:
        pids = list(client.run(os.getpid).values())
        index = run_batch(sc, out, N + 1, base_seed=SEED, nav=True, scheduler=cluster.scheduler_address,
                          report=report)
    assert killed and [m["index"] for m in index["members"]] == list(range(N + 1))
    truth, members = _checksums(out)
    assert (truth, members[:N]) == _checksums(local[0])


def test_resume_skips_complete_members_and_survives_a_failing_one(local, sc, tmp_path):
    out = tmp_path / "resume"
    shutil.copytree(local[0], out)
    with open(out / "member-0000.h5", "ab") as fh:                        # damaged: its checksum fails
        fh.write(b"\0")
    (out / "member-0002.h5").unlink()                                     # lost, and now it cannot
    (out / "member-0002.h5").mkdir()                                      # be written: it fails
    lines = []
    with pytest.raises(UserError) as e:
        run_batch(sc, out, N, base_seed=SEED, nav=True, workers=2, report=lines.append)
    assert "1 of 3 members failed (members [2]" in str(e.value) and "\n" not in str(e.value)
    assert not any(line.startswith("physics:") for line in lines)         # the truth is not redone
    assert "resuming: 1 member(s) complete (checksums verified), 2 to make" in lines
    index = json.loads((out / INDEX).read_text())
    assert [m["index"] for m in index["members"]] == [0, 1] and list(index["failed"]) == ["2"]
    (out / "member-0002.h5").rmdir()
    lines = []
    run_batch(sc, out, N, base_seed=SEED, nav=True, workers=2, report=lines.append)
    assert "resuming: 2 member(s) complete (checksums verified), 1 to make" in lines
    assert _checksums(out) == _checksums(local[0])


def test_vary_physics_draws_the_turntable_per_member(tmp_path):
    sc = scenario.load("static-reversal", hours=0.005)
    out = tmp_path / "vary"
    index = run_batch(sc, out, 2, base_seed=SEED, vary_physics=True, workers=2, report=lambda line: None)
    assert not (out / "truth.h5").exists()
    drives = []
    for m in index["members"]:
        assert m["physics_seed"] == m["seed"]
        with open_dataset(out / m["file"]) as ds:
            drives.append(ds.truth.drive[()])
    assert np.abs(drives[0] - drives[1]).max() > 0


@pytest.mark.parametrize("args, words", [
    (["--nav"], "--nav applies to a batch only"),
    (["--monte-carlo", "2", "--scheduler", "tcp://127.0.0.1:9"], "cannot reach the Dask scheduler"),
    (["--monte-carlo", "0"], "--monte-carlo = 0: allowed 1 to 100000"),
])
def test_bad_batch_input_is_one_line(tmp_path, args, words):
    """One error line (argparse's own errors put its usage lines before it); no output made."""
    if "--scheduler" in args:
        pytest.importorskip("dask.distributed")
    r = subprocess.run(ROTSINS + ["dataset", "static-reversal", "--hours", "0.02", "--out", str(tmp_path / "b"),
                                  *args], capture_output=True, text=True)
    lines = [line for line in r.stderr.splitlines() if "error:" in line]
    assert r.returncode == 2 and len(lines) == 1 and words in lines[0] and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "b").exists()


def test_out_that_is_a_file_or_another_batch_is_refused(local, sc, tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    with pytest.raises(UserError, match="--out is a file"):
        run_batch(sc, f, 2, base_seed=SEED)
    with pytest.raises(UserError, match="holds a batch with other base_seed"):
        run_batch(sc, local[0], N, base_seed=SEED + 1, nav=True)


@pytest.mark.slow
@pytest.mark.dask
def test_twenty_members_of_one_hour_on_the_pool_and_on_dask(tmp_path):
    """At full size: 20 members of 1 h static-reversal on the local pool and on a two-worker
    LocalCluster: the same files, the physics once per batch."""
    pytest.importorskip("dask.distributed")
    sc = scenario.load("static-reversal", hours=1.0)
    sums = []
    for kw in ({"workers": 2}, {"dask_workers": 2}):
        lines = []
        out = tmp_path / next(iter(kw))
        index = run_batch(sc, out, 20, base_seed=SEED, report=lines.append, **kw)
        assert sum(line.startswith("physics:") for line in lines) == 1 and len(index["members"]) == 20
        sums.append(_checksums(out))
    assert sums[0] == sums[1]
