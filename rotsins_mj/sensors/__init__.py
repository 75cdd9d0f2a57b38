"""The sensors: the measurement error models (gyro and accelerometer triads, encoder) that turn
IdealChunks into MeasuredChunks, every realized term recorded; their random streams are
rotsins_mj.noise, which the physics' disturbances draw from too."""
