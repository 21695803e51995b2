"""Discrete plants ``P(z^-1) = z^-d B(z^-1) / A(z^-1)`` (paper eq. (1)).

Polynomials are stored as coefficient arrays in ascending powers of ``z^-1``:
``b = [b0, b1, ...]`` means ``B(z^-1) = b0 + b1 z^-1 + ...``.  ``A`` is monic
(``a[0] == 1``).  The state-space realisation keeps the pure delay ``z^-d`` as an
explicit shift register (never as a high-order polynomial), see :meth:`DiscretePlant.state_space`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._validate import check_choice, check_finite, check_int, check_positive, check_signal

__all__ = ["DiscretePlant", "endoscope_axis", "divide_by_one_minus_z", "ENDOSCOPE_TS", "GAIN_AT", "check_gain_at"]

#: Where the gain error ``1 + delta`` of eq. (21) enters a realisation: the input or the output matrix.
GAIN_AT = ("input", "output")


def check_gain_at(gain_at: str) -> str:
    """Return ``gain_at``; raise unless it is one of :data:`GAIN_AT`."""
    check_choice(gain_at, "gain_at", GAIN_AT)
    return gain_at


#: Sampling period of the visual loop (25 Hz camera), paper §III-A.
ENDOSCOPE_TS = 0.04


def _poly(coeffs, name):
    """The coefficients ``coeffs`` (a number or a finite 1-D sequence) without trailing zeros."""
    arr = check_signal(np.atleast_1d(coeffs), name)
    return np.trim_zeros(arr, "b") if np.any(arr) else arr[:1]


@dataclass(frozen=True)
class DiscretePlant:
    """SISO plant ``P(z^-1) = gain * z^-d B(z^-1) / A(z^-1)`` (eq. (1)).

    Parameters
    ----------
    b : array_like
        Numerator ``B(z^-1)`` in ascending powers of ``z^-1``; ``b[0] != 0``.
    a : array_like
        Monic denominator ``A(z^-1)``; ``a[0] == 1``.
    d : int
        Pure delay in samples, ``d >= 1`` (the plant is strictly proper).
    Ts : float
        Sampling period in seconds.
    gain : float, default 1
        Multiplicative factor ``1 + delta`` of the gain-error copy (eq. (3)).
    """

    b: np.ndarray
    a: np.ndarray
    d: int
    Ts: float
    gain: float = 1.0
    name: str = field(default="P", compare=False)

    def __post_init__(self):
        b = _poly(self.b, "b")
        a = _poly(self.a, "a")
        if b[0] == 0:
            raise ValueError("b[0] must be non-zero: put leading zeros of B into the delay d")
        if a[0] != 1.0:
            raise ValueError(f"a must be monic (a[0] == 1), got a[0] = {a[0]}")
        check_int(self.d, "d", minimum=1)      # strictly proper
        check_positive(self.Ts, "Ts")
        check_finite(self.gain, "gain")
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "d", int(self.d))
        object.__setattr__(self, "Ts", float(self.Ts))
        object.__setattr__(self, "gain", float(self.gain))

    # ------------------------------------------------------------------ copies
    def with_gain_error(self, delta: float) -> "DiscretePlant":
        """The uncertain plant ``(1 + delta) P`` of eq. (3)/(21).

        ``delta`` may lie outside ``(-1, 1)``: showing the resulting instability is
        part of the analysis.  It must be finite.
        """
        delta = check_finite(delta, "delta")
        return DiscretePlant(self.b, self.a, self.d, self.Ts, self.gain * (1.0 + delta), self.name)

    # ------------------------------------------------------------ properties
    @property
    def zeros(self) -> np.ndarray:
        """Zeros of ``B`` in the ``z`` plane (roots of ``z^nb B(z^-1)``)."""
        return np.roots(self.b) if self.b.size > 1 else np.array([])

    @property
    def poles(self) -> np.ndarray:
        """Poles of ``1/A`` in the ``z`` plane (the delay's poles at 0 excluded)."""
        return np.roots(self.a) if self.a.size > 1 else np.array([])

    def is_minimum_phase(self, tol: float = 1e-9) -> bool:
        """All zeros of ``B`` strictly inside the unit circle."""
        return bool(np.all(np.abs(self.zeros) < 1 - tol))

    def integrator_order(self) -> int:
        """Number of factors ``1 - z^-1`` of ``A`` (poles at ``z = 1``, integral effect).

        Counted exactly, by dividing ``A`` by ``1 - z^-1`` while ``A(1)`` (the sum of its
        coefficients) vanishes to rounding, not from the roots of ``A``: a pole at
        ``1 + 1e-5`` is an unstable pole, not an integrator.
        """
        a, k = self.a, 0
        while a.size > 1 and _vanishes_at_one(a):
            a, k = divide_by_one_minus_z(a), k + 1
        return k

    def has_integral_effect(self) -> bool:
        """``A(1) = 0``: the plant contains a discrete integrator ``1/(1 - z^-1)``."""
        return self.integrator_order() > 0

    def is_stable_or_integral(self, tol: float = 1e-9) -> bool:
        """Poles strictly inside the unit circle, apart from the integrators at ``z = 1``
        (:meth:`integrator_order`): the roots of the reduced denominator are checked."""
        a = self.reduced_denominator()
        p = np.roots(a) if a.size > 1 else np.array([])
        return bool(np.all(np.abs(p) < 1 - tol))

    def reduced_denominator(self) -> np.ndarray:
        """``A'(z^-1) = A(z^-1) / (1 - z^-1)^k`` by exact polynomial division.

        Returns ``a`` itself when the plant has no integral effect.
        """
        a = self.a.copy()
        for _ in range(self.integrator_order()):
            a = divide_by_one_minus_z(a)
        return a

    # --------------------------------------------------------- realisations
    def state_space(self, gain_at: str = "input"):
        """Minimal realisation ``(A, B, C, D)`` as numpy arrays, delay as a shift register.

        ``z^-1 B/A`` (order ``max(na, nb + 1)``) is realised in observer canonical
        form, followed by the remaining delay ``z^-(d-1)`` as a chain of unit delays;
        the order is ``max(na, nb + 1) + d - 1`` (4 for the endoscope axis).

        Parameters
        ----------
        gain_at : {"input", "output"}
            Where the factor ``gain = 1 + delta`` enters: the input matrix ``B`` or
            the output matrix ``C``.  The transfer function is the same; the
            location matters for quadratic-stability tests.
        """
        check_gain_at(gain_at)
        na, nb = self.a.size - 1, self.b.size - 1
        order = max(na, nb + 1)
        den = np.zeros(order + 1)
        den[: na + 1] = self.a
        num = np.zeros(order + 1)
        num[1 : nb + 2] = self.b
        Ar = np.zeros((order, order))
        Ar[:, 0] = -den[1:]
        Ar[: order - 1, 1:] = np.eye(order - 1)
        Br = num[1:].reshape(-1, 1)
        nd = self.d - 1
        nx = order + nd
        A = np.zeros((nx, nx))
        A[:order, :order] = Ar
        B = np.zeros((nx, 1))
        B[:order] = Br
        C = np.zeros((1, nx))
        if nd == 0:
            C[0, 0] = 1.0
        else:
            A[order, 0] = 1.0
            A[order + 1 :, order : nx - 1] = np.eye(nd - 1)
            C[0, nx - 1] = 1.0
        D = np.zeros((1, 1))
        if gain_at == "input":
            B = B * self.gain
        else:
            C = C * self.gain
        return A, B, C, D

    def to_ss(self, gain_at: str = "input"):
        """python-control ``StateSpace`` with ``dt = Ts`` (see :meth:`state_space`)."""
        import control

        A, B, C, D = self.state_space(gain_at)
        return control.ss(A, B, C, D, self.Ts, inputs="u", outputs="y", name=self.name)

    def to_tf(self):
        """python-control ``TransferFunction`` with ``dt = Ts`` (low order only).

        Both polynomials are multiplied by ``z^n``, ``n = max(na, nb + d)``, to give
        ``P(z) = gain * sum b_i z^(n-d-i) / sum a_i z^(n-i)``.  Safe for the plant itself
        (low order); the long PRC delays are never built this way.
        """
        import control

        nb, na = self.b.size - 1, self.a.size - 1
        order = max(na, nb + self.d)
        num = np.zeros(order + 1)
        num[self.d : self.d + nb + 1] = self.gain * self.b
        den = np.zeros(order + 1)
        den[: na + 1] = self.a
        return control.tf(np.trim_zeros(num, "f"), den, self.Ts)

    def frequency_response(self, omega):
        """``P(e^{j omega Ts})`` for angular frequencies ``omega`` in rad/s."""
        zinv = np.exp(-1j * np.asarray(omega, dtype=float) * self.Ts)
        return self.gain * zinv**self.d * np.polyval(self.b[::-1], zinv) / np.polyval(self.a[::-1], zinv)


def _vanishes_at_one(p: np.ndarray) -> bool:
    """``p(1) = 0`` to rounding (relative to the size of the coefficients)."""
    return abs(float(np.sum(p))) <= 1e-12 * max(1.0, float(np.abs(p).sum()))


def divide_by_one_minus_z(p) -> np.ndarray:
    """Exact quotient of ``p(z^-1)`` by ``1 - z^-1``, for a polynomial with ``p(1) = 0``.

    Used wherever an integrator of the model cancels: the integrator order of a plant
    (:meth:`DiscretePlant.integrator_order`), the minimal PRC of (10) when ``A`` and
    ``1 - Q z^-N`` share the factor ``1 - z^-1`` (``Q(1) = 1``,
    :meth:`repswitch.prc.RepetitiveController.repetitive_tf`), and ``A / (1 - z^-1)`` of the
    predictive scheme (:mod:`repswitch.predictive.controller`).

    Parameters
    ----------
    p : array_like
        Coefficients in ascending powers of ``z^-1``, at least 2, with ``sum(p) = 0`` to
        rounding (relative ``1e-12``).

    Returns
    -------
    ndarray
        The ``len(p) - 1`` coefficients of ``p / (1 - z^-1)``: the cumulative sums of ``p``
        (the division's remainder is the total sum, which vanishes).

    Raises
    ------
    ValueError
        ``p(1) != 0`` (``1 - z^-1`` is not a factor).
    """
    p = np.asarray(p, dtype=float)
    q = np.cumsum(p)
    if not _vanishes_at_one(p):
        raise ValueError(f"polynomial does not vanish at z = 1 (p(1) = {q[-1]:.3g})")
    return q[:-1]


def endoscope_axis(Ts: float = ENDOSCOPE_TS, delta: float = 0.0) -> DiscretePlant:
    """One decoupled image axis of the endoscope, ``P̂ = Ts z^-4 / (1 - z^-1)`` (eq. (12)-(13)).

    Velocity-controlled joint (integrator) seen through a camera with a 3-frame
    acquisition/processing delay; ``B = Ts``, ``A = 1 - z^-1``, ``d = 4``.
    With ``delta != 0`` returns the gain-error copy ``(1 + delta) P̂`` (eq. (21)).
    """
    plant = DiscretePlant(b=[Ts], a=[1.0, -1.0], d=4, Ts=Ts, name="P_hat")
    return plant.with_gain_error(delta) if delta else plant
