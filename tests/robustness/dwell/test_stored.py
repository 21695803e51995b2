"""Stored dwell certificates (robustness.dwell.stored): re-checked; refused when tampered or for another design."""
import copy
import hashlib
import itertools
import json
import shutil

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.filters import ZeroPhaseFIR
from repswitch.io.output import dumps
from repswitch.io.paths import data_dir
from repswitch.io.traces import write_manifest
from repswitch.plants import endoscope_axis
from repswitch.robustness.certificate import prepared_modes
from repswitch.robustness.dwell.lyapunov import TimeVaryingDwellTest
from repswitch.robustness.dwell.stored import (
    certificate_design, load_certificates, recheck_certificates, save_certificates, search_certificates,
    stored_destabilising, stored_switched)
from repswitch.robustness.maps.dwell import DwellSettings, dwell_gain_row, quadratic_sides, quadratic_tests
from repswitch.switching import SwitchingLaw

NAME = "dwell_certificates_n15_c4"
DESIGN = ControllerDesign.paper(15, 4.0)


# the tests of the module fixtures below share one pytest-xdist worker (--dist loadgroup): one load and recheck a run
STORED = pytest.mark.xdist_group("stored-certificates")


@pytest.fixture(scope="module")
def data_before():
    """The files of ``data/`` (modification time and SHA-256) before the module loads and re-checks."""
    return _snapshot(data_dir())


@pytest.fixture(scope="module")
def stored(data_before):
    return load_certificates(NAME)


@pytest.fixture(scope="module")
def check(stored):
    return recheck_certificates(stored, DESIGN)


@STORED
@pytest.mark.slow
def test_stored_certificates_recheck_to_the_rows_bounds(stored, check):
    assert check.certified
    # the bounds notebook 06 reports (the search's row at N = 15, C = 4)
    assert (check.delta_min, check.delta_max) == (stored.row["delta_min"], stored.row["delta_max"])
    assert check.delta_min == pytest.approx(-0.93838, abs=1e-5) and check.delta_max == pytest.approx(0.44618, abs=1e-5)
    assert all(c["ok"] for c in check.checks)
    # the intervals of the path are the ones the search proved, segment for segment
    for key in ("min", "max"):
        path = next(ph for ph in stored.row[f"phases_{key}"] if ph.get("kind") == "path")
        intervals = [c for c in check.checks if c["side"] == key and c["kind"] == "interval"]
        assert len(intervals) == path["pieces"] and sum(c["segments"] for c in intervals) == path["segments"]


@STORED
@pytest.mark.slow
def test_quadratic_side_margin_against_numpy(stored, check):
    # P - A' P A > 0 at both vertices of [-0.6325, 0] for both modes, formed here with numpy alone
    q = stored.quadratic["min"]
    modes = prepared_modes(DESIGN.polytope(q["gain_at"]), True)[0]
    P = 0.5 * (q["P"] + q["P"].T)
    worst = min(np.linalg.eigvalsh(P - (modes.A0[m] + d * modes.Ad[m]).T @ P @ (modes.A0[m] + d * modes.Ad[m]))[0]
                for m in (0, 1) for d in (q["delta_min"], q["delta_max"]))
    worst = min(worst, np.linalg.eigvalsh(P)[0]) / (np.trace(P) / P.shape[0])
    got = next(c for c in check.checks if c["side"] == "min" and c["kind"] == "quadratic")
    assert got["margin"] == pytest.approx(worst, rel=1e-6) and worst > 1e-6


@STORED
@pytest.mark.slow
def test_time_varying_certificate_matches_a_fresh_solve(check):
    fresh = TimeVaryingDwellTest(DESIGN.polytope("output"), 15)(-0.35, 0.35)
    assert fresh.certified and check.time_varying.certified
    assert check.time_varying.checked_margin == pytest.approx(fresh.checked_margin, rel=1e-9)


