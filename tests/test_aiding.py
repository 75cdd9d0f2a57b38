"""The aiding sensors (sensors/aiding.py): their measurements' sample statistics match their specs,
the same seed gives the same bytes whatever the chunking, the IMU's bytes do not change when a
scenario gains aiding sensors, and bad [aiding] tables are refused in one line.

The statistics are of a synthetic truth (a ship at 5 m/s on a course of 30 deg, pitched and
rolled, at 1 Hz of IMU epochs so that a long series is cheap): the sensors read nothing else of
it. A tolerance of 4 standard errors of the estimate is stated with each (a false alarm about
once in 16000 runs per check; the seeds are fixed, so a pass stays a pass).
"""

import numpy as np
import pytest

from conftest import cli
from rotsins_mj import earth, scenario
from rotsins_mj.chunks import Truth
from rotsins_mj.pipeline import error_models, ideal_chunks
from rotsins_mj.rotations import quat_mul, quat_about, quat_to_dcm
from rotsins_mj.sensors.aiding import GNSS, LOG, AidingSensors
from rotsins_mj.keys import validate

M = 200_000                   # samples of a statistic: 1 Hz for 55 h
LAT, H = np.deg2rad(30.0), 10.0
COURSE = np.deg2rad(30.0)     # clockwise from north
V_ENU = 5.0 * np.array([np.sin(COURSE), np.cos(COURSE), 0.0])


def _truth(i0, n):
    """A Truth of epochs i0 .. i0 + n - 1: heading COURSE (yaw -COURSE about up), pitch 3 deg,
    roll -2 deg, velocity V_ENU, at LAT, H."""
    q = quat_mul(quat_mul(quat_about("z", -COURSE), quat_about("x", np.deg2rad(3.0))), quat_about("y", np.deg2rad(-2.0)))
    return Truth(i0, np.tile(q, (n, 1)), np.tile(q, (n, 1)), np.tile(V_ENU, (n, 1)),
                 np.tile([LAT, 1.9, H], (n, 1)), np.zeros((n, 1)), np.zeros((n, 6)), np.zeros((n, 1)), ("z",))


def _tables(log=None, gnss=None):
    out = {}
    if log is not None:
        out["log"] = validate("<test>", LOG, log)
    if gnss is not None:
        out["gnss"] = validate("<test>", GNSS, gnss)
    return out


def _measure(tables, seed=7, n=M, chunk=50_000):
    """The sensors of ``tables`` over n epochs at 1 Hz in chunks: the series and the realized
    terms concatenated."""
    s = AidingSensors(tables, seed, 1)
    series, terms = {}, {}
    for i0 in range(0, n, chunk):
        a, r = s.measure(_truth(i0, min(chunk, n - i0)))
        for k, v in a.items():
            series.setdefault(k, []).append(v)
        for k, v in r.items():
            terms.setdefault(k, []).append(v)
    cat = lambda parts, f: np.concatenate([getattr(p, f) for p in parts])
    return ({k: {f: cat(v, f) for f in ("epoch", "value", "valid")} | {"sigma": v[0].sigma} for k, v in series.items()},
            {k: np.concatenate(v) for k, v in terms.items()})


def _true_water(current):
    """The water speed (forward, lateral) (m, 2) of the synthetic ship against ``current`` (m, 2) E, N."""
    C_nb = quat_to_dcm(_truth(0, 1).q_nb[0])
    w = V_ENU - np.column_stack([current, np.zeros(len(current))])
    return np.column_stack([w @ C_nb[:, 1], w @ C_nb[:, 0]])


def _within(estimate, value, stderr, what):
    assert abs(estimate - value) < 4 * stderr, f"{what}: {estimate:.6g} against {value:.6g} (4 sigma = {4 * stderr:.3g})"


