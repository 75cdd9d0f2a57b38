"""Random streams addressed by sample index, and the coloured processes built on them.

Every error term draws from its own stream, keyed by (seed, term name): switching one term off
leaves every other realization unchanged. A stream's draws are a function of the sample index
only, not of the chunking or of the order of calls: samples are generated in fixed blocks of
``BLOCK`` from a generator seeded with (seed, term, block number).
"""

import zlib

import numba
import numpy as np

BLOCK = 1 << 16


class RandomStream:
    """Standard-normal draws w[i, :dim] for any sample range of one error term."""

    def __init__(self, seed, term, dim=3):
        self.seed = int(seed)
        self.key = zlib.crc32(term.encode())
        self.dim = dim
        self._cache = (None, None)

    def _block(self, b):
        if self._cache[0] != b:
            ss = np.random.SeedSequence(self.seed, spawn_key=(self.key, b))
            self._cache = (b, np.random.Generator(np.random.Philox(ss)).standard_normal((BLOCK, self.dim)))
        return self._cache[1]

    def first(self):
        """The draws of sample 0 alone, (dim,): ``normal(0, 1)[0]``, without generating its block
        (a draw made once, a unit's, costs one row, not BLOCK)."""
        if self._cache[0] == 0:
            return self._cache[1][0].copy()
        ss = np.random.SeedSequence(self.seed, spawn_key=(self.key, 0))
        return np.random.Generator(np.random.Philox(ss)).standard_normal(self.dim)

    def normal(self, i0, n):
        """Draws for samples i0 .. i0 + n - 1, shape (n, dim)."""
        out = np.empty((n, self.dim))
        i = i0
        while i < i0 + n:
            b, off = divmod(i, BLOCK)
            m = min(BLOCK - off, i0 + n - i)
            out[i - i0:i - i0 + m] = self._block(b)[off:off + m]
            i += m
        return out


def axis_term(term, axes, j):
    """The stream name of error term ``term`` on turntable axis j of ``axes`` (names, outer to
    inner): the term itself on the outer axis, so that it draws what the single-axis turntable
    draws, and "<term>.<axis>" on each other axis, an independent stream."""
    return term if j == 0 else f"{term}.{axes[j]}"


class GaussMarkov:
    """First-order Gauss-Markov process x_{k+1} = a x_k + sigma sqrt(1 - a^2) w_k, a = exp(-T/tau),
    started stationary (x_0 ~ N(0, sigma^2)); streamed with its filter state carried over."""

    def __init__(self, stream, sigma, tau, period):
        self.stream = stream
        self.sigma = np.broadcast_to(np.asarray(sigma, float), (stream.dim,)).copy()
        self.a = np.exp(-period / tau)
        self.x = None

    def next(self, i0, n):
        """Values at samples i0 .. i0 + n - 1 (call with consecutive ranges), shape (n, dim)."""
        if not self.sigma.any():                           # switched off: nothing to draw
            return np.zeros((n, self.stream.dim))
        w = self.stream.normal(i0 + 1, n)                  # draw 0 is the stationary start
        if self.x is None:
            self.x = self.sigma * self.stream.normal(0, 1)[0]
        drive = self.sigma * np.sqrt(1.0 - self.a**2) * w
        y, self.x = first_order(drive, self.a, self.x)
        return y


class RandomWalk:
    """x_{k+1} = x_k + q sqrt(T) w_k from x_0 = 0, q the random-walk coefficient (per sqrt(s))."""

    def __init__(self, stream, q, period):
        self.stream = stream
        self.step = np.broadcast_to(np.asarray(q, float), (stream.dim,)) * np.sqrt(period)
        self.x = np.zeros(stream.dim)

    def next(self, i0, n):
        if not self.step.any():                            # switched off: nothing to draw
            return np.zeros((n, self.stream.dim))
        inc = self.step * self.stream.normal(i0, n)
        y = self.x + np.concatenate([np.zeros((1, inc.shape[1])), np.cumsum(inc[:-1], axis=0)])
        self.x = y[-1] + inc[-1]
        return y


@numba.njit(cache=True, nogil=True)
def first_order(x, a, y0):
    """The recursion y_0 = y0, y_k = a y_{k-1} + x_{k-1} over the rows of x (n, dim): returns y
    (n, dim) and the state after the last row, a y_{n-1} + x_{n-1} (the next call's y0)."""
    y = np.empty_like(x)
    state = y0.copy()
    for k in range(x.shape[0]):
        for j in range(x.shape[1]):
            y[k, j] = state[j]
            state[j] = a * state[j] + x[k, j]
    return y, state
