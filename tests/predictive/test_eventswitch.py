"""The event switching law (:mod:`repswitch.predictive.eventswitch`): a push and its release both close
the switch and leave no echo, on real breathing it is closed less than a fifth of the time, a run cut
at ``max_closed`` stays open until the statistic falls; its batch (:meth:`EventSwitch.batch_runner`)
is each run alone, row by row, bit for bit (``np.array_equal``): through a push and its release (the
law closes and re-arms) and a long change cut at ``max_closed``."""
import numpy as np
import pytest

from repswitch.io.paths import data_dir
from repswitch.io.recordings import load_breathing
from repswitch.predictive.eventswitch import EventSwitch
from repswitch.studies.breathing import push_echo, push_profile, run, synthetic_breathing

Ts = 0.04


def test_event_switch_batch_is_each_run_alone(breathing_increments):
    v, learn = breathing_increments(n=2000, runs=3, seed=3)
    res = v * 3.0
    res[1, 900:930] += 80.0                           # a push and its release: the law closes and re-arms
    res[2, 1200:1400] += np.linspace(0, 60, 200)      # a long change: cut at max_closed
    noise = [0.5, 0.5, 1e-3]
    law = EventSwitch()
    alone = []
    for i in range(3):
        r = EventSwitch(noise_std=noise[i]).runner()
        alone.append(np.array([r.step(float(x)) for x in res[i]], dtype=float))
    batch = law.batch_runner(3, noise)
    out = [batch.step(res[:, k]) for k in range(res.shape[1])]
    for j in range(3):                                # S_w, sigma, closed
        assert np.array_equal(np.array([o[j] for o in out], dtype=float).T, np.array([a[:, j] for a in alone]))
    assert any(np.array([o[2] for o in out])[:, 1].tolist())


def test_push_and_release_both_close_the_switch_and_leave_no_echo():
    d = synthetic_breathing(0.05, 110.0)
    t = np.arange(d.size) * Ts
    ref = run("predictive-rls+memory", d, 125)
    res = run("predictive-rls+memory", d + push_profile(t, 80.0, 1.0), 125)
    closings = np.flatnonzero(np.diff(res["switch"]) > 0) * Ts
    assert np.any(np.abs(closings - 80.0) < 0.3) and np.any(np.abs(closings - 81.3) < 0.3)   # push and release
    echo = push_echo(res, ref, 80.0, 5.0)
    assert echo["push_peak_px"] > 20 and echo["echo_1_px"] <= 5 and echo["echo_2_px"] <= 5
    periodic = synthetic_breathing(0.0, 110.0)                          # even on
    paper = push_echo(run("prc+c+switch", periodic + push_profile(t, 80.0, 1.0), 125),   # periodic motion the
                      run("prc+c+switch", periodic, 125), 80.0, 5.0)                   # paper's law repeats it
    assert max(paper["echo_1_px"], paper["echo_2_px"]) > 10


def test_on_real_breathing_the_switch_is_closed_less_than_a_fifth_of_the_time():
    _, d = load_breathing(data_dir() / "extmarker_201205101522-LAC-1-N-138-6.csv")
    res = run("predictive-rls", d, 168)
    assert np.mean(res["switch"][res["t"] >= 60]) < 0.2
    paper = run("prc+c+switch", d, 168)
    assert np.mean(paper["switch"][paper["t"] >= 60]) > 0.5              # the paper's law closes for most of the run


def test_event_switch_cut_at_max_closed_stays_open_until_the_statistic_falls():
    law = EventSwitch(hold=5, max_closed=20, scale_window=100, update=25)
    runner = law.runner()
    rng = np.random.default_rng(0)
    closed = [runner.step(x)[2] for x in rng.normal(0, 0.3, 200)]          # learn the scale
    assert not any(closed[100:])
    closed = [runner.step(3.0)[2] for _ in range(200)]                     # a lasting change
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, closed, 0])))[::2]
    assert any(closed[:2]) and max(runs) <= 20 and sum(closed) <= 60        # cut at max_closed, mostly open
    closed = [runner.step(x)[2] for x in rng.normal(0, 0.3, 50)]
    closed += [runner.step(x)[2] for x in (8.0, 8.0)]                      # a new event after it fell
    assert closed[-1]
    with pytest.raises(ValueError, match="finite"):
        runner.step(float("nan"))
