"""The switching law's detector (:mod:`repswitch.switching`): its window's smallest admissible N
(``2 d - 1``), and its noise level equal to the direct convolution of the window with the
learning signal's impulse response, computed without an O(N^2) cost at long periods."""
import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.filters import paper_q, unit_q
from repswitch.plants import endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.schemes import simulate_signals
from repswitch.switching import detector_noise_level, detector_window


def test_detector_window_states_its_smallest_n():
    assert detector_window(7, 4)[0] == 0 and detector_window(8, 4)[0] == 0 and detector_window(9, 4)[0] == 1
    with pytest.raises(ValueError, match=r"N must be >= 2 d - 1 = 7 .* got N = 6 with d = 4"):
        detector_window(6, 4)
    with pytest.raises(ValueError, match=r"N must be >= 2 d - 1 = 7"):
        simulate_signals("prc", ControllerDesign(endoscope_axis(), 6, q=unit_q()), np.zeros(50), np.zeros(50))


def test_detector_noise_level_is_the_direct_convolution_and_scales_to_long_periods():
    for N in (7, 15, 125):
        prc = RepetitiveController(endoscope_axis(), N, paper_q())
        lags = detector_window(N, prc.model.d)
        w = np.zeros(lags[-1] + 1)
        w[lags] = 1.0
        s = np.zeros(N + prc.q.m + 1)
        s[0] = 1.0
        s[N - prc.q.m:] -= prc.q.causal_taps
        assert detector_noise_level(prc) == pytest.approx(np.linalg.norm(np.convolve(w, s)), rel=1e-13)
    big = RepetitiveController(endoscope_axis(), 2_000_000, paper_q())   # O(N^2) before: hours
    assert np.isfinite(detector_noise_level(big))
