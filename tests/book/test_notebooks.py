"""The notebooks: pairing and parameters cell (fast), execution with fast parameters (marker
``notebook``) with assertions on the numbers of their results JSON, and the book pages
generated from those files.

Every ``notebooks/NN_*.md`` present is executed (every chapter); the
numerical assertions below are for the paper's chapters and skip when one is absent.
"""
from __future__ import annotations

import json
import re

import numpy as np
import pytest

from pathlib import Path

from repswitch.design import ControllerDesign
from repswitch.book import runner as nbrun
from repswitch.book.pages import SLOTS, report_markdown, write_pages
from repswitch.book.results import STATUSES, claim, load_results
from repswitch.io.traces import load_measurement

NOTEBOOKS = Path(__file__).resolve().parents[2] / "notebooks"

PATHS = nbrun.notebook_paths(NOTEBOOKS)
NAMES = [p.stem for p in PATHS]


# ----------------------------------------------------------------- pairing and parameters
@pytest.mark.parametrize("md", PATHS, ids=NAMES)
def test_notebook_is_consistent_with_its_ipynb_and_has_a_parameters_cell(md, tmp_path):
    assert nbrun.check_notebook(md) == []
    ipynb = nbrun.to_ipynb(md, tmp_path / f"{md.stem}.ipynb")       # the generated twin
    assert nbrun.check_notebook(md, ipynb) == []
    nb = nbrun.read_notebook(md)
    assert "results_json" in nbrun.parameter_names(nb)
    assert nbrun.fast_parameters(nb), "fast parameters belong in the front matter (CONTRIBUTING.md)"


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


HEADER = """---
jupytext:
  text_representation:
    extension: .md
    format_name: myst
kernelspec:
  display_name: Python 3
  language: python
  name: python3
jupyter:
  repswitch:
    fast_parameters: {N: 25}
---

# A notebook
"""


def test_check_detects_a_missing_parameters_cell(tmp_path):
    md = _write(tmp_path / "98_bad.md", HEADER + "\n```{code-cell} ipython3\nN = 125\nresults_json = 'x.json'\n```\n")
    problems = nbrun.check_notebook(md)
    assert problems and "parameters" in problems[0]
    with pytest.raises(ValueError, match="parameters"):
        nbrun.to_ipynb(md)


def test_check_detects_an_ipynb_that_disagrees_with_its_md(tmp_path):
    good = HEADER + "\n```{code-cell} ipython3\n:tags: [parameters]\n\nN = 125\nresults_json = 'x.json'\n```\n"
    md = _write(tmp_path / "98_ok.md", good)
    assert nbrun.check_notebook(md) == []
    ipynb = nbrun.to_ipynb(md)                                      # paired twin next to it
    assert nbrun.check_notebook(md) == []
    _write(md, good.replace("N = 125", "N = 100"))                  # .md edited, twin stale
    problems = nbrun.check_notebook(md, ipynb)
    assert problems and "disagree" in problems[0]
    _write(md, good.replace("{N: 25}", "{N: 25, T: 1}"))            # fast parameter not in the cell
    assert any("not defined in the parameters cell" in p for p in nbrun.check_notebook(md, ipynb))


def test_check_detects_a_parameter_line_papermill_cannot_read(tmp_path):
    md = _write(tmp_path / "98_eq.md", HEADER + "\n```{code-cell} ipython3\n:tags: [parameters]\n\n"
                "N = 125  # T = N Ts\nresults_json = 'x.json'\n```\n")
    problems = nbrun.check_notebook(md)
    assert problems and "papermill cannot read" in problems[0] and "'N'" in problems[0]


def test_assignments_are_read_as_yaml():
    assert nbrun.parse_assignments(["N=100", "deltas=[0.2]", "q_fig2=paper"]) == \
        {"N": 100, "deltas": [0.2], "q_fig2": "paper"}
    with pytest.raises(ValueError, match="KEY=VALUE"):
        nbrun.parse_assignments(["N"])


def test_assignment_that_is_not_yaml_is_one_line_error():
    with pytest.raises(ValueError, match=r"parameter deltas: '\[0.2' is not a YAML value"):
        nbrun.parse_assignments(["deltas=[0.2"])


