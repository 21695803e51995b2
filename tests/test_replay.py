"""The period and the loop-rate motion of a replay (:mod:`repswitch.replay`).

The period estimate is checked against exactly periodic records of known period (its error
must not depend on the record's length), against noise that has no period (refused, or
flagged as weak) and against periodic motion under noise and drift;
:func:`repswitch.signals.resample_linear` upsamples a smooth record; a replay with the estimated
period cancels a clean motion; :func:`repswitch.replay.replay_predictive` runs the same loop from its
loose arguments or from the :class:`~repswitch.predictive.design.PredictiveDesign` they build.
"""
from __future__ import annotations

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.plants import endoscope_axis
from repswitch.predictive.controller import simulate_predictive
from repswitch.predictive.design import PredictiveDesign
from repswitch.predictive.eventswitch import EventSwitch
from repswitch.predictive.predictors import make_predictor
from repswitch.replay import (MIN_CORRELATION, WEAK_CORRELATION, estimate_period, lag_correlation, replay,
                              replay_predictive, rms_before_after)
from repswitch.scenarios import breathing
from repswitch.signals import resample_linear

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


def test_resample_upsamples_a_smooth_record():
    t = np.arange(0.0, 30.0, TS)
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


def test_replay_predictive_runs_the_design_it_is_given():
    # PredictiveDesign.for_recording is the design built from its parts; replaying either runs the same loop,
    # bit for bit, as the design's own controller in simulate_predictive
    Ts, period = 0.04, 4.0
    t = np.arange(0.0, 30.0, Ts)
    d = 20.0 * np.sin(2 * np.pi * t / period) + 3.0 * np.sin(4 * np.pi * t / period + 0.4)
    made = replay_predictive(d, Ts, PredictiveDesign.for_recording(period, Ts, "rls+memory", C=3.0, noise_std=0.7))
    model = endoscope_axis(Ts)
    design = PredictiveDesign(model, make_predictor("rls+memory", model.d, N=100, loop=(model, 3.0)), 3.0, 4.0,
                              EventSwitch(noise_std=0.7))
    given = replay_predictive(d, Ts, design)
    direct = simulate_predictive(design.controller(), np.zeros_like(d), d, k_on=int(round(5.0 / Ts)), Ts=Ts)
    for name in ("y", "u", "switch"):
        assert np.array_equal(getattr(made, name), getattr(given, name)), name
        assert np.array_equal(getattr(given, name), getattr(direct, name)), name
    assert made.settings["N"] == design.predictor.period_samples == 100
    assert np.std(made.y[-int(2 * period / Ts):]) < 0.2 * np.std(d)   # and it compensates the motion
    with pytest.raises(ValueError, match="mismatched sampling periods"):
        replay_predictive(d, 0.02, design)


@pytest.mark.parametrize("seed", range(1, 6))
def test_the_period_of_belt_like_breathing_with_spread_and_drift(seed):
    """3.25 s breathing, 25 % cycle spread, 15 % amplitude spread, 50 px drift: the whole record and its
    first 30 s give the median cycle length (the lag correlation alone can be dominated by the drift)."""
    from repswitch.io.recordings import cycle_lengths
    from repswitch.studies.breathing import BELT, synthetic_breathing

    d = synthetic_breathing(BELT["spread"], 300.0, TS, seed, BELT["period"], amplitude_spread=BELT["amplitude_spread"],
                            drift=BELT["drift"])
    for window in (d, d[:750]):
        assert estimate_period(window, TS) == pytest.approx(np.median(cycle_lengths(window, TS)), rel=0.15)


def test_the_recordings_give_their_breathing_period_or_say_they_have_none():
    from repswitch.io.paths import data_dir
    from repswitch.io.recordings import cycle_lengths, load_breathing, recordings

    for path in recordings():
        _, d = load_breathing(path)
        try:
            period, corr = estimate_period(d[:750], TS, full_output=True)
        except ValueError as exc:
            assert path.name == "extmarker_201205101519-UCC-1-T-222-6.csv"     # the weakest periodicity
            assert "no usable period: the spectrum peaks at 5.31 s" in str(exc)
            continue
        assert period == pytest.approx(np.median(cycle_lengths(d[:750], TS)), rel=0.2) and corr >= MIN_CORRELATION
    _, d = load_breathing(data_dir() / "extmarker_201205101519-UCC-1-T-222-6.csv")
    with pytest.raises(ValueError, match="no usable period"):     # nor its whole record (lag correlation < 0.25)
        estimate_period(d, TS)


def test_complex_input_to_the_period_estimate_is_refused_not_cut():
    with pytest.raises(ValueError, match="x must be a finite 1-D array of real numbers, got complex values"):
        estimate_period(np.exp(1j * np.arange(1000) * 0.05), TS)
