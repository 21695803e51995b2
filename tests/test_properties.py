"""Property-based tests (``hypothesis``): no false certificate, an exact block simulator.

The examples are derandomised (the ``ci`` profile of ``conftest.py``): a run is repeatable,
and a failure prints the smallest example found.

* Certificates: for random matrices whose spectral radius is at, just below the rounding floor
  of, or above 1, no backend certifies; for random strictly stable pairs with a common
  Lyapunov function, every backend certifies, and its matrix ``P`` passes an independent
  eigenvalue check of ``A' P A - P < 0`` for every mode at both ends of the interval.
* Simulator: the block simulator equals the per-sample reference for every admissible ``N``
  (the smallest, ``m + d``, included), random schemes, gains, ``delta`` and switch rules.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from repswitch.design import ControllerDesign
from repswitch.filters import paper_q, unit_q
from repswitch.plants import endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.robustness.certificate import CERTIFIED, MIN_MARGIN, SPECTRAL_TOL
from repswitch.robustness.polytope import AffineModes, loop_polytope
from repswitch.robustness.maps.region import make_test, search_limits
from repswitch.schemes import CSV_COLUMNS, SCHEMES, simulate_signals
from repswitch.switching import FixedMode, SwitchingLaw, default_sigma

BACKENDS = [("quadratic", "first-order"), ("switched", "first-order"), ("quadratic", "cvxpy"),
            ("switched", "cvxpy")]
margins = st.floats(min_value=MIN_MARGIN, max_value=1e-3)
seeds = st.integers(min_value=0, max_value=2 ** 32 - 1)


def orthogonal(seed: int, n: int) -> np.ndarray:
    q, r = np.linalg.qr(np.random.default_rng(seed).standard_normal((n, n)))
    return q * np.sign(np.diag(r))


def lyapunov_decrease(P: np.ndarray, A: np.ndarray) -> float:
    """Largest eigenvalue of ``A' P A - P`` relative to ``P``'s (negative: a certificate)."""
    P = 0.5 * (P + P.T)
    return float(np.linalg.eigvalsh(A.T @ P @ A - P).max() / np.linalg.eigvalsh(P).max())


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=seeds, n=st.integers(2, 4), margin=margins,
       gap=st.sampled_from([0.0, 0.5 * SPECTRAL_TOL, -1e-12, -1e-3]), which=st.sampled_from(BACKENDS))
def test_a_marginal_or_unstable_pair_is_never_certified(seed, n, margin, gap, which):
    """Orthogonal matrices scaled to a spectral radius 1 - gap (gap below the floor or negative)."""
    kind, backend = which
    modes = AffineModes.certain((1 - gap) * orthogonal(seed, n), (1 - gap) * orthogonal(seed + 1, n))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = make_test(modes, kind, backend, margin=margin)(0.0, 0.0)
    assert result.verdict != CERTIFIED and not result.certified, result.message


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=seeds, n=st.integers(2, 4), margin=st.floats(min_value=MIN_MARGIN, max_value=1e-4),
       rho=st.floats(min_value=0.3, max_value=0.99), spread=st.floats(min_value=0.0, max_value=0.05),
       which=st.sampled_from(BACKENDS))
@pytest.mark.slow
def test_a_stable_pair_is_certified_and_its_certificate_checks_out(seed, n, margin, rho, spread, which):
    """``A_i(delta) = (rho + delta spread) Q_i`` with ``Q_i`` orthogonal: ``P = I`` works on
    ``delta in [-1, 1]``; a returned certificate is re-verified here by eigenvalues."""
    kind, backend = which
    Q1, Q2 = orthogonal(seed, n), orthogonal(seed + 1, n)
    modes = AffineModes((rho * Q1, rho * Q2), (spread * Q1, spread * Q2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = make_test(modes, kind, backend, margin=margin)(-1.0, 1.0)
    assert result.verdict == CERTIFIED, result.message
    assert result.checked_margin >= margin
    # quadratic (16): A' P A - P < 0 for every mode; switched (Daafouz et al. 2002, Th. 2):
    # A_m' P_k A_m - P_m < 0 for every pair (m, k); both at the two ends of the interval
    Ps = list(result.P) * (2 if kind == "quadratic" else 1)
    for delta in (-1.0, 1.0):
        for m, A in enumerate(modes.at(delta)):
            for k in range(2):
                P_m, P_k = (Ps[0], Ps[0]) if kind == "quadratic" else (Ps[m], Ps[k])
                P_m, P_k = 0.5 * (P_m + P_m.T), 0.5 * (P_k + P_k.T)
                assert np.linalg.eigvalsh(P_m).min() > 0
                worst = np.linalg.eigvalsh(A.T @ P_k @ A - P_m).max() / np.linalg.eigvalsh(P_m).max()
                assert worst < 0, (delta, m, k, worst)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(N=st.integers(7, 15), C=st.floats(min_value=1.0, max_value=8.0), which=st.sampled_from(["low", "high"]))
@pytest.mark.slow
def test_the_loop_at_either_spectral_limit_is_never_certified_by_the_kyp_test(N, C, which):
    modes = loop_polytope(ControllerDesign.paper(N, C))
    lo, hi = search_limits(modes)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = make_test(modes, "quadratic", "kyp")(*((0.0, hi) if which == "high" else (lo, 0.0)))
    assert result.verdict != CERTIFIED, (N, C, which, result.message)


@st.composite
def runs(draw):
    """A random admissible simulation: N from m + d, a scheme, gains, delta, a switch rule, signals."""
    q = draw(st.sampled_from([paper_q(), unit_q()]))
    rule = draw(st.sampled_from(["period", "level", "open", "closed"]))
    d = endoscope_axis().d
    # the PRC needs N >= m + d (causal P^-1 Q z^-N), the detector S (11), which the simulator
    # always computes, N >= 2 d - 1: the smallest N is 7 with either Q
    N = draw(st.integers(max(q.m + d, 2 * d - 1), 30))
    prc = RepetitiveController(endoscope_axis(), N, q)
    scheme = draw(st.sampled_from(SCHEMES))
    law = (SwitchingLaw(default_sigma(prc) * draw(st.floats(0.3, 3.0)), rule) if rule in ("period", "level")
           else FixedMode(1 if rule == "open" else 2))
    delta = draw(st.one_of(st.floats(-0.6, 0.6), st.lists(st.floats(-0.6, 0.6), min_size=2, max_size=3)))
    C = draw(st.floats(0.5, 6.0))
    n = 10 * N
    rng = np.random.default_rng(draw(seeds))
    k = np.arange(n)
    dist = rng.uniform(5, 40) * np.sin(2 * np.pi * k / N) + rng.uniform(-30, 30) * (k >= rng.integers(2 * N, n))
    r = rng.uniform(0, 20) * np.sin(2 * np.pi * k / N + rng.uniform(0, 6))
    kw = dict(k_on=draw(st.integers(0, 3 * N)), delta=np.asarray(delta) if isinstance(delta, list) else delta)
    design = ControllerDesign(prc.model, N, q, C=C, Cref=draw(st.floats(0.5, 6.0)), switching=law)
    return design, scheme, r, dist + rng.normal(0, 0.5, n), kw


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(run=runs())
@pytest.mark.slow
def test_block_simulator_equals_the_per_sample_reference(run):
    design, scheme, r, d, kw = run
    a = simulate_signals(scheme, design, r, d, method="block", **kw)
    b = simulate_signals(scheme, design, r, d, method="sample", **kw)
    assert np.array_equal(a.switch, b.switch)
    for col in CSV_COLUMNS:
        x, y = np.asarray(getattr(a, col)), np.asarray(getattr(b, col))
        scale = max(1.0, float(np.max(np.abs(y))))
        assert np.max(np.abs(x - y)) <= 1e-9 * scale, col


def test_the_profile_is_derandomised():
    assert settings().derandomize, "conftest.py registers and loads the derandomised 'ci' profile"
    assert settings().deadline is None


@pytest.mark.parametrize("gap", [0.0, 1e-12])
def test_eigenvalue_check_of_this_file_rejects_a_rotation(gap):
    """The independent check used above is itself able to fail."""
    A = (1 - gap) * orthogonal(0, 3)
    assert lyapunov_decrease(np.eye(3), A) >= -1e-11
