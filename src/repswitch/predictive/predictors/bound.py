"""A bound on the predictor that keeps every frozen snapshot of the loop robust to the gain error.

With the predictor frozen, ``p̃ = F v``, the switch-open loop has the characteristic factor
``1 + (1 + delta) P̂ C + delta F z^-d`` (:mod:`repswitch.predictive.controller`), i.e.
``(1 + P̂ C) (1 + delta T_F)`` with

    T_F = (P̂ C + F z^-d) / (1 + P̂ C).

The nominal loop (``delta = 0``) is stable; as a *real* ``delta`` grows from 0, a root reaches the
unit circle only where ``1 + delta T_F(e^jw) = 0``, i.e. where ``T_F`` is real and equal to
``-1 / delta``.  So if ``-1 / delta_max < Re T_F(e^jw) < 1 / |delta_min|`` at every frequency
(a vertical strip, a convex set) the frozen loop is stable for every constant
``delta in [delta_min, delta_max]``.

For a change predictor ``F = 1 + (1 - z^-1) G`` the map
``G -> T_F`` is affine, ``T_F = T_0 + T_1(G)``, with ``T_0`` the "hold" predictor ``F = 1``.
:meth:`FeedbackBound.scale` returns the largest ``t`` in ``[0, 1]`` that keeps
``T_0 + t T_1(G)`` in the strip shrunk by ``1 - slack`` on a frequency grid: scaling the learnt
``G`` by ``t`` is a projection onto a convex set along the segment to the hold predictor.
:meth:`FeedbackBound.projector` projects instead in the metric of a least-squares fit,
``argmin (x - theta)' P^-1 (x - theta)`` over the strip (the constrained optimum of the fit whose
covariance is ``P``, which keeps the directions the data determine and gives up the others), and
scales the result as above only to absorb the solver's tolerance.  The
grid only shapes the predictor; a snapshot's stability (also under switching and a time-varying
``delta``) is certified exactly by the multiplier test of :mod:`repswitch.robustness.quadratic.kyp` on the
frozen loop's state space.
"""
from __future__ import annotations

import numpy as np

from ..._validate import check_finite, check_int, check_signal

__all__ = ["FeedbackBound", "sensitivity"]


def sensitivity(model, C):
    """``(num, den)`` in powers of ``z^-1`` of ``S = 1 / (1 + P̂ C) = A Dc / (A Dc + z^-d B Nc)``.

    The weighting of the RLS fit (:class:`~repswitch.predictive.predictors.rls.RLSPredictor`): at ``delta = 0`` the image error
    is ``S`` times the prediction error.
    """
    num, den = _loop_polynomials(model, C)
    return num / den[0], den / den[0]


def _loop_polynomials(model, C):
    """``(A Dc, A Dc + z^-d B Nc)``; raises unless the nominal loop ``1 / (1 + P̂ C)`` is stable."""
    from ...plants import DiscretePlant
    from ...schemes import lti_zinv

    if not isinstance(model, DiscretePlant):
        raise ValueError(f"model must be a DiscretePlant, got {type(model).__name__}")
    nc, dc = lti_zinv(C, model.Ts, "C")
    num = np.convolve(model.a, dc)
    other = np.convolve(np.r_[np.zeros(model.d), model.b], nc)
    den = np.zeros(max(num.size, other.size))
    den[:num.size] += num
    den[:other.size] += other
    roots = np.roots(den) if den.size > 1 else np.array([])
    if roots.size and np.max(np.abs(roots)) >= 1.0:
        raise ValueError(f"the feedback loop with C = {C!r} is not stable (closed-loop pole of modulus "
                         f"{np.max(np.abs(roots)):.4f}); C must stabilise P̂ on its own")
    return num, den


