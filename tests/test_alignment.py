"""Self-alignment (rotsins_mj.alignment) on exact analytic streams (studies.synthetic), no physics.

The static limits. The error equations (evaluation/linear.py; phi by C_est = (I - [phi x]) C_true, eps
and nabla measured minus true, in n; w_ie^n = (0, W cos L, W sin L), f^n = (0, 0, g)):

    dphi/dt = -w_ie^n x phi - eps^n,        ddv/dt = f^n x phi + nabla^n - 2 w_ie^n x dv.

Aligned on a still base every rate is zero; with f^n x phi = (-g phi_N, g phi_E, 0) and
(w_ie^n x phi)_E = W cos L phi_U - W sin L phi_N:

    ddv_E/dt  = -g phi_N + nabla_E = 0                        =>  phi_N =  nabla_E / g
    ddv_N/dt  =  g phi_E + nabla_N = 0                        =>  phi_E = -nabla_N / g
    dphi_E/dt = -W cos L phi_U + W sin L phi_N - eps_E = 0    =>  phi_U = -eps_E / (W cos L) + tan L phi_N

So a north bias tilts the estimate about east against its sign, an east bias about north with
it, and a positive east drift turns it by -eps_E / (W cos L) about up (the heading, clockwise
from north, reads phi_U: low, west of the truth), plus the east bias's tan L nabla_E / g (1.2
arcsec here). These states are what zero velocity cannot see (phi, nabla_h, eps tied as above);
the filter ends where that set is nearest its prior (zero drift and bias) in the prior's metric.
For phi_N and phi_U that is the limit itself (the prior of phi, 10 arcmin and 1 deg, against
10 micro-g / g and 0.004 deg/h / (W cos L): 1e-4 and 1e-7 relative); phi_E is pulled as well by
eps_N = -W sin L phi_E and eps_U = W cos L phi_E along that set:

    phi_E = [-g nabla_N / s_a^2 + W (cos L eps_U - sin L eps_N) / s_g^2] / [g^2 / s_a^2 + W^2 / s_g^2],

5.3 % from -nabla_N / g for these biases and priors (s_a = 10 micro-g, s_g = 0.004 deg/h): the
10 % asked holds. eps_U itself is seen only slowly (through phi_U's ramp); with the stream's
noise figures (none: ARW = VRW = 0 in the filter) the hour learns it; with the paper's
0.001 deg/sqrt(h) it does not, and the heading stays 10 % off the limit after 1 h.
"""

import numpy as np
import pytest

from rotsins_mj import earth, units
from rotsins_mj.alignment import STATES, CoarseAlignment, FineAlignment
from rotsins_mj.refusal import UserError
from rotsins_mj.rotations import attitude_error, quat_about_z, quat_mul, quat_to_dcm
from rotsins_mj.sim.profiles import TurntableSchedule
from rotsins_mj.studies.synthetic import Rolling, indexing_attitude, indexing_increments

LAT, LON, H, T = np.deg2rad(30.0), 1.9, 0.0, 0.005
EPS = np.array([0.004, -0.004, 0.004]) * units.DEG_PER_H
NAB = np.array([-10.0, 10.0, 10.0]) * units.MICRO_G
FILTER = dict(arw=0.0, vrw=0.0, vel_noise=1e-3, gyro_sigma=0.004 * units.DEG_PER_H, accel_sigma=10.0 * units.MICRO_G)
COARSE_S, HOUR, CHUNK = 120.0, 3600.0, 4000
#: |phi - residual limit| bounds under the swing (E, N, U; arcsec): the measured values (the test's
#: docstring) with a margin of 3 (pivot, and the IMU site's level) and 2 (the IMU site's heading).
BOUND_PIVOT, BOUND_IMU = np.array([0.01, 0.01, 0.01]), np.array([0.02, 0.02, 0.3])
PARKED = TurntableSchedule.visiting((0.0,))
FOUR_POSITIONS = TurntableSchedule.visiting(tuple(np.deg2rad([0.0, 180.0, 270.0, 90.0])), np.deg2rad(9.0), np.deg2rad(10.0), 300.0)


