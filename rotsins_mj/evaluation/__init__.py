"""Evaluation: navigation errors against the truth, the consumers that fold them in over a
stream (tracks, peaks, the motion window), and the linear error model that predicts them
(``linear``)."""
