"""Pieces of the quadratic test (16) beyond the quadratic interval, for a constant delta (issue 12, item 1).

References: every piece is certified again by its own test of (16) and the certificate re-checked
here by ``eigvalsh`` on the four vertex LMIs rebuilt from ``loop_polytope`` in plant coordinates;
the pieces must tile ``[start, bound]``; the bound must lie inside the destabilising bound of
the switching law's own signals (a cycle found by the falsifier) and beyond the interval of (16).
"""
import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.robustness import loop_polytope
from repswitch.robustness.maps.dwell import DwellSettings, dwell_gain_row, quadratic_sides, quadratic_tests
from repswitch.robustness.bounds.falsify import dwell_worst_sequence
from repswitch.robustness.dwell.continuation import _floor, quadratic_pieces


@pytest.fixture(scope="module")
def lower15():
    """N = 15, C = 4, lower side: the interval of (16) from 0, then pieces to h_min = 1e-3."""
    design = ControllerDesign.paper(15, 4.0)
    tests = quadratic_tests(design)
    sides = quadratic_sides(design, tests=tests)
    start = -sides["delta_min"]
    return tests, start, quadratic_pieces(tests, -1, start, 1.0, h_min=1e-3)


def vertex_margin(P, modes, lo, hi):
    """Smallest eigenvalue of P and of P - A_i(d)' P A_i(d) at both vertices, over the mean eigenvalue."""
    worst = np.linalg.eigvalsh(P)[0]
    for d in (lo, hi):
        for A in modes.at(d):
            F = P - A.T @ P @ A
            worst = min(worst, np.linalg.eigvalsh(0.5 * (F + F.T))[0])
    return worst / (np.trace(P) / P.shape[0])


def test_pieces_extend_the_quadratic_interval_and_tile_it(lower15):
    """At N = 15 the pieces carry the lower side from -0.6325 (one P) beyond -0.9 (measured -0.9200
    at h_min 1e-3), contiguously, inside the destabilising cycle of the law at -0.967."""
    _, start, r = lower15
    assert start == pytest.approx(0.6325, abs=1e-3)
    assert r.bound < -0.9 and r.frozen_bound == r.bound
    edges = sorted((c + h, c - h) for c, h in r.pieces)[::-1]  # from 0 outwards: (inner, outer)
    assert edges[0][0] == pytest.approx(-start, abs=1e-12)
    for (_, outer), (inner, _) in zip(edges, edges[1:]):
        assert inner == pytest.approx(outer, abs=1e-12)
    assert edges[-1][1] == pytest.approx(r.bound, abs=1e-12)
    assert all(h <= 0.02 + 1e-15 for _, h in r.pieces) and len(r.by) == len(r.pieces)
    modes = loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="input")
    assert dwell_worst_sequence(modes, -0.967, 15).destabilising  # the outer bound it must stay inside
    assert r.bound > -0.967


def test_every_piece_is_a_certificate_rechecked_in_plant_coordinates(lower15):
    tests, _, r = lower15
    for (c, h), name in zip(r.pieces, r.by):
        test = tests[name]
        res = test(c - h, c + h)
        assert res.certified and res.checked_margin >= _floor(test, res.P[0], c - h, c + h)
        P = test.scaling.T @ res.P[0] @ test.scaling
        assert vertex_margin(P, loop_polytope(ControllerDesign.paper(15, 4.0), gain_at=name), c - h, c + h) > 0


def test_seed_is_a_common_lyapunov_matrix_at_the_bound(lower15):
    _, _, r = lower15
    name, P = r.seed
    assert name == r.by[-1]
    assert vertex_margin(P, loop_polytope(ControllerDesign.paper(15, 4.0), gain_at=name), r.bound, r.bound) > 0


def test_rounding_floor_of_a_piece_is_far_below_the_margins(lower15):
    """The floor (4 n eps ||.|| / mean eigenvalue) is what a row's margin of 1e-9 must clear."""
    tests, _, r = lower15
    (c, h), name = r.pieces[-1], r.by[-1]
    res = tests[name](c - h, c + h)
    assert 0 < _floor(tests[name], res.P[0], c - h, c + h) < 1e-11


def test_no_piece_beyond_a_mode_spectral_bound():
    """Upper side at N = 8: a piece reaching the open mode's spectral bound (+0.482) cannot be certified;
    with the limit there the pieces stop strictly inside it."""
    tests = quadratic_tests(ControllerDesign.paper(8, 4.0))
    r = quadratic_pieces(tests, +1, 0.41, 0.4820, h_min=1e-3)
    assert r.bound < 0.4820
    assert r.stop.startswith("no piece of (16)")


@pytest.mark.parametrize("kwargs, match", [
    (dict(side=0), "side must be -1 or \\+1"),
    (dict(start=0.6), "start must be in \\[0, limit = 0.5\\]"),
    (dict(start=-0.1), "start must be in"),
    (dict(h_min=0.0), "h_min must be"),
    (dict(budget=-1.0), "budget must be"),
    (dict(tests={}), "tests must name at least one"),
])
def test_bad_input_names_the_parameter(kwargs, match):
    args = dict(tests={"input": object()}, side=-1, start=0.1, limit=0.5) | kwargs
    with pytest.raises(ValueError, match=match):
        quadratic_pieces(**args)


def test_dwell_row_runs_the_pieces_first_by_default():
    """start="pieces" (the default): a phase "quadratic" before the graph phases, which start at its bound;
    start="quadratic" has none and certifies no more on the lower side."""
    kwargs = dict(form="gc", h_min=0.05, tol=0.01)
    design = ControllerDesign.paper(8, 4.0)
    row = dwell_gain_row(design, DwellSettings(**kwargs))
    plain = dwell_gain_row(design, DwellSettings(start="quadratic", **kwargs))
    first = row["phases_min"][0]
    assert row["start"] == "pieces" and first["graph"] == "quadratic" and first["pieces"] > 0
    assert row["phases_min"][1]["graph"] == "gc" and row["delta_min"] <= first["bound"] < row["certified_min"]
    assert sum(first["by"].values()) == first["pieces"]
    assert [ph["graph"] for ph in plain["phases_min"]] == ["gc"]
    assert row["delta_min"] < plain["delta_min"] - 0.05