@STORED
@pytest.mark.parametrize("where", ["sides", "time_varying"])
@pytest.mark.slow
def test_one_changed_entry_is_refused(stored, check, where):
    """A changed entry is refused, and its side's chain stops where the changed certificate begins: the
    outermost piece of (16) of the lower side and the last frozen certificate of the upper side's path (one
    entry in each side, changed together: the sides are checked apart), or the time-varying certificate."""
    bad = copy.deepcopy(stored)
    if where == "sides":
        P = bad.pieces["min"][-1]["P"]          # the outermost piece of (16) of the lower side
        P[0, 0] -= 0.5 * np.trace(P) / P.shape[0]
        P = bad.path["max"]["P"]                # the last frozen certificate of the upper side, its open node
        P[-1, 0, 3, 5] += 0.05 * np.trace(P[-1, 0]) / P.shape[-1]
    else:
        P = bad.time_varying["P"]
        P[3, 2, 7] += 0.05 * np.trace(P[3]) / P.shape[-1]
    out = recheck_certificates(bad, DESIGN)
    assert not out.certified
    refused = [(c["side"], c["kind"], c["delta_min"], c["delta_max"]) for c in out.checks if not c["ok"]]
    if where == "sides":
        piece, deltas = stored.pieces["min"][-1], stored.path["max"]["deltas"]
        assert refused == [("min", "piece", piece["delta_min"], piece["delta_max"]),
                           ("max", "frozen", deltas[-1], deltas[-1]), ("max", "interval", deltas[-2], deltas[-1])]
        assert out.delta_min == stored.pieces["min"][-2]["delta_min"] > check.delta_min
        assert out.delta_max == deltas[-2] < check.delta_max
        assert out.time_varying.certified
    else:
        assert refused == [] and not out.time_varying.certified
        assert (out.delta_min, out.delta_max) == (check.delta_min, check.delta_max)


@STORED
def test_certificates_of_one_design_do_not_certify_another(stored, check):
    # the matrices of C = 4 on the conditions of C = 5 (the stored design relabelled): they fail
    relabelled = copy.deepcopy(stored)
    relabelled.design["C"] = 5.0
    other = recheck_certificates(relabelled, ControllerDesign.paper(15, 5.0))
    assert not other.certified
    assert other.delta_min > check.delta_min and other.delta_max < check.delta_max
    assert not other.time_varying.certified


@pytest.mark.parametrize("design, what", [
    (ControllerDesign.paper(15, 5.0), "C"),
    (ControllerDesign.paper(16, 4.0), "N"),
    (ControllerDesign.paper(15, 4.0, q=ZeroPhaseFIR([0.25, 0.5, 0.25])), "Q"),
    (ControllerDesign(endoscope_axis(0.02), 15), "plant"),
    (ControllerDesign.paper(15, 4.0, switching=SwitchingLaw(0.5, gate="memory")), "gate"),
])
@STORED
def test_another_design_is_refused(stored, design, what):
    with pytest.raises(ValueError, match=f"design must be the one .* differs in {what} "):
        recheck_certificates(stored, design)


@STORED
def test_stored_design_is_the_papers(stored):
    record = certificate_design(DESIGN)
    assert stored.design.get("gate", "action") == record.pop("gate") == "action"      # absent: the paper's loop
    assert {k: v for k, v in stored.design.items() if k != "gate"} == record
    assert stored.design["plant"] == {"b": [0.04], "a": [1.0, -1.0], "d": 4, "Ts": 0.04, "gain": 1.0}
    assert (stored.design["N"], stored.design["C"]) == (15, 4.0)
    assert stored.settings["dwell"] == 15 and stored.settings["gain_at"] == "input"


