"""A switching law for real motion: events detected on the prediction residual, robust threshold.

The paper's law (:mod:`repswitch.switching`) closes the switch at a rising crossing of ``|S|``
over a fixed ``sigma`` and holds it for ``N`` samples.  On real breathing it is closed most of the
time (``sigma`` is set for white noise, breathing leaves a non-periodic residual of several px)
and it misses the release of a push (a second event while it is still closed).  This law keeps
the paper's idea — a non-periodic event must not be learnt by the predictor — and changes what
is measured and when:

* **Statistic.** ``S_w[k] = sum_{i<w} r̃[k - i]`` with ``r̃ = Δ Yd - Δ P̂ Uc`` the increment of the
  prediction residual (``-Δ E`` in the paper's notation): the change of the residual over the
  last ``w`` samples.  On increments a *held* push is invisible once it is held; only its
  transitions (push and release) are events.  White measurement noise ``n`` gives
  ``S_w = n[k] - n[k-w]``, of standard deviation ``sqrt(2) sigma_n`` whatever ``w``.
* **Threshold.** ``sigma[k] = max(kappa * s[k], sigma_floor)`` with ``s`` a robust scale
  (1.4826 × median absolute deviation) of ``S_w`` over the last ``scale_window`` samples at which
  the switch was open, re-estimated every ``update`` samples, and
  ``sigma_floor = kappa sqrt(2) noise_std``: the threshold follows the measured non-periodic
  level of breathing, not a noise model alone.  Until a first scale is known (``4 update``
  samples after activation, or ``scale_window`` if shorter) the switch stays open: the law
  cannot call anything non-periodic before it has seen what periodic looks like, and the
  predictor must learn from those first samples.
* **Rule.** Closed while ``|S_w| > sigma`` and for ``hold`` samples after the last sample over
  it (re-armed by every new crossing: a release or a repeated push is detected while the switch
  is still closed from the previous event), but never more than ``max_closed`` samples in a
  row: then it opens and stays open until ``|S_w|`` has fallen below ``sigma`` (a change that
  lasts is the new normal, to be learnt, not an event).

Dwell times: each closing lasts at most ``max_closed`` samples, and at least ``hold + 1`` unless
it is cut at ``max_closed``; after a cut the switch is open for at least one sample.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import check_finite, check_int, check_positive

__all__ = ["EventSwitch", "EventRunnerBatch", "MAD_TO_STD"]

#: 1.4826 MAD is the standard deviation of a normal distribution.
MAD_TO_STD = 1.4826


@dataclass(frozen=True)
class EventSwitch:
    """Event-triggered switch with a robust, adaptive threshold (see the module docstring).

    Parameters
    ----------
    kappa : float
        Threshold in robust standard deviations of ``S_w`` (> 0, default 7: real breathing, with
        its sudden deep inspirations, stays below it but for a few % of the time, so the predictor
        keeps learning from it, while a 50 px push on real breathing crosses it; a push that stays
        below it is learnt, and ``benchmarks/breathing.py`` measures its echo).
    window : int
        ``w``, samples summed by the statistic (>= 1, default 4 = the plant delay ``d``).
    hold : int
        Samples the switch stays closed after the last sample over the threshold (>= 0).
    scale_window : int
        Samples of open-switch history the robust scale is taken over (>= 10).
    update : int
        The scale is re-estimated every ``update`` samples (>= 1).
    noise_std : float
        Measurement noise (px, >= 0) that sets the floor of the threshold.
    max_closed : int
        Longest closing, samples (>= hold + 1).
    """

    kappa: float = 7.0
    window: int = 4
    hold: int = 10
    scale_window: int = 375
    update: int = 25
    noise_std: float = 0.5
    max_closed: int = 50

    def __post_init__(self):
        object.__setattr__(self, "kappa", check_positive(self.kappa, "kappa"))
        object.__setattr__(self, "window", check_int(self.window, "window", minimum=1))
        object.__setattr__(self, "hold", check_int(self.hold, "hold", minimum=0))
        object.__setattr__(self, "scale_window", check_int(self.scale_window, "scale_window", minimum=10))
        object.__setattr__(self, "update", check_int(self.update, "update", minimum=1))
        ns = check_finite(self.noise_std, "noise_std")
        if ns < 0:
            raise ValueError(f"noise_std must be >= 0 px, got {ns}")
        object.__setattr__(self, "noise_std", ns)
        mc = check_int(self.max_closed, "max_closed", minimum=1)
        if mc < self.hold + 1:
            raise ValueError(f"max_closed must be >= hold + 1 = {self.hold + 1} samples, got {mc}")
        object.__setattr__(self, "max_closed", mc)

    @property
    def sigma_floor(self) -> float:
        """``kappa sqrt(2) noise_std`` (px): the threshold never goes below white noise's level."""
        return self.kappa * np.sqrt(2.0) * self.noise_std

    def runner(self) -> "_EventRunner":
        """Per-sample state machine."""
        return _EventRunner(self)

    def batch_runner(self, size: int, noise_std=None) -> "EventRunnerBatch":
        """``size`` state machines of this law stepped together (:class:`EventRunnerBatch`);
        ``noise_std`` (one per run, default this law's) sets each run's threshold floor."""
        return EventRunnerBatch(self, size, noise_std)

    def describe(self) -> dict:
        return {"law": "event", "kappa": self.kappa, "window": self.window, "hold": self.hold,
                "scale_window": self.scale_window, "update": self.update, "noise_std": self.noise_std,
                "max_closed": self.max_closed}


