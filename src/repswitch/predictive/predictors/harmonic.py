"""Kalman filter on a harmonic oscillator whose frequency is tracked online (extended Kalman filter).

Breathing is modelled on the increments ``v = Δd̂`` it produces, as ``H`` harmonics of one
slowly varying fundamental ``omega`` (rad/sample) in measurement noise:

    x_i[k+1] = rho R(i omega) x_i[k] + w_i,   omega[k+1] = omega[k] + w_omega,
    v[k] = sum_i [1 0] x_i[k] + n[k],

with ``R`` a plane rotation and ``rho = 1 - Ts / memory < 1`` a damping that keeps the filter's
memory finite (``memory`` in seconds, the same at every sampling rate; its event mode strictly
stable).  The state ``[x_1, ..., x_H, omega]`` is estimated by an
extended Kalman filter (the model is bilinear in ``omega`` and ``x``), and the predictor returns
the increment expected ``h`` samples ahead, ``p̃[k] = H_v Phi^h x̂[k|k]``: an LTI map from ``v``
to ``p̃`` is the same map from ``d̂`` to ``p`` (it commutes with the difference), so this is the
increment of an ``h``-step prediction of ``d̂`` (the loop's integral action takes up the slow
drift of the level that the harmonics do not model).  ``omega`` is projected onto
``[omega_min, omega_max]`` (periods 1.5-12 s by default) and the covariance is symmetrised.

An event sample (``learn=False``) is a missing measurement: time update only (the oscillator
keeps predicting the breathing; the event is neither learnt nor followed and the feedback ``C``
meets it alone).  Frozen, the filter keeps its gain ``K`` and frequency, an LTI observer
``x̂[k] = (I - K H_v) Phi x̂[k-1] + K v[k]`` (:meth:`HarmonicKalman.frozen`); in the event mode
``K = 0``: the two modes differ by a rank-one term.  Increments are not white under white
measurement noise (``n[k] - n[k-1]``); ``r`` is a tuning of the filter, not a noise model.
"""
from __future__ import annotations

import numpy as np

from ..._validate import check_int, check_positive
from ...robustness.linalg import sym
from .base import LinearPredictor, Predictor, check_increment

__all__ = ["HarmonicKalman", "HarmonicKalmanBatch"]


