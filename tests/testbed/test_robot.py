"""The emulated robot (:mod:`repswitch.testbed.robot`): joint drives integrate exactly and saturate, the
coupling of the true and estimated Jacobians (12)-(13) gives each image axis its gain error."""
import numpy as np

from repswitch.testbed import TestBed
from repswitch.testbed.robot import JointDrives, coupling


def test_joint_drives_integrate_exactly_and_saturate():
    drives = JointDrives(tau=0.05, v_max=0.6)
    q = drives.advance(np.array([0.3, -5.0]), 0.04)
    w = np.array([0.3, -0.6])  # the second reference is saturated
    np.testing.assert_allclose(q, w * 0.04 - w * 0.05 * (1 - np.exp(-0.8)), rtol=1e-12)
    for _ in range(100):
        drives.advance(np.array([10.0, -10.0]), 0.04)
    np.testing.assert_allclose(drives.v, [0.6, -0.6], rtol=1e-9)


def test_coupling_gives_each_axis_its_delta():
    J_est = np.array([[520.0, 0.0], [0.0, 480.0]])
    c = coupling(np.array([[572.0, 24.0], [0.0, 432.0]]), J_est)
    np.testing.assert_allclose(c["delta"], [0.1, -0.1])
    np.testing.assert_allclose(c["cross_coupling"], [0.05, 0.0])
    d = TestBed().describe()
    assert d["camera_latency_frames"] == 3 and d["Ts_s"] == 0.04