class _EventRunner:
    """``step(r̃) -> (S_w, sigma, closed)``."""

    def __init__(self, law: EventSwitch):
        self.law = law
        self._res = np.zeros(law.window)
        self._hist = np.zeros(law.scale_window)
        self._n_hist = 0
        self._k = 0
        self._since_over = law.hold + 1
        self._closed_for = 0
        self._forced_open = False
        self.sigma = max(law.sigma_floor, 1e-12)
        self._scale_known = False

    def step(self, residual_increment: float):
        law = self.law
        self._res[self._k % law.window] = residual_increment
        s = float(self._res.sum())
        self._k += 1
        if not math.isfinite(s):
            raise ValueError(f"the residual increment must be finite, got {residual_increment!r}")
        over = abs(s) > self.sigma if self._scale_known else False
        if self._closed_for >= law.max_closed:
            self._forced_open = True                              # cut: open until |S| falls below sigma
        if self._forced_open:
            self._forced_open = over
            self._since_over = law.hold + 1
        elif over:
            self._since_over = 0
        else:
            self._since_over += 1
        closed = self._since_over <= law.hold
        self._closed_for = self._closed_for + 1 if closed else 0
        if not closed:
            self._hist[self._n_hist % law.scale_window] = s
            self._n_hist += 1
            if self._n_hist % law.update == 0 and self._n_hist >= min(law.scale_window, 4 * law.update):
                h = self._hist[:min(self._n_hist, law.scale_window)]
                scale = MAD_TO_STD * float(np.median(np.abs(h - np.median(h))))
                self.sigma = max(law.kappa * scale, law.sigma_floor, 1e-12)
                self._scale_known = True
        return s, self.sigma, closed


class EventRunnerBatch:
    """``B`` runs of :class:`EventSwitch`'s state machine, stepped together.

    ``step(r̃)`` takes the ``(B,)`` residual increments and returns ``(S_w, sigma, closed)`` as
    ``(B,)`` arrays, row by row the values of the law's :meth:`EventSwitch.runner` for that run alone
    (the same sums, medians and comparisons).  The runs may differ only in ``noise_std`` (the
    threshold floor); ``rows`` are the runs still alive (only those must stay finite).
    """

    def __init__(self, law: EventSwitch, size: int, noise_std=None):
        self.law, self.size = law, check_int(size, "size", minimum=1)
        B = self.size
        ns = np.full(B, law.noise_std) if noise_std is None else np.asarray(noise_std, dtype=float)
        if ns.shape != (B,) or not np.all(np.isfinite(ns)) or np.any(ns < 0):
            raise ValueError(f"noise_std must be {B} finite values >= 0 px")
        self.floor = [max(law.kappa * np.sqrt(2.0) * float(x), 1e-12) for x in ns]     # sigma_floor, 1e-12
        self._floor = [law.kappa * np.sqrt(2.0) * float(x) for x in ns]
        self._res = np.zeros((B, law.window))
        self._hist = np.zeros((B, law.scale_window))
        self._n_hist = np.zeros(B, dtype=int)
        self._k = 0
        self._since_over = np.full(B, law.hold + 1)
        self._closed_for = np.zeros(B, dtype=int)
        self._forced_open = np.zeros(B, dtype=bool)
        self.sigma = np.array(self.floor)
        self._scale_known = np.zeros(B, dtype=bool)
        self.rows = np.ones(B, dtype=bool)

    def step(self, residual_increment):
        law = self.law
        self._res[:, self._k % law.window] = residual_increment
        s = self._res.sum(axis=1)
        self._k += 1
        if not np.isfinite(s if self.rows.all() else s[self.rows]).all():
            raise ValueError(f"the residual increment must be finite, got {residual_increment!r}")
        over = (np.abs(s) > self.sigma) & self._scale_known
        forced = self._forced_open | (self._closed_for >= law.max_closed)   # cut: open until |S| < sigma
        self._since_over = np.where(forced, law.hold + 1, np.where(over, 0, self._since_over + 1))
        self._forced_open = forced & over
        closed = self._since_over <= law.hold
        self._closed_for = np.where(closed, self._closed_for + 1, 0)
        opened = ~closed
        if opened.any():
            idx = np.flatnonzero(opened)
            self._hist[idx, self._n_hist[idx] % law.scale_window] = s[idx]
            self._n_hist[idx] += 1
            n = self._n_hist
            due = opened & (n % law.update == 0) & (n >= min(law.scale_window, 4 * law.update))
            for i in np.flatnonzero(due):
                h = self._hist[i, :min(n[i], law.scale_window)]
                scale = MAD_TO_STD * float(np.median(np.abs(h - np.median(h))))
                self.sigma[i] = max(law.kappa * scale, self._floor[i], 1e-12)
                self._scale_known[i] = True
        return s, self.sigma.copy(), closed
