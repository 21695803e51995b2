"""The multiplier / KYP test of quadratic stability (16): LFT, frequency response, certificates,
agreement with the exact LMI, forced failures, bad arguments, and the paper's Fig. 8 interval."""
import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg

from repswitch.design import ControllerDesign
from repswitch.robustness import (CERTIFIED, INCONCLUSIVE, NOT_CERTIFIED, AffineModes, LMITest, loop_polytope,
                                  search_interval)
from repswitch.robustness.quadratic import kyp
from repswitch.robustness.quadratic.kyp import MultiplierTest, UncertainLFT, frequency_grid, loop_lft
from repswitch.robustness.conditions import vertex_conditions
from repswitch.robustness.maps.region import make_test, search_limits
from repswitch.io.traces import load_measurement

# The paper's Fig. 8 result at C = 4, N = 15 (linear search in steps of 0.025).
PAPER = (-0.325, 0.3)


# --------------------------------------------------------------------------------------------
# fixtures: the tests of the N = 15 loops of tests/robustness/conftest.py (~0.1 s a call)
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def out_test(output15):
    return MultiplierTest(output15)


@pytest.fixture(scope="module")
def in_test(input15):
    return MultiplierTest(input15)


@pytest.fixture(scope="module")
def paper_result(out_test):
    return out_test(*PAPER)


@pytest.fixture
def fresh_out(output15):
    """A test object of its own (no state left by other tests, safe to monkeypatch)."""
    return MultiplierTest(output15)


def normalised_margin(P, matrices):
    """min(lambda_min(P), lambda_min(P - A'PA)) / (trace(P) / n) by eigvalsh, written independently."""
    P = 0.5 * (P + P.T)
    scale = np.trace(P) / P.shape[0]
    if not scale > 0:
        return -np.inf
    worst = np.linalg.eigvalsh(P)[0]
    for A in matrices:
        M = P - A.T @ P @ A
        worst = min(worst, np.linalg.eigvalsh(0.5 * (M + M.T))[0])
    return worst / scale


def dense_response(lft, w):
    """C (e^{jw} I - A)^-1 B + D by one dense solve per frequency."""
    n = lft.A.shape[0]
    return np.array([lft.C @ np.linalg.solve(np.exp(1j * x) * np.eye(n) - lft.A, lft.B) + lft.D for x in w])


# --------------------------------------------------------------------------------------------
# 1. the LFT
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("gain_at", ["input", "output"])
@pytest.mark.parametrize("scaled", [False, True], ids=["raw", "scaled"])
def test_lft_reproduces_the_modes_at_any_delta(gain_at, scaled, input15, output15, in_test, out_test):
    modes = {"input": input15, "output": output15}[gain_at]
    if scaled:  # the coordinates MultiplierTest works in
        test = {"input": in_test, "output": out_test}[gain_at]
        modes, lft = test.modes, test.lft
    else:
        lft = loop_lft(modes)
    assert isinstance(lft, UncertainLFT)
    assert lft.A.shape == (40, 40) and lft.B.shape == (40, 2) and lft.C.shape == (2, 40) and lft.D.shape == (2, 2)
    # loop_lft itself only checks delta = +-0.5: check elsewhere, beyond the interval of interest too
    for delta in (-0.7, -0.325, -0.2, 0.0, 0.13, 0.3, 0.45, 1.3):
        for mode in (0, 1):
            want = modes.at(delta)[mode]
            err = np.abs(lft.closed(delta, mode) - want).max()
            assert err <= 1e-12 * np.abs(want).max(), (delta, mode, err)
    # the channels themselves: gain error b1 c1', switch b2 c2', cross term D[0,1] b1 c2'
    b1, b2, c1, c2 = lft.B[:, 0], lft.B[:, 1], lft.C[0], lft.C[1]
    tol = 1e-12 * max(np.abs(a).max() for a in modes.A0)
    np.testing.assert_allclose(np.outer(b1, c1), modes.Ad[0], rtol=0, atol=tol)
    np.testing.assert_allclose(np.outer(b2, c2), modes.A0[1] - modes.A0[0], rtol=0, atol=tol)
    np.testing.assert_allclose(lft.D[0, 1] * np.outer(b1, c2), modes.Ad[1] - modes.Ad[0], rtol=0, atol=tol)
    assert lft.D[0, 0] == lft.D[1, 0] == lft.D[1, 1] == 0.0
    if gain_at == "input":  # delta at the plant input also scales the switched signal
        assert abs(lft.D[0, 1]) > 0.1
    else:
        assert abs(lft.D[0, 1]) <= 1e-12


def rank2_modes():
    A = np.diag([0.5, 0.4, 0.3])
    return AffineModes((A, A + 0.1 * np.outer([0, 0, 1], [1, 0, 0])), (np.diag([0.1, 0.1, 0.0]),) * 2)


def cross_modes(u, v):
    """Gain error e1 e1', switch e2 e3', cross term 0.2 u v' (u, v indices of unit vectors)."""
    A, e = np.diag([0.5, 0.4, 0.3]), np.eye(3)
    gain = np.outer(e[0], e[0])
    return AffineModes((A, A + np.outer(e[1], e[2])), (gain, gain + 0.2 * np.outer(e[u], e[v])))


