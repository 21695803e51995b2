"""Fixtures of the test-bed tests."""
import pytest

from repswitch.testbed import Camera


@pytest.fixture
def ideal_camera():
    """A camera with the test bed's latency of three frames and nothing else: no quantisation, no noise, no drops."""
    return Camera(latency=3, pixel_size=0.0, noise_std=0.0, drop_rate=0.0)
