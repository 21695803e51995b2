"""A design file: a :class:`~repswitch.design.ControllerDesign` for any plant of the paper's scope, as TOML.

The commands ``simulate``, ``certify``, ``lmi-map`` and ``replay`` run on the paper's endoscope axis
unless ``--design FILE`` names such a file (:func:`load_design`); every JSON they write records the
design it was computed for (:func:`design_record`).  The file is read with the standard library's
:mod:`tomllib`, as UTF-8 with or without a byte-order mark.

The schema.  Four tables; ``[plant]`` and ``[design]`` are required, ``[law]`` and ``[scenario]`` optional.
Polynomials are arrays of numbers in ascending powers of ``z^-1``, as in :mod:`repswitch.plants`::

    [plant]                    # the model P̂ = z^-d B(z^-1) / A(z^-1) of eq. (1)
    b = [0.02, 0.015]          # B, b[0] != 0                              (required)
    a = [1.0, -1.6, 0.64]      # A, monic: a[0] = 1                        (required)
    d = 2                      # delay, integer >= 1 samples               (required)
    Ts = 0.01                  # sampling period, s > 0                    (required)

    [design]
    N = 50                     # samples per period (at most MAX_N), or instead:
    # period = 0.5             #   the period in s, a whole number of samples Ts (exactly one of N, period)
    C = 2.0                    # feedback controller: a number, or
    # C = {num = [1.0, -0.9], den = [1.0, -1.0]}   # C(z^-1) = num / den, den[0] != 0
    Cref = 2.0                 # feedforward controller, the same forms
    q = "paper"                # the robustness filter Q: "paper", "unit" or its 2m + 1 taps [..],
                               # or the table [design.q] below (instead of this key)

    [design.q]                 # Q as a table: kind = "paper" | "unit" | "taps" | "designed"
    kind = "designed"          # repswitch.qdesign.design_q on the model, with its options:
    band = 2.0                 #   highest disturbance frequency to pass, Hz   (required)
    margin = 0.5               #   bound of the model error |Δ|                (default 0.5)
    max_learning_gain = 10.0   #   bound of max |P̂^-1 Q|                       (default: none)
    band_error = 0.05          #   allowed |1 - Q| in the band                 (default 0.05)
    max_m = 200                #   longest half-length tried                   (default 200)
                               # (kind = "taps" takes taps = [..]; "paper" and "unit" nothing)

    [law]                      # the switch rule of Fig. 6 (repswitch.switching.SwitchingLaw)
    hold = "event"             # "period" (default), "level" or "event"
    gate = "memory"            # "action" (default, the paper's) or "memory"
    kappa = 4.0                # threshold sigma = kappa std(S) in steady state (default 4), or instead:
    # sigma = 40.0             #   the threshold on |S| itself, px samples (not with kappa)
    noise_std = 1.0            # measurement noise, px, the threshold is designed for (default 1)
    # max_closed = 150         # hold = "event": longest closing, samples >= 1 (default 3 N)
    # reopen_delay = 25        # hold = "event": samples closed after |S| <= sigma in an event, >= 0 (default floor(N / 2))
    # event_level = 5.0        # hold = "event" or gate = "memory": a closing is an event once |S| > event_level sigma, >= 1 (default 5)
    # handover = 5             # gate = "memory": periods after an event at which the event memory is cleared, >= 1 (default 5)

    [scenario]                 # `repswitch simulate` only: fields of repswitch.scenarios.Scenario
    duration = 40.0            # s; also t_on (s), amplitude (px), shape_n, noise_std (px, added to Yd),
    disturbance_steps = [[20.15, 20.0]]   # seed, reference_steps: [[time s, amplitude px], ..]

Left out, ``q``, ``C`` and ``Cref`` take the paper's values (:attr:`ControllerDesign.defaulted
<repswitch.design.ControllerDesign.defaulted>` names them and :func:`design_record` records the
names).  The simulated scenario is the one named on the command line with the plant's ``Ts``, the
period ``N Ts`` and the fields of ``[scenario]``.

Errors.  :class:`DesignFileError` (a ``ValueError``), one line naming the file and the key (``plant.b``,
``design.q.band``, ...): a file that is missing or not TOML, an unknown table or key (the message
lists the known ones), a value of the wrong type or out of range (the allowed values), a required
key left out, and every refusal of the design itself (:class:`~repswitch.design.ControllerDesign`:
a plant out of the paper's scope, ``N`` too small for ``Q`` and the delay, a ``C`` or ``Cref`` that
destabilises the model, ...), attributed to the key it concerns.
"""
from __future__ import annotations

