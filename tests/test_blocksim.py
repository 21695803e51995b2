"""The block simulator (``simulate_signals(..., method="block")``, :mod:`repswitch.blocksim`) equals
the per-sample reference (``method="sample"``) to 1e-9 for every admissible N, every scheme,
random gain errors, controllers, switch laws and plants."""
import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.filters import paper_q
from repswitch.plants import DiscretePlant, endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.schemes import CSV_COLUMNS, simulate_signals
from repswitch.switching import FixedMode, SwitchingLaw, default_sigma

SCHEMES = ("prc", "feedforward", "feedback", "switching")


def _signals(rng, N, n):
    k = np.arange(n)
    r = rng.uniform(0, 20) * np.sin(2 * np.pi * k / N + rng.uniform(0, 6))
    d = rng.uniform(5, 40) * np.sin(2 * np.pi * k / N) + rng.uniform(-30, 30) * (k >= rng.integers(2 * N, n))
    return r, d + rng.normal(0, rng.uniform(0, 1), n)


@pytest.mark.slow
def test_block_simulator_equals_the_per_sample_reference_for_every_admissible_n():
    import control

    rng = np.random.default_rng(2024)
    smallest = paper_q().m + endoscope_axis().d                    # 7 = m + d = 2 d - 1
    for N in range(smallest, 31):
        prc = RepetitiveController(endoscope_axis(), N, paper_q())
        for scheme in SCHEMES:
            deltas = rng.uniform(-0.5, 0.5, size=2)
            c = rng.uniform(1.0, 6.0)
            C = c if rng.random() < 0.6 else control.tf([c, -0.8 * c], [1.0, -0.5], prc.Ts)
            pick = rng.integers(4)
            law = (SwitchingLaw(default_sigma(prc) * rng.uniform(0.3, 3.0), ("period", "level")[pick % 2])
                   if pick < 2 else FixedMode(int(pick - 1)))
            plant = None if rng.random() < 0.7 else DiscretePlant(b=[prc.Ts], a=[1.0, -1.0], d=5, Ts=prc.Ts)
            r, d = _signals(rng, N, 12 * N)
            design = ControllerDesign(prc.model, N, q=prc.q, C=C, Cref=C, switching=law)
            kw = dict(k_on=int(rng.integers(0, 3 * N)), delta=deltas, plant=plant)
            a = simulate_signals(scheme, design, r, d, method="block", **kw)
            b = simulate_signals(scheme, design, r, d, method="sample", **kw)
            where = f"N = {N}, scheme {scheme}, delta {deltas}, C {C}, law {law}, plant {plant}"
            assert np.array_equal(a.switch, b.switch), where
            for col in CSV_COLUMNS:
                worst = np.max(np.abs(np.asarray(getattr(a, col)) - np.asarray(getattr(b, col))))
                assert worst < 1e-9, f"{col}: {worst:.3g} at {where}"
