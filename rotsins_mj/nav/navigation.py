"""The navigation stage: the registered schemes run side by side over the measured stream.

Every scheme has its own initialiser, made by the ``initialiser`` it is given (the pipeline's
default_initialiser: with an ``[alignment]`` table the self-alignment,
:class:`rotsins_mj.alignment.initialiser.Aligned`, on the scheme's own resolved increments;
without one, and here by default, the truth at epoch 0 with the scenario's initial attitude
error, :class:`rotsins_mj.nav.initial.FromTruth`, in the frame the scheme integrates). The drifts
and biases an initialiser estimated (the IMU's axes) are compensated in the scheme's increments,
turned into its frame by the measured angle at each interval's end (the angle turns by at most
rate x T within an interval: a few 1e-4 of the compensated bias). Before the initialiser has
given a state (the alignment's time) the scheme's outputs are NaN. Every scheme is given the same
vertical channel: ``vertical="held"`` holds the height at its initial value and the vertical
velocity at zero (marine practice: the free-inertial vertical channel diverges); ``"truth"`` sets both from the truth every epoch (the role a height aid plays;
the closure of the ideal chain uses it).

The scenario's ``[nav] modes`` (nav.modes) switch each scheme between free inertial, damping and
the aided filter mid-run: with such a mode in the schedule every scheme carries its own
nav.modes.Feedback (a damping network, nav.damping; the aided filter, nav.aided), fed per chunk
with its intervals' modes, reference velocities and measurements; a chunk all free runs the
plain strapdown.
"""

import numpy as np

from ..chunks import Increments
from ..rotations import quat_to_dcm
from .initial import FromTruth
from .modes import Feedback, References, active
from .scheme import SchemeOutput
from .schemes import SCHEMES, check_names

VERTICAL = ("held", "truth")


class Navigation:
    """Schemes as one streaming step over MeasuredChunks in order.

    ``step`` returns {name: SchemeOutput}; the first chunk's outputs start at its truth's first
    epoch (the initial state), later ones at the epoch after their first interval.
    ``initialiser(scenario)`` makes each scheme's initialiser (default: FromTruth with the
    scenario's initial errors, for a scenario without an [alignment] table; one with it needs the
    alignment's, pipeline.default_initialiser); ``initialisers`` holds them by scheme name.
    """

    def __init__(self, scenario, schemes=None, initialiser=None, vertical="held"):
        names = scenario.schemes if schemes is None else check_names(schemes)
        if vertical not in VERTICAL:
            raise ValueError(f"vertical = {vertical!r}: allowed {VERTICAL}")
        if initialiser is None:
            if scenario.alignment is not None:
                raise ValueError("a scenario with an [alignment] table needs its initialiser "
                                 "(rotsins_mj.pipeline.default_navigation)")
            initialiser = lambda sc: FromTruth(sc.initial_error)
        self.navs = {name: SCHEMES[name](scenario) for name in names}
        self.initialisers = {name: initialiser(scenario) for name in names}
        self.period = 1.0 / scenario.imu_rate
        self.vertical = vertical
        self.height = {}                          # per scheme, once started: the height it holds
        self.feedback = {name: Feedback(scenario, self.period) for name in names} if active(scenario.modes) else {}
        self.references = {name: References(scenario) for name in self.feedback}

    def stopped_at(self):
        """{name: the epoch from which the scheme could not navigate, or None}."""
        return {name: nav.failed_at for name, nav in self.navs.items()}

    def step(self, chunk):
        tr, imu, enc = chunk.ideal.truth, chunk.imu, chunk.encoder
        ends = enc[imu.i0 + 1 - tr.i0:]                # the angles at the intervals' ends
        outs, frames = {}, {}
        for name, nav in self.navs.items():
            if tr.i0 == imu.i0:                        # the first chunk: the stream begins
                nav.reset(tr.i0, enc[0])
            outs[name] = self._advance(name, nav, chunk, nav.resolve(imu, ends), frames)
        return outs

    def _advance(self, name, nav, chunk, inc, frames):
        """The scheme's outputs at the chunk's truth epochs from its resolved increments ``inc``:
        started by its initialiser once that has a state, then navigating. ``frames`` holds the
        chunk's q_sx by frame_of_imu, for schemes that share one."""
        tr, enc = chunk.ideal.truth, chunk.encoder
        pre = None
        if name not in self.height:
            init = self.initialisers[name]
            key = (type(nav).frame_of_imu, tuple(nav.axes))
            if key not in frames:
                frames[key] = nav.frame_of_imu(enc, nav.axes)
            state = init.state(chunk, inc, frames[key])
            if state is None:
                return SchemeOutput.unavailable(tr.i0, len(tr), nav.outputs)
            i0, q_nx, vel, lla = state
            if name in self.feedback and init.sigma is not None:
                self.feedback[name].hand_over(i0, init.sigma)
            j = i0 - tr.i0                             # the start epoch's row of the truth
            self.height[name] = lla[2]
            pre = SchemeOutput.unavailable(tr.i0, j, nav.outputs).join(nav.start(i0, q_nx, vel, lla, enc[j]))
            inc = inc.since(min(i0, inc.i0 + len(inc)))
        else:
            j = inc.i0 - tr.i0                         # the first interval's start (-1 past the first chunk)
        n = len(tr) - 1 - j                            # the intervals of the chunk from there
        if not n:
            return pre
        if self.vertical == "truth":
            height, vel_up = tr.lla[j + 1:, 2], tr.vel_enu[j + 1:, 2]
        else:
            height, vel_up = np.full(n, self.height[name]), np.zeros(n)
        out = nav.step(self._compensated(name, inc, enc[j + 1:]), enc[j + 1:], height, vel_up,
                       self._feedback(name, nav, chunk, tr.i0 + j, n))
        return out if pre is None else pre.join(out)

    def _feedback(self, name, nav, chunk, first, n):
        """The scheme's navigation modes (nav.modes.Feedback) with their plan for the n intervals
        from epoch ``first`` (nav.modes.References.plan), or None for free inertial throughout."""
        if name not in self.feedback:
            return None
        enc = chunk.encoder[first + 1 - chunk.ideal.truth.i0:][:n]
        q_sx = nav.frame_of_imu(enc, nav.axes)
        return self.feedback[name].plan(self.references[name].plan(chunk, first, n, q_sx, nav.axes))

    def _compensated(self, name, inc, encoder):
        """The increments less the drifts and biases the scheme's initialiser estimated (if it
        did), turned into the scheme's frame at the angles ``encoder`` (n, k) of the intervals' ends."""
        init, nav = self.initialisers[name], self.navs[name]
        g, a = init.gyro_bias, init.accel_bias
        if not (np.any(g) or np.any(a)):
            return inc
        q_sx = nav.frame_of_imu(encoder[:len(inc)], nav.axes)
        if q_sx is not None:                           # C_xs b, C_xs = C_sx^T
            C_sx = quat_to_dcm(q_sx)
            g, a = np.einsum("nji,j->ni", C_sx, g), np.einsum("nji,j->ni", C_sx, a)
        return Increments(inc.i0, inc.dtheta - g * self.period, inc.dvel - a * self.period)
