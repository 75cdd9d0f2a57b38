"""The conventional scheme with the encoder's angle for both jobs: the increments resolved with the
measured angle alpha_m, and the rotation of that same measured angle removed.

Resolving with a wrong angle and removing that same angle's rotation is exact navigation of the
frame s Rz(-alpha_m): an encoder error that depends on time only (offset, harmonics, latency)
offsets the vehicle attitude and nothing else, and velocity and position equal the improved
scheme's to rounding (the IMU frame and s Rz(-alpha_m) differ by a rotation about the local
vertical of the IMU, which the strapdown carries exactly). What it still lacks against the
improved scheme: it stops when the encoder fails, and it needs the angle at the IMU rate (an
angle sampled too slowly for the rotation resolves the increments wrongly).
"""

from ..scheme import register
from .conventional import Conventional


@register
class ConventionalEncoder(Conventional):
    name = "conventional-encoder"
    description = ("the conventional scheme with the encoder's angle both resolving the increments and "
                   "giving the rotation removed (navigates the frame s Rz(-alpha_m))")
    colour = "#2ca02c"
    order = 2
    removed_rotation = "encoder"
