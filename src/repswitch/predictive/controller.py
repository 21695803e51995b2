"""The predictive scheme: the paper's architecture with the period memory generalised to a predictor.

Block diagram (Fig. 4 / Fig. 6 of the paper with ``Q z^-N`` replaced by a predictor):

* feedforward: ``Uref = Cref (R - Yth)``, ``Yth = P̂ Uref`` (the ideal response, §II-B);
* feedback: ``Uc = C (Yth - Yd)`` (§II-C-1);
* cancellation: ``Ur = -P̂^-1 p`` with ``p[k]`` the prediction of the disturbance estimate
  ``d̂ = Yd - P̂ U`` ``h = d`` samples ahead, so that ``P̂ Ur = -z^-d p`` cancels ``D`` where the
  prediction is right;
* switching law: while a non-periodic event is detected the predictor is told not to learn
  (``learn=False``): no adaptation, and nothing of the event enters its long memory; what that
  means for each predictor (and for its frozen loop) is in :mod:`repswitch.predictive.predictors`.

Every plant of the paper's scope (eq. (1): minimum phase, stable or with integral effect) is
``P̂ = z^-d B / A`` with ``A = Δ^n A0``, ``Δ = 1 - z^-1``, ``n >= 0`` integrators and ``A0`` stable
(:func:`check_predictive_model`).  The scheme runs on the ``n``-th differences of the signals
(``n = 1`` for the endoscope axis: increments; ``n = 0``: the signals themselves):

    r_n = Δ^n Yd - z^-d (B / A0) Uc       (= Δ^n of the prediction error d̂ - z^-d p)
    v   = r_n + z^-d p̃                    (= Δ^n d̂: exact, because P̂ Ur = -z^-d p)
    p̃  = predictor(v, learn = switch open)   (= Δ^n p, the prediction of v h samples ahead)
    Ur  = -(A0 / B) p̃,    U = Uc + Ur

``Δ^n A0 p = A0 Δ^n p``, so ``Ur = -(A / B) p = -(A0 / B) p̃``: the ``n`` differences of ``P̂^-1``
are taken by the predictor's input, and ``Δ^n P̂ = z^-d B / A0`` is what the controller models.
Every block is stable (``A0`` stable, ``B`` minimum phase, ``Δ^n`` a FIR): the controller holds no
integrator, and the plant's ``n`` integrators, cancelled only by ``Δ^n``, stay observable through
``C``, so the closed loop has no hidden mode at ``z = 1``.  ``n`` differences are the fewest that
do this (with ``j < n`` the model copy ``z^-d B / (Δ^(n-j) A0)`` would integrate ``Uc`` open loop) and
the most that need no accumulation (with ``j > n`` the inverse would be ``-A0 / (Δ^(j-n) B)``).

A predictor predicts its input ``h`` samples ahead whatever that input is (an LTI snapshot
``p̃ = F v`` is ``p = F d̂`` at every ``n``); the learning of an adaptive predictor is on ``v``.
So on a stable plant (``v = d̂``, the disturbance's level included) a predictor whose learning
assumes increments (:attr:`~repswitch.predictive.predictors.base.Predictor.needs_increments`: the
RLS and Kalman predictors) is refused; the period memory takes any sequence.  With ``n >= 2`` every
predictor learns from ``Δ^n d̂``, which has no constant level either.

The switching law always sees the increment of the prediction error, ``r̃ = Δ^(1-n) r_n``
(``r̃ = Δ r_0`` for a stable plant, ``r̃ = r_1`` for one integrator, ``n - 1`` running sums of
``r_n`` for more), so its statistic means the same on every plant (``-Δ E`` in the paper's
notation, :mod:`repswitch.predictive.eventswitch`); it is not part of the loop's dynamics.

The loop characteristic factor with the predictor frozen, ``p̃ = F v``, is
``1 + (1 + delta) P̂ C + delta F z^-d`` (switch open), whatever ``n``:

    v = Δ^n ((1 + delta) P̂ (Uc + Ur) + D) - Δ^n P̂ Uc + z^-d p̃ = delta Δ^n P̂ Uc - delta z^-d p̃ + Δ^n D,

so the prediction enters the stability of the loop only through the gain error, and
``Yd / D = (1 - F z^-d) / (1 + (1 + delta) P̂ C + delta F z^-d)`` (``R = 0``).  With
``F = Q z^-(N-d)`` (the period memory) this is the paper's eq. (8) denominator, and the scheme
*is* the PRC + C of Fig. 4 (tested to rounding) when both start at sample 0.  With a later
activation they differ by design when ``n >= 1``: the PRC's ``E`` is forced to 0 before
activation, so it then sees a jump of ``E[k_on]``, learns it as a step and repeats it one period
later; on differences the predictive scheme starts bumpless (what ``d̂`` had reached at the
activation, a polynomial of degree ``n - 1``, is left to ``C`` and the plant's integrators).  On
a stable plant (``n = 0``) the predictor sees ``d̂`` itself from the activation on, its level
included, as the PRC does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._validate import check_same_ts
from ..difference import DifferenceEquation, sparse_terms
from .eventswitch import EventSwitch
from ..io.output import write_columns
from ..plants import DiscretePlant
from .predictors import Predictor
from ..loop import close_loop
from ..schemes import as_difference, describe_gain, plant_difference
from ..switching import FixedMode

__all__ = ["PredictiveController", "PredictiveBatch", "PredictiveResult", "simulate_predictive",
           "check_predictive_model", "check_predictive_parts", "difference_polynomial"]


def check_predictive_model(model: DiscretePlant) -> tuple[int, np.ndarray]:
    """``(n, A0)`` of a model of the paper's scope, ``A = (1 - z^-1)^n A0`` (eq. (1), module docstring).

    Parameters
    ----------
    model : DiscretePlant
        The nominal ``P̂ = z^-d B / A`` (gain 1).

    Returns
    -------
    n : int
        The integrators of the model, :meth:`~repswitch.plants.DiscretePlant.integrator_order`
        (0: a stable plant).
    A0 : ndarray
        :meth:`~repswitch.plants.DiscretePlant.reduced_denominator`, roots strictly inside the
        unit circle.

    Raises
    ------
    ValueError
        Not a nominal :class:`~repswitch.plants.DiscretePlant`; a zero of ``B`` on or outside the
        unit circle (``P̂^-1`` would be unstable); a pole on or outside the unit circle other than
        the integrators at ``z = 1`` (an unstable plant, or an undamped oscillator such as a pole at
        ``z = -1``): the controller runs the model copy ``z^-d B / A0`` open loop and cancels
        ``A0`` by ``P̂^-1``, so such a pole would be a mode of the closed loop that no feedback moves.
    """
    if not isinstance(model, DiscretePlant):
        raise ValueError(f"model must be a DiscretePlant, got {type(model).__name__}")
    if model.gain != 1.0:
        raise ValueError("model must be the nominal P̂ (gain 1); put delta into the true plant")
    if not model.is_minimum_phase():
        raise ValueError(f"model must be minimum phase (|zeros of B| < 1) for P̂^-1, zeros are "
                         f"{np.round(model.zeros, 4).tolist()}")
    if not model.is_stable_or_integral():
        a0 = model.reduced_denominator()
        bad = ", ".join(f"{p.real:.4g}" if abs(p.imag) < 1e-12 else f"{p.real:.4g}{p.imag:+.4g}j"
                        for p in np.roots(a0) if abs(p) >= 1 - 1e-9)
        raise ValueError("the predictive scheme needs a model that is stable or has integral effect "
                         "(A = (1 - z^-1)^n A0 with every root of A0 strictly inside the unit circle): the model "
                         "copy z^-d B/A0 in the controller runs open loop, so a pole on or outside the unit circle "
                         "other than the integrators at z = 1 would be a closed-loop mode no feedback moves; "
                         f"the model has {model.integrator_order()} integrator(s) and the poles {bad} "
                         "(|z| >= 1)")
    return model.integrator_order(), model.reduced_denominator()


def check_predictive_parts(model: DiscretePlant, predictor: Predictor, switching) -> np.ndarray:
    """Check the model (:func:`check_predictive_model`), the predictor (horizon ``d``; on a stable
    model, one that takes levels: not :attr:`~repswitch.predictive.predictors.base.Predictor.needs_increments`)
    and the switch rule of the predictive scheme; return ``(n, A0)``."""
    out = check_predictive_model(model)
    if not isinstance(predictor, Predictor):
        raise ValueError(f"predictor must be a repswitch.predictive.predictors.Predictor, got {type(predictor).__name__}")
    if predictor.horizon != model.d:
        raise ValueError(f"the predictor's horizon must be the model delay d = {model.d}, got {predictor.horizon}")
    if out[0] == 0 and predictor.needs_increments:
        raise ValueError(f"predictor {type(predictor).__name__} learns from increments (an input without a constant "
                         "level) and a stable model (no integrator) gives the predictor the disturbance estimate "
                         "itself: use the period memory (PeriodMemory, 'memory') or no predictor ('none') on a "
                         "stable plant")
    if switching is not None and not isinstance(switching, (EventSwitch, FixedMode)):
        raise ValueError(f"switching must be an EventSwitch, a FixedMode or None, got {type(switching).__name__}")
    return out


def difference_polynomial(n: int) -> np.ndarray:
    """Coefficients of ``Δ^n = (1 - z^-1)^n`` in ascending powers of ``z^-1`` (``[1.]`` for ``n = 0``)."""
    out = np.array([1.0])
    for _ in range(n):
        out = np.convolve(out, [1.0, -1.0])
    return out


class _DeltaPower:
    """``Δ^j x`` per sample, ``Δ = 1 - z^-1``, for an integer ``j``: ``j`` cascaded first differences
    ``x[k] - x[k-1]`` (``j > 0``), ``-j`` running sums (``j < 0``), ``x`` itself (``j = 0``).

    Values may be floats or arrays (a batch); zero initial conditions.  The running sums are
    marginally stable: they serve only the switching law's input (``Δ^(1-n) r_n``, bounded when
    the loop is), never the loop.
    """

    def __init__(self, j: int):
        self.j = int(j)
        self._mem = [0.0] * abs(self.j)

    def step(self, x):
        """``(Δ^j x)[k]`` for ``x[k]``, then advance."""
        mem = self._mem
        if self.j > 0:
            for i, prev in enumerate(mem):
                mem[i], x = x, x - prev
        else:
            for i, acc in enumerate(mem):
                x = acc + x
                mem[i] = x
        return x


class _PredictiveSteps:
    """One sample of the predictive scheme (module docstring), written once for one run and for a batch.

    :class:`PredictiveController` and :class:`PredictiveBatch` build the same blocks (``_ref_model``
    ``Yth = P̂ Uref``, ``_cref``, ``_c``, ``_diff_y`` ``Δ^n Yd``, ``_model_inc`` ``z^-d (B / A0) Uc``,
    ``_p_delay`` ``z^-d``, ``_inverse`` ``-(A0 / B)``, ``_law_input`` ``Δ^(1-n)``), the predictor and the
    law's runner; they differ only in what a
    switch state is (a bool, or one per run), given by :meth:`_finite`, :meth:`_idle` and
    :meth:`_learn`.  Both step through the same operations in the same order, hence the same numbers.
    """

    SIGNALS = ("u", "yth", "uref", "uc", "ur", "v", "p_inc", "residual", "detector", "sigma", "switch")

    def step(self, r, y, active=True):
        """One sample: the values named by :attr:`SIGNALS` for reference ``R[k]``, measurement ``Yd[k]``.

        ``Yth = P̂ Uref``, ``Uref = Cref (R - Yth)``, ``Uc = C (Yth - Yd)``; ``r_n = Δ^n Yd -
        z^-d (B / A0) Uc``, its increment ``r̃ = Δ^(1-n) r_n`` drives the law, ``v = r_n + z^-d p̃`` the
        predictor (learning while the switch is open), and ``U = Uc - (A0 / B) p̃`` (module
        docstring).  ``active`` False (before the activation): the predictor and the law neither
        act nor learn.
        """
        if not self._finite(r, y):
            raise ValueError(f"the reference r and the measurement y must be finite, got r = {r!r}, y = {y!r}")
        yth = self._ref_model.output()
        uref = self._cref.step(r - yth)
        self._ref_model.push(uref, yth)
        uc = self._c.step(yth - y)
        dm = self._model_inc.output()
        r_n = self._diff_y.step(y) - dm
        residual = self._law_input.step(r_n)
        expected = self._p_delay.output()
        v = r_n + expected
        if self._runner is not None and active:
            s, sigma, closed = self._runner.step(residual)
        else:
            s, sigma, closed = 0.0, np.nan, self._idle(active)
        p_inc = self.predictor.step(v, learn=self._learn(closed)) if active else 0.0
        ur = self._inverse.step(p_inc)
        self._p_delay.push(p_inc, expected)
        self._model_inc.push(uc, dm)
        return uc + ur, yth, uref, uc, ur, v, p_inc, residual, s, sigma, closed


class PredictiveController(_PredictiveSteps):
    """The predictive scheme, one sample at a time (see the module docstring).

    Parameters
    ----------
    model : DiscretePlant
        ``P̂ = z^-d B/A``, minimum phase, stable or with ``n >= 1`` integrators
        (:func:`check_predictive_model`; the endoscope axis: ``n = 1``).
    predictor : Predictor
        Predictor of ``Δ^n d̂`` (module docstring), horizon ``d``; reset on construction.
    C, Cref : float or discrete SISO LTI
        Feedback and feedforward controllers (the paper: gains 4).
    switching : EventSwitch, FixedMode or None
        ``None``: never closed; ``FixedMode(1 | 2)``: held open / closed (the two loops of the
        state space); ``EventSwitch``: the law for real motion.
    reset_predictor : bool
        Reset the predictor (signal memory and parameters) first; ``False`` keeps what it learnt
        (e.g. to run a frozen, trained predictor).
    """

    def __init__(self, model: DiscretePlant, predictor: Predictor, C=4.0, Cref=4.0, switching=None,
                 reset_predictor: bool = True):
        n_int, a0 = check_predictive_parts(model, predictor, switching)
        self.model, self.predictor, self.switching = model, predictor, switching
        self.C, self.Cref = C, Cref
        Ts, d, b0 = model.Ts, model.d, model.b[0]
        if reset_predictor:
            predictor.reset()
        self._ref_model = plant_difference(model, 1.0)
        self._cref = as_difference(Cref, Ts, "Cref")
        self._c = as_difference(C, Ts, "C")
        self._diff_y, self._law_input = _DeltaPower(n_int), _DeltaPower(1 - n_int)
        # z^-d (B / A0) Uc = Δ^n P̂ Uc
        self._model_inc = DifferenceEquation(sparse_terms(model.b, offset=d), sparse_terms(a0[1:], offset=1))
        self._p_delay = DifferenceEquation([(d, 1.0)])
        # Ur = -(A0 / B) p̃
        self._inverse = DifferenceEquation(sparse_terms(-a0 / b0), sparse_terms(model.b[1:] / b0, offset=1))
        self._runner = switching.runner() if isinstance(switching, EventSwitch) else None
        self._fixed_closed = isinstance(switching, FixedMode) and switching.mode == 2

    def _finite(self, r, y) -> bool:
        """Whether ``R[k]`` and ``Yd[k]`` are finite."""
        return math.isfinite(r) and math.isfinite(y)

    def _idle(self, active):
        """The switch while the law does not run: closed only when held closed (``FixedMode(2)``)."""
        return self._fixed_closed and active

    @staticmethod
    def _learn(closed):
        """The predictor learns while the switch is open."""
        return not closed

    def settings(self) -> dict:
        """JSON-serialisable settings."""
        out = {"scheme": "predictive", "Ts": self.model.Ts, "d": self.model.d, "C": describe_gain(self.C),
               "Cref": describe_gain(self.Cref), **self.predictor.describe()}
        if isinstance(self.switching, EventSwitch):
            out["switching"] = self.switching.describe()
        elif isinstance(self.switching, FixedMode):
            out["switching"] = {"fixed_mode": self.switching.mode}
        return out


class PredictiveBatch(_PredictiveSteps):
    """``size`` runs of one :class:`PredictiveController` configuration, stepped together.

    Same constructor arguments as :class:`PredictiveController` (a fresh predictor and law), plus
    ``size`` and the per-run ``noise_std`` of an :class:`EventSwitch` (its threshold floor; default
    the law's).  ``step(r, y, active)`` takes the common reference ``R[k]`` and the ``(B,)``
    measurements and returns the values named by :attr:`SIGNALS`, each a ``(B,)`` array or a number
    common to all runs: row by row, what :meth:`PredictiveController.step` returns for that run
    alone (the same blocks and operations; the predictor and the law run batched,
    :meth:`repswitch.predictive.predictors.RLSPredictor.batch`, :meth:`repswitch.predictive.eventswitch.EventSwitch.batch_runner`).
    Driven by :func:`repswitch.loop.close_loop_batch`; the predictor must have a ``batch`` method.
    """

    def __init__(self, model: DiscretePlant, predictor: Predictor, C=4.0, Cref=4.0, switching=None, *,
                 size: int, noise_std=None):
        one = PredictiveController(model, predictor, C, Cref, switching)       # checks, fresh blocks
        if not hasattr(predictor, "batch"):
            raise ValueError(f"{type(predictor).__name__} has no batched form")
        self.model, self.switching, self.size = model, switching, size
        self.predictor = predictor.batch(size)
        self._ref_model, self._cref, self._c = one._ref_model, one._cref, one._c
        self._model_inc, self._p_delay, self._inverse = one._model_inc, one._p_delay, one._inverse
        self._diff_y, self._law_input = one._diff_y, one._law_input
        self._runner = switching.batch_runner(size, noise_std) if isinstance(switching, EventSwitch) else None
        self._fixed_closed = one._fixed_closed
        self.rows = np.ones(size, dtype=bool)

    @property
    def rows(self):
        """The runs still alive (a run that diverged is given up: the others go on)."""
        return self._rows

    @rows.setter
    def rows(self, rows):
        self._rows = np.asarray(rows, dtype=bool)
        self._all = bool(self._rows.all())
        for part in (self.predictor, self._runner):
            if part is not None and hasattr(part, "rows"):
                part.rows = self._rows

    def _finite(self, r, y) -> bool:
        """Whether ``R[k]`` and the measurements of the runs still alive are finite."""
        return math.isfinite(r) and np.isfinite(y if self._all else y[self._rows]).all()

    def _idle(self, active):
        """The switches while the law does not run, one per run (see :meth:`PredictiveController._idle`)."""
        return np.full(self.size, self._fixed_closed and active)

    @staticmethod
    def _learn(closed):
        """Each run's predictor learns while its switch is open."""
        return ~closed


@dataclass
class PredictiveResult:
    """Signals of a run of the predictive scheme (arrays of shape ``(n,)``).

    ``y`` measured output ``Yd``; ``v`` the predictor's input ``Δ^n d̂`` (``n`` the model's integrators:
    the increment of the disturbance estimate on the endoscope axis, the estimate itself on a stable
    plant); ``p_inc`` the predictor's output ``p̃ = Δ^n p``; ``residual`` the law's input ``r̃``, the
    increment of the prediction error; ``detector`` ``S_w``; ``sigma`` the threshold;
    ``switch`` 1 while closed.  Other names as in :class:`repswitch.schemes.SimulationResult`.
    """

    t: np.ndarray
    r: np.ndarray
    d: np.ndarray
    y: np.ndarray
    yth: np.ndarray
    u: np.ndarray
    uref: np.ndarray
    uc: np.ndarray
    ur: np.ndarray
    v: np.ndarray
    p_inc: np.ndarray
    residual: np.ndarray
    detector: np.ndarray
    sigma: np.ndarray
    switch: np.ndarray
    settings: dict = field(default_factory=dict)

    COLUMNS = ("t", "r", "d", "y", "yth", "u", "uref", "uc", "ur", "v", "p_inc", "residual", "detector", "sigma",
               "switch")
    #: Columns that are NaN where they are not defined, written as empty fields by :meth:`to_csv`; here
    #: ``sigma``, the threshold, while no switching law runs (before the scheme's activation ``k_on``, and
    #: throughout without a law, e.g. C alone).
    UNDEFINED = ("sigma",)

    @property
    def error(self) -> np.ndarray:
        """Image error ``Yd - R`` (px)."""
        return self.y - self.r

    def to_csv(self, path) -> None:
        """Write :attr:`COLUMNS` with full float precision, atomically (:func:`repswitch.io.output.write_columns`);
        an undefined value of :attr:`UNDEFINED` is an empty field."""
        write_columns(path, self.COLUMNS, [getattr(self, c) for c in self.COLUMNS], undefined=self.UNDEFINED)


def simulate_predictive(controller: PredictiveController, r, d, *, noise=None, delta: float = 0.0,
                        plant: DiscretePlant | None = None, k_on: int = 0, pixel_size: float = 0.0,
                        Ts: float | None = None) -> PredictiveResult:
    """Close the loop of ``controller`` on ``(1 + delta) plant`` with output disturbance ``d``.

    Parameters
    ----------
    controller : PredictiveController
    r, d : 1-D arrays
        Reference and output disturbance (px) at the loop rate.
    noise : 1-D array, optional
        Measurement noise (px) added to the measured output.
    delta : float
        Gain error of the true plant, eq. (21).
    plant : DiscretePlant, optional
        The true plant before the gain error (default: the controller's model).
    k_on : int
        First sample at which the predictor acts and learns.
    pixel_size : float
        Quantisation step of the measurement, px (0: none).
    Ts : float, optional
        Sampling period of the signals (checked against the model's).
    """
    if not isinstance(controller, PredictiveController):
        raise ValueError(f"controller must be a PredictiveController, got {type(controller).__name__}")
    plant = controller.model if plant is None else plant
    if not isinstance(plant, DiscretePlant):
        raise ValueError(f"plant must be a DiscretePlant, got {type(plant).__name__}")
    Ts = check_same_ts(plant=plant.Ts, model=controller.model.Ts, signals=controller.model.Ts if Ts is None else Ts)
    cols = close_loop(controller, plant, r, d, noise=noise, delta=delta, pixel_size=pixel_size, k_on=k_on)
    n = cols["y"].size
    return PredictiveResult(t=np.arange(n) * Ts, r=np.asarray(r, dtype=float).copy(), d=np.asarray(d, dtype=float).copy(),
                            **cols, settings=dict(controller.settings(), delta=float(delta), k_on=int(k_on),
                                                  pixel_size=float(pixel_size)))
