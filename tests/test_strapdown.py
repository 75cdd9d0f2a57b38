"""The strapdown's update steps (rotsins_mj.nav.strapdown), each against a motion whose answer is
known in closed form, and the one quaternion-to-DCM (rotations.dcm_of) they rotate with."""

import numpy as np

from rotsins_mj import earth
from rotsins_mj.nav.strapdown import (NavState, Strapdown, attitude_update, position_update, velocity_increment,
                                      velocity_update)
from rotsins_mj.rotations import axis_rot, quat_about, quat_mul, quat_to_dcm, rotate_of

T = 0.005
Q0 = tuple(np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2]))


def test_quaternion_to_dcm_is_rodrigues_and_rotates_as_the_kernels_do():
    """quat_to_dcm of the quaternion of a turn by a about the unit axis u equals Rodrigues'
    formula (rotations.axis_rot) to 1e-15, and rotate_of (the kernels' C(q) v) equals quat_to_dcm(q) v
    to 1e-15; a transposed or sign-flipped formula is off by 2 sin a, order 1."""
    rng = np.random.default_rng(3)
    u = rng.normal(size=(50, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    a = rng.uniform(-np.pi, np.pi, 50)
    q = np.column_stack([np.cos(a / 2), np.sin(a / 2)[:, None] * u])
    np.testing.assert_allclose(quat_to_dcm(q), np.array([axis_rot(u[k], a[k]) for k in range(50)]), atol=1e-15)
    v = rng.normal(size=(50, 3))
    turned = np.array([rotate_of(*q[k], *v[k]) for k in range(50)])
    np.testing.assert_allclose(turned, np.einsum("nij,nj->ni", quat_to_dcm(q), v), atol=1e-15)


def test_attitude_update_turns_the_body_by_its_increments_and_the_frame_by_minus_zeta():
    """A constant rate about a fixed axis (the coning term vanishes: dtheta_prev x dtheta = 0)
    composes exactly: N steps of dtheta about z give q0 q_z(N |dtheta|); the n frame's rotation
    zeta alone gives q_z(-N |zeta|) q0. Both to 1e-14 after 1000 steps (rounding, 1e-16 a step);
    a sign error in either is off by 2 N |dtheta|, 0.2."""
    d, n = 1e-4, 1000
    q = Q0
    for _ in range(n):
        q = attitude_update(q, (0.0, 0.0, d), (0.0, 0.0, d), (0.0, 0.0, 0.0))
    np.testing.assert_allclose(q, quat_mul(Q0, quat_about("z", n * d)), atol=1e-14)
    q = Q0
    for _ in range(n):
        q = attitude_update(q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, d))
    np.testing.assert_allclose(q, quat_mul(quat_about("z", -n * d), Q0), atol=1e-14)


def test_velocity_and_position_updates_are_the_mechanization_equations():
    """One interval by hand: the specific force's increment C_nx dvel (no rotation: sculling zero,
    zeta zero) plus the Coriolis term -(w_cor x v_mid) T, and the trapezoidal latitude and
    longitude, against the steps to 1e-15 relative (the same operations; a sign or a factor
    of 2 is off by its whole term)."""
    dvel = (1e-3, -2e-3, 0.049)
    dv_f = velocity_increment(Q0, (0.0, 0.0, 0.0), dvel, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    np.testing.assert_allclose(dv_f, quat_to_dcm(np.array(Q0)) @ dvel, rtol=1e-15, atol=1e-18)
    v, w_cor = np.array([3.0, -4.0, 0.1]), np.array([1e-5, 8e-5, 5e-5])
    ve, vn = velocity_update(tuple(v), dv_f, tuple(w_cor), tuple(v), T)
    np.testing.assert_allclose([ve, vn], (v + dv_f - np.cross(w_cor, v) * T)[:2], rtol=1e-15)
    lat, r_m, r_n, h = 0.5, 6.35e6, 6.39e6, 10.0
    new = position_update(lat, 1.9, tuple(v), (ve, vn, 0.0), r_m, r_n, h, np.cos(lat), T)
    np.testing.assert_allclose(new, [lat + 0.5 * (v[1] + vn) * T / (r_m + h),
                                     1.9 + 0.5 * (v[0] + ve) * T / ((r_n + h) * np.cos(lat))], rtol=1e-15)


def test_a_still_imu_stays_level_and_still():
    """The Strapdown fed a still IMU's exact increments at 30 deg latitude (the Earth's rate
    turning s, specific force g up, both constant in s) for 600 s: its velocity within 1e-9 m/s
    of zero, its attitude within 1e-9 rad of the start (the steps' Earth-rate and Coriolis
    terms cancel the increments'; a sign error in zeta or in the Coriolis term grows as
    W t = 0.04 rad, g W t^2 = 2.6e2 m/s)."""
    lat, n = np.deg2rad(30.0), 120000
    w_ie, g = earth.omega_ie_n(lat), earth.gravity(lat, 0.0)
    dtheta, dvel = np.tile(w_ie * T, (n, 1)), np.tile([0.0, 0.0, g * T], (n, 1))
    nav = Strapdown(NavState.start([1.0, 0.0, 0.0, 0.0], np.zeros(3), [lat, 1.9, 0.0]), T)
    out = nav.step(dtheta, dvel, np.zeros(n), np.zeros(n))
    assert np.abs(out.vel_enu[-1]).max() < 1e-9, out.vel_enu[-1]
    assert np.abs(out.q[-1] - [1.0, 0.0, 0.0, 0.0]).max() < 1e-9, out.q[-1]