@pytest.mark.parametrize("u, v, at", [(0, 2, (0, 1)), (1, 0, (1, 0))], ids=["d12-b1c2", "d21-b2c1"])
def test_both_orientations_of_the_cross_term_are_modelled(u, v, at):
    modes = cross_modes(u, v)
    lft = loop_lft(modes)
    assert lft.D[at] == pytest.approx(0.2) and np.count_nonzero(lft.D) == 1
    for delta in (-0.7, 0.3, 1.1):
        for mode in (0, 1):
            assert np.abs(lft.closed(delta, mode) - modes.at(delta)[mode]).max() < 1e-14


@pytest.mark.parametrize("modes, word", [
    (AffineModes.certain(0.5 * np.eye(2)), "two switch modes"),
    (AffineModes.certain(0.5 * np.eye(2), 0.4 * np.eye(2), 0.3 * np.eye(2)), "two switch modes"),
    ((0.5 * np.eye(2), 0.4 * np.eye(2)), "AffineModes"),
    (rank2_modes(), "gain-error direction of the loop must have rank one"),
    # no gain error at all: Ad = 0
    (AffineModes.certain(np.diag([0.5, 0.4]), np.diag([0.5, 0.4]) + np.outer([1, 0], [0, 1])), "gain-error"),
    # switch that changes nothing, and a rank-two switch
    (AffineModes((np.diag([0.5, 0.4]),) * 2, (np.outer([1, 0], [0, 1]),) * 2), "switch direction"),
    (AffineModes((np.diag([0.5, 0.4]), np.diag([0.1, 0.2])), (np.outer([1, 0], [0, 1]),) * 2), "switch direction"),
    # cross term b1 c1' (the switch changes the size of the gain error): no LFT of this form
    (cross_modes(0, 0), "not an LFT"),
], ids=["one-mode", "three-modes", "tuple", "rank-2-gain", "no-gain-error", "no-switch", "rank-2-switch", "cross-b1c1"])
def test_loop_lft_rejects_what_it_cannot_represent(modes, word):
    with pytest.raises(ValueError, match=word):
        loop_lft(modes)


def test_rank_two_gain_error_on_the_real_loop_is_rejected(output15):
    E = 1e-3 * np.outer(np.eye(40)[0], np.eye(40)[1])
    modes = AffineModes(output15.A0, tuple(a + E for a in output15.Ad))
    with pytest.raises(ValueError, match="gain-error direction .* rank one"):
        loop_lft(modes)
    with pytest.raises(ValueError, match="rank one"):
        MultiplierTest(modes)


def test_lft_of_the_n7_output_loop():
    modes = loop_polytope(ControllerDesign.paper(7, 4.0), gain_at="output")
    lft = loop_lft(modes)
    for delta in (-0.5, 0.2):
        for mode in (0, 1):
            want = modes.at(delta)[mode]
            assert np.abs(lft.closed(delta, mode) - want).max() <= 1e-12 * np.abs(want).max()


# --------------------------------------------------------------------------------------------
# 2. the frequency response and grid
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("which", ["input", "output"])
def test_frequency_response_matches_a_dense_evaluation(which, in_test, out_test):
    lft = {"input": in_test, "output": out_test}[which].lft
    poles = np.angle(np.linalg.eigvals(lft.A))
    w = np.array([0.0, 0.03, 0.4, 1.0, 2.2, 3.0, np.pi, np.abs(poles).max() + 1e-3])
    G = lft.frequency_response(w)
    assert G.shape == (len(w), 2, 2)
    ref = dense_response(lft, w)
    for g, r in zip(G, ref):
        assert np.linalg.norm(g - r) <= 1e-10 * np.linalg.norm(r)
    # real at w = 0 and w = pi (real system), conjugate symmetric in w
    G = lft.frequency_response(np.array([0.0, np.pi, 0.7, -0.7]))
    assert np.abs(G[0].imag).max() <= 1e-10 * np.abs(G[0]).max()
    assert np.abs(G[1].imag).max() <= 1e-10 * np.abs(G[1]).max()
    assert np.abs(G[3] - np.conj(G[2])).max() <= 1e-10 * np.abs(G[2]).max()   # to rounding of the largest entry


def test_frequency_grid_contains_the_uniform_grid_and_the_pole_angles(out_test):
    A = out_test.lft.A
    w = frequency_grid(A, 7)
    assert np.all(np.diff(w) > 0) and w[0] == 0.0 and w[-1] == np.pi
    for x in np.linspace(0.0, np.pi, 7):
        assert np.min(np.abs(w - x)) == 0.0
    for x in np.abs(np.angle(np.linalg.eigvals(A))):
        assert np.min(np.abs(w - x)) <= 1e-15
    # the test's default grid: 12 n uniform points plus the poles
    assert len(out_test.frequencies) >= 12 * 40
    with pytest.raises(ValueError, match="points"):
        frequency_grid(A, 1)


# --------------------------------------------------------------------------------------------
# 3. the certificate verifies independently
# --------------------------------------------------------------------------------------------

