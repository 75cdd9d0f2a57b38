"""The overlapping Allan deviation of a rate record, for the error models' tests.

The estimator of IEEE Std 952 and NIST SP 1065 eq. (11), at octave averaging factors, with the
1-sigma of each point as allantools (the field's library) gives it: the record's rates y (N,) at
``rate`` Hz, less their mean, are integrated to phase x (N + 1,), x_0 = 0, and for m = 1, 2, 4, ...
while at least two differences remain

    sigma^2(m tau_0) = sum_i (x_{i+2m} - 2 x_{i+m} + x_i)^2 / (2 n (m tau_0)^2),  n = N + 1 - 2m,

with the error sigma / sqrt(n). It is written here because allantools requires numpydoc at install
time, and with it Sphinx, for a function of a dozen lines. On random records of 10^3 to 3.6 10^5
samples it gives allantools 2024.6's oadev(data_type="freq", taus="octave") to 1e-14 relative, with
the same taus and n; test_allan.py checks it against closed forms.
"""

import numpy as np


def oadev(y, rate):
    """Overlapping Allan deviation of rates ``y`` (N,) sampled at ``rate`` Hz: (tau (K,) in s,
    deviation (K,) in y's unit, its 1-sigma (K,), the number of differences n (K,))."""
    y = np.asarray(y, float)
    x = np.concatenate([[0.0], np.cumsum(y - y.mean()) / rate])
    taus, devs, errs, ns = [], [], [], []
    m = 1
    while len(x) - 2 * m > 1:
        d = x[2 * m:] - 2.0 * x[m:-m] + x[:-2 * m]
        n = len(d)
        dev = np.sqrt(np.sum(d * d) / (2.0 * n)) / m * rate
        taus.append(m / rate)
        devs.append(dev)
        errs.append(dev / np.sqrt(n))
        ns.append(n)
        m *= 2
    return np.array(taus), np.array(devs), np.array(errs), np.array(ns)
