"""The system-level calibration on the turntable: the schedules (schedules/<model>.toml;
schedule: the calibration's scenario), the 40-state Kalman filter on the navigation errors of
the IMU site with the still point's zero velocity (filter: SystemCalibration, STATES, the frame's
convention; _numba_filter: its chunk compiled), and the calibrator that runs the coarse alignment
and then the filter over the measured stream (calibrator: Calibrator, prior).
"""
