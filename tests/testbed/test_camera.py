"""The emulated camera (:mod:`repswitch.testbed.camera`): noise, pixel quantisation and dropped frames in
open loop, and a latency of three frames."""
import numpy as np
import pytest

from repswitch.testbed import Camera, DeviceMotion, Experiment, TestBed, run_experiment


def test_camera_noise_quantisation_and_drops_in_open_loop():
    bed = TestBed(camera=Camera(noise_std=0.8, pixel_size=1.0, drop_rate=0.1), seed=11)
    rec = run_experiment(bed, Experiment("ol", None, duration=400.0))
    y, d = rec.columns["y_y"], rec.columns["d_y"]
    assert np.all(y == np.round(y))  # whole pixels
    fresh = np.diff(y, prepend=np.nan) != 0  # held frames repeat the last value
    err = (y - d)[fresh]
    assert np.std(err) == pytest.approx(np.hypot(0.8, 1 / np.sqrt(12)), rel=0.05)
    assert rec.metadata["dropped_frames"] / y.size == pytest.approx(0.1, abs=0.015)


def test_camera_latency_delays_the_target_by_three_frames(ideal_camera):
    rec = run_experiment(TestBed(camera=ideal_camera), Experiment("ol", None, duration=10.0))
    t = rec.columns["t"]
    np.testing.assert_allclose(rec.columns["y_y"][3:], DeviceMotion()(t[:-3])[:, 1], atol=1e-12)