def test_paper_interval_certificate_verifies_independently(out_test, output15, paper_result):
    r = paper_result
    assert r.verdict == CERTIFIED and r.certified
    assert r.interval == PAPER and r.solver_status == "optimal" and r.solver.startswith("kyp/")
    assert len(r.P) == 1
    P = r.P[0]
    n = output15.n
    np.testing.assert_allclose(P, P.T, rtol=0, atol=1e-14 * np.abs(P).max())
    scale = np.trace(P) / n
    vertices = out_test.modes.vertices(*PAPER)  # the (scaled) coordinates of the certificate
    assert len(vertices) == 4
    assert np.linalg.eigvalsh(P)[0] > r.margin * scale
    for A in vertices:
        assert np.linalg.eigvalsh(P - A.T @ P @ A)[0] >= r.margin * scale
    m = normalised_margin(P, vertices)
    assert m >= r.margin and m == pytest.approx(r.checked_margin, rel=1e-9)
    assert m > 1e-4  # a real margin, not rounding (it is ~1e-3)
    # back to the raw loop_polytope coordinates: z = S x, P_raw = S' P S
    S = out_test.scaling
    P_raw = S.T @ P @ S
    raw_vertices = output15.vertices(*PAPER)
    size = np.linalg.norm(P_raw, 2)
    assert np.linalg.eigvalsh(P_raw)[0] > 1e-8 * size
    np.linalg.cholesky(P_raw)
    for A in raw_vertices:
        M = P_raw - A.T @ P_raw @ A
        M = 0.5 * (M + M.T)
        assert np.linalg.eigvalsh(M)[0] > 1e-8 * size
        np.linalg.cholesky(M)
    # and the vertices of the two coordinate systems are similar: A_scaled S = S A_raw
    for A, B in zip(vertices, raw_vertices):
        np.testing.assert_allclose(A @ S, S @ B, rtol=0, atol=1e-9 * np.abs(S).max())


def test_certificate_of_the_nominal_point_and_a_small_interval(out_test, in_test):
    for test, iv in ((out_test, (0.0, 0.0)), (in_test, (-0.1, 0.1))):
        r = test(*iv)
        assert r.certified
        assert len(test.modes.vertices(*iv)) == (2 if iv[0] == iv[1] else 4)
        assert normalised_margin(r.P[0], test.modes.vertices(*iv)) >= r.margin


# --------------------------------------------------------------------------------------------
# 4. agreement with the exact LMI
# --------------------------------------------------------------------------------------------

# Optimal LMI margins t* of (16) (trace P = n normalisation, same Lyapunov-scaled coordinates as
# MultiplierTest) by the interior-point reference LMITest (cvxpy/Clarabel) at C = 4, N = 15: 15-35 s
# per interval, too slow for the suite, so stored in data/lmi_optimum_n15.json (with the commit and
# the command that measures them again).  t* > 0: (16) feasible; t* < 0: infeasible.
LMI_REFERENCE = [(r["gain_at"], (r["delta_min"], r["delta_max"]), r["t_star"])
                 for r in load_measurement("lmi_optimum_n15")["values"]["lmi_optimum_n15"]]


def test_the_stored_reference_brackets_the_paper_interval():
    # the file holds what the tests below need: one feasible interval (the paper's) and infeasible ones
    signs = {(w, iv): np.sign(t) for w, iv, t in LMI_REFERENCE}
    assert signs[("output", PAPER)] > 0
    assert sum(1 for v in signs.values() if v < 0) >= 4 and {w for w, _ in signs} == {"input", "output"}


@pytest.mark.parametrize("which, interval, t_star", LMI_REFERENCE,
                         ids=[f"{w}{iv}" for w, iv, _ in LMI_REFERENCE])
def test_agreement_with_stored_lmi_optimum(which, interval, t_star, in_test, out_test):
    r = {"input": in_test, "output": out_test}[which](*interval)
    if t_star > 0:
        assert r.verdict == CERTIFIED
        # no certificate can beat the LMI optimum in the same normalisation and coordinates
        assert 0 < r.checked_margin <= t_star * 1.05
    else:
        # a sufficient test: certifying an infeasible interval would be a bug
        assert not r.certified
        assert r.verdict == NOT_CERTIFIED and r.signed_margin < 0


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")
@pytest.mark.slow
def test_live_agreement_with_interior_point_lmi_at_n7():
    # N = 7 (order 24): Clarabel ~1.3 s per interval (plus ~3 s to compile).  The input realisation (the
    # output one at N = 7 is rejected by loop_lft, see test_lft_of_the_n7_output_loop).
    modes = loop_polytope(ControllerDesign.paper(7, 4.0), gain_at="input")
    exact, fast = LMITest(modes), MultiplierTest(modes)
    np.testing.assert_allclose(exact.scaling, fast.scaling)  # same coordinates, comparable margins
    # well inside: the interior point is decisive (status optimal, t* ~ 0.026)
    e, f = exact(-0.3, 0.3), fast(-0.3, 0.3)
    assert e.solver_margin > 1e-2
    if e.solver_status == "optimal":
        assert e.verdict == CERTIFIED
    assert f.verdict == CERTIFIED
    assert f.checked_margin <= e.solver_margin + 1e-6  # feasible point vs optimum
    assert normalised_margin(f.P[0], fast.modes.vertices(-0.3, 0.3)) >= f.margin
    # well outside (beyond the LMI boundary ~0.37, inside the spectral bound 0.517): Clarabel ends
    # optimal_inaccurate with t* slightly below 0 (P going singular): compare the sign only
    e, f = exact(-0.5, 0.5), fast(-0.5, 0.5)
    assert e.solver_margin is not None and e.solver_margin < 0 and not e.certified
    assert f.verdict == NOT_CERTIFIED and f.signed_margin < -0.05