def test_the_log_reads_the_water_speed_with_its_scale_bias_and_noise():
    """Constant current: value = (1 + s) w + b + noise, w resolved in the pitched and rolled b-frame
    (forward = y, lateral = x). The mean of value - w is s w + b (standard error sigma / sqrt(M)),
    the sample standard deviation of the noise sigma (standard error sigma / sqrt(2 M))."""
    s, b, sigma = 5000e-6, [0.05, -0.02], 0.1
    series, terms = _measure(_tables(log={"scale_ppm": 5000.0, "bias_mps": b, "noise_mps": sigma,
                                          "current_mps": [0.4, -0.3]}))
    log = series["log"]
    assert log["value"].shape == (M, 2) and log["valid"].all() and np.array_equal(log["epoch"], np.arange(M))
    np.testing.assert_array_equal(terms["aiding/log/current"], np.tile([0.4, -0.3], (M, 1)))
    w = _true_water(terms["aiding/log/current"])
    assert abs(w[0, 0]) > 4.0 and abs(w[0, 1]) > 0.3              # both axes carry speed: the resolution is seen
    err = log["value"] - w
    np.testing.assert_allclose(err, terms["aiding/log/error"], rtol=0, atol=1e-14)
    for i in range(2):
        _within(err[:, i].mean(), s * w[0, i] + b[i], sigma / np.sqrt(M), f"log mean error {i}")
        _within(err[:, i].std(ddof=1), sigma, sigma / np.sqrt(2 * M), f"log noise {i}")
    np.testing.assert_array_equal(log["sigma"], [sigma, sigma])


def test_the_current_varies_as_its_gauss_markov_process():
    """current = c0 + GM(sigma, tau): per component the mean c0 (standard error sigma sqrt(2 tau / T)
    for a Gauss-Markov process over T = M s), the standard deviation sigma (relative standard
    error sqrt(tau / T)), the lag-1 autocorrelation exp(-1 s / tau) (standard error
    sqrt((1 - a^2) / M)); and the log's water speed follows it."""
    c0, sigma, tau = np.array([0.3, -0.2]), 0.1, 100.0
    _, terms = _measure(_tables(log={"current_mps": list(c0), "current_variation_mps": sigma, "current_tau_s": tau}))
    c = terms["aiding/log/current"]
    a = np.exp(-1.0 / tau)
    for i in range(2):
        x = c[:, i] - c0[i]
        _within(x.mean(), 0.0, sigma * np.sqrt(2 * tau / M), f"current mean {i}")
        _within(x.std(), sigma, sigma * np.sqrt(tau / M), f"current sigma {i}")
        _within(np.corrcoef(x[:-1], x[1:])[0, 1], a, np.sqrt((1 - a * a) / M), f"current autocorrelation {i}")
    np.testing.assert_allclose(terms["aiding/log/error"], 0.0, atol=1e-15)   # an error-free log: all of it current


def _neu(err_pos):
    """A gnss_pos error (m, 3) rad, rad, m in metres north, east, up."""
    r_m, r_n = earth.radii(LAT)
    return np.column_stack([err_pos[:, 0] * (r_m + H), err_pos[:, 1] * (r_n + H) * np.cos(LAT), err_pos[:, 2]])


def test_gnss_white_noise_matches_its_sigmas():
    """Position white noise of 1.5 m horizontal, 3 m vertical, velocity 0.05 / 0.1 m/s: each axis's
    sample mean 0 (standard error sigma / sqrt(M)) and standard deviation sigma (sigma / sqrt(2 M)),
    the axes uncorrelated (standard error 1 / sqrt(M)); value = truth + error exactly."""
    series, terms = _measure(_tables(gnss={"horizontal_noise_m": 1.5, "vertical_noise_m": 3.0,
                                           "horizontal_velocity_noise_mps": 0.05, "vertical_velocity_noise_mps": 0.1}))
    pos, vel = series["gnss_pos"], series["gnss_vel"]
    np.testing.assert_array_equal(pos["value"], _truth(0, M).lla + terms["aiding/gnss_pos/error"])
    np.testing.assert_array_equal(vel["value"], V_ENU + terms["aiding/gnss_vel/error"])
    for name, err, sig in (("pos", _neu(terms["aiding/gnss_pos/error"]), [1.5, 1.5, 3.0]),
                           ("vel", terms["aiding/gnss_vel/error"], [0.05, 0.05, 0.1])):
        for i in range(3):
            _within(err[:, i].mean(), 0.0, sig[i] / np.sqrt(M), f"gnss {name} mean {i}")
            _within(err[:, i].std(ddof=1), sig[i], sig[i] / np.sqrt(2 * M), f"gnss {name} sigma {i}")
        r = np.corrcoef(err.T)
        assert np.abs(r[np.triu_indices(3, 1)]).max() < 4 / np.sqrt(M), r
    np.testing.assert_array_equal(pos["sigma"], [1.5, 1.5, 3.0])
    np.testing.assert_array_equal(vel["sigma"], [0.05, 0.05, 0.1])
    assert np.array_equal(pos["epoch"], vel["epoch"]) and pos["valid"].all()


