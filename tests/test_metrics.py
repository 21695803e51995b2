"""Metrics on hand-made signals with known answers."""
import numpy as np
import pytest

from repswitch import metrics

Ts = 0.04


def grid(duration):
    return np.arange(int(round(duration / Ts)) + 1) * Ts


def test_peak_and_rms_of_a_sine_over_whole_periods():
    t = grid(20.0)
    x = 3.0 * np.sin(2 * np.pi * t / 4.0)  # 100 samples per period: the peaks are samples
    assert metrics.rms(t, x, 0.0, 20.0) == pytest.approx(3.0 / np.sqrt(2), rel=1e-9)
    assert metrics.peak(t, x, 0.0, 20.0) == pytest.approx(3.0, rel=1e-6)
    assert metrics.residual_rms(t, x, 4.0, 16.0) == pytest.approx(3.0 / np.sqrt(2), rel=1e-9)


def test_push_overshoot_is_the_peak_in_the_period_of_the_push():
    t = grid(40.0)
    bump = np.interp(t, [10.0, 10.4, 11.0], [0.0, -80.0, 0.0])  # a push rejected at once
    echo = np.interp(t, [15.0, 15.4, 16.0], [0.0, -30.0, 0.0])  # its repetition one period later
    e = bump + echo
    assert metrics.push_overshoot(t, e, 10.0, 5.0) == pytest.approx(80.0)
    np.testing.assert_allclose(metrics.period_peaks(t, e, 10.0, 5.0), [80.0, 30.0, 0.0, 0.0, 0.0, 0.0], atol=1e-9)


def test_fig13_summary_of_a_hand_made_push_and_echo():
    from repswitch.testbed.analysis import summarize

    t = grid(60.0)
    e = np.interp(t, [30.0, 30.4, 31.0], [0.0, 80.0, 0.0]) + np.interp(t, [35.0, 35.4, 36.0], [0.0, -60.0, 0.0])
    e += 0.5 * np.sin(2 * np.pi * t / 0.4)  # steady residual, RMS 0.5 / sqrt(2)
    sw = metrics.window(t, 33.0, 38.0).astype(float)
    s = summarize(t, e, sw, {"t_on": 5.0, "steps": [10.0, 20.0], "pushes": [30.0], "period": 5.0}, tol=1.0)
    assert s["overshoot_px"] == pytest.approx(80.0, abs=0.5)
    assert s["next_period_peak_px"] == pytest.approx(60.0, abs=0.5)
    assert s["max_next_periods_px"] == pytest.approx(60.0, abs=0.5)
    # RMS of a triangle of height h over 1 s in a 5 s period: h / sqrt(3 * 5), with the sine's on top
    np.testing.assert_allclose(s["rms_after_push_px"][:2], np.array([80.0, 60.0]) / np.sqrt(15), rtol=0.005)
    assert s["one_period_later_px"] == pytest.approx(0.5 * np.sin(0.4 * np.pi), abs=1e-9)  # 10 samples a cycle
    assert s["residual_rms_px"] == pytest.approx(0.5 / np.sqrt(2), rel=1e-6)
    assert s["convergence_time_s"] == 0.0 and s["switch_closings_s"] == pytest.approx([33.0])


def test_push_excess_is_what_the_scheme_adds_to_c_alone_in_each_period_after_the_push():
    t = grid(40.0)
    baseline = np.where(t >= 10.0, 7.0, 0.0)                            # C alone leaves 7 px of a held push
    echo = np.interp(t, [15.0, 15.4, 16.0], [0.0, 9.0, 0.0])            # the PRC brings 9 px back at +T
    effect = 7.0 * metrics.window(t, 10.0, 15.0) + echo - 3.0 * metrics.window(t, 20.0, 25.0)
    # +T: max(7, 9) - 7 = 2; +2T: |-3| - 7 = -4 (less than C alone leaves); +3T: 0 - 7
    assert metrics.push_excess(t, effect, baseline, 10.0, 5.0) == pytest.approx([2.0, -4.0])
    assert metrics.push_excess(t, effect, baseline, 10.0, 5.0, periods=(0, 3)) == pytest.approx([0.0, -7.0])
    with pytest.raises(ValueError, match="period must be > 0"):
        metrics.push_excess(t, effect, baseline, 10.0, -5.0)
    with pytest.raises(ValueError, match="no sample in the window"):
        metrics.push_excess(t, effect, baseline, 36.0, 5.0)


