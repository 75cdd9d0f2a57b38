"""The route (sim.route): the planned and realized path against geographiclib, the deck's motion
against finite differences of the path's own ECEF pose, and the refusals of a route the model
cannot take."""

import math

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

from rotsins_mj import earth, scenario, units
from rotsins_mj.refusal import UserError
from rotsins_mj.sim.route import MAX_LAT, deck_motion
from rotsins_mj.studies import VOYAGE

G = Geodesic.WGS84


def _voyage(hours=1.0, **route):
    sc = scenario.load("swing-four-position", hours=hours, alignment_hours=0, changes=[VOYAGE])
    return sc.updated({"route": route}) if route else sc


def _realized(track, t):
    """(lat, lon, psi) in deg of the realized path (the spline) at time t."""
    y, _, _ = track.at(np.array([float(t)]))
    return y[0] / units.DEG


def test_the_realized_track_follows_the_geodesics():
    """Every leg of studies.VOYAGE's route over 1 h (course and waypoint legs, each after a speed
    change and a turn): from the realized path's first knot after its sailing begins,
    geographiclib's Direct along the path's azimuth there for the distance sailed since lands
    where the path is at the leg's end, with its azimuth, and a waypoint leg ends on its
    waypoint (Inverse). Measured: 3.3e-5 m and 1.5e-9 deg at most, and 7e-6 m at the waypoint
    (RK4's error and the spline's between knots). Bounds: 1 mm (a thousandth of what the mount's
    deflection moves the site), 1e-6 deg (0.004 arcsec, under the closure's 0.01 arcsec)."""
    track = _voyage().route.track
    assert len(track.legs) >= 5
    for leg in track.legs:
        t_a = math.ceil(leg.t_sail)                     # a knot: the plan's own state there
        lat, lon, azi = _realized(track, t_a)
        end = G.Direct(lat, lon, azi, leg.distance * (leg.t_end - t_a) / (leg.t_end - leg.t_sail))
        lat1, lon1, azi1 = _realized(track, leg.t_end)
        miss = G.Inverse(end["lat2"], end["lon2"], lat1, lon1)["s12"]
        assert miss < 1e-3, (leg, miss)
        assert abs(math.remainder(end["azi2"] - azi1, 360.0)) < 1e-6, (leg, end["azi2"], azi1)
        if leg.waypoint is not None:
            w = np.array(leg.waypoint) / units.DEG
            assert G.Inverse(w[0], w[1], lat1, lon1)["s12"] < 1e-3, leg


def test_a_course_leg_sails_its_course_and_a_speed_change_its_acceleration():
    """After the turn onto a course leg its azimuth is the course (the turn's own geodesic
    turning iterated out, to 1e-12 rad); the speed and the heading rate never exceed the stated
    ones, and the acceleration and heading acceleration reach them."""
    sc = _voyage()
    track, r = sc.route.track, sc.route
    for leg in track.legs:
        course = r.legs[leg.leg].course
        if course is not None:
            assert abs(math.remainder(leg.azimuth - course, 2 * math.pi)) < 1e-10, leg
    t = np.arange(0.0, 3600.0, 0.25)
    dm = deck_motion(track, t)
    (_, _, _), (_, _, psi1), (_, _, psi2) = (a.T for a in track.at(t))
    speed = np.hypot(dm.vel_n[:, 0], dm.vel_n[:, 1])
    accel = np.gradient(speed, t)
    assert 20 * units.KNOT * (1 - 1e-6) < speed.max() < 20 * units.KNOT * (1 + 2e-5)   # the spline's overshoot
    assert 0.19 < np.abs(accel).max() < 0.2 * 1.001
    # the spline through 1 s knots overshoots the plan's 4 s ramps: measured 0.8 % in the rate and
    # 12 % in the heading acceleration (whose ramp holds 4 knots)
    assert 0.99 * r.turn_rate < np.abs(psi1).max() < 1.02 * r.turn_rate
    assert 0.97 * r.turn_accel < np.abs(psi2).max() < 1.2 * r.turn_accel


