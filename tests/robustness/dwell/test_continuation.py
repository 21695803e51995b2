"""One-sided walks beyond a certified interval (repswitch.robustness.dwell.continuation).

References: pieces re-checked by sampling a time-varying ``delta`` inside them, certificates of (16)
re-checked by ``eigvalsh`` on the four vertex LMIs rebuilt in plant coordinates, the pieces tiling
the certified set, and the bounds inside the destabilising bounds of the switching law's signals.
"""
import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.robustness import loop_polytope
from repswitch.robustness.bounds.falsify import dwell_worst_sequence
from repswitch.robustness.bounds.spectral import mode_intervals
from repswitch.robustness.dwell.continuation import (constant_interval, path_interval, piece_margin, quadratic_floor,
                                                     quadratic_pieces)
from repswitch.robustness.dwell.lyapunov import FrozenDwellTest
from repswitch.robustness.maps.dwell import DwellSettings, dwell_row, quadratic_sides, quadratic_tests
from repswitch.robustness.quadratic.kyp import MultiplierTest


@pytest.fixture(scope="module")
def output8():
    """``N = 8``, ``C = 4``, the gain error at the plant output: (16) certifies [-0.325, 0.3] there too."""
    return loop_polytope(ControllerDesign.paper(8, 4.0), gain_at="output")


@pytest.mark.slow
def test_constant_interval_contains_quadratic_and_lies_in_the_necessary_bounds(output8):
    """Pieces cover [-0.325, 0.3] (an interval of (16) at N = 8, re-derived by the KYP test)."""
    assert MultiplierTest(output8)(-0.325, 0.3).certified
    spectral = mode_intervals(output8)
    lower = max(a for a, _ in spectral)
    upper = min(b for _, b in spectral)
    for side, limit in ((1, 0.3), (-1, 0.325)):
        r = constant_interval(FrozenDwellTest(output8, 8, form="gc"), side, limit, h0=0.05)
        assert abs(r.bound) == pytest.approx(limit)
        assert lower < r.bound < upper
        spans = sorted((side * c - h, side * c + h) for c, h in r.pieces)   # in |delta|
        reach = 0.0  # the pieces are contiguous from 0 (in |delta|)
        for a, b in spans:
            assert a <= reach + 1e-12
            reach = max(reach, b)
        assert reach >= limit - 1e-12


def test_constant_interval_continues_from_an_interval_certified_by_the_quadratic_test(output8):
    """Starting at the end of [0, 0.3] (certified by (16), re-derived here) the pieces extend it
    contiguously from there; a start beyond the limit or a certified interval without 0 is refused."""
    assert MultiplierTest(output8)(-0.325, 0.3).certified
    r = constant_interval(FrozenDwellTest(output8, 8, form="gc"), 1, 0.36, h0=0.02, certified=0.3)
    assert r.bound == pytest.approx(0.36) and r.frozen_bound >= 0.3
    spans = sorted((c - h, c + h) for c, h in r.pieces)
    assert spans[0][0] <= 0.3 + 1e-12                       # no gap at the start
    reach = 0.3
    for a, b in spans:
        assert a <= reach + 1e-12
        reach = max(reach, b)
    assert reach >= 0.36 - 1e-12
    with pytest.raises(ValueError, match="certified must be in"):
        constant_interval(FrozenDwellTest(output8, 8, form="gc"), 1, 0.3, certified=0.4)
    with pytest.raises(ValueError, match="containing 0"):
        dwell_row(ControllerDesign.paper(15), DwellSettings(gain_at="output", form="gc"), certified=(0.1, 0.3))


def test_piece_certificate_holds_for_sampled_time_varying_delta(output15):
    test = FrozenDwellTest(output15, 15, form="gc")
    c, h = 0.2, 0.004
    r = test(c)
    m, floor = piece_margin(test.modes, r.graph, r.P, c, h)
    assert m >= max(floor, test.margin)
    rng = np.random.default_rng(1)
    for e in r.graph.edges:
        for _ in range(5):  # a random delta_k in the piece at every step of the word
            M = np.eye(output15.n)
            for mode, k in e.runs:
                for _ in range(k):
                    M = test.modes.at(c + h * rng.uniform(-1, 1))[mode] @ M
            F = r.P[e.source] - M.T @ r.P[e.target] @ M
            assert np.linalg.eigvalsh(0.5 * (F + F.T))[0] > 0


# the tests of the module fixture lower15 share one pytest-xdist worker (--dist loadgroup): one set of pieces a run
PIECES = pytest.mark.xdist_group("pieces-n15")


@pytest.fixture(scope="module")
def lower15():
    """N = 15, C = 4, lower side: the interval of (16) from 0, then pieces to h_min = 4e-3."""
    design = ControllerDesign.paper(15, 4.0)
    tests = quadratic_tests(design)
    sides = quadratic_sides(design, tests=tests)
    start = -sides["delta_min"]
    return tests, start, quadratic_pieces(tests, -1, start, 1.0, h_min=4e-3), 15


@pytest.fixture(scope="module")
def outer8():
    """N = 8, C = 4, lower side: pieces of (16) from -0.7 to -0.76 (h_min = 1e-2), each certified on its own
    (the walk's start is not: these tests look at the pieces only)."""
    tests = quadratic_tests(ControllerDesign.paper(8, 4.0))
    return tests, 0.7, quadratic_pieces(tests, -1, 0.7, 0.76, h_min=1e-2), 8


#: the pieces whose certificates are re-checked: a short walk at N = 8, and the whole lower side at N = 15 (slow)
WALKS = pytest.mark.parametrize("walk", ["outer8", pytest.param("lower15", marks=[pytest.mark.slow, PIECES])])