import math
import numbers
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..design import ControllerDesign
from ..filters import ZeroPhaseFIR, paper_q, unit_q
from ..plants import DiscretePlant
from ..qdesign import design_q
from ..scenarios import Scenario
from ..schemes import lti_zinv
from ..switching import DEFAULT_KAPPA, DEFAULT_NOISE_STD, GATES, HOLDS, FixedMode, SwitchingLaw

__all__ = ["DesignFile", "DesignFileError", "load_design", "design_record", "plant_record", "KEYS", "MAX_N",
           "Q_KINDS", "Q_OPTIONS"]

#: The tables of a design file and the keys each may hold (``[design.q]``: :data:`Q_OPTIONS`).
KEYS = {
    "plant": ("b", "a", "d", "Ts"),
    "design": ("N", "period", "q", "C", "Cref"),
    "law": ("hold", "gate", "kappa", "sigma", "noise_std", "max_closed", "reopen_delay", "event_level", "handover"),
    "scenario": ("duration", "t_on", "amplitude", "shape_n", "noise_std", "seed", "reference_steps",
                 "disturbance_steps"),
}
#: Longest period of a design file, samples: the PRC's memory and the default threshold's computation
#: (about 7 s and 1.5 GB at ``N = 10^7``).
MAX_N = 10 ** 7
#: The kinds of ``Q`` (``q = "paper"`` / ``"unit"`` / ``[taps]``, or ``[design.q] kind = ...``).
Q_KINDS = ("paper", "unit", "taps", "designed")
#: The keys of the table ``[design.q]`` besides ``kind``, per kind (``designed``: the options of
#: :func:`~repswitch.qdesign.design_q`).
Q_OPTIONS = {"paper": (), "unit": (), "taps": ("taps",),
             "designed": ("band", "margin", "max_learning_gain", "band_error", "max_m")}


class DesignFileError(ValueError):
    """A design file that cannot be read or describes no valid design; the message names the file and the key."""


@dataclass(frozen=True)
class DesignFile:
    """A loaded design file (:func:`load_design`).

    Attributes
    ----------
    path : Path
        The file.
    design : ControllerDesign
        The design it describes, its switch rule explicit (the field ``switching`` of
        :class:`~repswitch.design.ControllerDesign`, a :class:`~repswitch.switching.SwitchingLaw`).
    q_options : dict or None
        The options ``Q`` was designed with (``[design.q] kind = "designed"``), else ``None``.
    scenario_fields : dict
        The fields of ``[scenario]`` (:class:`~repswitch.scenarios.Scenario`), possibly none.
    """

    path: Path
    design: ControllerDesign
    q_options: dict | None = None
    scenario_fields: dict = field(default_factory=dict)

    def record(self) -> dict:
        """:func:`design_record` of the design, with ``Q``'s kind ``"designed"`` and its options when so
        designed, and the file (``"file"``)."""
        out = design_record(self.design)
        if self.q_options is not None:
            out["Q"] = {"kind": "designed", "taps": out["Q"]["taps"], "options": dict(self.q_options)}
        out["file"] = str(self.path)
        return out

    def scenario(self, base: Scenario) -> Scenario:
        """``base`` on the design's grid: the plant's ``Ts``, the period ``N Ts`` and the fields of ``[scenario]``."""
        return base.with_(Ts=self.design.Ts, period=self.design.N * self.design.Ts, **self.scenario_fields)


