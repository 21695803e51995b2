"""The shared input checks (:mod:`repswitch._validate`): :func:`check_signal` returns floats and names the
bad sample, as the plants' coefficients are checked."""
import numpy as np
import pytest

from repswitch._validate import check_signal
from repswitch.plants import DiscretePlant


def test_check_signal_returns_floats_and_names_the_bad_sample():
    out = check_signal([1, 2, 3], "x", 2)
    assert out.dtype == float and out.tolist() == [1.0, 2.0, 3.0]
    for bad, message in [([1.0], r"x must be a finite 1-D array of at least 2 sample\(s\), got shape \(1,\)"),
                         (np.ones((2, 2)), r"got shape \(2, 2\)"),
                         ([1.0, np.nan, np.inf], r"got 2 non-finite value\(s\), the first at index 1"),
                         ([1.0, 2.0j], "real numbers, got complex"),
                         (["a", "b"], "real numbers")]:
        with pytest.raises(ValueError, match=message):
            check_signal(bad, "x", 2)
    with pytest.raises(ValueError, match="b must be a finite 1-D array of real numbers"):
        DiscretePlant(b=[1.0 + 1.0j], a=[1.0], d=1, Ts=0.1)
