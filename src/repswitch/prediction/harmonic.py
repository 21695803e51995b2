"""Kalman filter on a harmonic oscillator whose frequency is tracked online (extended Kalman filter).

Breathing is modelled, on the level ``L = d̂`` (rebuilt inside the predictor as the sum of the
increments it receives), as a slowly drifting baseline ``b`` plus ``H`` harmonics of one slowly
varying fundamental ``omega`` (rad/sample), seen in white measurement noise:

    b[k+1] = b[k] + w_b,   x_i[k+1] = rho R(i omega) x_i[k] + w_i,   omega[k+1] = omega[k] + w_omega,
    L[k] = b[k] + sum_i [1 0] x_i[k] + n[k],

with ``R`` a plane rotation and ``rho <= 1`` a damping that bounds the memory of the frozen
filter.  The state ``[b, x_1, ..., x_H, omega]`` is estimated by an extended Kalman filter (the
model is bilinear in ``omega`` and ``x``); the prediction ``h`` samples ahead is
``p[k] = H_L Phi^h ŝ[k|k]``, built from the *filtered* level (the measurement noise is not passed
on as it is by a predictor that starts from the last sample).  ``omega`` is projected onto
``[omega_min, omega_max]`` (periods 1.5-12 s by default) and the covariance is symmetrised, so
the adaptation stays bounded.

An event sample (``learn=False``) is attributed to the baseline alone: the harmonics and the
frequency are propagated without measurement update (the event is not learnt as breathing) and
the baseline follows the measured level with the fixed gain ``event_gain``,
``b̂ += event_gain (L - L̂)``.  A push, held or released, ends up in ``b`` and is cancelled through
the prediction; the oscillator keeps predicting the breathing underneath.

Frozen, the filter keeps its gain ``K`` and frequency: an LTI observer ``G`` from ``L`` to ``p``
with ``G(1) = 1`` (the baseline state).  As an LTI map commutes with the difference operator, the
map from the increments ``v`` to ``p̃ = Δp`` is ``G`` itself, realised by the observer driven by
``v`` (:meth:`HarmonicKalman.frozen`): the internal sum ``L`` is not a state of that realisation.
With ``event=True`` the gain is ``K_e = [event_gain, 0, ..., 0]``: the two modes differ by a
rank-one term, as the switch of the paper's loop does.
"""
from __future__ import annotations

import numpy as np

from .._validate import check_finite, check_int, check_positive
from .base import LinearPredictor, Predictor

__all__ = ["HarmonicKalman"]


