"""The shared input checks (:mod:`repswitch._validate`): :func:`check_signal` returns floats and names the
bad sample, as the plants' coefficients are checked."""
import numpy as np
import pytest

from repswitch._validate import check_array, check_signal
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


@pytest.mark.parametrize("bad, message", [
    (np.ones(4, dtype=bool), "x must be a finite 1-D array of real numbers, got booleans"),
    ([True, False, True], "got booleans"),
    (np.arange(4) + 0j, "got complex values"),
    ([[1.0, 2.0], [3.0]], r"got a ragged sequence \(rows of different lengths\)"),
    (None, "real numbers, got None"),
    ("abc", "real numbers, got 'abc'"),
    (np.array([object()] * 3), "got elements of type object"),
    ([10 ** 400, 1], "a value beyond the float range"),
])
def test_check_signal_refuses_what_is_not_a_real_signal_before_converting_it(bad, message):
    with pytest.raises(ValueError, match=message):
        check_signal(bad, "x")


def test_check_signal_takes_every_real_number_type_unchanged():
    from fractions import Fraction

    for good in ([1, 2, 3], np.arange(1, 4, dtype=np.uint8), np.arange(1, 4, dtype=np.float32),
                 [Fraction(1), 2, np.float64(3.0)]):
        out = check_signal(good, "x")
        assert out.dtype == float and out.tolist() == [1.0, 2.0, 3.0]


def test_check_int_takes_integral_numbers_and_refuses_bools():
    from repswitch._validate import check_int

    assert check_int(3, "k") == 3 and check_int(3.0, "k") == 3 and check_int(np.int64(3), "k", minimum=3) == 3
    for bad in (True, np.bool_(True), 1.5, float("inf"), float("nan"), "3", None):
        with pytest.raises(ValueError, match="k must be an integer"):
            check_int(bad, "k")


@pytest.mark.parametrize("x, message", [
    ([[True, False], [False, True]], "M must be a finite real 2x2 matrix of real numbers, got booleans"),
    ([[1j, 0], [0, 1]], "got complex values"),
    ([[1, 2], [3]], "got a ragged sequence"),
    (np.ones((3, 3)), r"M must be a finite real 2x2 matrix, got shape \(3, 3\)"),
    ([[1.0, 0.0], [np.inf, 1.0]], r"1 non-finite value\(s\), the first at index \(1, 0\)"),
])
def test_an_array_of_any_shape_is_refused_as_the_signals_are(x, message):
    with pytest.raises(ValueError, match=message):
        check_array(x, "M", "a finite real 2x2 matrix", lambda shape: shape == (2, 2), "a finite real 2x2 matrix")


def test_an_array_of_integers_is_a_float_array():
    out = check_array([[1, 2], [3, 4]], "M", "a finite real 2x2 matrix", lambda shape: shape == (2, 2), "2x2")
    assert out.dtype == float and out.tolist() == [[1.0, 2.0], [3.0, 4.0]]
