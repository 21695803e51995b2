"""The predictor contract: a signal in, its prediction ``h`` samples ahead out.

The predictive scheme (:mod:`repswitch.predictive.controller`) cancels the disturbance through the model
inverse, ``Ur = -P̂^-1 p``, with ``p[k]`` a prediction of the disturbance estimate
``d̂ = Yd - P̂ U`` ``h = d`` samples ahead, ``p[k] ≈ d̂[k + h]``.  For a model with ``n``
integrators, ``A = Δ^n A0`` (``Δ = 1 - z^-1``), the scheme works on ``n``-th differences only:

* the predictor receives ``v = Δ^n d̂``, which the scheme computes without any integrator
  (``v = Δ^n Yd - z^-d (B / A0) Uc + z^-d p̃``);
* it returns ``p̃ = Δ^n p``, its prediction of ``v[k + h]``, and the scheme applies
  ``Ur = -(A0 / B) p̃``.

For the integral plant of the endoscope (``A = 1 - z^-1``, ``n = 1``) these are *increments*
(``v[k] = d̂[k] - d̂[k - 1]``, px/sample): the level of ``d̂`` never enters, a held push is
invisible once it is held, and the closed loop has no hidden mode at ``z = 1`` (the model
integrator and the differentiator of ``P̂^-1`` are cancelled exactly, as in the paper's minimal
realisation of ``Cr``).  For a stable plant (``n = 0``) ``v`` is ``d̂`` itself.  The names below
speak of increments, the endoscope's case; a predictor predicts whatever sequence it is given.
Most predictors predict the *change* over the horizon, ``c[k] ≈ d̂[k + h] - d̂[k]`` (the sum of
the next ``h`` inputs), and return ``p̃[k] = v[k] + c[k] - c[k-1]``.

``learn=False`` marks an *event* sample (the switching law has detected a non-periodic
disturbance): the predictor neither adapts nor lets the sample into its long memory.  Each
predictor says what it does instead (the period memory stores its own expectation, the Kalman
filter skips the measurement update, the RLS predictor freezes its parameters).

With adaptation frozen every predictor is a causal LTI filter ``p̃ = F(z^-1) v`` in each of the
two modes (:meth:`Predictor.frozen` with ``event`` False or True, a :class:`LinearPredictor`):
what the closed-loop state space of both switch modes and the robustness certificate use.  The
PRC is the special case ``F = Q z^-(N-h)``.
"""
from __future__ import annotations

import math

import numpy as np

from ..._validate import check_int

__all__ = ["Predictor", "LinearPredictor", "ZeroPredictor", "ChangePredictor", "check_horizon", "check_increment",
           "fir_ss", "change_to_increment", "MAX_INCREMENT"]

#: Largest ``|v|`` (px/sample) a predictor takes: far beyond any image (the loop declares a run
#: diverged at 1e9 px, :data:`repswitch.loop.DIVERGED_PX`), and far enough below the float range
#: that the predictors' states, covariances and regressor energies (squares of sums of ``v``) stay finite.
MAX_INCREMENT = 1e50


def check_horizon(horizon) -> int:
    """The prediction horizon ``h`` in samples, an integer ``>= 1``."""
    return check_int(horizon, "horizon", minimum=1)


def check_increment(v) -> float:
    """``v`` as a float; raise unless it is a finite real number within ``+-MAX_INCREMENT`` (a NaN
    would poison every later prediction of a predictor with memory, a larger value its covariance)."""
    if isinstance(v, (str, bytes, complex, np.complexfloating)):
        raise ValueError(f"v must be a finite real number (px/sample), got {v!r}")
    try:
        out = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"v must be a finite real number (px/sample), got {v!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"v must be a finite real number (px/sample), got {v!r}")
    if abs(out) > MAX_INCREMENT:
        raise ValueError(f"v must be within +-{MAX_INCREMENT:g} px/sample (the predictor's state would overflow), "
                         f"got {v!r}")
    return out


def fir_ss(taps):
    """``(A, B, C, D)`` of the FIR ``sum_i taps[i] z^-i`` as a delay line of past inputs."""
    taps = np.asarray(taps, dtype=float)
    n = taps.size - 1
    A = np.zeros((n, n))
    if n:
        A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    if n:
        B[0, 0] = 1.0
    return A, B, taps[1:].reshape(1, n), np.array([[taps[0]]])


