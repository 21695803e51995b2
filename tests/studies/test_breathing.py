"""The breathing study (:mod:`repswitch.studies.breathing`) reuses its runs without changing a number, and
:func:`build_controller` builds the paper's schemes from a :class:`~repswitch.design.ControllerDesign` (its
default threshold) and the predictive schemes with their predictor and law.

:func:`run_batch` against one run at a time, row by row (and the error a diverging run
raises); the study's reuse of its runs (:func:`stored_run`, :func:`delta_sweep`, the oracle's
baseline) against new computations.

Equality is exact (``np.array_equal``): the same operations in the same order, so the same
floating-point numbers.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.plants import endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.predictive.eventswitch import EventSwitch
from repswitch.studies.breathing import (BATCHED, build_controller, delta_sweep, oracle_linear_R, push_profile, run,
                                       run_batch, score, stored_run, study, synthetic_breathing)
from repswitch.switching import SwitchingLaw, default_sigma

MODEL = endoscope_axis()


@pytest.mark.parametrize("scheme", BATCHED)
@pytest.mark.slow
def test_run_batch_is_each_run_alone(scheme):
    d = synthetic_breathing(0.1, 70.0)
    t = np.arange(d.size) * 0.04
    cases = [(-0.3, d, 0.5, 1.0, 0), (0.3, d, 0.5, 1.0, 0), (0.0, d + push_profile(t, 50.0, 1.0), 0.5, 1.0, 0),
             (0.0, d, 0.0, 0.0, 0), (0.1, d, 0.5, 1.0, 7)]
    alone = [run(scheme, dd, 125, delta=dl, noise_std=ns, pixel_size=px, seed=sd) for dl, dd, ns, px, sd in cases]
    together = run_batch(scheme, np.array([c[1] for c in cases]), 125, delta=[c[0] for c in cases],
                         noise_std=[c[2] for c in cases], pixel_size=[c[3] for c in cases], seed=[c[4] for c in cases])
    for a, b in zip(alone, together):
        assert np.array_equal(a["error"], b["error"]) and np.array_equal(a["switch"], b["switch"])
        assert np.array_equal(a["t"], b["t"]) and a["N"] == b["N"]


def test_run_batch_raises_what_the_diverging_run_raises():
    d = synthetic_breathing(0.0, 60.0)
    with pytest.raises(ValueError) as alone:
        run("predictive-rls+memory", d, 125, delta=3.0)
    with pytest.raises(ValueError) as together:
        run_batch("predictive-rls+memory", np.array([d, d]), 125, delta=[0.0, 3.0])
    assert str(together.value) == str(alone.value) and "diverged" in str(alone.value)


# the tests of the module fixture below share one pytest-xdist worker (--dist loadgroup): one study a run
STUDY_GROUP = pytest.mark.xdist_group("small-study")


@pytest.fixture(scope="module")
def small_study():
    """A study of the schemes its tests read (the paper's two, C alone, one batched predictive scheme) at
    the gain errors they read, on two signals of 110 s (long enough for a push at 90 s), in two workers."""
    d = synthetic_breathing(0.1, 110.0)
    sigs = {"s10": {"d": d, "period": 5.0, "kind": "recording"},
            "s0": {"d": synthetic_breathing(0.0, 110.0), "period": 5.0, "kind": "synthetic", "spread": 0.0}}
    schemes = ("c-alone", "prc+c", "prc+c+switch", "predictive-rls+memory")
    return sigs, study(sigs, schemes=schemes, deltas=(-0.3, 0.0), workers=2, keep_runs=True)


@STUDY_GROUP
@pytest.mark.slow
def test_study_rows_and_stored_runs_are_the_runs_themselves(small_study):
    sigs, out = small_study
    for scheme in ("c-alone", "prc+c+switch", "predictive-rls+memory"):
        for delta in (-0.3, 0.0):
            res = run(scheme, sigs["s10"]["d"], 125, delta=delta)
            kept = stored_run(out, scheme, "s10", 125, delta)
            assert np.array_equal(kept["error"], res["error"]) and np.array_equal(kept["switch"], res["switch"])
            row = next(r for r in out["runs"] if (r["scheme"], r["signal"], r["delta"], r["case"]) == (scheme, "s10", delta, "none"))
            assert row["rms_px"] == score(res)["rms_px"]
    pushed = run("predictive-rls+memory", sigs["s0"]["d"] + push_profile(np.arange(2750) * 0.04, 90.0, 1.0), 125)
    assert np.array_equal(stored_run(out, "predictive-rls+memory", "s0", 125, case="push-1s")["error"], pushed["error"])
    assert stored_run(out, "prc+c", "s10", 124) is None       # another period: not the same run


@STUDY_GROUP
@pytest.mark.slow
def test_delta_sweep_is_the_ratio_of_two_runs(small_study):
    sigs, out = small_study
    d, deltas = sigs["s10"]["d"], [-0.3, 0.0, 0.45]
    sweep = delta_sweep(d, 125, ("prc+c", "predictive-rls+memory"), deltas, out=out, name="s10", workers=2)
    for scheme, values in sweep.items():
        want = [score(run(scheme, d, 125, delta=dl))["rms_px"] / score(run("c-alone", d, 125, delta=dl))["rms_px"]
                for dl in deltas]
        assert values == want
    assert delta_sweep(d, 125, ("prc+c",), deltas, workers=1)["prc+c"] == sweep["prc+c"]


@pytest.mark.slow
def test_delta_sweep_batches_and_reports_divergence_as_inf():
    d = synthetic_breathing(0.1, 80.0)
    deltas = [-0.5, 0.35, 0.7, 1.2]

    def ratio(scheme, dl):
        base = score(run("c-alone", d, 125, delta=dl))["rms_px"]
        try:
            return score(run(scheme, d, 125, delta=dl))["rms_px"] / base
        except ValueError:
            return np.inf

    sweep = delta_sweep(d, 125, ("prc+c+switch", "predictive-rls+memory"), deltas, workers=2)
    for scheme, values in sweep.items():
        assert values == [ratio(scheme, dl) for dl in deltas]
    assert np.isinf(sweep["predictive-rls+memory"]).any() and np.isfinite(sweep["predictive-rls+memory"]).any()


@STUDY_GROUP
@pytest.mark.slow
def test_oracle_with_the_study_baseline_is_the_oracle(small_study):
    sigs, out = small_study
    d = sigs["s10"]["d"]
    a = oracle_linear_R(d, 125)
    b = oracle_linear_R(d, 125, baseline=stored_run(out, "c-alone", "s10", 125))
    assert a["R"] == b["R"] and a["scale_needed"] == b["scale_needed"]


def test_the_paper_schemes_of_the_study_run_the_design_and_its_default_threshold():
    switched = build_controller("prc+c+switch", 125, C=2.0, Cref=3.0)
    assert switched.switching == SwitchingLaw(default_sigma(RepetitiveController(MODEL, 125)))   # the former law
    assert switched.switching == ControllerDesign(MODEL, 125).law
    assert (switched.design.N, switched.design.C, switched.design.Cref) == (125, 2.0, 3.0)
    plain = build_controller("prc+c", 125)
    assert plain.scheme == "feedback" and plain.switching is None and plain.design.C == 4.0


@pytest.mark.parametrize("scheme, law", [("c-alone", False), ("predictive-rls", True),
                                         ("predictive-rls-noswitch", False), ("predictive-kalman", True),
                                         ("predictive-rls+memory", True)])
def test_the_predictive_schemes_of_the_study_keep_their_predictor_and_law(scheme, law):
    c = build_controller(scheme, 125, noise_std=0.7)
    assert c.switching == (EventSwitch(noise_std=0.7) if law else None)
    assert c.predictor.horizon == MODEL.d


def test_bad_arguments_of_build_controller_are_named():
    with pytest.raises(ValueError, match="scheme must be one of"):
        build_controller("pid", 125)
    with pytest.raises(ValueError, match="noise_std must be >= 0"):
        build_controller("c-alone", 125, noise_std=-1.0)                # checked even where it is not used


@pytest.mark.slow
def test_a_signal_without_period_or_outside_a_range_is_a_row_with_its_reason_not_an_error():
    d = synthetic_breathing(0.1, 70.0)
    sigs = {"ok": {"d": d, "period": 5.0, "kind": "recording", "marker": "LAC"},
            "none": {"d": d, "period": None, "period_note": "first 30 s: no periodicity", "echo_period": 5.0,
                     "kind": "recording", "marker": "UCC"},
            "slow": {"d": d, "period": 13.4, "kind": "recording", "marker": "UCC"}}
    out = study(sigs, schemes=("c-alone", "predictive-rls", "predictive-kalman", "predictive-rls+memory"),
                deltas=(0.0,), pushes={}, workers=1)
    rows = {(r["scheme"], r["signal"]): r for r in out["runs"]}
    assert rows["predictive-rls+memory", "none"]["R"] is None
    assert rows["predictive-rls+memory", "none"]["reason"] == "no usable period (first 30 s: no periodicity)"
    assert "period must lie in period_range [1.5, 12.0] s, got 13.4" in rows["predictive-kalman", "slow"]["reason"]
    assert rows["predictive-kalman", "none"]["R"] > 0        # the filter needs no period: its default guess
    for s in ("ok", "none", "slow"):
        assert 0 < rows["predictive-rls", s]["R"] < 1 and rows["c-alone", s]["R"] == 1.0
    summary = out["summary"]
    assert summary["predictive-rls+memory"]["not_run"] == 1 and summary["predictive-kalman"]["not_run"] == 1
    assert summary["predictive-rls"]["median_R_LAC"] == rows["predictive-rls", "ok"]["R"]
    assert summary["predictive-rls"]["median_R_UCC"] == np.median([rows["predictive-rls", s]["R"] for s in ("none", "slow")])
    with pytest.raises(ValueError, match="needs the period N of the motion"):
        run("prc+c", d, None)


@pytest.mark.slow
def test_a_record_too_short_for_a_case_is_a_row_with_its_reason_and_no_scheme_is_best_when_none_ran():
    # scored from T_SCORE = 60 s; a push at t_push = 90 s needs three periods (5 s) after it: 105 s
    sigs = {"short": {"d": synthetic_breathing(0.0, 59.0), "period": 5.0, "kind": "recording", "marker": "LAC"},
            "mid": {"d": synthetic_breathing(0.0, 100.0), "period": 5.0, "kind": "recording", "marker": "LAC"}}
    out = study(sigs, schemes=("c-alone", "prc+c", "predictive-rls"), deltas=(0.0,), pushes={"held": None},
                workers=1)
    rows = {(r["scheme"], r["signal"], r["case"]): r for r in out["runs"]}
    assert rows["prc+c", "short", "none"]["R"] is None
    assert "too short for 'none': it must last more than 60.0 s" in rows["prc+c", "short", "none"]["reason"]
    assert 0 < rows["prc+c", "mid", "none"]["R"] < 1                      # long enough to be scored
    assert rows["prc+c", "mid", "held"]["R"] is None
    assert "it must last more than 105.0 s (a push at 90 s" in rows["prc+c", "mid", "held"]["reason"]
    assert out["best"] == "predictive-rls"
    alone = study({"short": sigs["short"]}, schemes=("c-alone", "predictive-rls"), deltas=(0.0,), pushes={},
                  workers=1)
    assert alone["best"] is None and alone["summary"]["predictive-rls"]["not_run"] == 1


@pytest.mark.slow
def test_a_stored_interval_is_certified_again_by_one_test_and_a_wrong_one_is_searched(monkeypatch):
    """``frozen_certificate(stored=row)``: on the same frozen loop (its digest) the stored interval
    is certified again by one multiplier test; an interval wider than the certified one is not
    taken, and the interval is searched (the search, run once above, is seen to be called on the
    same loop and limits, and its result is the row's)."""
    import repswitch.predictive.closedloop as closedloop
    from repswitch.studies.breathing import CERTIFICATE_TOL, frozen_certificate, synthetic_breathing

    d = synthetic_breathing(0.05, 20.0, 0.04, 1, period=0.6)
    searched = frozen_certificate("synthetic", d, 0.6)
    assert searched["certificate"] == "searched" and searched["solves"] > 5
    assert searched["delta_min"] < -0.1 and searched["delta_max"] > 0.1
    again = frozen_certificate("synthetic", d, 0.6, stored=searched)
    assert again["certificate"] == "stored interval" and again["solves"] == 1
    assert (again["delta_min"], again["delta_max"], again["loop_sha256"]) == \
        (searched["delta_min"], searched["delta_max"], searched["loop_sha256"])
    calls = []

    def search(design, *, tol, modes, intervals):      # stands for the search run once above
        calls.append((modes.sha256, tol, intervals))
        return SimpleNamespace(delta_min=-0.123, delta_max=0.234, solves=7)

    monkeypatch.setattr(closedloop, "certified_interval", search)
    wider = frozen_certificate("synthetic", d, 0.6, stored=dict(searched, delta_max=searched["delta_max"] + 0.05))
    assert [c[:2] for c in calls] == [(searched["loop_sha256"], CERTIFICATE_TOL)]
    (lo1, hi1), (lo2, hi2) = calls[0][2]
    stable = ("open_mode_stable", "event_mode_stable")
    assert [wider[k] for k in stable] == [again[k] for k in stable] \
        == [f"[{lo1:.3f}, {hi1:.3f}]", f"[{lo2:.3f}, {hi2:.3f}]"]
    assert [wider[k] for k in ("certificate", "delta_min", "delta_max", "solves")] == ["searched", -0.123, 0.234, 7]


@pytest.mark.parametrize("key, value", [("C", 5.0), ("Ts", 0.02), ("tol", 0.01)])
def test_stored_certificates_of_another_design_are_refused_by_name(key, value):
    from repswitch.studies.breathing import CERTIFICATE_TOL, frozen_certificates

    stored = dict({"C": 4.0, "Ts": 0.04, "tol": CERTIFICATE_TOL, "rows": {}}, **{key: value})
    with pytest.raises(ValueError, match=f"stored: .*{key} = "):
        frozen_certificates({}, [], stored=stored)


def test_a_run_task_adds_its_push_to_the_signal_and_is_keyed_by_its_row():
    from repswitch.studies.breathing import PUSH_AMPLITUDE, RunTask

    Ts, d = 0.04, np.sin(np.arange(500) * 0.04)
    base = dict(scheme="c-alone", signal="s", d=d, period=None, delta=0.0, t_push=10.0, seed=0, noise_std=0.5,
                pixel_size=1.0, Ts=Ts)
    for case in ("none", "exact"):
        assert RunTask(**base, case=case, hold=None).disturbance() is d
    pushed = RunTask(**base, case="push-1s", hold=1.0)
    t = np.arange(d.size) * Ts
    assert np.array_equal(pushed.disturbance(), d + push_profile(t, 10.0, 1.0))
    added = pushed.disturbance() - d
    assert np.all(added[t < 10.0] == 0.0) and added.max() == pytest.approx(PUSH_AMPLITUDE)
    assert abs(added[-1]) < 1e-9                                                      # released after 1 s
    assert pushed.key == ("c-alone", "s", 0.0, "push-1s")
