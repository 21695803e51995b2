"""``repswitch simulate`` at the smallest admissible N writes the per-sample reference simulation."""
from __future__ import annotations

import json

import numpy as np
import pytest

from repswitch.cli import main
from repswitch.design import ControllerDesign
from repswitch.filters import paper_q
from repswitch.plants import endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.scenarios import get_scenario
from repswitch.schemes import simulate
from repswitch.switching import SwitchingLaw, default_sigma


@pytest.mark.parametrize("N, scheme", [(7, "prc"), (7, "switching"), (8, "switching"), (9, "feedback")])
def test_cli_simulate_at_the_smallest_n_equals_the_reference(tmp_path, capsys, N, scheme):
    out = tmp_path / "s.csv"
    assert main(["simulate", "--N", str(N), "--scheme", scheme, "--delta", "0.2", "--out", str(out)]) == 0
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    header = out.read_text().splitlines()[0].split(",")
    sc = get_scenario("fig5")
    prc = RepetitiveController(endoscope_axis(sc.Ts), N, paper_q())
    design = ControllerDesign(prc.model, N, q=prc.q, switching=SwitchingLaw(default_sigma(prc)))
    ref = simulate(scheme, sc, design, delta=0.2, method="sample")
    assert np.max(np.abs(rows[:, header.index("y")] - ref.y)) < 1e-2   # the CSV has 3 decimals
    assert json.loads(capsys.readouterr().out)["peak_error_px"] == pytest.approx(np.max(np.abs(ref.error)), abs=1e-9)