def small_loop():
    """A 5-state loop of the same structure: gain error b1 c1', switch b2 c2', cross term 0.7 b1 c2'."""
    rng = np.random.default_rng(2)
    A = rng.standard_normal((5, 5))
    A *= 0.7 / np.max(np.abs(np.linalg.eigvals(A)))
    b1, c1, b2, c2 = (v / np.linalg.norm(v) for v in (rng.standard_normal(5) for _ in range(4)))
    gain = 1.5 * np.outer(b1, c1)
    return AffineModes((A, A + 0.3 * np.outer(b2, c2)), (gain, gain + 1.05 * np.outer(b1, c2)))


def test_live_agreement_with_interior_point_lmi_on_a_small_loop():
    # milliseconds per solve: a grid of intervals, both sides of the LMI boundary (~0.45 on the diagonal)
    modes = small_loop()
    exact, fast = LMITest(modes), MultiplierTest(modes)
    assert abs(fast.lft.D[0, 1]) > 0.1  # the cross term is exercised
    decided = {True: 0, False: 0}
    for iv in ((-0.1, 0.1), (-0.3, 0.3), (-0.4, 0.4), (-0.6, 0.2), (-0.5, 0.5), (-0.7, 0.7), (-0.2, 0.6)):
        e, f = exact(*iv), fast(*iv)
        assert e.solver_status == "optimal" and abs(e.solver_margin) > 5e-4, (iv, e.solver_margin)
        if f.certified:  # sufficient: never certifies an infeasible interval, never beats the optimum
            assert e.solver_margin > 0 and f.checked_margin <= e.solver_margin + 1e-6
            assert normalised_margin(f.P[0], fast.modes.vertices(*iv)) >= f.margin
        # and here it is exact: the same verdict on every interval
        assert f.certified == e.certified, (iv, e.solver_margin, f.signed_margin)
        decided[e.certified] += 1
    assert decided[True] >= 3 and decided[False] >= 3
    # (-0.5, 0.5) is infeasible although every vertex is Schur stable: not a spectral-radius artefact
    assert max(np.max(np.abs(np.linalg.eigvals(A))) for A in modes.vertices(-0.5, 0.5)) < 0.9


# --------------------------------------------------------------------------------------------
# 5. the signed margin
# --------------------------------------------------------------------------------------------

def test_signed_margin_decreases_along_the_diagonal(out_test):
    rs = [out_test(-s, s) for s in (0.1, 0.2, 0.3, 0.33)]
    gammas = [r.signed_margin for r in rs]
    assert all(a > b for a, b in zip(gammas, gammas[1:])), gammas
    assert [r.verdict for r in rs] == [CERTIFIED] * 3 + [NOT_CERTIFIED]
    for r in rs:
        assert (r.signed_margin > 0) == r.certified
        assert r.solver_margin == r.signed_margin  # the multiplier programme's optimum gamma
    assert gammas[0] == pytest.approx(0.180, abs=2e-3) and gammas[-1] == pytest.approx(-0.018, abs=2e-3)


def test_signed_margin_is_monotone_under_inclusion(in_test):
    # the vertex constraints of a larger box imply those of a smaller one (concavity): gamma can only drop
    chain = [(-0.1, 0.05), (-0.2, 0.25), (-0.34, 0.25), (-0.45, 0.4)]
    gammas = [in_test(*iv).signed_margin for iv in chain]
    assert all(a >= b - 1e-7 for a, b in zip(gammas, gammas[1:])), gammas
    assert gammas[0] > 0 > gammas[-1]


# --------------------------------------------------------------------------------------------
# 6. forced failures are never certified
# --------------------------------------------------------------------------------------------

def test_riccati_failure_is_inconclusive(fresh_out, monkeypatch):
    calls = []

    def failing(*args, **kwargs):
        calls.append(1)
        raise np.linalg.LinAlgError("forced failure")

    monkeypatch.setattr(kyp, "solve_dare", failing)
    r = fresh_out(*PAPER)
    assert calls  # the Riccati step was reached (gamma > 0) ...
    assert r.signed_margin > 0
    assert r.verdict == INCONCLUSIVE and not r.certified  # ... and its failure is not a certificate
    assert r.P == [] and r.checked_margin is None


def test_riccati_value_error_is_inconclusive(fresh_out, monkeypatch):
    def failing(*args, **kwargs):
        raise ValueError("forced failure")

    monkeypatch.setattr(kyp, "solve_dare", failing)
    r = fresh_out(*PAPER)
    assert r.verdict == INCONCLUSIVE and not r.certified


@pytest.mark.parametrize("X", [
    lambda n: np.eye(n),                                   # P = -I: negative definite
    lambda n: -np.diag(np.r_[np.ones(n - 1), -1.0]),       # P indefinite
    lambda n: np.full((n, n), np.nan),                     # garbage
    lambda n: -np.eye(n),                                  # P = I: positive, but no Lyapunov function here
    lambda n: -1e6 * np.eye(n),                            # same, huge
], ids=["minus-identity", "indefinite", "nan", "identity", "huge-identity"])
def test_wrong_riccati_solution_is_not_certified(X, fresh_out, monkeypatch):
    n = fresh_out.modes.n
    monkeypatch.setattr(kyp, "solve_dare", lambda *a, **k: X(n))
    r = fresh_out(*PAPER)
    assert not r.certified and r.verdict == INCONCLUSIVE
    P = -X(n)
    if np.all(np.isfinite(P)):  # and it is right not to: the matrix fails the vertex LMIs (independent check)
        assert normalised_margin(P, fresh_out.modes.vertices(*PAPER)) < 0


