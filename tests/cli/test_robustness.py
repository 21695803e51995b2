"""``repswitch lmi-map`` and ``repswitch certify`` at a small N (fast)."""
import json

import pytest

from repswitch.design import ControllerDesign
from repswitch.cli import main


@pytest.mark.slow
def test_lmi_map_json(tmp_path, capsys):
    out = tmp_path / "map.json"
    assert main(["lmi-map", "--N", "7", "--gains", "4,6", "--method", "linear", "--test", "quadratic",
                 "--json", str(out)]) == 0
    data = json.loads(out.read_text())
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
        out = tmp_path / f"{method}.json"
        assert main(["lmi-map", "--N", "7", "--gains", "4,6", "--method", method, "--json", str(out)]) == 0
        rows[method] = json.loads(out.read_text())["gains"]
    # the diagonal's end to within the tolerance 0.001; the later legs start from it, and where the
    # region's boundary is steep (C = 6) that moves their ends by a few tolerances
    for a, b in zip(rows["bisection"], rows["screened"]):
        assert abs(a["delta_min"] - b["delta_min"]) <= 0.005 and abs(a["delta_max"] - b["delta_max"]) <= 0.005


@pytest.mark.slow
def test_lmi_map_refute_decides_each_bound_to_the_tolerance(tmp_path):
    # N = 15, delta at the output (Fig. 8): each certified bound, moved out by 0.001 (or, where the
    # dual certificate is too weak that close to the boundary, by 0.002), is refuted
    out = tmp_path / "map.json"
    assert main(["lmi-map", "--N", "15", "--gains", "4,8", "--gain-at", "output", "--method", "screened",
                 "--refute", "--json", str(out)]) == 0
    for g in json.loads(out.read_text())["gains"]:
        assert g["delta_min"] - g["refuted_min"] in (pytest.approx(0.001), pytest.approx(0.002))
        assert g["refuted_max"] - g["delta_max"] in (pytest.approx(0.001), pytest.approx(0.002))
        for how in g["refutations"].values():
            assert how == "unstable vertex" or how["h"] > how["threshold"]


@pytest.mark.slow
def test_backend_follows_the_test_kind(tmp_path):
    # C = 8: its spectral bound 0.18 ends the upper legs before the first-order test fails there (each failure is
    # the test's whole budget), so one failure, on the lower leg
    out = tmp_path / "map.json"
    assert main(["lmi-map", "--N", "7", "--gains", "8", "--method", "linear", "--test", "switched",
                 "--step", "0.1", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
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
    from repswitch.jacobian.complexgain import destabilising_rotation

    out = tmp_path / "rotation.json"
    argv = ["lmi-map", "--jacobian", "rotation", "--N", "7", "--gains", "4", "--gain-at", "output", "--dwell-rotation",
            "--tol-deg", "5", "--scales", "1,1.6", "--cache", str(tmp_path / "cache")]
    assert main(argv + ["--json", str(out)]) == 0
    data = json.loads(out.read_text())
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
    again = tmp_path / "again.json"
    assert main(argv + ["--json", str(again)]) == 0
    assert json.loads(again.read_text())["gains"] == data["gains"]


def test_lmi_map_jacobian_destabilising_only_has_no_certificates(tmp_path):
    from repswitch.jacobian.complexgain import destabilising_rotation

    out = tmp_path / "unstable.json"
    assert main(["lmi-map", "--jacobian", "rotation", "--destabilising-only", "--N", "7", "--gains", "4",
                 "--json", str(out)]) == 0
    data = json.loads(out.read_text())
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
    (["lmi-map", "--N", "7", "--gains", "4", "--method", "screened", "--backend", "cvxpy"], "needs a test with a screen"),
    (["lmi-map", "--N", "7", "--gains", "4", "--test", "switched", "--refute"], "--refute needs"),
])
def test_bad_input_is_a_clean_error(tmp_path, capsys, argv, word):
    with pytest.raises(SystemExit) as exc:
        main(argv + ["--json", str(tmp_path / "x.json")])
    assert exc.value.code == 2
    assert word in capsys.readouterr().err
