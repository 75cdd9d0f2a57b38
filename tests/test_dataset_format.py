"""The dataset format: round trip to the bit, interrupted runs never taken for complete, bad files
refused in one line, docs/dataset-format.md covering the file, and the format enough on its own: an
independent strapdown written from the doc recomputes the closure.
"""

import math
import re
import shutil
import signal
import subprocess
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from rotsins_mj.io import dataset_writer, open_dataset
from rotsins_mj import scenario
from rotsins_mj.io.dataset_writer import DatasetWriter
from rotsins_mj.pipeline import error_models, stream
from rotsins_mj.refusal import UserError
from conftest import ROTSINS

DOC = Path(__file__).resolve().parents[1] / "docs" / "dataset-format.md"


def _bits(a):
    """An array's bytes as integers: equality is bit equality (NaN and -0.0 included)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    return a.view(np.uint64)


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """A 0.02 h static-reversal run with every error on, written by the real writer (its written
    pages dropped from the page cache after every chunk, as a long run's are every 100), and the
    arrays that went into it, concatenated from the chunks as they were written."""
    sc = scenario.load("static-reversal", hours=0.02)
    models = error_models(sc, 11)
    path = tmp_path_factory.mktemp("fmt") / "run.h5"
    got = {}
    with pytest.MonkeyPatch.context() as mp, DatasetWriter(path, sc, 11, models) as w:
        mp.setattr(dataset_writer, "_DROP_EVERY", 1)
        for c in (s.chunk for s in stream(sc, models, schemes=())):
            w.write(c)
            parts = {"imu_ideal/dtheta": c.ideal.imu.dtheta, "imu_ideal/dvel": c.ideal.imu.dvel,
                     "imu/dtheta": c.imu.dtheta, "imu/dvel": c.imu.dvel, "encoder/angle": c.encoder}
            parts.update({f"truth/{k}": getattr(c.ideal.truth, k) for k in
                          ("q_ns", "q_nb", "vel_enu", "lla", "turntable_angle", "mount", "drive",
                           "gravity_disturbance")})
            parts.update({f"errors/{k}": v for k, v in c.realized.items()})
            for k, v in parts.items():
                got.setdefault(k, []).append(np.array(v))
    return path, {k: np.concatenate(v) for k, v in got.items()}, models


def test_round_trip_to_the_bit(written):
    path, got, models = written
    n = 0.02 * 3600 * 200
    with open_dataset(path) as ds, h5py.File(path, "r") as f:
        assert ds.n == n and ds.rate == 200 and ds.attrs["seed"] == 11 and ds.nav == {}
        views = {"imu_ideal/dtheta": ds.imu_ideal.dtheta, "imu_ideal/dvel": ds.imu_ideal.dvel,
                 "imu/dtheta": ds.imu.dtheta, "imu/dvel": ds.imu.dvel, "encoder/angle": ds.encoder_angle,
                 "errors/encoder/error": ds.errors.encoder_error}
        views.update({f"truth/{k}": getattr(ds.truth, k) for k in
                      ("q_ns", "q_nb", "vel_enu", "lla", "turntable_angle", "mount", "drive",
                       "gravity_disturbance")})
        for s in ("gyro", "accel"):
            views.update({f"errors/{s}/{k}": getattr(getattr(ds.errors, s), k)
                          for k in ("bias", "white", "quantization")})
        assert set(views) == set(got)
        for k, v in got.items():
            assert v.shape == f[k].shape, k
            np.testing.assert_array_equal(_bits(views[k][:]), _bits(v), err_msg=k)
            np.testing.assert_array_equal(_bits(f[k][:]), _bits(v), err_msg=k)
            assert f[k].dtype == np.float64 and f[k].chunks is None      # contiguous: one plain write per chunk
        for k, v in models.sensors.per_run().items():
            np.testing.assert_array_equal(_bits(f["errors/" + k][()]), _bits(v), err_msg=k)
        for k, v in models.sensors.unit.draws().items():
            np.testing.assert_array_equal(_bits(ds.unit[k][()]), _bits(v), err_msg=k)
        assert ds.attrs["unit_seed"] == 0
        # time is the integer epoch index over the rate, in float64, exactly
        np.testing.assert_array_equal(ds.time[:], np.arange(n + 1) / 200.0)
        # the measurement is in the file: the recorded errors rebuild it
        assert np.abs(got["imu/dtheta"] - got["imu_ideal/dtheta"]).max() > 0


def test_compressed_file_holds_the_same_bits(written, tmp_path):
    """--compress changes the storage only: gzip on every row array (chunks of the pipeline's
    4000 epochs), the same values."""
    path = written[0]
    sc = scenario.load("static-reversal", hours=0.02)
    models = error_models(sc, 11)                      # fresh: the streams carry state
    comp = tmp_path / "c.h5"
    with DatasetWriter(comp, sc, 11, models, compress=True) as w:
        for c in (s.chunk for s in stream(sc, models, schemes=())):
            w.write(c)
    with h5py.File(path) as f, h5py.File(comp) as g:
        for k in ("imu/dtheta", "truth/q_ns", "errors/gyro/white", "encoder/angle", "time"):
            assert f[k].compression is None and g[k].compression == "gzip" and g[k].chunks[0] == 4000, k
            np.testing.assert_array_equal(_bits(f[k][:]), _bits(g[k][:]), err_msg=k)


def test_ideal_chunks_replay_the_stream(written):
    path, got, _ = written
    with open_dataset(path) as ds:
        chunks = list(ds.ideal_chunks(5000))
    assert [c.imu.i0 for c in chunks] == [0, 5000, 10000] and chunks[0].truth.i0 == 0
    assert [c.truth.i0 for c in chunks[1:]] == [5001, 10001]
    np.testing.assert_array_equal(np.concatenate([c.imu.dvel for c in chunks]), got["imu_ideal/dvel"])
    np.testing.assert_array_equal(np.concatenate([c.truth.q_ns for c in chunks]), got["truth/q_ns"])


def test_doc_covers_every_array_and_attribute(written):
    """Every array and root attribute in a real file is in the doc's tables, with the units the
    file states."""
    path = written[0]
    doc = DOC.read_text()
    table = dict(re.findall(r"^\| `/([\w/<>]+)` \| [^|]+ \| ([^|]+) \|", doc, re.M))
    arrays = []
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: arrays.append((name, obj)) if isinstance(obj, h5py.Dataset) else None)
        attrs = set(f.attrs)
        assert len(arrays) == 37
        for name, ds in arrays:
            assert name in table, f"/{name} is not documented"
            assert table[name].strip() == ds.attrs["units"].split(" (")[0], name
    rows = [r for r in re.findall(r"^\| ((?:`\w+`(?:, )?)+) \|", doc, re.M)]
    names = {x for r in rows for x in re.findall(r"`(\w+)`", r)}
    assert {"schema_version", "complete", "mc_index"} <= names and attrs <= names, attrs - names


def _copy(src, dst):
    shutil.copyfile(src, dst)
    return dst


def _refused(path, *words):
    with pytest.raises(UserError) as e:
        open_dataset(path)
    msg = str(e.value)
    assert "\n" not in msg and str(path) in msg
    for w in words:
        assert w in msg, msg
    return msg


def test_bad_files_are_refused_in_one_line(written, tmp_path):
    src = written[0]
    p = _copy(src, tmp_path / "v5.h5")
    with h5py.File(p, "r+") as f:
        f.attrs["schema_version"] = 5
    _refused(p, "schema_version 5", "reads schema_version 1, 2, 3, 4")
    p = _copy(src, tmp_path / "nogroup.h5")
    with h5py.File(p, "r+") as f:
        del f["truth/mount"]
    _refused(p, "missing dataset /truth/mount")
    p = _copy(src, tmp_path / "shape.h5")
    with h5py.File(p, "r+") as f:
        del f["errors/gyro/matrix"]
        f["errors/gyro"].create_dataset("matrix", data=np.eye(2))
    _refused(p, "/errors/gyro/matrix", "expected float64 (3, 3)")
    p = tmp_path / "truncated.h5"
    p.write_bytes(src.read_bytes()[: src.stat().st_size // 2])
    _refused(p, "not a readable HDF5 file")
    p = _copy(src, tmp_path / "notdone.h5")
    with h5py.File(p, "r+") as f:
        f.attrs["complete"] = False
    _refused(p, "incomplete")
    _refused(_copy(src, tmp_path / "x.h5.part"), "incomplete", ".part")
    _refused(tmp_path / "absent.h5", "no such dataset file")
    p = tmp_path / "text.h5"
    p.write_text("not hdf5\n")
    _refused(p, "not a readable HDF5 file")


TURNTABLE_ARRAYS = ("encoder/angle", "truth/turntable_angle", "truth/drive", "errors/encoder/error")


def _as_schema_1(src, dst):
    """A copy of a single-axis file of today as schema_version 1 wrote it: the turntable's arrays
    1-D, no turntable_axes attribute."""
    shutil.copyfile(src, dst)
    with h5py.File(dst, "r+") as f:
        f.attrs["schema_version"] = 1
        del f.attrs["turntable_axes"]
        del f["truth/gravity_disturbance"]
        for path in TURNTABLE_ARRAYS:
            data, units = f[path][:, 0], f[path].attrs["units"]
            del f[path]
            f.create_dataset(path, data=data).attrs["units"] = units
    return dst


def test_a_schema_1_file_reads_as_one_axis(written, tmp_path):
    """A dataset of before several turntable axes (schema_version 1: single-axis, the turntable's
    arrays 1-D) still opens, as a file of the one axis z: each of those arrays one column, to the
    bit the file of today's, in its views, its replayed stream and its CSV export (the same
    bytes)."""
    from rotsins_mj.io.export import export
    path = written[0]
    old = _as_schema_1(path, tmp_path / "v1.h5")
    with open_dataset(path) as new, open_dataset(old) as ds:
        assert (ds.version, ds.axes, new.version, new.axes) == (1, ("z",), 4, ("z",))
        views = lambda d: (d.encoder_angle, d.truth.turntable_angle, d.truth.drive, d.errors.encoder_error)
        for got, want in zip(views(ds), views(new)):
            assert got.shape == want.shape == (new.n + 1, 1) and len(got) == len(want)
            np.testing.assert_array_equal(_bits(got[:]), _bits(want[:]))
            np.testing.assert_array_equal(_bits(got[5:900:7, 0]), _bits(want[5:900:7, 0]))
        for a, b in zip(ds.ideal_chunks(5000), new.ideal_chunks(5000)):
            assert a.truth.axes == b.truth.axes == ("z",)
            np.testing.assert_array_equal(_bits(a.truth.turntable_angle), _bits(b.truth.turntable_angle))
    export(old, "csv", tmp_path / "v1")
    export(path, "csv", tmp_path / "v2")
    assert (tmp_path / "v1" / "truth.csv").read_text() == _without_gravity((tmp_path / "v2" / "truth.csv").read_text())


def _without_gravity(csv):
    """A CSV text without the columns of /truth/gravity_disturbance (added in schema_version 4)."""
    rows = [line.split(",") for line in csv.splitlines(keepends=True)]
    keep = [j for j, h in enumerate(rows[0]) if not h.startswith("gravity_disturbance")]
    return "".join(",".join(r[j] for j in keep) for r in rows)


def test_a_dual_axis_file_has_a_column_per_axis(tmp_path):
    """The dual-axis model's dataset: turntable_axes "z x", the turntable's arrays (N + 1, 2), the
    outer axis in column 0; the encoder relation holds per column; the CSV export names each
    column by its axis."""
    from rotsins_mj.io.export import export
    from rotsins_mj.studies import DUAL_AXIS
    sc = scenario.load("static-reversal", hours=0.002, changes=[DUAL_AXIS]).with_steps(dwell_before_s=1.0)
    models = error_models(sc, 5)
    path = tmp_path / "dual.h5"
    with DatasetWriter(path, sc, 5, models) as w:
        for c in (s.chunk for s in stream(sc, models, schemes=())):
            w.write(c)
    with open_dataset(path) as ds:
        assert ds.axes == ("z", "x") and ds.attrs["turntable_axes"] == "z x"
        for arr in (ds.encoder_angle, ds.truth.turntable_angle, ds.truth.drive, ds.errors.encoder_error):
            assert arr.shape == (ds.n + 1, 2)
        a = ds.truth.turntable_angle[:]
        assert np.ptp(a[:, 0]) > 0.01 and np.ptp(a[:, 1]) < 1e-3          # the first step turns z
        np.testing.assert_allclose(ds.encoder_angle[:], a + ds.errors.encoder_error[:], rtol=0, atol=1e-15)
    export(path, "csv", tmp_path / "csv")
    header = (tmp_path / "csv" / "truth.csv").read_text().splitlines()[0].split(",")
    for name in ("turntable_angle", "drive", "encoder_angle", "encoder_error"):
        assert [h for h in header if h.startswith(name)] == [f"{name}_z [rad]", f"{name}_x [rad]"], header


def test_killed_run_is_never_taken_for_complete(tmp_path):
    """SIGKILL a real `rotsins dataset` midway: no file under the final name, and the .part left
    behind (or a copy of it renamed to look finished) is refused as incomplete or unreadable."""
    out = tmp_path / "killed.h5"
    part = tmp_path / "killed.h5.part"
    proc = subprocess.Popen(ROTSINS + ["dataset", "static-reversal", "--hours", "0.1", "--out", str(out),
                                       "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t0 = time.monotonic()
        while not (part.exists() and part.stat().st_size > 200_000):        # chunks in
            assert proc.poll() is None, "the run ended before it could be killed"
            assert time.monotonic() - t0 < 60
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    finally:
        proc.kill()
    assert proc.returncode == -signal.SIGKILL
    assert not out.exists() and part.exists()
    _refused(part, "incomplete")
    fake = _copy(part, tmp_path / "looks-finished.h5")
    msg = _refused(fake)
    assert "incomplete" in msg or "not a readable HDF5 file" in msg
    try:                                              # and plain h5py sees it too, if it opens
        with h5py.File(fake, "r") as f:
            assert not f.attrs["complete"]
    except OSError:
        pass


# -- the format on its own: a strapdown written from docs/dataset-format.md, numpy and math only --

_A, _F = 6378137.0, 1 / 298.257223563
_E2, _B = _F * (2 - _F), _A * (1 - _F)
_W_IE, _GM, _GE, _GP = 7.292115e-5, 3.986004418e14, 9.7803253359, 9.8321849378
_K, _M = _B * _GP / (_A * _GE) - 1, _W_IE**2 * _A**2 * _B / _GM


def _radii(lat):
    s2 = np.sin(lat) ** 2
    r_n = _A / np.sqrt(1 - _E2 * s2)
    return r_n * (1 - _E2) / (1 - _E2 * s2), r_n


def _gravity(lat, h):
    s2 = math.sin(lat) ** 2
    return _GE * (1 + _K * s2) / math.sqrt(1 - _E2 * s2) * (1 - 2 / _A * (1 + _F + _M - 2 * _F * s2) * h
                                                            + 3 * h * h / _A**2)


def _gravitation_gradient(lla):
    """(3, 3) 1/s^2, ENU: the gradient of gravitation at ``lla`` (lat, lon, h), normal gravity's
    (-g/R horizontally, -dg/dh vertically, by differences) plus the centrifugal part [w_ie x]^2."""
    lat, _, h = lla
    r_m, r_n = _radii(lat)
    g = _gravity(lat, h)
    w = np.array([0.0, _W_IE * math.cos(lat), _W_IE * math.sin(lat)])
    G = np.diag([-g / (r_n + h), -g / (r_m + h), -(_gravity(lat, h + 1.0) - _gravity(lat, h - 1.0)) / 2.0])
    return G + np.outer(w, w) - (w @ w) * np.eye(3)


def _dcm(q):
    """Quaternions (n, 4), w-first -> rotation matrices (n, 3, 3)."""
    w, x, y, z = q.T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def _rv2q(v):
    """Rotation vectors (n, 3) -> quaternions (n, 4), w-first."""
    a = np.linalg.norm(v, axis=-1, keepdims=True)
    k = np.where(a > 1e-6, np.sin(0.5 * a) / np.where(a > 0, a, 1.0), 0.5 - a**2 / 48)
    return np.concatenate([np.cos(0.5 * a), k * v], -1)


def _qmul(p, q):
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return (pw * qw - px * qx - py * qy - pz * qz, pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx, pw * qz + px * qy - py * qx + pz * qw)


def _qrot(q, v):
    w, x, y, z = q
    return ((1 - 2 * (y * y + z * z)) * v[0] + 2 * (x * y - w * z) * v[1] + 2 * (x * z + w * y) * v[2],
            2 * (x * y + w * z) * v[0] + (1 - 2 * (x * x + z * z)) * v[1] + 2 * (y * z - w * x) * v[2],
            2 * (x * z - w * y) * v[0] + 2 * (y * z + w * x) * v[1] + (1 - 2 * (x * x + y * y)) * v[2])


def _independent_closure(path):
    """Two-sample strapdown (coning, rotation + sculling, half-interval n-frame rotation) on
    /imu_ideal, each accelerometer brought to the IMU site from /errors/accel/lever_arms (the
    doc's size effect), from the truth at epoch 0, height and vertical velocity from the truth; returns
    the maximum attitude error (arcsec), horizontal velocity error (m/s), horizontal position
    error (m) against /truth."""
    with h5py.File(path, "r") as f:
        T = 1.0 / float(f.attrs["imu_rate_hz"])
        dth, dv = f["imu_ideal/dtheta"][:], f["imu_ideal/dvel"][:]
        arms = f["errors/accel/lever_arms"][:]
        q_t, v_t, p_t = f["truth/q_ns"][:], f["truth/vel_enu"][:], f["truth/lla"][:]
    n = len(dth)
    prev = lambda x: np.vstack([np.zeros((1, 3)), x[:-1]])
    # each accelerometer at its own point r_i: its own axis less the rigid block's (dw/dt x r_i +
    # w x (w x r_i)) over the interval (w from the gyros, dw/dt by central differences: the
    # reference may look ahead) and the gravitation gradient over r_i with the true attitude
    w = dth / T
    dw = (np.vstack([dth[1:], dth[-1:]]) - np.vstack([dth[:1], dth[:-1]])) / (2 * T)
    C_ns = _dcm(q_t)
    C_ns = 0.5 * (C_ns[:-1] + C_ns[1:])
    for i, r in enumerate(arms):
        grad = np.einsum("nj,jk,nk->n", C_ns[:, :, i], _gravitation_gradient(p_t[0]), C_ns @ r)
        dv[:, i] -= np.cross(dw, r)[:, i] + T * (w[:, i] * (w @ r) - r[i] * (w * w).sum(1) - grad)
    q_body = _rv2q(dth + np.cross(prev(dth), dth) / 12).tolist()
    dv_body = (dv + 0.5 * np.cross(dth, dv) + (np.cross(prev(dth), dv) + np.cross(prev(dv), dth)) / 12).tolist()
    q = tuple(q_t[0])
    ve, vn, vu = v_t[0]
    lat, lon, h = p_t[0]
    out = np.empty((n, 9))
    for k in range(n):
        r_m, r_n = _radii(lat)
        w_ie = (0.0, _W_IE * math.cos(lat), _W_IE * math.sin(lat))
        w_en = (-vn / (r_m + h), ve / (r_n + h), ve * math.tan(lat) / (r_n + h))
        z = [(a + b) * T for a, b in zip(w_ie, w_en)]
        d = _qrot(q, dv_body[k])
        d = (d[0] - 0.5 * (z[1] * d[2] - z[2] * d[1]), d[1] - 0.5 * (z[2] * d[0] - z[0] * d[2]))
        c = [2 * a + b for a, b in zip(w_ie, w_en)]
        ve1 = ve + d[0] - (c[1] * vu - c[2] * vn) * T
        vn1 = vn + d[1] - (c[2] * ve - c[0] * vu) * T
        vu1, h1 = v_t[k + 1, 2], p_t[k + 1, 2]
        h_m = 0.5 * (h + h1)
        lat1 = lat + 0.5 * (vn + vn1) * T / (r_m + h_m)
        _, r_n_m = _radii(0.5 * (lat + lat1))
        lon += 0.5 * (ve + ve1) * T / ((r_n_m + h_m) * math.cos(0.5 * (lat + lat1)))
        q = _qmul(tuple(_rv2q(-np.array([z]))[0]), _qmul(q, q_body[k]))
        s = math.sqrt(sum(x * x for x in q))
        q = tuple(x / s for x in q)
        ve, vn, vu, lat, h = ve1, vn1, vu1, lat1, h1
        out[k] = (*q, ve, vn, lat, lon, h)
    conj = q_t[1:] * [1.0, -1.0, -1.0, -1.0]
    w, x, y, zz = out[:, :4].T
    a, b, c, e = conj.T
    dq = np.stack([w * a - x * b - y * c - zz * e, w * b + x * a + y * e - zz * c,
                   w * c - x * e + y * a + zz * b, w * e + x * c - y * b + zz * a], -1)
    att = 2 * dq[:, 1:] * np.sign(dq[:, :1])
    r_m, r_n = _radii(p_t[1:, 0])
    dn = (out[:, 6] - p_t[1:, 0]) * (r_m + p_t[1:, 2])
    de = (out[:, 7] - p_t[1:, 1]) * (r_n + p_t[1:, 2]) * np.cos(p_t[1:, 0])
    return (np.abs(att).max() * 180 / math.pi * 3600, np.abs(out[:, 4:6] - v_t[1:, :2]).max(),
            np.hypot(dn, de).max())


@pytest.mark.parametrize("hours, bounds", [
    (0.1, (1e-3, 2e-5, 2e-3)),
    pytest.param(1.0, (0.01, 2e-4, 0.2), marks=pytest.mark.slow),
])
def test_format_alone_recomputes_the_closure(tmp_path, hours, bounds):
    """swing-four-position, ideal sensors, the core pipeline's 1 h closure bounds (0.01 arcsec,
    2e-4 m/s, 0.2 m) over 1 h (a slow test), and by default over 6 min (the swing on, 300 s
    dwell, then the turn to 180 deg) with the bounds scaled to 0.1 h by the error budget's growth
    (attitude and velocity linear, position quadratic): 0.001 arcsec, 2e-5 m/s, 2 mm. Measured
    over 6 min: 1.4e-5 arcsec, 1.4e-6 m/s, 1.4e-5 m (a point IMU's: 1.3e-5, 9.4e-7, 1.5e-5)."""
    out = tmp_path / "swing.h5"
    r = subprocess.run(ROTSINS + ["dataset", "swing-four-position", "--hours", str(hours), "--alignment-hours", "0", "--ideal", "--out",
                                  str(out), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    att, vel, pos = _independent_closure(out)
    print(f"independent closure, {hours:g} h: {att:.2e} arcsec, {vel:.2e} m/s, {pos:.2e} m")
    assert att < bounds[0] and vel < bounds[1] and pos < bounds[2]
    assert att > 0 and vel > 0 and pos > 0


def test_a_schema_2_file_reads_without_the_unit(written, tmp_path):
    """A dataset of before the IMU as built (schema_version 2: no accelerometer lever arms, time
    skew, quadratic term, /unit or unit_seed) still opens and exports, those views absent; a
    schema_version 3 file without them is refused."""
    from rotsins_mj.io.dataset_format import ADDED_IN
    from rotsins_mj.io.export import export
    old = _copy(written[0], tmp_path / "v2.h5")
    with h5py.File(old, "r+") as f:
        f.attrs["schema_version"] = 2
        del f.attrs["unit_seed"]
        for path, version in ADDED_IN.items():
            if version == 3 and path in f:
                del f[path]
        del f["unit"]
    with open_dataset(old) as ds:
        assert ds.version == 2 and ds.unit == {} and ds.errors.accel.lever_arms is None
        assert ds.errors.gyro.matrix.shape == (3, 3)
    export(old, "csv", tmp_path / "v2csv")
    with h5py.File(old, "r+") as f:
        f.attrs["schema_version"] = 3
    _refused(old, "missing root attribute 'unit_seed'")


AIDING = {"log": {"noise_mps": 0.05, "current_mps": [0.3, -0.2], "current_variation_mps": 0.02, "scale_ppm": 3000.0},
          "gnss": {"horizontal_noise_m": 1.0, "vertical_noise_m": 2.0, "slow_horizontal_m": 0.5,
                   "horizontal_velocity_noise_mps": 0.05, "vertical_velocity_noise_mps": 0.1,
                   "outages": [{"start_s": 20.0, "duration_s": 7.5}]}}


@pytest.fixture(scope="module")
def aided(tmp_path_factory):
    """The `written` run (static-reversal 0.02 h, seed 11) with a speed log and GNSS at 1 Hz, and
    the aiding series and terms that went into it, concatenated from the chunks."""
    sc = scenario.load("static-reversal", hours=0.02).updated({"aiding": AIDING})
    models = error_models(sc, 11)
    path = tmp_path_factory.mktemp("aided") / "aided.h5"
    series, terms = {}, {}
    with DatasetWriter(path, sc, 11, models) as w:
        for c in (s.chunk for s in stream(sc, models, schemes=())):
            w.write(c)
            for k, v in c.aiding.items():
                series.setdefault(k, []).append(v)
            for k, v in c.realized.items():
                if k.startswith("aiding/"):
                    terms.setdefault(k, []).append(v)
    series = {k: {f: np.concatenate([getattr(p, f) for p in v]) for f in ("epoch", "value", "valid")} | {"sigma": v[0].sigma}
              for k, v in series.items()}
    return path, series, {k: np.concatenate(v) for k, v in terms.items()}


def test_aiding_round_trips_to_the_bit(aided, written):
    """Every aiding array as the chunks gave it (time = epoch / rate), the sigma attribute, the
    reader's series; the relations of the doc (value = truth + error); and the IMU's arrays are
    those of the same run without aiding sensors, to the bit."""
    path, series, terms = aided
    with open_dataset(path) as ds, h5py.File(path, "r") as f, h5py.File(written[0], "r") as plain:
        assert ds.version == 4 and ds.attrs["aiding_series"] == "log gnss_pos gnss_vel"
        assert set(ds.aiding) == {"log", "gnss_pos", "gnss_vel"}
        for name, want in series.items():
            v = ds.aiding[name]
            assert len(v.time) == 0.02 * 3600 + 1
            np.testing.assert_array_equal(v.time[()], want["epoch"] / 200.0)
            np.testing.assert_array_equal(_bits(v.value[()]), _bits(want["value"]))
            np.testing.assert_array_equal(_bits(v.error[()]), _bits(terms[f"aiding/{name}/error"]))
            np.testing.assert_array_equal(v.sigma, want["sigma"])
            back = v.series(ds.rate)
            np.testing.assert_array_equal(back.epoch, want["epoch"])
            np.testing.assert_array_equal(back.valid, want["valid"])
        np.testing.assert_array_equal(_bits(ds.aiding["log"].current[()]), _bits(terms["aiding/log/current"]))
        e = series["gnss_pos"]["epoch"]
        np.testing.assert_array_equal(_bits(f["aiding/gnss_pos/value"][()]),
                                      _bits(f["truth/lla"][()][e] + f["aiding/gnss_pos/error"][()]))
        np.testing.assert_array_equal(_bits(f["aiding/gnss_vel/value"][()]),
                                      _bits(f["truth/vel_enu"][()][e] + f["aiding/gnss_vel/error"][()]))
        assert (~series["gnss_pos"]["valid"]).sum() == 8                     # 20 .. 27 s
        for k in ("imu/dtheta", "imu/dvel", "encoder/angle", "errors/gyro/white", "errors/accel/bias", "truth/q_ns"):
            np.testing.assert_array_equal(_bits(f[k][()]), _bits(plain[k][()]), err_msg=k)


def test_doc_covers_the_aiding_arrays(aided):
    """Every /aiding array of a real file is in the doc's tables with the units the file states."""
    doc = DOC.read_text()
    table = dict(re.findall(r"^\| `/([\w/<>]+)` \| [^|]+ \| ([^|]+) \|", doc, re.M))
    with h5py.File(aided[0], "r") as f:
        names = []
        f["aiding"].visit(names.append)
        arrays = [f"aiding/{n}" for n in names if isinstance(f["aiding"][n], h5py.Dataset)]
        assert len(arrays) == 10
        for name in arrays:
            assert name in table, f"/{name} is not documented"
            assert table[name].strip() == f[name].attrs["units"].split(" (")[0], name
    assert "`aiding_series`" in doc


def test_a_schema_3_file_reads_without_aiding(aided, tmp_path):
    """A dataset of before the aiding sensors (schema_version 3: no aiding_series, no /aiding)
    opens and exports as one without them; a version 4 file that lost an array of a series its
    aiding_series names, or names a series this version does not know, is refused in one line."""
    from rotsins_mj.io.export import export
    old = _copy(aided[0], tmp_path / "v3.h5")
    with h5py.File(old, "r+") as f:
        f.attrs["schema_version"] = 3
        del f.attrs["aiding_series"]
        del f["aiding"]
    with open_dataset(old) as ds:
        assert ds.version == 3 and ds.aiding == {}
    export(old, "kf-gins", tmp_path / "v3kf")
    assert not (tmp_path / "v3kf" / "gnss.txt").exists()
    assert "no GNSS" in (tmp_path / "v3kf" / "kf-gins.yaml").read_text()
    lost = _copy(aided[0], tmp_path / "lost.h5")
    with h5py.File(lost, "r+") as f:
        del f["aiding/log/current"]
    _refused(lost, "missing dataset /aiding/log/current")
    short = _copy(aided[0], tmp_path / "short.h5")
    with h5py.File(short, "r+") as f:
        data = f["aiding/gnss_vel/value"][:-1]
        del f["aiding/gnss_vel/value"]
        f.create_dataset("aiding/gnss_vel/value", data=data).attrs["sigma"] = [0.05, 0.05, 0.1]
    _refused(short, "/aiding/gnss_vel/value", "expected float64 (73, 3)")
    odd = _copy(aided[0], tmp_path / "odd.h5")
    with h5py.File(odd, "r+") as f:
        f.attrs["aiding_series"] = "log sonar"
    _refused(odd, "aiding_series", "'sonar'", "allowed log, gnss_pos, gnss_vel")


def test_the_truth_records_the_gravity_disturbance(tmp_path):
    """The realized disturbance of a gauss-markov [gravity] is in /truth/gravity_disturbance at
    every epoch, the site's (still base) drawn from the run's seed; a schema_version 3 file
    without it reads as normal gravity (None), and its replay's truth says so."""
    from rotsins_mj.sim.gravity_disturbance import at_site
    sc = scenario.load("static-reversal", hours=0.001).updated({"gravity": {"model": "gauss-markov"}})
    models = error_models(sc, 5, "all")
    path = tmp_path / "g.h5"
    with DatasetWriter(path, sc, 5, models) as w:
        for step in stream(sc, models, schemes=()):
            w.write(step.chunk)
    want = at_site(sc, 5)
    assert np.abs(want[:2]).max() > 1e-6                    # a deflection of about 4.5 arcsec
    with open_dataset(path) as ds:
        np.testing.assert_array_equal(ds.truth.gravity_disturbance[:], np.broadcast_to(want, (ds.n + 1, 3)))
    with h5py.File(path, "r+") as f:
        f.attrs["schema_version"] = 3
        del f["truth/gravity_disturbance"]
    with open_dataset(path) as ds:
        assert ds.truth.gravity_disturbance is None
        assert next(ds.ideal_chunks(100)).truth.gravity_disturbance is None
