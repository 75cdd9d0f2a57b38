"""Exports: a 2 min dataset exported as KF-GINS, CSV and PSINS files reads back with numpy (and
scipy.io.loadmat) to the same numbers within the printed precision, the frames mapped as
docs/export.md says, the CSV headers with units; the aiding sensors' series in each format; bad
input is one line; and KF-GINS itself (given its binary, KFGINS_BIN) navigates a quarter hour's
export with GNSS within the GNSS noise of the truth.

All through the real `rotsins` command line on a real dataset.
"""

import os
import re
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest
import scipy.io
from conftest import rotsins
from rotsins_mj import earth

P = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
#: A KF-GINS binary (github.com/i2Nav-WHU/KF-GINS, built with cmake), or None: its test is skipped.
KF_GINS = os.environ.get("KFGINS_BIN")
SCENARIOS = Path(__file__).resolve().parents[1] / "rotsins_mj" / "scenarios"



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
    init = _starter(tmp_path / "kf-gins.yaml")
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
    """kf-gins.yaml's keys: numbers, lists of numbers, or the text as written (a nested key
    indented as written)."""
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
    init = _starter(tmp_path / "kf-gins.yaml")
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


#: The aiding sensors of the exports' tests: a speed log and GNSS at 1 Hz with an outage.
_AIDING = """
[aiding.log]
noise_mps = 0.05
current_mps = [0.3, -0.2]

[aiding.gnss]
horizontal_noise_m = 1.0
vertical_noise_m = 2.0
horizontal_velocity_noise_mps = 0.05
vertical_velocity_noise_mps = 0.1
outages = [{ start_s = OUTAGE_S, duration_s = OUTAGE_LEN }]
"""


def _aided_dataset(tmp_path, hours, outage, seed=1):
    """static-four-position (the paper's errors, still base) with _AIDING and its ``outage``
    (start, duration) s, for ``hours``."""
    toml = tmp_path / "aided.toml"
    aiding = _AIDING.replace("OUTAGE_S", str(outage[0])).replace("OUTAGE_LEN", str(outage[1]))
    toml.write_text((SCENARIOS / "static-four-position.toml").read_text() + aiding)
    path = tmp_path / "aided.h5"
    r = rotsins("dataset", toml, "--hours", hours, "--seed", seed, "--out", path, "--quiet")
    assert r.returncode == 0, r.stderr
    return path


@pytest.fixture(scope="module")
def aided_one_min(tmp_path_factory):
    return _aided_dataset(tmp_path_factory.mktemp("aided"), 1 / 60, (20.0, 30.0))