TINY = HEADER + """
```{code-cell} ipython3
:tags: [parameters]

N = 125                # samples per period
deltas = [0.1, 0.2]    # gain errors
label = "a"            # a name
fail = False           # raise in the next cell
results_json = "98_tiny.json"
```

```{code-cell} ipython3
import json
assert not fail, "asked to fail"
json.dump({"notebook": "98_tiny", "claims": [], "N": N}, open(results_json, "w"))
```
"""


@pytest.mark.parametrize("overrides, message", [
    ({"Nn": 100}, r"98_tiny has no parameter 'Nn'; its parameters are N, deltas, fail, label, results_json"),
    ({"deltas": 0.2}, r"parameter deltas of 98_tiny must be a list .*write -p 'deltas=\[0.2\]'"),
    ({"N": 12.5}, r"parameter N of 98_tiny must be an integer \(default 125\), got 12.5"),
    ({"N": "many"}, r"parameter N of 98_tiny must be a number"),
    ({"fail": 1}, r"parameter fail of 98_tiny must be a bool"),
    ({"label": [1]}, r"parameter label of 98_tiny must be a string"),
])
def test_runner_refuses_an_override_the_notebook_cannot_take(tmp_path, overrides, message):
    _write(tmp_path / "98_tiny.md", TINY)
    out = tmp_path / "out"
    with pytest.raises(ValueError, match=message):
        nbrun.run_all(["98_tiny"], out, tmp_path, parameters=overrides)
    assert not out.exists() or not any(out.iterdir())           # refused before any kernel started
    nb = nbrun.read_notebook(tmp_path / "98_tiny.md")
    nbrun.check_parameters(nb, {"N": 100.0, "deltas": [0.3], "label": "b", "fail": True})  # accepted


@pytest.mark.notebook
def test_failed_run_leaves_no_results_behind(tmp_path):
    md = _write(tmp_path / "98_tiny.md", TINY)
    out = tmp_path / "out"
    ok = nbrun.execute(md, out)
    assert ok["ok"] and json.loads((out / "98_tiny.json").read_text())["N"] == 125
    failed = nbrun.execute(md, out, parameters={"fail": True, "N": 7})
    assert not failed["ok"] and "asked to fail" in failed["error"]
    assert not (out / "98_tiny.json").exists()                  # the report cannot read the old run


def test_unreadable_front_matter_is_one_line_error(tmp_path):
    md = _write(tmp_path / "98_bad.md", TINY.replace("extension: .md", "extension: : .md"))
    with pytest.raises(ValueError, match=r"98_bad.md: cannot read the notebook \(.*line"):
        nbrun.read_notebook(md)


# -------------------------------------------------------------------- execution (fast)
@pytest.fixture(scope="session")
def executed(tmp_path_factory):
    """Every notebook present, executed once with its fast parameters (two at a time)."""
    out = tmp_path_factory.mktemp("executed")
    records = nbrun.run_all(None, out, NOTEBOOKS, fast=True, jobs=2)
    return out, {r["notebook"]: r for r in records}


def _results(executed, name):
    out, records = executed
    if name not in records:
        pytest.skip(f"{name} not present")
    rec = records[name]
    assert rec["ok"], f"{name} failed: {rec['error']}"
    return json.loads((out / f"{name}.json").read_text(encoding="utf-8"))


@pytest.mark.notebook
@pytest.mark.parametrize("name", NAMES)
def test_notebook_runs_and_writes_its_results(executed, name):
    data = _results(executed, name)
    assert data["notebook"] == name
    assert set(data) >= {"parameters", "results", "claims", "unspecified_settings"}
    assert data["claims"] or data.get("extensions"), \
        "each notebook reproduces at least one claim of the paper or reports a result beyond it"
    for c in data["claims"]:
        assert set(c) >= {"id", "quantity", "paper", "ours", "difference", "status", "where"}
        assert c["status"] in STATUSES
    for row in data["claims"] + data.get("extensions", []):     # values rounded to their tolerance, not raw floats
        raw = [m.group(0) for v in row.values() for m in re.finditer(r"\d\.\d{7,}", str(v))]
        assert not raw, f"{name}, row {row['id']!r}: unrounded value(s) {raw}"
    fast = nbrun.fast_parameters(nbrun.read_notebook(NOTEBOOKS / f"{name}.md"))
    for k, v in fast.items():                   # the fast parameters really were used
        if k in data["parameters"]:
            assert data["parameters"][k] == v