def static_limits(C_ns, lat=LAT, h=H):
    """The static limits (phi_E, phi_N, phi_U) (rad) of the module docstring for the biases
    EPS, NAB resolved through C_ns (3, 3)."""
    eps_n, nab_n, g = C_ns @ EPS, C_ns @ NAB, earth.gravity(lat, h)
    return np.array([-nab_n[1] / g, nab_n[0] / g,
                     -eps_n[0] / (earth.OMEGA_IE * np.cos(lat)) + np.tan(lat) * nab_n[0] / g])


def align(increments, seconds, lla=(LAT, LON, H), lever_arm_s=None, **settings):
    """Coarse alignment over COARSE_S, then fine to ``seconds``, on ``increments(i0, n)`` fed in
    chunks of CHUNK: (coarse q_nx at its end, FineResult, the innovations (m, 2) m/s)."""
    n_coarse, n = round(COARSE_S / T), round(seconds / T)
    coarse = CoarseAlignment(lla[0], lla[2], T)
    coarse.add(*increments(0, n_coarse))
    fine = FineAlignment(coarse.q_nx(), lla, T, i0=n_coarse, **{**FILTER, **settings})
    tracks = [fine.add(*increments(i, min(CHUNK, n - i)), lever_arm_s) for i in range(n_coarse, n, CHUNK)]
    return coarse.q_nx(), fine.result(), np.concatenate([t.innovation for t in tracks])


def indexing(schedule):
    """The level IMU on the still base turned by ``schedule``, with the biases EPS, NAB."""
    return lambda i0, n: indexing_increments(i0, n, T, LAT, H, schedule, EPS, NAB)


def within_coarse_budget(phi, C_ns):
    """The coarse alignment's budget (test_coarse_alignment_on_a_static_base) for the attitude
    error phi (3,) (rad) with the biases resolved through C_ns (3, 3)."""
    lim = static_limits(C_ns)
    lim[2] = -(C_ns @ EPS)[0] / (earth.OMEGA_IE * np.cos(LAT))
    budget = np.array([0.3, 0.3 + abs((C_ns @ EPS)[1]) * COARSE_S / 2.0 / units.ARCSEC, 5.0]) * units.ARCSEC
    return np.all(np.abs(phi - lim) <= budget)


def within_limits(phi, limits, rel=0.10, floor=0.2 * units.ARCSEC):
    """|phi - limits| within rel of each limit or ``floor``, the larger."""
    return np.all(np.abs(phi - limits) <= np.maximum(rel * np.abs(limits), floor))


def test_parked_alignment_reaches_the_static_limits():
    """Parked heading north (C_ns = I), 1 h: the three final attitude errors within 10 % (or 0.2
    arcsec) of the limits of the module docstring (measured 5.3 %, 0.02 %, 0.04 %), and every
    state's error within 3 of the filter's own sigma (its covariance is consistent)."""
    _, res, _ = align(indexing(PARKED), HOUR)
    phi = attitude_error(res.q_nx, indexing_attitude([res.i * T], PARKED)[0])
    assert within_limits(phi, static_limits(np.eye(3))), (phi / units.ARCSEC, static_limits(np.eye(3)) / units.ARCSEC)
    errors = np.concatenate([phi, res.vel_enu[:2], res.gyro_bias - EPS, res.accel_bias - NAB])
    assert np.all(np.abs(errors) <= 3.0 * res.sigma), dict(zip(STATES, errors / res.sigma))


def test_indexing_alignment_beats_the_parked_limit_and_finds_the_drifts():
    """Indexing through 0, 180, 270, 90 deg (9 deg/s, 10 deg/s^2, 300 s dwell), 1 h: the east
    drift of each position differs (eps_E = cos a eps_x - sin a eps_y), so the horizontal drifts
    and biases part from the attitude and the heading error falls far below the parked limit
    (63.3 arcsec): within 4e-3 arcsec (measured 4.2e-4, a margin of 10), the horizontal drifts
    within 4e-4 of their true values (measured 4.0e-5 and 1.2e-6, a margin of 10: the paper's
    20 % holds here, noise-free, with room), the errors within 3 sigma (measured 1.0 at most).
    The turn about the vertical leaves the vertical accelerometer bias unmodulated, seen only
    through the tilts: of the biases, the report's alignment figure greys exactly that one
    (report.weakly_observable: the filter's 1-sigma at the end against its prior, measured 0.003,
    0.003, 0.01 for the drifts and 0.001, 0.001, 1.0 for the biases)."""
    from rotsins_mj.jobs.report import weakly_observable
    _, res, _ = align(indexing(FOUR_POSITIONS), HOUR)
    prior = np.repeat([FILTER["gyro_sigma"], FILTER["accel_sigma"]], 3)
    assert weakly_observable(prior, res.sigma[5:11])[1].tolist() == [False, False, True], res.sigma[5:11] / prior
    phi = attitude_error(res.q_nx, indexing_attitude([res.i * T], FOUR_POSITIONS)[0])
    assert abs(phi[2]) <= 4e-3 * units.ARCSEC < abs(static_limits(np.eye(3))[2]), phi / units.ARCSEC
    np.testing.assert_allclose(res.gyro_bias[:2], EPS[:2], rtol=4e-4)
    errors = np.concatenate([phi, res.vel_enu[:2], res.gyro_bias - EPS, res.accel_bias - NAB])
    assert np.all(np.abs(errors) <= 3.0 * res.sigma), dict(zip(STATES, errors / res.sigma))


