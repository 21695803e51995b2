"""Measures of the Fig. 13 experiments, the imperfection study and the breathing-variability sweep.

Works on recorded traces (:class:`repswitch.io.traces.Trace` with the emulator's sidecar)
and on fresh runs of the emulator, through :mod:`repswitch.metrics`.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import metrics
from .camera import Camera
from .experiment import Experiment, TestBed, run_experiment
from .motion import DeviceMotion, HumanBreathing

__all__ = ["events", "summarize", "summarize_recording", "imperfection_beds", "device",
           "run_and_summarize", "imperfection_study",
           "variability_run", "variability_sweep", "markdown_table"]


def events(meta: dict) -> dict:
    """PRC activation, reference steps and pushes (s) from an emulator sidecar's ``experiment``."""
    exp = meta["experiment"]
    return {"t_on": exp["t_on_s"], "steps": [s[0] for s in exp["reference_steps_s_px"]],
            "pushes": [p["time"] for p in exp["pushes_s_px"]], "period": meta.get("period_s", 5.0)}


def summarize(t, error, switch, ev: dict, tol: float = 5.0) -> dict:
    """Fig. 13's numbers for one axis: push overshoot, error in the following periods, residual, timings.

    ``peaks_after_push_px`` (``rms_after_push_px``) are the peaks (RMS) in the periods
    ``[t_push + i T, t_push + (i+1) T)``: the first is the overshoot, the second holds the
    repetition of Fig. 5 / 13(b).
    ``one_period_later_px`` is the peak over ``[t_push + T + 1 s, t_push + 2 T)``: what is left
    once the PRC's correction, one period after the push, has been applied (the figure of
    merit of the PRC alone, whose error lasts a whole period).

    Parameters
    ----------
    t, error, switch : arrays
        Time (s), image error ``Yd - R`` (px) and switch state of one axis.
    ev : dict
        ``t_on``, ``steps`` (two reference steps), ``pushes`` (one push), ``period`` in s.
    tol : float
        Error band (px) of the convergence time after activation.
    """
    T, t_on, s1, t_push = ev["period"], ev["t_on"], ev["steps"][0], ev["pushes"][0]
    after = metrics.period_peaks(t, error, t_push, T)
    return {
        "overshoot_px": metrics.push_overshoot(t, error, t_push, T),
        "next_period_peak_px": float(after[1]),
        "max_next_periods_px": float(after[1:].max()),
        "one_period_later_px": metrics.peak(t, error, t_push + T + 1.0, t_push + 2 * T),
        "peaks_after_push_px": after.tolist(),
        "rms_after_push_px": metrics.period_rms(t, error, t_push, T).tolist(),
        "residual_rms_px": metrics.residual_rms(t, error, t_push - 3 * T, t_push),
        "convergence_time_s": metrics.convergence_time(t, error, t_on, tol, s1),
        "switch_closings_s": metrics.switch_closings(t, switch).tolist(),
    }


def summarize_recording(trace, axis: str = "y", tol: float = 5.0) -> dict:
    """:func:`summarize` for one axis of a recorded trace, plus the rise time of the first reference step."""
    ev = events(trace.metadata)
    t, r = trace.t, trace[f"r_{axis}"]
    err = trace[f"y_{axis}"] - r
    out = summarize(t, err, trace[f"switch_{axis}"], ev, tol)
    k = int(np.searchsorted(t, ev["steps"][0]))
    out["rise_time_s"] = metrics.rise_time(t, trace[f"y_{axis}"], ev["steps"][0], r[k - 1], r[k])
    return out


def imperfection_beds(full: TestBed = TestBed()) -> dict:
    """``name -> (TestBed, period of the device in s)``: the control model plus one imperfection each.

    In order: the control model (exact decoupling, instantaneous unsaturated drives, ideal
    camera with the 3-frame latency, T = N Ts), then the Jacobian error and coupling, the
    drive lag and saturation, quantisation, detection noise, dropped frames, a device period
    one frame longer than ``N Ts``, and everything together (``full``).
    """
    ideal_cam = Camera(latency=full.camera.latency, pixel_size=0.0, noise_std=0.0, drop_rate=0.0)
    ideal = replace(full, jacobian_true=full.jacobian_estimate, actuator_time_constant=1e-12,
                    joint_velocity_limit=1e12, camera=ideal_cam)
    cam = full.camera
    return {
        "control model": (ideal, 5.0),
        "Jacobian error and coupling": (replace(ideal, jacobian_true=full.jacobian_true), 5.0),
        "drive lag and saturation": (replace(ideal, actuator_time_constant=full.actuator_time_constant,
                                             joint_velocity_limit=full.joint_velocity_limit), 5.0),
        "quantisation": (replace(ideal, camera=replace(ideal_cam, pixel_size=cam.pixel_size)), 5.0),
        "detection noise": (replace(ideal, camera=replace(ideal_cam, noise_std=cam.noise_std)), 5.0),
        "dropped frames": (replace(ideal, camera=replace(ideal_cam, drop_rate=cam.drop_rate)), 5.0),
        "device period 5.04 s": (ideal, 5.04),
        "all (emulator)": (full, 5.0),
    }