def _claims(data):
    return {c["id"]: c for c in data["claims"]}


@pytest.mark.notebook
def test_01_prc_cancels_the_periodic_disturbance_after_one_period(executed):
    r = _results(executed, "01_prc_derivation")["results"]
    assert r["residual_after_one_period_px"] < 1e-9              # Q = 1, exact model
    assert 0.1 < r["residual_after_one_period_paper_q_px"] < 1.0  # the paper's Q: small residual
    assert r["reference_wait_error_px"] == pytest.approx(50.0, abs=0.01)
    assert r["error_after_reference_period_px"] < 1e-9
    assert r["period_ratio_minus_abs_delta_max"] < 1e-6          # transient x |delta| per period
    assert r["law_vs_state_space_px"] < 1e-9
    assert r["learning_delay_samples"] == 125 - 3 - 4
    assert r["eigenvalue_distance_to_1"] > 1e-3                  # 1 - z^-1 cancelled exactly
    assert all(c["status"] == "✓" for c in _results(executed, "01_prc_derivation")["claims"])


@pytest.mark.notebook
def test_02_stability_interval_and_pole_radius(executed):
    r = _results(executed, "02_prc_stability")["results"]
    lo, hi = r["stable_interval_q1"]
    assert lo == pytest.approx(-1.0, abs=2e-3) and hi == pytest.approx(1.0, abs=2e-3)
    lo, hi = r["stable_interval_paper_q"]
    assert lo <= -0.99 and hi >= 0.99
    assert r["pole_radius_max_error"] < 1e-9
    f = r["error_factor_per_period"]
    assert f["-0.95"] < 1 and f["+0.95"] < 1 and f["-1.05"] > 1 and f["+1.05"] > 1


@pytest.mark.notebook
def test_03_reference_change_is_invisible_to_the_prc(executed):
    r = _results(executed, "03_feedforward_decoupling")["results"]
    assert r["prc_error_after_step_px"] - r["prc_error_before_step_px"] < 1e-6
    assert r["off_yd_minus_d_minus_yth_px"] < 1e-9 and r["yth_vs_transfer_function_px"] < 1e-9
    assert r["prc_alone_error_after_step_px"] > 49.0
    assert min(r["prc_error_after_step_with_gain_error_px"].values()) > 1.0


@pytest.mark.notebook
def test_06_fig8_map_reproduced_by_certified_multiplier_tests(executed):
    data = _results(executed, "06_lmi_robustness_map")
    r = data["results"]
    assert r["paper_interval_c4_verdict"] == "certified" and r["paper_interval_c4_margin"] >= 1e-6
    assert r["c4_output_linear"] == pytest.approx([-0.325, 0.3], abs=1e-9)     # Fig. 8, exactly
    assert r["best_C_output_linear"] == 4.0
    lo, hi = r["c4_output_bisection"]                                           # same region, finer path
    assert -0.325 - 1e-9 < lo < -0.3 and 0.3 <= hi < 0.325
    assert r["c4_input_linear"] == pytest.approx([-0.375, 0.35], abs=1e-9)     # the other realisation
    assert r["spectral_limits_c4"][1] == pytest.approx(0.5016, abs=1e-3)
    ref = r["cross_check_n_reference"]                                          # interior point vs multiplier
    assert ref["kyp"][0] == "certified" and ref["kyp"][1] != "certified"
    assert _claims(data)["fig8-best-gain"]["status"] == "✓"
    assert _claims(data)["fig8-interval-c4"]["status"] == "✓"
    lo, hi = r["c4_switched_linear"]                                            # switched (Daafouz) contains (16)
    assert lo <= -0.375 + 1e-9 and hi >= 0.35 - 1e-9


