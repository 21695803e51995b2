"""The rotation map (:mod:`repswitch.jacobian.maps`): per gain, the certified rotation lies below the destabilising
one of the complex-gain oracle, whose frozen eigenvalue is on the unit circle; at ``theta = 0`` the two-axis
certificate is a SISO certificate of (16); a constant rotation with a dwell certificate lies below that bound; the rows
are cached tasks read back exactly; the stored N = 125 rows re-check."""
import numpy as np
import pytest

from repswitch.jacobian.complexgain import ComplexGainLoop, destabilising_rotation
from repswitch.jacobian.maps import (RotationMapSettings, RotationTask, frozen_witness, recheck_unstable, rotation_map,
                                    rotation_row)
from repswitch.io.traces import load_measurement
from repswitch.jacobian.uncertainty import RotationScaleSet
from repswitch.robustness.certificate import recheck
from repswitch.robustness.conditions import vertex_conditions
from repswitch.robustness.maps.region import search_limits

#: A coarse bisection (4 degrees) with the short first-order budget of the fixtures; the region at s = 1 and at a
#: scale beyond the loop's spectral bound.
SETTINGS = RotationMapSettings(scales=(1.0, 1.6), tol_deg=4.0, rounds=3, max_iter=30)


@pytest.fixture(scope="module")
def cached(design7, tmp_path_factory):
    cache = tmp_path_factory.mktemp("rotation-cache")
    return cache, rotation_map(design7, [4.0], ("input",), SETTINGS, cache=cache, progress=False)


def test_certified_rotation_lies_below_the_complex_gain_oracle(cached, design7):
    row = cached[1].rows["input"][0]
    bound = destabilising_rotation(design7)
    assert row["theta_unstable_deg"] == pytest.approx(bound.theta_unstable_deg, abs=1e-9)
    assert 0 < row["theta_max_deg"] < row["theta_unstable_deg"] <= row["theta_max_deg"] + 2 * SETTINGS.tol_deg + 1
    assert row["certificate"]["verdict"] == "certified" and row["certificate"]["rechecked_margin"] > 0
    assert row["certificate"]["theta_max_deg"] == row["theta_max_deg"] and row["region"][0]["s"] == 1.0
    # the frozen eigenvalue of the two-axis matrix built anew is one of the complex-gain loop's, on the unit circle
    w = row["unstable"]
    lam = complex(*w["eigenvalue"])
    assert w["modulus"] == pytest.approx(1.0, abs=1e-8) and w["mode"] in ([1, 1], [2, 2])
    spectrum = ComplexGainLoop(design7).spectrum(np.array([[np.cos(np.radians(w["theta_deg"])),
                                                            -np.sin(np.radians(w["theta_deg"]))],
                                                           [np.sin(np.radians(w["theta_deg"])),
                                                            np.cos(np.radians(w["theta_deg"]))]]))
    assert np.min(np.abs(spectrum[w["mode"][0] - 1] - lam)) < 1e-9


@pytest.mark.slow
def test_rows_are_cached_tasks_read_back_exactly(cached, design7):
    cache, run = cached
    assert run.computed == 1 and len(list(cache.glob("*.json"))) == 1
    again = rotation_map(design7, [4.0], ("input",), SETTINGS, cache=cache, progress=False)
    assert again.computed == 0 and again.rows == run.rows
    other = RotationTask(design7, "input", RotationMapSettings(tol_deg=2.0, rounds=3, max_iter=30)).describe()
    assert other != RotationTask(design7, "input", SETTINGS).describe()     # another setting is another task


def test_scales_beyond_the_siso_spectral_bound_are_unstable_without_rotation(cached, design7):
    # M = s I is two copies of the SISO loop with delta = s - 1: beyond the Fig. 8 map's spectral bound
    # nothing is certified, just inside it a small rotation destabilises
    _, hi = search_limits(design7.polytope("input"))
    region = cached[1].rows["input"][0]["region"]
    assert [e["s"] for e in region] == [1.0, 1.6] and 0.6 > hi
    assert region[1]["theta_max_deg"] == 0.0 and "is unstable" in region[1]["note"] and region[1]["tests"] == 0
    assert frozen_witness(design7, 0.0, 1.0 + hi + 1e-3)["modulus"] > 1.0
    assert 0 < destabilising_rotation(design7, 1.0 + hi - 1e-3).theta_unstable_deg < 3.0