def run_and_summarize(bed: TestBed, exp: Experiment, axis: str = "y") -> dict:
    """Run a Fig. 13-type experiment (two reference steps, one push) and :func:`summarize` one axis."""
    c = run_experiment(bed, exp).columns
    ev = {"t_on": exp.t_on, "steps": [st[0] for st in exp.reference_steps], "pushes": [exp.pushes[0].time],
          "period": exp.N * bed.Ts}
    return summarize(c["t"], c[f"y_{axis}"] - c[f"r_{axis}"], c[f"switch_{axis}"], ev)


def imperfection_study(schemes=("feedback", "switching"), full: TestBed = TestBed()) -> dict:
    """``scheme -> imperfection -> summary``: each Fig. 13 experiment on the beds of :func:`imperfection_beds`.

    The switch threshold is the full emulator's (noise plus quantisation) in every run, so
    that only the test bed changes; the y axis is summarised.
    """
    from .fig13 import fig13_experiment

    sigma = fig13_experiment("switching").controller_design(full).sigma
    return {scheme: {name: run_and_summarize(replace(bed, seed=full.seed),
                                             replace(fig13_experiment(scheme, breathing=device(period)), sigma=sigma))
                     for name, (bed, period) in imperfection_beds(full).items()}
            for scheme in schemes}


def variability_run(period_cv: float, seed: int, scheme: str = "switching", duration: float = 100.0,
                    sigma: float | None = None, bed: TestBed = TestBed()) -> dict:
    """Residual RMS (px), switch closings per minute and fraction of time closed under human breathing.

    No push and no reference step: every closing of the switch is a false switch.
    ``detector_p99`` is the 99th percentile of ``|S|`` (px samples, computed in every
    scheme): the threshold ``sigma`` that this breathing would need for about 1 % of the
    samples to exceed it.

    Both are measured on the y axis from four periods after the activation (7 s) to the end.
    """
    exp = Experiment(f"variability_{period_cv}", scheme, duration, t_on=7.0, sigma=sigma,
                     breathing=HumanBreathing(period_cv=period_cv, amplitude_cv=0.0, seed=seed))
    c = run_experiment(replace(bed, seed=seed), exp).columns
    t0 = exp.t_on + 4 * exp.breathing.period
    err = c["y_y"] - c["r_y"]
    return {"residual_rms_px": metrics.residual_rms(c["t"], err, t0, duration + 1.0),
            "closings_per_min": metrics.closings_per_minute(c["t"], c["switch_y"], t0, duration)
            if scheme == "switching" else 0.0,
            "closed_fraction": metrics.closed_fraction(c["t"], c["switch_y"], t0, duration + 1.0),
            "detector_p99": float(np.percentile(np.abs(c["detector_y"][metrics.window(c["t"], t0, duration + 1.0)]), 99))}


def variability_sweep(period_cvs, seeds, schemes=("feedback", "switching"), duration: float = 100.0) -> dict:
    """``scheme -> {measure: array (n_cv, n_seed)}`` for the measures of :func:`variability_run`."""
    out = {}
    for scheme in schemes:
        runs = [[variability_run(cv, s, scheme, duration) for s in seeds] for cv in period_cvs]
        out[scheme] = {key: np.array([[r[key] for r in row] for row in runs]) for key in runs[0][0]}
    return out


def device(period: float) -> DeviceMotion:
    """The motorized device with another period (s), e.g. a motor not exactly at 5 s."""
    return DeviceMotion(period=period)


def markdown_table(rows, columns, digits: int = 3) -> str:
    """A Markdown table of ``rows`` (dicts) with the given ``columns``; numbers to ``digits`` significant digits."""
    def cell(v):
        return f"{v:.{digits}g}" if isinstance(v, (float, np.floating)) else str(v)
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    return "\n".join(lines + ["| " + " | ".join(cell(r[c]) for c in columns) + " |" for r in rows])
