"""Closed-loop state space of the switched scheme, paper Figs. 9 and 10, eqs. (14)-(20).

The loops are built by interconnecting the component realisations with
python-control's :func:`control.interconnect` (no hand transcription of (17)-(20)):

* ``P``   plant ``(1 + delta) P̂``         input ``u``,  output ``yp``   (state ``Xp``)
* ``Cr``  PRC, minimal realisation       input ``e``,  output ``ur``   (state ``Xr``)
* ``L``   learning part ``P̂^-1 Q z^-N``   input ``e``,  output ``url``  (state ``Xl``)
* ``P̂``   model                          input ``um``, output ``ym``   (state ``Xp̂``)
* ``C``   standard feedback controller   input ``ec``, output ``uc``   (state ``Xc``)

with ``Yd = yp + D``, PRC input ``e = ym - Yd`` (model output minus measured output,
eq. (7)), ``ec = R - Yd``, and

* mode 1 (switch open):   ``u = uc + ur``,        ``um = uc``;
* mode 2 (switch closed): ``u = uc + ur - url``,  ``um = uc - url``.

Inputs ``[R, D]``, outputs ``[Yd, E]`` with ``E = R - Yd`` (eq. (18)); the state is
ordered ``[Xp; Xr; Xl; Xp̂; Xc]`` as in the paper.  As in Figs. 9-10 the reference
enters ``C`` directly (no feedforward model): ``R`` plays the role of ``Yth``.
"""
from __future__ import annotations

import numbers

import numpy as np

from ._validate import check_choice, check_finite
from .plants import DiscretePlant
from .prc import RepetitiveController, direct_form_ss

__all__ = ["check_controller", "controller_ss", "loop_poles", "check_stabilises", "loop_blocks", "switched_loop",
           "scheme_controller", "prc_loop", "mode_matrices",
           "spectral_radius"]


def check_controller(C, Ts: float, name: str):
    """Return the controller ``C`` (a gain as a float); raise unless it is a finite real gain or a
    discrete SISO python-control system with ``dt = Ts``."""
    if isinstance(C, numbers.Real) and not isinstance(C, bool):
        return check_finite(C, name)
    import control

    if not isinstance(C, (control.TransferFunction, control.StateSpace)):
        raise ValueError(f"{name} must be a real gain or a python-control LTI system, got {type(C).__name__}")
    if C.ninputs != 1 or C.noutputs != 1:
        raise ValueError(f"{name} must be SISO, got {C.ninputs} inputs and {C.noutputs} outputs")
    if not C.isdtime() or not np.isclose(C.dt, Ts):
        raise ValueError(f"{name} must be discrete with dt = Ts = {Ts}, got dt = {C.dt}")
    return C


def controller_ss(C, Ts: float, inputs: str, outputs: str, name: str):
    """A python-control ``StateSpace`` for a gain or a discrete LTI controller with ``dt = Ts``
    (checked by :func:`check_controller`)."""
    import control

    C = check_controller(C, Ts, name)
    if isinstance(C, float):
        return control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[C]], Ts,
                          inputs=inputs, outputs=outputs, name=name)
    s = control.ss(C)
    return control.ss(s.A, s.B, s.C, s.D, Ts, inputs=inputs, outputs=outputs, name=name)


def _plant_ss(plant: DiscretePlant, name, u, y, gain_at):
    import control

    return control.ss(*plant.state_space(gain_at), plant.Ts, inputs=u, outputs=y, name=name)


def loop_poles(model: DiscretePlant, C) -> np.ndarray:
    """Poles of the loop of ``model`` and the controller ``C`` (the roots of ``1 + P̂ C``): of
    ``Yd = P C / (1 + P C) Yth`` in eq. (9) for ``C``, of the ideal response ``Yth = P̂ Cref /
    (1 + P̂ Cref) R`` of Fig. 3 for ``Cref``; every state of both realisations counts."""
    import control

    loop = control.feedback(controller_ss(C, model.Ts, "e", "u", "C") * _plant_ss(model, "P_hat", "u", "y", "input"), 1)
    return np.linalg.eigvals(np.asarray(loop.A)) if loop.nstates else np.zeros(0)


