"""Dwell-time certificates and the matched falsification (issue 12, items 1 and 5).

Every number is checked against an independent reference: certificates by ``eigvalsh`` on
conditions rebuilt here with ``numpy.linalg.matrix_power``, destabilising signals by simulating
the switched system sample by sample, the certified interval against the quadratic interval
(16) and the per-mode spectral interval.
"""
import json
import time

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.cli import main
from repswitch.robustness import AffineModes, loop_polytope
from repswitch.robustness.certificate import CERTIFIED, NOT_CERTIFIED, recheck
from repswitch.robustness.maps.dwell import DwellSettings, dwell_gain_row, dwell_row, quadratic_sides
from repswitch.robustness.dwell.lyapunov import (FrozenDwellTest, TimeVaryingDwellTest, _Powers, constant_interval,
                                        cycles_graph, default_graphs, gc_graph, piece_margin, rounding_floor,
                                        runs_graph)
from repswitch.robustness.bounds.falsify import dwell_falsification_bound, dwell_worst_sequence
from repswitch.robustness.dwell.interior import INTERIOR_MAX_UNKNOWNS, interior_fits, solve_graph_interior
from repswitch.robustness.dwell.barrier import NEAR, GraphSolution, solve_graph
from repswitch.robustness.quadratic.kyp import MultiplierTest
from repswitch.robustness.dwell.lazy import edge_margins, solve_lazy
from repswitch.robustness.refute.certificate import dual_bound
from repswitch.robustness.bounds.spectral import mode_intervals

# Individually stable (eigenvalues +-sqrt(0.2)); A1 A2 = diag(4, 0.01): alternating grows like 2^k.
# A2^2 = 0.2 I, so once closed runs last >= 2 samples every cycle contracts.
A1 = np.array([[0.0, 2.0], [0.1, 0.0]])
A2 = np.array([[0.0, 0.1], [2.0, 0.0]])
PAIR = AffineModes.certain(A1, A2)


@pytest.fixture(scope="module")
def loop15():
    return loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="output")


def rebuilt_conditions(graph, modes, delta):
    """The graph's conditions from scratch (matrix_power), independent of dwell._Powers."""
    mats = modes.at(delta)
    out = []
    for e in graph.edges:
        M = np.eye(modes.n)
        for m, k in e.runs:
            M = np.linalg.matrix_power(mats[m], k) @ M
        out.append((e.source, M, e.target))
    return out


def eig_margin(Ps, conditions):
    """Smallest eigenvalue over mean eigenvalue, by eigvalsh (as certificate.recheck, written out)."""
    scale = np.mean([np.trace(P) / P.shape[0] for P in Ps])
    worst = min(np.linalg.eigvalsh(P)[0] for P in Ps)
    for i, M, j in conditions:
        F = Ps[i] - M.T @ Ps[j] @ M
        worst = min(worst, np.linalg.eigvalsh(0.5 * (F + F.T))[0])
    return worst / scale


