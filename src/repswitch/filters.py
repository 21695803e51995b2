"""Zero-phase symmetric FIR filters ``Q(z, z^-1)`` for the robust PRC (paper §II-A).

``Q(z, z^-1) = q_0 + sum_{i=1}^{m} q_i (z^i + z^-i)`` has a real, even frequency
response (zero phase).  It is non-causal by ``m`` samples; inside the PRC it always
multiplies the period delay ``z^-N``, so ``Q z^-N = z^-(N-m) Q_c(z^-1)`` with the
causal ``Q_c(z^-1) = z^-m Q(z, z^-1)`` is realisable as soon as ``N >= m``.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

__all__ = ["ZeroPhaseFIR", "paper_q", "unit_q"]


@dataclass(frozen=True)
class ZeroPhaseFIR:
    """Symmetric FIR ``Q(z, z^-1)`` given by its ``2m + 1`` taps.

    Parameters
    ----------
    taps : array_like
        Coefficients of ``z^m, ..., z^0, ..., z^-m`` (odd length, symmetric).

    Raises
    ------
    ValueError
        If the length is even, the taps are not symmetric or not finite.
    """

    taps: np.ndarray

    def __post_init__(self):
        taps = np.atleast_1d(np.asarray(self.taps, dtype=float))
        if taps.ndim != 1 or taps.size % 2 == 0:
            raise ValueError(f"Q taps must be a 1-D sequence of odd length 2m+1, got {taps.size} taps")
        if not np.all(np.isfinite(taps)):
            raise ValueError("Q taps must be finite")
        if not np.allclose(taps, taps[::-1], rtol=0, atol=1e-12 * max(1.0, np.abs(taps).max())):
            raise ValueError(
                "Q taps must be symmetric (q_i = q_-i) for a zero-phase filter, got " f"{taps.tolist()}"
            )
        object.__setattr__(self, "taps", 0.5 * (taps + taps[::-1]))

    @property
    def m(self) -> int:
        """Half-length: ``Q`` is non-causal by ``m`` samples (the delay that makes it causal)."""
        return (self.taps.size - 1) // 2

    @property
    def causal_taps(self) -> np.ndarray:
        """Coefficients of ``Q_c(z^-1) = z^-m Q(z, z^-1)`` in ascending powers of ``z^-1``."""
        return self.taps.copy()

    @property
    def dc_gain(self) -> float:
        """``Q(1) = sum of the taps``; 1 for exact cancellation of periodic disturbances."""
        return float(self.taps.sum())

    def frequency_response(self, omega_d):
        """Real response ``Q(e^{j w}) = q_0 + 2 sum q_i cos(i w)`` at normalised ``w`` (rad/sample)."""
        w = np.asarray(omega_d, dtype=float)
        i = np.arange(1, self.m + 1)
        q0 = self.taps[self.m]
        qi = self.taps[self.m + 1 :]
        return q0 + 2.0 * np.cos(np.multiply.outer(w, i)) @ qi

    def max_gain(self, n: int = 4097) -> float:
        """``max_w |Q(e^{jw})|`` on a dense grid of ``[0, pi]`` (small-gain bound, §II-A)."""
        return float(np.max(np.abs(self.frequency_response(np.linspace(0, np.pi, n)))))

    def check_peak_gain(self, tol: float = 1e-9) -> None:
        """Warn when ``max |Q(e^{jw})| > 1``: the PRC's characteristic factor is ``1 + delta Q z^-N``
        and ``|delta| max |Q| < 1`` (§II-A) then covers less than ``delta in (-1, 1)``."""
        peak = self.max_gain()
        if peak > 1.0 + tol:
            warnings.warn(
                f"Q has peak gain {peak:.6g} > 1: the sufficient condition |delta| max|Q| < 1 of the PRC "
                f"(§II-A) holds only for |delta| < {1.0 / peak:.4g}, not for every delta in (-1, 1)",
                UserWarning,
                stacklevel=3,
            )

    def check_dc_gain(self, tol: float = 1e-12) -> None:
        """Warn when ``Q(1) != 1``: exact cancellation at ``z = 1`` is then lost."""
        if abs(self.dc_gain - 1.0) > tol:
            warnings.warn(
                f"Q has DC gain {self.dc_gain:.6g} != 1: modified repetitive control, exact "
                "cancellation of the periodic disturbance (and of 1 - z^-1) is lost",
                UserWarning,
                stacklevel=3,
            )


def paper_q() -> ZeroPhaseFIR:
    """The paper's ``Q = 0.01(z^-3 + z^3) + 0.075(z^-2 + z^2) + 0.24(z^-1 + z) + 0.35`` (DC gain 1)."""
    return ZeroPhaseFIR([0.01, 0.075, 0.24, 0.35, 0.24, 0.075, 0.01])


def unit_q() -> ZeroPhaseFIR:
    """``Q = 1``: the prototype repetitive controller of eq. (2)."""
    return ZeroPhaseFIR([1.0])