def test_certificate_of_a_smaller_interval_is_not_accepted_for_a_larger_one(fresh_out, monkeypatch):
    small = fresh_out(-0.1, 0.1)
    assert small.certified
    P_small = small.P[0]
    assert normalised_margin(P_small, fresh_out.modes.vertices(*PAPER)) < 0  # not a certificate of PAPER
    monkeypatch.setattr(kyp, "solve_dare", lambda *a, **k: -P_small)
    r = fresh_out(*PAPER)
    assert r.signed_margin > 0 and not r.certified and r.verdict == INCONCLUSIVE
    assert r.checked_margin < 0


def test_solver_error_is_inconclusive(fresh_out, monkeypatch):
    def failing(*args, **kwargs):
        raise cp.error.SolverError("forced failure")

    monkeypatch.setattr(fresh_out._problem, "solve", failing)
    r = fresh_out(*PAPER)
    assert r.verdict == INCONCLUSIVE and not r.certified
    assert "forced failure" in r.solver_status and r.P == [] and r.signed_margin is None


def test_no_multiplier_returned_is_inconclusive(fresh_out, monkeypatch):
    monkeypatch.setattr(fresh_out._problem, "solve", lambda *a, **k: None)  # leaves every value None
    r = fresh_out(*PAPER)
    assert r.verdict == INCONCLUSIVE and not r.certified and r.P == []


def test_solver_error_after_an_earlier_solve_is_inconclusive(fresh_out, monkeypatch):
    assert fresh_out(*PAPER).certified  # leaves its multiplier in the cvxpy variables

    def failing(*args, **kwargs):
        raise cp.error.SolverError("forced failure")

    monkeypatch.setattr(fresh_out._problem, "solve", failing)
    r = fresh_out(-0.1, 0.1)
    assert r.verdict == INCONCLUSIVE and not r.certified
    assert r.signed_margin is None


def _report_inaccurate(test, monkeypatch):
    """Make the multiplier programme of ``test`` end every solve with the status ``optimal_inaccurate``."""
    original = test._problem.solve

    def inaccurate(*args, **kwargs):
        original(*args, **kwargs)
        test._problem._status = "optimal_inaccurate"

    monkeypatch.setattr(test._problem, "solve", inaccurate)


def test_inaccurate_failure_is_inconclusive_not_refuted(fresh_out, monkeypatch):
    _report_inaccurate(fresh_out, monkeypatch)
    r = fresh_out(-0.325, 0.325)  # gamma < 0
    assert r.signed_margin < 0 and r.solver_status == "optimal_inaccurate"
    assert r.verdict == INCONCLUSIVE


def test_unreachable_margin_is_not_certified(output15, out_test):
    strict = MultiplierTest(output15, margin=0.5)
    r = strict(*PAPER)
    assert out_test(*PAPER).certified  # feasible with the default margin ...
    assert not r.certified and r.verdict == INCONCLUSIVE  # ... but not with margin 0.5
    assert r.margin == 0.5 and r.checked_margin < 0.5


# --------------------------------------------------------------------------------------------
# 7. bad parameters
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, word", [({"margin": 0}, "margin"), ({"margin": 1.5}, "margin"),
                                          ({"margin": True}, "margin"), ({"solver": "NOPE"}, "solver"),
                                          ({"points": 1}, "points"), ({"points": 2.5}, "points")])
def test_bad_multiplier_test_arguments(kwargs, word, output15):
    with pytest.raises(ValueError, match=word):
        MultiplierTest(output15, **kwargs)


def test_bad_interval(out_test):
    with pytest.raises(ValueError, match="delta_min"):
        out_test(0.3, -0.3)
    with pytest.raises(ValueError, match="delta_max"):
        out_test(0.0, float("nan"))


def test_make_test_kyp_backend(output15):
    with pytest.raises(ValueError, match="quadratic"):
        make_test(output15, kind="switched", backend="kyp")
    assert isinstance(make_test(output15), MultiplierTest)  # the default backend
    assert make_test(output15, margin=1e-4).margin == 1e-4


# --------------------------------------------------------------------------------------------
# 8. the searches: the paper's Fig. 8 interval
# --------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def bisection(out_test, output15):
    return search_interval(out_test, "bisection", tol=0.001, limits=search_limits(output15))


@pytest.mark.slow
def test_linear_search_gives_the_paper_interval(out_test, output15):
    res = search_interval(out_test, "linear", step=0.025, limits=search_limits(output15))
    assert res.certified_nominal
    assert res.delta_min == pytest.approx(-0.325, abs=1e-12) and res.delta_max == pytest.approx(0.3, abs=1e-12)
    legs = [(h["leg"], h["verdict"]) for h in res.history]
    # diagonal 0.025 ... 0.3 certified, 0.325 not; lower -0.325 yes, -0.35 no; upper 0.325 no
    assert legs == ([("nominal", CERTIFIED)] + [("diagonal", CERTIFIED)] * 12 + [("diagonal", NOT_CERTIFIED)]
                    + [("lower", CERTIFIED), ("lower", NOT_CERTIFIED), ("upper", NOT_CERTIFIED)])


