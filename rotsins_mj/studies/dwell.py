"""How an indexing schedule's dwell sets its cycle against the Schuler period, by the linear model
(no physics): the scenario's steps with every dwell set to each value, the paper's constant biases
alone (0.004 deg/h, 10 micro-g on every axis; linear_check.PAPER_BIASES), no initial error, the
improved scheme. The entry point is scripts/dwell_sweep.py.
"""

import numpy as np
from tqdm import tqdm

from .. import units
from ..evaluation.linear import predict
from .linear_check import PAPER_BIASES


def sweep(sc, dwells):
    """[(dwell, cycle, max horizontal position, max |v_E|, max |v_N|)], SI, for ``sc`` (a scenario
    whose turntable runs "steps") with every step's dwell after set to each of ``dwells``."""
    sc = sc.updated(PAPER_BIASES)
    gyro = np.asarray(sc.errors["gyro"]["bias_dph"], float) * units.DEG_PER_H
    accel = np.asarray(sc.errors["accel"]["bias_ug"], float) * units.MICRO_G
    rows = []
    for dwell in tqdm(dwells, unit="dwell"):
        case = sc.with_steps(dwell_before_s=0.0, dwell_after_s=dwell)
        res, _ = predict(case, "improved", gyro, accel)
        rows.append((dwell, case.turntable.cycle, np.hypot(*res.dpos.T).max(), *np.abs(res.dv).max(0)))
    return rows
