"""Zero-phase filters ``Q`` (:mod:`repswitch.filters`) against independent evaluations: the paper's ``Q``
zero-phase with unit DC gain, the unit ``Q``, bad taps refused."""
import numpy as np
import pytest

from repswitch.filters import ZeroPhaseFIR, paper_q, unit_q


def test_paper_q_is_zero_phase_with_unit_dc_gain():
    q = paper_q()
    assert q.m == 3 and q.dc_gain == pytest.approx(1.0, abs=1e-15)
    w = np.linspace(0, np.pi, 101)
    direct = sum(c * np.exp(-1j * w * (i - 3)) for i, c in enumerate(q.taps))  # taps of z^3 ... z^-3
    assert np.allclose(direct.imag, 0, atol=1e-15)
    assert np.allclose(q.frequency_response(w), direct.real, atol=1e-14)
    assert q.max_gain() == pytest.approx(1.0, abs=1e-12)  # all taps positive: max at DC
    assert q.frequency_response(np.pi) == pytest.approx(0.35 - 0.48 + 0.15 - 0.02)
    assert unit_q().m == 0 and unit_q().max_gain() == 1.0


@pytest.mark.parametrize("taps, match", [([0.2, 0.5, 0.3], "symmetric"), ([0.5, 0.5], "odd length")])
def test_bad_q_is_rejected(taps, match):
    with pytest.raises(ValueError, match=match):
        ZeroPhaseFIR(taps)
