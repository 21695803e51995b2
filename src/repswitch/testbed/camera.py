"""The endoscope's camera and feature tracker: latency, quantisation, noise, dropped frames.

Frame ``k`` is exposed at ``t_k = k Ts`` and delivered ``latency`` frames later
(the ``z^-3`` of §III-A).  The tracker returns the feature position plus white
Gaussian detection noise, rounded to the pixel grid; a dropped frame repeats the
last delivered value.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import check_finite, check_int

__all__ = ["Camera"]


@dataclass(frozen=True)
class Camera:
    """Measurement model of the image feature.

    Parameters
    ----------
    latency : int
        Image acquisition and processing delay, frames (paper: 3).
    pixel_size : float
        Quantisation step of the tracker's output, px (0 disables quantisation).
    noise_std : float
        Standard deviation of the detection noise, px.
    drop_rate : float
        Probability that a frame is lost (its value is held), in ``[0, 0.5]``.
    """

    latency: int = 3
    pixel_size: float = 1.0
    noise_std: float = 0.5
    drop_rate: float = 0.01

    def __post_init__(self):
        check_int(self.latency, "camera_latency", minimum=0)
        for name in ("pixel_size", "noise_std"):
            if check_finite(getattr(self, name), name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not 0.0 <= check_finite(self.drop_rate, "drop_rate") <= 0.5:
            raise ValueError(f"drop_rate must lie in [0, 0.5], got {self.drop_rate}")

    @property
    def equivalent_noise_std(self) -> float:
        """Standard deviation of noise plus quantisation error (uniform, ``step^2 / 12``), px."""
        return float(np.hypot(self.noise_std, self.pixel_size / np.sqrt(12.0)))

    def draws(self, n: int, rng: np.random.Generator):
        """Noise ``(n, 2)`` (px) and the mask of dropped frames ``(n,)`` for ``n`` frames."""
        noise = rng.normal(0.0, 1.0, (n, 2)) * self.noise_std
        dropped = rng.random(n) < self.drop_rate
        return noise, dropped

    def measure(self, exposed, noise, dropped: bool, last):
        """Delivered measurement (px) of the exposed feature position ``exposed`` (px, 2 axes)."""
        if dropped and last is not None:
            return last
        y = np.asarray(exposed, dtype=float) + noise
        if self.pixel_size > 0:
            y = np.round(y / self.pixel_size) * self.pixel_size
        return y