def _C_ie(t):
    a = earth.OMEGA_IE * t
    return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])


def _pose(track, t, dt):
    """The deck's ECEF position (3,) and C_id (3, 3) at t, i the inertial frame that coincides with
    e at t = 0 (C_ie = Rz(W t)), by earth's functions alone."""
    y, _, _ = track.at(np.array([t - dt, t, t + dt]))
    lat, lon, psi = y.T
    c, s = np.cos(psi), np.sin(psi)
    C_nd = np.zeros((3, 3, 3))
    C_nd[:, 0, 0], C_nd[:, 0, 1], C_nd[:, 1, 0], C_nd[:, 1, 1], C_nd[:, 2, 2] = c, s, -s, c, 1.0
    a = earth.OMEGA_IE * np.array([t - dt, t, t + dt])
    C_ie = np.zeros((3, 3, 3))
    C_ie[:, 0, 0], C_ie[:, 0, 1], C_ie[:, 1, 0], C_ie[:, 1, 1], C_ie[:, 2, 2] = np.cos(a), -np.sin(a), np.sin(a), np.cos(a), 1.0
    r_e = earth.lla_to_ecef(lat, lon, track.height)
    r_i = np.einsum("nij,nj->ni", C_ie, r_e)
    return r_i, C_ie @ earth.C_en(lat, lon) @ C_nd, r_e


def test_the_deck_motion_is_the_derivative_of_its_pose():
    """w_id, al_id and f0 of route.deck_motion (from the n-frame formulas) against central
    differences of the path's inertial pose (r_i = C_ie r_e, C_id = C_ie C_en C_nd), within one
    piece of the spline (steps of 0.4 and 0.2 s about the middle of a knot interval, Richardson's
    extrapolation of the two) in turns at speed, where the centripetal, the transport rate and
    the heading rate all act, and sailing. Gravitation from earth.gravity (normal gravity less
    the centrifugal). Bounds from the differences' rounding (7e-10 m of a 6e6 m vector, 4 of
    them over 0.2^2 s^2, times 5/3: 1.2e-7 m/s^2; 1e-16 / 0.2 rad/s) with a margin of 4; the
    smallest term of f0, the transport rate's v^2 / R, is 1.6e-5 m/s^2."""
    track = _voyage().route.track
    for t in (100.5, 250.5, 1000.5):                   # in a turn, in the next one, sailing
        dm = deck_motion(track, np.array([t - 0.2, t, t + 0.2]))
        r_i, C_id, r_e = _pose(track, t, 0.2)
        r_2, _, _ = _pose(track, t, 0.4)
        C_di = C_id[1].T
        a_i = (4 * (r_i[2] - 2 * r_i[1] + r_i[0]) / 0.2**2 - (r_2[2] - 2 * r_2[1] + r_2[0]) / 0.4**2) / 3
        up_e = earth.C_en(dm.lat[1], dm.lon[1])[:, 2]
        W = np.array([0.0, 0.0, earth.OMEGA_IE])
        gravitation_e = -earth.gravity(dm.lat[1], track.height) * up_e + np.cross(W, np.cross(W, r_e[1]))
        f_d = C_di @ (a_i - _C_ie(t) @ gravitation_e)
        assert np.abs(f_d - dm.f0[1]).max() < 5e-7, (t, f_d, dm.f0[1])
        _, C_2, _ = _pose(track, t, 0.4)
        W_x = C_di @ (4 * (C_id[2] - C_id[0]) / 0.4 - (C_2[2] - C_2[0]) / 0.8) / 3      # [w_id x] = C_di dC_id/dt
        w_id = np.array([W_x[2, 1], W_x[0, 2], W_x[1, 0]])
        assert np.abs(w_id - dm.w_id[1]).max() < 1e-12, (t, w_id, dm.w_id[1])
        al = (dm.w_id[2] - dm.w_id[0]) / (2 * 0.2)
        assert np.abs(al - dm.al_id[1]).max() < 1e-9, (t, al, dm.al_id[1])