@pytest.mark.notebook
def test_06_dwell_bounds_are_matched_by_an_admissible_destabilising_cycle(executed):
    from repswitch.robustness import loop_polytope
    from repswitch.closedloop import spectral_radius

    data = _results(executed, "06_lmi_robustness_map")
    r, N = data["results"], data["parameters"]["N"]
    d = r["c4_dwell"]
    assert d["unstable_max"] == pytest.approx(0.4744, abs=2e-3) and d["delta_max"] < d["unstable_max"]
    assert d["unstable_min"] == pytest.approx(-0.966, abs=2e-3) and d["unstable_min"] < d["delta_min"]
    # the pieces start where (16) certifies [delta, 0] / [0, delta] (beyond the map's row at C = 4,
    # [-0.375, 0.35] with delta at the input) and extend it
    assert (d["certified_min"], d["certified_max"]) == (d["quadratic"]["delta_min"], d["quadratic"]["delta_max"])
    assert d["delta_max"] >= d["certified_max"] >= 0.35 - 1e-9 and d["delta_min"] <= d["certified_min"] <= -0.375
    assert d["delta_min"] <= -0.6
    # then pieces of (16) (default start "pieces"): -0.9125 at the fast h_min 5e-3, -0.9175 at 2e-3;
    # below what (16) with one P certifies and not beyond the law's destabilising cycle
    first = d["phases_min"][0]
    assert d["start"] == "pieces" and first["graph"] == "quadratic" and first["pieces"] > 0
    assert d["unstable_min"] < d["delta_min"] <= first["bound"] <= -0.91 < d["certified_min"]
    modes = loop_polytope(ControllerDesign.paper(N, 4.0), gain_at="output")
    for side in ("min", "max"):                  # each refuting signal is one the law can produce, and grows
        w = d[f"unstable_{side}_signal"]
        A1, A2 = modes.at(w["delta"])
        if w["kind"] == "cycle":
            assert w["open"] >= 1 and w["closed"] >= N
            M = np.linalg.matrix_power(A2, w["closed"]) @ np.linalg.matrix_power(A1, w["open"])
            assert spectral_radius(M) > 1.0
        else:
            assert spectral_radius(A1 if w["open"] else A2) > 1.0
    tv = r["c4_dwell_time_varying"]
    assert tv["verdict"] == "certified" and tv["quadratic_verdict"] != "certified"
    assert _claims(data)["fig8-conservative"]["status"] == "✓"


@pytest.mark.notebook
def test_08_real_design_certificate_is_checked_twice(executed):
    data = _results(executed, "08_real_design_n125")
    r = data["results"]
    run = r["runs"]["input"]
    assert run["verdict"] == "certified" and run["checked_margin"] >= 1e-6
    assert run["order"] == 2 * r["N"] + 10
    assert min(r["certificate_checks"]["scaled"]) >= 1e-6            # the notebook's own eigvalsh check
    assert min(r["certificate_checks"]["raw"]) > 0                   # and in the plant's coordinates
    extensions = {e["id"]: e for e in data["extensions"]}               # the paper computes N = 15 only
    assert extensions["n125-quadratic"]["status"] == "✓" and not data["claims"]
    # delta at the output: (16) refuted on the paper's interval, decided within the bracket
    out = r["output_refutation"]
    assert out["check"]["refutes"] and out["check"]["h"] > out["check"]["threshold"] > 0
    assert out["bracket_certified"] == "certified" and out["bracket_certified_margin"] >= 1e-6
    assert out["bracket_refuted"]["refutes"] and round(out["bracket"][1] - out["bracket"][0], 9) <= 0.01
    assert "refuted ($\\delta$ at plant output)" in extensions["n125-quadratic"]["ours"]
    assert extensions["n125-output-decided"]["status"] == "✓"
    # the stored weights, checked again here against the loop rebuilt from the parameters
    from repswitch.robustness import loop_polytope
    from repswitch.robustness.quadratic.kyp import MultiplierTest
    from repswitch.robustness.refute.multiplier import MultiplierRefutation
    from repswitch.robustness.refute.certificate import check_multiplier_refutation
    lft = MultiplierTest(loop_polytope(ControllerDesign.paper(r["N"], data["parameters"]["C_paper"]), gain_at="output")).lft
    again = check_multiplier_refutation(lft, MultiplierRefutation.from_dict(out["certificate"]))
    assert again.refutes and again.h == pytest.approx(out["check"]["h"], rel=1e-6)


