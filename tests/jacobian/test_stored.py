"""The stored dwell certificates of a constant rotation (:mod:`repswitch.jacobian.stored`): those of the paper's
design reach within one degree of the destabilising rotation of the complex-gain oracle and re-check on matrices
built anew; a changed entry, a rotation beyond the bound or another design fails."""
from dataclasses import replace

import numpy as np
import pytest

from repswitch.jacobian.complexgain import destabilising_rotation
from repswitch.jacobian.stored import load_rotation_certificates, recheck_rotation_certificates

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