def test_the_slow_gnss_error_is_gauss_markov_and_adds_to_sigma():
    """A slow error of 2 m horizontal and 4 m vertical (tau 300 s) on 1 m / 1 m of white noise:
    the slow part's lag-1 autocorrelation (of the total error, a sigma_s^2 / (sigma_s^2 + sigma_w^2))
    and the total standard deviation sqrt(sigma_w^2 + sigma_s^2) (relative standard error
    sqrt(tau / T), the slow part dominating), the sigma the series carries."""
    tau, slow, white = 300.0, np.array([2.0, 2.0, 4.0]), np.array([1.0, 1.0, 1.0])
    series, terms = _measure(_tables(gnss={"horizontal_noise_m": 1.0, "vertical_noise_m": 1.0, "slow_horizontal_m": 2.0,
                                           "slow_vertical_m": 4.0, "slow_tau_s": tau}))
    err = _neu(terms["aiding/gnss_pos/error"])
    total = np.hypot(slow, white)
    np.testing.assert_allclose(series["gnss_pos"]["sigma"], total, rtol=1e-15)
    a = np.exp(-1.0 / tau)
    for i in range(3):
        _within(err[:, i].std(), total[i], total[i] * np.sqrt(tau / M), f"gnss slow sigma {i}")
        rho = a * slow[i] ** 2 / total[i] ** 2
        _within(np.corrcoef(err[:-1, i], err[1:, i])[0, 1], rho, np.sqrt(tau / M), f"gnss slow autocorrelation {i}")


def test_outages_and_rates():
    """At 10 Hz of IMU epochs, a 0.5 Hz receiver measures every 20th epoch from 0; an outage of
    [30 s, 30 s + 12 s) has neither series valid there (value and error NaN), every other one valid."""
    t = _tables(gnss={"rate_hz": 0.5, "horizontal_noise_m": 1.0, "outages": [{"start_s": 30.0, "duration_s": 12.0}]},
                log={"rate_hz": 2.0, "noise_mps": 0.1})
    s = AidingSensors(t, 3, 10)
    series, terms = s.measure(_truth(0, 1001))
    assert s.series(1000) == {"log": (201, 2), "gnss_pos": (51, 3), "gnss_vel": (51, 3)}
    pos = series["gnss_pos"]
    np.testing.assert_array_equal(pos.epoch, np.arange(0, 1001, 20))
    np.testing.assert_array_equal(series["log"].epoch, np.arange(0, 1001, 5))
    out = (pos.epoch / 10 >= 30) & (pos.epoch / 10 < 42)
    assert out.sum() == 6
    for name in ("gnss_pos", "gnss_vel"):
        np.testing.assert_array_equal(series[name].valid, ~out)
        assert np.isnan(series[name].value[out]).all() and np.isfinite(series[name].value[~out]).all()
        assert np.isnan(terms[f"aiding/{name}/error"][out]).all()


