"""Recursive least-squares autoregressive predictor of the disturbance, ``h`` samples ahead.

Direct multi-step regression on increments: the predicted change over the horizon is

    c[k] = theta' phi[k],     phi_j[k] = d̂[k] - d̂[k - l_j] = v[k] + ... + v[k - l_j + 1],

the changes of the disturbance estimate over the last ``l_j`` samples, for a set of lags
``l_1 < ... < l_n`` given in seconds (default multi-scale, :data:`LAGS_S`, 0.04 s to 5 s: from
the last increment to the last breath; 1 to 125 samples at 25 Hz, 1 to 50 at 10 Hz).  Given the period ``N``, one more
regressor is the period memory of the PRC: ``phi_m[k] = sum_j q_j (d̂[k] - d̂[k - N + h - j])``,
whose coefficient ``-1`` (all others 0) is exactly the prediction ``Q z^-(N-h) d̂`` of the
PRC.  The fit then weighs the period memory against the short-horizon terms online: close to
the PRC on periodic motion, close to the plain AR when the cycle length jitters.  The
parameters are learnt online from the pairs
``(phi[k-h], d̂[k] - d̂[k-h])`` by
recursive least squares with exponential forgetting ``lam = 1 - Ts / memory`` (``memory`` in
seconds, default :data:`MEMORY_S`: a few breaths whatever the sampling rate), so the model
follows the breath-to-breath changes of real breathing.  On increments
``F(1) = 1`` exactly: a constant offset (a held push, a baseline drift) is predicted exactly.

Weighted fit.  What the loop leaves in the image is not the prediction error ``eps`` itself but
``S eps`` with ``S = 1 / (1 + P̂ C)`` the sensitivity of the feedback loop (at ``delta = 0``,
``Yd = S (D - z^-d p)``): ``S`` is small at the breathing frequency and near 1 above.  With
``weight = (num, den)`` of ``S`` the fit minimises ``sum lam^(k-i) (S eps)[i]^2``: the targets
and every regressor are filtered by ``S`` before the update (a linear predictor's error filtered
by an LTI ``S`` is the error of the filtered regression).  The prediction itself is unchanged.

Bounded adaptation (what keeps the frozen loop certifiable and the adaptation from winding up):
with a :class:`~repswitch.predictive.predictors.bound.FeedbackBound` the parameters used for prediction,
``RLSPredictor.theta_used``, are the learnt ones where they keep ``Re T_F`` in the bound's strip
on its grid (on at least 8 frequencies per tap), and otherwise their projection onto the strip in
the fit's own metric ``P^-1`` (:meth:`~repswitch.predictive.predictors.bound.FeedbackBound.projector`:
the best parameters of the same weighted least-squares cost that satisfy the bound, rather than
the learnt ones shrunk towards the hold predictor, which would give up the directions the data
determine well together with those that break the bound), re-evaluated after every update; so
every frozen snapshot in use is stable, up to the grid, for every constant gain error in the
bound's interval (each one certified exactly on request:
:func:`repswitch.predictive.closedloop.certified_interval`).

Safeguards of the update: ``theta`` is projected onto the ball ``||theta - theta0||_2 <= radius`` after every update, the
covariance trace is capped (no blow-up when the data stop exciting), a pair whose regressor energy
``phi' P phi`` exceeds :data:`MAX_ENERGY` ``lam`` is not learnt from (a regressor far larger than those
learnt from: the update's rounding along ``phi`` would exceed its size there and leave ``P`` indefinite,
its gain unbounded), and a sample is learnt from only after ``clean`` consecutive samples were learnt
from (``learn=True``: the switching law keeps non-periodic events out of what is learnt).

Events.  Nor does an event enter the regressors: the history they are built from stores, for an
event sample, the increment expected from the period memory, ``w = lam sum_j q_j w[k - N - j]``
(0 without a period), not the measured one; so a push is neither extrapolated nor repeated
when it leaves the longest lag or comes round again one period later.  A sample ``v[j]`` is
committed to that history ``D`` samples after it is measured (``commit_delay``, default
:data:`COMMIT_DELAY_S`), as an event sample if the switch was closed at any of ``j, ..., j + D``.
The law's statistic sums the last ``w`` increments (:class:`~repswitch.predictive.eventswitch.EventSwitch`,
default ``w = d = h``), so when it crosses its threshold the event may have begun ``w - 1`` or
more samples earlier (a push's slow start): those samples, which a commitment at once would store
measured (a partial step, echoed at every lag and one period later), are replaced too, and so
is every sample up to the switch's opening, its hold included (the tail of a push, below the
threshold, is part of the event the law decided).

The ``D`` newest samples enter the regressors
as measured: through an irregular breath the prediction follows what the breath does (its rise,
its turn).  The
level of the prediction, ``p = d̂[k] + c[k]``, still follows the
measurement, so a push is cancelled ``h`` samples after it is seen.  The two frozen modes differ
by what is committed, ``w[k-D] = v[k-D]`` or ``lam sum_j q_j w[k - D - N - j]`` (the event mode
wherever the switch was closed in the last ``D + 1`` samples): a rank-one change;
``lam < 1`` keeps the event mode strictly stable.  Cost: ``O(n L)`` per sample (``L`` the longest lag).
"""
from __future__ import annotations