def test_bisection_brackets_the_paper_interval(bisection, out_test, output15):
    res, tol = bisection, 0.001
    assert res.certified_nominal
    hist = res.history
    diag = [h for h in hist if h["leg"] == "diagonal"]
    s_star = max(h["delta_max"] for h in diag if h["verdict"] == CERTIFIED)
    # the linear search's diagonal stops at 0.3 (certified) before 0.325 (not certified):
    # the bisection's diagonal boundary lies between them
    assert 0.3 <= s_star < 0.325
    # ... and is bracketed to the tolerance by a failed diagonal point
    assert any(h["verdict"] != CERTIFIED and s_star < h["delta_max"] <= s_star + tol + 1e-12 for h in diag)
    a, b = -res.delta_min, res.delta_max
    assert a >= s_star and b >= s_star  # lower, then upper leg start from [-s*, s*]
    assert a < 0.35  # [-0.35, 0.3] is infeasible (LMI reference): so is [-0.35, s*]
    # the final interval is certified when re-tested, and not when grown by 2 tolerances
    again = out_test(-a, b)
    assert again.certified
    assert normalised_margin(again.P[0], out_test.modes.vertices(-a, b)) >= again.margin
    assert not out_test(-a - 2 * tol, b).certified
    assert not out_test(-a, b + 2 * tol).certified
    # The bisection does not contain the linear result: its diagonal goes beyond 0.3 (to s* ~ 0.316), so
    # its lower leg starts from a larger upper bound and stops earlier (a ~ 0.317 < 0.325).  Both end on
    # the boundary of the (downward-closed) certified region, so their union is not certified.
    assert res.delta_max >= PAPER[1]
    assert not out_test(min(-a, PAPER[0]), max(b, PAPER[1])).certified
    assert res.solves == len(hist) < 30


# --------------------------------------------------------------------------------------------
# the Riccati strictness search
# --------------------------------------------------------------------------------------------

# input realisation: just inside the LMI boundary (the reference t* < 0 at [-0.36, 0.36])
NEAR_INPUT_BOUNDARY = (-0.35836, 0.35836)


def riccati_family(test, Pi, etas):
    """Independent sweep: P from the KYP Riccati equation of multiplier Pi for every eta, with its margin."""
    lft = test.lft
    n = lft.A.shape[0]
    CD = np.block([[lft.C, lft.D], [np.zeros((2, n)), np.eye(2)]])
    Th = CD.T @ Pi @ CD
    Q, S, R = Th[:n, :n], Th[:n, n:], Th[n:, n:]
    out = []
    for eta in etas:
        try:
            X = scipy.linalg.solve_discrete_are(lft.A, lft.B, -(Q + eta * np.eye(n)), -R, s=-S)
        except np.linalg.LinAlgError:
            continue
        out.append((eta, normalised_margin(-X, test.modes.vertices(*NEAR_INPUT_BOUNDARY))))
    return out


def test_riccati_family_contains_a_certificate_near_the_input_boundary(in_test):
    r = in_test(*NEAR_INPUT_BOUNDARY)
    assert r.signed_margin > 1e-4  # a multiplier exists with a clear frequency margin
    Pi = np.tensordot(in_test._pi.value, in_test._basis, axes=1)
    family = riccati_family(in_test, Pi, kyp.ETAS)
    best_eta, best = max(family, key=lambda e: e[1])
    assert best >= 10 * in_test.margin  # a valid certificate of (16) at eta ~ 1e-6 (margin ~ 1e-5)
    # below the best eta the re-checked margin is ~ eta (what orders the search's attempts); above
    # it the Riccati equation is unsolvable or, with some multipliers (the last digits of Pi depend
    # on the solver's warm state), solvable with an invalid P: not asserted
    small = [(eta, m) for eta, m in family if eta <= best_eta and m > 0]
    ratios = [m / eta for eta, m in small]
    assert len(small) >= 2 and max(ratios) < 2 * min(ratios)


def test_riccati_search_finds_the_certificate_near_the_input_boundary(in_test):
    assert in_test(*NEAR_INPUT_BOUNDARY).certified


def test_the_screen_is_the_frequency_margin_of_the_full_test(fresh_out):
    # the screen (multiplier programme alone, no Riccati) gives the full test's signed margin,
    # positive where it certifies, negative where no multiplier exists; nothing at an unstable vertex
    inside, outside = fresh_out(-0.325, 0.3), fresh_out(-0.325, 0.35)
    assert inside.certified and not outside.certified
    g_in, g_out = fresh_out.screen(-0.325, 0.3), fresh_out.screen(-0.325, 0.35)
    assert g_in == pytest.approx(inside.signed_margin, rel=1e-6) and g_in > 0
    assert g_out == pytest.approx(outside.signed_margin, rel=1e-6) and g_out < 0
    assert fresh_out.screen(-0.3, 0.8) is None              # mode 1 unstable at 0.8
    with pytest.raises(ValueError, match="delta_min"):
        fresh_out.screen(0.3, -0.3)


# --------------------------------------------------------------------------------------------
# the multiplier of largest strictness (MultiplierTest._strict)
# --------------------------------------------------------------------------------------------

def dense_state_gram(lft, w):
    """X^H X with X = (e^{jw} I - A)^-1 B, by one dense solve per frequency."""
    n = lft.A.shape[0]
    out = []
    for x in w:
        X = np.linalg.solve(np.exp(1j * x) * np.eye(n) - lft.A, lft.B)
        out.append(X.conj().T @ X)
    return np.array(out)


def largest_eta(lft, Pi, w):
    """Largest eta with [G; I]* Pi [G; I] + eta F <= 0 at every w (generalised eigenvalues, dense)."""
    G, F = dense_response(lft, w), dense_state_gram(lft, w)
    best = np.inf
    for g, f in zip(G, F):
        T = np.vstack([g, np.eye(2)])
        M = T.conj().T @ Pi @ T
        best = min(best, scipy.linalg.eigh(-0.5 * (M + M.conj().T), 0.5 * (f + f.conj().T), eigvals_only=True)[0])
    return best


