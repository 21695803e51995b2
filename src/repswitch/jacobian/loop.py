"""The two-axis closed loop of both switch modes with a 2 x 2 Jacobian error ``M = J Ĵ^-1``, eq. (12).

The robot's open loop is ``P(z) = J Ĵ^-1 Ts z^-4 / (1 - z^-1)`` (12): the two image axes are the
SISO loops of Figs. 9 and 10 only when ``M = J Ĵ^-1 = I`` (13).  Here each axis keeps its own
blocks (PRC ``Cr``, learning part ``L``, model ``P̂``, feedback controller ``C``:
:func:`repswitch.closedloop.loop_blocks`) and the plant of both axes is ``M P̂``, realised as two
copies of ``P̂`` whose inputs are mixed by ``M`` (``gain_at="input"``: plant input ``M u``) or whose
outputs are (``gain_at="output"``: plant output ``M yp``).  The two realisations have the same
transfer matrix; ``M = (1 + delta) I`` gives the two realisations of eq. (21).

State ``x = [x_x; x_y]``, each axis in the order of its SISO loop (``[Xp; Xr; Xl; Xp̂; Xc]`` for the
paper's gate, that of :func:`~repswitch.closedloop.switched_loop` for the memory gate), inputs
``[r_x, r_y, d_x, d_y]``, outputs ``[yd_x, yd_y, et_x, et_y]`` (as Figs. 9-10 per axis; ``R`` enters
``C`` directly).  ``M = I`` gives ``blockdiag(A_1, A_1)`` exactly.

Switch modes (:data:`LAWS`):

* ``"common"``: one switch for both axes, closed on both when either detector fires; modes
  ``(1, 1)`` (open) and ``(2, 2)`` (closed);
* ``"per-axis"``: a switch per axis (the emulated test bed, :mod:`repswitch.testbed`); the four
  modes ``(1, 1), (1, 2), (2, 1), (2, 2)``.

The loop is an LFT in ``M``: with the mixing opened, ``w = M z`` (``z = u``, ``w`` the plants'
inputs, for ``gain_at="input"``; ``z`` the plants' outputs, ``w`` what the loop measures, for
``"output"``) and no direct feedthrough from ``w`` to ``z`` (the plant is strictly proper), so every
mode matrix is ``A + B M C`` exactly (:class:`CouplingModes`): affine in the entries of ``M``.

Two constructions of the same matrices: :func:`coupling_channel` (hence :class:`CouplingModes`)
connects the blocks by python-control's ``interconnect``; :func:`two_axis_loop` places ``M`` in the
loop as a block and closes it by linear algebra on the signal names (:func:`connect_by_name`, exact
and about ten times faster than ``interconnect``, which linearises the connected system
numerically), the loop the certificates are re-checked on.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import check_array, check_choice, check_same_ts
from ..closedloop import loop_blocks
from ..design import ControllerDesign
from ..plants import check_gain_at
from ..testbed.experiment import AXES

__all__ = ["LAWS", "check_coupling", "axis_designs", "law_modes", "connect_by_name", "two_axis_loop",
           "coupling_channel", "CouplingModes", "coupling_modes"]

#: Switching laws of the two-axis loop (module docstring).
LAWS = ("common", "per-axis")


def check_coupling(M, name: str = "M") -> np.ndarray:
    """``M`` as a finite real 2 x 2 float array (the gain matrix ``J Ĵ^-1`` of eq. (12))."""
    return check_array(M, name, "a finite real 2x2 matrix", lambda shape: shape == (2, 2), "a finite real 2x2 matrix")


def axis_designs(design) -> tuple[ControllerDesign, ControllerDesign]:
    """The controllers of the axes ``x`` and ``y``: one :class:`~repswitch.design.ControllerDesign`
    for both, or a pair; both on the same model ``P̂`` (the plant is ``M P̂``)."""
    pair = (design, design) if isinstance(design, ControllerDesign) else tuple(design) if isinstance(
        design, (tuple, list)) else ()
    if len(pair) != 2 or not all(isinstance(d, ControllerDesign) for d in pair):
        raise ValueError("design must be a ControllerDesign or a pair (x axis, y axis) of them, got "
                         f"{type(design).__name__}")
    check_same_ts(x=pair[0].Ts, y=pair[1].Ts)
    a, b = pair[0].model, pair[1].model
    if not (np.array_equal(a.b, b.b) and np.array_equal(a.a, b.a) and (a.d, a.gain) == (b.d, b.gain)):
        raise ValueError("the designs of both axes must have the same model P̂ (the plant is M P̂), got "
                         f"{pair[0].model!r} and {pair[1].model!r}")
    return pair


def law_modes(law: str) -> tuple[tuple[int, int], ...]:
    """The modes ``(mode of x, mode of y)`` a law can produce (1 open, 2 closed), in the order of
    :attr:`CouplingModes.modes`."""
    check_choice(law, "law", LAWS)
    return ((1, 1), (2, 2)) if law == "common" else ((1, 1), (1, 2), (2, 1), (2, 2))


def _check_modes(modes) -> tuple[int, int]:
    if not (isinstance(modes, (tuple, list)) and len(modes) == 2 and all(m in (1, 2) for m in modes)):
        raise ValueError(f"modes must be a pair (mode of x, mode of y) of 1 (open) or 2 (closed), got {modes!r}")
    return int(modes[0]), int(modes[1])


def _axis_blocks(design: ControllerDesign, mode: int, axis: str, plant_rename: dict):
    """The SISO loop's blocks with every signal suffixed by the axis; the plant's input or output
    renamed by ``plant_rename`` so that a mixing block can couple the axes."""
    import control

    gate = design.law.gate
    out = []
    for block in loop_blocks(design.prc, design.C, 0.0, mode, "input", gate):
        rename = plant_rename if block.name == "P" else {}
        ins = [f"{rename.get(n, n)}_{axis}" for n in block.input_labels]
        outs = [f"{rename.get(n, n)}_{axis}" for n in block.output_labels]
        out.append(control.ss(block.A, block.B, block.C, block.D, block.dt, inputs=ins, outputs=outs,
                              name=f"{block.name}_{axis}"))
    return out


def _channel_names(gain_at: str):
    """``(z, w, rename)``: the loop's signals ``w = M z`` of a realisation (module docstring) and the
    renaming of the plant's signal that opens the loop there."""
    if check_gain_at(gain_at) == "input":
        return "u", "v", {"u": "v"}      # the plant's input v = M u
    return "yraw", "yp", {"yp": "yraw"}  # the plant's output yraw, measured yp = M yraw


