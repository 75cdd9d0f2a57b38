"""The dual-axis model (models/dual_axis.xml) under a schedule that turns both of its axes: the
scenario its closure, scheme and linear-model checks share.

The schedule indexes like the paper's four positions, one axis at a time: z +180, x +180, z -180,
x -180 deg at 9 deg/s and 10 deg/s^2, a dwell before each step, so the IMU visits four attitudes
(its z up and down, each at two headings) and every cycle returns to the start.
"""

STEP_DEG = (("z", 180.0), ("x", 180.0), ("z", -180.0), ("x", -180.0))


def dual_axis(scenario, dwell_s=300.0, rate_dps=9.0, accel_dps2=10.0):
    """``scenario`` on the dual-axis model, its turntable on the schedule of the module docstring
    (``dwell_s`` before each step)."""
    steps = [{"axis": axis, "angle_deg": angle, "rate_dps": rate_dps, "accel_dps2": accel_dps2, "dwell_before_s": dwell_s}
             for axis, angle in STEP_DEG]
    return scenario.updated({"physics": {"model": "dual_axis"},
                             "turntable": {"schedule": "steps", "angle_deg": 0.0, "steps": steps}})
