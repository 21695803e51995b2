"""``repswitch lmi-map`` and ``repswitch certify`` (:mod:`repswitch.cli.robustness`) at a small N: the maps'
JSON, the certificate, the Jacobian rotation map (the multiplier test of the complex-gain channel by default
under the common law, its rows those of the Python API) and the options that do not apply, refused in one
line (exit 2, nothing written)."""
import json

import numpy as np
import pytest

from repswitch.cli import main
from repswitch.design import ControllerDesign
from repswitch.jacobian.certificate import JacobianQuadraticTest, certified_rotation
from repswitch.jacobian.complexgain import destabilising_rotation


def _lmi_map(path, *argv) -> dict:
    """``repswitch lmi-map ARGV --json PATH`` (exit 0), its JSON read back."""
    assert main(["lmi-map", *argv, "--json", str(path)]) == 0
    return json.loads(path.read_text())


@pytest.mark.slow
def test_lmi_map_json(tmp_path, capsys):
    data = _lmi_map(tmp_path / "map.json", "--N", "7", "--gains", "4,6", "--method", "linear", "--test", "quadratic")
    assert [g["C"] for g in data["gains"]] == [4.0, 6.0]
    for g in data["gains"]:
        assert {"C", "delta_min", "delta_max", "solves", "seconds"} <= set(g)
        assert g["delta_min"] < 0 < g["delta_max"]
        assert g["spectral_min"] <= g["delta_min"] and g["delta_max"] <= g["spectral_max"]
        # linear search: bounds on the 0.025 grid
        assert abs(g["delta_max"] / 0.025 - round(g["delta_max"] / 0.025)) < 1e-9
    assert "C = 4" in capsys.readouterr().err  # progress on the terminal


