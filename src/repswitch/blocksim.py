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
noise, ``up = Ur - s Url``, ``uq = -s Url`` (with a law of ``gate="memory"``: ``up = Ur - Ue``,
``uq = -Ue``, the event memory of :class:`~repswitch.prc.GatedRepetitiveLaw`, whose lags are those
of ``Url``), ``uff`` the feedforward action in Fig. 3), run with :func:`scipy.signal.lfilter` carrying the filter states from block
to block.

At the smallest periods a PRC path has no delay (``N = m + d``: ``Url[k]`` reads ``E[k]``;
``N <= 2 d``: ``S[k]`` reads ``E[k]``) and ``B`` would be 0.  The fast loop is delayed too
(it reads ``up`` at lags ``>= d`` of the plant and ``uq`` at lags ``>= d`` of the model),
so the order is then reversed: blocks of ``min(d_plant, d_model)`` samples, the fast loop
first and the PRC and the detector after it, on the errors of the block just computed.
Whichever order allows the longer block is used (:func:`block_length`).  ``Yth`` depends on ``R`` only and is filtered once.  The result equals the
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


def _schedule(prc: RepetitiveController, plant: DiscretePlant | None = None) -> tuple[int, bool]:
    """``(B, prc_first)``: the block length and whether the PRC is computed before the fast loop."""
    lo = detector_window(prc.N, prc.model.d)[0]
    b_prc = min(prc.learning_delay, lo)
    b_fast = min(prc.model.d, prc.model.d if plant is None else plant.d)
    return (b_prc, True) if b_prc >= b_fast else (b_fast, False)


