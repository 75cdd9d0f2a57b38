"""The sensors: seeded random streams and the measurement error models (gyro and accelerometer
triads, encoder) that turn IdealChunks into MeasuredChunks, every realized term recorded."""