def check_stabilises(model: DiscretePlant, C, name: str, note: str = "") -> None:
    """Raise when a pole of the loop of ``model`` and ``C`` (:func:`loop_poles`) is outside the unit
    circle (by more than ``1e-9``); the message gives those poles and ``note``.  A pole on the circle
    is allowed: ``C = 0`` on an integral model (no feedback, as in the PRC and feedforward schemes)."""
    poles = loop_poles(model, C)
    bad = poles[np.abs(poles) > 1 + 1e-9]
    if bad.size:
        shown = ", ".join(f"{complex(p).real:.6g}{complex(p).imag:+.6g}j (|p| = {abs(p):.6g})" for p in bad)
        given = f"{name} = {C:g}" if isinstance(C, numbers.Real) else f"the {type(C).__name__} {name}"
        raise ValueError(f"{name} must not destabilise the model (no pole of 1 + P̂ {name} outside the unit "
                         f"circle); {given}{note} gives the pole(s) {shown}")


def _event_reference_ss(N: int, mode: int):
    """``(A, B, C, D)`` of the event's reference (:class:`~repswitch.prc.GatedRepetitiveLaw`): state
    ``Rd[k - 1] ... Rd[k - N]``, input ``Ed``, output ``X = s (Ed - Rd[k - N])`` with ``s = mode - 1``;
    ``Rd = Ed`` open (a shift register), ``Rd[k] = Rd[k - N]`` closed (a repetition)."""
    s = mode - 1.0
    A = np.eye(N, k=-1)
    A[0, -1] = s
    B = np.zeros((N, 1))
    B[0, 0] = 1.0 - s
    C = np.zeros((1, N))
    C[0, -1] = -s
    return A, B, C, np.array([[s]])


def _gated_prc_blocks(prc: RepetitiveController, mode: int):
    """The PRC and the event memory of the memory gate (:class:`~repswitch.prc.GatedRepetitiveLaw`):
    the delay ``z^-Ld``; ``G`` and ``1 / M`` (:meth:`~repswitch.prc.RepetitiveController.gated_tf`) on
    ``Ed`` (output ``ur``, the minimal ``Cr`` of (2)); the event's reference (output ``X``), a second
    ``G`` and the event memory ``1 / M`` (output ``ue``).  Input ``e``."""
    import control

    gnum, gden, memory = prc.gated_tf()
    Ts = prc.Ts
    delay = np.zeros(prc.learning_delay + 1)
    delay[-1] = 1.0
    return [control.ss(*direct_form_ss(delay, [1.0]), Ts, inputs="e", outputs="ed", name="delay"),
            control.ss(*direct_form_ss(gnum, gden), Ts, inputs="ed", outputs="urg", name="G"),
            control.ss(*direct_form_ss([1.0], memory), Ts, inputs="urg", outputs="ur", name="memory"),
            control.ss(*_event_reference_ss(prc.N, mode), Ts, inputs="ed", outputs="x", name="reference"),
            control.ss(*direct_form_ss(gnum, gden), Ts, inputs="x", outputs="ux", name="G_event"),
            control.ss(*direct_form_ss([1.0], memory), Ts, inputs="ux", outputs="ue", name="event_memory")]