@pytest.mark.notebook
def test_09_predictive_scheme_beats_c_alone_on_real_breathing_and_is_certified(executed):
    data = _results(executed, "09_real_breathing")
    r = data["results"]
    s, best = r["summary"], r["best"]
    assert best == "predictive-rls+memory"
    assert s[best]["median_R"] < 0.35                                # the 138 s recording: about 0.23
    assert min(s["prc+c"]["median_R"], s["prc+c+switch"]["median_R"]) > 0.8      # the paper's: no gain
    assert s[best]["max_push_echo_px"] <= 5 < s["prc+c+switch"]["max_push_echo_px"]
    assert s[best]["periodic_R"] <= 0.01 and s[best]["switch_closed_fraction"] < 0.2
    assert s["prc+c+switch"]["switch_closed_fraction"] > 0.5
    cert = r["certificates"][0]
    assert cert["delta_min"] <= -0.325 and cert["delta_max"] >= 0.3
    # the interval of data/frozen_certificates_rls_memory.json, certified again on the loop trained anew
    stored = load_measurement("frozen_certificates_rls_memory")["values"]["rows"][cert["recording"]]
    assert cert["certificate"] == "stored interval" and cert["loop_sha256"] == stored["loop_sha256"]
    assert (cert["delta_min"], cert["delta_max"]) == (stored["delta_min"], stored["delta_max"])
    assert not data["claims"] and {e["id"] for e in data["extensions"]} >= {"real-median-R", "frozen-certificate"}


@pytest.mark.notebook
def test_04_feedback_repeats_the_push_one_period_later(executed):
    r = _results(executed, "04_feedback_decoupling")["results"]
    assert 0.9 < r["repetition_ratio"]["0"] < 1.0                # Fig. 5: repeated on the next period
    assert r["repetition_ratio"]["0.3"] > 1.0
    assert r["second_repetition_peak_px"]["0"] < 0.5 < r["second_repetition_peak_px"]["0.3"]
    assert r["eq8_max_deviation"] < 1e-9 and r["simulator_vs_state_space_px"] < 1e-9
    conv = r["convergence_time_s"]
    assert conv["0.3"] > conv["0"] and conv["-0.3"] > conv["0"]
    # exact model: cancelled from one period after activation, once the C loop has settled (Fig. 5)
    assert 125 * 0.04 < conv["0"] < 2 * 125 * 0.04 and r["residual_from_second_period_px"]["0"] < 0.5
    assert _claims(_results(executed, "04_feedback_decoupling"))["fig5-one-period"]["status"] == "≈"
    rise = r["reference_rise_time_s"]                              # (9): the C loop after C_ref's response
    assert rise["yth"] < rise["yd"] < 125 * 0.04


@pytest.mark.notebook
def test_05_switching_removes_the_repetition(executed):
    data = _results(executed, "05_switching_law")
    r = data["results"]
    for d in ("0", "0.3"):
        assert r["repetition_ratio_switching"][d] < 0.01
        assert r["repetition_ratio_switching"][d] < r["repetition_ratio_feedback"][d] / 50
    assert r["reference_repetition_switching_px"]["0.3"] < 0.2 * r["reference_repetition_feedback_px"]["0.3"]
    assert r["reinjection_two_periods_later_level_rule_px"]["0"] > 20.0   # literal rule re-injects
    assert r["sigma"] == pytest.approx(63.0, abs=0.1)
    assert r["false_closures_under_noise"] == 0
    assert r["detector_std_simulated"] == pytest.approx(r["detector_std_predicted"], rel=0.1)
    assert r["convergence_time_switching_s"]["0"] > r["convergence_time_feedback_s"]["0"]
    assert _claims(data)["fig11-no-repetition"]["status"] == "✓"


