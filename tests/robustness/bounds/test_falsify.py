"""Destabilising signals of the switching law (repswitch.robustness.bounds.falsify).

References: the growth of each signal by simulating the switched system sample by sample and by
``matrix_power``; the signal checked to be one the law can produce; the growth of a cycle is
:func:`repswitch.closedloop.spectral_radius` of its product.
"""
import numpy as np
import pytest

from repswitch.closedloop import spectral_radius
from repswitch.robustness.bounds.falsify import dwell_falsification_bound, dwell_worst_sequence, worst_sequence
from repswitch.robustness.certificate import CERTIFIED
from repswitch.robustness.dwell.lyapunov import FrozenDwellTest
from repswitch.robustness.polytope import AffineModes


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


@pytest.mark.slow
def test_destabilising_signal_of_the_law_by_simulation(output15):
    w = dwell_worst_sequence(output15, 0.48, 15)
    assert w.destabilising and admissible(w.sequence, 15)
    assert (w.sequence.count(0), w.sequence.count(1)) == (3, 16)
    assert simulate_growth(output15, 0.48, w.sequence, 400) == pytest.approx(w.growth, abs=2e-4)
    assert simulate_growth(output15, 0.48, w.sequence, 400) > 1.0
    assert FrozenDwellTest(output15, 15, form="gc")(0.48).verdict != CERTIFIED   # and no certificate there


@pytest.mark.slow
def test_falsification_bounds_n15(output15):
    hi = dwell_falsification_bound(output15, 15, 1, tol=0.002, start=0.4)
    lo = dwell_falsification_bound(output15, 15, -1, tol=0.002, start=0.9)
    assert 0.470 < hi.delta < 0.478 and hi.destabilising
    assert -0.975 < lo.delta < -0.955 and lo.destabilising
    # the lower bound comes from a long cycle, not from a frozen mode (each mode is stable there)
    assert lo.sequence.count(0) > 20 and lo.sequence.count(1) > 20 and admissible(lo.sequence, 15)
    assert all(np.max(np.abs(np.linalg.eigvals(A))) < 1 for A in output15.at(lo.delta))
    assert simulate_growth(output15, lo.delta, lo.sequence, 300) > 1.0


def test_refined_cycle_destabilises_between_the_grid_lengths(output15):
    """At -0.9653 every cycle of the geometric grid decays; the pattern search finds a neighbour
    of its best cycle (89, 111) that grows, confirmed by simulation and by matrix_power."""
    grid = dwell_worst_sequence(output15, -0.9653, 15, refine=False)
    w = dwell_worst_sequence(output15, -0.9653, 15)
    assert not grid.destabilising and (grid.sequence.count(0), grid.sequence.count(1)) == (89, 111)
    assert w.destabilising and admissible(w.sequence, 15) and w.growth > grid.growth
    a, b = w.sequence.count(0), w.sequence.count(1)
    A1, A2 = output15.at(-0.9653)
    rho = np.max(np.abs(np.linalg.eigvals(np.linalg.matrix_power(A2, b) @ np.linalg.matrix_power(A1, a))))
    assert rho ** (1.0 / (a + b)) == pytest.approx(w.growth, rel=1e-12) and rho > 1.0
    assert simulate_growth(output15, -0.9653, w.sequence, 300) > 1.0


def test_falsification_growth_is_the_spectral_radius_of_the_cycle():
    rot = np.array([[0.0, -1.0], [1.0, 0.0]])
    modes = AffineModes.certain(0.5 * np.eye(2), 1.2 * rot)
    frozen = dwell_worst_sequence(modes, 0.0, dwell=2)
    assert frozen.sequence == (1,) and frozen.growth == spectral_radius(1.2 * rot)
    one = worst_sequence(modes, 0.0, max_length=1, max_dwell=1)
    assert one.sequence == (1,) and one.growth == spectral_radius(1.2 * rot @ np.eye(2))
