"""Property-based test (``hypothesis``) of ``repswitch replay``'s numbers: finite in, finite out or a clear error.

Any ``--scale``, ``--Ts``, ``--period``, ``--delta`` and ``--noise-std`` (from 1e-300 to 1e300, negative, zero,
non-finite) on the emulator's open-loop trace: the command exits 0 with a summary whose every number is
finite (the RMS values and the reduction factor included; ``N >= 1``) and a CSV of finite rows, or
exits 2 with one line naming an option, and writes nothing.
"""
from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from repswitch.cli import main
from repswitch.io.paths import data_dir

NUMBERS = st.sampled_from([0.0, -1.0, 1e-300, 1e-30, 1e-6, 0.01, 0.04, 0.3, 1.0, 5.0, 40.0, 1e6, 1e30, 1e300,
                           float("nan"), float("inf"), -float("inf")])
OPTIONS = ("--scale", "--Ts", "--period", "--delta", "--noise-std", "--t-on")


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(option=st.sampled_from(OPTIONS), value=NUMBERS, scheme=st.sampled_from(["switching", "predictive"]))
def test_replay_numbers_are_finite_or_a_named_error(tmp_path, capsys, option, value, scheme):
    for suffix in (".csv", ".json"):
        shutil.copy(data_dir() / f"open_loop_human{suffix}", tmp_path / f"h{suffix}")
    out = tmp_path / f"o-{option}-{value}-{scheme}.csv"
    try:
        code = main(["replay", "--trace", str(tmp_path / "h.csv"), "--scheme", scheme, option, repr(value),
                     "--out", str(out)])
    except SystemExit as exc:
        code = exc.code
    captured = capsys.readouterr()
    if code == 2:
        line = captured.err.strip().splitlines()[-1]
        assert line.startswith("repswitch replay: error: ") and any(o in line for o in OPTIONS + ("--trace",)), line
        assert not out.exists()
        return
    assert code == 0, captured.err
    summary = json.loads(captured.out)
    for key in ("period_s", "rms_before_px", "rms_after_px", "reduction_factor"):
        assert summary[key] is not None and math.isfinite(summary[key]), (key, summary)
    assert summary["N"] >= 1
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert all(np.all(np.isfinite(data[c])) for c in data.dtype.names if c != "sigma")
