"""rotsins-mj: a rotation-modulated strapdown INS simulated with MuJoCo and navigated.

Data flows one way: scenario -> physics -> truth -> ideal IMU -> errors -> navigation ->
evaluation -> report, dataset, viewer. Each stage is a streaming step over chunks.

Conventions (see README, "Frames and units"): n-frame East-North-Up; body (b, vehicle) and sensor
(s, IMU) frames x right, y forward, z up; the turntable turns about z. SI units inside, quaternions
w-first, time = integer sample index x period.
"""

__version__ = "0.1.0"
