"""Emulated laboratory test bed of Fig. 13: robotized endoscope, camera, moving organ model.

Deliberately richer than the control model ``Ts z^-4 / (1 - z^-1)`` of §III-A: two image
axes coupled by the true Jacobian and decoupled by an estimate (12)-(13), joint drives
with limited bandwidth and velocity saturation, a camera with latency, pixel quantisation,
detection noise and dropped frames, and a target moved by a motorized device (or a
breathing human) and pushed by hand.

Modules: :mod:`.motion` (target motion), :mod:`.robot` (actuation and Jacobians),
:mod:`.camera` (measurement), :mod:`.experiment` (the closed loop, frame by frame),
:mod:`.fig13` (the paper's three experiments and the open-loop recordings of ``data/``),
:mod:`.analysis` (Fig. 13's numbers, the imperfection study, the breathing-variability sweep).
"""
from .camera import Camera
from .experiment import AXES, EMULATOR_VERSION, Experiment, Recording, TestBed, run_experiment
from .motion import DeviceMotion, HumanBreathing, Push, TargetMotion, breathing_shape

__all__ = ["EMULATOR_VERSION", "AXES", "Camera", "TestBed", "Experiment", "Recording", "run_experiment",
           "DeviceMotion", "HumanBreathing", "Push", "TargetMotion", "breathing_shape"]
