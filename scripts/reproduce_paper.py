"""Reproduce the paper's results (Zhang et al. 2012) and set our numbers beside what it states
(rotsins_mj.studies.paper, whose docstring says what it runs and writes).

    python scripts/reproduce_paper.py [--hours 24] [--out runs/paper] [--jobs 2] [--seed 0]
"""

from rotsins_mj.studies.paper import main

if __name__ == "__main__":
    main()