@pytest.mark.notebook
def test_10_jacobian_dwell_certificate_within_a_degree_and_the_emulator_grows_at_the_frozen_rate(executed):
    from repswitch.jacobian.complexgain import destabilising_rotation
    from repswitch.jacobian.loop import two_axis_loop
    from repswitch.jacobian.uncertainty import rotation
    from repswitch.closedloop import spectral_radius

    data = _results(executed, "10_jacobian_estimate")
    r, p = data["results"], data["parameters"]
    design = ControllerDesign.paper(p["N"], p["C"])
    oracle = destabilising_rotation(design)                    # the complex-gain loop, not the two-axis matrices
    for g in ("input", "output"):
        assert r["destabilising_deg_n15"][g][str(p["C"])] == pytest.approx(oracle.theta_unstable_deg, abs=1e-6)
        d = r["dwell"][g]
        assert d["ok"] and d["theta_deg"] < d["theta_unstable_deg"] <= d["theta_deg"] + 1.0
        assert d["margin"] >= d["floor"] > 0 and d["modulus"] == pytest.approx(1.0, abs=1e-8)
    assert r["similarity_gap"] < 1e-9                          # two axes, one switch: the complex-gain loops' radii
    assert r["destabilising_modulus_error_n15"] < 1e-8
    assert all(row["ok"] for row in r["n125_recheck"]) and r["n125_recheck"]
    assert r["destabilising_deg_n125"]["input"][str(p["C"])] < oracle.theta_unstable_deg   # the real N tolerates less
    assert r["theta_open_deg"] == pytest.approx(float(np.degrees(oracle.theta[0])), abs=1e-9)
    inside, beyond = r["emulator"]
    for run in (inside, beyond):                               # the frozen eigenvalue, built anew here
        A = np.asarray(two_axis_loop(design, rotation(np.radians(run["theta"])), (1, 1), "input").A)
        assert run["radius"] == pytest.approx(spectral_radius(A), abs=1e-12)
    assert inside["radius"] < 1.0 < beyond["radius"] and inside["measured"] <= 0.0
    assert beyond["measured"] == pytest.approx(np.log(beyond["radius"]) / design.model.Ts, rel=0.05)
    assert r["push_settled_px"] < r["push_peak_px"]
    # (16) over the polygon of each arc: certified below the oracle's destabilising rotation of its scale
    for g in ("input", "output"):
        q = r["certified_n15"][g][str(p["C"])]
        assert q["certificate"]["verdict"] == "certified" and 0 < q["theta_max_deg"] < oracle.theta_unstable_deg
        assert [pt["s"] for pt in r["region_n15"][g]] == p["region_scales"]
        for pt in r["region_n15"][g]:
            bound = destabilising_rotation(design, s=pt["s"]).theta_unstable_deg
            assert pt["theta_unstable_deg"] == pytest.approx(bound, abs=1e-6)
            assert pt["certificate"]["verdict"] == "certified" and 0 < pt["theta_max_deg"] < bound
    assert r["certified_n125_recheck"] and all(row["ok"] for row in r["certified_n125_recheck"])
    ext = {e["id"]: e for e in data["extensions"]}
    assert ext["jacobian-dwell-n15"]["status"] == "✓" and ext["jacobian-emulator"]["status"] == "✓"
    assert ext["jacobian-region-n15"]["status"] == "✓" and ext["jacobian-quadratic-n15"]["status"] == "✓"
    assert not data["claims"]