def test_same_seed_same_bytes_whatever_the_chunking():
    """The draws are rows of each term's own stream by sample index: chunks of 7000 and of 50000
    epochs give the same bytes; another seed other ones."""
    t = _tables(log={"noise_mps": 0.1, "current_variation_mps": 0.05},
                gnss={"horizontal_noise_m": 1.0, "slow_horizontal_m": 1.0, "horizontal_velocity_noise_mps": 0.1})
    a, ra = _measure(t, seed=5, n=60_000, chunk=7000)
    b, rb = _measure(t, seed=5, n=60_000, chunk=50_000)
    c, _ = _measure(t, seed=6, n=60_000)
    for k in a:
        assert a[k]["value"].tobytes() == b[k]["value"].tobytes()
        assert not np.array_equal(a[k]["value"], c[k]["value"])
    assert all(ra[k].tobytes() == rb[k].tobytes() for k in ra)


def test_aiding_leaves_the_imus_bytes_as_they_were():
    """The same scenario and seed with and without [aiding]: the measured increments, the encoder
    and every IMU error term to the bit (the aiding sensors draw from streams of their own); and
    the aiding sensors on a still base measure minus the current and the site."""
    sc = scenario.load("static-reversal", hours=0.002)
    aided = sc.updated({"aiding": {"log": {"noise_mps": 0.1, "current_mps": [0.5, 0.0]},
                                   "gnss": {"horizontal_noise_m": 1.0, "vertical_noise_m": 2.0}}})
    plain_models, aided_models = error_models(sc, 4), error_models(aided, 4)
    chunks = list(ideal_chunks(sc, plain_models, threads=1))
    for c in chunks:
        p, a = plain_models.sensors.measure(c), aided_models.sensors.measure(c)
        assert p.aiding == {} and set(a.aiding) == {"log", "gnss_pos", "gnss_vel"}
        assert p.imu.dtheta.tobytes() == a.imu.dtheta.tobytes() and p.imu.dvel.tobytes() == a.imu.dvel.tobytes()
        assert p.encoder.tobytes() == a.encoder.tobytes()
        assert all(p.realized[k].tobytes() == a.realized[k].tobytes() for k in p.realized)
    log = a.aiding["log"].value                                   # heading 0: forward north, lateral east
    assert np.abs(log.mean(axis=0) - [0.0, -0.5]).max() < 4 * 0.1 / np.sqrt(len(log)) + 0.01


def _scenario_file(tmp_path, aiding):
    p = tmp_path / "s.toml"
    p.write_text('name = "a"\nduration_h = 0.01\n[site]\nlatitude_deg = 30.0\nlongitude_deg = 110.0\n' + aiding)
    return p


@pytest.mark.parametrize("aiding, words", [
    ("[aiding.gnss]\noutages = [{ start_s = 30.0, duration_s = 10.0 }]\n",
     ["aiding.gnss.outages[0].duration_s", "= 10", "allowed (0, 6]"]),
    ("[aiding.gnss]\noutages = [{ start_s = 40.0, duration_s = 1.0 }]\n",
     ["aiding.gnss.outages[0].start_s", "allowed [0, 36)"]),
    ("[aiding.gnss]\nhorizontal_noise_m = -1.0\n", ["aiding.gnss.horizontal_noise_m", "out of range", "[0, 1000]"]),
    ("[aiding.log]\nrate_hz = 3.0\n", ["aiding.log.rate_hz", "= 3", "rates.imu_hz (200) divided by a whole number"]),
    ("[aiding.log]\nbias_mps = [0.1]\n", ["aiding.log.bias_mps", "list of 2 to 2 items"]),
    ("[aiding.log]\ncurrent_mps = [0.1, 20.0]\n", ["aiding.log.current_mps[1]", "[-10, 10]"]),
    ("[aiding.sonar]\n", ["unknown key 'aiding.sonar'", "aiding.log, aiding.gnss"]),
])
def test_bad_aiding_is_one_line_and_writes_nothing(tmp_path, aiding, words):
    """A GNSS outage past the run's 36 s, a value out of range, a rate the IMU's is no multiple
    of, an unknown sensor: one line naming the file and the key, exit 2, no dataset."""
    out = tmp_path / "d.h5"
    r = cli("dataset", _scenario_file(tmp_path, aiding), "--out", out, "--quiet")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "s.toml" in lines[0], r.stderr
    assert all(w in lines[0] for w in words), lines[0]
    assert not out.exists() and not list(tmp_path.glob("*.part"))
