"""The navigation stage: the registered schemes run side by side over the measured stream.

Every scheme is started from the same initialiser (default: the truth at epoch 0 with the
scenario's initial attitude error, :class:`rotsins_mj.nav.initial.FromTruth`) and is given the
same vertical channel: ``vertical="held"`` holds the height at its initial value and the
vertical velocity at zero (marine practice: the free-inertial vertical channel diverges);
``"truth"`` sets both from the truth every epoch (the role a height aid plays; the closure of the
ideal chain uses it).
"""

import numpy as np

from ..chunks import Increments

from .initial import FromTruth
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
        self.initialiser = initialiser or FromTruth(scenario.initial_error)
        self.vertical = vertical
        self.height = None

    def stopped_at(self):
        """{name: the epoch from which the scheme could not navigate, or None}."""
        return {name: nav.failed_at for name, nav in self.navs.items()}

    def step(self, chunk):
        tr, outs, first, imu = chunk.ideal.truth, {}, None, chunk.imu
        j = 0
        if self.height is None:                  # start at the initialiser's epoch, in this chunk
            i0, q_ns, vel, lla = self.initialiser.imu_state(tr)
            j = i0 + 1 - tr.i0
            k = i0 - imu.i0
            imu = Increments(i0, imu.dtheta[k:], imu.dvel[k:])
            self.height = lla[2]
            first = {name: nav.start(i0, q_ns, vel, lla, chunk.encoder[j - 1]) for name, nav in self.navs.items()}
        if self.vertical == "truth":
            height, vel_up = tr.lla[j:, 2], tr.vel_enu[j:, 2]
        else:
            height, vel_up = np.full(len(imu), self.height), np.zeros(len(imu))
        for name, nav in self.navs.items():
            out = nav.step(imu, chunk.encoder[j:], height, vel_up)
            outs[name] = first[name].join(out) if first else out
        return outs
