"""The sparse difference equations (:mod:`repswitch.difference`): a block against scipy's
``lfilter``, and its state arithmetic (cleared, and added from another block) as the superposition of
the inputs."""
import numpy as np
import pytest
from scipy import signal

from repswitch.difference import DifferenceEquation, sparse_terms


def _block():
    num, den = [0.5, 0.0, -0.2], [1.0, -0.6, 0.0, 0.1]
    return DifferenceEquation(sparse_terms(num), sparse_terms(den[1:], offset=1)), num, den


def test_state_arithmetic_is_the_superposition_of_the_inputs():
    u, v = np.random.default_rng(0).normal(size=(2, 40))
    a, num, den = _block()
    b, _, _ = _block()
    ya = [a.step(x) for x in u[:20]]
    yb = [b.step(x) for x in v[:20]]
    assert np.allclose(ya, signal.lfilter(num, den, u[:20]), atol=1e-12)
    a.add_state(b)                          # from now on: the response to u + v (inputs stopped at 20)
    b.clear()                               # and b the response to nothing
    w = np.r_[u[:20] + v[:20], np.zeros(20)]
    assert np.allclose([a.step(0.0) for _ in range(20)], signal.lfilter(num, den, w)[20:], atol=1e-12)
    assert [b.step(0.0) for _ in range(20)] == [0.0] * 20
    c, _, _ = _block()
    c.step(1.0)                             # one sample behind a (40 samples, ring of 4)
    with pytest.raises(ValueError, match="same sample"):
        a.add_state(c)