class FeedbackBound:
    """Strip bound ``-1/delta_max < Re T_F < 1/|delta_min|`` for change predictors (module docstring).

    Parameters
    ----------
    model : DiscretePlant
        ``P̂``.
    C : float or discrete SISO LTI
        Feedback controller; the loop ``1 / (1 + P̂ C)`` must be stable.
    delta_min, delta_max : float
        Gain-error interval every frozen snapshot must stay stable in, ``-1 < delta_min < 0 <
        delta_max``.
    points : int
        Frequencies on ``(0, pi]`` per check, at least; a FIR of ``n`` taps is checked on at least
        ``8 n`` (its response cannot turn between grid points by more than the slack covers).
    slack : float
        Safety factor in ``[0, 0.5)``: the strip is shrunk to ``1 - slack`` of its width.
    """

    def __init__(self, model, C, delta_min: float = -0.4, delta_max: float = 0.4, points: int = 512,
                 slack: float = 0.05):
        _loop_polynomials(model, C)                                  # nominal stability, or a clear error
        self.model, self.C = model, C
        self.delta_min = check_finite(delta_min, "delta_min")
        self.delta_max = check_finite(delta_max, "delta_max")
        if not -1.0 < self.delta_min < 0.0 < self.delta_max:
            raise ValueError(f"the interval must satisfy -1 < delta_min < 0 < delta_max, got "
                             f"[{self.delta_min}, {self.delta_max}]")
        self.slack = check_finite(slack, "slack")
        if not 0.0 <= self.slack < 0.5:
            raise ValueError(f"slack must lie in [0, 0.5), got {self.slack}")
        self.points = check_int(points, "points", minimum=16)
        self.lower = -(1.0 - self.slack) / self.delta_max
        self.upper = (1.0 - self.slack) / -self.delta_min
        T0, _, _ = self._grid(self.points)
        if not (self.lower < T0.min() and T0.max() < self.upper):
            raise ValueError(f"[{self.delta_min}, {self.delta_max}] is out of reach for this loop: even the hold "
                             f"predictor has Re T_F in [{T0.min():.3f}, {T0.max():.3f}]")
        self._cache = {}

    def _grid(self, points):
        """``(Re T_0, T_1 per unit G, omega)`` on ``points`` frequencies of ``(0, pi]``."""
        from ...schemes import lti_zinv

        omega = np.linspace(np.pi / points, np.pi, points)
        zi = np.exp(-1j * omega)
        nc, dc = lti_zinv(self.C, self.model.Ts, "C")
        PC = self.model.frequency_response(omega / self.model.Ts) * np.polyval(nc[::-1], zi) / np.polyval(dc[::-1], zi)
        d = self.model.d
        return ((PC + zi ** d) / (1.0 + PC)).real, (1.0 - zi) * zi ** d / (1.0 + PC), omega

    def real_map(self, M) -> tuple[np.ndarray, np.ndarray]:
        """``(Re T_0, R)`` with ``Re T_F = Re T_0 + R theta`` for the taps ``g = M theta`` (``M``: taps x
        parameters), on a grid of ``max(points, 8 len(g))`` frequencies."""
        M = np.atleast_2d(np.asarray(M, dtype=float))
        if M.ndim != 2 or not np.all(np.isfinite(M)):
            raise ValueError("M must be a finite 2-D array (taps x parameters)")
        n = M.shape[0]
        T0, T1, omega = self._grid(max(self.points, 8 * n))
        k = np.arange(n)[None, :]
        re = np.cos(omega[:, None] * k) @ M                          # G(e^jw) = (cos - j sin) M theta
        im = -np.sin(omega[:, None] * k) @ M
        return T0, T1.real[:, None] * re - T1.imag[:, None] * im

    def scale_of(self, T0, r1) -> float:
        """Largest ``t`` in ``[0, 1]`` with ``lower <= T0 + t r1 <= upper`` at every grid point."""
        if not np.all(np.isfinite(r1)):
            raise ValueError("the predictor's parameters must be finite")
        with np.errstate(divide="ignore", invalid="ignore"):
            t_up = np.where(r1 > 0, (self.upper - T0) / r1, np.inf)
            t_lo = np.where(r1 < 0, (self.lower - T0) / r1, np.inf)
        return float(min(1.0, t_up.min(), t_lo.min()))

    def scaler(self, T0, R):
        """``theta -> scale_of(T0, R @ theta)``, the same number, for a predictor that calls it after
        every update: the strip's distances ``upper - T0`` and ``lower - T0`` are computed once."""
        return _Scaler(self.upper - np.asarray(T0, dtype=float), self.lower - np.asarray(T0, dtype=float),
                       np.asarray(R, dtype=float))

    def projector(self, T0, R):
        """``(theta, P, active=()) -> (x, t, active)``: the parameters nearest ``theta`` in the metric
        ``P^-1`` with ``lower <= T0 + R x <= upper`` on the grid, scaled by :meth:`scale_of`, and the
        active set it ended with, to start the next projection from (a dual active-set method)."""
        return _Projector(self.scaler(T0, R))

    def real_part(self, taps) -> np.ndarray:
        """``Re T_F(e^jw)`` on the grid for the change predictor ``G = sum taps[i] z^-i``."""
        taps = np.asarray(taps, dtype=float)
        T0, R = self.real_map(taps[:, None])
        return T0 + R[:, 0]

    def scale(self, taps) -> float:
        """Largest ``t`` in ``[0, 1]`` with ``lower <= Re(T_0 + t T_1(G)) <= upper`` on the grid."""
        taps = check_signal(taps, "taps")
        T0, R = self.real_map(taps[:, None])
        return self.scale_of(T0, R[:, 0])