def test_the_aiding_series_in_every_format(aided_one_min, tmp_path):
    """CSV: a file per series, its values, errors and the log's current read back to the bit, the
    sigma in metadata.json; KF-GINS: gnss.txt the fixes outside the outage (time, deg, m, the
    fix's 1-sigma north, east, down) and kf-gins.yaml pointing at it with the scenario's noise;
    PSINS: gps = [vn pos t] of the same fixes."""
    path = aided_one_min
    with h5py.File(path, "r") as f:
        a = {k: f[f"aiding/{k}"][()] for k in ("log/time", "log/value", "log/error", "log/current", "gnss_pos/time",
                                               "gnss_pos/value", "gnss_vel/value")}
    ok = np.isfinite(a["gnss_pos/value"]).all(axis=1)
    assert len(ok) == 61 and (~ok).sum() == 30                           # 20 .. 49 s out
    assert rotsins("export", path, "--format", "csv", "--out", tmp_path / "csv").returncode == 0
    with open(tmp_path / "csv" / "aiding_log.csv") as fh:
        header = fh.readline().strip().split(",")
    assert header == ["t [s]", "log_forward [m/s]", "log_lateral [m/s]", "log_error_forward [m/s]",
                      "log_error_lateral [m/s]", "log_current_e [m/s]", "log_current_n [m/s]"]
    log = np.loadtxt(tmp_path / "csv" / "aiding_log.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(log, np.column_stack([a["log/time"], a["log/value"], a["log/error"], a["log/current"]]))
    pos = np.loadtxt(tmp_path / "csv" / "aiding_gnss_pos.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(pos[:, 1:4], a["gnss_pos/value"])                 # NaN in the outage, as stored
    assert '"gnss_pos": {\n   "sigma": [\n    1.0,\n    1.0,\n    2.0' in (tmp_path / "csv" / "metadata.json").read_text()
    assert rotsins("export", path, "--format", "kf-gins", "--out", tmp_path / "kf").returncode == 0
    gnss = np.loadtxt(tmp_path / "kf" / "gnss.txt")
    assert gnss.shape == (31, 7)
    np.testing.assert_array_equal(gnss[:, 0], a["gnss_pos/time"][ok])
    np.testing.assert_allclose(gnss[:, 1:3], np.rad2deg(a["gnss_pos/value"][ok, :2]), rtol=0, atol=5e-13)
    np.testing.assert_allclose(gnss[:, 3], a["gnss_pos/value"][ok, 2], rtol=0, atol=5e-7)
    np.testing.assert_array_equal(gnss[:, 4:], np.tile([1.0, 1.0, 2.0], (31, 1)))
    cfg = _starter(tmp_path / "kf" / "kf-gins.yaml")
    assert cfg["gnsspath"] == '"gnss.txt"' and cfg["outputpath"] == '"."' and cfg["antlever"] == [0, 0, 0]
    assert cfg["initposstd"] == [1.0, 1.0, 2.0] and cfg["initvelstd"] == [0.05, 0.05, 0.1]
    assert cfg["  arw"] == [0.001] * 3 and cfg["initbgstd"] == [0.004] * 3 and cfg["initsastd"] == [10.0] * 3
    np.testing.assert_allclose(cfg["  vrw"], [10 * 9.80665e-6 * 60] * 3, rtol=1e-9)     # 10 ug/sqrt(Hz) in m/s/sqrt(h)
    np.testing.assert_allclose(cfg["initbastd"], [10 * 0.980665] * 3, rtol=1e-9)       # 10 ug in mGal
    np.testing.assert_allclose(cfg["initattstd"], [15 / 3600, 15 / 3600, 1 / 60], rtol=1e-9)
    assert rotsins("export", path, "--format", "psins", "--out", tmp_path / "ps").returncode == 0
    gps = np.loadtxt(tmp_path / "ps" / "gps.txt")
    np.testing.assert_array_equal(scipy.io.loadmat(tmp_path / "ps" / "psins.mat")["gps"], gps)
    np.testing.assert_array_equal(gps, np.column_stack([a["gnss_vel/value"][ok], a["gnss_pos/value"][ok],
                                                        a["gnss_pos/time"][ok]]))


@pytest.mark.skipif(not KF_GINS, reason="no KF-GINS binary: set KFGINS_BIN to one built from "
                                        "github.com/i2Nav-WHU/KF-GINS (docs/export.md) to run it on the export")
def test_kf_gins_itself_navigates_the_export_within_the_gnss_noise(tmp_path):
    """KF-GINS run as docs/export.md says on the export of a quarter hour of the paper's errors
    (static-four-position, still base, the turntable indexing) with GNSS of 1 m horizontal and 2 m
    vertical at 1 Hz and a 60 s outage, with the configuration the export writes, unedited. Its
    solution at every IMU epoch against truth_imu.nav: the position's RMS within the GNSS 1-sigma
    of each axis and its maximum within 3 sigma (measured RMS 0.38, 0.24, 0.49 m; maximum 1.7,
    1.0, 1.6 m, seed 1); the velocity within 3 sigma of the receiver's velocity noise, which
    KF-GINS does not read (0.15, 0.15, 0.3 m/s; measured 0.03, 0.02, 0.06 m/s); the attitude within 3
    times its initial 1-sigma (the scenario's initial errors 15 arcsec level, 1 arcmin heading:
    45 and 180 arcsec; measured 10 and 73 arcsec). An axis mapped wrong (forward and right
    swapped, or down flipped) misses these by hundreds of metres and degrees."""
    path = _aided_dataset(tmp_path, 0.25, (300.0, 60.0))
    _kf_gins_within(path, tmp_path / "kf", sigma=np.array([1.0, 1.0, 2.0]), vel_sigma=np.array([0.05, 0.05, 0.1]))


@pytest.mark.skipif(not KF_GINS, reason="no KF-GINS binary: set KFGINS_BIN to one built from "
                                        "github.com/i2Nav-WHU/KF-GINS (docs/export.md)")
def test_kf_gins_itself_navigates_the_voyage_export_within_the_gnss_noise(tmp_path):
    """The same on the moving base: the built-in voyage-four-position's first quarter hour
    sailing from the mooring (no alignment: from rest to 16 kn, 2 km), its swing and four-position
    indexing, the paper's errors and its own GNSS (2 m horizontal white plus 1 m slow, 1-sigma
    2.24 m; 4 m vertical; velocity 0.05, 0.05, 0.1 m/s), the export's configuration unedited.
    Bounds as on the still base from these sigmas; measured (seed 1) position RMS 0.95, 1.05,
    0.77 m, maximum 2.7, 2.3, 2.9 m, velocity within 0.064, 0.030, 0.091 m/s, attitude within
    8.7, 15.9 arcsec level and 49 arcsec heading."""
    path = tmp_path / "voyage.h5"
    assert rotsins("dataset", "voyage-four-position", "--hours", "0.25", "--alignment-hours", "0", "--seed", "1",
                   "--out", path, "--quiet").returncode == 0
    _kf_gins_within(path, tmp_path / "kf", sigma=np.array([np.sqrt(5.0), np.sqrt(5.0), 4.0]),
                    vel_sigma=np.array([0.05, 0.05, 0.1]))


def _kf_gins_within(path, out, sigma, vel_sigma):
    """Export ``path`` for KF-GINS into ``out``, run it there, and check its solution against
    truth_imu.nav: the position's RMS per axis (N, E, D) within ``sigma`` (m, the GNSS 1-sigma)
    and its maximum within 3 sigma, the velocity within 3 ``vel_sigma`` (m/s, N, E, D), the
    attitude within 45 arcsec level and 180 arcsec heading (3 times the scenarios' initial 15
    arcsec, 1 arcmin)."""
    assert rotsins("export", path, "--format", "kf-gins", "--out", out).returncode == 0
    r = subprocess.run([KF_GINS, "kf-gins.yaml"], cwd=out, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and "ERROR" not in r.stdout and "Finish" in r.stdout, r.stdout[-2000:] + r.stderr
    truth, sol = np.loadtxt(out / "truth_imu.nav"), np.loadtxt(out / "KF_GINS_Navresult.nav")
    at = np.searchsorted(truth[:, 1], sol[:, 1])
    assert len(sol) == len(truth) - 2 and np.abs(truth[at, 1] - sol[:, 1]).max() < 1e-6 and sol[-1, 1] == 900.0
    ref = truth[at]
    lat = np.deg2rad(ref[:, 2])
    r_m, r_n = earth.radii(lat)
    ned = np.column_stack([np.deg2rad(sol[:, 2] - ref[:, 2]) * (r_m + ref[:, 4]),
                           np.deg2rad(sol[:, 3] - ref[:, 3]) * (r_n + ref[:, 4]) * np.cos(lat), ref[:, 4] - sol[:, 4]])
    assert (np.sqrt((ned ** 2).mean(axis=0)) < sigma).all() and (np.abs(ned).max(axis=0) < 3 * sigma).all(), ned
    assert (np.abs(sol[:, 5:8] - ref[:, 5:8]).max(axis=0) < 3 * vel_sigma).all()
    att = ((sol[:, 8:11] - ref[:, 8:11] + 180.0) % 360.0 - 180.0) * 3600
    assert np.abs(att[:, :2]).max() < 45 and np.abs(att[:, 2]).max() < 180, np.abs(att).max(axis=0)
