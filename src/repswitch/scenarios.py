"""Simulation scenarios: time grid, reference, output disturbance, PRC activation.

The paper's figures give the timings (§II, §IV) but not the
disturbance's amplitude or shape nor the step sizes.  Those are parameters with
documented defaults, in pixels:

* the breathing-like periodic disturbance is Lujan's respiratory model
  ``d_p(t) = A cos^(2n)(pi t / T)`` with ``A = 100 px``, ``n = 2``, ``T = 5 s``:
  non-sinusoidal, with a longer dwell at exhale, as the motorized device and real
  breathing produce;
* reference steps of ``50 px`` (the surgeon's command) and an output step
  disturbance of ``50 px`` (the tool pushing the tissue and holding).
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import numpy as np

from ._validate import check_choice, check_finite, check_int, check_positive
from .plants import ENDOSCOPE_TS

__all__ = ["Scenario", "breathing", "get_scenario", "SCENARIOS"]


def breathing(t, period: float, amplitude: float = 100.0, n: int = 2, phase: float = 0.0):
    """Lujan's breathing model ``amplitude * cos^(2n)(pi (t - phase) / period)`` in pixels."""
    return amplitude * np.cos(np.pi * (np.asarray(t, dtype=float) - phase) / period) ** (2 * n)


@dataclass(frozen=True)
class Scenario:
    """A simulation setting on the sampling grid ``t_k = k Ts``.

    Parameters
    ----------
    name : str
    Ts : float
        Sampling period in s.
    duration : float
        Length of the run in s (``round(duration / Ts) + 1`` samples from 0).
    period : float
        Period ``T`` of the periodic disturbance in s; must be a whole number of samples.
    t_on : float
        Activation time of the PRC in s (the PRC neither acts nor learns before it).
    reference_steps, disturbance_steps : tuple of (time s, amplitude px)
        Steps added to the reference ``R`` and to the output disturbance ``D``.
    amplitude : float
        Amplitude of the breathing disturbance in px; ``shape_n`` its exponent ``n``.
    noise_std : float
        Standard deviation (px) of white measurement noise added to ``Yd`` (seeded).
    seed : int
        Seed of the noise generator.
    """

    name: str
    Ts: float = ENDOSCOPE_TS
    duration: float = 100.0
    period: float = 5.0
    t_on: float = 5.0
    reference_steps: tuple = ()
    disturbance_steps: tuple = ()
    amplitude: float = 100.0
    shape_n: int = 2
    noise_std: float = 0.0
    seed: int = 0
    description: str = field(default="", compare=False)

    def __post_init__(self):
        check_positive(self.Ts, "Ts")
        check_positive(self.duration, "duration")
        check_positive(self.period, "period")
        check_finite(self.t_on, "t_on")
        check_finite(self.amplitude, "amplitude")
        check_int(self.shape_n, "shape_n", minimum=1)
        check_int(self.seed, "seed", minimum=0)
        if check_finite(self.noise_std, "noise_std") < 0:
            raise ValueError(f"noise_std must be finite and >= 0, got {self.noise_std}")
        n = self.period / self.Ts
        if abs(n - round(n)) > 1e-9 * max(1.0, n):
            raise ValueError(
                f"period must be a whole number of samples: period / Ts = {self.period} / {self.Ts} "
                f"= {n:.6g} is not an integer"
            )
        for label, steps in (("reference_steps", self.reference_steps),
                             ("disturbance_steps", self.disturbance_steps)):
            for step in steps:
                try:
                    if isinstance(step, (str, bytes)) or len(step) != 2:
                        raise ValueError
                    for value in step:
                        check_finite(value, label)
                except (TypeError, ValueError):
                    raise ValueError(f"{label} must be (time, amplitude) pairs of finite numbers, "
                                     f"got {step!r}") from None

    @property
    def N(self) -> int:
        """Samples per period, ``N = T / Ts``."""
        return int(round(self.period / self.Ts))

    @property
    def t(self) -> np.ndarray:
        """Sampling instants in s."""
        return np.arange(int(round(self.duration / self.Ts)) + 1) * self.Ts

    @property
    def k_on(self) -> int:
        """Sample index at which the PRC is activated."""
        return int(round(self.t_on / self.Ts))

    def _steps(self, steps) -> np.ndarray:
        t = self.t
        out = np.zeros_like(t)
        for t0, a in steps:
            out += a * (t >= t0 - 1e-9 * self.Ts)
        return out

    def reference(self) -> np.ndarray:
        """Reference ``R`` (px)."""
        return self._steps(self.reference_steps)

    def periodic_disturbance(self) -> np.ndarray:
        """Periodic part of the output disturbance (px)."""
        return breathing(self.t, self.period, self.amplitude, self.shape_n)

    def disturbance(self) -> np.ndarray:
        """Output disturbance ``D`` = periodic part + steps (px)."""
        return self.periodic_disturbance() + self._steps(self.disturbance_steps)

    def noise(self) -> np.ndarray:
        """Seeded white measurement noise (px)."""
        if self.noise_std == 0:
            return np.zeros_like(self.t)
        return np.random.default_rng(self.seed).normal(0.0, self.noise_std, self.t.size)

    def with_(self, **changes) -> "Scenario":
        """A copy with some fields changed (validated again); a keyword that is not a field is refused."""
        allowed = [f.name for f in fields(self)]
        unknown = [key for key in changes if key not in allowed]
        if unknown:
            raise ValueError(f"{', '.join(unknown)}: not a field of a Scenario; the fields are {', '.join(allowed)}")
        return replace(self, **changes)


#: The paper's simulation settings (timings from the figure captions).
SCENARIOS = {
    "fig2": Scenario(
        "fig2", duration=100.0, t_on=5.0, reference_steps=((50.0, 50.0),), disturbance_steps=((80.0, 50.0),),
        description="PRC alone (Fig. 2): on at 5 s, reference step at 50 s, output step at 80 s",
    ),
    "fig5": Scenario(
        "fig5", duration=100.0, t_on=5.0, reference_steps=((40.0, 50.0),), disturbance_steps=((60.0, 50.0),),
        description="feedforward + feedback (Fig. 5): on at 5 s, reference step at 40 s, output step at 60 s",
    ),
    "fig11": Scenario(
        "fig11", duration=100.0, t_on=5.0, reference_steps=((40.0, 50.0),), disturbance_steps=((60.0, 50.0),),
        description="switching law, delta = 0 (Fig. 11); timings of Fig. 5 (the paper gives only t_on = 5 s)",
    ),
    "fig12": Scenario(
        "fig12", duration=100.0, t_on=5.0, reference_steps=((40.0, 50.0),), disturbance_steps=((60.0, 50.0),),
        description="switching law, delta = 0.3 (Fig. 12); timings of Fig. 5 (the paper gives only t_on = 5 s)",
    ),
}


def get_scenario(name: str, **changes) -> Scenario:
    """A named scenario (``fig2``, ``fig5``, ``fig11``, ``fig12``), optionally modified."""
    check_choice(name, "scenario", SCENARIOS)
    return SCENARIOS[name].with_(**changes) if changes else SCENARIOS[name]
