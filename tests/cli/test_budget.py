"""A robustness request is sized before any work (repswitch.cli.budget)."""
from __future__ import annotations

from dataclasses import replace

import pytest

from repswitch.design import ControllerDesign
from repswitch.cli.budget import (COSTS, ENDOSCOPE_STATES, MAX_SECONDS, StateCount, check_budget, endoscope_loop_states,
                                  estimate, loop_states, max_bytes)
from repswitch.plants import DiscretePlant
from repswitch.qdesign import hann_q
from repswitch.robustness.polytope import loop_polytope
from repswitch.switching import SwitchingLaw


@pytest.mark.parametrize("N", [7, 15, 31])
@pytest.mark.parametrize("gain_at", ["input", "output"])
def test_state_count_is_that_of_the_loop_built(N, gain_at):
    assert endoscope_loop_states(N) == loop_polytope(ControllerDesign.paper(N, 4.0), gain_at=gain_at).n


STAGE = DiscretePlant(b=[0.02, 0.015], a=[1, -1.6, 0.64], d=2, Ts=0.01)


@pytest.mark.parametrize("gate, registers", [("action", 2), ("memory", 4)])
@pytest.mark.parametrize("m", [0, 3])
def test_another_designs_state_count_is_that_of_its_loop(gate, registers, m):
    # counted at the shortest periods (3 and 4, or 5 and 6), checked on the loop built at N = 40; one state
    # per sample in each register of N samples: the PRC's two (Figs. 9-10), plus the event's reference and
    # memory with the memory gate
    design = ControllerDesign(STAGE, 40, hann_q(m), C=2.0, Cref=2.0)
    design = replace(design, switching=SwitchingLaw(design.sigma, "event", gate))
    states = loop_states(design)
    assert states.per_sample == registers
    assert states.at(40) == loop_polytope(design).n
    assert loop_states(ControllerDesign.paper(40)) == ENDOSCOPE_STATES


def test_the_refusal_names_the_largest_N_of_the_designs_loop():
    # 100 states more than the endoscope's loop at every N: 50 samples of N fewer than its largest, 504
    wider = StateCount(2, ENDOSCOPE_STATES.offset + 100)
    with pytest.raises(ValueError) as info:
        check_budget(2000, "kyp", max_memory=12e9, states=wider)
    assert "on the loop's 4110 states" in str(info.value) and "--N <= 454 " in str(info.value)
    check_budget(454, "kyp", max_memory=12e9, states=wider)
    with pytest.raises(ValueError):
        check_budget(455, "kyp", max_memory=12e9, states=wider)
    # four states per sample: the endoscope's largest loop, 2 x 504 + 10 = 1018 states, at N = (1018 - 10) / 4
    with pytest.raises(ValueError, match="--N <= 252 "):
        check_budget(2000, "kyp", max_memory=12e9, states=StateCount(4, 10))


@pytest.mark.parametrize("backend", sorted(COSTS))
def test_estimates_grow_with_the_loop_and_the_switched_test_costs_more(backend):
    small, big = estimate(40, backend), estimate(400, backend)
    assert big[0] > 10 * small[0] and big[1] > small[1]
    assert estimate(100, backend, "switched")[0] > estimate(100, backend)[0]


def test_estimates_reproduce_the_measured_reference_points():
    """The runs the constants come from (module docstring), within the model's rounding."""
    assert estimate(endoscope_loop_states(125), "kyp", build=False) == pytest.approx((30.0, 0.4e9))
    assert estimate(endoscope_loop_states(15), "cvxpy", build=False) == pytest.approx((39.0, 1.1e9))
    assert estimate(endoscope_loop_states(20), "cvxpy", build=False)[0] == pytest.approx(116, rel=0.25)
    # N = 250: 418 s on a machine busy with about one other job per core (at most 2x slower)
    assert 418 / 2 <= estimate(endoscope_loop_states(250), "kyp", build=False)[0] <= 418
    assert estimate(endoscope_loop_states(2000), "kyp")[0] > estimate(endoscope_loop_states(2000), "kyp",
                                                                    build=False)[0] + 250   # 5 min to build


def test_the_paper_settings_are_within_the_limits():
    for backend in COSTS:
        seconds, nbytes = check_budget(15, backend)
        assert seconds < MAX_SECONDS and nbytes < max_bytes()
    check_budget(125, "kyp")                            # the N = 125 certificate of notebook 08


@pytest.mark.parametrize("N, backend, largest", [(2000, "kyp", 504), (125, "cvxpy", 36), (2000, "first-order", 378)])
def test_a_request_beyond_the_limits_is_refused_with_the_estimate_and_the_largest_N(N, backend, largest):
    with pytest.raises(ValueError) as info:
        check_budget(N, backend, max_memory=12e9)
    msg = str(info.value)
    assert msg.startswith(f"--N {N}: the quadratic test with the {backend} backend")
    assert " GB" in msg and "the limits are 60 min and 12 GB" in msg and f"--N <= {largest} " in msg
    check_budget(largest, backend, max_memory=12e9)     # the largest N it names is accepted
    with pytest.raises(ValueError):
        check_budget(largest + 1, backend, max_memory=12e9)


def test_many_tests_share_the_time_limit():
    one, _ = check_budget(125, "kyp")
    with pytest.raises(ValueError, match=r"--N 125: 200 quadratic tests"):
        check_budget(125, "kyp", tests=200)
    assert one * 200 > MAX_SECONDS


@pytest.mark.parametrize("kwargs, match", [({"N": 0, "backend": "kyp"}, "N must be >= 1"),
                                           ({"N": 15, "backend": "scs"}, "backend must be one of"),
                                           ({"N": 15, "backend": "kyp", "kind": "dwell"}, "kind must be"),
                                           ({"N": 15, "backend": "kyp", "max_seconds": 0}, "max_seconds must be > 0")])
def test_bad_arguments_name_the_parameter(kwargs, match):
    with pytest.raises(ValueError, match=match):
        check_budget(**kwargs)


def test_cli_certify_refuses_a_loop_beyond_the_limits_before_building_it(tmp_path, capsys, monkeypatch):
    from repswitch.cli import main
    from repswitch.design import ControllerDesign

    built = []
    monkeypatch.setattr(ControllerDesign, "mode_matrices", lambda self, *a, **k: built.append(a))
    with pytest.raises(SystemExit) as exc:
        main(["certify", "--N", "2000", "--json", str(tmp_path / "c.json")])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and err[-1].startswith("repswitch certify: error: --N 2000: the quadratic test")
    assert "--N <= " in err[-1] and not (tmp_path / "c.json").exists()
    assert built == []                                        # refused up front: no loop built (5 min at N = 2000)


def test_cli_lmi_map_counts_its_tests(tmp_path, capsys):
    from repswitch.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["lmi-map", "--N", "125", "--test", "switched", "--json", str(tmp_path / "m.json")])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and "--N 125: 200 switched tests with the first-order backend" in err[-1]
