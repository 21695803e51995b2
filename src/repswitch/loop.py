"""Closing a per-sample controller on a plant through a measurement model (noise, quantisation).

Any controller with ``step(r, y, active)`` returning the plant input first and the names of its
returned values in ``SIGNALS`` (:class:`repswitch.schemes.SchemeController`,
:class:`repswitch.predictive.controller.PredictiveController`) is driven sample by sample:

    Yd[k] = q( (1 + delta) P U [k] + D[k] + n[k] ),     q = rounding to the pixel grid,

the measurement model of the test bed's camera (§III-A: 0.5 px noise, 1 px quantisation).  The
block simulator of :mod:`repswitch.blocksim` is faster but linear: it has no quantisation.
"""
from __future__ import annotations

import numpy as np

from ._validate import check_finite, check_int
from .plants import DiscretePlant

__all__ = ["close_loop", "close_loop_batch"]

#: Beyond this |Yd| (px) a run is declared diverged.
DIVERGED_PX = 1e9


def close_loop(controller, plant: DiscretePlant, r, d, *, noise=None, delta: float = 0.0, pixel_size: float = 0.0,
               k_on: int = 0) -> dict:
    """Run ``controller`` on ``(1 + delta) plant``; return ``{"y": Yd, name: signal, ...}`` (arrays).

    Parameters
    ----------
    controller
        Per-sample controller (``step`` and ``SIGNALS``).
    plant : DiscretePlant
        True plant before the gain error.
    r, d : 1-D arrays
        Reference and output disturbance (px).
    noise : 1-D array, optional
        Measurement noise (px).
    delta : float
        Gain error, eq. (21).
    pixel_size : float
        Quantisation step of the measurement, px (0: none).
    k_on : int
        First sample at which the controller's PRC / predictor acts.

    Raises
    ------
    ValueError
        Bad arguments, or a run that diverges (``|Yd| > 1e9`` px or not finite), naming the time.
    """
    from .schemes import plant_difference

    if not isinstance(plant, DiscretePlant):
        raise ValueError(f"plant must be a DiscretePlant, got {type(plant).__name__}")
    r = np.asarray(r, dtype=float)
    d = np.asarray(d, dtype=float)
    if d.ndim != 1 or r.shape != d.shape or not (np.all(np.isfinite(r)) and np.all(np.isfinite(d))):
        raise ValueError(f"r and d must be finite 1-D arrays of the same length, got shapes {r.shape}, {d.shape}")
    n = d.size
    noise = np.zeros(n) if noise is None else np.asarray(noise, dtype=float)
    if noise.shape != d.shape or not np.all(np.isfinite(noise)):
        raise ValueError(f"noise must be a finite 1-D array of the shape of d {d.shape}")
    delta = check_finite(delta, "delta")
    k_on = check_int(k_on, "k_on", minimum=0)
    q = check_finite(pixel_size, "pixel_size")
    if q < 0:
        raise ValueError(f"pixel_size must be >= 0 px, got {q}")
    true_plant = plant_difference(plant, 1.0 + delta)
    step = controller.step
    names = ("y",) + tuple(controller.SIGNALS)
    rows = np.empty((n, len(names)))
    for k in range(n):
        yp = true_plant.output()
        y = yp + d[k] + noise[k]
        if q:
            y = np.rint(y / q) * q                 # np.round's own path at 0 decimals, without its overhead
        if not abs(y) < DIVERGED_PX:
            raise ValueError(f"the loop diverged at t = {k * plant.Ts:.2f} s (|Yd| = {abs(y):.3g} px) with "
                             f"delta = {delta}: outside the stable range of this design")
        sig = step(r[k], y, k >= k_on)
        true_plant.push(sig[0], yp)
        rows[k, 0] = y
        rows[k, 1:] = sig
    return dict(zip(names, rows.T))


def close_loop_batch(controller, plant: DiscretePlant, r, d, *, noise=None, delta=0.0, pixel_size=0.0,
                     k_on: int = 0) -> list:
    """:func:`close_loop` for ``B`` runs at once: one result per run, each the same as its own run.

    ``controller`` steps the runs together (``size`` and ``rows``, e.g.
    :class:`repswitch.predictive.controller.PredictiveBatch`); ``d`` and ``noise`` are ``(B, n)``, ``delta``
    and ``pixel_size`` one value per run (or one for all), ``r`` is common.  Every operation is
    :func:`close_loop`'s, element by element, so each run's signals are the numbers its own
    :func:`close_loop` returns.  Returns a list: per run, the dict of :func:`close_loop`, or the
    ``ValueError`` that run raises there (a run that diverges is given up at that sample, with the
    same message; the others go on).
    """
    from .schemes import plant_difference

    if not isinstance(plant, DiscretePlant):
        raise ValueError(f"plant must be a DiscretePlant, got {type(plant).__name__}")
    d = np.asarray(d, dtype=float)
    if d.ndim != 2 or not np.all(np.isfinite(d)):
        raise ValueError(f"d must be a finite (runs, samples) array, got shape {d.shape}")
    B, n = d.shape
    r = np.asarray(r, dtype=float)
    if r.shape != (n,) or not np.all(np.isfinite(r)):
        raise ValueError(f"r must be a finite 1-D array of {n} samples, got shape {r.shape}")
    noise = np.zeros((B, n)) if noise is None else np.asarray(noise, dtype=float)
    if noise.shape != d.shape or not np.all(np.isfinite(noise)):
        raise ValueError(f"noise must be a finite array of the shape of d {d.shape}")
    delta = np.broadcast_to(np.asarray(delta, dtype=float), (B,)).copy()
    q = np.broadcast_to(np.asarray(pixel_size, dtype=float), (B,)).copy()
    if not (np.all(np.isfinite(delta)) and np.all(np.isfinite(q))) or np.any(q < 0):
        raise ValueError("delta must be finite and pixel_size finite and >= 0 px, one per run")
    k_on = check_int(k_on, "k_on", minimum=0)
    if getattr(controller, "size", None) != B:
        raise ValueError(f"the controller must step {B} runs, got {getattr(controller, 'size', None)}")
    true_plant = plant_difference(plant, 1.0 + delta)
    quant = q > 0
    qs = np.where(quant, q, 1.0)
    names = ("y",) + tuple(controller.SIGNALS)
    rows = np.empty((n, len(names), B))
    alive = np.ones(B, dtype=bool)
    failed = [None] * B
    dT, dN, rL = d.T.copy(), noise.T.copy(), r.tolist()
    step = controller.step
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):   # only a run given up can overflow
        for k in range(n):
            yp = true_plant.output()
            y = yp + dT[k] + dN[k]
            if quant.any():
                y = np.where(quant, np.rint(y / qs) * qs, y)
            bad = alive & ~(np.abs(y) < DIVERGED_PX)
            if bad.any():
                for i in np.flatnonzero(bad):
                    failed[i] = ValueError(f"the loop diverged at t = {k * plant.Ts:.2f} s (|Yd| = {abs(y[i]):.3g} px) "
                                           f"with delta = {float(delta[i])}: outside the stable range of this design")
                alive &= ~bad
                controller.rows = alive
            if not alive.any():
                break
            if not alive.all():
                y = np.where(alive, y, 0.0)
            sig = step(rL[k], y, k >= k_on)
            true_plant.push(sig[0], yp)
            row = rows[k]
            row[0] = y
            for j, value in enumerate(sig, 1):          # (B,) arrays, or one number for all runs
                row[j] = value
    out = []
    for i in range(B):
        out.append(failed[i] if failed[i] is not None else dict(zip(names, rows[:, :, i].T)))
    return out