def simulate_growth(modes, delta, sequence, periods):
    """Growth per sample of x_{k+1} = A_sigma[k] x_k over ``periods`` repetitions of ``sequence``."""
    mats = modes.at(delta)
    x = np.random.default_rng(0).standard_normal(modes.n)
    log_norm = 0.0
    for p in range(periods):
        for m in sequence:
            x = mats[m] @ x
        nx = np.linalg.norm(x)
        if p >= periods // 2:  # second half: the transient is gone
            log_norm += np.log(nx)
        x /= nx
    return np.exp(log_norm / ((periods - periods // 2) * len(sequence)))


def admissible(sequence, dwell):
    """Closed runs (1) of the repeated sequence last >= dwell, open runs (0) >= 1."""
    s = list(sequence) * 2
    runs, k = [], 0
    while k < len(s):
        j = k
        while j < len(s) and s[j] == s[k]:
            j += 1
        runs.append((s[k], j - k))
        k = j
    return all(length >= dwell for m, length in runs[1:-1] if m == 1)


# ---- small pair with a known answer --------------------------------------------------------------

def test_pair_arbitrary_switching_destabilises_dwell_two_certifies():
    w = dwell_worst_sequence(PAIR, 0.0, 1, open_lengths=[1, 2, 3], closed_lengths=[1, 2, 3])
    assert w.destabilising and w.growth == pytest.approx(2.0, rel=1e-12)   # rho(A2 A1)^(1/2) = sqrt(4)
    assert FrozenDwellTest(PAIR, 1, form="gc", scale=False)(0.0).verdict != CERTIFIED
    for form in ("gc", "runs"):
        test = FrozenDwellTest(PAIR, 2, form=form, scale=False)
        r = test(0.0)
        assert r.verdict == CERTIFIED
        assert eig_margin(r.P, rebuilt_conditions(r.graph, PAIR, 0.0)) >= r.margin
    assert not dwell_worst_sequence(PAIR, 0.0, 2).destabilising


def test_graphs_cover_every_admissible_cycle():
    """Every cycle (a, b), b >= dwell, and every long run decomposes into edges of the runs graph."""
    d = 5
    g = runs_graph(d, am=3, bm=2, co=4, cc=3, f=2)
    edges = {(e.source, e.runs, e.target) for e in g.edges}
    am, bm, co, cc, f = (g.params[k] for k in ("am", "bm", "co", "cc", "f"))

    def cycle_path(a, b, nxt):
        """Edges of cycle (a, b) from its start node to ``nxt`` (0 = short open run next, 1 = long)."""
        node, path = (0, a) if a <= am else (2, a - (am + 1 - f)), []
        rest = node[1]
        node = node[0]
        if node == 2:
            path.append((1, ((0, am + 1 - f),), 2))
            while rest >= f + co:
                path.append((2, ((0, co),), 2))
                rest -= co
        if b < d + bm:
            return path + [(node, ((0, rest), (1, b)), nxt)]
        path.append((node, ((0, rest), (1, bm)), 3))
        left = b - bm
        while left >= d + cc:
            path.append((3, ((1, cc),), 3))
            left -= cc
        return path + [(3, ((1, left),), nxt)]

    for a in range(1, 30):
        for b in range(d, d + 30):
            for nxt in (0, 1):
                path = cycle_path(a, b, nxt)
                assert all(p in edges for p in path), (a, b, path)
                assert sum(k for _, runs, _ in path for _, k in runs) == a + b


def test_gc_graph_is_geromel_colaneri():
    g = gc_graph(15)
    assert [(e.source, e.runs, e.target) for e in g.edges] == [
        (0, ((0, 1),), 0), (0, ((0, 1),), 1), (1, ((1, 1),), 1), (1, ((1, 15),), 0)]


# ---- the loop at N = 15 ---------------------------------------------------------------------------

def test_frozen_certificate_n15_rechecked_and_fast(loop15):
    test = FrozenDwellTest(loop15, 15)
    start = time.perf_counter()
    r = test(0.3)
    seconds = time.perf_counter() - start
    assert r.verdict == CERTIFIED and seconds < 10.0
    conds = rebuilt_conditions(r.graph, test.modes, 0.3)
    assert eig_margin(r.P, conds) >= r.margin
    assert eig_margin(r.P, conds) == pytest.approx(r.checked_margin, rel=1e-6)
    # in the raw coordinates of the loop (z = S x): P_raw = S' P S satisfies the same inequalities
    S = test.scaling
    for i, M, j in rebuilt_conditions(r.graph, loop15, 0.3):
        F = S.T @ r.P[i] @ S - M.T @ S.T @ r.P[j] @ S @ M
        assert np.linalg.eigvalsh(0.5 * (F + F.T))[0] > 0


def test_beyond_the_quadratic_interval_needs_the_runs_graph(loop15):
    """delta = 0.45 is outside (16)'s interval [-0.325, 0.3] and the switched one [-0.425, 0.35]."""
    small = runs_graph(15, am=3, bm=2, co=6, cc=2, f=2)          # 52 edges instead of 173: a faster test
    test = FrozenDwellTest(loop15, 15, graphs=[gc_graph(15), small])
    r = test(0.45)
    assert r.verdict == CERTIFIED and r.graph is small
    assert eig_margin(r.P, rebuilt_conditions(small, test.modes, 0.45)) >= r.margin
    assert FrozenDwellTest(loop15, 15, form="gc")(0.45).verdict != CERTIFIED   # gc alone falls short


def test_unstable_mode_is_never_certified(loop15):
    r = FrozenDwellTest(loop15, 15)(0.6)   # closed mode unstable beyond 0.5016
    assert r.verdict == NOT_CERTIFIED and r.P == []


def test_destabilising_signal_of_the_law_by_simulation(loop15):
    w = dwell_worst_sequence(loop15, 0.48, 15)
    assert w.destabilising and admissible(w.sequence, 15)
    assert (w.sequence.count(0), w.sequence.count(1)) == (3, 16)
    assert simulate_growth(loop15, 0.48, w.sequence, 400) == pytest.approx(w.growth, abs=2e-4)
    assert simulate_growth(loop15, 0.48, w.sequence, 400) > 1.0
    assert FrozenDwellTest(loop15, 15, form="gc")(0.48).verdict != CERTIFIED   # and no certificate there


def test_falsification_bounds_n15(loop15):
    hi = dwell_falsification_bound(loop15, 15, 1, tol=0.002, start=0.4)
    lo = dwell_falsification_bound(loop15, 15, -1, tol=0.002, start=0.9)
    assert 0.470 < hi.delta < 0.478 and hi.destabilising
    assert -0.975 < lo.delta < -0.955 and lo.destabilising
    # the lower bound comes from a long cycle, not from a frozen mode (each mode is stable there)
    assert lo.sequence.count(0) > 20 and lo.sequence.count(1) > 20 and admissible(lo.sequence, 15)
    assert all(np.max(np.abs(np.linalg.eigvals(A))) < 1 for A in loop15.at(lo.delta))
    assert simulate_growth(loop15, lo.delta, lo.sequence, 300) > 1.0


def test_refined_cycle_destabilises_between_the_grid_lengths(loop15):
    """At -0.9653 every cycle of the geometric grid decays; the pattern search finds a neighbour
    of its best cycle (89, 111) that grows, confirmed by simulation and by matrix_power."""
    grid = dwell_worst_sequence(loop15, -0.9653, 15, refine=False)
    w = dwell_worst_sequence(loop15, -0.9653, 15)
    assert not grid.destabilising and (grid.sequence.count(0), grid.sequence.count(1)) == (89, 111)
    assert w.destabilising and admissible(w.sequence, 15) and w.growth > grid.growth
    a, b = w.sequence.count(0), w.sequence.count(1)
    A1, A2 = loop15.at(-0.9653)
    rho = np.max(np.abs(np.linalg.eigvals(np.linalg.matrix_power(A2, b) @ np.linalg.matrix_power(A1, a))))
    assert rho ** (1.0 / (a + b)) == pytest.approx(w.growth, rel=1e-12) and rho > 1.0
    assert simulate_growth(loop15, -0.9653, w.sequence, 300) > 1.0


def test_constant_interval_contains_quadratic_and_lies_in_the_necessary_bounds(loop15):
    """Pieces cover [-0.325, 0.3] (the quadratic interval, itself re-derived by the KYP test)."""
    assert MultiplierTest(loop15)(-0.325, 0.3).certified
    spectral = mode_intervals(loop15)
    lower = max(a for a, _ in spectral)
    upper = min(b for _, b in spectral)
    for side, limit in ((1, 0.3), (-1, 0.325)):
        r = constant_interval(FrozenDwellTest(loop15, 15, form="gc"), side, limit, h0=0.05)
        assert abs(r.bound) == pytest.approx(limit)
        assert lower < r.bound < upper
        spans = sorted((side * c - h, side * c + h) for c, h in r.pieces)   # in |delta|
        reach = 0.0  # the pieces are contiguous from 0 (in |delta|)
        for a, b in spans:
            assert a <= reach + 1e-12
            reach = max(reach, b)
        assert reach >= limit - 1e-12


def test_constant_interval_continues_from_an_interval_certified_by_the_quadratic_test(loop15):
    """Starting at the end of [0, 0.3] (certified by (16), re-derived here) the pieces extend it
    contiguously from there; a start beyond the limit or a certified interval without 0 is refused."""
    assert MultiplierTest(loop15)(-0.325, 0.3).certified
    r = constant_interval(FrozenDwellTest(loop15, 15, form="gc"), 1, 0.36, h0=0.02, certified=0.3)
    assert r.bound == pytest.approx(0.36) and r.frozen_bound >= 0.3
    spans = sorted((c - h, c + h) for c, h in r.pieces)
    assert spans[0][0] <= 0.3 + 1e-12                       # no gap at the start
    reach = 0.3
    for a, b in spans:
        assert a <= reach + 1e-12
        reach = max(reach, b)
    assert reach >= 0.36 - 1e-12
    with pytest.raises(ValueError, match="certified must be in"):
        constant_interval(FrozenDwellTest(loop15, 15, form="gc"), 1, 0.3, certified=0.4)
    with pytest.raises(ValueError, match="containing 0"):
        dwell_row(ControllerDesign.paper(15), DwellSettings(gain_at="output", form="gc"), certified=(0.1, 0.3))


def test_quadratic_sides_are_certified_by_16_and_refuted_just_beyond():
    """Each side of quadratic_sides is a certificate of (16) on [delta_min, 0] / [0, delta_max] in the
    realisation named, re-checked here on the four vertex LMIs, and nothing certifies one bisection
    step beyond in either realisation; both sides contain the map's row (notebook 06: [-0.375, 0.35],
    delta at the input) and lie inside the per-mode spectral bounds."""
    tol = 0.004
    q = quadratic_sides(ControllerDesign.paper(15, 4.0), tol=tol)
    assert q["delta_min"] <= -0.375 and q["delta_max"] >= 0.35
    assert set(q["by"].values()) <= {"input", "output"}
    for key, interval, beyond in (("min", (q["delta_min"], 0.0), (q["delta_min"] - 2 * tol, 0.0)),
                                  ("max", (0.0, q["delta_max"]), (0.0, q["delta_max"] + 2 * tol))):
        test = MultiplierTest(loop_polytope(ControllerDesign.paper(15, 4.0), gain_at=q["by"][key]))
        r = test(*interval)
        assert r.certified
        P = r.P[0]
        assert eig_margin([P], [(0, A, 0) for A in test.modes.vertices(*interval)]) >= 1e-6
        for gain_at in ("input", "output"):
            assert not MultiplierTest(ControllerDesign.paper(15, 4.0).polytope(gain_at))(*beyond).certified
    spectral = mode_intervals(loop_polytope(ControllerDesign.paper(15, 4.0)))
    assert max(a for a, _ in spectral) < q["delta_min"] and q["delta_max"] < min(b for _, b in spectral)


def test_a_certificate_of_16_seeds_every_graph(loop15):
    """seed(P) of a common quadratic certificate (16) on [-0.325, 0.3] satisfies every condition
    (D1) of the gc and runs graphs at both ends (rebuilt with matrix_power, checked by eigvalsh),
    and the frozen solve started from it certifies."""
    kt = MultiplierTest(loop15)
    r = kt(-0.325, 0.3)
    assert r.certified
    P = kt.scaling.T @ r.P[0] @ kt.scaling                      # the plant's coordinates
    for graph in (gc_graph(15), runs_graph(15)):
        test = FrozenDwellTest(loop15, 15, graphs=(graph,))
        seed = test.seed(P)
        assert len(seed) == graph.K
        for delta in (-0.325, 0.3):
            assert eig_margin(seed, rebuilt_conditions(graph, test.modes, delta)) > 0
    test = FrozenDwellTest(loop15, 15, form="gc")
    res = test(0.3, starts=test.seed(P))
    assert res.certified
    assert eig_margin(res.P, rebuilt_conditions(gc_graph(15), test.modes, 0.3)) >= res.margin


def test_a_warm_start_that_is_a_certificate_is_never_lost(loop15):
    """solve_graph(warm=True) from a certificate (the seed of (16) at delta = 0.3): still a
    certificate after one Newton step, and at least as good as the start after the full budget."""
    kt = MultiplierTest(loop15)
    r = kt(-0.325, 0.3)
    test = FrozenDwellTest(loop15, 15, form="gc")
    seed = test.seed(kt.scaling.T @ r.P[0] @ kt.scaling)
    conds = rebuilt_conditions(gc_graph(15), test.modes, 0.3)
    start = eig_margin(seed, conds)
    assert start > 0
    one = solve_graph(conds, 2, test.modes.n, starts=seed, target=1e-9, max_newton=1, warm=True)
    assert eig_margin(one.P, conds) > 0
    full = solve_graph(conds, 2, test.modes.n, starts=seed, target=1e-9, max_newton=60, warm=True)
    assert eig_margin(full.P, conds) >= start


def test_dwell_row_starts_its_pieces_at_the_quadratic_sides():
    """start="quadratic": the row records the quadratic sides and certifies at least them (the
    default "pieces" adds pieces of (16) first: tests/test_quadpieces.py); start="zero" starts at
    the nominal loop; another start is refused."""
    kwargs = dict(form="gc", h_min=0.05, tol=0.01)
    design = ControllerDesign.paper(8, 4.0)
    row = dwell_gain_row(design, DwellSettings(start="quadratic", **kwargs))
    q = row["quadratic"]
    again = quadratic_sides(ControllerDesign.paper(8, 4.0), tol=0.01)
    assert set(again.pop("certificates")) == {"min", "max"}      # matrices: seeds, not in the row
    assert row["start"] == "quadratic" and q == again | {"seconds": q["seconds"]}
    assert (row["certified_min"], row["certified_max"]) == (q["delta_min"], q["delta_max"])
    assert row["delta_min"] <= q["delta_min"] < 0 < q["delta_max"] <= row["delta_max"]
    zero = dwell_gain_row(design, DwellSettings(start="zero", **kwargs))
    assert zero["quadratic"] is None and (zero["certified_min"], zero["certified_max"]) == (0.0, 0.0)
    with pytest.raises(ValueError, match="start must be one of"):
        DwellSettings(start="middle", **kwargs)


def test_piece_certificate_holds_for_sampled_time_varying_delta(loop15):
    test = FrozenDwellTest(loop15, 15, form="gc")
    c, h = 0.2, 0.004
    r = test(c)
    m, floor = piece_margin(test.modes, r.graph, r.P, c, h)
    assert m >= max(floor, test.margin)
    rng = np.random.default_rng(1)
    for e in r.graph.edges:
        for _ in range(5):  # a random delta_k in the piece at every step of the word
            M = np.eye(loop15.n)
            for mode, k in e.runs:
                for _ in range(k):
                    M = test.modes.at(c + h * rng.uniform(-1, 1))[mode] @ M
            F = r.P[e.source] - M.T @ r.P[e.target] @ M
            assert np.linalg.eigvalsh(0.5 * (F + F.T))[0] > 0


def test_time_varying_dwell_certifies_the_quadratic_interval(loop15):
    """A delta varying in [-0.325, 0.3] (the polytope of (16)) under the dwell: clock-dependent certificate."""
    tv = TimeVaryingDwellTest(loop15, 15)
    r = tv(-0.325, 0.3)
    assert r.certified
    conds = []  # independent: every single-step edge at both vertices, rebuilt from the modes
    for d in (-0.325, 0.3):
        mats = tv.modes.at(d)
        conds += [(e.source, mats[e.runs[0][0]], e.target) for e in r.graph.edges]
    assert len(r.P) == 16 and eig_margin(r.P, conds) >= r.margin
    assert not tv(-0.3, 0.6).certified  # beyond the closed mode's spectral bound


# ---- command line ---------------------------------------------------------------------------------

def test_lmi_map_dwell_json(tmp_path):
    out = tmp_path / "dwell.json"
    assert main(["lmi-map", "--test", "dwell", "--N", "7", "--gains", "4", "--budget", "3", "--h-min", "0.01",
                 "--tol", "0.01", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["test"] == "dwell" and data["dwell"] == 7 and data["case"] == "constant delta"
    g = data["gains"][0]
    assert {"delta_min", "delta_max", "unstable_min", "unstable_max"} <= set(g)
    assert g["unstable_min"] < g["delta_min"] < 0 < g["delta_max"] < g["unstable_max"]
    assert g["spectral_min"] <= g["unstable_min"] + 0.01 and g["unstable_max"] <= g["spectral_max"] + 0.01
    assert g["unstable_max_signal"]["closed"] >= 7


@pytest.mark.parametrize("interior", [[], ["--dwell-interior"]])
def test_lmi_map_dwell_as_cached_tasks_gives_the_serial_rows(tmp_path, without_times, interior):
    common = ["lmi-map", "--test", "dwell", "--N", "8", "--gains", "4", "--dwell-form", "gc", "--h-min", "0.05",
              "--tol", "0.01"] + interior
    assert main(common + ["--cache", str(tmp_path / "cache"), "--json", str(tmp_path / "tasks.json")]) == 0
    assert main(common + ["--json", str(tmp_path / "serial.json")]) == 0
    assert len(list((tmp_path / "cache").glob("*.json"))) == 1

    runs = [json.loads((tmp_path / name).read_text()) for name in ("tasks.json", "serial.json")]
    rows = [without_times(run["gains"]) for run in runs]
    assert rows[0] == rows[1]
    assert all(run["interior"] is bool(interior) and run["gains"][0]["interior"] is bool(interior) for run in runs)
    assert all(run["path"] is None and run["gains"][0]["path"] is None for run in runs)


@pytest.mark.parametrize("extra, words", [
    (["--dwell", "0"], ["--dwell", "[1, 1000]"]),
    (["--h-min", "0"], ["--h-min", "(0, 0.1]"]),
    (["--h-min", "nan"], ["--h-min"]),
    (["--budget", "-1"], ["--budget", "> 0"]),
    (["--backend", "kyp"], ["--backend", "does not apply to --test dwell"]),
    (["--margin", "1e-12"], ["margin", "[1e-09, 1)"]),
    (["--dwell-start", "middle"], ["--dwell-start", "invalid choice", "quadratic", "zero"]),
    (["--dwell-form", "cycle"], ["--dwell-form", "invalid choice", "'auto+cycles'", "'cycles'"]),
    (["--dwell-path", "auto"], ["--dwell-path", "invalid choice", "'gc'", "'cycles'"]),
])
def test_dwell_bad_input_is_one_line(tmp_path, capsys, extra, words):
    with pytest.raises(SystemExit) as exc:
        main(["lmi-map", "--test", "dwell", "--N", "7", "--gains", "4", "--json", str(tmp_path / "x.json")] + extra)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("repswitch lmi-map: error: ")
    for w in words:
        assert w in err[0]
    assert not (tmp_path / "x.json").exists()


def test_the_stored_dwell_rows_are_bracketed_by_signals_that_grow():
    """data/dwell_c4.json (N = 15 and 125, C = 4): each destabilising signal, rebuilt here with
    matrix_power, is one the law can produce and grows at its delta; the certified interval
    contains the one-sided bounds of (16) and lies strictly inside the destabilising bounds."""
    from repswitch.io.traces import load_measurement

    for n, row in load_measurement("dwell_c4")["values"]["rows"].items():
        N = int(n)
        modes = loop_polytope(ControllerDesign.paper(N, 4.0), gain_at="input")
        assert row["unstable_min"] < row["delta_min"] <= row["certified_min"] < 0
        assert 0 < row["certified_max"] <= row["delta_max"] < row["unstable_max"]
        for side in ("min", "max"):
            w = row[f"unstable_{side}_signal"]
            A1, A2 = modes.at(w["delta"])
            if w["kind"] == "cycle":
                assert w["closed"] >= N and w["open"] >= 1
                M = np.linalg.matrix_power(A2, w["closed"]) @ np.linalg.matrix_power(A1, w["open"])
                growth = np.max(np.abs(np.linalg.eigvals(M))) ** (1.0 / (w["open"] + w["closed"]))
            else:  # a run that never ends
                growth = max(np.max(np.abs(np.linalg.eigvals(A))) for A in (A1, A2))
            assert growth > 1.0 and growth == pytest.approx(w["growth"], rel=1e-9)


# --- the graph problem by interior point (robustness.graphip): analytic optimum, strong duality,
# conditions rebuilt here, and the barrier method on the same problem
@pytest.mark.parametrize("a", [0.0, 0.6, 0.95])
def test_scalar_problem_reaches_its_analytic_optimum(a):
    # K = 1, n = 1: P - a^2 P >= t, P >= t, P = 1 (trace normalisation): t* = 1 - a^2
    sol = solve_graph_interior([(0, np.array([[a]]), 0)], 1, 1)
    assert sol.margin == pytest.approx(1 - a * a, abs=1e-7)
    assert sol.dual_bound == pytest.approx(1 - a * a, abs=1e-6) and sol.dual_bound >= sol.margin - 1e-12


def test_an_expanding_scalar_problem_is_refuted_by_its_checked_dual():
    sol = solve_graph_interior([(0, np.array([[1.1]]), 0)], 1, 1)
    assert sol.margin == pytest.approx(1 - 1.21, abs=1e-6)            # the best P still fails by 0.21
    check = dual_bound([(0, np.array([[1.1]]), 0)], 1, sol.weights, sol.node_weights)
    assert check.refutes and check.bound == pytest.approx(-0.21, abs=1e-6)


def test_too_large_a_problem_is_refused_with_its_size():
    n = 100
    assert not interior_fits(2, n, 4) and 2 * n * (n + 1) // 2 > INTERIOR_MAX_UNKNOWNS
    with pytest.raises(ValueError, match="too large for interior point.*10100 unknowns"):
        solve_graph_interior([(0, np.eye(n), 1)], 2, n)


@pytest.fixture(scope="module")
def input15():
    return loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="input")


def test_interior_point_certifies_where_the_barrier_stops(input15):
    # N = 15, C = 4, delta at the input, gc graph, -0.93: beyond the barrier method from scratch
    # within 20 Newton steps, certified by interior point (margin ~3e-5) and re-checked on
    # conditions rebuilt here
    delta = -0.93
    barrier = FrozenDwellTest(input15, 15, form="gc", max_newton=20)(delta)
    assert not barrier.certified
    test = FrozenDwellTest(input15, 15, form="gc", interior=True, max_newton=20)
    once = test(delta, interior=False)                            # the barrier only, for this call
    assert once.verdict == barrier.verdict and once.solver == "dwell-gc/barrier" and test.interior_failures == 0
    r = test(delta)
    assert r.verdict == CERTIFIED and r.solver == "dwell-gc/interior"
    assert test.solver == "dwell-gc/barrier+interior"
    Ps = [test.scaling.T @ P @ test.scaling for P in r.P]         # back to the coordinates of the modes
    m = eig_margin(Ps, rebuilt_conditions(gc_graph(15), input15, delta))
    assert 1e-5 < r.checked_margin < 1e-4 and m > 0
    assert test.last["gc"] is not None                            # the next barrier solve starts from it


def test_block_jacobi_preconditioner_certifies_near_the_gc_boundary(input15):
    # -0.9355 lies 1e-4 inside the interior-point limit of the gc graph (-0.9356): certified by the
    # preconditioned barrier from scratch (re-checked on conditions rebuilt here), not by the plain
    # conjugate gradients with the same budget of Newton steps
    delta = -0.9355
    test = FrozenDwellTest(input15, 15, form="gc")
    conds = test.conditions(delta, gc_graph(15))
    with_ = solve_graph(conds, 2, test.modes.n, max_newton=60)
    without = solve_graph(conds, 2, test.modes.n, max_newton=60, block_jacobi=False)
    Ps = [test.scaling.T @ P @ test.scaling for P in with_.P]
    assert eig_margin(Ps, rebuilt_conditions(gc_graph(15), input15, delta)) > 1e-7
    assert with_.margin > 1e-7 and without.margin < 0


def test_a_continuation_starts_the_barrier_just_below_the_last_margin(input15):
    # the certificate of -0.92 violates the gc conditions of -0.921 (margin about -5e-5): started just
    # below that margin (warm) the solve certifies -0.921 in a few Newton steps, from one unit below
    # (the path from far inside) in several times more; both re-checked
    test = FrozenDwellTest(input15, 15, form="gc")
    a = [test(d) for d in (-0.90, -0.91, -0.92)][-1]
    conds = test.conditions(-0.921, gc_graph(15))
    assert -NEAR < recheck(a.P, conds) < 0
    near = solve_graph(conds, 2, test.modes.n, starts=a.P, target=1e-9, polish=6, warm=True)
    far = solve_graph(conds, 2, test.modes.n, starts=a.P, target=1e-9, polish=6)
    assert recheck(near.P, conds) >= 1e-9 and recheck(far.P, conds) >= 1e-9
    assert 3 * near.iterations < far.iterations


def test_block_jacobi_preconditioner_inverts_a_majorant_of_the_node_blocks():
    # without self-loops the Hessian's node block is X -> mu sum_a W_a X W_a (W_a: the source cone's
    # inverse, M F^-1 M' of the entering condition, the node cone's inverse); the preconditioner is
    # the inverse of X -> mu S X S, S = sum_a W_a, and sum_a W_a (x) W_a <= S (x) S <= m sum_a W_a (x) W_a
    from repswitch.robustness.dwell.barrier import _Barrier
    rng = np.random.default_rng(3)
    n, mu = 5, 0.7
    M0, M1 = 0.15 * rng.standard_normal((2, n, n))
    bar = _Barrier([(0, M0, 1), (1, M1, 0)], 2, n)
    invs = bar.inverses(np.array([np.eye(n) * 2.0, np.eye(n) * 1.5]), -0.5)
    W = [[invs[0], M1 @ invs[1] @ M1.T, invs[2]], [invs[1], M0 @ invs[0] @ M0.T, invs[3]]]
    S = [sum(Wk) for Wk in W]
    prec = bar.preconditioner(invs, mu)
    for k in range(2):
        X = rng.standard_normal((n, n))
        X = X + X.T
        V = np.zeros((2, n, n))
        V[k] = X
        H, _ = bar.hess(invs, mu, V, 0.0)
        assert np.allclose(H[k], mu * sum(Wa @ X @ Wa for Wa in W[k]), rtol=1e-10, atol=1e-12)
        block = sum(float(np.vdot(X, Wa @ X @ Wa)) for Wa in W[k])
        assert block <= float(np.vdot(X, S[k] @ X @ S[k])) <= 3 * block
    Y = rng.standard_normal((2, n, n))
    Y = bar.project(Y + Y.transpose(0, 2, 1))
    R, rt = prec(Y, 2.0)
    expect = bar.project(np.array([np.linalg.solve(S[k], np.linalg.solve(S[k], Y[k]).T) for k in range(2)]) / mu)
    assert np.allclose(R, expect, rtol=1e-9, atol=1e-12)
    assert rt == pytest.approx(2.0 / (mu * sum(np.trace(F @ F) for F in invs[:2])))


def test_beyond_the_gc_graph_interior_point_finds_no_certificate_and_its_dual_bounds_its_margin(input15):
    # at -0.95 the best gc function by interior point fails the re-check (margin about -1.7e-5); the
    # dual matrices it returns, checked by eigvalsh, bound every margin from above (weak duality)
    test = FrozenDwellTest(input15, 15, form="gc", interior=True)
    conds = test.conditions(-0.95)
    sol = solve_graph_interior(conds, 2, test.modes.n)
    assert -1e-4 < sol.margin < 0
    check = dual_bound(conds, 2, sol.weights, sol.node_weights)
    assert check.bound + check.floor >= sol.margin and sol.dual_bound == pytest.approx(check.bound + check.floor)


def test_interior_point_is_given_up_after_consecutive_failures(input15, monkeypatch):
    # a continuation moving outward: after INTERIOR_FAILURES solves without a certificate, no more
    from repswitch.robustness.dwell import lyapunov as dwell

    calls = []

    def failing(conds, K, n):
        calls.append(1)
        return GraphSolution([np.eye(n)] * K, -1.0, np.inf, "optimal", 1, 0.0)

    monkeypatch.setattr(dwell, "solve_graph_interior", failing)
    test = FrozenDwellTest(input15, 15, form="gc", interior=True)
    for _ in range(dwell.INTERIOR_FAILURES + 2):
        assert not test(-0.95).certified
    assert len(calls) == dwell.INTERIOR_FAILURES == 2


# ---- the cycle-boundary graph and its constraint-generation solver (lazygraph) ------------------

def test_every_admissible_cycle_is_a_path_of_the_cycles_graph():
    d = 5
    g = cycles_graph(d, am=4, bm=3, co=3, cc=2, f=2)
    assert g.K == 3 and g.params["lazy"]
    edges = {(e.source, e.runs, e.target) for e in g.edges}
    am, bm, co, cc, f = (g.params[k] for k in ("am", "bm", "co", "cc", "f"))
    assert len(edges) == len(g.edges) == am * bm + am + 1 + cc + 1 + 1 + co * bm + co

    def path(a, b):
        """Edges of the cycle (a, b) from the cycle node 0 back to it."""
        node, rest, out = 0, a, []
        if a > am:
            out.append((0, ((0, am + 1 - f),), 1))
            node, rest = 1, a - (am + 1 - f)
            while rest >= f + co:
                out.append((1, ((0, co),), 1))
                rest -= co
        if b < d + bm:
            return out + [(node, ((0, rest), (1, b)), 0)]
        out.append((node, ((0, rest), (1, bm)), 2))
        left = b - bm
        while left >= d + cc:
            out.append((2, ((1, cc),), 2))
            left -= cc
        return out + [(2, ((1, left),), 0)]

    for a in range(1, 40):
        for b in range(d, d + 40):
            p = path(a, b)
            assert all(x in edges for x in p), (a, b, p)
            assert sum(k for _, runs, _ in p for _, k in runs) == a + b
            assert [x[0] for x in p][0] == 0 and p[-1][2] == 0


def test_edge_margins_are_recheck_on_rebuilt_conditions(input15):
    g = cycles_graph(15, am=5, bm=4, co=3, cc=3, f=2)
    rng = np.random.default_rng(3)
    Ps = []
    for _ in range(g.K):
        X = rng.standard_normal((input15.n, input15.n))
        Ps.append(X @ X.T + input15.n * np.eye(input15.n))
    conds = rebuilt_conditions(g, input15, -0.3)
    margins, nodes, floor = edge_margins(Ps, _Powers(input15.at(-0.3)).word, list(g.edges))
    scale = np.mean([np.trace(P) / P.shape[0] for P in Ps])
    per_edge = [np.linalg.eigvalsh(Ps[i] - M.T @ Ps[j] @ M)[0] / scale for i, M, j in conds]
    np.testing.assert_allclose(margins, per_edge, rtol=1e-9, atol=1e-9 * np.max(np.abs(per_edge)))
    assert min(margins.min(), nodes) == pytest.approx(recheck(Ps, conds), rel=1e-9)
    assert floor >= rounding_floor(Ps, conds)      # Frobenius norms: never a lower floor


def test_the_pair_is_certified_with_dwell_two_and_refuted_by_a_checked_dual_with_dwell_one():
    ok = FrozenDwellTest(PAIR, 2, graphs=(cycles_graph(2, am=4, bm=4, co=3, cc=3, f=2),), scale=False)(0.0)
    assert ok.verdict == CERTIFIED
    assert eig_margin(ok.P, rebuilt_conditions(ok.graph, PAIR, 0.0)) >= ok.margin
    g = cycles_graph(1, am=4, bm=4, co=3, cc=3, f=2)   # the cycle (1, 1) grows like rho(A2 A1) = 4
    sol = solve_lazy(g.edges, _Powers(PAIR.at(0.0)).word, g.K, 2, 1e-9)
    assert sol.status == "infeasible" and sol.dual_bound < 1e-9
    assert FrozenDwellTest(PAIR, 1, graphs=(g,), scale=False)(0.0).verdict == NOT_CERTIFIED


def test_cycle_boundary_certificate_beyond_the_gc_and_runs_graphs(input15):
    """At delta = -0.94 (N = 15, C = 4, input) the gc graph certifies nothing (nor does the runs
    graph: margin -0.107, measured, two minutes; the pieces of both stop at -0.9356 in
    data/dwell_c4.json); one matrix that decreases over each whole cycle does (a graph smaller
    than the default, for speed: 1 253 edges, about a minute)."""
    delta = -0.94
    assert not FrozenDwellTest(input15, 15, form="gc")(delta).certified
    test = FrozenDwellTest(input15, 15, graphs=(cycles_graph(15, am=30, bm=30, co=10, cc=10, f=5),))
    g = test.graphs[0]
    early = solve_lazy(g.edges, _Powers(test.modes.at(delta)).word, g.K, test.modes.n, 1e-9,
                       deadline=time.perf_counter())   # a deadline already passed: one round, undecided
    assert early.status == "time_limit" and early.rounds == 1 and early.margin < 1e-9
    r = test(delta)
    assert r.verdict == CERTIFIED and r.graph.form == "cycles" and len(r.graph.edges) == 1253
    assert eig_margin(r.P, rebuilt_conditions(r.graph, test.modes, delta)) >= max(r.margin, 1e-5)
    # continuation: the next frozen solve starts from this certificate and its active edges
    assert len(test.active["cycles"]) < 60
    # chain pieces of the cycles certificate (a delta varying inside them): a narrow one holds
    m, floor = piece_margin(test.modes, r.graph, r.P, delta, 2e-6)
    assert m >= floor


def test_default_graphs_name_the_cycles_form():
    assert [g.form for g in default_graphs(15, 40, "cycles")] == ["cycles"]
    assert [g.form for g in default_graphs(15, 40)] == ["gc", "runs"]          # auto is unchanged
    assert [g.form for g in default_graphs(15, 40, "auto+cycles")] == ["gc", "runs", "cycles"]
    assert [g.form for g in default_graphs(125, 260, "auto+cycles")] == ["gc", "cycles"]
    with pytest.raises(ValueError, match=r"form must be one of .*'auto\+cycles'.*got 'cycle'"):
        default_graphs(15, 40, "cycle")
    assert cycles_graph(15).params == {"am": 60, "bm": 60, "co": 20, "cc": 20, "f": 10, "lazy": True}
    with pytest.raises(ValueError, match="f must be in"):
        cycles_graph(15, am=3, f=4)
    assert len(runs_graph(15).edges) == 173 and len(gc_graph(15).edges) == 4


def test_the_path_phase_extends_the_chain_pieces_for_a_constant_delta(tmp_path):
    """N = 8, C = 4, gc, h_min 1e-3: the path phase of the gc graph (interpolated frozen certificates,
    constant delta) replaces its chain pieces and continues both sides from the pieces of (16) to
    where the frozen gc test stops, short of the law's destabilising cycles; a path of another graph
    follows the gc pieces."""
    with pytest.raises(ValueError, match="path must be None or one of"):
        DwellSettings(form="gc", path="auto")
    out = tmp_path / "path.json"
    assert main(["lmi-map", "--test", "dwell", "--N", "8", "--gains", "4", "--dwell-form", "gc", "--h-min", "1e-3",
                 "--tol", "0.01", "--dwell-path", "gc", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    row = data["gains"][0]
    assert data["path"] == "gc" and row["path"] == "gc"
    modes = loop_polytope(ControllerDesign.paper(8, 4.0), gain_at="input")
    for side, sign in (("min", -1), ("max", 1)):
        *before, path = row[f"phases_{side}"]
        assert [ph["graph"] for ph in before] == ["quadratic"]
        assert path["kind"] == "path" and path["graph"] == "gc" and path["pieces"] >= 3
        assert sign * path["bound"] > sign * before[-1]["bound"] + 0.002 and path["bound"] == row[f"delta_{side}"]
        assert "frozen test" in path["stop"] and path["segments"] >= path["pieces"]
        assert sign * row[f"delta_{side}"] < sign * row[f"unstable_{side}"]
        assert not dwell_worst_sequence(modes, row[f"delta_{side}"], 8).destabilising
    row = dwell_row(ControllerDesign.paper(8, 4.0), DwellSettings(form="gc", h_min=1e-3, budget=15.0, path="runs"))
    assert [(ph["graph"], ph.get("kind")) for ph in row["phases_max"]] == [("gc", None), ("runs", "path")]
