"""Jobs: the main run, sweeps, Monte Carlo batches, comparison of finished runs, the report, and
the signals that stop a command and every process it started (interrupt)."""