def test_without_rotation_the_certificate_is_a_siso_certificate_of_eq16(design7, quadratic7):
    cert = quadratic7(RotationScaleSet(0.0, 0.8, 1.25))
    assert cert.certified
    n = cert.P.shape[0] // 2
    conds = vertex_conditions(design7.polytope("input"), "quadratic", -0.2, 0.25)
    assert recheck([cert.P[:n, :n]], conds) > 0 and recheck([cert.P[n:, n:]], conds) > 0


def test_destabilising_rows_alone_and_their_recheck(cached, design7):
    row = cached[1].rows["input"][0]
    fast = rotation_row(design7, "input", RotationMapSettings(certify=False))
    assert fast["theta_max_deg"] is None and fast["certificate"] is None and fast["tests"] == 0
    assert fast["theta_unstable_deg"] == row["theta_unstable_deg"] and fast["unstable"] == row["unstable"]
    (checked,) = recheck_unstable([fast], design7)
    assert checked["ok"] and abs(checked["radius"] - 1.0) < 1e-8 and checked["radius_below"] < 1.0
    moved = {**fast, "region": [{**fast["region"][0], "theta_unstable_deg": fast["theta_unstable_deg"] + 0.05}]}
    assert not recheck_unstable([moved], design7)[0]["ok"]


@pytest.mark.slow
def test_constant_rotation_with_a_dwell_certificate_in_the_row(design7):
    row = rotation_row(design7, "output", RotationMapSettings(certify=False, dwell=True, tol_deg=4.0))
    bound = destabilising_rotation(design7, gain_at="output").theta_unstable_deg
    assert row["theta_unstable_deg"] == pytest.approx(bound, abs=1e-9)
    assert bound - 8.0 < row["theta_dwell_deg"] < bound
    assert row["dwell_certificate"]["graph"] == "gc" and row["dwell_certificate"]["rechecked_margin"] > 0


@pytest.mark.slow
def test_stored_n125_rows_recheck_on_the_complex_gain_loops():
    from repswitch.design import ControllerDesign

    v = load_measurement("jacobian_map_n125")["values"]
    assert v["N"] == 125 and v["gain_at"] == ["input", "output"]
    rows = [r for g in v["gain_at"] for r in v["rows"][g]]
    assert [r["C"] for r in rows] == [float(C) for C in range(1, 11)] * 2
    assert all(r["theta_max_deg"] is None and abs(r["unstable"]["modulus"] - 1.0) < 1e-8 for r in rows)
    # the two realisations have one transfer matrix: the same frozen bound
    for a, b in zip(v["rows"]["input"], v["rows"]["output"]):
        assert a["theta_unstable_deg"] == pytest.approx(b["theta_unstable_deg"], abs=1e-8)
    checked = recheck_unstable([r for r in rows if r["C"] == 4.0], ControllerDesign.paper(125, 4.0))
    assert len(checked) == 2 and all(c["ok"] for c in checked)


def test_bad_settings_are_named(design7):
    with pytest.raises(ValueError, match="scales entry must be > 0"):
        RotationMapSettings(scales=(1.0, -1.0))
    with pytest.raises(ValueError, match="law must be 'common' or 'per-axis'"):
        RotationMapSettings(law="both")
    with pytest.raises(ValueError, match="certify must be True or False"):
        RotationMapSettings(certify=1)
    with pytest.raises(ValueError, match="dwell applies to the common law"):
        RotationMapSettings(law="per-axis", dwell=True)
    with pytest.raises(ValueError, match="gains and gain_ats"):
        rotation_map(design7, [], progress=False)
