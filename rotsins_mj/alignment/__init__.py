"""Self-alignment: the IMU's attitude, and its drifts and biases, found from its own increments
while the base is still on average (a swing table, a ship at its berth) and the turntable turns.

Two stages, run one after the other on one stream of increments:

- coarse (CoarseAlignment): the inertial-frame method, gravity's apparent motion in inertial
  space over a window of minutes, solved by least squares; works while the base swings;
- fine (FineAlignment): a closed-loop 11-state Kalman filter (attitude, horizontal velocity,
  gyro drift, accelerometer bias) on its own strapdown from the coarse attitude, updated with the
  zero velocity of the IMU site or of a still pivot through a lever arm.

Modules: coarse (CoarseAlignment), fine (FineAlignment, FineResult, FineTrack, STATES),
_numba_fine (the filter's chunk compiled), initialiser (Aligned: the alignment as a scheme's
start), checks (the settings' one-line refusals).
"""

from .coarse import CoarseAlignment
from .fine import STATES, FineAlignment, FineResult, FineTrack

__all__ = ["CoarseAlignment", "FineAlignment", "FineResult", "FineTrack", "STATES"]
