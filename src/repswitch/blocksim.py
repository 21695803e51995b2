"""Block simulator: the period delay lets the PRC be computed many samples at a time.

Every path through the PRC is delayed: ``Url[k]`` reads ``E`` at lags ``>= N - m - d``
(law (10)), the repetition reads ``Ur`` at lags ``>= N - m`` and the detector ``S``
(11) reads ``E`` at lags ``>= N - d - floor(N/2)``.  So for a block of
``B = min(N - m - d, N - d - floor(N/2))`` samples, ``Ur``, ``Url``, ``S`` and the
switch position are known before the block starts.  Within the block only the
*fast loop* is left, an LTI system of low order driven by known inputs:

    Yd  = [A Dc dn + g z^-d B Dc (up + uff) + g z^-d B Nc Yth] / (A Dc + g z^-d B Nc)
    Uc  = C (Yth - Yd),      Ŷ = P̂ (Uc + uq),      E = Ŷ - Yd

(``P = g z^-d B/A`` with ``g = 1 + delta``, ``C = Nc/Dc``, ``dn`` = disturbance +
noise, ``up = Ur - s Url``, ``uq = -s Url``, ``uff`` the feedforward action in
Fig. 3), run with :func:`scipy.signal.lfilter` carrying the filter states from block
to block.  ``Yth`` depends on ``R`` only and is filtered once.  The result equals the
per-sample :class:`~repswitch.schemes.SchemeController` to rounding (tests check
1e-9) at a fraction of the cost.
"""
from __future__ import annotations

import numpy as np
from scipy import signal

from .plants import DiscretePlant
from .prc import RepetitiveController
from .switching import FixedMode, SwitchingLaw, detector_window

__all__ = ["block_length", "simulate_blocks"]


def _poly_add(p, q):
    out = np.zeros(max(len(p), len(q)))
    out[: len(p)] += p
    out[: len(q)] += q
    return out


def _delayed(p, d):
    return np.concatenate([np.zeros(d), p])


def block_length(prc: RepetitiveController) -> int:
    """``B = min(N - m - d, N - d - floor(N/2))``, at least 1."""
    lo = detector_window(prc.N, prc.model.d)[0]
    return max(1, min(prc.learning_delay, lo))


