"""The prototype repetitive controller (PRC), paper §II-A, eqs. (2) and (10).

For a model ``P̂ = z^-d B/A`` (minimum phase, stable or with integral effect), the
robust PRC is

    Cr = P̂^-1 Q z^-N / (1 - Q z^-N),                       (2) with Q

and its learning part (the action that learns from last period's residual) is

    Url = L E,      L = P̂^-1 Q z^-N = z^-(N-m-d) A Q_c / B,

so that ``Ur = Q z^-N Ur + Url``: the per-sample law (10), repeat last period's
action and learn from last period's error.  ``Q z^-N = z^-(N-m) Q_c`` is causal
because the period delay absorbs the ``m`` non-causal samples of ``Q``.

Exact cancellation at ``z = 1``: for an integral plant ``A = (1 - z^-1) A'`` and, when
``Q(1) = 1``, ``1 - Q_c z^-(N-m) = (1 - z^-1) D(z^-1)``.  :meth:`RepetitiveController.repetitive_tf`
divides both exactly, so the realisation of ``Cr`` is minimal (no closed-loop
eigenvalue at 1).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validate import check_int
from .difference import DifferenceEquation, sparse_terms
from .filters import ZeroPhaseFIR, paper_q
from .plants import DiscretePlant, divide_by_one_minus_z

__all__ = ["RepetitiveController", "RepetitiveLaw", "GatedRepetitiveLaw", "direct_form_ss"]


def direct_form_ss(num, den):
    """Realisation ``(A, B, C, D)`` of ``num(z^-1)/den(z^-1)`` as a shift register.

    The state holds the past values ``w[k-1], ..., w[k-n]`` of ``w = u / den``
    (controllable canonical form): a delay line whose only dense part is the first
    row ``-den[1:]``.  ``den`` must be monic; ``len(num) <= len(den)``.  For a
    pure FIR (``den = [1]``) the state is the delay line of past inputs.
    """
    num = np.asarray(num, dtype=float)
    den = np.asarray(den, dtype=float)
    n = max(den.size, num.size) - 1
    a = np.zeros(n + 1)
    a[: den.size] = den
    b = np.zeros(n + 1)
    b[: num.size] = num
    A = np.zeros((n, n))
    if n:
        A[0, :] = -a[1:]
        A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    if n:
        B[0, 0] = 1.0
    C = (b[1:] - b[0] * a[1:]).reshape(1, n)
    D = np.array([[b[0]]])
    return A, B, C, D


@dataclass(frozen=True)
class RepetitiveController:
    """Prototype repetitive controller ``Cr = P̂^-1 Q z^-N / (1 - Q z^-N)``.

    Parameters
    ----------
    model : DiscretePlant
        The model ``P̂ = z^-d B/A`` (eq. (1)); minimum phase, stable or with integral effect.
    N : int
        Samples per disturbance period, ``N = T / Ts``; ``N >= m + d`` so that
        ``Q z^-N P̂^-1`` is causal.
    q : ZeroPhaseFIR, default :func:`~repswitch.filters.paper_q`
        Zero-phase robustness filter; ``Q = 1`` gives eq. (2).

    Raises
    ------
    ValueError
        If the model is non-minimum phase or unstable (other than integrators), or
        ``N`` is too small for ``Q`` and the delay.
    """

    model: DiscretePlant
    N: int
    q: ZeroPhaseFIR = None

    def __post_init__(self):
        if self.q is None:
            object.__setattr__(self, "q", paper_q())
        if not isinstance(self.model, DiscretePlant):
            raise ValueError(f"model must be a DiscretePlant, got {type(self.model).__name__}")
        if not isinstance(self.q, ZeroPhaseFIR):
            raise ValueError(f"q must be a ZeroPhaseFIR, got {type(self.q).__name__}")
        N = check_int(self.N, "N", minimum=1)
        object.__setattr__(self, "N", N)
        if not self.model.is_minimum_phase():
            raise ValueError(
                "model must be minimum phase for the plain PRC (|zeros of B| < 1), zeros are "
                f"{np.round(self.model.zeros, 4).tolist()}; use a ZPETC or FIR approximate inverse"
            )
        if not self.model.is_stable_or_integral():
            a = self.model.reduced_denominator()
            bad = [complex(z) for z in (np.roots(a) if a.size > 1 else []) if abs(z) >= 1 - 1e-9]
            shown = ", ".join(f"{z.real + 0.0:.8g}" if z.imag == 0 else f"{z.real + 0.0:.8g}{z.imag:+.8g}j" for z in bad)
            raise ValueError(
                "model must be stable or have integral effect (poles inside the unit circle or exact "
                f"factors 1 - z^-1 of A), it has the pole(s) {shown} on or outside the unit circle"
            )
        if self.model.gain != 1.0:
            raise ValueError("model must be the nominal P̂ (gain 1); put delta into the true plant")
        if N < self.q.m + self.model.d:
            raise ValueError(
                f"N must be >= m + d = {self.q.m} + {self.model.d} = {self.q.m + self.model.d} so that "
                f"P̂^-1 Q z^-N is causal, got N = {N}"
            )
        self.q.check_dc_gain()
        self.q.check_peak_gain()

    # -------------------------------------------------------------- basics
    @property
    def Ts(self) -> float:
        """Sampling period of the model."""
        return self.model.Ts

    @property
    def learning_delay(self) -> int:
        """``N - m - d``: the pure delay of ``L = P̂^-1 Q z^-N``."""
        return self.N - self.q.m - self.model.d

    def learning_tf(self):
        """``(num, den)`` of ``L = Url / E = z^-(N-m-d) A Q_c / B`` in ascending powers of ``z^-1``.

        ``den`` is ``B / b0`` (monic); for the endoscope axis ``den = [1]`` (an FIR).
        """
        b0 = self.model.b[0]
        num = np.concatenate([np.zeros(self.learning_delay), np.convolve(self.model.a, self.q.causal_taps)])
        return num / b0, self.model.b / b0

    def repetitive_tf(self):
        """``(num, den)`` of the minimal ``Cr = L / (1 - Q_c z^-(N-m))`` in powers of ``z^-1``.

        One factor ``1 - z^-1`` is divided out of both ``A`` and ``1 - Q_c z^-(N-m)``
        exactly when the model has integral effect and ``Q(1) = 1``.
        """
        b0 = self.model.b[0]
        a, rep = self._cancelled_factors()
        num = np.concatenate([np.zeros(self.learning_delay), np.convolve(a, self.q.causal_taps)]) / b0
        den = np.convolve(rep, self.model.b / b0)
        return num, den

    def _cancelled_factors(self):
        """``(A, 1 - Q_c z^-(N-m))``, each divided by ``1 - z^-1`` (exactly) when the model has
        integral effect and ``Q(1) = 1``: the factor ``Cr`` shares between them."""
        rep = self.memory_polynomial()
        a = self.model.a
        if self.model.has_integral_effect() and abs(self.q.dc_gain - 1.0) <= 1e-12:
            a = divide_by_one_minus_z(a)
            rep = divide_by_one_minus_z(rep)
        return a, rep

    def memory_polynomial(self) -> np.ndarray:
        """Coefficients of ``1 - Q_c(z^-1) z^-(N-m)`` (``= 1 - Q z^-N`` made causal), ascending
        powers of ``z^-1``: the denominator of the PRC (2) and, in steady state, the error's
        filter of the measurement noise."""
        rep = np.zeros(self.N + self.q.m + 1)
        rep[0] = 1.0
        rep[self.N - self.q.m:] -= self.q.causal_taps
        return rep

    # -------------------------------------------------------- realisations
    def repetitive_ss(self):
        """Minimal realisation ``(Ar, Br, Cr, Dr)`` of ``Cr`` (Figs. 9-10, subscript r)."""
        return direct_form_ss(*self.repetitive_tf())

    def learning_ss(self):
        """Realisation ``(Al, Bl, Cl, Dl)`` of the learning part ``L`` (subscript l)."""
        return direct_form_ss(*self.learning_tf())

    def to_ss(self, part: str = "repetitive"):
        """python-control ``StateSpace`` of ``Cr`` (``part='repetitive'``) or ``L`` (``'learning'``)."""
        import control

        if part == "repetitive":
            mats, out = self.repetitive_ss(), "ur"
        elif part == "learning":
            mats, out = self.learning_ss(), "url"
        else:
            raise ValueError(f"part must be 'repetitive' or 'learning', got {part!r}")
        return control.ss(*mats, self.Ts, inputs="e", outputs=out, name="Cr" if out == "ur" else "L")

    def frequency_response(self, omega):
        """``Cr(e^{j omega Ts})`` from the (exact) transfer-function factors, omega in rad/s."""
        zinv = np.exp(-1j * np.asarray(omega, dtype=float) * self.Ts)
        num, den = self.repetitive_tf()
        return np.polyval(num[::-1], zinv) / np.polyval(den[::-1], zinv)

    def gated_tf(self):
        """``(num, den, memory)`` of the learning filter ``G`` and the memory of the gated law.

        ``Cr = z^-Ld G / M`` with ``G = num / den = A Q_c / B`` and ``M = memory = 1 - Q_c z^-(N-m)``
        (ascending powers of ``z^-1``, ``den`` and ``memory`` monic); one factor ``1 - z^-1`` is divided
        out of ``A`` and ``M`` as in :meth:`repetitive_tf` when the model has integral effect and
        ``Q(1) = 1``.  The closed loops of the ``"memory"`` gate (:func:`repswitch.closedloop.switched_loop`)
        realise ``Cr`` as the delay ``z^-Ld``, ``G`` and ``1 / M`` in series, and the event memory of
        :class:`GatedRepetitiveLaw` as the switch and a second ``1 / M`` on the output of ``G``.
        """
        b0 = self.model.b[0]
        a, rep = self._cancelled_factors()
        return np.convolve(a, self.q.causal_taps) / b0, self.model.b / b0, rep

    def law(self, gate: str = "action", event_threshold: float = 0.0, handover: int | None = None):
        """A fresh per-sample law with zero memory: (10) (``gate="action"``, :class:`RepetitiveLaw`)
        or the law whose closed switch sends the learning to an event memory (``gate="memory"``,
        :class:`GatedRepetitiveLaw` with ``event_threshold`` and ``handover``; by default every
        closing is an event and the memory is never cleared)."""
        if gate == "memory":
            return GatedRepetitiveLaw(self, event_threshold, handover)
        if gate != "action":
            raise ValueError(f"gate must be 'action' or 'memory', got {gate!r}")
        return RepetitiveLaw(self)


class RepetitiveLaw:
    """Per-sample update law (10): ``Ur[k] = Q Ur[k-N] + Url[k]``, ``Url = P̂^-1 Q z^-N E``.

    Two ring buffers, no polynomial of order ``N``: the repetition reads
    ``Ur[k-N+m .. k-N-m]`` and the learning reads ``E[k-N+m+d ..]``.
    """

    def __init__(self, prc: RepetitiveController):
        lnum, lden = prc.learning_tf()
        self._learning = DifferenceEquation(sparse_terms(lnum), sparse_terms(lden[1:], offset=1))
        rep = sparse_terms(-prc.q.causal_taps, offset=prc.N - prc.q.m)
        self._repetition = DifferenceEquation([(0, 1.0)], rep)

    def step(self, e):
        """Return ``(ur, url)`` at sample ``k`` for the PRC input ``e = E[k]`` and advance."""
        url = self._learning.step(e)
        ur = self._repetition.step(url)
        return ur, url


class GatedRepetitiveLaw:
    """The law (10) with an event memory that the closed switch fills (``gate="memory"``).

    ``Ur = Q z^-N Ur + Url`` runs as in :class:`RepetitiveLaw` whatever the switch.  On the error the
    learning reads, ``Ed = z^-Ld E``, a reference ``Rd`` repeats the last period while the switch is
    closed (``Rd[k] = Rd[k - N]``) and follows ``Ed`` while it is open; the event is their difference
    ``X = Ed - Rd = s (Ed - z^-N Rd)`` and the event memory repeats its learning,

        Ue = G X / M,      G = A Q_c / B,  M = 1 - Q_c z^-(N-m)

    (:meth:`RepetitiveController.gated_tf`: the factor ``1 - z^-1`` divided out of ``A`` and ``M`` for
    an integral model with ``Q(1) = 1``), so that ``Ur - Ue = G Rd / M`` is the PRC's action on the
    error with the closed samples replaced by the period before.  The plant gets ``Uc + Ur - Ue`` and
    the model ``Uc - Ue`` (:class:`~repswitch.schemes.SchemeController`): what the PRC learnt of the
    event goes to the model, period after period, and never to the plant.

    What a closing adds to ``Ue`` is kept only if the closing is an event: ``|S| > event_threshold``
    (px samples) at one of its samples.  Until then ``X = s Ed`` (the plant's share ``Ur - Ue`` learns
    nothing: it repeats itself through ``1 / M``); at the sample the closing becomes an event, the
    share of ``Rd`` is taken out of ``Ue`` so that it holds ``G X / M`` with ``X = Ed - Rd`` over the
    whole closing.  At the end of a closing that is no event its share of ``Ue`` is removed and ``Rd``
    over it set back to ``Ed``, as if the switch had stayed open (from then on ``Ur - Ue`` is the
    PRC's action (10) again).  ``handover`` periods (``None``: never) after the end of the last
    event's closing the event memory is cleared: an event held that long is the new normal, and the PRC's action reaches
    the plant in full.  These are resets of the memory's state at one sample, not filters.
    """

    def __init__(self, prc: RepetitiveController, event_threshold: float = 0.0, handover: int | None = None):
        gnum, gden, memory = prc.gated_tf()
        self.N = prc.N
        self.event_threshold = float(event_threshold)
        self.handover = None if handover is None else check_int(handover, "handover", minimum=1) * prc.N
        self._total = RepetitiveLaw(prc)
        self._delay = DifferenceEquation([(prc.learning_delay, 1.0)])
        self._ed = [0.0] * prc.N                 # Ed and Rd of the last N samples, ring buffers
        self._rd = [0.0] * prc.N
        self._k = 0

        def memory_pair():
            return (DifferenceEquation(sparse_terms(gnum), sparse_terms(gden[1:], offset=1)),
                    DifferenceEquation([(0, 1.0)], sparse_terms(memory[1:], offset=1)))

        # Ue, the current closing's share of it, and the share of Rd in it before the closing is an event
        self._all, self._closing, self._frozen = memory_pair(), memory_pair(), memory_pair()
        self._closed_for = 0
        self._in_event = False
        self._since_event = None                 # samples since the last event's closing ended

    def _end_closing(self):
        if self._in_event:
            self._since_event = 0
        else:                                    # not an event: as if the switch had stayed open
            for mine, part in zip(self._all, self._closing):
                mine.add_state(part, -1.0)
            for j in range(1, min(self._closed_for, self.N) + 1):
                i = (self._k - j) % self.N
                self._rd[i] = self._ed[i]
        for part in (*self._closing, *self._frozen):
            part.clear()
        self._closed_for, self._in_event = 0, False

    def step(self, e, closed=False, s=0.0):
        """Return ``(ur, url, ue)`` at sample ``k`` for ``e = E[k]``, the switch position and the
        detector's ``S[k]`` (11), and advance: ``ur``, ``url`` of (10) and the event memory's ``ue``."""
        ur, url = self._total.step(e)
        ed = self._delay.step(e)
        if self._closed_for and not closed:
            self._end_closing()
        if self._since_event is not None and self.handover is not None:
            if self._since_event == self.handover:          # the event memory's hand-over to the PRC
                for mine, part in zip(self._all, self._closing):
                    mine.clear()
                    mine.add_state(part)
                self._since_event = None
            else:
                self._since_event += 1
        i = self._k % self.N
        rd = self._rd[i]                          # Rd[k - N]
        if closed:
            self._closed_for += 1
            if not self._in_event and abs(s) > self.event_threshold:     # an event from now on:
                for memory in (self._all, self._closing):                # Ue as if X had been Ed - Rd
                    for mine, part in zip(memory, self._frozen):
                        mine.add_state(part, -1.0)
                for part in self._frozen:
                    part.clear()
                self._in_event = True
        x = closed * (ed - rd) if self._in_event else closed * ed        # no event yet: Ur - Ue frozen
        self._ed[i], self._rd[i] = ed, rd if closed else ed
        ue = self._all[1].step(self._all[0].step(x))
        self._closing[1].step(self._closing[0].step(x))
        self._frozen[1].step(self._frozen[0].step(closed * (not self._in_event) * rd))
        self._k += 1
        return ur, url, ue
