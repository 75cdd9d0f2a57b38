"""The navigation stage: the registered schemes run side by side over the measured stream.

Every scheme is started from the same initialiser (default: with an ``[alignment]`` table the
self-alignment, :class:`rotsins_mj.alignment.initialiser.Aligned`, whose estimated drifts and
biases are then compensated in every scheme's increments; without one the truth at epoch 0 with
the scenario's initial attitude error, :class:`rotsins_mj.nav.initial.FromTruth`); before it has
given a state (the alignment's time) the schemes' outputs are NaN. Every scheme is given the
same vertical channel: ``vertical="held"`` holds the height at its initial value and the
vertical velocity at zero (marine practice: the free-inertial vertical channel diverges);
``"truth"`` sets both from the truth every epoch (the role a height aid plays; the closure of the
ideal chain uses it).
"""

import numpy as np

from ..chunks import Increments

from ..alignment.initialiser import Aligned
from .initial import FromTruth
from .scheme import SchemeOutput
from .schemes import SCHEMES, check_names

VERTICAL = ("held", "truth")


class Navigation:
    """Schemes as one streaming step over MeasuredChunks in order.

    ``step`` returns {name: SchemeOutput}; the first chunk's outputs start at its truth's first
    epoch (the initial state), later ones at the epoch after their first interval.
    """

    def __init__(self, scenario, schemes=None, initialiser=None, vertical="held"):
        names = scenario.schemes if schemes is None else check_names(schemes)
        if vertical not in VERTICAL:
            raise ValueError(f"vertical = {vertical!r}: allowed {VERTICAL}")
        self.navs = {name: SCHEMES[name](scenario) for name in names}
        if initialiser is None:
            initialiser = FromTruth(scenario.initial_error) if scenario.alignment is None else Aligned(scenario)
        self.initialiser = initialiser
        self.period = 1.0 / scenario.imu_rate
        self.vertical = vertical
        self.height = None

    def stopped_at(self):
        """{name: the epoch from which the scheme could not navigate, or None}."""
        return {name: nav.failed_at for name, nav in self.navs.items()}

    def step(self, chunk):
        tr, imu = chunk.ideal.truth, chunk.imu
        pre = {}
        if self.height is None:                  # start at the initialiser's epoch, once it has one
            state = self.initialiser.imu_state(chunk)
            if state is None:
                return {name: SchemeOutput.unavailable(tr.i0, len(tr), nav.outputs) for name, nav in self.navs.items()}
            i0, q_ns, vel, lla = state
            j = i0 + 1 - tr.i0
            imu = Increments(i0, imu.dtheta[i0 - imu.i0:], imu.dvel[i0 - imu.i0:])
            self.height = lla[2]
            pre = {name: SchemeOutput.unavailable(tr.i0, j - 1, nav.outputs).join(
                       nav.start(i0, q_ns, vel, lla, chunk.encoder[j - 1])) for name, nav in self.navs.items()}
        else:
            j = 0
        imu = self._compensated(imu)
        if self.vertical == "truth":
            height, vel_up = tr.lla[j:, 2], tr.vel_enu[j:, 2]
        else:
            height, vel_up = np.full(len(imu), self.height), np.zeros(len(imu))
        outs = {}
        for name, nav in self.navs.items():
            out = nav.step(imu, chunk.encoder[j:], height, vel_up) if len(imu) else None
            outs[name] = (pre[name].join(out) if out is not None else pre[name]) if pre else out
        return outs

    def _compensated(self, imu):
        """The increments less the drifts and biases the initialiser estimated (if it did)."""
        g, a = self.initialiser.gyro_bias, self.initialiser.accel_bias
        if not (np.any(g) or np.any(a)):
            return imu
        return Increments(imu.i0, imu.dtheta - g * self.period, imu.dvel - a * self.period)