def _rot(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


class HarmonicKalman(Predictor):
    """EKF on a baseline and ``H`` harmonics with a tracked fundamental (see the module docstring).

    Parameters
    ----------
    horizon : int
        ``h``, samples ahead.
    Ts : float
        Sampling period, s (only to express periods in seconds).
    harmonics : int
        ``H >= 1`` (default 3).
    period : float
        Initial period guess, s (default 4 s).
    period_range : (float, float)
        Allowed periods, s (projection of ``omega``).
    rho : float
        Damping of the harmonics per sample, in ``(0, 1]``.
    q_b, q_x, q_omega : float
        Process-noise standard deviations of the baseline and harmonic states (px per sample)
        and of ``omega`` (rad/sample per sample).
    r : float
        Measurement-noise standard deviation of the level (px).
    event_gain : float
        Gain of the baseline on an event sample, in ``[0, 1]``.
    """

    def __init__(self, horizon: int, Ts: float = 0.04, harmonics: int = 3, period: float = 4.0,
                 period_range=(1.5, 12.0), rho: float = 0.9995, q_b: float = 0.05, q_x: float = 0.3,
                 q_omega: float = 2e-5, r: float = 0.6, event_gain: float = 0.5):
        super().__init__(horizon)
        self.Ts = check_positive(Ts, "Ts")
        self.harmonics = check_int(harmonics, "harmonics", minimum=1)
        if not (isinstance(period_range, (tuple, list)) and len(period_range) == 2):
            raise ValueError(f"period_range must be (shortest, longest) in s, got {period_range!r}")
        lo, hi = (check_positive(p, "period_range") for p in period_range)
        if not lo < hi:
            raise ValueError(f"period_range must be (shortest, longest) with shortest < longest, got {period_range}")
        period = check_positive(period, "period")
        if not lo <= period <= hi:
            raise ValueError(f"period must lie in period_range [{lo}, {hi}] s, got {period}")
        if lo / Ts <= 2 * self.harmonics:
            raise ValueError(f"period_range {period_range} s is too short for {self.harmonics} harmonics at "
                             f"Ts = {Ts} s (the highest harmonic must stay below the Nyquist frequency)")
        self.omega_range = (2 * np.pi * Ts / hi, 2 * np.pi * Ts / lo)
        self.omega0 = 2 * np.pi * Ts / period
        self.rho = check_finite(rho, "rho")
        if not 0.0 < self.rho <= 1.0:
            raise ValueError(f"rho must lie in (0, 1], got {self.rho}")
        self.q_b, self.q_x, self.q_omega, self.r = (
            check_positive(x, n) for x, n in ((q_b, "q_b"), (q_x, "q_x"), (q_omega, "q_omega"), (r, "r")))
        self.event_gain = check_finite(event_gain, "event_gain")
        if not 0.0 <= self.event_gain <= 1.0:
            raise ValueError(f"event_gain must lie in [0, 1], got {self.event_gain}")
        n = 1 + 2 * self.harmonics
        self._K_event = np.r_[self.event_gain, np.zeros(n - 1)]
        self._H = np.r_[1.0, np.tile([1.0, 0.0], self.harmonics)]
        self._Q = np.diag(np.r_[self.q_b ** 2, np.full(n - 1, self.q_x ** 2), self.q_omega ** 2])
        self.reset()

    @property
    def period(self) -> float:
        """Current estimate of the breathing period, s."""
        return 2 * np.pi * self.Ts / self.omega

    def reset(self):
        n = 1 + 2 * self.harmonics
        self.s = np.zeros(n)
        self.omega = self.omega0
        self.P = np.diag(np.r_[100.0, np.full(n - 1, 100.0), (0.3 * self.omega0) ** 2])
        self.K = np.zeros(n)
        self._level = 0.0
        self._p_prev = 0.0

    def _phi(self, omega):
        n = 1 + 2 * self.harmonics
        Phi = np.zeros((n, n))
        Phi[0, 0] = 1.0
        for i in range(self.harmonics):
            Phi[1 + 2 * i:3 + 2 * i, 1 + 2 * i:3 + 2 * i] = self.rho * _rot((i + 1) * omega)
        return Phi

    def step(self, v, learn=True):
        self._level += v
        n = 1 + 2 * self.harmonics
        Phi = self._phi(self.omega)
        sp = Phi @ self.s
        if learn and not self.adapt:
            self.s = sp + self.K * (self._level - self._H @ sp)
        elif learn:
            J = np.zeros((n + 1, n + 1))                    # Jacobian of the transition in [s, omega]
            J[:n, :n] = Phi
            J[n, n] = 1.0
            for i in range(self.harmonics):
                c, sn = np.cos((i + 1) * self.omega), np.sin((i + 1) * self.omega)
                dR = (i + 1) * self.rho * np.array([[-sn, -c], [c, -sn]])
                J[1 + 2 * i:3 + 2 * i, n] = dR @ self.s[1 + 2 * i:3 + 2 * i]
            P = J @ self.P @ J.T + self._Q
            Hf = np.r_[self._H, 0.0]
            PH = P @ Hf
            gain = PH / (Hf @ PH + self.r ** 2)
            state = np.r_[sp, self.omega] + gain * (self._level - self._H @ sp)
            self.P = P - np.outer(gain, PH)
            self.P = 0.5 * (self.P + self.P.T)
            self.s = state[:n]
            self.omega = float(np.clip(state[n], *self.omega_range))
            self.K = gain[:n]
        else:
            self.s = sp + self._K_event * (self._level - self._H @ sp)
        p = float(self._horizon_row(self.omega) @ self.s)
        out = p - self._p_prev
        self._p_prev = p
        return out

    def _horizon_row(self, omega):
        """``H_L Phi^h``: the prediction ``h`` samples ahead from ``ŝ[k|k]``."""
        return self._H @ np.linalg.matrix_power(self._phi(omega), self.horizon)

    def frozen(self, event=False):
        Phi = self._phi(self.omega)
        n = 1 + 2 * self.harmonics
        K = self._K_event if event else self.K
        A = (np.eye(n) - np.outer(K, self._H)) @ Phi        # ŝ[k|k] = A ŝ[k-1|k-1] + K L[k]
        M = self._horizon_row(self.omega)
        # p[k] = M ŝ[k|k]; state xi[k] = ŝ[k-1|k-1]
        return LinearPredictor(self.horizon, A, K.reshape(n, 1), (M @ A).reshape(1, n), [[M @ K]],
                               name=f"harmonic Kalman (frozen, T = {self.period:.2f} s{', event' if event else ''})")

    def describe(self):
        return dict(super().describe(), harmonics=self.harmonics, rho=self.rho, q_b=self.q_b, q_x=self.q_x,
                    q_omega=self.q_omega, r=self.r, event_gain=self.event_gain, period_s=self.period)
