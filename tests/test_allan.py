"""The tests' Allan deviation (tests/allan.py) against closed forms."""

import numpy as np

from allan import oadev


def test_allan_deviation_of_a_rate_ramp_is_exact():
    """A rate growing linearly, y_k = D k tau_0: the phase is D tau_0^2 k (k - 1) / 2 (the mean
    removed adds a line the second difference cancels), its second difference D (m tau_0)^2, so
    sigma(tau) = D tau / sqrt(2) at every tau, to rounding; the octave taus run while at least two
    differences remain, n = N + 1 - 2m each."""
    rate, D, N = 10.0, 3e-3, 1000
    y = D * np.arange(N) / rate
    tau, dev, err, n = oadev(y, rate)
    np.testing.assert_array_equal(tau, 2.0 ** np.arange(9) / rate)
    np.testing.assert_array_equal(n, N + 1 - 2 * 2 ** np.arange(9))
    np.testing.assert_allclose(dev, D * tau / np.sqrt(2.0), rtol=1e-9)
    np.testing.assert_allclose(err, dev / np.sqrt(n), rtol=1e-15)


def test_allan_deviation_of_white_rate_noise_falls_as_one_over_root_tau():
    """White rate noise of standard deviation s at tau_0: sigma(m tau_0) = s / sqrt(m) in
    expectation. The overlapping estimator's relative spread at white FM is about
    sqrt(m / (3 N)) (SP 1065's equivalent degrees of freedom, 1.5 N / m): 0.5 % at m = 64 of
    10^6 samples, so 3 % is six of them."""
    rate, s, N = 200.0, 2.5, 1_000_000
    y = s * np.random.default_rng(5).standard_normal(N)
    tau, dev, _, _ = oadev(y, rate)
    m = np.round(tau * rate)
    keep = m <= 64
    np.testing.assert_allclose(dev[keep], s / np.sqrt(m[keep]), rtol=0.03)