import math

import numpy as np

from scipy import signal

from ..._validate import check_finite, check_int, check_positive
from ...filters import ZeroPhaseFIR, paper_q
from ...robustness.linalg import sym
from .base import ChangePredictor, LinearPredictor
from .bound import FeedbackBound
from .memory import EVENT_DECAY

__all__ = ["RLSPredictor", "RLSBatch", "LAGS_S", "MEMORY_S", "COMMIT_DELAY_S", "MAX_ENERGY", "lags_in_samples"]

#: Default lags of the regressors, s (from one sample at 25 Hz to one breath).
LAGS_S = (0.04, 0.08, 0.16, 0.32, 0.64, 1.28, 2.56, 5.0)
#: Default memory of the forgetting, s (``lam = 1 - Ts / memory``: 0.999 at 25 Hz).
MEMORY_S = 40.0
#: Default delay, s, between the measurement of an increment and its commitment to the long memory:
#: the event law's hold (:class:`~repswitch.predictive.eventswitch.EventSwitch`, 10 samples at 25 Hz),
#: longer than its detection latency (its window of 4 samples and a push's slow start), so that an
#: event is detected before its first increment is committed.
COMMIT_DELAY_S = 0.4
#: Largest regressor energy ``phi' P phi`` (in units of ``lam``) an update is made with: the update
#: subtracts from ``P`` along ``phi`` a term of that size to leave about ``lam``, so beyond ``1 / eps``
#: (here ``1e12``, a margin of 4000) its rounding would exceed what is left.
MAX_ENERGY = 1e12


def lags_in_samples(lags, Ts: float) -> tuple:
    """Lags given in seconds as samples at ``Ts``: ``round(l / Ts)``, at least 1, duplicates merged.

    Raises
    ------
    ValueError
        ``lags`` not a non-empty, strictly increasing sequence of positive finite seconds.
    """
    try:
        lags = tuple(check_positive(l, "lags") for l in lags)
    except TypeError:
        raise ValueError(f"lags must be a sequence of seconds > 0, got {lags!r}") from None
    if not lags or any(b <= a for a, b in zip(lags, lags[1:])):
        raise ValueError(f"lags must be a non-empty, strictly increasing sequence of seconds > 0, got {lags}")
    return tuple(dict.fromkeys(max(1, int(round(l / Ts))) for l in lags))


def _check_weight(weight):
    try:
        num, den = (np.atleast_1d(np.asarray(w, dtype=float)) for w in weight)
    except (TypeError, ValueError):
        raise ValueError(f"weight must be (num, den) coefficient arrays, got {weight!r}") from None
    if num.ndim != 1 or den.ndim != 1 or not num.size or not den.size or den[0] != 1.0 \
            or not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        raise ValueError("weight must be (num, den) finite 1-D coefficient arrays with den[0] = 1")
    if den.size > 1 and np.max(np.abs(np.roots(den))) >= 1.0:
        raise ValueError("the weighting filter must be stable (roots of den inside the unit circle)")
    return num, den