def _in_vehicle_frame(schedule, seconds):
    """The indexing stream of ``indexing(schedule)`` resolved into x = s Rz(-alpha) as the
    conventional-encoder scheme resolves it: (increments(i0, n) in x, alpha at epochs (N + 1,))."""
    from rotsins_mj import scenario
    from rotsins_mj.chunks import Increments
    from rotsins_mj.nav.schemes import SCHEMES
    n = round(seconds / T)
    dtheta, dvel = indexing(schedule)(0, n)
    alpha = schedule(np.arange(n + 1) * T)[0]                 # (N + 1, 1): the axis z
    nav = SCHEMES["conventional-encoder"](scenario.load("static-reversal", hours=0.001))
    nav.reset(0, alpha[0])
    inc = nav.resolve(Increments(0, dtheta, dvel), alpha[1:])
    return (lambda i0, k: (inc.dtheta[i0:i0 + k], inc.dvel[i0:i0 + k])), alpha


def test_alignment_in_a_turning_frame_equals_the_imu_frames():
    """Aligned on the increments resolved into the vehicle frame x = s Rz(-alpha) (a conventional
    scheme's; here C_nx = I, the IMU's turn undone), the drift and bias kept as states in s and
    turned into x by the angle (C_xs): the
    same alignment as in s, turned by the angle (20 min of the four-position indexing: the
    horizontal drifts within 1e-6 deg/h, the level within 1e-3 arcsec, the heading within what
    that drift means to it, 1e-6 deg/h / (W cos L) = 0.017 arcsec, and the vertical drift, seen
    only through the heading's ramp, within 1e-5 deg/h; measured 2e-7 and 4e-6 deg/h, 3e-5 and
    0.003 arcsec, the resolving's residual). With the states fixed in x instead
    (C_xs left out), each turn flips the horizontal accelerometer biases in x, which the filter
    reads as heading: over 100 arcsec off (measured 2500)."""
    seconds = 1200.0
    increments, alpha = _in_vehicle_frame(FOUR_POSITIONS, seconds)
    _, res_s, _ = align(indexing(FOUR_POSITIONS), seconds)
    n_coarse, n = round(COARSE_S / T), round(seconds / T)
    C_xs = np.swapaxes(quat_to_dcm(quat_about_z(-alpha[:, 0])), -1, -2)        # Rz(alpha)
    results = {}
    for turned in (True, False):
        coarse = CoarseAlignment(LAT, H, T)
        coarse.add(*increments(0, n_coarse))
        fine = FineAlignment(coarse.q_nx(), (LAT, LON, H), T, i0=n_coarse, **FILTER)
        for i in range(n_coarse, n, CHUNK):
            k = min(CHUNK, n - i)
            fine.add(*increments(i, k), C_xs=C_xs[i + 1:i + k + 1] if turned else None)
        results[turned] = fine.result()
    q_x = quat_mul(res_s.q_nx, quat_about_z(-alpha[res_s.i, 0]))
    drift = 1e-6 * units.DEG_PER_H                       # the heading is the east drift over W cos L
    bound = np.array([1e-3 * units.ARCSEC, 1e-3 * units.ARCSEC, drift / (earth.OMEGA_IE * np.cos(LAT))])
    diff = attitude_error(results[True].q_nx, q_x)
    assert np.all(np.abs(diff) < bound), diff / units.ARCSEC
    off = np.abs(results[True].gyro_bias - res_s.gyro_bias)
    assert np.all(off < drift * np.array([1.0, 1.0, 10.0])), off / units.DEG_PER_H
    fixed = attitude_error(results[False].q_nx, np.array([1.0, 0.0, 0.0, 0.0]))   # x's truth: level, north
    assert abs(fixed[2]) > 100 * units.ARCSEC, fixed / units.ARCSEC