def loop_blocks(prc: RepetitiveController, C, delta: float, mode: int, gain_at: str = "input",
                gate: str = "action") -> list:
    """The blocks of the closed loop of Fig. 9 (``mode=1``) or Fig. 10 (``mode=2``), not yet connected.

    :func:`switched_loop` interconnects them; the two-axis loop
    (:func:`repswitch.jacobian.loop.two_axis_loop`) connects one set per image axis.  Arguments as in
    :func:`switched_loop`.

    Returns
    -------
    list of control.StateSpace
        The plant first (name ``"P"``, input ``u``, output ``yp``), then the blocks of the other
        states in the order of the state vector, then the summing junctions.  External signals:
        ``r``, ``d`` in; ``yd``, ``et`` out.
    """
    import control

    check_choice(gate, "gate", ("action", "memory"))
    if mode not in (1, 2):
        raise ValueError(f"mode must be 1 (switch open) or 2 (switch closed), got {mode!r}")
    delta = check_finite(delta, "delta")
    Ts = prc.Ts
    P = _plant_ss(prc.model.with_gain_error(delta), "P", "u", "yp", gain_at)
    M = _plant_ss(prc.model, "P_hat", "um", "ym", "input")
    Cc = controller_ss(C, Ts, "ec", "uc", "C")
    sj = control.summing_junction
    if gate == "memory":
        return [P, *_gated_prc_blocks(prc, mode), M, Cc,
                sj(["yp", "d"], "yd", name="sum_yd"), sj(["ym", "-yd"], "e", name="sum_e"),
                sj(["r", "-yd"], "ec", name="sum_ec"), sj(["uc", "ur", "-ue"], "u", name="sum_u"),
                sj(["uc", "-ue"], "um", name="sum_um"), sj(["r", "-yd"], "et", name="sum_et")]
    url = ["-url"] if mode == 2 else []
    return [
        P, prc.to_ss("repetitive"), prc.to_ss("learning"), M, Cc,
        sj(["yp", "d"], "yd", name="sum_yd"),
        sj(["ym", "-yd"], "e", name="sum_e"),
        sj(["r", "-yd"], "ec", name="sum_ec"),
        sj(["uc", "ur"] + url, "u", name="sum_u"),
        sj(["uc"] + url, "um", name="sum_um"),
        sj(["r", "-yd"], "et", name="sum_et"),
    ]


def switched_loop(prc: RepetitiveController, C, delta: float, mode: int, gain_at: str = "input",
                  gate: str = "action"):
    """Closed loop of Fig. 9 (``mode=1``) or Fig. 10 (``mode=2``) as a python-control ``StateSpace``.

    Parameters
    ----------
    prc : RepetitiveController
        PRC built on the model ``P̂``.
    C : float or LTI
        Standard feedback controller ``C(z^-1)``.
    delta : float
        Gain error of the true plant ``P = (1 + delta) P̂``, eq. (21).
    mode : {1, 2}
        Switch open (1) or closed (2).
    gain_at : {"input", "output"}
        Where ``1 + delta`` enters the plant realisation (same transfer function).
    gate : {"action", "memory"}
        What the closed switch acts on (:class:`~repswitch.switching.SwitchingLaw`).  ``"action"``:
        Figs. 9-10, state ``[Xp; Xr; Xl; Xp̂; Xc]``.  ``"memory"``: ``Cr`` realised as the delay
        ``z^-Ld`` (state ``Xd``), ``G`` (``Xg``) and the memory ``1 / M`` (``Xm``) in series; the event's
        reference (``Xx``, the only block the switch changes), a second ``G`` (``Xge``) and the event
        memory ``1 / M`` (``Xe``) on the delay's output; ``u = uc + ur - ue`` and ``um = uc - ue`` in both
        modes; state ``[Xp; Xd; Xg; Xm; Xx; Xge; Xe; Xp̂; Xc]`` (python-control's order of the blocks).  Both modes have the roots of ``M`` on the unit circle as eigenvalues (the
        section "Modes of the memory gate" of :mod:`repswitch.switching`).
    """
    import control

    return control.interconnect(loop_blocks(prc, C, delta, mode, gain_at, gate), inputs=["r", "d"],
                                outputs=["yd", "et"], name=f"mode{mode}", check_unused=False)