class RLSPredictor(ChangePredictor):
    """Online least-squares AR predictor on increments (see the module docstring).

    Needs increments (:attr:`~repswitch.predictive.predictors.base.Predictor.needs_increments`): on a
    level ``x`` its regressors would be the sums of ``l_j`` samples of ``x``, so a constant level
    ``mu`` makes them ``l_j mu``, and a parameter update of ``epsilon`` moves the predicted change
    ``c`` by ``l_j mu epsilon`` at once: an impulse of ``p̃ = v + c[k] - c[k-1]``, which ``P̂^-1``
    amplifies.

    Parameters
    ----------
    horizon : int
        ``h``, samples ahead.
    lags : sequence of float
        ``l_j`` in s, strictly increasing, > 0 (default :data:`LAGS_S`); as samples at ``Ts``
        (:func:`lags_in_samples`).
    period : int, optional
        ``N`` (samples): adds the period-memory regressor (``N >= m + h``).
    q : ZeroPhaseFIR, optional
        ``Q`` of the period-memory regressor (default the paper's).
    memory : float
        Memory of the exponential forgetting, s (default :data:`MEMORY_S`); the forgetting factor
        is ``lam = 1 - Ts / memory``; ``math.inf``: no forgetting.
    Ts : float
        Sampling period, s (default 0.04, the endoscope axis at 25 Hz).
    p0 : float
        Initial covariance ``P = p0 I`` (> 0).
    radius : float
        Projection radius of ``theta`` around ``theta0`` (> 0).
    theta0 : array_like, optional
        Initial parameters and centre of the projection ball (default 0, "no change expected";
        with ``period``, the PRC: coefficient ``-1`` on the period-memory regressor).
    max_trace : float
        Cap on ``trace(P)``.
    weight : (array_like, array_like), optional
        ``(num, den)`` in powers of ``z^-1`` of the weighting filter of the fit (``den[0] = 1``),
        e.g. the loop's sensitivity (:func:`repswitch.predictive.predictors.sensitivity`).
    bound : FeedbackBound, optional
        Projection of the predictor used (see the module docstring).
    event_decay : float
        ``lam`` in ``[0, 1)``, the scale of the period memory's expectation stored for an event.
    clean : int, optional
        A pair is learnt from only after ``clean`` consecutive learnt samples (default ``2 h``:
        the target window and the shortest regressors; the long regressors may still hold an
        old event, which the fit then sees only as one more slow change).
    commit_delay : float
        Time between the measurement of an increment and its commitment to the history, s (>= 0,
        default :data:`COMMIT_DELAY_S`); ``D = round(commit_delay / Ts)`` samples; an event sample
        if the switch was closed at any time in between (module docstring).
    """

    needs_increments = True

    @property
    def period_samples(self) -> int | None:
        """``period``, the period of the period-memory regressor (``None`` without it)."""
        return self.period

    def __init__(self, horizon: int, lags=LAGS_S, period: int | None = None, q=None,
                 memory: float = MEMORY_S, Ts: float = 0.04, p0: float = 1.0,
                 radius: float = 20.0, theta0=None, max_trace: float = 1e3, weight=None,
                 bound: FeedbackBound | None = None, event_decay: float = EVENT_DECAY,
                 clean: int | None = None, commit_delay: float = COMMIT_DELAY_S):
        super().__init__(horizon)
        self.Ts = check_positive(Ts, "Ts")
        lags = lags_in_samples(lags, self.Ts)
        self.lags = np.array(lags)
        self.period = None if period is None else check_int(period, "period", minimum=1)
        rows = [np.r_[np.zeros(l - 1), 1.0, np.zeros(lags[-1] - l)] for l in lags]   # phi = W cs, cs_i = d̂[k] - d̂[k-1-i]
        if self.period is None and q is not None:
            raise ValueError("q is the filter of the period-memory regressor: give the period too")
        if self.period is not None:
            self.q = paper_q() if q is None else q
            if not isinstance(self.q, ZeroPhaseFIR):
                raise ValueError(f"q must be a ZeroPhaseFIR, got {type(self.q).__name__}")
            m, h = self.q.m, self.horizon
            if self.period < m + h + 1:
                raise ValueError(f"period must be >= m + h + 1 = {m + h + 1} samples, got {self.period}")
            L = max(lags[-1], self.period - h + m)
            rows = [np.r_[r, np.zeros(L - r.size)] for r in rows]
            mem = np.zeros(L)
            mem[self.period - h - m - 1:self.period - h + m] = self.q.taps
            rows.append(mem)
        self._W = np.array(rows)
        self._L = self._W.shape[1]
        self.order = self._W.shape[0]
        if not (isinstance(memory, float) and memory == math.inf):
            memory = check_positive(memory, "memory")
            if memory <= self.Ts:
                raise ValueError(f"memory must be > Ts = {self.Ts:g} s (a forgetting factor in (0, 1]), got {memory:g} s")
        self.memory = memory
        self.lam = 1.0 - self.Ts / memory
        self.p0 = check_positive(p0, "p0")
        self.radius = check_positive(radius, "radius")
        self.max_trace = check_positive(max_trace, "max_trace")
        self.weight = None if weight is None else _check_weight(weight)
        if bound is not None and not isinstance(bound, FeedbackBound):
            raise ValueError(f"bound must be a FeedbackBound, got {type(bound).__name__}")
        self.bound = bound
        if bound is not None:                       # Re T_F = T0 + R theta: checked after every update
            self._bound_T0, self._bound_R = bound.real_map(self._taps_matrix())
            self._project = bound.projector(self._bound_T0, self._bound_R)
            self._scale_of = self._project.scaler
        self._wb = self._wa = None
        if self.weight is not None and len(self.weight[1]) > 1:     # lfilter's IIR path, coefficients padded
            K = max(len(self.weight[0]), len(self.weight[1]))
            self._wb, self._wa = (np.r_[c, np.zeros(K - len(c))] for c in self.weight)
        self.event_decay = check_finite(event_decay, "event_decay")
        if not 0.0 <= self.event_decay < 1.0:
            raise ValueError(f"event_decay must lie in [0, 1), got {self.event_decay}")
        # expectation of an event increment: lam sum_j q_j w[k - N - j], read from the history w[k-1], ...
        self._expect = np.zeros(0 if self.period is None else self.period + self.q.m)
        if self.period is not None:
            self._expect[self.period - self.q.m - 1:] = self.event_decay * self.q.taps
        self.clean = 2 * self.horizon if clean is None else check_int(clean, "clean", minimum=self.horizon)
        commit_delay = check_finite(commit_delay, "commit_delay")
        if commit_delay < 0:
            raise ValueError(f"commit_delay must be >= 0 s, got {commit_delay:g}")
        self.commit_delay = int(round(commit_delay / self.Ts))
        if theta0 is None:
            theta0 = np.zeros(self.order)
            if self.period is not None:
                theta0[-1] = -1.0
        theta0 = np.asarray(theta0, dtype=float)
        if theta0.shape != (self.order,) or not np.all(np.isfinite(theta0)):
            raise ValueError(f"theta0 must be {self.order} finite numbers, got shape {theta0.shape}")
        self.theta0 = theta0
        self.reset()

    def reset(self):
        super().reset()
        self._measured = 0                  # consecutive samples learnt from
        self._since_closed = self.commit_delay + 1      # samples since the switch was last closed (learn=False)
        self._seen = 0                      # samples since reset (no fit before the regressors are filled)
        self.theta = self.theta0.copy()
        self.P = self.p0 * np.eye(self.order)
        self._active = ()                   # the projection's last active set, where the next one starts
        self._bounded()
        # the history f[k], f[k-1], ...: measured increments for the D newest, committed ones w after
        self._v = np.zeros(max(self._L + self.horizon, self.commit_delay + 1 + self._expect.size))
        if self.weight is not None:
            self._zi = np.zeros((self.order + 1, max(len(self.weight[0]), len(self.weight[1])) - 1))
        # the regressors W cumsum(w[k], ..., w[k-L+1]) of the last h samples (ring, slot k mod h): the
        # regressors of the pair learnt from at k + h, the same numbers (same history, same arithmetic)
        self._phis = np.zeros((self.horizon, self.order))
        self.updates = 0

    def _bounded(self):
        """:attr:`theta_used` and :attr:`scale` for the current ``theta`` (module docstring)."""
        if self.bound is None:
            self.theta_used, self.scale = self.theta, 1.0
        else:
            self.theta_used, self.scale, self._active = self._project(self.theta, self.P, self._active)

    def _expected(self, hist):
        """The committed value of an event sample ``j``, from the history before it, ``hist = [w[j-1], w[j-2], ...]``."""
        n = self._expect.size
        return float(self._expect @ hist[:n]) if n else 0.0

    def change(self, v, learn):
        hist, D = self._v, self.commit_delay
        hist[1:] = hist[:-1]
        hist[0] = v
        self._since_closed = self._since_closed + 1 if learn else 0
        if self._since_closed <= D:                 # closed since v[k - D]: it is committed as an event sample
            hist[D] = self._expected(hist[D + 1:])
        self._measured = self._measured + 1 if learn else 0
        self._seen += 1
        h, L = self.horizon, self._L
        slot = self._seen % h
        if self._seen > L + h:
            # the pair (phi[k-h], d̂[k] - d̂[k-h]): phi[k-h] = W cumsum(w[k-h], ..., w[k-h-L+1]) was
            # computed h samples ago (below) from the same stored history
            pair = np.empty(self.order + 1)
            pair[:-1] = self._phis[slot]
            pair[-1] = hist[:h].sum()
            if self.weight is not None:             # filtered at every sample: no transient after a gap
                pair = self._weigh(pair)
            if learn and self.adapt and self._measured >= self.clean:
                self._update(pair[:-1], float(pair[-1]))
        phi = self._W @ np.cumsum(hist[:L])
        self._phis[slot] = phi
        return float(self.theta_used @ phi)

    def _weigh(self, x):
        """One sample of ``scipy.signal.lfilter(*weight, x[:, None], axis=1, zi=self._zi)`` on every
        channel of ``x``, without its per-call overhead: the same transposed direct form II, in the
        same order of operations (``y = z0 + b0 x``, ``z_i = (z_{i+1} + x b_{i+1}) - y a_{i+1}``,
        ``z_last = x b_last - y a_last``), so the same numbers."""
        wb, wa = self._wb, self._wa
        if wb is None:                              # an FIR weight: scipy's own path
            y, self._zi = signal.lfilter(*self.weight, x[:, None], axis=1, zi=self._zi)
            return y[:, 0]
        z = self._zi
        y = z[:, 0] + wb[0] * x
        zn = np.empty_like(z)
        zn[:, :-1] = (z[:, 1:] + x[:, None] * wb[1:-1]) - y[:, None] * wa[1:-1]
        zn[:, -1] = x * wb[-1] - y * wa[-1]
        self._zi = zn
        return y

    def _update(self, phi, target):
        Pphi = self.P @ phi
        q = phi @ Pphi
        if not q <= MAX_ENERGY * self.lam:      # beyond what the update resolves (module docstring): not learnt
            return
        gain = Pphi / (self.lam + q)
        self.theta = self.theta + gain * (target - self.theta @ phi)
        P = (self.P - gain[:, None] * Pphi) / self.lam          # np.outer(gain, Pphi), as a broadcast
        P = sym(P)
        tr = P.trace()
        if tr > self.max_trace:
            P *= self.max_trace / tr
        self.P = P
        dev = self.theta - self.theta0
        norm = math.sqrt(dev.dot(dev))                           # np.linalg.norm of a vector
        if norm > self.radius:
            self.theta = self.theta0 + dev * (self.radius / norm)
        self._bounded()
        self.updates += 1

    def _taps_matrix(self) -> np.ndarray:
        """``M`` with taps ``g = M theta``: ``g_i = sum_{l >= i} (W' theta)_l``."""
        return np.cumsum(self._W.T[::-1], axis=0)[::-1]

    def _taps(self, theta):
        return self._taps_matrix() @ theta

    def fir(self) -> np.ndarray:
        """Taps of the frozen ``c = G(z^-1) f`` on the history (as used): ``g_i = sum_{l >= i} (W' theta_used)_l``."""
        return self._taps(self.theta_used)

    def frozen(self, event=False):
        """State ``x = [f[k-1], ..., f[k-n]; c[k-1]]`` in both modes, ``f`` the history (module
        docstring): ``f[k] = v``, and ``f[k-D]`` is ``v[k-D]`` (learnt) or ``lam Q z^-N`` of the
        committed history (event: the switch closed at any of the last ``D + 1`` samples);
        ``c = G f``, ``p̃ = v + c - c[k-1]``."""
        g = self.fir()
        D, ne = self.commit_delay, self._expect.size
        n = max(g.size - 1, D + max(ne, 1))
        # the history after the step, f[k-i] = M[i] . x + b[i] v (i = 0..n-1)
        M = np.zeros((n, n))
        b = np.zeros(n)
        M[1:, :n - 1] = np.eye(n - 1)
        b[0] = 1.0
        if event:
            M[D] = 0.0
            b[D] = 0.0
            M[D, D:D + ne] = self._expect
        taps = np.zeros(n)
        taps[:min(g.size, n)] = g[:n]
        gx, gv = taps @ M, taps @ b                               # c = gx . x + gv v
        if g.size > n:                                            # f[k-n] = x[n-1]
            gx[n - 1] += g[n]
        A = np.zeros((n + 1, n + 1))
        A[:n, :n] = M
        A[n, :n] = gx
        B = np.zeros((n + 1, 1))
        B[:n, 0] = b
        B[n, 0] = gv
        C = np.r_[gx, -1.0].reshape(1, -1)
        Dm = np.array([[1.0 + gv]])
        return LinearPredictor(self.horizon, A, B, C, Dm, name=f"RLS-AR (frozen{', event' if event else ''})")

    def batch(self, size: int) -> "RLSBatch":
        """``size`` fresh runs of this predictor stepped together (:class:`RLSBatch`)."""
        return RLSBatch(self, size)

    def describe(self):
        return dict(super().describe(), Ts=self.Ts, lags=self.lags.tolist(), lags_s=(self.lags * self.Ts).tolist(),
                    period=self.period, memory_s=self.memory, lam=self.lam, p0=self.p0, radius=self.radius,
                    max_trace=self.max_trace, clean=self.clean, commit_delay=self.commit_delay,
                    event_decay=self.event_decay,
                    weight=None if self.weight is None else [w.tolist() for w in self.weight],
                    bound=None if self.bound is None else [self.bound.delta_min, self.bound.delta_max],
                    scale=self.scale)


