"""Jobs: the main run, sweeps, Monte Carlo batches, comparison of finished runs, and the report."""
