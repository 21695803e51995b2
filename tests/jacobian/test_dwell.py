"""The dwell certificate at one constant Jacobian error (:mod:`repswitch.jacobian.dwell`): a rotation
one degree inside the destabilising one certified under the common law's dwell times, re-checked on the
words of matrices built anew; nothing at an unstable frozen mode; laws without a dwell time refused."""
from dataclasses import replace

import numpy as np
import pytest

from repswitch.jacobian.complexgain import destabilising_rotation
from repswitch.jacobian.dwell import frozen_dwell
from repswitch.jacobian.uncertainty import rotation
from repswitch.robustness.certificate import CERTIFIED, NOT_CERTIFIED
from repswitch.switching import SwitchingLaw


@pytest.mark.slow
def test_a_constant_rotation_near_the_destabilising_one(design7):
    bound = destabilising_rotation(design7)
    theta = bound.theta_unstable - np.radians(1.0)
    cert = frozen_dwell(design7, rotation(theta))
    assert cert.verdict == CERTIFIED and cert.rechecked_margin > 0 and cert.dwell == 7
    mirrored = frozen_dwell(design7, rotation(-theta))             # similar by diag(1, -1)
    assert mirrored.certified


def test_unstable_frozen_mode_and_laws_without_dwell(design7):
    bound = destabilising_rotation(design7)
    cert = frozen_dwell(design7, rotation(bound.theta_unstable + np.radians(0.2)))
    assert cert.verdict == NOT_CERTIFIED and "unstable" in cert.result.message
    with pytest.raises(ValueError, match="hold='period'"):
        frozen_dwell(replace(design7, switching=SwitchingLaw(1.0, "level")), np.eye(2))
    with pytest.raises(ValueError, match="law must be 'common'|identical axis"):
        frozen_dwell((design7, replace(design7, C=2.0)), np.eye(2))
