"""Errors that enter the physics, so that the truth carries them; on every turntable axis, each
axis drawing its own realization from the one [errors.turntable] table (a dual-axis table's two
drives are alike: one data sheet, independent noise).

- Turntable rate instability: a Gauss-Markov rate noise (1-sigma ``rate_instability_dps``,
  correlation time ``rate_instability_tau_s``), present while the axis rotates (scaled by
  |commanded rate| / the axis's schedule rate, so a dwell or a parked axis holds still), added to
  the drive's command. Its angle is the noise integrated through the outer position loop's leak
  (time constant ``hold_tau_s``): d(angle)/dt = noise - angle / hold, so a turntable run on its
  encoder does not wander without bound. The servo follows, and the truth angle carries it.
  The outer axis draws from the stream of the single-axis turntable, each other axis from its
  own (rotsins_mj.noise.axis_term).
- Axis wobble: the body each axis carries sits tilted on its rotor by ``wobble_arcsec`` about an
  axis perpendicular to the rotor's at ``wobble_phase_deg`` (from the next axis in x, y, z order:
  for z from x towards y, for x from y towards z), so the tilt turns with the rotor; the IMU really
  tilts.
"""

import numpy as np

from .. import units
from ..noise import GaussMarkov, RandomStream, axis_term, first_order
from ..rotations import AXIS_INDEX, quat_mul, rotvec_to_quat


MEMORY = 40.0       # time constants after which the drive's state has forgotten its start: e^-40 = 4e-18


def turntable_drive(scenario, errors, seed):
    """The TurntableDrive of a resolved [errors] table's turntable errors, for the scenario's rates
    and turntable axes."""
    tt = scenario.turntable
    return TurntableDrive(errors["turntable"], seed, scenario.physics_rate,
                          [tt.axis(j).rate for j in range(len(tt.axes))], tt.axes)


class TurntableDrive:
    """Streaming rate-instability command perturbation of k turntable axes, a function of the
    physics step index; ``schedule_rate`` (k,) each axis's fastest step (rad/s), ``axes`` their names."""

    def __init__(self, turntable, seed, physics_rate, schedule_rate, axes=("z",)):
        dt = 1.0 / physics_rate
        self.dt = dt
        self.hold = turntable["hold_tau_s"]
        self.memory_steps = int(np.ceil(MEMORY * max(self.hold, turntable["rate_instability_tau_s"]) / dt))
        self.schedule_rate = np.asarray(schedule_rate, float)
        sigma = turntable["rate_instability_dps"] * units.DEG
        self.on = [sigma > 0 and r > 0 for r in self.schedule_rate]          # per axis
        self.active = any(self.on)
        self.gm = [GaussMarkov(RandomStream(seed, axis_term("turntable.rate_instability", axes, j), dim=1), sigma,
                               turntable["rate_instability_tau_s"], dt) for j in range(len(axes))]
        self.angle = np.zeros((1, len(axes)))
        self.step = 0           # the physics step the state is at: where the next perturb continues

    def rest(self, step):
        """Set the state (noise and angle) to zero at ``step``: a fast-forward that starts
        memory_steps before its target from rest reaches the state of a run from step 0 to
        e^-MEMORY of its size."""
        for gm in self.gm:
            gm.x = np.zeros(1)
        self.angle = np.zeros_like(self.angle)
        self.step = step

    def state(self):
        """(step, noise per axis, angle), copies: for another drive of the same run to resume from."""
        return self.step, [None if gm.x is None else gm.x.copy() for gm in self.gm], self.angle.copy()

    def resume(self, state):
        """Continue from a state another drive of the same run (seed, configuration) was in."""
        self.step, xs, angle = state
        for gm, x in zip(self.gm, xs):
            gm.x = None if x is None else x.copy()
        self.angle = angle.copy()

    def perturb(self, k0, rate_ref):
        """(d_angle, d_rate) (n, k) in rad, rad/s to add to the commands of steps k0 .. k0 + n - 1,
        for the commanded rates ``rate_ref`` (n, k)."""
        n, k = rate_ref.shape
        self.step = k0 + n
        d_angle, d_rate = np.zeros((n, k)), np.zeros((n, k))
        for j in range(k):
            if self.on[j]:
                noise = self.gm[j].next(k0, n)[:, 0] * np.minimum(np.abs(rate_ref[:, j]) / self.schedule_rate[j], 1.0)
                angle, self.angle[:, j] = first_order(self.dt * noise[:, None], 1.0 - self.dt / self.hold,
                                                      self.angle[:, j])
                d_angle[:, j], d_rate[:, j] = angle[:, 0], noise - angle[:, 0] / self.hold
        return d_angle, d_rate


def apply_wobble(rig, turntable):
    """Tilt the body each turntable axis carries on its rotor by the configured wobble (modifies
    the model in place): the body after the axis's rotor on the chain to the IMU, the IMU's own for
    the innermost axis."""
    tilt = turntable["wobble_arcsec"] * units.ARCSEC
    if tilt == 0.0:
        return
    phase = turntable["wobble_phase_deg"] * units.DEG
    m = rig.model
    carried = [m.jnt_bodyid[j] for j in rig.jnt_turntable[1:]] + [m.site_bodyid[rig.site_imu]]
    for name, body in zip(rig.turntable_axes, carried):
        i, about = AXIS_INDEX[name], np.zeros(3)
        about[(i + 1) % 3], about[(i + 2) % 3] = np.cos(phase), np.sin(phase)     # perpendicular, right-handed
        tilted = quat_mul(m.body_quat[body], rotvec_to_quat(tilt * about))
        m.body_quat[body] = tilted / np.linalg.norm(tilted)