def test_period_peaks_and_rms_count_only_full_periods():
    t = grid(23.0)
    level = np.floor(t / 5.0 + 1e-9) + 1.0  # 1 in the first period, 2 in the second, ...
    np.testing.assert_allclose(metrics.period_peaks(t, level, 0.0, 5.0), [1, 2, 3, 4])
    np.testing.assert_allclose(metrics.period_rms(t, -level, 0.0, 5.0), [1, 2, 3, 4])


def test_convergence_time_of_an_exponential():
    t = grid(30.0)
    t_on, tau, tol = 5.0, 2.0, 0.5
    e = np.where(t >= t_on, 10.0 * np.exp(-(t - t_on) / tau), 10.0)
    expected = tau * np.log(10.0 / tol)  # |e| = tol
    assert metrics.convergence_time(t, e, t_on, tol) == pytest.approx(expected, abs=Ts)
    assert metrics.convergence_time(t, 0.1 * np.ones_like(t), t_on, tol) == 0.0
    assert metrics.convergence_time(t, np.ones_like(t), t_on, tol) == np.inf


def test_rise_time_of_a_ramp_and_a_first_order_response():
    t = grid(10.0)
    ramp = np.clip((t - 2.0) / 1.0, 0.0, 1.0) * 50.0 + 10.0  # 10 -> 60 px in 1 s
    assert metrics.rise_time(t, ramp, 2.0, 10.0, 60.0) == pytest.approx(0.8, abs=1e-9)
    tau = 0.25
    first = np.where(t >= 2.0, 1.0 - np.exp(-(t - 2.0) / tau), 0.0)
    assert metrics.rise_time(t, first, 2.0, 0.0, 1.0) == pytest.approx(tau * np.log(9.0), abs=5e-3)
    assert metrics.rise_time(t, 0.5 * first, 2.0, 0.0, 1.0) == np.inf


def test_switch_closings_and_rate():
    t = grid(60.0)
    sw = np.zeros_like(t)
    for t0 in (5.0, 20.0, 41.0):
        sw[metrics.window(t, t0, t0 + 5.0)] = 1
    np.testing.assert_allclose(metrics.switch_closings(t, sw), [5.0, 20.0, 41.0])
    assert metrics.closings_per_minute(t, sw, 0.0, 30.0) == pytest.approx(4.0)  # 2 in half a minute
    assert metrics.closed_fraction(t, sw, 0.0, 60.0) == pytest.approx(15.0 / 60.0, abs=1e-3)


def test_bad_input_names_the_problem():
    t = grid(10.0)
    with pytest.raises(ValueError, match="no sample in the window"):
        metrics.peak(t, t, 20.0, 30.0)
    with pytest.raises(ValueError, match="same length"):
        metrics.rms(t, t[:-1], 0.0, 5.0)
    with pytest.raises(ValueError, match="period must be > 0"):
        metrics.push_overshoot(t, t, 1.0, 0.0)
    with pytest.raises(ValueError, match="y1 must differ"):
        metrics.rise_time(t, t, 1.0, 2.0, 2.0)


@pytest.mark.parametrize("a", [0.06, -0.2])
def test_envelope_growth_of_an_exponential_is_its_rate(a):
    t = np.arange(0.0, 60.0, 0.04)
    e = np.exp(a * t) * (1.5 + np.cos(2 * np.pi * t / 0.6))      # an oscillation inside the envelope
    assert metrics.envelope_growth(t, np.exp(a * t), 30.0, 5.0) == pytest.approx(a, rel=1e-9)
    assert metrics.envelope_growth(t, e, 30.0, 6.0) == pytest.approx(a, rel=1e-3)


def test_envelope_growth_needs_two_windows_of_nonzero_error():
    t = np.arange(0.0, 10.0, 0.1)
    with pytest.raises(ValueError, match="at least two windows"):
        metrics.envelope_growth(t, np.ones_like(t), 4.0, 5.0)
    with pytest.raises(ValueError, match="nonzero"):
        metrics.envelope_growth(t, np.zeros_like(t), 0.0, 5.0)
