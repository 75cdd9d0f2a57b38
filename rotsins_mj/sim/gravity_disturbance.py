"""The disturbance of gravity: true gravity minus WGS-84 normal gravity, in the truth only.

The ideal IMU's specific force includes it (sim.ideal_imu); the navigation keeps normal gravity
(earth.gravity), as a real INS does, so to the navigation it is an accelerometer error that no
rotation of the IMU modulates (evaluation.linear).

Sign conventions (Jekeli 2001, Inertial Navigation Systems with Geodetic Applications, ch. 6;
Torge & Mueller, Geodesy): the deflection of the vertical has a north-south component xi =
Phi - phi (astronomic minus geodetic latitude), positive when the astronomic zenith (the plumb
line, up) lies north of the geodetic one (the ellipsoid's normal), and an east-west component
eta = (Lambda - lambda) cos phi, positive when it lies east. The geodetic up at (phi, lambda) in
ECEF is u = (cos phi cos lambda, cos phi sin lambda, sin phi); du/dphi is the north unit vector
and du/dlambda = cos phi times the east one, so the astronomic up is, to first order, in ENU

    u_astro^n = u + xi n + eta e = (eta, xi, 1).

True gravity points down along it with the magnitude gamma + dg, gamma normal gravity and dg
the gravity disturbance (true minus normal magnitude at the same point; here the scalar
``anomaly``, positive when gravity is stronger than normal):

    g_true^n = -(gamma + dg) u_astro^n = g_normal^n + (-gamma eta, -gamma xi, -dg)   (first order),

so the disturbance vector, true minus normal, is delta_g^n = (-gamma eta, -gamma xi, -dg) m/s^2
ENU. The specific force f = a - g of a still IMU gains -delta_g^n = (gamma eta, gamma xi, dg): a
navigation with normal gravity sees an east accelerometer error gamma eta, a north one gamma xi
and a vertical one dg. Through the Schuler loop a constant xi makes the north position error
(xi / w_s^2)(1 - cos w_s t) gamma = R xi (1 - cos w_s t): the navigation settles about the
astronomic latitude, R xi = 154 m for 5 arcsec (tests/test_gravity_disturbance.py checks the
sign and the size against the physics).

Models (the scenario's [gravity] table, GravitySpec):

- "none": no disturbance (every scenario's default).
- "constant": xi, eta and the anomaly as given, everywhere.
- "gauss-markov": xi, eta and the anomaly three independent first-order Gauss-Markov processes
  along the distance travelled s, covariance sigma^2 exp(-|s1 - s2| / d), d the correlation
  distance. This is the along-track model of marine INS error analysis (vertical deflections
  as distance-dependent stationary random processes, which a ship steaming at speed v meets as
  time processes of correlation time d / v; Kasper 1971, JGR 76, 7844, proposed a second-order
  Markov anomaly model, Jordan 1972, JGR 77, 3660, third-order models whose deflections are
  self-consistent with the anomaly; Nash & Jordan 1978, Proc. IEEE 66, 532, review them). The
  first-order process is the simplest of them: its components are independent, which Jordan's
  self-consistent models are not (the deflections are the horizontal derivatives of the same
  disturbing potential whose vertical derivative is the anomaly). Defaults: 30 mGal, and the
  deflections 4.5 arcsec each, the value a self-consistent isotropic field of that anomaly has
  (for a harmonic field on a plane the horizontal gradient's power equals the vertical one's,
  so sigma_xi^2 + sigma_eta^2 = sigma_dg^2 / gamma^2: sigma_xi = 30 mGal / (gamma sqrt 2) =
  4.47 arcsec), with a correlation distance of 20 km: of the order these sources give for the
  open ocean (tens of mGal, a few arcsec, tens of km), not a fit to any one region.
  The process is generated on a grid of d / GRID (noise.GaussMarkov on its own stream,
  RandomStream(seed, "gravity"), from the run's seed: the same seed, the same bytes) from s = 0
  started stationary, and linearly interpolated between nodes (which lowers the variance
  between nodes by at most (1 - exp(-1 / GRID)) / 2, 0.8 %).

No package installed here carries a global model's coefficients (EGM2008 and the like come
as downloads at run time), so no map of the real field is offered; the evaluation takes the
position (lat, lon) for one, and the models above read only the distance.

On a still base the field is evaluated at the site, at s = 0: constant in time.
"""

from dataclasses import dataclass

import numpy as np

from .. import units
from ..earth import gravity
from ..keys import Key
from ..noise import GaussMarkov, RandomStream

MODELS = ("none", "constant", "gauss-markov")
GRID = 64                    # nodes of the Gauss-Markov grid per correlation distance