def simulate_blocks(scheme: str, prc: RepetitiveController, plant: DiscretePlant, gains, C_nd, Cref_nd,
                    switching, r, dn, k_on: int):
    """Run a scheme block by block; returns a dict of signals of shape ``(n_runs, n)``.

    Parameters
    ----------
    scheme : {"prc", "feedforward", "feedback", "switching"}
    prc, plant : the PRC (and models) and the true plant before the gain error.
    gains : 1-D array of ``1 + delta`` values (one run each).
    C_nd, Cref_nd : ``(num, den)`` in powers of ``z^-1`` of ``C`` and ``Cref`` (``den[0] = 1``).
    switching : SwitchingLaw, FixedMode or None.
    r, dn : reference and disturbance + noise on the sampling grid.
    k_on : first sample at which the PRC acts and learns.
    """
    n, runs = r.size, gains.size
    model, N, m = prc.model, prc.N, prc.q.m
    fb = scheme in ("feedback", "switching")
    bz = _delayed(model.b, model.d)
    # ideal response of the feedforward model: depends on R only, filtered once
    if scheme != "prc":
        nr, dr = Cref_nd
        den = _poly_add(np.convolve(model.a, dr), np.convolve(bz, nr))
        yth = signal.lfilter(np.convolve(bz, nr), den, r)
        uref = signal.lfilter(np.convolve(model.a, nr), den, r)
    else:
        yth, uref = r.astype(float), np.zeros(n)
    uff = uref if scheme == "feedforward" else np.zeros(n)
    # fast loop: Delta Yd = A Dc dn + z^-d B Nc g Yth + z^-d B Dc g (up + uff)
    nc, dc = C_nd if fb else (np.zeros(1), np.ones(1))
    a_dc = np.convolve(plant.a, dc)
    bp = _delayed(plant.b * plant.gain, plant.d)
    known = signal.lfilter(a_dc, [1.0], dn)[None, :] + gains[:, None] * signal.lfilter(
        np.convolve(bp, nc), [1.0], yth)[None, :]
    fir_up = np.convolve(bp, dc)                        # times g, on up + uff
    dens = [_poly_add(a_dc, g * np.convolve(bp, nc)) for g in gains]
    static_c = nc.size == 1 and dc.size == 1

    lnum, lden = prc.learning_tf()
    Ld = prc.learning_delay
    gnum = lnum[Ld:]                                    # A Q_c / B; z^-Ld read from the history
    q = prc.q.causal_taps
    lo, hi = detector_window(N, model.d)[[0, -1]]
    law = switching if scheme == "switching" else None
    hold = N if isinstance(law, SwitchingLaw) and law.hold == "period" else 0

    pad = 2 * N + gnum.size + fir_up.size + 2           # zeros before k = 0: no index checks
    hist = lambda dtype=float: np.zeros((runs, pad + n), dtype=dtype)  # noqa: E731
    ge, e_prc, ur_h, url_h, up_h = hist(), hist(), hist(), hist(), hist()
    trig = np.zeros((runs, pad + n + 1))
    over_h = hist(bool)
    out = {name: np.zeros((runs, n)) for name in ("y", "yhat", "e", "uc", "detector", "switch", "u")}
    zi_y = [np.zeros(dd.size - 1) for dd in dens]
    zi_m = np.zeros((runs, max(bz.size, model.a.size) - 1))
    zi_c = np.zeros((runs, max(nc.size, dc.size) - 1))
    zi_g = np.zeros((runs, max(gnum.size, lden.size) - 1))
    esum = np.zeros((runs, pad + n + 1))                # esum[:, pad + j] = sum of e_prc before sample j
    B = block_length(prc)
    for k0 in range(0, n, B):
        k1 = min(n, k0 + B)
        p0, p1 = pad + k0, pad + k1
        # --- PRC, learning part, detector and switch: only samples before k0 are read
        url = ge[:, p0 - Ld: p1 - Ld]
        ur = url.copy()
        for j, c in enumerate(q):
            ur += c * ur_h[:, p0 - (N - m) - j: p1 - (N - m) - j]
        s = esum[:, p0 - lo + 1: p1 - lo + 1] - esum[:, p0 - hi: p1 - hi]
        if isinstance(law, FixedMode):
            closed = np.full((runs, k1 - k0), law.mode == 2)
        elif law is not None:
            over = np.abs(s) > law.sigma
            over_h[:, p0:p1] = over
            if hold:
                rising = over & ~over_h[:, p0 - 1: p1 - 1]
                trig[:, p0 + 1: p1 + 1] = trig[:, p0: p0 + 1] + np.cumsum(rising, axis=1)
                closed = trig[:, p0 + 1: p1 + 1] - trig[:, p0 + 1 - hold: p1 + 1 - hold] > 0
            else:
                closed = over
        else:
            closed = np.zeros((runs, k1 - k0), dtype=bool)
        up = ur - closed * url
        up_h[:, p0:p1] = up + uff[k0:k1]
        # --- fast loop: FIR part of up (it reads up at lags >= d), then 1 / Delta per run
        v = known[:, k0:k1].copy()
        for i, c in enumerate(fir_up):
            if c:
                v += (gains[:, None] * c) * up_h[:, p0 - i: p1 - i]
        y = np.empty_like(v)
        for i, dd in enumerate(dens):
            y[i], zi_y[i] = signal.lfilter([1.0], dd, v[i], zi=zi_y[i])
        if fb:
            err = yth[k0:k1] - y
            if static_c:
                uc = nc[0] * err
            else:
                uc, zi_c = signal.lfilter(nc, dc, err, axis=1, zi=zi_c)
            yhat, zi_m = signal.lfilter(bz, model.a, uc - closed * url, axis=1, zi=zi_m)
        else:
            uc = np.zeros_like(y)
            yhat = np.broadcast_to(yth[k0:k1], y.shape)
        e = yhat - y
        e_prc[:, p0:p1] = e if k0 >= k_on else np.where(np.arange(k0, k1) >= k_on, e, 0.0)
        esum[:, p0 + 1: p1 + 1] = esum[:, p0: p0 + 1] + np.cumsum(e_prc[:, p0:p1], axis=1)
        if lden.size == 1:
            g = gnum[0] * e_prc[:, p0:p1]
            for i in range(1, gnum.size):
                g += gnum[i] * e_prc[:, p0 - i: p1 - i]
            ge[:, p0:p1] = g
        else:
            ge[:, p0:p1], zi_g = signal.lfilter(gnum, lden, e_prc[:, p0:p1], axis=1, zi=zi_g)
        ur_h[:, p0:p1] = ur
        url_h[:, p0:p1] = url
        for name, val in (("y", y), ("yhat", yhat), ("e", e), ("uc", uc), ("detector", s),
                          ("switch", closed), ("u", uc + up_h[:, p0:p1])):
            out[name][:, k0:k1] = val
    out["ur"], out["url"] = ur_h[:, pad:], url_h[:, pad:]
    out["yth"] = np.broadcast_to(yth, (runs, n)).copy()
    out["uref"] = np.broadcast_to(uref, (runs, n)).copy()
    return out