def test_an_arm_given_in_s_is_turned_and_differenced_as_the_caller_would():
    """The filter given the frame as q_sx and the pivot's arm in s (``q_sx``, ``arm_s``: what the
    scheme's initialiser gives it) aligns to the same bytes as given C_xs = C(q_sx)^T, the arm
    r^x = C_xs r^s at every epoch and its rate by np.gradient over each chunk (what the
    initialiser computed before the filter took it over): the turning frame of the four-position
    indexing with 30 s dwells (the arm turning in x through most of the fine part), 300 s, in
    chunks of 399, 1, 200, 399, 600 and 3001 intervals over and over, so that updates (every 200)
    fall inside chunks (the central difference), on their first and last interval (one-sided) and
    alone in a chunk (no rate)."""
    seconds, sizes = 300.0, (399, 1, 200, 399, 600, 3001)
    schedule = TurntableSchedule.visiting(tuple(np.deg2rad([0.0, 180.0, 270.0, 90.0])), np.deg2rad(9.0),
                                          np.deg2rad(10.0), 30.0)
    increments, alpha = _in_vehicle_frame(schedule, seconds)
    q_sx = quat_about_z(-alpha[:, 0])
    r_s = np.array(ROLL.lever_arm_s)
    n_coarse, n = round(COARSE_S / T), round(seconds / T)
    coarse = CoarseAlignment(LAT, H, T)
    coarse.add(*increments(0, n_coarse))
    starts = [n_coarse]
    while starts[-1] < n:
        starts.append(min(n, starts[-1] + sizes[(len(starts) - 1) % len(sizes)]))
    tracks, results = {}, {}
    for given in ("s", "x"):
        fine = FineAlignment(coarse.q_nx(), (LAT, LON, H), T, i0=n_coarse, **FILTER)
        tracks[given] = []
        for i, end in zip(starts[:-1], starts[1:]):
            q = q_sx[i + 1:end + 1]                             # at the intervals' ends
            if given == "s":
                track = fine.add(*increments(i, end - i), q_sx=q, arm_s=r_s)
            else:
                C_xs = np.swapaxes(quat_to_dcm(q), -1, -2)
                r_x = C_xs[:, :, 0] * r_s[0] + C_xs[:, :, 1] * r_s[1] + C_xs[:, :, 2] * r_s[2]
                rate = np.gradient(r_x, T, axis=0) if end - i > 1 else np.zeros_like(r_x)
                track = fine.add(*increments(i, end - i), r_x, rate, C_xs)
            tracks[given].append(np.column_stack([track.q_nx, track.gyro_bias, track.accel_bias, track.innovation]))
        results[given] = fine.result()
    assert sum(len(t) for t in tracks["s"]) == (n - n_coarse) // fine.m            # every update compared
    np.testing.assert_array_equal(np.concatenate(tracks["s"]), np.concatenate(tracks["x"]))
    for key in ("q_nx", "vel_enu", "gyro_bias", "accel_bias", "sigma"):
        np.testing.assert_array_equal(getattr(results["s"], key), getattr(results["x"], key), err_msg=key)


def test_coarse_alignment_on_a_static_base():
    """Coarse alignment alone, 120 s, parked heading north with the biases. Budget (coarse.py's
    docstring): level nabla_h / g, with the north drift's tilt eps_N t / 2 (0.24 arcsec at 120 s)
    about north; heading -eps_E / (W cos L) (63.3 arcsec), with the tilts' and the north drift's
    couplings (of order tan L nabla_E / g, 1.2 arcsec): level within 0.3 arcsec of its limits plus
    eps_N t / 2, heading within 5 arcsec (measured 0.001, 0.24, 1.5 arcsec off); an exact stream
    without biases aligns to 1e-6 arcsec."""
    n = round(COARSE_S / T)
    coarse = CoarseAlignment(LAT, H, T)
    for i in range(0, n, CHUNK):
        coarse.add(*indexing(PARKED)(i, min(CHUNK, n - i)))
    phi = attitude_error(coarse.q_nx(), indexing_attitude([n * T], PARKED)[0])
    assert within_coarse_budget(phi, np.eye(3)), (phi - static_limits(np.eye(3))) / units.ARCSEC
    exact = CoarseAlignment(LAT, H, T)
    exact.add(*indexing_increments(0, n, T, LAT, H, PARKED))
    assert np.abs(attitude_error(exact.q_nx(), indexing_attitude([n * T], PARKED)[0])).max() < 1e-6 * units.ARCSEC


