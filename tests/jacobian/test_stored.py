"""The stored certificates of rotations (:mod:`repswitch.jacobian.stored`).  The dwell certificates of a constant
rotation of the paper's design reach within one degree of the destabilising rotation of the complex-gain oracle and
re-check on matrices built anew; a changed entry, a rotation beyond the bound or another design fails.  A stored
certified rotation map re-checks on the two-axis matrices built anew; a wider set, a changed matrix or array, or
another design fails."""
import json
import shutil
from dataclasses import replace

import numpy as np
import pytest

from repswitch.jacobian.complexgain import destabilising_rotation
from repswitch.jacobian.loop import law_modes, two_axis_loop
from repswitch.jacobian.stored import (load_rotation_certificates, load_rotation_map, recheck_rotation_certificates,
                                       recheck_rotation_map, save_rotation_map)
from repswitch.jacobian.uncertainty import RotationScaleSet
from repswitch.robustness.certificate import recheck

STORED = "jacobian_dwell_n15_c4"


@pytest.fixture(scope="module")
def stored():
    return load_rotation_certificates(STORED)


def test_stored_certificate_reaches_within_one_degree_of_the_destabilising_rotation(stored, design15):
    check = recheck_rotation_certificates(stored, design15)
    assert check.certified and [r["gain_at"] for r in check.rows] == ["input", "output"]
    for r in check.rows:
        bound = destabilising_rotation(design15, gain_at=r["gain_at"]).theta_unstable_deg
        assert r["theta_unstable_deg"] == pytest.approx(bound, abs=1e-9)
        assert 25.4 <= r["theta_deg"] < bound < r["theta_deg"] + 1.0
        assert r["margin"] >= r["floor"] > 0 and r["modulus"] == pytest.approx(1.0, abs=1e-8)


def test_a_changed_entry_or_another_design_is_refused(stored, design15):
    row = stored["rows"][0]
    P = np.array(row["P"])
    P[1, 0, 0] *= 0.9                                  # the closed node's first entry
    tampered = {**stored, "rows": [{**row, "P": P}]}
    check = recheck_rotation_certificates(tampered, design15)
    assert not check.certified and check.rows[0]["margin"] < check.rows[0]["floor"]
    beyond = {**stored, "rows": [{**row, "theta": row["theta_unstable"] + 1e-3}]}
    assert not recheck_rotation_certificates(beyond, design15).certified
    with pytest.raises(ValueError, match="differs in C"):
        recheck_rotation_certificates(stored, replace(design15, C=3.0))


@pytest.fixture(scope="module")
def map7(tmp_path_factory, design7):
    """A certified rotation map at N = 7 (lmi-map --jacobian rotation, M at the plant output) stored in a temporary
    folder."""
    from repswitch.cli import main

    folder = tmp_path_factory.mktemp("map7")
    assert main(["lmi-map", "--jacobian", "rotation", "--N", "7", "--gains", "4", "--tol-deg", "1",
                 "--gain-at", "output", "--json", str(folder / "cli.json")]) == 0
    out = json.loads((folder / "cli.json").read_text())
    save_rotation_map(out, design7, folder / "map7", {"calls": "test"}, {"map7": "test"})
    return folder, out


@pytest.mark.slow
def test_a_stored_map_rechecks_on_matrices_built_anew(map7, design7):
    folder, out = map7
    stored = load_rotation_map("map7", folder)
    check = recheck_rotation_map(stored, design7, gains=[4.0])
    assert check.certified and [r["gain_at"] for r in check.rows] == ["output"]
    for r in check.rows:
        (row,) = out["gains"][r["gain_at"]]
        bound = destabilising_rotation(design7, gain_at=r["gain_at"]).theta_unstable_deg
        assert r["theta_deg"] == row["theta_max_deg"] and 0 < r["theta_deg"] < bound == r["theta_unstable_deg"]
        assert r["margin"] >= r["floor"] == out["margin"] and r["modulus"] == pytest.approx(1.0, abs=1e-8)
    # the axis block alone, on the two-axis matrices built here: x' (I ⊗ P) x decreases at every vertex
    row = stored["rows"]["output"][0]
    P = np.kron(np.eye(2), row["stored"]["P"])
    conds = [(0, np.asarray(two_axis_loop(design7, V, m, "output").A), 0)
             for V in RotationScaleSet(np.radians(row["theta_max_deg"])).vertices(out["polygon_tol"])
             for m in law_modes("common")]
    assert recheck([P], conds) > 0


