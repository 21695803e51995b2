"""Emulated laboratory test bed of Fig. 13: robotized endoscope, camera, moving organ model.

Deliberately richer than the control model ``Ts z^-4 / (1 - z^-1)`` of §III-A: two image
axes coupled by the true Jacobian and decoupled by an estimate (12)-(13), joint drives
with limited bandwidth and velocity saturation, a camera with latency, pixel quantisation,
detection noise and dropped frames, and a target moved by a motorized device (or a
breathing human) and pushed by hand.

Modules: :mod:`.motion` (target motion), :mod:`.robot` (actuation and Jacobians),
:mod:`.camera` (measurement), :mod:`.experiment` (the closed loop, frame by frame),
:mod:`.fig13` (the paper's three experiments and the open-loop recording).
"""
#: Version of the emulator; bump it whenever a change alters any recorded sample.
EMULATOR_VERSION = "1.0.0"

from .camera import Camera  # noqa: E402
from .experiment import AXES, Experiment, Recording, TestBed, run_experiment  # noqa: E402
from .motion import DeviceMotion, HumanBreathing, Push, TargetMotion, breathing_shape  # noqa: E402

__all__ = ["EMULATOR_VERSION", "AXES", "Camera", "TestBed", "Experiment", "Recording", "run_experiment",
           "DeviceMotion", "HumanBreathing", "Push", "TargetMotion", "breathing_shape"]