class RLSBatch:
    """``B`` independent runs of one :class:`RLSPredictor` configuration, stepped together.

    Row ``i`` of every array is one run; ``step(v, learn)`` takes and returns ``(B,)`` arrays and
    gives, row by row, the numbers :meth:`RLSPredictor.step` gives for that run alone (the same
    operations in the same order; each matrix product is the same BLAS call per row), at a
    fraction of the cost per run: the per-sample work of a predictor is a few dozen small numpy
    operations, whose overhead a batch shares.  ``rows``: the runs still alive (the others are
    not checked for finite parameters).  Built fresh (as after :meth:`RLSPredictor.reset`) by
    :meth:`RLSPredictor.batch`.
    """

    def __init__(self, pred: RLSPredictor, size: int):
        self.p, self.size = pred, check_int(size, "size", minimum=1)
        B, n = self.size, pred.order
        self.horizon = pred.horizon
        self._c_prev = np.zeros(B)
        self._measured = np.zeros(B, dtype=int)
        self._since_closed = np.full(B, pred.commit_delay + 1)
        self._seen = 0
        self.theta = np.tile(pred.theta0, (B, 1))
        self.P = np.tile(pred.p0 * np.eye(n), (B, 1, 1))
        used, t, active = (pred.theta0, 1.0, ()) if pred.bound is None else pred._project(pred.theta0, pred.p0 * np.eye(n))
        self.theta_used, self.scale = np.tile(used, (B, 1)), np.full(B, t)       # RLSPredictor.reset's
        self._active = [active] * B
        self._v = np.zeros((B, pred._v.size))
        if pred.weight is not None:
            self._zi = np.zeros((B, n + 1, max(len(pred.weight[0]), len(pred.weight[1])) - 1))
        self._phis = np.zeros((pred.horizon, B, n))
        self.updates = np.zeros(B, dtype=int)
        self.rows = np.ones(B, dtype=bool)

    def _weigh(self, x):
        p = self.p
        wb, wa = p._wb, p._wa
        if wb is None:
            y, self._zi = signal.lfilter(*p.weight, x[:, :, None], axis=2, zi=self._zi)
            return y[:, :, 0]
        z = self._zi
        y = z[:, :, 0] + wb[0] * x
        zn = np.empty_like(z)
        zn[:, :, :-1] = (z[:, :, 1:] + x[:, :, None] * wb[1:-1]) - y[:, :, None] * wa[1:-1]
        zn[:, :, -1] = x * wb[-1] - y * wa[-1]
        self._zi = zn
        return y

    def step(self, v, learn):
        """``p̃`` of every run for ``v`` (``(B,)``) and ``learn`` (``(B,)`` booleans)."""
        p = self.p
        v = np.asarray(v, dtype=float)
        learn = np.asarray(learn, dtype=bool)
        hist, D = self._v, p.commit_delay
        hist[:, 1:] = hist[:, :-1]
        hist[:, 0] = v
        self._since_closed = np.where(learn, self._since_closed + 1, 0)
        event = self._since_closed <= D
        if event.any():
            n = p._expect.size
            expected = (hist[:, None, D + 1:D + 1 + n] @ p._expect[:, None])[:, 0, 0] if n else np.zeros(self.size)
            hist[:, D] = np.where(event, expected, hist[:, D])
        self._measured = np.where(learn, self._measured + 1, 0)
        self._seen += 1
        h, L = p.horizon, p._L
        slot = self._seen % h
        if self._seen > L + h:
            pair = np.empty((self.size, p.order + 1))
            pair[:, :-1] = self._phis[slot]
            pair[:, -1] = hist[:, :h].sum(axis=1)
            if p.weight is not None:
                pair = self._weigh(pair)
            upd = learn & (self._measured >= p.clean) if p.adapt else np.zeros(self.size, dtype=bool)
            if upd.any():
                self._update(pair[:, :-1], pair[:, -1], upd)
        phi = (p._W @ np.cumsum(hist[:, :L], axis=1)[:, :, None])[:, :, 0]
        self._phis[slot] = phi
        c = (self.theta_used[:, None, :] @ phi[:, :, None])[:, 0, 0]
        out = v + c - self._c_prev
        self._c_prev = c
        return out

    def _update(self, phi, target, upd):
        p = self.p
        Pphi = (self.P @ phi[:, :, None])[:, :, 0]
        q = (phi[:, None, :] @ Pphi[:, :, None])[:, 0, 0]
        resolved = q <= MAX_ENERGY * p.lam      # as RLSPredictor._update: the other runs do not learn
        if not resolved.all():
            upd = upd & resolved
            if not upd.any():
                return
            phi, target = np.where(resolved[:, None], phi, 0.0), np.where(resolved, target, 0.0)
            Pphi, q = np.where(resolved[:, None], Pphi, 0.0), np.where(resolved, q, 0.0)
        gain = Pphi / (p.lam + q)[:, None]
        theta = self.theta + gain * (target - (self.theta[:, None, :] @ phi[:, :, None])[:, 0, 0])[:, None]
        P = (self.P - gain[:, :, None] * Pphi[:, None, :]) / p.lam
        P = sym(P)
        tr = P.trace(axis1=1, axis2=2)
        big = tr > p.max_trace
        if big.any():
            P = np.where(big[:, None, None], P * (p.max_trace / np.where(big, tr, 1.0))[:, None, None], P)
        dev = theta - p.theta0
        norm = np.sqrt((dev[:, None, :] @ dev[:, :, None])[:, 0, 0])
        out = norm > p.radius
        if out.any():
            theta = np.where(out[:, None], p.theta0 + dev * (p.radius / np.where(out, norm, 1.0))[:, None], theta)
        if upd.all():
            self.theta, self.P = theta, P
        else:
            m = upd[:, None]
            self.theta = np.where(m, theta, self.theta)
            self.P = np.where(m[:, :, None], P, self.P)
        if p.bound is None:
            self.theta_used = self.theta
        else:                                       # RLSPredictor._bounded, row by row where the bound acts
            t = p._scale_of.many(self.theta, self.rows & upd)
            used, scale = np.where(upd[:, None], self.theta, self.theta_used), np.where(upd, t, self.scale)
            for i in np.flatnonzero(upd):
                if t[i] < 1.0:
                    used[i], scale[i], self._active[i] = p._project(self.theta[i], self.P[i], self._active[i], t[i])
                else:
                    self._active[i] = ()
            self.theta_used, self.scale = used, scale
        self.updates = self.updates + upd