def scheme_controller(design, mode: int):
    """The controller of the switching scheme (Fig. 6) in one switch mode: ``R, Yd -> U, E``.

    Everything the simulator (:class:`repswitch.schemes.SchemeController`) runs except the switch
    rule: the feedforward loop ``Uref = Cref (R - Yth)``, ``Yth = P̂ Uref`` (Fig. 3), the feedback
    ``Uc = C (Yth - Yd)`` (Fig. 4), the model ``Ŷ = P̂ (Uc - s Url)``, the PRC on ``E = Ŷ - Yd``
    (eq. (2), realised as a shift register, :func:`~repswitch.prc.direct_form_ss`) and
    ``U = Uc + Ur - s Url`` with ``s = mode - 1``; for a law with ``gate="memory"`` the PRC and the
    event memory ``Ue`` are those of :func:`switched_loop`, ``U = Uc + Ur - Ue`` and ``Ŷ = P̂ (Uc - Ue)``.  The PRC acts from the first
    sample (activation at ``k = 0``).  Run the detector ``S`` (11) on the output ``E``
    (:func:`repswitch.switching.detector_filter`) to choose the mode.

    Parameters
    ----------
    design : ControllerDesign
        The design; its law's ``gate`` chooses the realisation.
    mode : {1, 2}
        Switch open (1, the feedback scheme of Fig. 4) or closed (2).

    Returns
    -------
    control.StateSpace
        Inputs ``["r", "yd"]``, outputs ``["u", "e"]``, ``dt = Ts``.
    """
    import control

    if mode not in (1, 2):
        raise ValueError(f"mode must be 1 (switch open) or 2 (switch closed), got {mode!r}")
    prc, Ts = design.prc, design.Ts
    gate = design.law.gate
    sj = control.summing_junction
    blocks = [_plant_ss(prc.model, "P_ref", "uref", "yth", "input"),
              controller_ss(design.Cref, Ts, "eref", "uref", "Cref"),
              controller_ss(design.C, Ts, "ec", "uc", "C"),
              _plant_ss(prc.model, "P_hat", "um", "ym", "input"),
              sj(["r", "-yth"], "eref", name="sum_eref"), sj(["yth", "-yd"], "ec", name="sum_ec"),
              sj(["ym", "-yd"], "e", name="sum_e")]
    if gate == "memory":
        blocks += [*_gated_prc_blocks(prc, mode), sj(["uc", "ur", "-ue"], "u", name="sum_u"),
                   sj(["uc", "-ue"], "um", name="sum_um")]
    else:
        url = ["-url"] if mode == 2 else []
        blocks += [prc.to_ss("repetitive"), prc.to_ss("learning"), sj(["uc", "ur"] + url, "u", name="sum_u"),
                   sj(["uc"] + url, "um", name="sum_um")]
    return control.interconnect(blocks, inputs=["r", "yd"], outputs=["u", "e"], name=f"controller_mode{mode}",
                                check_unused=False)


def prc_loop(prc: RepetitiveController, delta: float, gain_at: str = "input"):
    """PRC alone (Fig. 1): ``E = R - Yd``, ``U = Cr E``; inputs ``[R, D]``, outputs ``[Yd, E]``."""
    import control

    delta = check_finite(delta, "delta")
    P = _plant_ss(prc.model.with_gain_error(delta), "P", "u", "yp", gain_at)
    Cr = control.ss(*prc.repetitive_ss(), prc.Ts, inputs="e", outputs="u", name="Cr")
    sj = control.summing_junction
    blocks = [P, Cr, sj(["yp", "d"], "yd", name="sum_yd"), sj(["r", "-yd"], "e", name="sum_e")]
    return control.interconnect(blocks, inputs=["r", "d"], outputs=["yd", "e"], name="prc_loop",
                                check_unused=False)


def mode_matrices(design, delta: float, gain_at: str = "input") -> tuple[np.ndarray, np.ndarray]:
    """The two closed-loop state matrices ``(A1, A2)`` (Figs. 9, 10) of a design, built anew.

    ``A_i(delta)`` is affine in ``delta``.  The analyses call
    :meth:`repswitch.design.ControllerDesign.mode_matrices`, which keeps the loops it built.

    Parameters
    ----------
    design : ControllerDesign
        The design (:class:`~repswitch.design.ControllerDesign`): its PRC ``design.prc`` and feedback
        controller ``design.C``.
    delta : float
        Gain error, eq. (21).
    gain_at : {"input", "output"}
        Where ``1 + delta`` enters the plant realisation (same transfer function).
    """
    gate = design.law.gate
    return tuple(np.asarray(switched_loop(design.prc, design.C, delta, m, gain_at, gate).A) for m in (1, 2))


def spectral_radius(A) -> float:
    """``max |eig(A)|`` of a square matrix (Schur stability iff < 1)."""
    A = np.asarray(A)
    return float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0
