"""The emulated test bed's closed loop (:mod:`repswitch.testbed.experiment`): the same seed gives the same
run, another seed other noise; the ideal test bed is the control model ``(1 + delta) Ts z^-4/(1 - z^-1)``;
bad parameters of the test bed and its parts are named."""
import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.replay import replay
from repswitch.testbed import Camera, DeviceMotion, Experiment, HumanBreathing, Push, TestBed, run_experiment


def short(scheme="switching", **kw):
    return Experiment("short", scheme, duration=kw.pop("duration", 30.0), t_on=5.0,
                      reference_steps=((12.0, (20.0, -30.0)),), pushes=(Push(21.0, (5.0, 40.0)),), **kw)


def test_same_seed_same_run_other_seed_other_noise():
    a = run_experiment(TestBed(seed=3), short())
    b = run_experiment(TestBed(seed=3), short())
    c = run_experiment(TestBed(seed=4), short())
    for name in a.columns:
        np.testing.assert_array_equal(a.columns[name], b.columns[name])
    assert np.any(a.columns["y_y"] != c.columns["y_y"])
    np.testing.assert_array_equal(a.columns["d_y"], c.columns["d_y"])  # the target does not depend on the seed


@pytest.mark.parametrize("gains", [(1.0, 1.0), (1.25, 0.8)])
def test_ideal_test_bed_is_the_control_model(ideal_camera, gains):
    """No coupling, instantaneous drives, ideal camera: each axis is (1 + delta) Ts z^-4/(1 - z^-1)."""
    J_est = np.array([[500.0, 0.0], [0.0, 400.0]])
    bed = TestBed(jacobian_true=np.diag(gains) @ J_est, jacobian_estimate=J_est, actuator_time_constant=1e-12,
                  joint_velocity_limit=1e9, camera=ideal_camera)
    exp = short("feedback", duration=25.0)
    rec = run_experiment(bed, exp)
    for a, ax in enumerate("xy"):
        ref = replay(rec.columns[f"d_{ax}"], 0.04, "feedback", ControllerDesign.for_recording(5.0, 0.04), t_on=5.0,
                     delta=gains[a] - 1.0, reference=rec.columns[f"r_{ax}"])
        np.testing.assert_allclose(rec.columns[f"y_{ax}"], ref.y, atol=1e-6)
        np.testing.assert_allclose(rec.columns[f"u_{ax}"], ref.u, atol=1e-5)


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="asymmetry"):
        DeviceMotion(asymmetry=1.5)
    with pytest.raises(ValueError, match="drop_rate"):
        Camera(drop_rate=0.9)
    with pytest.raises(ValueError, match="jacobian_estimate must be invertible"):
        TestBed(jacobian_estimate=((1.0, 2.0), (2.0, 4.0)))
    with pytest.raises(ValueError, match="period_cv"):
        HumanBreathing(period_cv=0.5)
    with pytest.raises(ValueError, match="scheme"):
        Experiment("x", "pid", duration=1.0)