def test_a_tampered_stored_map_is_refused(map7, design7, tmp_path):
    folder, _ = map7
    stored = load_rotation_map("map7", folder)
    row = stored["rows"]["output"][0]
    wider = {**stored, "rows": {"output": [{**row, "theta_max_deg": row["theta_unstable_deg"] - 1e-3}]}}
    assert not recheck_rotation_map(wider, design7).certified
    P = row["stored"]["P"].copy()
    P[0, 0] = -P[0, 0]
    flipped = {**stored, "rows": {"output": [{**row, "stored": {**row["stored"], "P": P}}]}}
    check = recheck_rotation_map(flipped, design7)
    assert not check.certified and check.rows[0]["margin"] < 0
    with pytest.raises(ValueError, match="differs in N"):
        recheck_rotation_map(stored, replace(design7, N=8))
    with pytest.raises(ValueError, match=r"gains \[5.0\] have no stored certified row"):
        recheck_rotation_map(stored, design7, gains=[5.0])
    # a changed array: the sidecar's sha256 refuses it
    for name in ("map7.json", "map7.npz"):
        shutil.copy(folder / name, tmp_path / name)
    with np.load(tmp_path / "map7.npz") as f:
        arrays = {k: f[k] for k in f.files}
    arrays["P_output_C4"][0] *= 1.0 + 1e-12
    np.savez_compressed(tmp_path / "map7.npz", **arrays)
    with pytest.raises(ValueError, match="sha256"):
        load_rotation_map("map7", tmp_path)


def test_only_a_certified_multiplier_map_of_the_common_law_is_stored(map7, design7, tmp_path):
    _, out = map7
    for bad in ({**out, "backend": "first-order"}, {**out, "law": "per-axis"}, {**out, "N": 15}):
        with pytest.raises(ValueError, match="out must be a certified rotation map of the common law"):
            save_rotation_map(bad, design7, tmp_path / "bad", {}, {})
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_the_stored_n125_map_rechecks_and_keeps_the_destabilising_rows():
    """The stored N = 125 map (20 rows, every array read back against its sha256): each row certified below its
    destabilising rotation, that of the stored destabilising-only map, its axis block positive definite and its
    polygon that of its set.  The rows at C = 10, where the certified rotation comes closest to the destabilising
    one, re-checked on the two-axis matrices built anew (about a second a row; notebook 10 re-checks C = 4)."""
    from repswitch.design import ControllerDesign
    from repswitch.io.traces import load_measurement

    stored = load_rotation_map("jacobian_rotation_n125")
    assert stored["N"] == 125 and stored["test"] == "multiplier" and stored["gain_at"] == ["input", "output"]
    unstable = load_measurement("jacobian_map_n125")["values"]["rows"]
    for g in stored["gain_at"]:
        rows = stored["rows"][g]
        assert [r["C"] for r in rows] == [float(C) for C in range(1, 11)]
        for r in rows:
            (old,) = [u for u in unstable[g] if u["C"] == r["C"]]
            assert r["theta_unstable_deg"] == pytest.approx(old["theta_unstable_deg"], abs=1e-9)
            assert 0 < r["theta_max_deg"] < r["theta_unstable_deg"]
            st, region = r["stored"], RotationScaleSet(np.radians(r["theta_max_deg"]))
            assert np.linalg.eigvalsh(st["P"])[0] > 0 and st["rechecked_margin"] >= stored["margin"]
            assert st["vertices"] == len(region.vertices(stored["polygon_tol"]))
    check = recheck_rotation_map(stored, ControllerDesign.paper(125, 4.0), gains=[10.0])
    assert check.certified and [(r["C"], r["gain_at"]) for r in check.rows] == [(10.0, "input"), (10.0, "output")]
    for r in check.rows:
        (row,) = [u for u in stored["rows"][r["gain_at"]] if u["C"] == r["C"]]
        assert r["theta_deg"] == row["theta_max_deg"] and r["theta_unstable_deg"] == row["theta_unstable_deg"]
        assert r["margin"] >= r["floor"] == stored["margin"] and r["modulus"] == pytest.approx(1.0, abs=1e-8)