def block_length(prc: RepetitiveController, plant: DiscretePlant | None = None) -> int:
    """Samples computed at a time by :func:`simulate_blocks`, at least 1.

    Parameters
    ----------
    prc : RepetitiveController
        The PRC (and its model ``P̂``).
    plant : DiscretePlant, optional
        The true plant; defaults to the model.

    Returns
    -------
    int
        ``max(min(N - m - d, N - d - floor(N/2)), min(d_plant, d_model))``: the PRC
        computed before the fast loop when the first term is the larger, after it otherwise.
    """
    return _schedule(prc, plant)[0]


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
    gated = getattr(law, "gate", "action") == "memory"
    event = isinstance(law, SwitchingLaw) and law.hold == "event"
    limit, reopen = (law.closing_limit(N), law.reopen_samples(N)) if event else (0, 0)
    level = getattr(law, "event_threshold", 0.0)        # |S| that makes a closing an event
    ev = {"active": 0, "armed": np.zeros(runs, bool), "forced": np.zeros(runs, bool),
          "closed_for": np.zeros(runs, int), "quiet": np.zeros(runs, int), "in_event": np.zeros(runs, bool)}
    handover = law.handover * N if isinstance(law, SwitchingLaw) else -1    # FixedMode: never cleared
    mem = {"closed_for": np.zeros(runs, int), "in_event": np.zeros(runs, bool), "since": np.full(runs, -1)}

    pad = 2 * N + gnum.size + fir_up.size + 2           # zeros before k = 0: no index checks
    hist = lambda dtype=float: np.zeros((runs, pad + n), dtype=dtype)  # noqa: E731
    ge, e_prc, ur_h, url_h, up_h, ref_h = hist(), hist(), hist(), hist(), hist(), hist()
    uc_h, cu_h = hist(), hist()                         # Uc and s Url (or Ue): the model's input is Uc - cu_h
    trig = np.zeros((runs, pad + n + 1))
    over_h = hist(bool)
    out = {name: np.zeros((runs, n)) for name in ("y", "yhat", "e", "uc", "detector", "switch", "u")}
    zi_y = [np.zeros(dd.size - 1) for dd in dens]
    zi_m = np.zeros((runs, max(model.b.size, model.a.size) - 1))
    zi_c = np.zeros((runs, max(nc.size, dc.size) - 1))
    zi_g = np.zeros((runs, max(gnum.size, lden.size) - 1))
    g_num, g_den, g_mem = prc.gated_tf()
    # the event memory Ue = G X / M, the current closing's share of it and the share of Rd in that before
    # the closing is an event: each as its input, G times it and 1 / M times that
    ue_all, ue_part, ue_frozen = (tuple(hist() for _ in range(3)) for _ in range(3)) if gated else ((), (), ())
    reach = max(g_num.size, g_den.size, g_mem.size)      # the lags the event memory reads
    esum = np.zeros((runs, pad + n + 1))                # esum[:, pad + j] = sum of e_prc before sample j

    def prc_part(k0, k1):
        """``Ur``, ``Url``, ``S`` and the switch on ``[k0, k1)``; reads ``E`` up to the lags of the PRC."""
        p0, p1 = pad + k0, pad + k1
        s = esum[:, p0 - lo + 1: p1 - lo + 1] - esum[:, p0 - hi: p1 - hi]
        if isinstance(law, FixedMode):
            closed = np.full((runs, k1 - k0), law.mode == 2)
        elif event:
            over = np.abs(s) > law.sigma
            closed = np.zeros_like(over)
            for j in range(k1 - k0):      # the state machine of hold="event", all runs at once
                ev["active"] += k0 + j >= k_on
                o = over[:, j]
                armed = ev["armed"]
                ev["forced"] |= armed & (ev["closed_for"] >= limit)
                ev["quiet"] = np.where(o, 0, ev["quiet"] + 1)
                c = armed & ~ev["forced"] & (o | (ev["in_event"] & (ev["closed_for"] > 0) & (ev["quiet"] <= reopen)))
                ev["in_event"] = c & (ev["in_event"] | (np.abs(s[:, j]) > level))
                ev["forced"] &= o | ~armed
                ev["closed_for"] = np.where(c, ev["closed_for"] + 1, 0)
                ev["armed"] = armed | ((ev["active"] > 2 * N) & ~o)
                closed[:, j] = c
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
        url = ge[:, p0 - Ld: p1 - Ld]
        if gated:            # the event memory Ue = G X / M, sent to the model, not the plant
            blocked = np.empty((runs, k1 - k0))
            for j in range(k1 - k0):
                event_memory(pad + k0 + j, closed[:, j], s[:, j])
                blocked[:, j] = ue_all[2][:, pad + k0 + j]
        else:
            blocked = closed * url
        ur = url.copy()
        for j, c in enumerate(q):
            ur += c * ur_h[:, p0 - (N - m) - j: p1 - (N - m) - j]
        up_h[:, p0:p1] = ur - blocked + uff[k0:k1]
        cu_h[:, p0:p1] = blocked
        ur_h[:, p0:p1] = ur
        url_h[:, p0:p1] = url
        return s, closed

    def event_memory(p, c, s_p):
        """One sample of :class:`~repswitch.prc.GatedRepetitiveLaw` at history index ``p``, all runs."""
        ended = (mem["closed_for"] > 0) & ~c
        mem["since"][ended & mem["in_event"]] = 0
        for r in np.nonzero(ended & ~mem["in_event"])[0]:      # not an event: as if left open
            L = mem["closed_for"][r]
            for whole, part in zip(ue_all, ue_part):
                whole[r, p - L:p] -= part[r, p - L:p]
            back = min(L, N)
            ref_h[r, p - back:p] = e_prc[r, p - back - Ld:p - Ld]
        for r in np.nonzero(ended)[0]:
            for part in (*ue_part, *ue_frozen):
                part[r, p - mem["closed_for"][r]:p] = 0.0
        active = mem["since"] >= 0
        for r in np.nonzero(active & (mem["since"] == handover))[0]:     # hand-over to the PRC
            for whole, part in zip(ue_all, ue_part):
                whole[r, p - reach:p] = part[r, p - reach:p]
        mem["since"] = np.where(active & (mem["since"] == handover), -1, mem["since"] + active)
        mem["closed_for"] = np.where(c, mem["closed_for"] + 1, 0)
        for r in np.nonzero(c & ~mem["in_event"] & (np.abs(s_p) > level))[0]:   # an event from now on:
            back = mem["closed_for"][r] - 1                                     # Ue as if X had been Ed - Rd
            for memory in (ue_all, ue_part):
                for whole, frozen in zip(memory, ue_frozen):
                    whole[r, p - back:p] -= frozen[r, p - back:p]
            for frozen in ue_frozen:
                frozen[r, p - back:p] = 0.0
        mem["in_event"] = c & (mem["in_event"] | (np.abs(s_p) > level))
        ed, rd = e_prc[:, p - Ld], ref_h[:, p - N]
        x = c * np.where(mem["in_event"], ed - rd, ed)                 # no event yet: Ur - Ue frozen
        ref_h[:, p] = np.where(c, rd, ed)
        for (xs, gs, us), inp in zip((ue_all, ue_part, ue_frozen), (x, x, c * ~mem["in_event"] * rd)):
            xs[:, p] = inp
            gs[:, p] = xs[:, p - g_num.size + 1:p + 1] @ g_num[::-1] - gs[:, p - g_den.size + 1:p] @ g_den[:0:-1]
            us[:, p] = gs[:, p] - us[:, p - g_mem.size + 1:p] @ g_mem[:0:-1]

    def fast_part(k0, k1):
        """``Yd``, ``Uc``, ``Ŷ``, ``E`` on ``[k0, k1)``; reads ``up`` and ``s Url`` at lags ``>= d``."""
        nonlocal zi_c, zi_m
        p0, p1 = pad + k0, pad + k1
        # FIR part of up (it reads up at lags >= d), then 1 / Delta per run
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
            uc_h[:, p0:p1] = uc
            d = model.d                                 # P̂ = z^-d B/A: its input d samples back
            yhat, zi_m = signal.lfilter(model.b, model.a, uc_h[:, p0 - d: p1 - d] - cu_h[:, p0 - d: p1 - d],
                                        axis=1, zi=zi_m)
        else:
            uc = np.zeros_like(y)
            yhat = np.broadcast_to(yth[k0:k1], y.shape)
        return y, uc, yhat, yhat - y

    def learn(k0, k1, e):
        """Store ``E`` on ``[k0, k1)``: its running sum (detector) and the learning filter's output."""
        nonlocal zi_g
        p0, p1 = pad + k0, pad + k1
        e_prc[:, p0:p1] = e if k0 >= k_on else np.where(np.arange(k0, k1) >= k_on, e, 0.0)
        esum[:, p0 + 1: p1 + 1] = esum[:, p0: p0 + 1] + np.cumsum(e_prc[:, p0:p1], axis=1)
        if lden.size == 1:
            g = gnum[0] * e_prc[:, p0:p1]
            for i in range(1, gnum.size):
                g += gnum[i] * e_prc[:, p0 - i: p1 - i]
            ge[:, p0:p1] = g
        else:
            ge[:, p0:p1], zi_g = signal.lfilter(gnum, lden, e_prc[:, p0:p1], axis=1, zi=zi_g)

    B, prc_first = _schedule(prc, plant)
    for k0 in range(0, n, B):
        k1 = min(n, k0 + B)
        if prc_first:      # the PRC reads E before k0 only
            s, closed = prc_part(k0, k1)
            y, uc, yhat, e = fast_part(k0, k1)
            learn(k0, k1, e)
        else:              # a PRC path without delay: the fast loop reads nothing of this block
            y, uc, yhat, e = fast_part(k0, k1)
            learn(k0, k1, e)
            s, closed = prc_part(k0, k1)
        p0, p1 = pad + k0, pad + k1
        for name, val in (("y", y), ("yhat", yhat), ("e", e), ("uc", uc), ("detector", s),
                          ("switch", closed), ("u", uc + up_h[:, p0:p1])):
            out[name][:, k0:k1] = val
    out["ur"], out["url"] = ur_h[:, pad:], url_h[:, pad:]
    out["yth"] = np.broadcast_to(yth, (runs, n)).copy()
    out["uref"] = np.broadcast_to(uref, (runs, n)).copy()
    return out
