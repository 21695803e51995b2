"""The dwell certificates at one constant Jacobian error (:mod:`repswitch.jacobian.dwell`,
:mod:`repswitch.jacobian.stored`): the stored certificate of the paper's design reaches within one degree of
the destabilising rotation of the complex-gain oracle and re-checks on matrices built anew; a changed entry or
another design fails; the search finds a rotation below that bound, its mirror image certified too; nothing at
an unstable frozen mode; laws without a dwell time refused."""
from dataclasses import replace

import numpy as np
import pytest

from repswitch.jacobian.complexgain import destabilising_rotation
from repswitch.jacobian.dwell import dwell_rotation, frozen_dwell
from repswitch.jacobian.stored import load_rotation_certificates, recheck_rotation_certificates
from repswitch.jacobian.uncertainty import rotation
from repswitch.robustness.certificate import CERTIFIED, NOT_CERTIFIED
from repswitch.switching import SwitchingLaw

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


def test_search_finds_a_rotation_below_the_destabilising_one(design7):
    search = dwell_rotation(design7, tol_deg=4.0, form="gc")
    bound = destabilising_rotation(design7)
    assert search.theta_unstable == bound.theta_unstable
    assert bound.theta_unstable - np.radians(8.0) < search.theta < bound.theta_unstable
    cert = search.certificate
    assert cert.verdict == CERTIFIED and cert.rechecked_margin > 0 and cert.dwell == 7
    assert np.allclose(cert.M, rotation(search.theta))
    assert frozen_dwell(design7, rotation(-search.theta), form="gc").certified     # similar by diag(1, -1)


def test_unstable_frozen_mode_and_laws_without_dwell(design7):
    bound = destabilising_rotation(design7)
    cert = frozen_dwell(design7, rotation(bound.theta_unstable + np.radians(0.2)))
    assert cert.verdict == NOT_CERTIFIED and "unstable" in cert.result.message
    with pytest.raises(ValueError, match="hold='period'"):
        frozen_dwell(replace(design7, switching=SwitchingLaw(1.0, "level")), np.eye(2))
    with pytest.raises(ValueError, match="law must be 'common'|identical axis"):
        frozen_dwell((design7, replace(design7, C=2.0)), np.eye(2))