def test_the_still_base_is_a_route_that_stays():
    """Without [route] the deck is ENU at the site: w_id the Earth rate, al_id zero, f0 (0, 0, g)."""
    from rotsins_mj.sim.ideal_imu import track_of
    sc = scenario.load("swing-four-position", hours=0.01, alignment_hours=0)
    dm = deck_motion(track_of(sc), np.linspace(0.0, 30.0, 7))
    assert np.array_equal(dm.w_id, np.tile(earth.omega_ie_n(sc.latitude), (7, 1)))
    assert not dm.al_id.any() and not dm.f0[:, :2].any()
    assert np.all(dm.f0[:, 2] == earth.gravity(sc.latitude, sc.height))


def _refused(hours=1.0, **changes):
    with pytest.raises(UserError) as e:
        _voyage(hours, **changes)
    msg = str(e.value)
    assert "\n" not in msg
    return msg


def test_a_route_beyond_the_model_s_validity_is_refused_naming_the_leg():
    """A course leg that sails past 80 deg within the run (200 h north at 15 kn), and a waypoint
    leg whose geodesic crosses the pole's cap, refused as soon as the leg begins, wherever the
    run ends."""
    north = [{"speed_kn": 15.0, "course": {"course_deg": 5.0, "duration_h": 300.0}}]
    msg = _refused(250.0, legs=north)
    assert "'route.legs[0]' reaches latitude 80.0 deg" in msg and "+-80 deg" in msg, msg
    assert scenario.load("swing-four-position", hours=24.0, alignment_hours=0, changes=[VOYAGE]).updated(
        {"route": {"legs": north}}).route is not None          # within the validity for the run's 24 h
    pole = [{"speed_kn": 20.0, "course": {"course_deg": 0.0, "duration_h": 2.0}},
            {"speed_kn": 20.0, "waypoint": {"latitude_deg": 70.0, "longitude_deg": -70.0}}]
    msg = _refused(3.0, legs=pole)                     # the geodesic to it passes over the pole's cap
    assert "'route.legs[1].waypoint' its geodesic reaches latitude 89.8 deg" in msg, msg
    assert "a pole cannot be crossed" in msg, msg
    assert MAX_LAT == 80.0 * units.DEG


@pytest.mark.parametrize("changes, words", [
    ({"legs": []}, "'route.legs' is empty"),
    ({"legs": [{"speed_kn": 31.0, "course": {"course_deg": 0.0, "duration_h": 1.0}}]},
     "'route.legs[0].speed_kn' = 31.0 is out of range: allowed [0, 30]"),
    ({"legs": [{"speed_kn": 0.0, "waypoint": {"latitude_deg": 31.0, "longitude_deg": 111.0}}]},
     "'route.legs[0].speed_kn' = 0: a waypoint leg must sail"),
    ({"turn_rate_dps": 6.0}, "'route.turn_rate_dps' = 6.0 is out of range: allowed (0, 5]"),
    ({"accel_mps2": 0.0}, "'route.accel_mps2' = 0.0 is out of range: allowed (0, 1]"),
    ({"legs": [{"speed_kn": 10.0}]}, "'route.legs[0]' must have exactly one of 'waypoint' and 'course'"),
    ({"legs": [{"speed_kn": 10.0, "course": {"course_deg": 180.0, "duration_h": 0.01}}]},
     "'route.legs[0].course.duration_h' = 0.01 is shorter than the leg's speed change and turn"),
    ({"legs": [{"speed_kn": 10.0, "waypoint": {"latitude_deg": 30.001, "longitude_deg": 110.0}}]},
     "'route.legs[0].waypoint' is 500 m from where the turn onto it ends: too close to turn to"),
])
def test_a_bad_route_is_refused_in_one_line(changes, words):
    msg = _refused(**changes)
    assert words in msg and "voyage_closure.toml" in msg, msg


def test_the_route_is_planned_again_not_pickled():
    import pickle
    sc = _voyage(hours=0.1)
    knots = sc.route.track.knots
    back = pickle.loads(pickle.dumps(sc))
    assert "track" not in back.route.__dict__ and back.route == sc.route
    assert np.array_equal(back.route.track.knots, knots)


