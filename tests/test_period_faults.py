"""Issue 10, item 4: the period and the loop-rate motion of a replay are right or refused.

The period estimate is checked against exactly periodic records of known period (its error
must not depend on the record's length), against noise that has no period (refused, or
flagged as weak), and through ``repswitch replay`` on CSV files a user might write: a clean
5 s motion, its time in ms read as s, a 20 s hole, ``--period 0``, ``--noise-std 0``.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.cli import main
from repswitch.replay import (MIN_CORRELATION, WEAK_CORRELATION, estimate_period, lag_correlation, replay,
                              rms_before_after)
from repswitch.scenarios import breathing
from repswitch.signals import MAX_FACTOR, resample_linear

TS = 0.04


@pytest.mark.parametrize("period", [1.7, 3.3, 4.3, 5.0, 7.7, 12.0])
@pytest.mark.parametrize("length", [30.0, 45.0, 120.0])
def test_period_of_an_exactly_periodic_record_is_found_whatever_its_length(period, length):
    if length < 2 * period:
        pytest.skip("shorter than two periods")
    t = np.arange(0.0, length, TS)
    est, corr = estimate_period(breathing(t, period, phase=0.7), TS, full_output=True)
    assert est == pytest.approx(period, abs=2e-3)   # the biased estimate was 5 s -> 4.9586 s at 30 s
    assert corr > 0.99


def test_lag_correlation_is_one_at_the_period_and_matches_numpy():
    rng = np.random.default_rng(4)
    x = rng.standard_normal(400)
    lags = [0, 3, 50, 199]
    ref = [np.corrcoef(x[: x.size - l], x[l:])[0, 1] for l in lags]
    np.testing.assert_allclose(lag_correlation(x, lags), ref, rtol=1e-12)
    periodic = np.tile(rng.standard_normal(125), 4)
    assert lag_correlation(periodic, [125])[0] == pytest.approx(1.0, abs=1e-12)


def test_white_noise_has_no_period():
    for seed in range(20):
        x = np.random.default_rng(seed).standard_normal(750)
        with pytest.raises(ValueError, match=r"no periodicity found between 1 s and 15 s .*give the period"):
            estimate_period(x, TS)


def test_low_pass_noise_is_refused_or_flagged_weak():
    """30 s of noise with a 2 s correlation time can look periodic; it is then below the weak level."""
    flagged = 0
    for seed in range(60):
        x = np.convolve(np.random.default_rng(seed).standard_normal(800), np.ones(50) / 50, "valid")
        try:
            _, corr = estimate_period(x, TS, full_output=True)
        except ValueError:
            continue
        assert MIN_CORRELATION <= corr < WEAK_CORRELATION, f"seed {seed}: correlation {corr:.3f}"
        flagged += 1
    assert flagged > 0          # the weak band is exercised, not only the refusal


def test_periodic_motion_with_noise_and_drift_keeps_its_period():
    t = np.arange(0.0, 60.0, TS)
    for seed in range(10):
        rng = np.random.default_rng(seed)
        x = breathing(t, 4.0) + 20.0 * rng.standard_normal(t.size) + np.cumsum(rng.standard_normal(t.size))
        assert estimate_period(x, TS) == pytest.approx(4.0, rel=0.03)


def test_too_short_and_non_finite_records_are_refused():
    with pytest.raises(ValueError, match=r"too short .* at least two periods"):
        estimate_period(np.ones(40), TS)
    with pytest.raises(ValueError, match="finite 1-D array"):
        estimate_period(np.r_[np.ones(100), np.nan], TS)


def test_resample_refuses_holes_and_a_time_in_the_wrong_unit():
    t = np.arange(0.0, 30.0, TS)
    with pytest.raises(ValueError, match=r"gap of 20.04 s after t = 11.96 s"):
        tg = np.r_[t[:300], t[300:] + 20.0]
        resample_linear(tg, np.sin(tg), TS)
    with pytest.raises(ValueError, match=rf"1000 loop periods \(Ts = 0.04 s; at most {MAX_FACTOR:g}\).*ms"):
        resample_linear(t * 1e3, np.sin(t), TS)
    tk, xk = resample_linear(t[::5], np.sin(t[::5]), TS)      # 5x upsampling of a smooth signal is fine
    assert tk.size == 746 and np.max(np.abs(xk - np.sin(tk))) < 0.02


def test_replay_with_the_estimated_period_cancels_a_clean_motion():
    t = np.arange(0.0, 30.0, TS)
    d = breathing(t, 5.0)
    period = estimate_period(d, TS)
    assert round(period / TS) == 125
    res = replay(d, TS, "switching", ControllerDesign.for_recording(period, TS))
    before, after = rms_before_after(res, res.settings["t_on"] + 2 * period)
    assert before / after > 500     # 909 with N = 125; 45 with the old estimate's N = 124


@pytest.fixture
def csvs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    t = np.arange(0.0, 30.0, TS)
    files = {"clean.csv": (t, breathing(t, 5.0)), "ms.csv": (1e3 * t, breathing(t, 5.0)),
             "noise.csv": (t, np.random.default_rng(0).standard_normal(t.size))}
    tg = np.r_[t[:300], t[300:] + 20.0]
    files["gap.csv"] = (tg, breathing(tg, 5.0))
    for name, (tt, x) in files.items():
        np.savetxt(tmp_path / name, np.c_[tt, x], delimiter=",", header="t,y", comments="")
    return tmp_path


def _replay(capsys, *argv):
    try:
        code = main(["replay", *argv, "--out", "out.csv"])
    except SystemExit as exc:       # argparse's exit for an error
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("argv, words", [
    (["--trace", "ms.csv"], "1000 loop periods"),
    (["--trace", "gap.csv"], "the recording has a hole"),
    (["--trace", "noise.csv"], "no periodicity found"),
    (["--trace", "clean.csv", "--period", "0"], "--period must be a number of seconds > 0"),
    (["--trace", "clean.csv", "--noise-std", "0"], "--noise-std must be > 0 px for the switching scheme"),
    (["--trace", "clean.csv", "--noise-std", "-1", "--scheme", "predictive"], "--noise-std must be a finite number"),
])
def test_replay_refuses_with_one_line_and_writes_nothing(csvs, capsys, argv, words):
    code, out, err = _replay(capsys, *argv)
    assert code == 2 and out == "" and words in err and len(err.strip().splitlines()) == 1
    assert not (csvs / "out.csv").exists()


def test_replay_says_where_its_period_came_from(csvs, capsys):
    code, out, _ = _replay(capsys, "--trace", "clean.csv")
    rec = json.loads(out)
    assert code == 0 and rec["N"] == 125 and rec["period_source"] == "estimated from the whole record"
    assert rec["period_lag_correlation"] > 0.99 and rec["reduction_factor"] > 500
    code, out, _ = _replay(capsys, "--trace", "ms.csv", "--time-unit", "ms", "--period", "5")
    rec = json.loads(out)
    assert code == 0 and rec["period_source"] == "given" and rec["period_lag_correlation"] is None
    code, out, _ = _replay(capsys, "--trace", "clean.csv", "--noise-std", "0", "--scheme", "predictive")
    assert code == 0 and json.loads(out)["period_source"] == "estimated from the whole record"


def test_replay_warns_when_the_period_is_weak(csvs, capsys):
    t = np.arange(0.0, 30.0, TS)
    for seed in range(60):
        x = np.convolve(np.random.default_rng(seed).standard_normal(800), np.ones(50) / 50, "valid")[: t.size]
        try:
            estimate_period(x, TS)
            break
        except ValueError:
            continue
    np.savetxt(csvs / "weak.csv", np.c_[t, 100 * x], delimiter=",", header="t,y", comments="")
    code, out, err = _replay(capsys, "--trace", "weak.csv", "--scheme", "predictive")
    assert code == 0 and "warning: weak periodicity" in err and "give --period" in err
    assert json.loads(out)["period_lag_correlation"] < WEAK_CORRELATION
