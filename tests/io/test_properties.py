"""Property-based tests (``hypothesis``) of the trace loaders and the scaling to px: finite in, finite out or a
clear error.

Any CSV text a user might save (numbers of every size, NaN, words, short rows, a byte-order mark,
CRLF line ends, any time order) and any ``scale``: :func:`~repswitch.io.traces.load_motion` returns
finite arrays of one length with the time increasing strictly, or raises a ``ValueError`` of one
line that names the file or the parameter.  A sidecar of random values for its keys is loaded by
:func:`~repswitch.io.traces.load_trace` or refused naming the file.  Any signal (from 1e-300 to 1e300 in
size, with spikes up to the float range) and any ``peak_to_peak``: :func:`~repswitch.io.recordings.to_pixels`
returns px of that robust peak to peak, within ``MAX_DISPLACEMENT_PX``, or a one-line ``ValueError`` naming
``x`` or ``peak_to_peak``.
"""
from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from repswitch.io.paths import data_dir
from repswitch.io.recordings import MAX_DISPLACEMENT_PX, to_pixels
from repswitch.signals import robust_peak_to_peak
from repswitch.io.traces import SIDECAR_KEYS, load_motion, load_trace

FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
CELLS = st.one_of(FLOATS.map(repr), st.integers(-10 ** 400, 10 ** 400).map(str), st.sampled_from(["", "x", "1e999",
                                                                                                   "-0", " 1 "]))
HERE = settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture], deadline=None)


def _one_line_naming(exc, *names):
    text = str(exc)
    assert "\n" not in text.strip() and any(n in text for n in names), text


@HERE
@given(rows=st.lists(st.tuples(CELLS, CELLS), min_size=0, max_size=12),
       scale=st.one_of(FLOATS, st.sampled_from([1.0, 1e300, -1e-300])), bom=st.booleans(), crlf=st.booleans())
def test_load_motion_is_finite_or_a_named_error(tmp_path, rows, scale, bom, crlf):
    end = "\r\n" if crlf else "\n"
    path = tmp_path / "m.csv"
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + (end.join(["t,y"] + [f"{a},{b}" for a, b in rows]) + end).encode())
    try:
        t, x = load_motion(path, scale=scale)
    except ValueError as exc:
        _one_line_naming(exc, "m.csv", "scale")
        return
    assert t.shape == x.shape and t.size >= 2 and np.all(np.isfinite(t)) and np.all(np.isfinite(x))
    assert np.all(np.diff(t) > 0) and math.isfinite(scale) and scale != 0


VALUES = st.one_of(st.none(), st.booleans(), FLOATS, st.integers(-5, 5), st.text(max_size=4),
                   st.lists(st.text(max_size=3), max_size=3), st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


@HERE
@given(key=st.sampled_from(sorted(SIDECAR_KEYS)), value=VALUES)
def test_a_sidecar_with_any_value_for_a_key_loads_or_names_the_file(tmp_path, key, value):
    for suffix in (".csv", ".json"):
        shutil.copy(data_dir() / f"open_loop_device{suffix}", tmp_path / f"t{suffix}")
    meta = json.loads((tmp_path / "t.json").read_text())
    holder, parts = meta, key.split(".")
    for part in parts[:-1]:
        holder = holder.setdefault(part, {}) if isinstance(holder.get(part, {}), dict) else holder
    holder[parts[-1]] = value
    (tmp_path / "t.json").write_text(json.dumps(meta))
    try:
        trace = load_trace(tmp_path / "t.csv")
    except ValueError as exc:
        _one_line_naming(exc, "t.json", "t.csv")
        return
    assert trace.Ts > 0 and all(np.all(np.isfinite(c)) for c in trace.columns.values())


@settings(max_examples=150, deadline=None)
@given(n=st.integers(0, 60), size=st.sampled_from([1e-300, 1e-3, 1.0, 1e6, 1e300]), seed=st.integers(0, 2 ** 16),
       spikes=st.lists(st.tuples(st.integers(0, 59), st.sampled_from([1e3, 1e9, 1e12, 1e300, 1.7e308, -1.7e308])),
                       max_size=3),
       peak_to_peak=st.one_of(st.sampled_from([100.0, 1e-6, 1e9, 0.0, -1.0, 1e300, float("nan")]),
                              st.floats(1e-6, 1e9)))
def test_scaling_to_px_is_finite_and_bounded_or_a_named_error(n, size, seed, spikes, peak_to_peak):
    x = size * np.random.default_rng(seed).standard_normal(n)
    for i, value in spikes:
        if i < n:
            x[i] = value
    try:
        px = to_pixels(x, peak_to_peak)
    except ValueError as exc:
        _one_line_naming(exc, "x ", "x:", "x[", "peak_to_peak")
        return
    assert np.all(np.isfinite(px)) and np.abs(px).max() <= MAX_DISPLACEMENT_PX
    assert robust_peak_to_peak(px) == pytest.approx(peak_to_peak, rel=1e-9)