# ------------------------------------------------------------------------------------------- reading
class _File:
    """Checks of one file's values; every error names the file and the key."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, key: str, message: str):
        raise DesignFileError(f"design file {self.path}: {key}: {message}")

    def table(self, doc: dict, name: str, required: bool) -> dict:
        known = KEYS[name]
        if name not in doc:
            if required:
                self.fail(f"[{name}]", f"missing: the table [{name}] with the keys {', '.join(known)} is required")
            return {}
        value = doc[name]
        if not isinstance(value, dict):
            self.fail(name, f"must be a table [{name}] of the keys {', '.join(known)}, got {_shown(value)}")
        self.known_keys(value, name, known)
        return value

    def known_keys(self, table: dict, name: str, known) -> None:
        for key in table:
            if key not in known:
                self.fail(f"{name}.{key}", f"unknown key; the keys of [{name}] are {', '.join(known)}")

    def number(self, table: dict, name: str, key: str, lower=None, strict=True):
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
            self.fail(f"{name}.{key}", f"must be a finite number, got {_shown(value)}")
        if lower is not None and (value <= lower if strict else value < lower):
            self.fail(f"{name}.{key}", f"must be {'>' if strict else '>='} {lower:g}, got {value!r}")
        return float(value)

    def integer(self, table: dict, name: str, key: str, minimum: int):
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(f"{name}.{key}", f"must be an integer >= {minimum}, got {_shown(value)}")
        if value < minimum:
            self.fail(f"{name}.{key}", f"must be an integer >= {minimum}, got {value}")
        return int(value)

    def numbers(self, value, key: str) -> list[float]:
        if (not isinstance(value, list) or not value
                or any(isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v) for v in value)):
            self.fail(key, f"must be a non-empty array of finite numbers, got {_shown(value)}")
        return [float(v) for v in value]

    def choice(self, table: dict, name: str, key: str, choices):
        value = table[key]
        if not isinstance(value, str) or value not in choices:
            self.fail(f"{name}.{key}", f"must be one of {', '.join(repr(c) for c in choices)}, got {_shown(value)}")
        return value


def _shown(value) -> str:
    """A TOML value with its type, for a message."""
    kinds = {bool: "a boolean", str: "a string", int: "an integer", float: "a number", list: "an array",
             dict: "a table"}
    kind = next((text for typ, text in kinds.items() if isinstance(value, typ)), type(value).__name__)
    text = repr(value)
    return f"{text if len(text) <= 60 else text[:57] + '...'} ({kind})"


def load_design(path) -> DesignFile:
    """Read the design file ``path`` (schema: the module docstring) and build its design.

    Parameters
    ----------
    path : str or Path
        A TOML file.

    Returns
    -------
    DesignFile
        The :class:`~repswitch.design.ControllerDesign` (``.design``), the options ``Q`` was designed
        with and the scenario fields of the file.

    Raises
    ------
    DesignFileError
        Naming the file and the key, with the allowed values (module docstring, *Errors*).
    """
    path = Path(path)
    f = _File(path)
    if path.is_dir():
        raise DesignFileError(f"design file {path}: is a directory, not a file")
    if not path.is_file():
        raise DesignFileError(f"design file {path}: not found")
    try:
        doc = tomllib.loads(path.read_bytes().decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise DesignFileError(f"design file {path}: not UTF-8 text (byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise DesignFileError(f"design file {path}: not valid TOML ({exc})") from None
    for key in doc:
        if key not in KEYS:
            f.fail(key, f"unknown table or key; a design file has the tables {', '.join(f'[{t}]' for t in KEYS)}")

    model = _plant(f, f.table(doc, "plant", required=True))
    spec = f.table(doc, "design", required=True)
    N = _period(f, spec, model.Ts)
    q, q_options = _q(f, spec, model)
    C, Cref = (_controller(f, spec, name, model.Ts) for name in ("C", "Cref"))
    law = f.table(doc, "law", required=False)
    hold = f.choice(law, "law", "hold", HOLDS) if "hold" in law else "period"
    gate = f.choice(law, "law", "gate", GATES) if "gate" in law else "action"
    if "kappa" in law and "sigma" in law:
        f.fail("law.sigma", "give either kappa (the threshold in standard deviations of S) or sigma (the threshold "
                            "itself), not both")
    kappa = f.number(law, "law", "kappa", lower=0.0) if "kappa" in law else DEFAULT_KAPPA
    sigma = f.number(law, "law", "sigma", lower=0.0) if "sigma" in law else None
    noise_std = f.number(law, "law", "noise_std", lower=0.0, strict=False) if "noise_std" in law else DEFAULT_NOISE_STD
    if sigma is None and noise_std == 0:
        f.fail("law.noise_std", "must be > 0 px when the threshold is kappa std(S) (it is designed for that noise); "
                                "give law.sigma for a threshold of its own")
    event = {}
    for key, minimum, what in (("max_closed", 1, "the longest closing"),
                               ("reopen_delay", 0, "the samples closed after |S| <= sigma")):
        if key in law:
            if hold != "event":
                f.fail(f"law.{key}", f"applies to hold = 'event' only ({what}), got hold = {hold!r}")
            event[key] = f.integer(law, "law", key, minimum=minimum)
    if "event_level" in law:
        if hold != "event" and gate != "memory":
            f.fail("law.event_level", f"applies to hold = 'event' or gate = 'memory' only (the level of |S| that makes "
                                      f"a closing an event), got hold = {hold!r}, gate = {gate!r}")
        event["event_level"] = f.number(law, "law", "event_level", lower=1.0, strict=False)
    if "handover" in law:
        if gate != "memory":
            f.fail("law.handover", f"applies to gate = 'memory' only (the periods the event memory keeps an event), "
                                   f"got gate = {gate!r}")
        event["handover"] = f.integer(law, "law", "handover", minimum=1)

    where = {"model": "plant", "N": "design.period" if "period" in spec else "design.N", "q": "design.q",
             "C": "design.C", "Cref": "design.Cref"}
    try:
        design = ControllerDesign(model, N, q, C=C, Cref=Cref, hold=hold, noise_std=noise_std, kappa=kappa)
        law_ = SwitchingLaw(design.sigma if sigma is None else sigma, hold, gate, **event)
        design = replace(design, switching=law_)
    except ValueError as exc:
        text = str(exc)
        key = where.get(text.split(" ", 1)[0], "design")
        if key == "design.period":
            text = f"period = {spec['period']!r} s is N = {N} samples of Ts = {model.Ts:g} s; {text}"
        f.fail(key, text)
    scenario = _scenario(f, f.table(doc, "scenario", required=False), design)
    return DesignFile(path, design, q_options, scenario)


def _plant(f: _File, table: dict) -> DiscretePlant:
    for key in KEYS["plant"]:
        if key not in table:
            f.fail(f"plant.{key}", "missing: [plant] needs b, a (ascending powers of z^-1), d (samples) and Ts (s)")
    b = f.numbers(table["b"], "plant.b")
    a = f.numbers(table["a"], "plant.a")
    d = f.integer(table, "plant", "d", minimum=1)
    Ts = f.number(table, "plant", "Ts", lower=0.0)
    try:
        return DiscretePlant(b=b, a=a, d=d, Ts=Ts)
    except ValueError as exc:
        text = str(exc)
        first = text.split(" ", 1)[0].split("[", 1)[0]
        f.fail(f"plant.{first}" if first in KEYS["plant"] else "plant", text)


def _period(f: _File, spec: dict, Ts: float) -> int:
    if "N" in spec and "period" in spec:
        f.fail("design.period", "give exactly one of N (samples per period) and period (s), not both")
    if "N" not in spec and "period" not in spec:
        f.fail("design.N", "missing: [design] needs exactly one of N (samples per period) and period (s)")
    if "N" in spec:
        N = f.integer(spec, "design", "N", minimum=1)
        if N > MAX_N:
            f.fail("design.N", f"must be an integer in [1, {MAX_N:g}] samples, got {N}")
        return N
    period = f.number(spec, "design", "period", lower=0.0)
    n = period / Ts
    if not n <= MAX_N:
        f.fail("design.period", f"must be at most {MAX_N:g} samples of Ts = {Ts:g} s, got {period!r} s")
    N = int(round(n))
    if N < 1 or abs(n - N) > 1e-9 * max(1.0, n):
        f.fail("design.period", f"must be a whole number of samples of Ts = {Ts:g} s, got {period!r} s = {n:.6g} "
                                "samples")
    return N


def _q(f: _File, spec: dict, model: DiscretePlant):
    """``(Q or None for the default, design_q's options or None)``."""
    if "q" not in spec:
        return None, None
    value = spec["q"]
    if isinstance(value, str):
        if value == "paper":
            return paper_q(), None
        if value == "unit":
            return unit_q(), None
        if value in ("designed", "taps"):
            need = "band = .. (Hz) and design_q's other options" if value == "designed" else "taps = [..]"
            f.fail("design.q", f"q = {value!r} needs the table [design.q] with kind = {value!r} and {need} "
                               "(instead of the key q)")
        f.fail("design.q", f"must be 'paper', 'unit', an array of 2m + 1 taps or the table [design.q], got "
                           f"{_shown(value)}")
    if isinstance(value, list):
        return _taps(f, value, "design.q"), None
    if not isinstance(value, dict):
        f.fail("design.q", f"must be 'paper', 'unit', an array of 2m + 1 taps or the table [design.q], got "
                           f"{_shown(value)}")
    if "kind" not in value:
        f.fail("design.q.kind", f"missing: [design.q] needs kind = one of {', '.join(repr(k) for k in Q_KINDS)}")
    kind = f.choice(value, "design.q", "kind", Q_KINDS)
    f.known_keys(value, "design.q", ("kind",) + Q_OPTIONS[kind])
    if kind == "paper":
        return paper_q(), None
    if kind == "unit":
        return unit_q(), None
    if kind == "taps":
        if "taps" not in value:
            f.fail("design.q.taps", "missing: kind = 'taps' needs taps = [q_m, ..., q_0, ..., q_m]")
        return _taps(f, value["taps"], "design.q.taps"), None
    if "band" not in value:
        f.fail("design.q.band", "missing: kind = 'designed' needs band, the highest disturbance frequency (Hz)")
    options = {"band": f.number(value, "design.q", "band", lower=0.0, strict=False)}
    for key in ("margin", "max_learning_gain", "band_error"):
        if key in value:
            options[key] = f.number(value, "design.q", key)
    if "max_m" in value:
        options["max_m"] = f.integer(value, "design.q", "max_m", minimum=0)
    try:
        return design_q(model, **options), options
    except ValueError as exc:
        text = str(exc)
        first = text.split(" ", 1)[0]
        f.fail(f"design.q.{first}" if first in options else "design.q", text)


def _taps(f: _File, value, key: str) -> ZeroPhaseFIR:
    taps = f.numbers(value, key)
    try:
        return ZeroPhaseFIR(np.array(taps))
    except ValueError as exc:
        f.fail(key, str(exc))


def _controller(f: _File, spec: dict, name: str, Ts: float):
    """``C`` or ``Cref``: ``None`` (the default), a float or a python-control transfer function."""
    if name not in spec:
        return None
    value = spec[name]
    key = f"design.{name}"
    if isinstance(value, dict):
        f.known_keys(value, key, ("num", "den"))
        for part in ("num", "den"):
            if part not in value:
                f.fail(f"{key}.{part}", f"missing: a dynamic {name} needs num and den (ascending powers of z^-1)")
        num = f.numbers(value["num"], f"{key}.num")
        den = f.numbers(value["den"], f"{key}.den")
        if den[0] == 0:
            f.fail(f"{key}.den", f"den[0] must be non-zero (a causal {name}(z^-1) = num / den), got {den}")
        import control

        size = max(len(num), len(den))   # z^(size - 1) num(z^-1) / z^(size - 1) den(z^-1): powers of z
        return control.tf(num + [0.0] * (size - len(num)), den + [0.0] * (size - len(den)), Ts)
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        f.fail(key, f"must be a finite number (a gain) or a table {{num = [..], den = [..]}}, got {_shown(value)}")
    return float(value)


def _scenario(f: _File, table: dict, design: ControllerDesign) -> dict:
    fields = {}
    for key in ("duration", "t_on", "amplitude", "noise_std"):
        if key in table:
            fields[key] = f.number(table, "scenario", key,
                                   lower={"duration": 0.0, "noise_std": 0.0}.get(key), strict=key == "duration")
    for key, minimum in (("shape_n", 1), ("seed", 0)):
        if key in table:
            fields[key] = f.integer(table, "scenario", key, minimum)
    for key in ("reference_steps", "disturbance_steps"):
        if key in table:
            steps = table[key]
            if not isinstance(steps, list) or any(not isinstance(s, list) or len(s) != 2 for s in steps):
                f.fail(f"scenario.{key}", f"must be an array of [time s, amplitude px] pairs, got {_shown(steps)}")
            fields[key] = tuple(tuple(f.numbers(s, f"scenario.{key}")) for s in steps)
    try:
        Scenario("design file", Ts=design.Ts, period=design.N * design.Ts, **fields)
    except ValueError as exc:
        f.fail("scenario", str(exc))
    return fields


# ------------------------------------------------------------------------------------------- record
def design_record(design: ControllerDesign) -> dict:
    """The design as JSON values: what a result was computed for.

    Returns
    -------
    dict
        ``plant`` (``b``, ``a``, ``d``, ``Ts``), ``N``, ``period`` (s), ``Q`` (``kind``: ``"paper"``,
        ``"unit"`` or ``"taps"``, and ``taps``), ``C`` and ``Cref`` (a gain, or ``num`` and ``den`` in
        ascending powers of ``z^-1`` with ``den[0] = 1``), ``law`` (``rule`` ``"switching"``: ``hold``,
        ``gate``, ``sigma``, and ``kappa`` when ``sigma = kappa std(S)``, ``max_closed`` and
        ``reopen_delay`` when ``hold = "event"``, ``event_level`` when ``hold = "event"`` or
        ``gate = "memory"``, ``handover`` when ``gate = "memory"``: a key that does not apply is left out; ``rule`` ``"fixed"``: ``mode``, ``gate``), ``noise_std`` (px, the
        threshold's) and ``defaulted`` (the parameters left to the paper's values).

    Raises
    ------
    ValueError
        ``design`` is not a :class:`~repswitch.design.ControllerDesign`.
    """
    if not isinstance(design, ControllerDesign):
        raise ValueError(f"design must be a ControllerDesign, got {type(design).__name__}")
    taps = design.q.taps
    kind = ("paper" if np.array_equal(taps, paper_q().taps) else "unit" if np.array_equal(taps, unit_q().taps)
            else "taps")
    return {"plant": plant_record(design.model),
            "N": int(design.N), "period": float(design.N * design.Ts),
            "Q": {"kind": kind, "taps": taps.tolist()},
            "C": _controller_record(design.C, design.Ts, "C"),
            "Cref": _controller_record(design.Cref, design.Ts, "Cref"),
            "law": _law_record(design), "noise_std": float(design.noise_std), "defaulted": list(design.defaulted)}


def plant_record(model: DiscretePlant) -> dict:
    """The model ``P̂ = z^-d B/A`` as ``{"b", "a", "d", "Ts"}`` (the keys of ``[plant]``)."""
    if model.gain != 1.0:
        raise ValueError(f"model must be a nominal model (gain 1), got gain {model.gain!r}")
    return {"b": model.b.tolist(), "a": model.a.tolist(), "d": int(model.d), "Ts": float(model.Ts)}


def _controller_record(C, Ts: float, name: str):
    if isinstance(C, float):
        return C
    num, den = lti_zinv(C, Ts, name)           # ascending powers of z^-1: trailing zeros say nothing
    return {part: poly[:np.flatnonzero(poly).max(initial=0) + 1].tolist() for part, poly in (("num", num), ("den", den))}


def _law_record(design: ControllerDesign) -> dict:
    law = design.law
    if isinstance(law, FixedMode):
        return {"rule": "fixed", "mode": law.mode, "gate": law.gate}
    default = design.switching is None or (design.noise_std > 0 and math.isclose(law.sigma, design.sigma,
                                                                                   rel_tol=1e-12))
    out = {"rule": "switching", "hold": law.hold, "gate": law.gate, "sigma": float(law.sigma)}
    if default:
        out["kappa"] = float(design.kappa)
    if law.hold == "event":
        out.update(max_closed=law.closing_limit(design.N), reopen_delay=law.reopen_samples(design.N))
    if law.hold == "event" or law.gate == "memory":
        out["event_level"] = float(law.event_level)
    if law.gate == "memory":
        out["handover"] = int(law.handover)
    return out
