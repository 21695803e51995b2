"""The emulated test bed: determinism, an exact reduction to the control model, its imperfections."""
import filecmp

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.cli import main
from repswitch.replay import replay
from repswitch.testbed import Camera, DeviceMotion, Experiment, HumanBreathing, Push, TestBed, run_experiment
from repswitch.testbed.robot import JointDrives, coupling
from repswitch.io.paths import data_dir

IDEAL_CAMERA = Camera(latency=3, pixel_size=0.0, noise_std=0.0, drop_rate=0.0)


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
def test_ideal_test_bed_is_the_control_model(gains):
    """No coupling, instantaneous drives, ideal camera: each axis is (1 + delta) Ts z^-4/(1 - z^-1)."""
    J_est = np.array([[500.0, 0.0], [0.0, 400.0]])
    bed = TestBed(jacobian_true=np.diag(gains) @ J_est, jacobian_estimate=J_est, actuator_time_constant=1e-12,
                  joint_velocity_limit=1e9, camera=IDEAL_CAMERA)
    exp = short("feedback", duration=25.0)
    rec = run_experiment(bed, exp)
    for a, ax in enumerate("xy"):
        ref = replay(rec.columns[f"d_{ax}"], 0.04, "feedback", ControllerDesign.for_recording(5.0, 0.04), t_on=5.0,
                     delta=gains[a] - 1.0, reference=rec.columns[f"r_{ax}"])
        np.testing.assert_allclose(rec.columns[f"y_{ax}"], ref.y, atol=1e-6)
        np.testing.assert_allclose(rec.columns[f"u_{ax}"], ref.u, atol=1e-5)


def test_camera_noise_quantisation_and_drops_in_open_loop():
    bed = TestBed(camera=Camera(noise_std=0.8, pixel_size=1.0, drop_rate=0.1), seed=11)
    rec = run_experiment(bed, Experiment("ol", None, duration=400.0))
    y, d = rec.columns["y_y"], rec.columns["d_y"]
    assert np.all(y == np.round(y))  # whole pixels
    fresh = np.diff(y, prepend=np.nan) != 0  # held frames repeat the last value
    err = (y - d)[fresh]
    assert np.std(err) == pytest.approx(np.hypot(0.8, 1 / np.sqrt(12)), rel=0.05)
    assert rec.metadata["dropped_frames"] / y.size == pytest.approx(0.1, abs=0.015)


def test_camera_latency_delays_the_target_by_three_frames():
    rec = run_experiment(TestBed(camera=IDEAL_CAMERA), Experiment("ol", None, duration=10.0))
    t = rec.columns["t"]
    np.testing.assert_allclose(rec.columns["y_y"][3:], DeviceMotion()(t[:-3])[:, 1], atol=1e-12)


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


def test_push_is_a_held_minimum_jerk_movement():
    p = Push(2.0, (10.0, -40.0), duration=0.5)
    t = np.array([0.0, 2.0, 2.25, 2.5, 9.0])
    np.testing.assert_allclose(p(t), [[0, 0], [0, 0], [5, -20], [10, -40], [10, -40]], atol=1e-12)
    tt = np.linspace(1.9, 2.6, 7001)
    v = np.gradient(p(tt)[:, 1], tt)
    assert abs(v[np.argmin(abs(tt - 2.0))]) < 1e-3 and abs(v[np.argmin(abs(tt - 2.5))]) < 1e-3
    assert np.max(np.abs(v)) == pytest.approx(1.875 * 40 / 0.5, rel=1e-3)  # 15/8 of the mean speed


def test_human_breathing_without_variability_is_the_device_and_varies_as_asked():
    t = np.arange(0, 30, 0.04)
    np.testing.assert_allclose(HumanBreathing(period_cv=0, amplitude_cv=0)(t), DeviceMotion()(t), atol=1e-9)
    h = HumanBreathing(period_cv=0.1, amplitude_cv=0.0, seed=2)
    _, periods, gains = h.cycles(5000.0)
    assert np.std(periods) / np.mean(periods) == pytest.approx(0.1, rel=0.1)
    assert np.all(gains == 1.0)
    np.testing.assert_array_equal(h.cycles(50.0)[1], periods[: h.cycles(50.0)[1].size])  # duration-independent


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


def test_record_traces_reproduces_data_bit_for_bit(tmp_path):
    assert main(["record-traces", "--out", str(tmp_path)]) == 0
    regenerated = (tmp_path / "MANIFEST").read_text().splitlines()
    names = [line.split()[1] for line in regenerated]
    assert len(names) == 10                                   # 5 traces, CSV + JSON each
    match, mismatch, errors = filecmp.cmpfiles(data_dir(), tmp_path, names, shallow=False)
    assert mismatch == [] and errors == [] and len(match) == len(names)
    # data/MANIFEST lists the same digests for these files (and also the real recordings)
    listed = set((data_dir() / "MANIFEST").read_text().splitlines())
    assert set(regenerated) <= listed