def _blocks(design, modes, gain_at):
    designs = axis_designs(design)
    modes = _check_modes(modes)
    z, w, rename = _channel_names(gain_at)
    blocks = []
    for axis, d, m in zip(AXES, designs, modes):
        blocks += _axis_blocks(d, m, axis, rename)
    return blocks, designs[0].Ts, z, w


_EXTERNAL_IN = [f"{s}_{a}" for s in ("r", "d") for a in AXES]
_EXTERNAL_OUT = [f"{s}_{a}" for s in ("yd", "et") for a in AXES]


def connect_by_name(blocks, inputs, outputs, dt, name: str | None = None):
    """Linear blocks connected by signal name and closed by linear algebra.

    A block input takes the block output of the same name, or the external input of that name;
    with the blocks stacked (``x' = A_b x + B_b u_b``, ``y_b = C_b x + D_b u_b``), the connections
    ``u_b = K y_b + G u`` give ``u_b = L (K C_b x + G u)``, ``L = (I - K D_b)^-1``, hence
    ``A = A_b + B_b L K C_b``, ``B = B_b L G``, and the outputs picked from ``y_b``.  The same loop as
    ``control.interconnect`` by names, without its numerical linearisation of the connected system.

    Parameters
    ----------
    blocks : sequence of control.StateSpace
        With labelled inputs and outputs; the state is theirs, stacked in order.
    inputs, outputs : sequence of str
        The external signals: inputs fed to every block input of that name, outputs of the block
        outputs of that name.
    dt : float
        Sampling period.
    name : str, optional

    Raises
    ------
    ValueError
        An output name given by two blocks, a block input neither connected nor external (or both),
        an external output no block gives, a singular algebraic loop.
    """
    import control

    mats = [tuple(np.asarray(m, dtype=float) for m in (b.A, b.B, b.C, b.D)) for b in blocks]
    ns, nu, ny = [m[0].shape[0] for m in mats], [m[1].shape[1] for m in mats], [m[2].shape[0] for m in mats]
    n, mu, my = sum(ns), sum(nu), sum(ny)
    Ab, Bb, Cb, Db = np.zeros((n, n)), np.zeros((n, mu)), np.zeros((my, n)), np.zeros((my, mu))
    x = u = y = 0
    for (a, b, c, d), k, i, o in zip(mats, ns, nu, ny):
        Ab[x:x + k, x:x + k], Bb[x:x + k, u:u + i], Cb[y:y + o, x:x + k], Db[y:y + o, u:u + i] = a, b, c, d
        x, u, y = x + k, u + i, y + o
    out_labels = [lab for blk in blocks for lab in blk.output_labels]
    index = {}
    for j, lab in enumerate(out_labels):
        if lab in index:
            raise ValueError(f"signal {lab!r} is the output of two blocks")
        index[lab] = j
    K, G = np.zeros((mu, my)), np.zeros((mu, len(inputs)))
    for i, lab in enumerate(lab for blk in blocks for lab in blk.input_labels):
        if (lab in index) == (lab in inputs):
            raise ValueError(f"block input {lab!r} must be either a block output or an external input")
        if lab in index:
            K[i, index[lab]] = 1.0
        else:
            G[i, list(inputs).index(lab)] = 1.0
    missing = [lab for lab in outputs if lab not in index]
    if missing:
        raise ValueError(f"no block gives the output(s) {missing}")
    H = np.zeros((len(outputs), my))
    for r, lab in enumerate(outputs):
        H[r, index[lab]] = 1.0
    loop = np.eye(mu) - K @ Db
    if np.linalg.cond(loop) > 1e12:
        raise ValueError("the blocks' algebraic loop is singular (I - K D not invertible)")
    LK, LG = np.linalg.solve(loop, K @ Cb), np.linalg.solve(loop, G)
    return control.ss(Ab + Bb @ LK, Bb @ LG, H @ (Cb + Db @ LK), H @ Db @ LG, dt, inputs=list(inputs),
                      outputs=list(outputs), name=name)


