"""The two-axis loop of eq. (12) run sample by sample: one switching scheme per axis, the plant ``M P̂``.

Each axis runs the package's per-sample controller of the switching scheme (Fig. 6,
:class:`repswitch.schemes.SchemeController`: ``Cref`` and its model, ``C``, the model ``P̂``, the PRC
(10) on ring buffers, the detector ``S`` (11)); the plant is two copies of the model ``P̂``
(:func:`repswitch.schemes.plant_difference`) driven by ``M u``: ``Yd = P̂ M U + D``.

* ``law="per-axis"``: each axis's own switch (as the emulated test bed runs it);
* ``law="common"``: one switch for both, the law of the designs run on ``max(|S_x|, |S_y|)``, so
  that it closes on both axes when either detector fires (each sample is split around the
  decision: :meth:`~repswitch.schemes.SchemeController.detect`, then
  :meth:`~repswitch.schemes.SchemeController.act`).

With ``R = 0`` (or ``R`` given as the ideal response ``Yth``) this is the two-axis state space of
:mod:`~repswitch.jacobian.loop` sample for sample, in the modes the switch takes.
"""
from __future__ import annotations

import numpy as np

from .._validate import check_array, check_choice, check_int
from ..schemes import SchemeController, plant_difference
from ..testbed.experiment import AXES
from .loop import LAWS, axis_designs, check_coupling

__all__ = ["simulate_two_axis"]

#: The signals ``r`` and ``d`` of :func:`simulate_two_axis`.
TWO_COLUMNS = "a finite array of shape (n, 2) (one column per axis x, y)"


def simulate_two_axis(design, M, r, d, law: str = "common", k_on: int = 0) -> dict:
    """Run the two-axis switching scheme with the Jacobian error ``M`` on the signals ``r`` and ``d``.

    Parameters
    ----------
    design : ControllerDesign or pair of them
        The axes' controllers (:func:`~repswitch.jacobian.loop.axis_designs`); their switch rule is
        :attr:`~repswitch.design.ControllerDesign.law` (both the same for ``law="common"``).
    M : (2, 2) array_like
        ``J Ĵ^-1`` of eq. (12).
    r, d : (n, 2) array_like
        Reference ``R`` and output disturbance ``D`` of both axes (px), one row per sample.
    law : {"common", "per-axis"}
    k_on : int
        First sample at which the PRCs act and learn.

    Returns
    -------
    dict of (n, 2) arrays
        ``"y"`` (the measured output ``Yd``) and every signal of
        :attr:`~repswitch.schemes.SchemeController.SIGNALS`, one column per axis.
    """
    designs = axis_designs(design)
    M = check_coupling(M)
    check_choice(law, "law", LAWS)
    r, d = (check_array(x, n, TWO_COLUMNS, lambda shape: len(shape) == 2 and shape[0] >= 1 and shape[1] == 2,
                         TWO_COLUMNS) for x, n in ((r, "r"), (d, "d")))
    if r.shape != d.shape:
        raise ValueError(f"r and d must have the same shape, got {r.shape} and {d.shape}")
    k_on = check_int(k_on, "k_on", minimum=0)
    ctrls = [SchemeController("switching", dsg) for dsg in designs]
    runner = None
    if law == "common":
        if designs[0].law != designs[1].law:
            raise ValueError("law='common' needs one switch rule for both axes, got "
                             f"{designs[0].law!r} and {designs[1].law!r}")
        runner = designs[0].law.runner(designs[0].N)
    plants = [plant_difference(dsg.model, 1.0) for dsg in designs]
    n = r.shape[0]
    names = ("y",) + SchemeController.SIGNALS
    out = {name: np.zeros((n, 2)) for name in names}
    for k in range(n):
        active = k >= k_on
        yp = [p.output() for p in plants]
        y = [yp[a] + d[k, a] for a in range(2)]
        if runner is None:
            sig = [c.step(r[k, a], y[a], active) for a, c in enumerate(ctrls)]
        else:
            s = [c.detect(r[k, a], y[a], active) for a, c in enumerate(ctrls)]
            closed = runner.step(max(abs(s[0]), abs(s[1])), active)
            sig = [c.act(closed) for c in ctrls]
        v = M @ np.array([sig[0][0], sig[1][0]])
        for a, p in enumerate(plants):
            p.push(v[a], yp[a])
        for a in range(len(AXES)):
            for name, value in zip(names, (y[a],) + tuple(sig[a])):
                out[name][k, a] = value
    return out