class _Scaler:
    """:meth:`FeedbackBound.scale_of` for ``r1 = R @ theta`` with the strip distances precomputed.

    ``scale_of`` takes ``min(1, min_{r1 > 0} (upper - T0) / r1, min_{r1 < 0} (lower - T0) / r1)``.
    Where ``upper - T0 > 0 > lower - T0`` at every grid point (the hold predictor strictly inside
    the strip, checked here), the quotient that counts at a point is the larger of the two (the
    other one is negative, and they are ``±inf`` where ``r1 = 0``, which ``scale_of`` skips): one
    ``maximum`` of the same two quotients, hence the same minimum; otherwise ``scale_of``'s own
    formula is used.  Either way the number is the one ``scale_of`` returns.
    """

    __slots__ = ("up", "lo", "R", "inside")

    def __init__(self, up, lo, R):
        self.up, self.lo, self.R = up, lo, R
        self.inside = bool(np.all(up > 0) and np.all(lo < 0))

    def __call__(self, theta) -> float:
        return self.of_image(self.R @ theta)

    def of_image(self, r1) -> float:
        """:meth:`__call__` of the parameters whose image ``R @ theta`` is ``r1``."""
        if not np.isfinite(r1).all():
            raise ValueError("the predictor's parameters must be finite")
        with np.errstate(divide="ignore", invalid="ignore"):
            if not self.inside:                 # T0 on the strip's edge somewhere: scale_of's own formula
                t_up = np.where(r1 > 0, self.up / r1, np.inf)
                t_lo = np.where(r1 < 0, self.lo / r1, np.inf)
                return float(min(1.0, t_up.min(), t_lo.min()))
            t = np.maximum(self.up / r1, self.lo / r1)
        return float(min(1.0, t.min()))

    def many(self, thetas, rows=None) -> np.ndarray:
        """:meth:`__call__` of every row of ``thetas`` (``(B, n)``): the same numbers, row by row.

        ``rows``: the rows whose parameters must be finite (default all); the others (runs already
        given up) may hold anything and get whatever comes out.
        """
        r1 = (self.R @ thetas[:, :, None])[:, :, 0]       # one matrix-vector product per row, as __call__
        fin = np.isfinite(r1).all(axis=1)
        if not (fin if rows is None else fin[rows]).all():
            raise ValueError("the predictor's parameters must be finite")
        if not self.inside:
            with np.errstate(divide="ignore", invalid="ignore"):
                t_up = np.where(r1 > 0, self.up / r1, np.inf).min(axis=1)
                t_lo = np.where(r1 < 0, self.lo / r1, np.inf).min(axis=1)
            return np.minimum(1.0, np.minimum(t_up, t_lo))
        with np.errstate(divide="ignore"):
            t = np.maximum(self.up / r1, self.lo / r1)
        return np.minimum(1.0, t.min(axis=1))