def test_frequency_gram_matches_a_dense_evaluation(in_test):
    w = np.array([0.0, 0.03, 0.4, 1.0, 2.2, np.pi])
    G, F = in_test.lft.frequency_response(w, gram=True)
    assert np.array_equal(G, in_test.lft.frequency_response(w))
    ref = dense_state_gram(in_test.lft, w)
    for f, r in zip(F, ref):
        assert np.linalg.norm(f - r) <= 1e-10 * np.linalg.norm(r)


@pytest.mark.parametrize("which", ["input", "output"])
def test_strictness_is_the_largest_eta_of_the_frequency_inequality(which, input15, output15):
    test = MultiplierTest({"input": input15, "output": output15}[which])
    assert test(*PAPER).certified  # solves the multiplier programme of largest gamma on PAPER
    P, margin, eta = test._strict(vertex_conditions(test.modes, "quadratic", *PAPER))
    eta_star = float(test._eta.value)
    Pi_strict = np.tensordot(test._strict_pi.value, test._basis, axes=1)
    Pi_gamma = np.tensordot(test._pi.value, test._basis, axes=1)
    w = test.frequencies
    # the programme's multiplier satisfies its frequency inequality with that eta (to solver accuracy) ...
    assert largest_eta(test.lft, Pi_strict, w) == pytest.approx(eta_star, rel=1e-5)
    # ... and no smaller an eta than the multiplier of largest gamma allows (it is feasible there)
    assert eta_star >= largest_eta(test.lft, Pi_gamma, w) * (1 - 1e-6)
    # its Riccati solution at the first fraction of that eta is a certificate, re-checked independently
    assert eta == pytest.approx(kyp.STRICT_FRACTIONS[0] * eta_star, rel=1e-12)
    assert margin >= test.margin and normalised_margin(P, test.modes.vertices(*PAPER)) >= test.margin


def kyp_form_on_the_circle(lft, Pi, eta, P, x):
    """[X; I]^H K(P) [X; I] at e^{jx}, K(P) the KYP matrix with strictness eta, written out densely."""
    n = lft.A.shape[0]
    AB = np.block([[lft.A, lft.B], [np.eye(n), np.zeros((n, 2))]])
    CD = np.block([[lft.C, lft.D], [np.zeros((2, n)), np.eye(2)]])
    K = AB.T @ scipy.linalg.block_diag(P, -P) @ AB + CD.T @ Pi @ CD + scipy.linalg.block_diag(eta * np.eye(n),
                                                                                              np.zeros((2, 2)))
    X = np.linalg.solve(np.exp(1j * x) * np.eye(n) - lft.A, lft.B)
    V = np.vstack([X, np.eye(2)])
    return V.conj().T @ K @ V


def test_the_popov_function_is_the_kyp_form_on_the_circle_whatever_p(in_test):
    # the P terms cancel for x = X w on the unit circle: the guard's reason why no P exists where
    # the Popov function has a positive eigenvalue
    rng = np.random.default_rng(7)
    n = in_test.lft.A.shape[0]
    Pi = rng.standard_normal((4, 4))
    Pi = Pi + Pi.T
    for x in (0.0, 0.3, 2.0):
        g, f = dense_response(in_test.lft, [x])[0], dense_state_gram(in_test.lft, [x])[0]
        T = np.vstack([g, np.eye(2)])
        popov = T.conj().T @ Pi @ T + 1e-3 * f
        for _ in range(2):
            P = rng.standard_normal((n, n))
            form = kyp_form_on_the_circle(in_test.lft, Pi, 1e-3, P + P.T, x)
            assert np.linalg.norm(form - popov) <= 1e-8 * np.linalg.norm(popov)


def test_popov_guard_agrees_with_the_largest_eta_of_a_dense_evaluation(fresh_out):
    assert fresh_out(*PAPER).certified
    fresh_out._strict_problem.solve(solver=fresh_out.solver)
    Pi = np.tensordot(fresh_out._strict_pi.value, fresh_out._basis, axes=1)
    eta_grid = largest_eta(fresh_out.lft, Pi, fresh_out.frequencies)  # independent, on the same grid
    assert eta_grid > 0
    assert not fresh_out._popov_violated(Pi, 0.99 * eta_grid)
    assert fresh_out._popov_violated(Pi, 1.01 * eta_grid)


def test_popov_guard_solves_no_riccati_equation_that_cannot_have_a_solution(fresh_out, monkeypatch):
    assert fresh_out(*PAPER).certified
    fresh_out._strict_problem.solve(solver=fresh_out.solver)
    Pi = np.tensordot(fresh_out._strict_pi.value, fresh_out._basis, axes=1)
    eta_grid = largest_eta(fresh_out.lft, Pi, fresh_out.frequencies)
    conditions = vertex_conditions(fresh_out.modes, "quadratic", *PAPER)
    calls = _count_riccati_solves(monkeypatch)
    assert fresh_out._solve(Pi, 10 * eta_grid, conditions) == (None, -np.inf) and not calls
    P, margin = fresh_out._solve(Pi, 0.5 * eta_grid, conditions)
    assert len(calls) == 1 and margin >= fresh_out.margin
    assert normalised_margin(P, fresh_out.modes.vertices(*PAPER)) >= fresh_out.margin