def vertex_margin(P, modes, lo, hi):
    """Smallest eigenvalue of P and of P - A_i(d)' P A_i(d) at both vertices, over the mean eigenvalue."""
    worst = np.linalg.eigvalsh(P)[0]
    for d in (lo, hi):
        for A in modes.at(d):
            F = P - A.T @ P @ A
            worst = min(worst, np.linalg.eigvalsh(0.5 * (F + F.T))[0])
    return worst / (np.trace(P) / P.shape[0])


@PIECES
@pytest.mark.slow
def test_pieces_extend_the_quadratic_interval_and_tile_it(lower15):
    """At N = 15 the pieces carry the lower side from -0.6325 (one P) beyond -0.9 at h_min 4e-3,
    contiguously, inside the destabilising cycle of the law at -0.967."""
    _, start, r, _ = lower15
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


@WALKS
def test_every_piece_is_a_certificate_rechecked_in_plant_coordinates(walk, request):
    tests, _, r, N = request.getfixturevalue(walk)
    assert r.pieces
    plant_loops = {name: loop_polytope(ControllerDesign.paper(N, 4.0), gain_at=name) for name in set(r.by)}
    for (c, h), name in zip(r.pieces, r.by):
        test = tests[name]
        res = test(c - h, c + h)
        assert res.certified and res.checked_margin >= quadratic_floor(test, res.P[0], c - h, c + h)
        P = test.scaling.T @ res.P[0] @ test.scaling
        assert vertex_margin(P, plant_loops[name], c - h, c + h) > 0


@WALKS
def test_seed_is_a_common_lyapunov_matrix_at_the_bound(walk, request):
    _, _, r, N = request.getfixturevalue(walk)
    name, P = r.seed
    assert name == r.by[-1]
    assert vertex_margin(P, loop_polytope(ControllerDesign.paper(N, 4.0), gain_at=name), r.bound, r.bound) > 0


@WALKS
def test_rounding_floor_of_a_piece_is_far_below_the_margins(walk, request):
    """The floor (4 n eps ||.|| / mean eigenvalue) is what a row's margin of 1e-9 must clear."""
    tests, _, r, _ = request.getfixturevalue(walk)
    (c, h), name = r.pieces[-1], r.by[-1]
    res = tests[name](c - h, c + h)
    assert 0 < quadratic_floor(tests[name], res.P[0], c - h, c + h) < 1e-11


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


@pytest.mark.slow
def test_a_path_of_frozen_certificates_reaches_its_limit_contiguously():
    """N = 8, C = 4, input, gc: from -0.90 (certified) to the limit -0.91 by intervals of at most
    0.0025 between warm-started frozen certificates, each proved with a positive bound, inside the
    destabilising bound of the law's signals (no admissible cycle grows at -0.91)."""
    modes = loop_polytope(ControllerDesign.paper(8, 4.0), gain_at="input")
    r = path_interval(FrozenDwellTest(modes, 8, form="gc"), -1, 0.91, 0.90, step=0.0025)
    assert r.bound == pytest.approx(-0.91) and r.stop == "limit reached" and r.frozen_bound == r.bound
    assert r.pieces[0][0] == pytest.approx(-0.90) and r.pieces[-1][1] == pytest.approx(-0.91)
    assert all(0 < a - b <= 0.0025 + 1e-12 for a, b in r.pieces)   # contiguous, outward
    assert all(p[1] == pytest.approx(q[0]) for p, q in zip(r.pieces, r.pieces[1:]))
    assert len(r.margins) == len(r.pieces) and min(r.margins) > 0 and r.segments >= len(r.pieces)
    assert not dwell_worst_sequence(modes, -0.91, 8).destabilising


@pytest.mark.slow
def test_a_path_of_frozen_certificates_stops_where_the_frozen_test_does_n8():
    """N = 8, C = 4, input, gc, from -0.90 by steps of 0.002 down to 5e-4: the path stops where no frozen
    gc certificate is found, short of the law's destabilising cycle (60, 71) at -0.96."""
    modes = loop_polytope(ControllerDesign.paper(8, 4.0), gain_at="input")
    r = path_interval(FrozenDwellTest(modes, 8, form="gc"), -1, 1.0, 0.90, step=0.002, step_min=5e-4)
    assert -0.96 < r.bound <= -0.919 and r.pieces[0][0] == pytest.approx(-0.90)
    assert all(0 < a - b <= 0.002 + 1e-12 for a, b in r.pieces)   # contiguous, outward
    assert all(p[1] == pytest.approx(q[0]) for p, q in zip(r.pieces, r.pieces[1:]))
    assert r.pieces[-1][1] == pytest.approx(r.bound) and "frozen test" in r.stop
    w = dwell_worst_sequence(modes, -0.96, 8)
    assert w.destabilising and (w.sequence.count(0), w.sequence.count(1)) == (60, 71)


def test_piece_margin_of_a_word_of_thousands_of_samples_needs_no_recursion():
    """``--dwell 1000`` and longer: the chain of a word is a loop over its samples.  Reference: with
    ``A_1 = A_2 = I / 2`` and ``P = I`` every one-step edge has ``P - A' P A = 3/4 I`` and the long
    words contract to nothing, so the normalised margin is 3/4 (to the rounding terms)."""
    from repswitch.robustness.dwell.graphs import gc_graph
    from repswitch.robustness.polytope import AffineModes

    modes = AffineModes.certain(0.5 * np.eye(3), 0.5 * np.eye(3))
    margin, floor = piece_margin(modes, gc_graph(5000), [np.eye(3), np.eye(3)], 0.0, 0.0)
    assert margin == pytest.approx(0.75, abs=1e-12) and floor < 1e-8