def two_axis_loop(design, M, modes, gain_at: str = "input"):
    """The two-axis loop with the Jacobian error ``M`` in the switch modes ``modes``.

    Parameters
    ----------
    design : ControllerDesign or pair of them
        The controller of both axes, or of the axes ``x`` and ``y`` (same model ``P̂``).
    M : (2, 2) array_like
        ``J Ĵ^-1`` of eq. (12); ``I`` decouples the axes (13).
    modes : (int, int)
        Switch mode of the axis ``x`` and of ``y``: 1 open (Fig. 9), 2 closed (Fig. 10).
    gain_at : {"input", "output"}
        Where ``M`` acts: on the plants' inputs or on their outputs (same transfer matrix).

    Returns
    -------
    control.StateSpace
        State ``[x_x; x_y]``, inputs ``[r_x, r_y, d_x, d_y]``, outputs ``[yd_x, yd_y, et_x, et_y]``.
    """
    import control

    M = check_coupling(M)
    blocks, Ts, z, w = _blocks(design, modes, gain_at)
    mix = control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), M, Ts,
                     inputs=[f"{z}_{a}" for a in AXES], outputs=[f"{w}_{a}" for a in AXES], name="M")
    return connect_by_name(blocks + [mix], _EXTERNAL_IN, _EXTERNAL_OUT, Ts, name=f"modes{modes[0]}{modes[1]}")


def coupling_channel(design, modes, gain_at: str = "input"):
    """The two-axis loop with the mixing by ``M`` opened: the channel ``w = M z`` of the module docstring.

    Returns
    -------
    control.StateSpace
        Inputs ``[r_x, r_y, d_x, d_y, w_x, w_y]``, outputs ``[yd_x, yd_y, et_x, et_y, z_x, z_y]``,
        the state of :func:`two_axis_loop`.
    """
    import control

    blocks, _, z, w = _blocks(design, modes, gain_at)
    return control.interconnect(blocks, inputs=_EXTERNAL_IN + [f"{w}_{a}" for a in AXES],
                                outputs=_EXTERNAL_OUT + [f"{z}_{a}" for a in AXES],
                                name=f"channel{modes[0]}{modes[1]}", check_unused=False)


@dataclass(frozen=True)
class CouplingModes:
    """Mode matrices ``A_k(M) = A[k] + B[k] M C[k]`` of the two-axis loop, exact for every ``M``.

    Attributes
    ----------
    A : tuple of ndarray
        The ``(n, n)`` loops with the channel ``w = M z`` open (``M = 0``), one per mode.
    B : tuple of ndarray
        ``(n, 2)``: from ``w`` into the state.
    C : tuple of ndarray
        ``(2, n)``: from the state to ``z``.
    modes : tuple of (int, int)
        ``(mode of x, mode of y)`` of each matrix (:func:`law_modes`).
    gain_at : str
        The realisation.
    """

    A: tuple
    B: tuple
    C: tuple
    modes: tuple
    gain_at: str

    @property
    def n(self) -> int:
        """State dimension (twice the SISO loop's)."""
        return self.A[0].shape[0]

    def at(self, M) -> list[np.ndarray]:
        """``[A_k(M)]`` for the modes :attr:`modes`."""
        M = check_coupling(M)
        return [a + b @ M @ c for a, b, c in zip(self.A, self.B, self.C)]


def coupling_modes(design, law: str = "common", gain_at: str = "input") -> CouplingModes:
    """The :class:`CouplingModes` of a law (:data:`LAWS`) from :func:`coupling_channel`.

    Raises
    ------
    ValueError
        If the opened channel has a direct feedthrough ``w -> z`` (then ``A(M)`` would not be affine).
    """
    parts = []
    for modes in law_modes(law):
        ch = coupling_channel(design, modes, gain_at)
        A, B, C, D = (np.asarray(m) for m in (ch.A, ch.B, ch.C, ch.D))
        if np.any(D[4:, 4:]):
            raise ValueError("the coupling channel has a direct feedthrough: the loop is not affine in M")
        parts.append((A, B[:, 4:], C[4:, :]))
    A, B, C = zip(*parts)
    return CouplingModes(tuple(A), tuple(B), tuple(C), law_modes(law), gain_at)