def _count_riccati_solves(monkeypatch):
    calls = []
    original = kyp.solve_dare

    def counted(*args):
        calls.append(1)
        return original(*args)

    monkeypatch.setattr(kyp, "solve_dare", counted)
    return calls


@pytest.mark.slow
def test_largest_strictness_certifies_a_loop_of_110_states_with_one_riccati_solve(monkeypatch):
    # N = 50, C = 2, delta at the input (110 states: at least STRICT_EARLY_STATES, so the programme
    # of largest strictness runs right after the first attempt, as at N = 125), the interval of the
    # N = 125 row's upper bound: the first decade of eta cannot be solved (the Popov function of the
    # multiplier of largest gamma has a positive eigenvalue on the grid, so it is not tried), and
    # the multiplier of largest strictness gives a certificate at its first eta
    interval = (-0.58, 0.0051)
    test = MultiplierTest(loop_polytope(ControllerDesign.paper(50, 2.0), gain_at="input"))
    assert test.lft.A.shape[0] == 110 >= kyp.STRICT_EARLY_STATES
    calls = _count_riccati_solves(monkeypatch)
    r = test(*interval)
    assert r.certified and r.signed_margin > 0.02 and kyp.STRICT_MULTIPLIER in r.message
    assert len(calls) == 1
    test._multiplier(*interval)
    Pi_gamma = np.tensordot(test._pi.value, test._basis, axes=1)
    assert largest_eta(test.lft, Pi_gamma, test.frequencies) < kyp.ETAS[0]  # independent of the guard
    assert normalised_margin(r.P[0], test.modes.vertices(*interval)) >= test.margin


def test_the_decades_of_eta_remain_the_fall_back(fresh_out, monkeypatch):
    monkeypatch.setattr(fresh_out, "_strict", lambda conditions: None)
    calls = _count_riccati_solves(monkeypatch)
    r = fresh_out(*PAPER)
    assert r.certified and kyp.GAMMA_MULTIPLIER in r.message and len(calls) >= 2  # past the first decade
    assert normalised_margin(r.P[0], fresh_out.modes.vertices(*PAPER)) >= fresh_out.margin


def test_a_strictness_solution_short_of_the_margin_does_not_stop_the_decades(fresh_out, monkeypatch):
    # early strictness programme (as at N = 125) returning a solution that is no certificate: the
    # decades of eta still run and certify, as they do without it
    monkeypatch.setattr(kyp, "STRICT_EARLY_STATES", 1)
    n = fresh_out.modes.n
    monkeypatch.setattr(fresh_out, "_strict", lambda conditions: (np.eye(n), -1.0, 1e-3))
    r = fresh_out(*PAPER)
    assert r.certified and kyp.GAMMA_MULTIPLIER in r.message
    assert normalised_margin(r.P[0], fresh_out.modes.vertices(*PAPER)) >= fresh_out.margin


def test_the_screen_counts_an_inaccurate_answer_as_the_full_test_does(fresh_out, monkeypatch):
    _report_inaccurate(fresh_out, monkeypatch)
    g = fresh_out.screen(-0.1, 0.1)
    r = fresh_out(-0.1, 0.1)
    assert r.certified and r.solver_status == "optimal_inaccurate"
    assert g == pytest.approx(r.signed_margin, rel=1e-9) and g > 0


N125_MAP = load_measurement("lmi_map_n125")["values"]["rows"]

#: With the refutation of refute/test_multiplier.py, on the session's N = 125 loop (tests/robustness/conftest.py).
N125 = pytest.mark.xdist_group("loops-n125")


@N125
@pytest.mark.slow
def test_the_stored_n125_map_is_a_map_of_certified_intervals(output125):
    """data/lmi_map_n125.json: 10 gains in both realisations, each interval containing 0 inside the
    per-mode spectral bounds (recomputed here at C = 4, delta at the output: the realisations have one
    transfer function, their mode matrices are similar, so the bounds are those of both rows); with delta at
    the output the widest is at the paper's gain C = 4 (as Fig. 8 at N = 15) and narrower than the paper's
    interval at N = 15."""
    width = lambda r: r["delta_max"] - r["delta_min"]  # noqa: E731
    lo, hi = search_limits(output125)
    for gain_at, rows in N125_MAP.items():
        assert [r["C"] for r in rows] == [float(C) for C in range(1, 11)]
        r = rows[3]  # the spectral bounds at C = 4, from scratch
        assert (lo, hi) == pytest.approx((r["spectral_min"], r["spectral_max"]), abs=1e-9)
        assert all(r["spectral_min"] < r["delta_min"] < 0 < r["delta_max"] < r["spectral_max"] for r in rows)
    best = max(N125_MAP["output"], key=width)
    assert best["C"] == 4.0 and width(best) < PAPER[1] - PAPER[0]


@N125
@pytest.mark.slow
def test_a_stored_n125_row_is_certified_again_and_is_the_boundary(out125_test):
    """The stored row at C = 4, delta at the output, certified again from scratch (certificate
    re-checked here by eigvalsh on the four vertex LMIs); 0.01 beyond its upper end is not certified."""
    row = next(r for r in N125_MAP["output"] if r["C"] == 4.0)
    interval = (row["delta_min"], row["delta_max"])
    r = out125_test(*interval)
    assert r.certified
    assert normalised_margin(r.P[0], out125_test.modes.vertices(*interval)) >= out125_test.margin
    assert not out125_test(row["delta_min"], row["delta_max"] + 0.01).certified