#: The scenario's [gravity] table.
SCHEMA = {
    "model": Key(str, "none", choices=MODELS, doc="the disturbance of gravity in the truth: none, constant (the values "
                                                  "below everywhere) or gauss-markov (a random field along the track)"),
    "xi_arcsec": Key(float, 0.0, lo=-120.0, hi=120.0, doc="constant: deflection of the vertical, north-south, arcsec "
                                                          "(positive: the astronomic zenith north of the geodetic)"),
    "eta_arcsec": Key(float, 0.0, lo=-120.0, hi=120.0, doc="constant: deflection of the vertical, east-west, arcsec "
                                                           "(positive: the astronomic zenith east of the geodetic)"),
    "anomaly_mgal": Key(float, 0.0, lo=-500.0, hi=500.0, doc="constant: gravity anomaly (true minus normal magnitude), "
                                                             "mGal (positive: gravity stronger)"),
    "sigma_dov_arcsec": Key(float, 4.5, lo=0.0, hi=60.0, doc="gauss-markov: 1-sigma of each deflection component, arcsec"),
    "sigma_anomaly_mgal": Key(float, 30.0, lo=0.0, hi=300.0, doc="gauss-markov: 1-sigma of the anomaly, mGal"),
    "correlation_km": Key(float, 20.0, lo=1.0, hi=5000.0, doc="gauss-markov: correlation distance along the track, km"),
}


@dataclass(frozen=True)
class GravitySpec:
    """A [gravity] table in SI: the model's name; xi, eta (rad) and the anomaly (m/s^2) of
    "constant"; the 1-sigma of each deflection (rad) and of the anomaly (m/s^2) and the
    correlation distance (m) of "gauss-markov". The default: no disturbance."""

    model: str = "none"
    xi: float = 0.0
    eta: float = 0.0
    anomaly: float = 0.0
    sigma_dov: float = 0.0
    sigma_anomaly: float = 0.0
    correlation: float = 1.0

    @classmethod
    def from_table(cls, t):
        """The spec of a resolved [gravity] table (engineering units)."""
        return cls(t["model"], t["xi_arcsec"] * units.ARCSEC, t["eta_arcsec"] * units.ARCSEC,
                   t["anomaly_mgal"] * units.MGAL, t["sigma_dov_arcsec"] * units.ARCSEC,
                   t["sigma_anomaly_mgal"] * units.MGAL, t["correlation_km"] * units.KM)


class GravityField:
    """The realized disturbance of a GravitySpec ``spec`` from the run's ``seed``.

    ``components(lat, lon, distance)`` gives (xi rad, eta rad, anomaly m/s^2) and ``vector``
    the disturbance delta_g^n (ENU, m/s^2, true minus normal) at arrays of positions (rad) and
    distances travelled (m, >= 0); the Gauss-Markov grid is extended as far as asked and kept,
    so the values at a distance do not depend on the order of the calls.
    """

    def __init__(self, spec, seed):
        self.spec = spec
        self.step = spec.correlation / GRID
        sigma = [spec.sigma_dov, spec.sigma_dov, spec.sigma_anomaly]
        self._gm = GaussMarkov(RandomStream(seed, "gravity"), sigma, spec.correlation, self.step)
        self._nodes = np.empty((0, 3))

    @property
    def along_track(self):
        """Whether the field reads the distance travelled (gauss-markov; the others are the
        same everywhere)."""
        return self.spec.model == "gauss-markov"

    def components(self, lat, lon, distance):
        """(xi, eta, anomaly) (n, 3) at n positions lat, lon (rad) and distances (m) travelled."""
        s = np.atleast_1d(np.asarray(distance, float))
        sp = self.spec
        if sp.model == "none":
            return np.zeros((len(s), 3))
        if sp.model == "constant":
            return np.broadcast_to([sp.xi, sp.eta, sp.anomaly], (len(s), 3)).copy()
        if s.size and s.min() < 0:
            raise ValueError("distance travelled must be >= 0")
        u = s / self.step
        k = np.floor(u).astype(np.int64)
        self._extend(int(k.max(initial=0)) + 2)
        w = (u - k)[:, None]
        return (1.0 - w) * self._nodes[k] + w * self._nodes[k + 1]

    def vector(self, lat, lon, distance, h=0.0):
        """delta_g^n = (-gamma eta, -gamma xi, -anomaly) (n, 3) m/s^2 ENU (module docstring),
        gamma the normal gravity at lat (rad) and height h (m)."""
        c = self.components(lat, lon, distance)
        g = gravity(np.broadcast_to(np.asarray(lat, float), (len(c),)), h)
        return np.stack([-g * c[:, 1], -g * c[:, 0], -c[:, 2]], -1)

    def _extend(self, n):
        """The grid's first n nodes, generated from s = 0 in order."""
        have = len(self._nodes)
        if n > have:
            self._nodes = np.concatenate([self._nodes, self._gm.next(have, n - have)])


def at_site(scenario, seed):
    """The disturbance delta_g^n (3,) m/s^2 ENU of a still base: scenario.gravity realized from
    the run's ``seed`` at the site (latitude, longitude, height), distance 0."""
    field = GravityField(scenario.gravity, seed)
    return field.vector(scenario.latitude, scenario.longitude, 0.0, scenario.height)[0]
