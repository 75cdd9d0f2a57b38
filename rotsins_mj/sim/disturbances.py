"""Errors that enter the physics, so that the truth carries them.

- Turntable rate instability: a Gauss-Markov rate noise (1-sigma ``rate_instability_dps``,
  correlation time ``rate_instability_tau_s``), present while the turntable rotates (scaled by
  |commanded rate| / scheme rate, so a dwell or a parked turntable holds still), added to the
  drive's command. Its angle is the noise integrated through the outer position loop's leak
  (time constant ``hold_tau_s``): d(angle)/dt = noise - angle / hold, so a turntable run on its
  encoder does not wander without bound. The servo follows, and the truth angle carries it.
- Axis wobble: the IMU sits tilted on the rotor by ``wobble_arcsec`` about a horizontal rotor axis
  at ``wobble_phase_deg``, so the tilt turns with the rotor; the IMU really tilts.
"""

import numpy as np

from .. import units
from ..sensors.noise import GaussMarkov, Stream, first_order
from ..rotations import quat_mul, rotvec_to_quat


MEMORY = 40.0       # time constants after which the drive's state has forgotten its start: e^-40 = 4e-18


def turntable_drive(scenario, errors, seed):
    """The TurntableDrive of a resolved [errors] table's turntable errors, for the scenario's rates."""
    return TurntableDrive(errors["turntable"], seed, scenario.physics_rate, scenario.turntable_rate)


class TurntableDrive:
    """Streaming rate-instability command perturbation, a function of the physics step index."""

    def __init__(self, turntable, seed, physics_rate, scheme_rate):
        dt = 1.0 / physics_rate
        self.dt = dt
        self.hold = turntable["hold_tau_s"]
        self.memory_steps = int(np.ceil(MEMORY * max(self.hold, turntable["rate_instability_tau_s"]) / dt))
        self.scheme_rate = scheme_rate
        sigma = turntable["rate_instability_dps"] * units.DEG
        self.active = sigma > 0 and scheme_rate > 0
        self.gm = GaussMarkov(Stream(seed, "turntable.rate_instability", dim=1), sigma,
                              turntable["rate_instability_tau_s"], dt)
        self.angle = np.zeros(1)
        self.step = 0           # the physics step the state is at: where the next perturb continues

    def rest(self, step):
        """Set the state (noise and angle) to zero at ``step``: a fast-forward that starts
        memory_steps before its target from rest reaches the state of a run from step 0 to
        e^-MEMORY of its size."""
        self.gm.x = np.zeros(1)
        self.angle = np.zeros(1)
        self.step = step

    def state(self):
        """(step, noise, angle), copies: for another drive of the same run to resume from."""
        return self.step, None if self.gm.x is None else self.gm.x.copy(), self.angle.copy()

    def resume(self, state):
        """Continue from a state another drive of the same run (seed, configuration) was in."""
        self.step, x, angle = state
        self.gm.x, self.angle = None if x is None else x.copy(), angle.copy()

    def perturb(self, k0, rate_ref):
        """(d_angle, d_rate) in rad, rad/s to add to the commands of steps k0 .. k0 + n - 1."""
        n = len(rate_ref)
        self.step = k0 + n
        if not self.active:
            return np.zeros(n), np.zeros(n)
        noise = self.gm.next(k0, n)[:, 0] * np.minimum(np.abs(rate_ref) / self.scheme_rate, 1.0)
        angle, self.angle = first_order(self.dt * noise[:, None], 1.0 - self.dt / self.hold, self.angle)
        angle = angle[:, 0]
        return angle, noise - angle / self.hold


def apply_wobble(rig, turntable):
    """Tilt the IMU body on the rotor by the configured wobble (modifies the model in place)."""
    tilt = turntable["wobble_arcsec"] * units.ARCSEC
    if tilt == 0.0:
        return
    phase = turntable["wobble_phase_deg"] * units.DEG
    body = rig.model.site_bodyid[rig.site_imu]
    q = quat_mul(rig.model.body_quat[body], rotvec_to_quat(tilt * np.array([np.cos(phase), np.sin(phase), 0.0])))
    rig.model.body_quat[body] = q / np.linalg.norm(q)
