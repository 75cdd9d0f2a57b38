"""Exports: a 2 min dataset exported as KF-GINS, CSV and PSINS files reads back with numpy (and
scipy.io.loadmat) to the same numbers within the printed precision, the frames mapped as
docs/export.md says, the CSV headers with units; bad input is one line.

All through the real `rotsins` command line on a real dataset.
"""

import os
import re
import subprocess

import h5py
import numpy as np
import pytest
import scipy.io
from conftest import rotsins

P = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
#: A KF-GINS binary (github.com/i2Nav-WHU/KF-GINS, built with cmake), or None: its test is skipped.
KF_GINS = os.environ.get("KF_GINS_BIN")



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
    init = _starter(tmp_path / "kf-gins-init.yaml")
    assert init["imudatarate"] == 200 and init["imupath"] == '"imu.txt"' and not list(tmp_path.glob("*.part"))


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


def test_a_format_registered_once_is_the_command_lines_choice_and_help(two_min, tmp_path, capsys, monkeypatch):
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
    assert cli.main(["export", str(two_min[0]), "--format", "times", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "t.txt").read_text().split() == ["0.0", "0.005", "0.01"]


def _starter(path):
    """kf-gins-init.yaml's keys: numbers, lists of numbers, or the text as written."""
    out = {}
    for line in path.read_text().splitlines():
        key, sep, value = line.split("#")[0].partition(":")
        if not sep or not value.strip():
            continue
        value = value.strip()
        if value.startswith("["):
            out[key] = [float(x) for x in value.strip("[]").split(",")]
        else:
            try:
                out[key] = float(value)
            except ValueError:
                out[key] = value
    return out


def test_the_kf_gins_starter_is_the_imu_files_window_and_the_truth_there(two_min, tmp_path):
    """KF-GINS refuses a starttime before the IMU file's first row ("Process time ERROR!"), and its
    state at starttime is that of the first row's instant: the starter's window is the file's
    first and last row, its initial state the truth row of that time (to the printed digits)."""
    path, d = two_min
    assert rotsins("export", path, "--format", "kf-gins", "--out", tmp_path).returncode == 0
    imu, nav = np.loadtxt(tmp_path / "imu.txt"), np.loadtxt(tmp_path / "truth_imu.nav")
    init = _starter(tmp_path / "kf-gins-init.yaml")
    assert init["starttime"] == imu[0, 0] == 1 / 200 and init["endtime"] == imu[-1, 0]
    row = nav[np.flatnonzero(nav[:, 1] == init["starttime"])[0]]
    np.testing.assert_allclose(init["initpos"][:2], row[2:4], rtol=0, atol=1e-9)
    np.testing.assert_allclose(init["initpos"][2], row[4], rtol=0, atol=5e-7)          # the .nav's h: 1 um
    np.testing.assert_allclose(init["initvel"], row[5:8], rtol=0, atol=1e-12)
    np.testing.assert_allclose(init["initatt"], row[8:11], rtol=0, atol=1e-9)


def test_the_psins_arrays_share_one_clock(two_min, tmp_path):
    """PSINS has no starter file: its avp(1, :) is the state at t0 and imu(k, end) = t0 + k ts,
    which the export's arrays satisfy (the first increment ends one period after the first state)."""
    path, _ = two_min
    assert rotsins("export", path, "--format", "psins", "--out", tmp_path).returncode == 0
    imu, avp = np.loadtxt(tmp_path / "imu.txt"), np.loadtxt(tmp_path / "avp.txt")
    assert avp[0, -1] == 0.0 and imu[0, -1] == 1 / 200 and imu[-1, -1] == avp[-1, -1] and len(avp) == len(imu) + 1


#: KF-GINS's settings that the export leaves to the user: a 1 Hz GNSS position at the IMU (lever
#: arm 0) of 1 cm, and the static-reversal preset's sensors (gyro 0.004 deg/h, 0.001 deg/sqrt(h);
#: accelerometer 10 micro-g/sqrt(Hz) = 0.006 m/s/sqrt(h)) with margins.
_KF_GINS_REST = """gnsspath: "gnss.txt"
outputpath: "."
initgyrbias: [ 0, 0, 0 ]
initaccbias: [ 0, 0, 0 ]
initgyrscale: [ 0, 0, 0 ]
initaccscale: [ 0, 0, 0 ]
initposstd: [ 0.01, 0.01, 0.01 ]
initvelstd: [ 0.001, 0.001, 0.001 ]
initattstd: [ 0.001, 0.001, 0.01 ]
imunoise:
  arw: [0.001, 0.001, 0.001]
  vrw: [0.006, 0.006, 0.006]
  gbstd: [0.01, 0.01, 0.01]
  abstd: [100.0, 100.0, 100.0]
  gsstd: [10.0, 10.0, 10.0]
  asstd: [10.0, 10.0, 10.0]
  corrtime: 1.0
antlever: [ 0.0, 0.0, 0.0 ]
"""


@pytest.mark.skipif(not KF_GINS, reason="no KF-GINS binary: set KF_GINS_BIN to one built from "
                                        "github.com/i2Nav-WHU/KF-GINS to run KF-GINS on the export")
def test_kf_gins_itself_navigates_the_export(two_min, tmp_path):
    """KF-GINS run on the export with its starter file as written, fed the true position at 1 Hz
    as GNSS (1 cm): it accepts the window and its solution tracks the truth. Bounds: position
    within 3 cm (3 sigma of the GNSS fixes), velocity within 1 cm/s, level within 10 arcsec
    (a 1 cm/s velocity error over the Schuler loop), heading within 0.01 deg x 3600 = 36 arcsec
    of initattstd; a frame mapped wrong (a swapped or flipped axis) misses them by orders."""
    path, _ = two_min
    assert rotsins("export", path, "--format", "kf-gins", "--out", tmp_path).returncode == 0
    truth = np.loadtxt(tmp_path / "truth_imu.nav")
    fixes = truth[(truth[:, 1] % 1.0 == 0) & (truth[:, 1] > 0)]
    np.savetxt(tmp_path / "gnss.txt", np.column_stack([fixes[:, 1:5], np.full((len(fixes), 3), 0.01)]),
               fmt=["%.9f", "%.12f", "%.12f", "%.6f", "%.3f", "%.3f", "%.3f"])
    config = tmp_path / "kf-gins.yaml"
    config.write_text((tmp_path / "kf-gins-init.yaml").read_text() + _KF_GINS_REST)
    r = subprocess.run([KF_GINS, str(config)], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and "ERROR" not in r.stdout, r.stdout + r.stderr
    sol = np.loadtxt(tmp_path / "KF_GINS_Navresult.nav")
    at = np.searchsorted(truth[:, 1], sol[:, 1])
    assert np.abs(truth[at, 1] - sol[:, 1]).max() < 1e-6 and sol[-1, 1] == truth[-1, 1]
    ref = truth[at]
    lat = np.deg2rad(ref[:, 2])
    north = np.deg2rad(sol[:, 2] - ref[:, 2]) * 6.378e6
    east = np.deg2rad(sol[:, 3] - ref[:, 3]) * 6.378e6 * np.cos(lat)
    att = (sol[:, 8:11] - ref[:, 8:11] + 180.0) % 360.0 - 180.0
    assert np.hypot(north, east).max() < 0.03 and np.abs(sol[:, 4] - ref[:, 4]).max() < 0.03
    assert np.abs(sol[:, 5:8] - ref[:, 5:8]).max() < 0.01
    assert np.abs(att[:, :2]).max() * 3600 < 10 and np.abs(att[:, 2]).max() * 3600 < 36
