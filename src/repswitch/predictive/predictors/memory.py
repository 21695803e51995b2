"""The PRC's period memory as a predictor: ``p = Q z^-(N-h) d̂`` (paper §II-A, law (10)).

With ``P̂ Ur = -Q z^-N D`` the prototype repetitive controller predicts the disturbance ``h = d``
samples ahead by "the value one period earlier", smoothed by the zero-phase ``Q``:
``p[k] = sum_j q_j d̂[k + h - N - j]``, causal when ``N >= m + h``.  On increments the same FIR
applies, ``p̃ = Q z^-(N-h) v``.  The predictive scheme with this predictor is the paper's
Fig. 4 scheme (PRC + C) exactly (tested to rounding).

An event sample (``learn=False``) is not stored: the memory stores ``lam`` times its own
expectation for that sample, ``lam z^-h p̃ = lam Q z^-N v`` (the repetition of the last period),
so a push is never repeated one period later.  ``lam < 1`` keeps the event-mode loop strictly
stable (``1 - lam Q z^-N`` has its roots inside the unit circle); ``lam = 1`` is the pure
repetition, marginally stable at ``z = 1``.
"""
from __future__ import annotations

import numpy as np

from ..._validate import check_finite, check_int
from ...filters import ZeroPhaseFIR, paper_q
from .base import LinearPredictor, Predictor, check_increment, fir_ss

__all__ = ["PeriodMemory", "EVENT_DECAY"]

#: ``lam``, the default scale of the expectation stored for an event sample (module docstring): one
#: period after a push the memory under-predicts by at most ``1 - lam`` of the push's window.
EVENT_DECAY = 0.8


class PeriodMemory(Predictor):
    """``p̃ = Q z^-(N-h) v``: the period memory of the PRC, a fixed FIR (nothing to learn).

    Parameters
    ----------
    N : int
        Samples per period, ``N >= m + h``.
    horizon : int
        ``h``, samples ahead (the plant delay ``d``).
    q : ZeroPhaseFIR, default the paper's ``Q``
    event_decay : float
        ``lam`` in ``[0, 1]``, the scale of the expectation stored for an event sample (default
        :data:`EVENT_DECAY`).
    """

    @property
    def period_samples(self) -> int:
        """``N``: the period memory is this predictor."""
        return self.N

    def __init__(self, N: int, horizon: int, q: ZeroPhaseFIR | None = None, event_decay: float = EVENT_DECAY):
        super().__init__(horizon)
        self.event_decay = check_finite(event_decay, "event_decay")
        if not 0.0 <= self.event_decay <= 1.0:
            raise ValueError(f"event_decay must lie in [0, 1], got {self.event_decay}")
        self.q = paper_q() if q is None else q
        if not isinstance(self.q, ZeroPhaseFIR):
            raise ValueError(f"q must be a ZeroPhaseFIR, got {type(self.q).__name__}")
        self.N = check_int(N, "N", minimum=1)
        if self.N < self.q.m + self.horizon:
            raise ValueError(f"N must be >= m + h = {self.q.m} + {self.horizon} so that Q z^-(N-h) is causal, "
                             f"got N = {self.N}")
        lag = self.N - self.horizon - self.q.m
        self.taps = np.concatenate([np.zeros(lag), self.q.causal_taps])
        self._lag0, self._size = lag, self.taps.size
        self._nz = np.flatnonzero(self.taps)
        self.reset()

    def reset(self):
        self._buf = np.zeros(self._size)
        self._out = np.zeros(self.horizon)          # p̃[k-1], ..., p̃[k-h]
        self._k = 0

    def step(self, v, learn=True):
        v = check_increment(v)
        i = self._k % self._size
        self._buf[i] = v if learn else self.event_decay * self._out[-1]
        out = float(self.taps[self._nz] @ self._buf[(i - self._nz) % self._size])
        self._out[1:] = self._out[:-1]
        self._out[0] = out
        self._k += 1
        return out

    def frozen(self, event=False):
        """State ``[w[k-1..k-n]; p̃[k-1..k-h]]`` in both modes; the stored sample is
        ``w = v`` (learnt) or ``w = lam p̃[k-h]`` (event)."""
        A, B, C, D = fir_ss(self.taps)               # delay line of the stored samples w
        n, h = A.shape[0], self.horizon
        # w[k] = gv v[k] + go o_h[k]  (o_h = p̃[k-h])
        gv, go = (0.0, self.event_decay) if event else (1.0, 0.0)
        Af = np.zeros((n + h, n + h))
        Bf = np.zeros((n + h, 1))
        Af[:n, :n] = A
        Af[:n, n + h - 1] = B[:, 0] * go
        Bf[:n, 0] = B[:, 0] * gv
        Cf = np.zeros((1, n + h))                    # p̃[k] = C x + D w[k]
        Cf[0, :n] = C[0]
        Cf[0, n + h - 1] = D[0, 0] * go
        Df = np.array([[D[0, 0] * gv]])
        Af[n] = Cf[0]                                # o[k+1][0] = p̃[k]
        Bf[n, 0] = Df[0, 0]
        Af[n + 1:, n:n + h - 1] = np.eye(h - 1)
        name = f"Q z^-{self.N - self.horizon}" + (" (event: repetition)" if event else "")
        return LinearPredictor(h, Af, Bf, Cf, Df, name=name)

    def describe(self):
        return dict(super().describe(), N=self.N, q_taps=self.q.taps.tolist(), event_decay=self.event_decay)