def _rot(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


class HarmonicKalman(Predictor):
    """EKF on ``H`` harmonics with a tracked fundamental, on increments (module docstring).

    Needs increments (:attr:`~repswitch.predictive.predictors.base.Predictor.needs_increments`):
    the harmonics have no constant term, so a level's mean would be an unmodelled, biased
    innovation at every sample.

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
    memory : float
        Memory of the harmonics, s (> ``Ts``): their damping per sample is ``rho = 1 - Ts / memory``
        (default 20 s, ``rho = 0.998`` at 25 Hz).
    q_x, q_omega : float
        Process-noise standard deviations of the harmonic states (px/sample) and of ``omega``
        (rad/sample per sample).
    r : float
        Measurement-noise standard deviation of the increments (px/sample).
    """

    needs_increments = True

    def __init__(self, horizon: int, Ts: float = 0.04, harmonics: int = 3, period: float = 4.0,
                 period_range=(1.5, 12.0), memory: float = 20.0, q_x: float = 0.05, q_omega: float = 2e-5,
                 r: float = 1.0):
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
        self.memory = check_positive(memory, "memory")
        if not self.memory > self.Ts:
            raise ValueError(f"memory must be > Ts = {self.Ts:g} s, got {self.memory:g} s")
        self.rho = 1.0 - self.Ts / self.memory
        self.q_x, self.q_omega, self.r = (check_positive(x, n) for x, n in ((q_x, "q_x"), (q_omega, "q_omega"),
                                                                           (r, "r")))
        n = 2 * self.harmonics
        self._H = np.tile([1.0, 0.0], self.harmonics)
        self._Hf = np.r_[self._H, 0.0]
        self._Q = np.diag(np.r_[np.full(n, self.q_x ** 2), self.q_omega ** 2])
        self._k = np.arange(1, self.harmonics + 1)          # harmonic numbers i + 1
        self._krho = self._k * self.rho                     # (i + 1) rho of the Jacobian's blocks
        self.reset()

    @property
    def period(self) -> float:
        """Current estimate of the breathing period, s."""
        return 2 * np.pi * self.Ts / self.omega

    def reset(self):
        n = 2 * self.harmonics
        self.x = np.zeros(n)
        self.omega = self.omega0
        self.P = np.diag(np.r_[np.full(n, 10.0), (0.3 * self.omega0) ** 2])
        self.K = np.zeros(n)
        self._at = None                     # (omega, cos, sin, Phi, H_v Phi^h) of the last omega used

    def _phi(self, omega):
        n = 2 * self.harmonics
        Phi = np.zeros((n, n))
        for i in range(self.harmonics):
            Phi[2 * i:2 * i + 2, 2 * i:2 * i + 2] = self.rho * _rot((i + 1) * omega)
        return Phi

    def _model_at(self, omega):
        """``(cos, sin)`` of ``(i + 1) omega``, ``Phi(omega)`` and ``H_v Phi^h``, kept for the last ``omega``.

        The same numbers as :meth:`_phi` and :meth:`_horizon_row` (the same cosines and sines,
        the same products): consecutive samples use the same ``omega`` (the prediction of one
        sample and the transition of the next, and every event sample), so each is computed once.
        """
        at = self._at
        if at is not None and at[0] == omega:
            return at
        ang = self._k * omega
        c, s = np.cos(ang), np.sin(ang)
        rc, rs = self.rho * c, self.rho * s
        n = 2 * self.harmonics
        Phi = np.zeros((n, n))
        i0 = np.arange(0, n, 2)
        Phi[i0, i0] = rc
        Phi[i0, i0 + 1] = -rs
        Phi[i0 + 1, i0] = rs
        Phi[i0 + 1, i0 + 1] = rc
        row = self._H @ np.linalg.matrix_power(Phi, self.horizon)
        self._at = at = (omega, c, s, Phi, row)
        return at

    def step(self, v, learn=True):
        v = check_increment(v)
        n = 2 * self.harmonics
        _, c, s, Phi, row = self._model_at(self.omega)
        xp = Phi @ self.x
        if not self.adapt:
            x = xp + self.K * (v - self._H @ xp) if learn else xp
            return self._commit(v, float(row @ x), x)
        J = np.zeros((n + 1, n + 1))                        # Jacobian of the transition in [x, omega]
        J[:n, :n] = Phi
        J[n, n] = 1.0
        kr = self._krho[:, None, None]                      # (i + 1) rho [[-s, -c], [c, -s]] per harmonic
        dR = np.empty((self.harmonics, 2, 2))
        dR[:, 0, 0] = dR[:, 1, 1] = -s
        dR[:, 0, 1] = -c
        dR[:, 1, 0] = c
        J[:n, n] = (kr * dR @ self.x.reshape(self.harmonics, 2, 1)).ravel()
        P = J @ self.P @ J.T + self._Q                      # time update (also for an event sample)
        omega, K = self.omega, self.K
        if learn:
            Hf = self._Hf
            PH = P @ Hf
            gain = PH / (Hf @ PH + self.r ** 2)
            state = np.append(xp, self.omega) + gain * (v - self._H @ xp)
            P = P - gain[:, None] * PH                       # np.outer(gain, PH)
            x = state[:n]
            lo, hi = self.omega_range
            omega = float(min(max(state[n], lo), hi))       # np.clip of a finite number
            K = gain[:n]
        else:
            x = xp
        return self._commit(v, float(self._model_at(omega)[4] @ x), x, sym(P), omega, K)

    def _commit(self, v, out, x, P=None, omega=None, K=None):
        """Take the updated state ``x`` (and ``P``, ``omega``, ``K`` of the adaptive filter) and return
        ``out``; a ``ValueError`` naming ``v``, the filter unchanged, if any of them overflowed."""
        if not (np.isfinite(out) and np.isfinite(x).all() and (P is None or np.isfinite(P).all())):
            raise ValueError(f"v = {v!r} px/sample overflows the filter's state or covariance (far beyond the "
                             "increments it has seen): refused, the filter unchanged")
        self.x = x
        if P is not None:
            self.P, self.omega, self.K = P, omega, K
        return out

    def _horizon_row(self, omega):
        """``H_v Phi^h``: the increment expected ``h`` samples ahead from ``x̂[k|k]``."""
        return self._H @ np.linalg.matrix_power(self._phi(omega), self.horizon)

    def frozen(self, event=False):
        Phi = self._phi(self.omega)
        n = 2 * self.harmonics
        K = np.zeros(n) if event else self.K
        A = (np.eye(n) - np.outer(K, self._H)) @ Phi        # x̂[k|k] = A x̂[k-1|k-1] + K v[k]
        M = self._horizon_row(self.omega)
        return LinearPredictor(self.horizon, A, K.reshape(n, 1), (M @ A).reshape(1, n), [[M @ K]],
                               name=f"harmonic Kalman (frozen, T = {self.period:.2f} s{', event' if event else ''})")

    def batch(self, size: int) -> "HarmonicKalmanBatch":
        """``size`` fresh runs of this filter stepped together (:class:`HarmonicKalmanBatch`)."""
        return HarmonicKalmanBatch(self, size)

    def describe(self):
        return dict(super().describe(), harmonics=self.harmonics, memory_s=self.memory, rho=self.rho, q_x=self.q_x,
                    q_omega=self.q_omega, r=self.r, period_s=self.period)


class HarmonicKalmanBatch:
    """``B`` independent runs of one :class:`HarmonicKalman` configuration, stepped together.

    ``step(v, learn)`` takes and returns ``(B,)`` arrays and gives, row by row, the numbers of
    :meth:`HarmonicKalman.step` for that run alone (the same operations in the same order, one
    BLAS call per row for each matrix product).  Only the adaptive filter (``adapt`` True, the
    state after :meth:`HarmonicKalman.reset`); built by :meth:`HarmonicKalman.batch`.
    """

    def __init__(self, pred: HarmonicKalman, size: int):
        if not pred.adapt:
            raise ValueError("a batch runs the adaptive filter only (adapt = True)")
        self.p, self.size = pred, check_int(size, "size", minimum=1)
        B, n = self.size, 2 * pred.harmonics
        self.horizon = pred.horizon
        self.x = np.zeros((B, n))
        self.omega = np.full(B, pred.omega0)
        self.P = np.tile(np.diag(np.r_[np.full(n, 10.0), (0.3 * pred.omega0) ** 2]), (B, 1, 1))
        self.K = np.zeros((B, n))
        self.rows = np.ones(B, dtype=bool)
        self._at = self._model_at(self.omega)
        self._i0 = np.arange(0, n, 2)

    def _model_at(self, omega):
        """``(cos, sin, Phi, H_v Phi^h)`` of every row at ``omega`` (``(B,)``), as :meth:`HarmonicKalman._model_at`."""
        p = self.p
        ang = p._k * omega[:, None]
        c, s = np.cos(ang), np.sin(ang)
        rc, rs = p.rho * c, p.rho * s
        n = 2 * p.harmonics
        Phi = np.zeros((self.size, n, n))
        i0 = np.arange(0, n, 2)
        Phi[:, i0, i0] = rc
        Phi[:, i0, i0 + 1] = -rs
        Phi[:, i0 + 1, i0] = rs
        Phi[:, i0 + 1, i0 + 1] = rc
        row = p._H @ np.linalg.matrix_power(Phi, p.horizon)
        return c, s, Phi, row

    def step(self, v, learn):
        """``p̃`` of every run for ``v`` (``(B,)``) and ``learn`` (``(B,)`` booleans)."""
        p = self.p
        v = np.asarray(v, dtype=float)
        learn = np.asarray(learn, dtype=bool)
        B, H, n = self.size, p.harmonics, 2 * p.harmonics
        c, s, Phi, _ = self._at
        xp = (Phi @ self.x[:, :, None])[:, :, 0]
        J = np.zeros((B, n + 1, n + 1))
        J[:, :n, :n] = Phi
        J[:, n, n] = 1.0
        kr = p._krho[:, None, None]
        dR = np.empty((B, H, 2, 2))
        dR[:, :, 0, 0] = dR[:, :, 1, 1] = -s
        dR[:, :, 0, 1] = -c
        dR[:, :, 1, 0] = c
        J[:, :n, n] = (kr * dR @ self.x.reshape(B, H, 2, 1)).reshape(B, n)
        P = J @ self.P @ J.transpose(0, 2, 1) + p._Q
        Hf = p._Hf
        PH = P @ Hf
        gain = PH / ((PH[:, None, :] @ Hf[:, None])[:, 0, 0] + p.r ** 2)[:, None]
        innov = v - (xp[:, None, :] @ p._H[:, None])[:, 0, 0]
        state = np.concatenate([xp, self.omega[:, None]], axis=1) + gain * innov[:, None]
        Pl = P - gain[:, :, None] * PH[:, None, :]
        m = learn[:, None, None]
        self.P = np.where(m, sym(Pl), sym(P))
        self.x = np.where(learn[:, None], state[:, :n], xp)
        lo, hi = p.omega_range
        self.omega = np.where(learn, np.minimum(np.maximum(state[:, n], lo), hi), self.omega)
        self.K = np.where(learn[:, None], gain[:, :n], self.K)
        self._at = self._model_at(self.omega)
        return (self._at[3][:, None, :] @ self.x[:, :, None])[:, 0, 0]
