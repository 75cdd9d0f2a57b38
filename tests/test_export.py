"""Exports: a 2 min dataset exported as KF-GINS, CSV and PSINS files reads back with numpy (and
scipy.io.loadmat) to the same numbers within the printed precision, the frames mapped as
docs/export.md says, the CSV headers with units; bad input is one line.

All through the real `rotsins` command line on a real dataset.
"""

import re

import h5py
import numpy as np
import pytest
import scipy.io
from conftest import rotsins

P = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])



def _dcm(q):
    w, x, y, z = q.T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


@pytest.fixture(scope="module")
def two_min(tmp_path_factory):
    """static-reversal, 2 min, every error on (the turntable turns through 360 deg and back)."""
    path = tmp_path_factory.mktemp("export") / "two.h5"
    r = rotsins("dataset", "static-reversal", "--hours", 1 / 30, "--seed", 3, "--out", path, "--quiet")
    assert r.returncode == 0, r.stderr
    with h5py.File(path, "r") as f:
        data = {k: f[k][()] for k in ("time", "imu/dtheta", "imu/dvel", "truth/q_ns", "truth/vel_enu",
                                      "truth/lla", "truth/turntable_angle", "encoder/angle")}
        data["attrs"] = dict(f.attrs)
    return path, data


def test_kf_gins_reads_back_and_maps_the_frames(two_min, tmp_path):
    path, d = two_min
    r = rotsins("export", path, "--format", "kf-gins", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    imu = np.loadtxt(tmp_path / "imu.txt")
    n = len(d["imu/dtheta"])
    assert n == 24_000 and imu.shape == (n, 7)
    # time: the end of each interval, 9 decimals; increments: 17 significant digits, exact
    np.testing.assert_allclose(imu[:, 0], d["time"][1:], rtol=0, atol=5e-10)
    np.testing.assert_array_equal(imu[:, 1:4], d["imu/dtheta"] @ P.T)
    np.testing.assert_array_equal(imu[:, 4:7], d["imu/dvel"] @ P.T)
    # the frame, physically: forward-right-down on a level static base with the rotor turning
    lat = d["attrs"]["latitude_rad"]
    T = 1 / 200
    np.testing.assert_allclose(imu[:, 6].mean() / T, -9.7932, atol=2e-3)               # down: -g
    k = 30 * 200                                                                        # 30 s in
    down = imu[:k, 3].sum()
    turned = d["truth/turntable_angle"][k] - d["truth/turntable_angle"][0]
    assert turned > np.deg2rad(100)
    np.testing.assert_allclose(down, -turned - 7.292115e-5 * np.sin(lat) * k * T, atol=2e-5)  # scale errors
    # the truth in KF-GINS's result format: yaw = heading of our y (forward) axis
    nav = np.loadtxt(tmp_path / "truth_imu.nav")
    assert nav.shape == (n + 1, 11)
    np.testing.assert_allclose(nav[:, 2:4], np.rad2deg(d["truth/lla"][:, :2]), rtol=0, atol=1e-11)
    np.testing.assert_allclose(nav[:, 5:8], d["truth/vel_enu"] @ P.T, rtol=0, atol=1e-12)
    fwd = _dcm(d["truth/q_ns"])[:, :, 1]
    heading = np.rad2deg(np.arctan2(fwd[:, 0], fwd[:, 1]))
    np.testing.assert_allclose(np.angle(np.exp(1j * np.deg2rad(nav[:, 10] - heading))), 0, atol=1e-9)
    assert np.abs(nav[:, 8:10]).max() < 0.05                                            # level
    init = (tmp_path / "kf-gins-init.yaml").read_text()
    pos = [float(x) for x in re.search(r"initpos: \[([^]]*)\]", init).group(1).split(",")]
    np.testing.assert_allclose(pos, nav[0, 2:5], atol=1e-6)
    assert "imudatarate: 200" in init and not list(tmp_path.glob("*.part"))


def test_csv_headers_carry_units_and_values_read_back(two_min, tmp_path):
    path, d = two_min
    r = rotsins("export", path, "--format", "csv", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    for name in ("imu.csv", "imu_ideal.csv", "errors.csv", "truth.csv"):
        with open(tmp_path / name) as fh:
            header = fh.readline().strip().split(",")
        assert all(re.fullmatch(r"\w+ \[[\w/^]+\]", h) for h in header), (name, header)
    with open(tmp_path / "truth.csv") as fh:
        header = fh.readline().strip().split(",")
    truth = np.loadtxt(tmp_path / "truth.csv", delimiter=",", skiprows=1)
    col = {h: i for i, h in enumerate(header)}
    np.testing.assert_array_equal(truth[:, col["t [s]"]], d["time"])
    np.testing.assert_array_equal(truth[:, col["lat [rad]"]], d["truth/lla"][:, 0])
    np.testing.assert_array_equal(truth[:, col["vel_n [m/s]"]], d["truth/vel_enu"][:, 1])
    np.testing.assert_array_equal(truth[:, col["encoder_angle [rad]"]], d["encoder/angle"][:, 0])
    imu = np.loadtxt(tmp_path / "imu.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(imu[:, 1:4], d["imu/dtheta"])
    np.testing.assert_array_equal(imu[:, 4:7], d["imu/dvel"])
    assert '"seed": 3' in (tmp_path / "metadata.json").read_text()


def test_psins_arrays_text_and_mat(two_min, tmp_path):
    path, d = two_min
    r = rotsins("export", path, "--format", "psins", "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    mat = scipy.io.loadmat(tmp_path / "psins.mat")
    imu, avp = np.loadtxt(tmp_path / "imu.txt"), np.loadtxt(tmp_path / "avp.txt")
    np.testing.assert_array_equal(mat["imu"], imu)
    np.testing.assert_array_equal(mat["avp"], avp)
    np.testing.assert_array_equal(imu[:, :3], d["imu/dtheta"])
    np.testing.assert_array_equal(imu[:, 3:6], d["imu/dvel"])
    np.testing.assert_array_equal(imu[:, 6], d["time"][1:])
    # avp's attitude is PSINS's [pitch roll yaw], C_nb = Rz(yaw) Rx(pitch) Ry(roll)
    p, r_, y = avp[:, 0], avp[:, 1], avp[:, 2]
    c, s = np.cos, np.sin
    Rz = np.stack([np.stack([c(y), -s(y), 0 * y], -1), np.stack([s(y), c(y), 0 * y], -1),
                   np.stack([0 * y, 0 * y, 1 + 0 * y], -1)], -2)
    Rx = np.stack([np.stack([1 + 0 * p, 0 * p, 0 * p], -1), np.stack([0 * p, c(p), -s(p)], -1),
                   np.stack([0 * p, s(p), c(p)], -1)], -2)
    Ry = np.stack([np.stack([c(r_), 0 * r_, s(r_)], -1), np.stack([0 * r_, 1 + 0 * r_, 0 * r_], -1),
                   np.stack([-s(r_), 0 * r_, c(r_)], -1)], -2)
    np.testing.assert_allclose(Rz @ Rx @ Ry, _dcm(d["truth/q_ns"]), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(avp[:, 3:6], d["truth/vel_enu"])
    np.testing.assert_array_equal(avp[:, 6:9], d["truth/lla"])


def test_bad_input_is_one_line(two_min, tmp_path):
    path = two_min[0]
    old = tmp_path / "old.h5"
    old.write_bytes(path.read_bytes())
    with h5py.File(old, "r+") as f:
        f.attrs["schema_version"] = 0
    cut = tmp_path / "cut.h5"
    cut.write_bytes(path.read_bytes()[:100_000])
    afile = tmp_path / "afile"
    afile.write_text("x")
    for args, words in (((old, "--format", "csv", "--out", tmp_path / "o1"), "schema_version 0"),
                        ((cut, "--format", "kf-gins", "--out", tmp_path / "o2"), "not a readable HDF5 file"),
                        ((path, "--format", "psins", "--out", afile), "--out is a file")):
        r = rotsins("export", *args)
        assert r.returncode == 2 and r.stdout == ""
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and words in lines[0], r.stderr


def test_a_format_registered_once_is_the_command_lines_choice_and_help(ten_min, tmp_path, capsys, monkeypatch):
    """A format added to io.export.FORMATS alone (its writer and its line of help) is a choice of
    `rotsins export --format` and a line of its help, and writes through it: the command line
    lists no format of its own."""
    from rotsins_mj import cli
    from rotsins_mj.io import export
    def times(ds, out):
        (out / "t.txt").write_text("\n".join(str(float(t)) for t in ds.time[:3]))
        return [out / "t.txt"]
    monkeypatch.setitem(export.FORMATS, "times", export.Format(times, "the first three epochs' times"))
    with pytest.raises(SystemExit):
        cli.main(["export", "--help"])
    assert "times: the first three epochs' times" in " ".join(capsys.readouterr().out.split())
    assert cli.main(["export", str(ten_min[0]), "--format", "times", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "t.txt").read_text().split() == ["0.0", "0.005", "0.01"]