def test_certify_json(tmp_path):
    out = tmp_path / "cert.json"
    assert main(["certify", "--N", "7", "--C", "4", "--delta-min", "-0.325", "--delta-max", "0.3",
                 "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["certified"] is True and data["verdict"] == "certified"
    assert data["checked_margin"] >= data["margin"] and data["solver_status"] == "optimal"
    assert {"seconds", "N", "order"} <= set(data)
    assert max(data["vertex_spectral_radius"].values()) < 1
    assert data["backend"] == "kyp" and data["solver"].startswith("kyp/")  # the default for (16)


@pytest.mark.slow
def test_lmi_map_screened_finds_the_bisections_bounds(tmp_path):
    rows = {}
    for method in ("bisection", "screened"):
        rows[method] = _lmi_map(tmp_path / f"{method}.json", "--N", "7", "--gains", "4,6", "--method", method)["gains"]
    # the diagonal's end to within the tolerance 0.001; the later legs start from it, and where the
    # region's boundary is steep (C = 6) that moves their ends by a few tolerances
    for a, b in zip(rows["bisection"], rows["screened"]):
        assert abs(a["delta_min"] - b["delta_min"]) <= 0.005 and abs(a["delta_max"] - b["delta_max"]) <= 0.005


@pytest.mark.slow
def test_lmi_map_refute_decides_each_bound_to_the_tolerance(tmp_path):
    # N = 15, delta at the output (Fig. 8): each certified bound, moved out by 0.001 (or, where the
    # dual certificate is too weak that close to the boundary, by 0.002), is refuted
    for g in _lmi_map(tmp_path / "map.json", "--N", "15", "--gains", "4,8", "--gain-at", "output", "--method",
                      "screened", "--refute")["gains"]:
        assert g["delta_min"] - g["refuted_min"] in (pytest.approx(0.001), pytest.approx(0.002))
        assert g["refuted_max"] - g["delta_max"] in (pytest.approx(0.001), pytest.approx(0.002))
        for how in g["refutations"].values():
            assert how == "unstable vertex" or how["h"] > how["threshold"]


@pytest.mark.slow
def test_backend_follows_the_test_kind(tmp_path):
    # C = 8: its spectral bound 0.18 ends the upper legs before the first-order test fails there (each failure is
    # the test's whole budget), so one failure, on the lower leg
    data = _lmi_map(tmp_path / "map.json", "--N", "7", "--gains", "8", "--method", "linear", "--test", "switched",
                    "--step", "0.1")
    (row,) = data["gains"]
    assert data["backend"] == "first-order" and row["delta_min"] < 0 < row["delta_max"] < row["spectral_max"]


def test_certify_refutes_beyond_the_spectral_limit(tmp_path):
    out = tmp_path / "cert.json"
    main(["certify", "--N", "7", "--C", "4", "--delta-min", "-0.3", "--delta-max", "0.8", "--json", str(out)])
    data = json.loads(out.read_text())
    assert data["certified"] is False and data["verdict"] == "not certified"


def test_certify_refute_writes_a_checked_refutation(tmp_path):
    # N = 15, delta at the output: certified up to 0.310 with the paper's lower end, refuted beyond
    out = tmp_path / "cert.json"
    assert main(["certify", "--N", "15", "--gain-at", "output", "--delta-min", "-0.325", "--delta-max", "0.32",
                 "--refute", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["certified"] is False and data["refuted"] is True
    assert data["refutation_check"]["h"] > data["refutation_check"]["threshold"] > 0
    from repswitch.robustness import loop_polytope
    from repswitch.robustness.quadratic.kyp import MultiplierTest
    from repswitch.robustness.refute.multiplier import MultiplierRefutation
    from repswitch.robustness.refute.certificate import check_multiplier_refutation
    lft = MultiplierTest(loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="output")).lft
    assert check_multiplier_refutation(lft, MultiplierRefutation.from_dict(data["refutation"])).refutes
    assert main(["certify", "--N", "15", "--gain-at", "output", "--refute", "--json", str(out)]) == 0
    data = json.loads(out.read_text())                 # the paper's interval: certified, nothing to refute
    assert data["certified"] is True and data["refuted"] is False and data["refutation"] is None


@pytest.mark.slow
def test_lmi_map_jacobian_rotation_json(tmp_path, capsys):
    argv = ["--jacobian", "rotation", "--N", "7", "--gains", "4", "--gain-at", "output", "--dwell-rotation",
            "--tol-deg", "5", "--scales", "1,1.6", "--cache", str(tmp_path / "cache")]
    data = _lmi_map(tmp_path / "rotation.json", *argv)
    assert data["jacobian"] == "rotation" and data["law"] == "common" and data["gain_at"] == ["output"]
    assert data["design"]["N"] == 7 and data["scales"] == [1.0, 1.6] and data["tol_deg"] == 5.0
    (row,) = data["gains"]["output"]
    bound = destabilising_rotation(ControllerDesign.paper(7, 4.0), gain_at="output").theta_unstable_deg
    assert row["C"] == 4.0 and row["theta_unstable_deg"] == pytest.approx(bound, abs=1e-9)
    assert 0 < row["theta_max_deg"] < bound and row["certificate"]["rechecked_margin"] > 0
    # a constant rotation with a dwell certificate of the law's signals, below the bound
    assert bound - 10.0 < row["theta_dwell_deg"] < bound and row["dwell_certificate"]["rechecked_margin"] > 0
    assert row["unstable"]["modulus"] == pytest.approx(1.0, abs=1e-8)
    assert [e["s"] for e in row["region"]] == [1.0, 1.6] and row["region"][1]["theta_max_deg"] == 0.0
    printed = json.loads(capsys.readouterr().out)
    assert printed["theta_max_deg"]["output"]["4.0"] == row["theta_max_deg"]
    # the rows are cached tasks: a second run reads them back
    assert _lmi_map(tmp_path / "again.json", *argv)["gains"] == data["gains"]


def test_lmi_map_jacobian_destabilising_only_has_no_certificates(tmp_path):
    data = _lmi_map(tmp_path / "unstable.json", "--jacobian", "rotation", "--destabilising-only", "--N", "7",
                    "--gains", "4")
    assert data["gain_at"] == ["input", "output"] and data["certified"] is False and data["backend"] is None
    assert data["dwell_rotation"] is False
    for g in ("input", "output"):
        (row,) = data["gains"][g]
        bound = destabilising_rotation(ControllerDesign.paper(7, 4.0), gain_at=g).theta_unstable_deg
        assert row["theta_max_deg"] is None and row["theta_unstable_deg"] == pytest.approx(bound, abs=1e-9)
        assert row["theta_dwell_deg"] is None


@pytest.mark.parametrize("argv, word", [
    (["certify", "--N", "7", "--delta-min", "0.3", "--delta-max", "-0.3"], "delta_min must be <= delta_max"),
    (["certify", "--N", "7", "--C", "nan"], "--C"),
    (["certify", "--N", "2"], "N must be"),
    (["lmi-map", "--N", "7", "--gains", "4,x"], "--gains"),
    (["lmi-map", "--N", "7", "--gains", "4", "--test", "switched", "--backend", "kyp"], "quadratic"),
    (["certify", "--N", "7", "--backend", "cvxpy", "--refute"], "--refute needs --backend kyp"),
    (["lmi-map", "--N", "7", "--gains", "4", "--method", "screened", "--backend", "cvxpy"],
     "needs a test with a screen"),
    (["lmi-map", "--N", "7", "--gains", "4", "--test", "switched", "--refute"], "--refute needs"),
])
def test_bad_input_is_a_clean_error(tmp_path, capsys, argv, word):
    with pytest.raises(SystemExit) as exc:
        main(argv + ["--json", str(tmp_path / "x.json")])
    assert exc.value.code == 2
    assert word in capsys.readouterr().err


@pytest.mark.slow
def test_the_default_rotation_test_is_the_multiplier_one(tmp_path, capsys):
    data = _lmi_map(tmp_path / "rotation.json", "--jacobian", "rotation", "--N", "7", "--gains", "4", "--gain-at",
                    "input")
    assert data["backend"] == "multiplier" and data["certified"] is True
    (row,) = data["gains"]["input"]
    assert row["test"] == "multiplier" and row["certificate"]["verdict"] == "certified"
    design = ControllerDesign.paper(7, 4.0)
    search = certified_rotation(JacobianQuadraticTest(design, "common", "input", 0.01, test="multiplier"), 1.0, 0.1)
    assert row["theta_max_deg"] == pytest.approx(np.degrees(search.theta_max), abs=1e-12)
    bound = destabilising_rotation(design, gain_at="input").theta_unstable_deg
    assert bound - 5.0 < row["theta_max_deg"] < bound == pytest.approx(row["theta_unstable_deg"], abs=1e-9)
    assert row["certificate"]["rechecked_margin"] >= data["margin"]


@pytest.mark.parametrize("argv, words", [
    (["--jacobian", "rotation", "--law", "per-axis", "--rotation-test", "multiplier"],
     ["--rotation-test multiplier applies to --law common", "--rotation-test first-order"]),
    (["--rotation-test", "first-order"], ["--rotation-test applies only to --jacobian rotation"]),
    (["--jacobian", "rotation", "--rotation-test", "kyp"], ["--rotation-test", "invalid choice"]),
])
def test_a_rotation_test_that_does_not_apply_is_refused(tmp_path, capsys, argv, words):
    out = tmp_path / "m.json"
    with pytest.raises(SystemExit) as exc:
        main(["lmi-map", "--N", "7", "--gains", "4", *argv, "--json", str(out)])
    _, err = capsys.readouterr()
    assert exc.value.code == 2 and "Traceback" not in err
    assert all(w in err for w in words), err
    assert list(tmp_path.iterdir()) == []
