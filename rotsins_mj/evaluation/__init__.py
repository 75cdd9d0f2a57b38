"""Evaluation: navigation errors against the truth, and the consumers that fold them in over a
stream (tracks, peaks, the motion window)."""
