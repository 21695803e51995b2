"""Argument checks that raise a ``ValueError`` naming the parameter and its allowed range."""
from __future__ import annotations

import math
import numbers

__all__ = ["check_finite", "check_positive", "check_int", "check_choice", "check_same_ts", "check_array", "check_signal"]


def check_finite(value, name: str) -> float:
    """Return ``float(value)``; raise if it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


def check_positive(value, name: str) -> float:
    """Return ``float(value)``; raise unless it is finite and ``> 0``."""
    value = check_finite(value, name)
    if value <= 0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return value


def check_int(value, name: str, minimum: int | None = None) -> int:
    """Return ``int(value)``; raise unless it is an integer ``>= minimum`` (an integral float counts, a bool not)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        if not isinstance(value, bool) and isinstance(value, numbers.Real) and float(value).is_integer():
            value = int(value)
        else:
            raise ValueError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return value


def check_choice(value, name: str, choices):
    """Return ``value``; raise unless it is one of ``choices`` (the message lists them)."""
    choices = tuple(choices)
    try:
        ok = value in choices
    except TypeError:  # an unhashable value of a mapping's keys
        ok = False
    if not ok:
        allowed = (f"{choices[0]!r} or {choices[1]!r}" if len(choices) == 2
                   else "one of " + ", ".join(repr(c) for c in choices))
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return value


def check_same_ts(rel_tol: float = 1e-12, **periods) -> float:
    """Check that every sampling period given by keyword is the same; return it."""
    items = list(periods.items())
    ref_name, ref = items[0]
    for name, ts in items[1:]:
        if not math.isclose(ts, ref, rel_tol=rel_tol, abs_tol=0.0):
            listing = ", ".join(f"{n}.Ts = {t}" for n, t in items)
            raise ValueError(f"mismatched sampling periods: {listing}; they must all be equal")
    return ref


def check_array(x, name: str, what: str, shape_ok, shape_text: str):
    """Return ``x`` as a float ndarray; raise unless it is a real, finite array whose shape passes
    ``shape_ok(shape)``.

    Checked before any conversion, each refusal naming ``name``: a ragged nested sequence, ``None``,
    text, booleans and complex numbers are refused (not cut to their real part, nor counted as 0/1);
    integers and floats of any width are accepted.  ``what`` names the array expected ("a finite
    1-D array"), ``shape_text`` its shape in the refusal of another shape.
    """
    import numpy as np  # here, not at the top: the book's tooling uses the other checks without numpy

    real = f"{name} must be {what} of real numbers"
    try:
        arr = np.asarray(x)
    except (TypeError, ValueError):  # a ragged nested sequence
        raise ValueError(f"{real}, got a ragged sequence (rows of different lengths)") from None
    kind = arr.dtype.kind
    if kind == "O" and arr.size and all(isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))
                                        for v in arr.flat):
        kind = "f"              # Python numbers of mixed types (Fraction, Decimal, ...)
    if kind == "c":
        raise ValueError(f"{real}, got complex values")
    if kind == "b":
        raise ValueError(f"{real}, got booleans")
    if kind not in "iuf":
        raise ValueError(f"{real}, got {x!r}" if arr.ndim == 0 else f"{real}, got elements of type {arr.dtype}")
    try:
        arr = arr.astype(float, copy=False)
    except OverflowError:   # an integer beyond the float range
        raise ValueError(f"{name} must be {what} (no NaN or infinity), got a value beyond the float range") from None
    if not shape_ok(arr.shape):
        raise ValueError(f"{name} must be {shape_text}, got shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        first = np.argwhere(bad)[0]
        where = int(first[0]) if arr.ndim == 1 else tuple(int(i) for i in first)
        raise ValueError(f"{name} must be {what} (no NaN or infinity), got {int(bad.sum())} non-finite "
                         f"value(s), the first at index {where}")
    return arr


def check_signal(x, name: str, min_length: int = 1):
    """Return ``x`` as a float ndarray; raise unless it is a real, finite 1-D array of at least
    ``min_length`` samples (a sampled signal, a record, a coefficient sequence), as :func:`check_array`."""
    return check_array(x, name, "a finite 1-D array", lambda shape: len(shape) == 1 and shape[0] >= min_length,
                       f"a finite 1-D array of at least {min_length} sample(s)")
