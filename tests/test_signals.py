"""Property-based tests (``hypothesis``) of the resamplers of :mod:`repswitch.signals`: finite in, finite out or a
clear error.

For any time axis (increasing or not, any spacing from 1e-6 s to 10 s, with holes), any samples
(from 1e-300 to 1e300 in size, NaN, complex) and any loop period, :func:`~repswitch.signals.resample_linear` and
:func:`~repswitch.signals.resample_polyphase` return a finite signal on the uniform grid ``k Ts``, or raise a
one-line ``ValueError`` naming ``t``, ``x`` or ``Ts``.  The linear resampler's output stays within the
range of its input (it makes up nothing), a reference property checked on every accepted example.  A sine with
spikes of any size up to the float range is resampled with its sine kept (never all zeros), or refused naming
the outlier.
"""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from repswitch.signals import resample_linear, resample_polyphase, robust_peak_to_peak

STEPS = st.lists(st.floats(-1.0, 10.0), min_size=0, max_size=40)
SIZES = st.sampled_from([1e-300, 1e-3, 1.0, 1e6, 1e300])
TS = st.one_of(st.sampled_from([0.04, 0.1, 1e-6, 10.0, 0.0, -0.04, float("nan"), float("inf")]),
               st.floats(1e-4, 2.0))


def _signal(steps, size, seed, bad):
    t = np.cumsum(np.r_[0.0, np.asarray(steps, dtype=float)])
    x = size * np.random.default_rng(seed).standard_normal(t.size)
    if bad == "nan" and x.size:
        x[x.size // 2] = np.nan
    if bad == "complex":
        x = x + 1j
    return t, x


@settings(max_examples=150, deadline=None)
@given(steps=STEPS, size=SIZES, Ts=TS, seed=st.integers(0, 2 ** 16), bad=st.sampled_from(["", "", "nan", "complex"]),
       which=st.sampled_from(["linear", "polyphase"]))
def test_resampling_is_finite_or_a_named_error(steps, size, Ts, seed, bad, which):
    t, x = _signal(steps, size, seed, bad)
    resample = resample_linear if which == "linear" else resample_polyphase
    try:
        tk, xk = resample(t, x, Ts)
    except ValueError as exc:
        text = str(exc)
        assert "\n" not in text.strip() and any(w in text for w in ("t ", "t[", "x ", "Ts", "gap", "spacing")), text
        return
    assert bad == "" and tk.shape == xk.shape and tk.size >= 1
    assert np.all(np.isfinite(tk)) and np.all(np.isfinite(xk)), (t, x, Ts)
    assert np.allclose(np.diff(tk), Ts, rtol=1e-9, atol=1e-12 * max(1.0, abs(tk).max()))
    if which == "linear":
        assert x.min() <= xk.min() and xk.max() <= x.max()


@settings(max_examples=100, deadline=None)
@given(spikes=st.lists(st.tuples(st.integers(0, 749), st.sampled_from([1e3, 1e9, 1e11, 1e300, 1.7e308, -1.7e308])),
                       max_size=3),
       which=st.sampled_from(["linear", "polyphase"]), Ts=st.sampled_from([0.04, 0.1, 0.03]))
def test_a_spike_of_any_size_keeps_the_rest_of_the_signal_or_is_named(spikes, which, Ts):
    t = np.arange(750) * 0.04
    x = 20.0 * np.sin(2 * np.pi * t / 5.0)
    for i, value in spikes:
        x[i] = value
    resample = resample_linear if which == "linear" else resample_polyphase
    try:
        tk, xk = resample(t, x, Ts)
    except ValueError as exc:
        text = str(exc)
        assert "\n" not in text.strip() and text.startswith("x"), text
        return
    assert np.all(np.isfinite(xk))
    assert robust_peak_to_peak(xk) >= 20.0               # the sine's 40 px, not lost in the spikes' rounding