class _Projector:
    """Projection of ``theta`` onto the strip polytope ``lo <= R x <= up`` (``lo = lower - T0``,
    ``up = upper - T0``) in the metric ``P^-1``: ``min (x - theta)' P^-1 (x - theta)``.

    Dual active set: starting from ``x = theta`` (or from the optimum on a given active set), the
    most violated grid constraint is added to the active set ``A x = b`` and ``x = theta - P A' lam``
    solves the equality-constrained problem (``A P A' lam = A theta - b``; with one constraint
    ``a``, ``lam = (a theta - b) / (a P a')``); a constraint whose multiplier turns negative is
    dropped.  A point of the strip whose active multipliers are all >= 0, where it ends, is the KKT
    point of a strictly convex problem, so its unique optimum, whatever the active set it started from.  A
    predictor re-projected after every update starts from the set the last projection ended with
    (``active``), which is almost always the final one: one small solve and one check.  With ``P``
    the covariance of a least-squares fit, ``x`` is the constrained optimum of that fit (its cost is
    ``(x - theta)' P^-1 (x - theta)`` up to a constant).  At most :attr:`MAX_ACTIVE` passes;
    whatever is left outside by the tolerance or the cap is absorbed by the final scaling towards
    the hold predictor (:meth:`FeedbackBound.scale_of`), so the result is always inside the strip
    on the grid.  Returns ``(x_scaled, t, active)``, ``active`` the final set as ``(row, sign)``
    pairs (``()`` where ``theta`` is inside).
    """

    #: Passes of the active-set loop (each adds one constraint).
    MAX_ACTIVE = 24
    #: A violation below this fraction of the strip's width counts as satisfied (the scaling absorbs it).
    TOLERANCE = 1e-9

    __slots__ = ("scaler", "tol")

    def __init__(self, scaler: _Scaler):
        self.scaler = scaler
        self.tol = self.TOLERANCE * float(np.min(scaler.up - scaler.lo))

    def _solve(self, theta, P, rows, signs, keep: int):
        """The optimum on the active set ``rows`` (constraints ``sign R[row] x <= b``), dropping the
        constraint of the most negative multiplier while more than ``keep`` are left: ``(x, rows, signs)``."""
        sc = self.scaler
        while rows:
            s = np.asarray(signs)
            A = s[:, None] * sc.R[rows]
            b = np.where(s > 0, sc.up[rows], -sc.lo[rows])
            PA = P @ A.T
            if len(rows) == 1:                          # closed form
                lam = (A[0] @ theta - b) / (A[0] @ PA[:, 0])
            else:
                lam = np.linalg.lstsq(A @ PA, A @ theta - b, rcond=1e-12)[0]
            if len(rows) <= keep or lam.min() >= 0.0:
                return theta - PA @ lam, rows, signs
            drop = int(np.argmin(lam))
            rows, signs = rows[:drop] + rows[drop + 1:], signs[:drop] + signs[drop + 1:]
        return theta, rows, signs

    def __call__(self, theta, P, active=(), t=None):
        """``(x, t, active)`` of the class docstring for ``theta`` and the covariance ``P``, starting from the
        active set ``active``; ``t``: ``scaler(theta)`` if already computed (a batch's :meth:`_Scaler.many`)."""
        sc = self.scaler
        t = sc(theta) if t is None else t
        if t >= 1.0:
            return theta, t, ()
        R, up, lo = sc.R, sc.up, sc.lo
        x, rows, signs = theta, [j for j, _ in active], [s for _, s in active]
        if rows:
            x, rows, signs = self._solve(theta, P, rows, signs, 0)
        r = None                                        # R @ x, while x is the last point checked
        for _ in range(self.MAX_ACTIVE):
            r = R @ x
            over, under = r - up, lo - r
            j_over, j_under = int(np.argmax(over)), int(np.argmax(under))
            j, sign = (j_over, 1.0) if over[j_over] >= under[j_under] else (j_under, -1.0)
            if max(over[j_over], under[j_under]) <= self.tol:
                break
            if j in rows:                               # no progress on an active constraint: stop
                break
            x, rows, signs = self._solve(theta, P, rows + [j], signs + [sign], 1)
            r = None
        t = sc(x) if r is None else sc.of_image(r)
        return t * x, t, tuple(zip(rows, signs))
