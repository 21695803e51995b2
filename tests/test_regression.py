"""Bit-for-bit regression pins: the package computes exactly what it computed when the pins were taken.

``regression_pins.json`` holds, for a few end-to-end calls (the simulator on Fig. 5's scenario, the closed
loops of both switch modes, the quadratic interval (16) at ``N = 15``, a frozen dwell certificate, the
breathing loader, both replays), the sha256 of the output arrays' bytes or the floats in hexadecimal.
A change that moves any of these numbers by one rounding fails here; one that means to must take the
pins again (and say why).  The pins hold for the locked environment (``constraints.txt``) on x86-64.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from repswitch.closedloop import mode_matrices
from repswitch.design import ControllerDesign
from repswitch.io.paths import data_dir
from repswitch.io.recordings import load_breathing
from repswitch.predictive.design import PredictiveDesign
from repswitch.replay import replay, replay_predictive
from repswitch.robustness.dwell.lyapunov import FrozenDwellTest
from repswitch.robustness.maps.search import bisection_search
from repswitch.robustness.quadratic.kyp import MultiplierTest
from repswitch.scenarios import get_scenario
from repswitch.schemes import simulate

PINS = json.loads((Path(__file__).with_name("regression_pins.json")).read_text(encoding="utf-8"))
RECORDING = "extmarker_201205101522-LAC-1-N-138-6.csv"


def digest(*arrays) -> str:
    m = hashlib.sha256()
    for a in arrays:
        m.update(np.ascontiguousarray(np.asarray(a, dtype=float)).tobytes())
    return m.hexdigest()


@pytest.fixture(scope="module")
def breathing():
    return load_breathing(data_dir() / RECORDING, Ts=0.04)


@pytest.mark.parametrize("scheme", ["feedback", "switching"])
def test_the_simulator_on_fig5(scheme):
    r = simulate(scheme, get_scenario("fig5"), ControllerDesign.paper(125), delta=0.3)
    assert digest(r.y, r.u, r.switch) == PINS[f"simulate fig5 {scheme} delta=0.3"]


@pytest.mark.parametrize("gain_at", ["input", "output"])
@pytest.mark.slow
def test_the_closed_loops_and_the_quadratic_interval(gain_at):
    design = ControllerDesign.paper(15, 4.0)
    assert digest(*mode_matrices(design, 0.3, gain_at)) == PINS[f"mode matrices N=15 C=4 delta=0.3 {gain_at}"]
    res = bisection_search(MultiplierTest(design.polytope(gain_at)), tol=0.001)
    assert [res.delta_min.hex(), res.delta_max.hex()] == PINS[f"quadratic interval N=15 C=4 {gain_at}"]


def test_a_frozen_dwell_certificate():
    r = FrozenDwellTest(ControllerDesign.paper(8, 4.0).polytope("input"), 8, form="gc")(0.3)
    assert [r.verdict, float(r.margin).hex()] == PINS["frozen gc dwell N=8 C=4 delta=0.3"]


def test_the_breathing_loader(breathing):
    assert digest(*breathing) == PINS["load_breathing LAC-1-N-138 Ts=0.04"]


def test_the_replays(breathing):
    d = breathing[1][:2500]
    res = replay(d, 0.04, "switching", ControllerDesign.for_recording(4.0, 0.04), t_on=10.0)
    assert digest(res.y, res.u, res.switch) == PINS["replay LAC-1-N-138 switching period=4 s"]
    res = replay_predictive(d, 0.04, PredictiveDesign.for_recording(4.0, 0.04), t_on=10.0)
    assert digest(res.y, res.u, res.switch) == PINS["replay_predictive LAC-1-N-138 period=4 s"]
