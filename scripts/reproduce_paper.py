"""Reproduce the paper's results (Zhang et al. 2012) and set our numbers beside what it states
(rotsins_mj.studies.paper, whose docstring says what it runs and writes).

    python scripts/reproduce_paper.py [--hours 24] [--out runs/paper] [--jobs 2] [--seed 0]
    python scripts/reproduce_paper.py --calibrated-only [--hours 24] [--out runs/paper]

The report ends with the paper's test as run after a turntable calibration of an IMU as built,
beside the paper's 0.6 nmi a day (--calibrated-only runs that part alone).
"""

from rotsins_mj.studies.paper import main

if __name__ == "__main__":
    main()
