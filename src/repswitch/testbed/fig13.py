"""The paper's test-bed experiments (Fig. 13) on the emulator, and the recorded traces of ``data/``.

Timings are the paper's (Fig. 13 caption): (a) PRC alone, on at 7 s, reference steps at
54 s and 92 s, push at 134 s; (b) feedback without switching, on at 7 s, steps at 52 s
and 80 s, push at 108 s; (c) switching, on at 8 s, steps at 64 s and 87 s, push at
118 s.  Not given by the paper and chosen here: the step sizes (40 px, 60 px on x, y,
then back), the breathing amplitude (30 px, 90 px peak to peak), the push (mostly along
y, 0.3 s minimum-jerk movement; its size sets the first overshoot, chosen so that the
overshoot is of the paper's order: 80 px in (b), 120 px in (c)) and each recording's
length (the push plus 25 s, five periods).
"""
from __future__ import annotations

from pathlib import Path

from .._validate import check_choice
from ..io.traces import save_trace, write_manifest
from .experiment import AXES, EMULATOR_VERSION, Experiment, TestBed, run_experiment
from .motion import DeviceMotion, HumanBreathing, Push

__all__ = ["PAPER_TIMINGS", "EXPERIMENTS", "SEEDS", "fig13_experiment", "record", "column_units"]

#: (t_on, first step, second step, push) in s, Fig. 13 (a), (b), (c).
PAPER_TIMINGS = {"prc": (7.0, 54.0, 92.0, 134.0), "feedback": (7.0, 52.0, 80.0, 108.0),
                 "switching": (8.0, 64.0, 87.0, 118.0)}
#: Push sizes (px on x, y), chosen for overshoots of the paper's order (see module docstring).
PUSHES = {"prc": (10.0, 100.0), "feedback": (10.0, 85.0), "switching": (15.0, 125.0)}
STEP = (40.0, 60.0)
#: Seed of the camera (noise, dropped frames) of each recording.
SEEDS = {"fig13a_prc": 1, "fig13b_feedback": 2, "fig13c_switching": 3, "open_loop_device": 4, "open_loop_human": 5}
#: Human breathing of the second open-loop recording.
HUMAN = HumanBreathing(period_cv=0.05, amplitude_cv=0.08, seed=6)


def fig13_experiment(scheme: str, breathing=None, push_scale: float = 1.0) -> Experiment:
    """Experiment (a), (b) or (c) of Fig. 13 for ``scheme`` in ``{"prc", "feedback", "switching"}``."""
    check_choice(scheme, "scheme", PAPER_TIMINGS)
    t_on, s1, s2, push = PAPER_TIMINGS[scheme]
    amp = tuple(push_scale * a for a in PUSHES[scheme])
    return Experiment(f"fig13_{scheme}", scheme, duration=push + 25.0, t_on=t_on,
                      reference_steps=((s1, STEP), (s2, tuple(-a for a in STEP))),
                      breathing=breathing if breathing is not None else DeviceMotion(),
                      pushes=(Push(push, amp),))


#: Name of each recording in ``data/`` and its experiment.
EXPERIMENTS = {
    "fig13a_prc": fig13_experiment("prc"),
    "fig13b_feedback": fig13_experiment("feedback"),
    "fig13c_switching": fig13_experiment("switching"),
    "open_loop_device": Experiment("open_loop_device", None, duration=60.0),
    "open_loop_human": Experiment("open_loop_human", None, duration=60.0, breathing=HUMAN),
}

_UNITS = {"t": "s", "r": "px", "d": "px", "y": "px", "yth": "px", "yhat": "px", "e": "px", "u": "px/s",
          "uref": "px/s", "uc": "px/s", "ur": "px/s", "url": "px/s", "detector": "px*sample", "switch": "1"}


def column_units(names) -> dict:
    """Unit of each column ``<signal>_<axis>`` (and ``t``)."""
    return {n: _UNITS[n if n == "t" else n.rsplit("_", 1)[0]] for n in names}


def _description(name: str, exp: Experiment) -> str:
    if exp.scheme is None:
        kind = "human-like breathing" if isinstance(exp.breathing, HumanBreathing) else "the motorized device"
        return f"Open-loop recording (robot still) of the target moved by {kind}."
    return (f"Fig. 13-like experiment with the {exp.scheme} scheme on the emulated test bed: PRC on at "
            f"{exp.t_on:g} s, reference steps at {exp.reference_steps[0][0]:g} s and {exp.reference_steps[1][0]:g} s, "
            f"manual push at {exp.pushes[0].time:g} s.")


def record(out_dir, names=None) -> list[Path]:
    """Run the recordings ``names`` (default: all of :data:`EXPERIMENTS`) into ``out_dir``, with a MANIFEST.

    Deterministic: the same files byte for byte on every run (``make data``).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = list(EXPERIMENTS) if names is None else list(names)
    written = []
    for name in names:
        check_choice(name, "recording", EXPERIMENTS)
        exp = EXPERIMENTS[name]
        rec = run_experiment(TestBed(seed=SEEDS[name]), exp)
        meta = dict(rec.metadata, synthetic=True, description=_description(name, exp), time_column="t",
                    primary_column="y_y", period_s=exp.breathing.period, axes=list(AXES),
                    regenerate="repswitch record-traces --out data  (or: make data)",
                    generator=f"repswitch.testbed {EMULATOR_VERSION}")
        written += save_trace(out_dir / f"{name}.csv", rec.columns, column_units(rec.columns), meta)
    written.append(write_manifest(out_dir, [p.name for p in written]))
    return written