def _snapshot(folder):
    return {p.name: (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(folder.iterdir()) if p.is_file()}


@STORED
def test_loading_and_rechecking_never_write_into_data(data_before, stored, check):
    assert check.certified
    assert _snapshot(data_dir()) == data_before


@STORED
def test_save_and_load_round_trip(stored, tmp_path):
    npz, sidecar = save_certificates(stored, tmp_path / "c", {"commit": None}, "none")
    write_manifest(tmp_path, [npz.name, sidecar.name])
    back = load_certificates("c", tmp_path)
    assert back.row == stored.row and back.design == stored.design and back.settings == stored.settings
    for key in ("min", "max"):
        assert np.array_equal(back.path[key]["P"], stored.path[key]["P"])
        assert np.array_equal(back.path[key]["deltas"], stored.path[key]["deltas"])
        assert [p["delta_min"] for p in back.pieces[key]] == [p["delta_min"] for p in stored.pieces[key]]
    assert np.array_equal(back.time_varying["P"], stored.time_varying["P"])


def test_a_changed_matrix_file_is_refused_on_loading(tmp_path):
    for suffix in (".json", ".npz"):
        shutil.copy(data_dir() / f"{NAME}{suffix}", tmp_path)
    write_manifest(tmp_path, [f"{NAME}.json", f"{NAME}.npz"])
    with np.load(tmp_path / f"{NAME}.npz") as f:
        arrays = {k: f[k] for k in f.files}
    arrays["path_max"][0, 1, 0, 0] *= 1.0 + 1e-12
    np.savez_compressed(tmp_path / f"{NAME}.npz", **arrays)
    with pytest.raises(ValueError, match="sha256"):
        load_certificates(NAME, tmp_path)


def test_bad_input():
    with pytest.raises(ValueError, match="form and path"):
        search_certificates(DESIGN, DwellSettings(form="gc", path="cycles"))
    with pytest.raises(ValueError, match="form and path"):
        search_certificates(DESIGN, DwellSettings(form="gc"))
    with pytest.raises(ValueError, match="settings"):
        search_certificates(DESIGN, {"form": "gc", "path": "gc"})
    with pytest.raises(ValueError, match="tv_gain_at"):
        search_certificates(DESIGN, DwellSettings(form="gc", path="gc"), tv_gain_at="plant")
    with pytest.raises(ValueError, match="design"):
        recheck_certificates(load_certificates(NAME), DESIGN.polytope("input"))
    with pytest.raises(ValueError, match="name"):
        load_certificates(NAME + ".json")
    with pytest.raises(ValueError, match="suffix"):
        save_certificates(load_certificates(NAME), "x.npz", {}, "")


def _numbers(row):
    """The row without its timings."""
    if isinstance(row, dict):
        return {k: _numbers(v) for k, v in row.items() if not k.endswith("seconds")}
    if isinstance(row, list):
        return [_numbers(v) for v in row]
    return row


@pytest.mark.slow
def test_record_hook_of_the_quadratic_sides(sides8):
    design = ControllerDesign.paper(8, 4.0)
    events = []
    told = quadratic_sides(design, tol=0.01, record=events.append)
    plain = sides8                                   # the same sides computed without the hook
    assert _numbers({k: v for k, v in told.items() if k != "certificates"}) == \
        _numbers({k: v for k, v in plain.items() if k != "certificates"})
    assert sorted(e["side"] for e in events) == ["max", "min"] and all(e["kind"] == "quadratic" for e in events)
    tests = quadratic_tests(design)
    for e in events:   # P in the test's coordinates: the certificate of the row in the plant's, scaled back
        gain_at, P = plain["certificates"][e["side"]]
        assert e["gain_at"] == gain_at == told["by"][e["side"]]
        assert (e["delta_min"], e["delta_max"]) == ((told["delta_min"], 0.0) if e["side"] == "min"
                                                    else (0.0, told["delta_max"]))
        S = tests[gain_at].scaling
        assert np.array_equal(S.T @ e["P"] @ S, P)


@pytest.mark.xdist_group("dwell-path-n8")   # with the other test of the session fixture path_map8
@pytest.mark.slow
def test_record_hook_leaves_the_row_unchanged_and_is_told_of_its_certificates(path_map8):
    """The row of ``path_map8`` (N = 8, C = 8.5, gc graph and gc path, computed by ``lmi-map`` without a
    hook) computed again with ``record``: the same row, and the events chain from 0 to its bounds."""
    design = ControllerDesign.paper(8, 8.5)
    settings = DwellSettings(form="gc", path="gc", h_min=1e-3, tol=0.01)
    events = []
    told = dwell_gain_row(design, settings, record=events.append)
    assert _numbers(json.loads(dumps(told))) == _numbers(path_map8["gains"][0])
    for key, side in (("min", -1.0), ("max", 1.0)):
        mine = [e for e in events if e["side"] == key]
        quadratic = [e for e in mine if e["kind"] == "quadratic"]
        pieces = [e for e in mine if e["kind"] == "piece"]
        intervals = [e for e in mine if e["kind"] == "interval"]
        path = next(ph for ph in told[f"phases_{key}"] if ph.get("kind") == "path")
        assert len(quadratic) == 1 and len(pieces) == told[f"phases_{key}"][0]["pieces"] > 0
        assert len(intervals) == path["pieces"] > 0
        # the intervals join from 0 to the row's bound: (16) from 0, its pieces, then the path
        chain = [(e["delta_min"], e["delta_max"]) for e in quadratic + pieces] + \
                [tuple(sorted((e["delta_a"], e["delta_b"]))) for e in intervals]
        reached = 0.0
        for lo, hi in chain:
            near, far = sorted((side * lo, side * hi))
            assert near <= reached
            reached = max(reached, far)
        assert side * reached == told[f"delta_{key}"]


# ----------------------------------------------------------------- the bounds of arbitrary switching
@STORED
@pytest.mark.slow
def test_the_stored_switched_function_holds_on_its_interval_against_numpy(stored, check):
    # Daafouz et al., Theorem 2: P_i - A_i' P_j A_i > 0 for every pair of modes, at both vertices, formed with numpy
    sw = stored.switched
    assert (sw["delta_min"], sw["delta_max"]) == (-0.375, 0.375)      # notebook 06: linear search, step 0.025
    modes = prepared_modes(DESIGN.polytope(sw["gain_at"]), True)[0]
    Ps = [0.5 * (P + P.T) for P in sw["P"]]
    scale = np.mean([np.trace(P) / P.shape[0] for P in Ps])
    worst = min(np.linalg.eigvalsh(Ps[i] - A.T @ Ps[j] @ A)[0] / scale
                for d in (sw["delta_min"], sw["delta_max"]) for i in (0, 1)
                for A in [modes.A0[i] + d * modes.Ad[i]] for j in (0, 1))
    assert worst > sw["margin"] and check.switched.certified
    assert check.switched.checked_margin == pytest.approx(worst, rel=0.5)   # the same conditions, its own normalisation


@STORED
@pytest.mark.slow
def test_the_stored_destabilising_sequences_grow_when_multiplied_out(stored, check):
    d = stored.destabilising
    modes = DESIGN.polytope(d["gain_at"])
    for key, side in (("min", -1.0), ("max", 1.0)):
        w = d[key]
        A = modes.at(w["delta"])
        runs = [(m, sum(1 for _ in g)) for m, g in itertools.groupby(w["sequence"])]
        M = np.eye(modes.n)
        for m, k in runs:
            M = np.linalg.matrix_power(A[m], k) @ M
        growth = max(abs(np.linalg.eigvals(M))) ** (1.0 / len(w["sequence"]))
        assert growth > 1.0 and np.sign(w["delta"]) == side
        assert check.destabilising[key].growth == pytest.approx(growth, rel=1e-9)
        assert check.destabilising[key].growth == pytest.approx(w["growth"], rel=1e-12)


@STORED
@pytest.mark.slow
@pytest.mark.parametrize("change", ["matrix", "sequence", "off-grid"])
def test_a_changed_switched_certificate_or_sequence_is_refused(stored, change):
    bad = copy.deepcopy(stored)
    if change == "matrix":
        bad.switched["P"] = bad.switched["P"].copy()
        bad.switched["P"][1, 0, 0] *= -1.0
    elif change == "sequence":
        bad.destabilising["max"]["sequence"] = [1]             # the closed mode alone is stable at 0.44
    else:
        bad.destabilising["min"]["delta"] = -1.005             # not on the grid k 0.01 of the scan
    out = recheck_certificates(bad, DESIGN)
    assert not out.certified
    if change == "matrix":
        assert not out.switched.certified
    else:
        key = "max" if change == "sequence" else "min"
        assert not out.destabilising[key].destabilising


@STORED
@pytest.mark.slow
def test_stored_switched_and_destabilising_are_used_only_at_their_settings(stored, check):
    sw = {"gain_at": "input", "step": 0.025, "margin": 1e-6}
    assert stored_switched(stored, check, sw) == {"delta_min": -0.375, "delta_max": 0.375}
    assert stored_switched(stored, check, dict(sw, step=0.05)) is None
    assert stored_switched(stored, check, dict(sw, gain_at="output")) is None
    fs = {"gain_at": "input", "step": 0.01, "reach": 1.2, "max_length": 6, "max_dwell": 20}
    found = stored_destabilising(stored, check, fs)
    assert [w.delta for w in found] == [-1.01, 0.44]
    assert stored_destabilising(stored, check, dict(fs, max_dwell=10)) is None
    with pytest.raises(ValueError, match=r"settings must be a dict with the keys \['gain_at', 'step', 'margin'\]"):
        stored_switched(stored, check, {"step": 0.025})
    with pytest.raises(ValueError, match="settings\\['gain_at'\\]"):
        stored_destabilising(stored, check, dict(fs, gain_at="middle"))


@STORED
def test_the_bounds_of_arbitrary_switching_round_trip(stored, tmp_path):
    npz, sidecar = save_certificates(stored, tmp_path / "c", {"commit": None}, "none")
    write_manifest(tmp_path, [npz.name, sidecar.name])
    back = load_certificates("c", tmp_path)
    assert np.array_equal(back.switched["P"], stored.switched["P"])
    assert {k: v for k, v in back.switched.items() if k != "P"} == {k: v for k, v in stored.switched.items() if k != "P"}
    assert back.destabilising == stored.destabilising


@pytest.mark.parametrize("given, message", [
    (dict(switched={"step": 0.025}), r"switched must be a dict with the keys \['gain_at', 'step', 'margin'\]"),
    (dict(falsify={"gain_at": "left", "step": 0.01, "reach": 1.2, "max_length": 6, "max_dwell": 20}),
     r"falsify\['gain_at'\] must be 'input' or 'output', got 'left'"),
])
def test_search_refuses_bad_arbitrary_switching_settings_before_searching(given, message):
    settings = DwellSettings(gain_at="input", form="gc", path="gc")
    with pytest.raises(ValueError, match=message):
        search_certificates(ControllerDesign.paper(7, 4.0), settings, **given)


@STORED
@pytest.mark.slow
def test_the_rows_destabilising_signals_of_the_law_grow_when_multiplied_out(stored, check):
    modes = DESIGN.polytope(stored.settings["gain_at"])
    for key in ("min", "max"):
        w = stored.row[f"unstable_{key}_signal"]
        A1, A2 = modes.at(w["delta"])
        M = (A2 if w["closed"] else A1) if w["kind"] == "frozen mode" else \
            np.linalg.matrix_power(A2, w["closed"]) @ np.linalg.matrix_power(A1, w["open"])
        assert check.signals[key] == max(abs(np.linalg.eigvals(M))) > 1.0
    bad = copy.deepcopy(stored)
    w = bad.row["unstable_max_signal"]
    if w["kind"] == "frozen mode":
        w["delta"] = 0.0                                        # the nominal modes are stable
    else:
        w["closed"] = stored.settings["dwell"] - 1              # a closed run the law cannot make
    out = recheck_certificates(bad, DESIGN)
    assert not out.certified and not out.signals["max"] > 1.0 and out.signals["min"] == check.signals["min"]
