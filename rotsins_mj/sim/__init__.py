"""The simulation: the MJCF model, MuJoCo stepping, the chain kinematics and spline, the ideal IMU
on the rotating Earth, the disturbances that enter the physics, and the producers of IdealChunks
(sequential, and parallel in time)."""
