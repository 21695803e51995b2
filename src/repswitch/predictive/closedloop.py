"""Closed-loop state space of the predictive scheme with the predictor frozen, both switch modes.

With its adaptation frozen the predictor is an LTI filter ``p̃ = F_i(z^-1) v`` in each mode
``i`` (``i = 1`` switch open: samples are learnt from; ``i = 2`` closed: event samples), see
:meth:`repswitch.predictive.predictors.Predictor.frozen`.  The loop is built, like the paper's
(:mod:`repswitch.closedloop`), by interconnecting component realisations with
:func:`control.interconnect`, never by hand:

* ``P``    plant ``(1 + delta) P̂``            input ``u``,   output ``yp``
* ``C``    feedback controller                 input ``ec``,  output ``uc``  (``ec = R - Yd``)
* ``Dy``   difference ``Δ^n = (1 - z^-1)^n``   input ``yd``,  output ``dy``
* ``Mi``   model difference ``z^-d B / A0``    input ``uc``,  output ``dm``
* ``F``    frozen predictor of the mode        input ``v``,   output ``pi``  (``v = dy - dm + pd``)
* ``Z``    delay ``z^-d``                      input ``pi``,  output ``pd``
* ``Inv``  ``-(A0 / B)``                       input ``pi``,  output ``ur``  (``u = uc + ur``)

with ``A = Δ^n A0`` the model's denominator, ``n`` its integrators (0 for a stable plant, 1 for the
endoscope axis; :mod:`repswitch.predictive.controller`).  Every block is stable; the plant's ``n``
integrators are cancelled by ``Δ^n`` on the way to ``v`` only and are moved by ``C``, so no
eigenvalue sits at ``z = 1``.

Inputs ``[R, D]``, outputs ``[Yd, E]`` with ``E = R - Yd``; as in Figs. 9-10 the reference enters
``C`` directly (``R`` plays ``Yth``).  The gain error enters one channel and the two modes differ
by one rank-one term (the predictors realise both modes in the same coordinates), so the
multiplier test of :mod:`repswitch.robustness.quadratic.kyp` applies unchanged; with the period memory
(``F_1 = Q z^-(N-d)``) mode 1 has the transfer function of the paper's Fig. 9 loop.  Both modes, affine
in ``delta``, are the polytope of a :class:`~repswitch.predictive.design.PredictiveDesign`
(``design.polytope(gain_at)``, from its :meth:`~repswitch.predictive.design.PredictiveDesign.mode_matrices`).
"""
from __future__ import annotations

import numpy as np

from .._validate import check_finite
from ..closedloop import controller_ss
from ..plants import check_gain_at
from ..plants import DiscretePlant
from ..prc import direct_form_ss
from .predictors import LinearPredictor, Predictor
from .controller import check_predictive_model, difference_polynomial

__all__ = ["frozen_modes", "predictive_loop", "certified_interval"]


def frozen_modes(predictor: Predictor) -> tuple[LinearPredictor, LinearPredictor]:
    """``(F_1, F_2)``: the frozen predictor with the switch open and closed, same coordinates."""
    if not isinstance(predictor, Predictor):
        raise ValueError(f"predictor must be a repswitch.predictive.predictors.Predictor, got {type(predictor).__name__}")
    f1, f2 = predictor.frozen(False), predictor.frozen(True)
    if f1.A.shape != f2.A.shape:
        raise ValueError(f"the frozen modes of {type(predictor).__name__} have different orders "
                         f"({f1.A.shape[0]} and {f2.A.shape[0]}): they must share one state")
    return f1, f2