def test_a_process_plans_an_equal_route_it_receives_once():
    """Each segment of a run on a cluster unpickles its own Route: a process takes the plan of
    the last equal route it received (the same Track), and plans another route's; a route made
    here plans its own, so the command holds no plan beside its scenario's."""
    import pickle
    sc = _voyage(hours=0.1)
    one, two = (pickle.loads(pickle.dumps(sc)).route for _ in range(2))
    assert one is not two and one.track is two.track
    assert one.track is not sc.route.track and np.array_equal(one.track.knots, sc.route.track.knots)
    other = pickle.loads(pickle.dumps(_voyage(hours=0.1, heading_deg=100.0))).route
    assert other != one and other.track is not one.track
    assert _voyage(hours=0.1).route.track is not sc.route.track


@pytest.mark.parametrize("name", ["voyage-four-position", "voyage-sixteen-position", "voyage-30-day"])
def test_the_built_in_voyages_sail_after_a_moored_alignment(name):
    """The built-in voyages: moored (speed 0, heading held) through the 4 h alignment, then at
    15-20 kn with at least four course changes (the legs completed: three in 72 h, more in 30 days)."""
    sc = scenario.load(name)
    track = sc.route.track
    assert sc.nav_start == 4 * units.HOUR and sc.route.depart == sc.nav_start
    t = np.arange(0.0, sc.duration, 60.0)
    dm = deck_motion(track, t)
    speed = np.hypot(dm.vel_n[:, 0], dm.vel_n[:, 1])
    moored = t < sc.nav_start
    assert np.abs(speed[moored]).max() < 1e-12 and np.ptp(dm.psi[moored]) < 1e-12
    assert 15 * units.KNOT * 0.999 < speed[t > sc.nav_start + 600].min()
    assert speed.max() < 20 * units.KNOT * 1.001
    courses = np.degrees(dm.psi[t > sc.nav_start + 600]) % 360.0
    assert len(track.legs) >= 3 and np.ptp(courses) > 90.0


def test_the_distance_sailed_is_the_speed_integrated():
    """Track.distance (the gravity disturbance's argument) against the realized speed integrated
    over the route's hour (trapezoids of 0.1 s: their error under 1e-6 m): within 1e-5 of the
    distance; measured 6.4 cm in 27.6 km, the chords of the turns between knots (8 m on a
    radius of 470 m at 16 kn and 1 deg/s: 1e-4 m each), nothing to a field correlated over
    kilometres. Zero moored and on the still base."""
    from rotsins_mj.sim.ideal_imu import track_of
    track = _voyage().route.track
    t = np.arange(0.0, 3600.0, 0.1)
    vel = deck_motion(track, t).vel_n
    sailed = np.concatenate([[0.0], np.cumsum(0.5 * (np.hypot(*vel[1:, :2].T) + np.hypot(*vel[:-1, :2].T)) * 0.1)])
    got = track.distance(t)
    assert sailed[-1] > 25e3
    assert np.array_equal(got, _distance_on_every_knot(track, t))
    for piece in (t[:7], t[-3:], t[1000:1001], np.array([-300.0, -256.0, 3600.0 + 256.0, 4000.0])):
        assert np.array_equal(track.distance(piece), _distance_on_every_knot(track, piece)), piece
    assert np.abs(got - sailed).max() < 1e-5 * sailed[-1], np.abs(got - sailed).max()
    assert not track_of(scenario.load("swing-four-position", hours=0.01, alignment_hours=0)).distance(t).any()


def _distance_on_every_knot(track, t):
    """Track.distance interpolated on the whole track at once (the reference of its window):
    ``t`` beyond the track's ends takes the end's distance."""
    from rotsins_mj.sim.route import KNOT_S, PAD_S
    return np.interp(t / KNOT_S + PAD_S, np.arange(len(track.knots)), track._sailed) - track._sailed[PAD_S]
