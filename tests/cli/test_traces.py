"""``repswitch replay`` on files a user might write: it writes beside its input and nothing else,
says where its period came from (estimated from the whole record, or given) and warns when
the record's periodicity is weak; the predictive scheme on a real recording with ``--period auto``."""
from __future__ import annotations

import hashlib
import json
import shutil

import numpy as np
import pytest

from repswitch.cli import main
from repswitch.io.paths import data_dir
from repswitch.io.recordings import recordings
from repswitch.replay import WEAK_CORRELATION, estimate_period
from repswitch.scenarios import breathing

DATA = data_dir()
TRACE = "open_loop_human"
TS = 0.04


def _snapshot(folder):
    """``{name: (sha256, mtime_ns)}`` of every file under ``folder``."""
    return {str(p.relative_to(folder)): (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture
def work(tmp_path):
    for suffix in (".csv", ".json"):
        shutil.copy(DATA / f"{TRACE}{suffix}", tmp_path / f"{TRACE}{suffix}")
    return tmp_path


def test_a_good_replay_writes_beside_the_input(work, capsys):
    before = _snapshot(work)
    assert main(["replay", "--trace", str(work / f"{TRACE}.csv"), "--out", str(work / "out.csv")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["rms_after_px"] < summary["rms_before_px"]
    after = _snapshot(work)
    assert set(after) == set(before) | {"out.csv"}
    assert {k: after[k] for k in before} == before


@pytest.fixture
def csvs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    t = np.arange(0.0, 30.0, TS)
    files = {"clean.csv": (t, breathing(t, 5.0)), "ms.csv": (1e3 * t, breathing(t, 5.0))}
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


@pytest.mark.slow
def test_replay_runs_the_predictive_scheme_on_a_recording_with_period_auto(tmp_path, capsys):
    import json

    from repswitch.cli import main

    rec = str(data_dir() / "extmarker_201205101522-LAC-1-N-138-6.csv")
    out = {}
    for scheme in ("c-alone", "prc+c", "predictive"):
        assert main(["replay", "--trace", rec, "--scheme", scheme, "--period", "auto", "--t-on", "5",
                     "--out", str(tmp_path / f"{scheme}.csv")]) == 0
        out[scheme] = json.loads(capsys.readouterr().out)
    assert out["predictive"]["N"] == out["prc+c"]["N"] and 150 <= out["predictive"]["N"] <= 190   # ~6.7 s breaths
    # C alone has no period memory: its record still gives the period it was given, in samples
    assert out["c-alone"]["N"] == out["c-alone"]["design"]["predictive"]["N"] == out["prc+c"]["N"]
    assert out["predictive"]["rms_after_px"] < 0.4 * out["c-alone"]["rms_after_px"]
    assert out["prc+c"]["rms_after_px"] > 0.8 * out["c-alone"]["rms_after_px"]          # the paper's PRC + C: no gain
    with pytest.raises(SystemExit):
        main(["replay", "--trace", rec, "--period", "abc", "--out", str(tmp_path / "x.csv")])
    assert "--period must be a number of seconds > 0 or 'auto'" in capsys.readouterr().err


@pytest.mark.slow
def test_a_predictor_that_needs_no_period_runs_on_a_recording_without_one(tmp_path, capsys):
    rec = str(data_dir() / "extmarker_201205101519-UCC-1-T-222-6.csv")    # no usable period in its first 30 s
    out = tmp_path / "rls.csv"
    assert main(["replay", "--trace", rec, "--scheme", "predictive", "--predictor", "rls", "--period", "auto",
                 "--out", str(out)]) == 0
    line = json.loads(capsys.readouterr().out)
    assert line["period_s"] is None and line["period_source"].startswith("not needed, none found")
    assert line["rms_after_px"] < 0.5 * line["rms_before_px"] and out.is_file()
    with pytest.raises(SystemExit):                                         # the period memory needs one
        main(["replay", "--trace", rec, "--scheme", "predictive", "--period", "auto", "--out", str(tmp_path / "m.csv")])
    assert "no usable period" in capsys.readouterr().err and not (tmp_path / "m.csv").exists()


@pytest.mark.parametrize("scheme", [["--scheme", "predictive"], ["--scheme", "predictive", "--predictor", "kalman"],
                                    ["--scheme", "c-alone"]])
def test_the_predictive_csv_holds_no_nan_and_reads_back_as_the_run(work, scheme):
    """The threshold ``sigma`` is undefined while no law runs: an empty field, read back as NaN; every other
    field is the run's number (the output policy of repswitch.io.output)."""
    from repswitch.io.traces import load_trace
    from repswitch.predictive.design import PredictiveDesign
    from repswitch.replay import replay_predictive
    from repswitch.signals import resample_linear

    out = work / "p.csv"
    assert main(["replay", "--trace", str(work / f"{TRACE}.csv"), *scheme, "--out", str(out)]) == 0
    text = out.read_text()
    assert "nan" not in text.lower() and "inf" not in text.lower()
    table = np.genfromtxt(out, delimiter=",", names=True)
    trace = load_trace(work / f"{TRACE}.csv")
    d = resample_linear(trace.t, trace["y_y"], TS)[1]
    alone = scheme[1] == "c-alone"
    par = trace.metadata["emulator"]["parameters"]       # the sidecar's noise: detection and quantisation
    design = PredictiveDesign.for_recording(
        trace.metadata["period_s"], TS, "none" if alone else (scheme[3] if len(scheme) > 2 else "rls+memory"),
        noise_std=float(np.hypot(par["detection_noise_std_px"], par["pixel_size_px"] / np.sqrt(12.0))),
        switching="none" if alone else "event")
    ref = replay_predictive(d, TS, design, delta=0.0)
    undefined = np.isnan(ref.sigma)
    assert undefined.any() and np.array_equal(np.isnan(table["sigma"]), undefined)
    assert np.array_equal(table["sigma"][~undefined], ref.sigma[~undefined])
    assert (alone and undefined.all()) or not undefined[-1]
    assert np.array_equal(table["y"], ref.y) and np.isfinite(table["y"]).all()