def predictive_loop(model: DiscretePlant, frozen: LinearPredictor, C, delta: float, gain_at: str = "input"):
    """The closed loop with the frozen predictor ``frozen`` as a python-control ``StateSpace``.

    Parameters
    ----------
    model : DiscretePlant
        ``P̂``, minimum phase, stable or with integrators
        (:func:`~repswitch.predictive.controller.check_predictive_model`).
    frozen : LinearPredictor
        ``F_i`` of the mode (see :func:`frozen_modes`).
    C : float or LTI
        Feedback controller.
    delta : float
        Gain error of the true plant, eq. (21).
    gain_at : {"input", "output"}
        Where ``1 + delta`` enters the plant realisation.
    """
    import control

    n_int, a0 = check_predictive_model(model)
    if not isinstance(frozen, LinearPredictor):
        raise ValueError(f"frozen must be a LinearPredictor, got {type(frozen).__name__}")
    if frozen.horizon != model.d:
        raise ValueError(f"the predictor's horizon must be the model delay d = {model.d}, got {frozen.horizon}")
    check_gain_at(gain_at)
    delta = check_finite(delta, "delta")
    Ts, d, b0 = model.Ts, model.d, model.b[0]
    ss = lambda mats, u, y, name: control.ss(*mats, Ts, inputs=u, outputs=y, name=name)  # noqa: E731
    model_inc = np.convolve(np.r_[np.zeros(d), model.b], [1.0])
    blocks = [
        ss(model.with_gain_error(delta).state_space(gain_at), "u", "yp", "P"),
        controller_ss(C, Ts, "ec", "uc", "C"),
        ss(direct_form_ss(difference_polynomial(n_int), [1.0]), "yd", "dy", "Dy"),
        ss(direct_form_ss(model_inc, a0), "uc", "dm", "Mi"),
        ss(frozen.state_space(), "v", "pi", "F"),
        ss(direct_form_ss(np.r_[np.zeros(d), 1.0], [1.0]), "pi", "pd", "Z"),
        ss(direct_form_ss(-a0 / b0, model.b / b0), "pi", "ur", "Inv"),
    ]
    sj = control.summing_junction
    blocks += [sj(["yp", "d"], "yd", name="sum_yd"), sj(["r", "-yd"], "ec", name="sum_ec"),
               sj(["dy", "-dm", "pd"], "v", name="sum_v"), sj(["uc", "ur"], "u", name="sum_u"),
               sj(["r", "-yd"], "et", name="sum_et")]
    return control.interconnect(blocks, inputs=["r", "d"], outputs=["yd", "et"], name="predictive",
                                check_unused=False)


def certified_interval(design, method: str = "bisection", gain_at: str = "input", tol: float = 0.001, progress=None,
                       modes=None, intervals=None):
    """Largest ``[delta_min, delta_max]`` on which the frozen loop is certified quadratically stable.

    The quadratic test (16) of the paper on both switch modes of the frozen predictive loop, by the
    multiplier / KYP test (:class:`repswitch.robustness.quadratic.kyp.MultiplierTest`, every certificate
    re-checked by ``eigvalsh``), searched along the path of :func:`repswitch.robustness.search_interval`
    inside the per-mode spectral-radius limits.  Covers a gain error that may even vary in time
    within the interval and any switching between the two modes, *with the predictor's
    parameters frozen*; the adaptation itself is not covered.  Returns the
    :class:`~repswitch.robustness.maps.search.SearchResult`.

    Parameters
    ----------
    design : PredictiveDesign
        The design (:class:`~repswitch.predictive.design.PredictiveDesign`), its predictor frozen as it is
        now: the loop is ``design.polytope(gain_at)``.
    method, tol, progress
        As for :func:`~repswitch.robustness.maps.search.search_interval`.
    gain_at : {"input", "output"}
        Where ``1 + delta`` enters the plant realisation.
    modes, intervals
        ``design.polytope(gain_at)`` and its per-mode spectral intervals
        (:func:`repswitch.robustness.bounds.spectral.mode_intervals`, ``reach=1.5``), if already computed.

    Raises
    ------
    ValueError
        ``design`` is not a predictive design (a design with a ``predictor`` and ``polytope``).
    """
    from ..robustness.quadratic.kyp import MultiplierTest
    from ..robustness.maps.region import search_limits
    from ..robustness.maps.search import search_interval

    if not (isinstance(getattr(design, "predictor", None), Predictor) and callable(getattr(design, "polytope", None))):
        raise ValueError(f"design must be a PredictiveDesign (repswitch.predictive.design), "
                         f"got {type(design).__name__}")
    modes = design.polytope(gain_at) if modes is None else modes
    return search_interval(MultiplierTest(modes), method=method, tol=tol, limits=search_limits(modes, intervals),
                           progress=progress)
