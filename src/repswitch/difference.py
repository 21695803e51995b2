"""Sparse difference equations on ring buffers: the per-sample realisation of every block.

A block ``y = N(z^-1)/D(z^-1) u`` with a monic, possibly very sparse denominator is
run as ``y[k] = sum_i n_i u[k - l_i] - sum_j d_j y[k - m_j]`` with ring buffers of
length ``max lag + 1``: a period delay ``z^-N`` costs one buffer slot per sample,
never an ``N``-th order polynomial.  Values may be floats (one run) or numpy arrays
(a batch of runs, e.g. one per ``delta``): the arithmetic is the same.
"""
from __future__ import annotations

import numpy as np

__all__ = ["DifferenceEquation", "sparse_terms"]


def sparse_terms(coeffs, offset: int = 0, tol: float = 0.0):
    """``[(lag, c), ...]`` for the non-zero ``c = coeffs[i]`` at lag ``offset + i``."""
    return [(offset + i, c) for i, c in enumerate(np.asarray(coeffs, dtype=float)) if abs(c) > tol]


class DifferenceEquation:
    """Per-sample filter ``y[k] = sum n_l u[k-l] - sum d_l y[k-l]`` (``d_0 = 1`` implied).

    Parameters
    ----------
    num : list of (int, float or ndarray)
        ``(lag, coefficient)`` pairs of the numerator, lags ``>= 0``.
    den : list of (int, float or ndarray)
        ``(lag, coefficient)`` pairs of the denominator without the leading 1, lags ``>= 1``.

    Notes
    -----
    :meth:`output` gives ``y[k]`` from the stored past and ``u[k]`` (used only when a
    lag-0 term exists); :meth:`push` then stores ``u[k]`` and ``y[k]``.  Splitting the
    two lets a strictly proper block produce its output before its input is known.
    """

    def __init__(self, num, den=()):
        self.num = [(int(l), c) for l, c in num]
        self.den = [(int(l), c) for l, c in den]
        if any(l < 0 for l, _ in self.num) or any(l < 1 for l, _ in self.den):
            raise ValueError("numerator lags must be >= 0 and denominator lags >= 1")
        lags = [l for l, _ in self.num] + [l for l, _ in self.den] + [0]
        self.size = max(lags) + 1
        self._direct = sum((c for l, c in self.num if l == 0), 0.0)
        # (buffer selector, lag, signed coefficient): 0 reads past inputs, 1 past outputs
        self._terms = [(0, l, c) for l, c in self.num if l > 0] + [(1, l, -c) for l, c in self.den]
        self.reset()

    def reset(self):
        """Zero initial conditions."""
        self._bufs = ([0.0] * self.size, [0.0] * self.size)
        self._k = 0

    def clear(self):
        """Zero the stored past at the current sample (a reset of the state; the time runs on)."""
        self._bufs = ([0.0] * self.size, [0.0] * self.size)

    def add_state(self, other: "DifferenceEquation", scale=1.0):
        """Add ``scale`` times the stored past of ``other`` (the same lags, at the same sample):
        the state of a linear block fed with the sum of both inputs."""
        if other.size != self.size or other._k % self.size != self._k % self.size:
            raise ValueError("add_state needs an equation of the same size at the same sample")
        self._bufs = tuple([a + scale * b for a, b in zip(mine, theirs)]
                           for mine, theirs in zip(self._bufs, other._bufs))

    def output(self, u=0.0):
        """``y[k]`` given the current input ``u[k]``."""
        k, n, bufs = self._k, self.size, self._bufs
        acc = self._direct * u
        for which, lag, c in self._terms:
            acc = acc + c * bufs[which][(k - lag) % n]
        return acc

    def push(self, u, y):
        """Store ``u[k]`` and ``y[k]`` and advance to ``k + 1``."""
        i = self._k % self.size
        self._bufs[0][i] = u
        self._bufs[1][i] = y
        self._k += 1

    def step(self, u):
        """``y[k]`` for input ``u[k]``, then advance."""
        y = self.output(u)
        self.push(u, y)
        return y
