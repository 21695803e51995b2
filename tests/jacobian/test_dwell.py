"""The dwell certificates at one constant Jacobian error (:mod:`repswitch.jacobian.dwell`): the search finds a
rotation below the destabilising one of the complex-gain oracle, its mirror image certified too; nothing at an
unstable frozen mode; laws without a dwell time refused."""
from dataclasses import replace

import numpy as np
import pytest

from repswitch.jacobian.complexgain import destabilising_rotation
from repswitch.jacobian.dwell import dwell_rotation, frozen_dwell
from repswitch.jacobian.uncertainty import rotation
from repswitch.robustness.certificate import CERTIFIED, NOT_CERTIFIED
from repswitch.switching import SwitchingLaw


@pytest.mark.slow
def test_search_finds_a_rotation_below_the_destabilising_one(design7):
    search = dwell_rotation(design7, s=1.2, tol_deg=4.0, form="gc")
    bound = destabilising_rotation(design7, 1.2)
    assert search.theta_unstable == bound.theta_unstable and search.s == 1.2
    assert bound.theta_unstable - np.radians(8.0) < search.theta < bound.theta_unstable
    cert = search.certificate
    assert cert.verdict == CERTIFIED and cert.rechecked_margin > 0 and cert.dwell == 7
    assert np.allclose(cert.M, rotation(search.theta, 1.2))
    assert frozen_dwell(design7, rotation(-search.theta, 1.2), form="gc").certified     # similar by diag(1, -1)


def test_unstable_frozen_mode_and_laws_without_dwell(design7):
    bound = destabilising_rotation(design7)
    cert = frozen_dwell(design7, rotation(bound.theta_unstable + np.radians(0.2)))
    assert cert.verdict == NOT_CERTIFIED and "unstable" in cert.result.message
    with pytest.raises(ValueError, match="hold='period'"):
        frozen_dwell(replace(design7, switching=SwitchingLaw(1.0, "level")), np.eye(2))
    with pytest.raises(ValueError, match="law must be 'common'|identical axis"):
        frozen_dwell((design7, replace(design7, C=2.0)), np.eye(2))