class Predictor:
    """Base class: a causal ``h``-step-ahead predictor of the disturbance estimate, on its n-th differences.

    Subclasses implement :meth:`step`, :meth:`reset` and :meth:`frozen`.

    Parameters
    ----------
    horizon : int
        ``h >= 1``, samples ahead (the plant delay ``d``: 4 for the endoscope axis).
    """

    #: True for a predictor whose learning assumes an input without a constant level (the
    #: increments of ``d̂``, or higher differences): it is refused on a stable model, where the
    #: scheme would give it ``d̂`` itself (:func:`repswitch.predictive.controller.check_predictive_parts`).
    needs_increments = False

    @property
    def period_samples(self) -> int | None:
        """``N``, the period of the predictor's period memory in samples (``z^-N``); ``None`` without one."""
        return None

    def __init__(self, horizon: int):
        self.horizon = check_horizon(horizon)
        #: False freezes the parameters (the predictor then runs as its :meth:`frozen` snapshot).
        self.adapt = True

    def step(self, v: float, learn: bool = True) -> float:
        """Take ``v[k]`` and return ``p̃[k]``; ``learn=False``: an event sample (see the module docstring).
        A ``v`` that is not a finite real number is a ``ValueError`` (:func:`check_increment`)."""
        raise NotImplementedError

    def reset(self) -> None:
        """Back to the initial state (zero signal memory, initial parameters)."""
        raise NotImplementedError

    def frozen(self, event: bool = False) -> "LinearPredictor":
        """The LTI map ``v -> p̃`` with the current parameters (zero signal memory), for samples that
        are learnt from (``event=False``, switch open) or events (``event=True``, switch closed)."""
        raise NotImplementedError

    def describe(self) -> dict:
        """JSON-serialisable settings."""
        return {"predictor": type(self).__name__, "horizon": self.horizon}


class LinearPredictor(Predictor):
    """A frozen predictor ``p̃ = F(z^-1) v`` given by a state-space ``(A, B, C, D)``.

    ``x[k+1] = A x[k] + B v[k]``, ``p̃[k] = C x[k] + D v[k]``.
    """

    def __init__(self, horizon: int, A, B, C, D, name: str = "F"):
        super().__init__(horizon)
        A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, C, D))
        n = A.shape[0] if A.size else 0
        A = A.reshape(n, n)
        B, C, D = B.reshape(n, 1), C.reshape(1, n), D.reshape(1, 1)
        if not all(np.all(np.isfinite(M)) for M in (A, B, C, D)):
            raise ValueError(f"the frozen predictor {name} must have finite matrices")
        self.A, self.B, self.C, self.D, self.name = A, B, C, D, name
        self.reset()

    def reset(self):
        self._x = np.zeros(self.A.shape[0])

    def step(self, v, learn=True):
        v = check_increment(v)
        out = float(self.C[0] @ self._x + self.D[0, 0] * v)
        self._x = self.A @ self._x + self.B[:, 0] * v
        return out

    def frozen(self, event=False):
        return LinearPredictor(self.horizon, self.A, self.B, self.C, self.D, self.name)

    def state_space(self):
        """``(A, B, C, D)`` as numpy arrays."""
        return self.A, self.B, self.C, self.D

    def frequency_response(self, omega_d):
        """``F(e^{j omega})`` at digital frequencies ``omega_d`` (rad/sample)."""
        z = np.exp(1j * np.asarray(omega_d, dtype=float))
        n = self.A.shape[0]
        out = np.empty(z.shape, dtype=complex)
        for i, zi in enumerate(np.ravel(z)):
            out.flat[i] = (self.C @ np.linalg.solve(zi * np.eye(n) - self.A, self.B))[0, 0] + self.D[0, 0] \
                if n else self.D[0, 0]
        return out

    def describe(self):
        return dict(super().describe(), frozen=self.name, order=int(self.A.shape[0]))


class ZeroPredictor(Predictor):
    """``p = 0``: no cancellation, the feedback controller ``C`` alone (the honest baseline)."""

    def step(self, v, learn=True):
        if np.ndim(v) == 0:                     # one run (a batch of runs of C alone steps arrays)
            check_increment(v)
        return 0.0

    def reset(self):
        pass

    def frozen(self, event=False):
        return LinearPredictor(self.horizon, np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[0.0]],
                               "zero")

    def batch(self, size: int) -> "ZeroPredictor":
        """Runs of C alone stepped together: ``p = 0`` for each (the same object serves them all)."""
        return self


class ChangePredictor(Predictor):
    """Helper base: predict the change ``c[k] ≈ d̂[k+h] - d̂[k]``; ``p̃ = v + c[k] - c[k-1]``."""

    def __init__(self, horizon: int):
        super().__init__(horizon)
        self._c_prev = 0.0

    def change(self, v: float, learn: bool) -> float:
        """The predicted change ``c[k]`` after taking ``v[k]``."""
        raise NotImplementedError

    def step(self, v, learn=True):
        v = check_increment(v)
        c = self.change(v, learn)
        out = v + c - self._c_prev
        self._c_prev = c
        return out

    def reset(self):
        self._c_prev = 0.0


def change_to_increment(horizon: int, A, B, C, D, name: str) -> LinearPredictor:
    """The frozen ``v -> p̃`` of a change predictor ``c = G v`` given by ``(A, B, C, D)`` of ``G``.

    ``p̃ = v + (1 - z^-1) c``, i.e. ``F = 1 + (1 - z^-1) G``: ``F(1) = 1`` exactly (a constant
    level is predicted exactly, whatever ``G``).  State ``[x_G; c[k-1]]``.
    """
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, C, D))
    n = A.shape[0] if A.size else 0
    A, B, C = A.reshape(n, n), B.reshape(n, 1), C.reshape(1, n)
    Af = np.zeros((n + 1, n + 1))
    Af[:n, :n] = A
    Af[n, :n] = C[0]
    Bf = np.vstack([B, D])
    Cf = np.hstack([C, [[-1.0]]])
    return LinearPredictor(horizon, Af, Bf, Cf, 1.0 + D, name)