@pytest.mark.notebook
def test_11_stage_the_prc_carries_over_the_papers_law_does_not_the_memory_gate_does(executed):
    data = _results(executed, "11_your_own_plant")
    r, p = data["results"], data["parameters"]
    static = sum(p["b"]) / sum(p["a"])                                   # B(1) / A(1) of the stage
    assert r["prc_residual_px"]["Q = 1"] < 1e-9                          # eq. (2): one period, exact model
    assert r["prc_steady_residual_px"]["designed Q"] < 0.02 * p["amplitude"]
    assert r["small_gain_level"] < 1.0 and r["learning_gain"] <= p["max_learning_gain"]
    assert r["feedforward_decoupling_px"] < 1e-9                         # §II-B: the step is invisible to the PRC
    track = r["tracking_error_fraction"]                                 # (9): Yd = PC / (1 + PC) Yth
    assert track[f"feedback, C = {p['C']:g}"] == pytest.approx(1 / (1 + p["C"] * static), abs=0.01)
    assert abs(track["feedback, C = PI"]) < 0.01 and abs(track["feedforward"]) < 0.01
    stage, endo = r["learning"]["stage"], r["learning"]["endoscope axis model"]
    assert stage["learnt"] == pytest.approx(-p["push"] / static, rel=1e-6)   # P̂^-1 of a held step: -a A(1)/B(1)
    assert abs(endo["learnt"]) < 1e-6                                    # A(1) = 0: nothing left
    assert stage["on"] >= p["N"] - 2 > stage["covered"] and endo["covered"] >= endo["on"] - 1
    goal = 0.02 * p["push"]
    assert r["paper_law_worst_excess_px"] > 10 * goal and r["paper_law_held_push_pi_excess_px"] > goal
    # the memory gate sends what the PRC learns of the push to the model, not the plant: with the exact model
    # the plant's input is the push-free run's plus C's response but at the closed samples before the closing
    # is an event (|S| > 5 sigma), where the plant's share of the PRC repeats itself
    assert r["memory_gate_worst_excess_px"] <= goal
    res = list(r["periodic_residual_rms_px"].values())                  # the periodic residual unchanged
    assert max(res) == pytest.approx(min(res), rel=1e-9)
    radius = r["mode_spectral_radius"]
    # the memory gate: both modes keep the event memory 1 / M with its root z = 1 (M(1) = 1 - Q(1) = 0 on a
    # stable plant), the closed one also the reference's N-th roots of unity
    assert max(radius["paper"]) < 1 and radius["memory gate"] == pytest.approx([1.0, 1.0], abs=1e-9)
    for row in r["map"]:
        assert row["delta_min"] < 0 < row["delta_max"] <= row["spectral_max"] and row["spectral_min"] <= row["delta_min"]
    for mode in r["export_max_difference"].values():                     # python-control against the simulator
        assert mode["u"] <= 1e-9 * mode["u_peak"] and mode["e"] <= 1e-9
    assert _claims(data)["scope-stable-plants"]["status"] == "✗"
    assert {e["id"]: e["status"] for e in data["extensions"]}["stage-memory-gate"] == "✓"


@pytest.mark.notebook
def test_book_pages_are_generated_from_the_results(executed):
    out, _ = executed
    pages = write_pages(out, NOTEBOOKS)
    results = load_results(out)
    report = (out / "report.md").read_text(encoding="utf-8")
    n_claims = sum(len(r["claims"]) for r in results)
    assert report.count("\n| ") >= n_claims + 1
    for r in results:
        for c in r["claims"]:
            assert c["id"] in report
    toc = (out / "_toc.yml").read_text(encoding="utf-8")
    for num in SLOTS:                               # every slot, written or pending
        assert any(p.startswith(num) for p in pages) and f"executed/{num}" in toc
    status = (out / "status.md").read_text(encoding="utf-8")
    assert "wall time" in status and "numpy" in status


def test_report_links_claims_to_their_notebook_page():
    rows = [claim("a", "q", 1.0, 1.0004, 4e-4, "✓", "06_lmi_robustness_map, Fig. 8"),
            claim("b", "q", "x", "y", "—", "≈", "06_lmi_robustness_map#sec-map"),
            claim("c", "q | pipe", "x", "y", "—", "✗", "somewhere else")]
    md = report_markdown([{"notebook": "06_lmi_robustness_map", "claims": rows, "unspecified_settings": []}],
                         {"06_lmi_robustness_map"})
    assert md.count("[06_lmi_robustness_map](06_lmi_robustness_map.ipynb)") == 3  # 2 claims + parameters list
    assert "q \\| pipe" in md and "somewhere else" in md and "1 ✓, 1 ≈, 1 ✗" in md
    with pytest.raises(ValueError, match="status"):
        claim("d", "q", 1, 1, 0, "ok", "x")