ROLL = Rolling((LAT, LON, H), np.deg2rad(6.0), 10.0, (0.05, 0.02, 0.12), phase=0.3)


@pytest.fixture(scope="module")
def rolling_stream():
    """The roll's exact increments over the hour with the biases, (dtheta, dvel) (n, 3) each,
    made chunk by chunk (the quadrature's work arrays stay small)."""
    n = round(HOUR / T)
    parts = [ROLL.increments(i, min(CHUNK, n - i), T) for i in range(0, n, CHUNK)]
    return (np.concatenate([p[0] for p in parts]) + EPS * T, np.concatenate([p[1] for p in parts]) + NAB * T)


@pytest.mark.parametrize("measured", ["imu-site", "pivot"])
def test_alignment_under_a_roll_about_a_still_pivot(rolling_stream, measured):
    """A roll of 6 deg / 10 s about a still pivot, the IMU site 0.13 m from it (rolling at up to
    8.6 mm/s), parked, biases as above, 1 h, exact increments (6-node Gauss-Legendre of the
    analytic motion). Measured either (a) the IMU site's zero velocity, the swing as noise
    (vel_noise 1 cm/s), or (b) the pivot's through the lever arm (1 mm/s). The limits are the
    static ones of the mean attitude (the roll's 0.1 Hz part of nabla^n moves the velocity by
    nabla theta / w ~ 1e-5 m/s: no tilt). Coarse under the roll: the site's displacement (1.4 cm)
    against P_a's horizontal growth (180 m at 120 s) bounds the swing's part by 16 arcsec; the
    least squares over 12 periods of a sinusoid leaves 0.005 arcsec of it (measured without
    biases), so the static coarse budget holds (measured 0.002, 0.24, 1.5 arcsec off). Fine: within 10 % (0.2 arcsec) of the limits, either measurement
    (measured 5.4 % at most, both). The pivot's measured velocity over the second half holds only
    what the lever arm does not explain: the z bias rolled into the horizontal,
    nabla_z theta / w = 1.6e-5 m/s (measured 1.3e-5), under 5e-5 m/s; the site's is its swing,
    over 5 mm/s (measured 7.6 mm/s)."""
    dtheta, dvel = rolling_stream
    q0, _, lla0 = ROLL.truth(np.array([COARSE_S]))
    settings = dict(vel_noise=1e-2) if measured == "imu-site" else dict(lever_arm_s=np.array(ROLL.lever_arm_s))
    q_coarse, res, innovation = align(lambda i0, n: (dtheta[i0:i0 + n], dvel[i0:i0 + n]), HOUR, lla=lla0[0],
                                      **settings)
    swing = np.abs(innovation[len(innovation) // 2:]).max()
    assert swing < 5e-5 if measured == "pivot" else swing > 5e-3, swing
    C_mean = quat_to_dcm(ROLL.truth(np.arange(0.0, HOUR, 0.5))[0]).mean(0)
    lim = static_limits(C_mean)
    phi_coarse = attitude_error(q_coarse, q0[0])
    assert within_coarse_budget(phi_coarse, C_mean), (phi_coarse - lim) / units.ARCSEC
    phi = attitude_error(res.q_nx, ROLL.truth(np.array([res.i * T]))[0][0])
    assert within_limits(phi, lim), (phi / units.ARCSEC, lim / units.ARCSEC)


@pytest.mark.parametrize("key, value", [("arw", -1e-7), ("vrw", -1.0), ("vel_noise", 0.0), ("gyro_sigma", -1.0),
                                        ("update_s", 0.0), ("update_s", -1.0), ("period", 0.0)])
def test_bad_settings_are_refused_in_one_line(key, value):
    """A negative noise figure or a non-positive duration: a UserError, one line naming the key."""
    settings = {**FILTER, "update_s": 1.0, "period": T, key: value}
    period = settings.pop("period")
    with pytest.raises(UserError) as exc:
        FineAlignment((1.0, 0.0, 0.0, 0.0), (LAT, LON, H), period, **settings)
    assert f"'{key}'" in str(exc.value) and "\n" not in str(exc.value)


def test_coarse_refuses_a_bad_period_and_a_pole():
    """The coarse alignment's own settings: a non-positive period, a latitude at the pole (no
    horizontal Earth rate to find north by)."""
    for lat, period, key in ((LAT, -T, "period"), (0.5 * np.pi, T, "lat")):
        with pytest.raises(UserError, match=f"'{key}'"):
            CoarseAlignment(lat, H, period)


# --- The alignment in the pipeline, on the physics (rotsins_mj.studies.alignment_check) ---------------

@pytest.mark.slow
def test_physics_static_parked_alignment_reaches_the_static_limits():
    """Issue 20: static base, turntable parked, constant biases, no noise, 1 h alignment in the
    physics: each final attitude error within 10 % (or 0.2 arcsec, the larger) of its static limit
    (the mount's sag is part of the truth the error is taken against; measured: the note)."""
    from rotsins_mj.studies.alignment_check import aligned, constant_only, static_limits
    init, truth = aligned(constant_only("static-reversal", {"schedule": "parked"}))
    init = init["improved"]
    phi, lim = init.rows()[-1, 1:4], static_limits(truth.C_ns)
    assert np.all(np.abs(phi - lim) <= np.maximum(0.10 * np.abs(lim), 0.2 * units.ARCSEC)), (phi / units.ARCSEC,
                                                                                            lim / units.ARCSEC)


@pytest.mark.slow
def test_physics_four_position_alignment_beats_the_parked_heading_and_finds_the_drifts():
    """The same with the turntable indexing through the paper's four positions: the heading error
    at the end at least 3 x below the parked limit, the horizontal drifts within 20 %, for every
    scheme aligning on its own increments in the frame it integrates (the conventional ones on
    those resolved with the measured angle, the drifts turned into that frame by it)."""
    from rotsins_mj.studies.alignment_check import EPS, FOUR_POSITIONS, aligned, constant_only, static_limits
    inits, _ = aligned(constant_only("static-reversal", FOUR_POSITIONS), ("improved", "conventional", "conventional-encoder"))
    parked = static_limits(np.eye(3))[2]                 # parked at 0 deg: the IMU's axes along E, N, U
    for name, init in inits.items():
        assert abs(init.rows()[-1, 3]) * 3 <= abs(parked), (name, init.rows()[-1, 1:4] / units.ARCSEC)
        np.testing.assert_allclose(init.result.gyro_bias[:2], EPS[:2], rtol=0.20, err_msg=name)


@pytest.mark.slow
@pytest.mark.parametrize("velocity, bound_arcsec", [("pivot", BOUND_PIVOT), ("imu", BOUND_IMU)])
def test_physics_alignment_under_the_swing_reaches_the_residual_limits(velocity, bound_arcsec):
    """Under the swing of swing-four-position, turntable parked, constant biases, no noise, 1 h.
    The reference (studies.alignment_check.residual_limits): the static limits of the module
    docstring for the mean attitude over the alignment's last 600 s and the residual biases, drawn
    less estimated: the swing's tilts make part of the horizontal biases observable, the filter
    finds that part, and zero velocity leaves the rest to the static limits (the instantaneous end
    attitude with the drawn biases is not the reference: -1.9, -2.1 arcsec of level against the
    run's -0.44, -0.46). Measured off the reference: the pivot measured, (+0.0002, +0.0030,
    -0.0014) arcsec (over the last 300 to 1800 s the reference moves by up to 0.005 arcsec);
    the IMU site measured, the swing as noise, (+0.007, +0.003, -0.148) arcsec, its heading still
    converging. Bounds BOUND_PIVOT, BOUND_IMU: those with a margin of 3 (2 for the IMU site's
    heading). The heading's sign too: the limit is -63.6 arcsec, so a zero or a wrong sign (the
    paper's conventional scheme ends at +1.6 arcsec here) misses by 63 arcsec."""
    from rotsins_mj.studies.alignment_check import aligned, constant_only, residual_limits
    inits, truth = aligned(constant_only("swing-four-position", {"schedule": "parked"}, velocity=velocity))
    init = inits["improved"]
    phi, ref = init.rows()[-1, 1:4], residual_limits(init, truth)
    assert phi[2] < 0.0 and ref[2] < -60.0 * units.ARCSEC, (phi / units.ARCSEC, ref / units.ARCSEC)
    assert np.all(np.abs(phi - ref) <= bound_arcsec * units.ARCSEC), ((phi - ref) / units.ARCSEC, ref / units.ARCSEC)


def _as_run_consistent(hours, k):
    """The paper's test as run (studies.alignment_check.as_run), aligned for ``hours``: every
    estimate of the improved and conventional-encoder schemes within k of the filter's own sigma
    of the truth."""
    from rotsins_mj.studies.alignment_check import as_run
    for name, (error, sigma) in as_run(hours, ("improved", "conventional-encoder")).items():
        assert np.all(np.abs(error) <= k * sigma), (name, np.round(error / sigma, 2))


def test_the_short_as_run_alignment_is_consistent_with_its_sigma():
    """swing-four-position as the paper's test was run (every error term, noise on, seed 0),
    aligned for 0.25 h (300 s coarse, 600 s fine): the attitude, drift and bias estimates of the
    improved and conventional-encoder schemes within 3 sigma of the truth, the filter's own
    (consistency: k = 3, a 0.27 % chance per Gaussian state; measured at most 2.1 sigma, the east
    tilt; a filter overconfident by 1.5 x would be at 3.2). The paper's conventional scheme is
    not: its data carry the turntable's tracking error as a rate (docs/validation.md), 4.5 sigma
    in the east tilt and the x accelerometer bias here."""
    _as_run_consistent(0.25, 3.0)


@pytest.mark.slow
def test_the_as_run_alignment_is_consistent_with_its_sigma():
    """The same over the paper's 4 h (k = 3): where the 20 % of the noise-free drift tests does
    not hold (the improved scheme's x, y, z drifts +0.4, -30.6, -27.8 % off the drawn ones), the
    filter's sigma says how far off is consistent: measured at most 1.41 sigma (the z bias; the y
    and z drifts 1.28 and 1.02). The paper's conventional scheme is 15 sigma off (the x bias)."""
    _as_run_consistent(4.0, 3.0)


def test_on_two_axes_each_frame_aligns_alike_and_the_pivot_arm_turns():
    """The self-alignment on the dual-axis model (the still table, both axes indexing with 60 s
    dwells through 0.1 h, the preset's constant biases, no noise), each scheme on its own
    increments in its own frame: the IMU's (improved) and s C_sb(alpha_m) (conventional-encoder,
    resolved through both axes, its arm and the states turned by both angles). The two are the
    same alignment in two frames: every estimate within a tenth of the filter's own sigma of the
    other's (measured 0.04), and each within 3 sigma of the truth (measured 1.0). The pivot's arm turns in s with the inner axis (its part from the outer axis to where
    the axes meet, 9 cm): held fixed, the vertical accelerometer bias came out 112 micro-g off,
    43 sigma."""
    from rotsins_mj.pipeline import default_navigation, error_models, feed, ideal_chunks, Pipeline
    from rotsins_mj import scenario
    from rotsins_mj.studies import DUAL_AXIS
    sc = scenario.load("static-reversal", hours=0.002, changes=[DUAL_AXIS]).with_steps(dwell_before_s=60.0).updated(
        {"alignment": {"duration_h": 0.1, "coarse_s": 120.0}})
    models = error_models(sc, 0, ["gyro.arw", "accel.vrw"])
    nav = default_navigation(sc, ["conventional-encoder", "improved"])
    feed(ideal_chunks(sc, models), Pipeline([], models.sensors, nav, models.compensation))
    drawn = np.concatenate([np.zeros(3), models.sensors.gyro.bias_fixed, models.sensors.accel.bias_fixed])
    found = {}
    for name, init in nav.initialisers.items():
        r = init.result
        found[name] = np.concatenate([init.end_error, r.gyro_bias, r.accel_bias])
        sigma = np.concatenate([r.sigma[:3], r.sigma[5:11]])
        assert np.all(np.abs(found[name] - drawn) < 3.0 * sigma), (name, (found[name] - drawn) / sigma)
    assert np.all(np.abs(found["improved"] - found["conventional-encoder"]) < 0.1 * sigma)
