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

Everything runs on increments (:mod:`repswitch.predictive.predictors.base`): with ``A = (1 - z^-1) A'``,

    r̃ = Δ Yd - z^-d (B / A') Uc          (increment of the prediction residual, = -Δ E)
    v  = r̃ + z^-d p̃                       (increment of d̂: exact, P̂ Ur = -z^-d p)
    p̃ = predictor(v, learn = switch open)
    Ur = -(A' / B) p̃,    U = Uc + Ur

so the controller holds no integrator and the closed loop has no hidden mode at ``z = 1``.  The
loop characteristic factor with the predictor frozen, ``p̃ = F v``, is
``1 + (1 + delta) P̂ C + delta F z^-d`` (switch open): the prediction enters the stability of the
loop only through the gain error.  With ``F = Q z^-(N-d)`` (the period memory) this is the
paper's eq. (8) denominator, and the scheme *is* the PRC + C of Fig. 4 (tested to rounding)
when both start at ``k = 0``.  With a later activation they differ by design: the PRC's ``E`` is
forced to 0 before activation, so it then sees a jump of ``E[k_on]``, learns it as a step and
repeats it one period later; on increments the predictive scheme starts bumpless.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._validate import check_same_ts
from ..difference import DifferenceEquation, sparse_terms
from .eventswitch import EventSwitch
from ..io.output import write_columns
from ..plants import DiscretePlant, divide_by_one_minus_z
from .predictors import Predictor
from ..loop import close_loop
from ..schemes import as_difference, describe_gain, plant_difference
from ..switching import FixedMode

__all__ = ["PredictiveController", "PredictiveBatch", "PredictiveResult", "simulate_predictive",
           "check_predictive_model", "check_predictive_parts"]


def check_predictive_model(model: DiscretePlant) -> np.ndarray:
    """``A' = A / (1 - z^-1)`` of a minimum-phase model with exactly one integrator (eq. (1))."""
    if not isinstance(model, DiscretePlant):
        raise ValueError(f"model must be a DiscretePlant, got {type(model).__name__}")
    if model.gain != 1.0:
        raise ValueError("model must be the nominal P̂ (gain 1); put delta into the true plant")
    if not model.is_minimum_phase():
        raise ValueError(f"model must be minimum phase (|zeros of B| < 1) for P̂^-1, zeros are "
                         f"{np.round(model.zeros, 4).tolist()}")
    if model.integrator_order() != 1 or not model.is_stable_or_integral():
        raise ValueError("the predictive scheme needs a model with exactly one integrator and otherwise stable "
                         f"poles (the endoscope axis Ts z^-4/(1 - z^-1)); poles are {np.round(model.poles, 4).tolist()}")
    return divide_by_one_minus_z(model.a)


def check_predictive_parts(model: DiscretePlant, predictor: Predictor, switching) -> np.ndarray:
    """Check the model (:func:`check_predictive_model`), the predictor (horizon ``d``) and the switch
    rule of the predictive scheme; return ``A'``."""
    a_red = check_predictive_model(model)
    if not isinstance(predictor, Predictor):
        raise ValueError(f"predictor must be a repswitch.predictive.predictors.Predictor, got {type(predictor).__name__}")
    if predictor.horizon != model.d:
        raise ValueError(f"the predictor's horizon must be the model delay d = {model.d}, got {predictor.horizon}")
    if switching is not None and not isinstance(switching, (EventSwitch, FixedMode)):
        raise ValueError(f"switching must be an EventSwitch, a FixedMode or None, got {type(switching).__name__}")
    return a_red


class _PredictiveSteps:
    """One sample of the predictive scheme (module docstring), written once for one run and for a batch.

    :class:`PredictiveController` and :class:`PredictiveBatch` build the same blocks (``_ref_model``
    ``Yth = P̂ Uref``, ``_cref``, ``_c``, ``_model_inc`` ``z^-d (B / A') Uc``, ``_p_delay`` ``z^-d``,
    ``_inverse`` ``-(A' / B)``), the predictor and the law's runner; they differ only in what a
    switch state is (a bool, or one per run), given by :meth:`_finite`, :meth:`_idle` and
    :meth:`_learn`.  Both step through the same operations in the same order, hence the same numbers.
    """

    SIGNALS = ("u", "yth", "uref", "uc", "ur", "v", "p_inc", "residual", "detector", "sigma", "switch")

    def step(self, r, y, active=True):
        """One sample: the values named by :attr:`SIGNALS` for reference ``R[k]``, measurement ``Yd[k]``.

        ``Yth = P̂ Uref``, ``Uref = Cref (R - Yth)``, ``Uc = C (Yth - Yd)``; the residual increment
        ``r̃ = Δ Yd - z^-d (B / A') Uc`` drives the law, ``v = r̃ + z^-d p̃`` the predictor (learning
        while the switch is open), and ``U = Uc - (A' / B) p̃``.  ``active`` False (before the
        activation): the predictor and the law neither act nor learn.
        """
        if not self._finite(r, y):
            raise ValueError(f"the reference r and the measurement y must be finite, got r = {r!r}, y = {y!r}")
        yth = self._ref_model.output()
        uref = self._cref.step(r - yth)
        self._ref_model.push(uref, yth)
        uc = self._c.step(yth - y)
        dm = self._model_inc.output()
        residual = (y - self._y_prev) - dm
        self._y_prev = y
        expected = self._p_delay.output()
        v = residual + expected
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
        ``P̂ = z^-d B/A`` with one integrator (the endoscope axis).
    predictor : Predictor
        Predictor of the disturbance estimate, horizon ``d``; reset on construction.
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
        a_red = check_predictive_parts(model, predictor, switching)
        self.model, self.predictor, self.switching = model, predictor, switching
        self.C, self.Cref = C, Cref
        Ts, d, b0 = model.Ts, model.d, model.b[0]
        if reset_predictor:
            predictor.reset()
        self._ref_model = plant_difference(model, 1.0)
        self._cref = as_difference(Cref, Ts, "Cref")
        self._c = as_difference(C, Ts, "C")
        # z^-d (B / A') Uc: the increment of the model output P̂ Uc
        self._model_inc = DifferenceEquation(sparse_terms(model.b, offset=d), sparse_terms(a_red[1:], offset=1))
        self._p_delay = DifferenceEquation([(d, 1.0)])
        # Ur = -(A' / B) p̃
        self._inverse = DifferenceEquation(sparse_terms(-a_red / b0), sparse_terms(model.b[1:] / b0, offset=1))
        self._y_prev = 0.0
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
        self._y_prev = 0.0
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

    ``y`` measured output ``Yd``; ``v`` increment of the disturbance estimate; ``p_inc`` the
    predictor's output ``p̃``; ``residual`` ``r̃``; ``detector`` ``S_w``; ``sigma`` the threshold;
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

    @property
    def error(self) -> np.ndarray:
        """Image error ``Yd - R`` (px)."""
        return self.y - self.r

    def to_csv(self, path) -> None:
        """Write :attr:`COLUMNS` with full float precision, atomically (:func:`repswitch.io.output.write_columns`)."""
        write_columns(path, self.COLUMNS, [getattr(self, c) for c in self.COLUMNS])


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
