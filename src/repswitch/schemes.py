"""The four architectures of the paper as one sample-by-sample simulator.

``scheme`` selects the block diagram:

* ``"prc"`` (Fig. 1): ``E = R - Yd``, ``U = Ur``;
* ``"feedforward"`` (Fig. 3): ``Uref = Cref (R - Yth)``, ``Yth = P̂ Uref`` (the ideal
  response), ``U = Uref + Ur``, ``E = Yth - Yd``: a reference change is invisible to
  the PRC;
* ``"feedback"`` (Fig. 4, eqs. (6)-(7)): ``Yth`` as above, ``Uc = C (Yth - Yd)`` sent to
  the plant and to a second model ``Ŷ = P̂ Uc``, ``U = Uc + Ur``, ``E = Ŷ - Yd``.  The
  figure itself is not in our copy of the paper; eq. (7) has no ``P Uref`` term, so
  here ``Uref`` drives the reference model only and the plant tracks ``Yth`` through
  ``C`` (hence ``Yd = PC/(1+PC) Yth`` in (9));
* ``"switching"`` (Fig. 6): as ``"feedback"``, and while the switch is closed
  ``U = Uc + Ur - Url`` and ``Ŷ = P̂ (Uc - Url)``; with a law of ``gate="memory"``
  ``U = Uc + Ur - Ue`` and ``Ŷ = P̂ (Uc - Ue)`` in both positions, ``Ue`` the event memory
  (:class:`~repswitch.prc.GatedRepetitiveLaw`).

In every scheme ``E`` is "model output minus measured output" and drives the PRC
law (10) from the activation time on; ``Yd`` is the measured output (plant output
+ disturbance + noise).  All signals of the block diagrams are returned.

``delta`` may be a 1-D array: the runs for all its values are then simulated
together (the per-sample arithmetic works on arrays), which costs far less than one
run per value.
"""
from __future__ import annotations

import numbers
import warnings
from dataclasses import dataclass, field

import numpy as np

from ._validate import check_choice, check_finite, check_int, check_same_ts, check_signal
from .blocksim import simulate_blocks
from .difference import DifferenceEquation, sparse_terms
from .io.output import write_columns
from .metrics import window
from .plants import DiscretePlant
from .closedloop import check_controller
from .design import ControllerDesign
from .scenarios import Scenario
from .switching import SwitchingLaw, detector_filter

__all__ = ["SCHEMES", "SCHEME_ALIASES", "SchemeController", "SimulationResult", "simulate", "simulate_signals", "CSV_COLUMNS",
           "MAX_SIGNAL"]

SCHEMES = ("prc", "feedforward", "feedback", "switching")

#: Names nobody can misread for the paper's two feedback schemes ("feedback" is PRC + C of Fig. 4,
#: without switching): accepted wherever a scheme name is.
SCHEME_ALIASES = {"prc+c": "feedback", "prc+c+switch": "switching"}

#: Columns written by :meth:`SimulationResult.to_csv`, in order.
CSV_COLUMNS = ("t", "r", "d", "y", "yth", "yhat", "e", "u", "uref", "uc", "ur", "url", "detector", "switch")


@dataclass
class SimulationResult:
    """Every signal of the block diagrams, as numpy arrays (shape ``(n,)`` or ``(n_delta, n)``).

    Attributes
    ----------
    t
        Time (s).
    r, d
        Reference ``R`` and output disturbance ``D``.
    y, yth, yhat
        Measured output ``Yd``; ideal response ``Yth`` of the feedforward model (``R`` for the
        PRC alone); the model output the PRC error is formed with (``e = yhat - y``).
    e
        PRC error ``E``.
    u, uref, uc, ur, url
        Plant input ``U``; feedforward action; feedback action ``Uc``; PRC output ``Ur``; its
        learning part ``Url``.
    detector, switch
        ``S`` (11); 1 while the switch is closed.
    """

    t: np.ndarray
    r: np.ndarray
    d: np.ndarray
    y: np.ndarray
    yth: np.ndarray
    yhat: np.ndarray
    e: np.ndarray
    u: np.ndarray
    uref: np.ndarray
    uc: np.ndarray
    ur: np.ndarray
    url: np.ndarray
    detector: np.ndarray
    switch: np.ndarray
    scheme: str = ""
    delta: object = 0.0
    settings: dict = field(default_factory=dict)

    @property
    def error(self) -> np.ndarray:
        """Tracking error ``Yd - R`` (px): what the surgeon sees move."""
        return self.y - self.r

    def select(self, i: int) -> "SimulationResult":
        """The ``i``-th run of a batch over ``delta``."""
        if np.ndim(self.y) == 1:
            raise ValueError("select() applies to a batch result (delta given as an array)")
        sig = {c: (getattr(self, c) if np.ndim(getattr(self, c)) == 1 else getattr(self, c)[i])
               for c in CSV_COLUMNS}
        return SimulationResult(**sig, scheme=self.scheme, delta=float(np.asarray(self.delta)[i]),
                                settings=dict(self.settings))

    def window(self, t0: float, t1: float) -> np.ndarray:
        """Boolean mask of the samples with ``t0 <= t < t1`` (:func:`repswitch.metrics.window`)."""
        return window(self.t, t0, t1)

    def peak_error(self, t0: float, t1: float) -> np.ndarray:
        """``max |Yd - R|`` over ``[t0, t1)`` (per run for a batch)."""
        return np.max(np.abs(self.error[..., self.window(t0, t1)]), axis=-1)

    def to_csv(self, path) -> None:
        """Write the columns :data:`CSV_COLUMNS` (one run) with full float precision, atomically
        (:func:`repswitch.io.output.write_columns`)."""
        if np.ndim(self.y) != 1:
            raise ValueError("to_csv writes one run; use select(i) on a batch result")
        write_columns(path, CSV_COLUMNS, [getattr(self, c) for c in CSV_COLUMNS])


def lti_zinv(C, Ts: float, name: str):
    """``(num, den)`` in ascending powers of ``z^-1`` (``den[0] = 1``) of a gain or discrete SISO system
    (checked by :func:`~repswitch.closedloop.check_controller`)."""
    C = check_controller(C, Ts, name)
    if isinstance(C, float):
        return np.array([C]), np.array([1.0])
    import control

    tf = control.tf(C)
    num = np.atleast_1d(np.squeeze(tf.num[0][0]))
    den = np.atleast_1d(np.squeeze(tf.den[0][0]))
    if num.size > den.size:
        raise ValueError(f"{name} must be proper (deg num <= deg den)")
    num = np.concatenate([np.zeros(den.size - num.size), num]) / den[0]
    return num, den / den[0]


def as_difference(C, Ts: float, name: str) -> DifferenceEquation:
    """A gain or a discrete SISO python-control system as a per-sample filter."""
    num, den = lti_zinv(C, Ts, name)
    return DifferenceEquation(sparse_terms(num), sparse_terms(den[1:], offset=1))


def plant_difference(plant: DiscretePlant, gain) -> DifferenceEquation:
    """``gain * z^-d B/A`` as a per-sample filter (``gain`` may be an array)."""
    num = [(l, gain * c) for l, c in sparse_terms(plant.b * plant.gain, offset=plant.d)]
    return DifferenceEquation(num, sparse_terms(plant.a[1:], offset=1))


class SchemeController:
    """Everything of a block diagram except the plant, run one sample at a time.

    ``step(r, y, active)`` takes the reference ``R[k]`` and the measured output
    ``Yd[k]`` and returns the plant input and every internal signal; ``active`` is
    False before the PRC's activation (it then neither acts nor learns).  The
    simulator below and the test-bed emulator drive the same object.

    Parameters
    ----------
    scheme, design
        As in :func:`simulate`.

    Attributes
    ----------
    design : ControllerDesign
        The design run; ``prc``, ``C``, ``Cref`` are its own and ``switching`` is its law
        (:attr:`~repswitch.design.ControllerDesign.law`) in the switching scheme, else None.
    """

    #: Names of the values returned by :meth:`step`, in order.
    SIGNALS = ("u", "yth", "yhat", "e", "uref", "uc", "ur", "url", "detector", "switch")

    def __init__(self, scheme: str, design: ControllerDesign):
        scheme = SCHEME_ALIASES.get(scheme, scheme)
        check_choice(scheme, "scheme", SCHEMES)
        if not isinstance(design, ControllerDesign):
            raise ValueError(f"design must be a ControllerDesign, got {type(design).__name__}")
        self.design, self.scheme, self.prc = design, scheme, design.prc
        self.switching = design.law if scheme == "switching" else None
        self.C, self.Cref = design.C, design.Cref
        prc, Ts = design.prc, design.Ts
        self._gated = getattr(self.switching, "gate", "action") == "memory"
        self._law = (prc.law("memory", getattr(self.switching, "event_threshold", 0.0),
                             getattr(self.switching, "handover", None)) if self._gated else prc.law())
        self._detector = detector_filter(prc.N, prc.model.d)
        self._switch = self.switching.runner(prc.N) if self.switching is not None else None
        self._ref = scheme != "prc"
        self._fb = scheme in ("feedback", "switching")
        self._ff_to_plant = scheme == "feedforward"
        self._ref_model = plant_difference(prc.model, 1.0) if self._ref else None
        self._cref = as_difference(self.Cref, Ts, "Cref") if self._ref else None
        self._fb_model = plant_difference(prc.model, 1.0) if self._fb else None
        self._c = as_difference(self.C, Ts, "C") if self._fb else None

    def step(self, r, y, active=True):
        """One sample: returns the values named by :attr:`SIGNALS`.

        The same as :meth:`detect` then :meth:`act` with the switch position the design's law gives
        for the detector's ``S[k]``.
        """
        s = self.detect(r, y, active)
        return self.act(self._switch.step(s, active) if self._switch is not None else False)

    def detect(self, r, y, active=True):
        """First half of a sample: the feedforward and feedback actions, ``E[k]`` and the detector.

        Returns ``S[k]`` (11); :meth:`act` completes the sample with a switch position.  A switch
        common to several controllers (both image axes of :mod:`repswitch.jacobian`) is decided
        between the two from all their detectors.
        """
        if self._ref:
            yth = self._ref_model.output()
            uref = self._cref.step(r - yth)
            self._ref_model.push(uref, yth)
        else:
            yth, uref = r, 0.0
        if self._fb:
            yhat = self._fb_model.output()
            uc = self._c.step(yth - y)
        else:
            yhat, uc = yth, 0.0
        e = yhat - y
        e_prc = e if active else 0.0
        s = self._detector.step(e_prc)
        self._sample = (yth, yhat, e, e_prc, uref, uc, s)
        return s

    def act(self, closed):
        """Second half of a sample (after :meth:`detect`) with the switch position ``closed``: the PRC
        law (10), the plant input; returns the values named by :attr:`SIGNALS`."""
        yth, yhat, e, e_prc, uref, uc, s = self._sample
        if self._gated:
            ur, url, blocked = self._law.step(e_prc, closed, s)
        else:
            ur, url = self._law.step(e_prc)
            blocked = closed * url
        u = uc + ur - blocked
        if self._ff_to_plant:
            u = u + uref
        if self._fb:
            self._fb_model.push(uc - blocked, yhat)
        return u, yth, yhat, e, uref, uc, ur, url, s, closed

    def settings(self) -> dict:
        """The controller's settings, JSON-serialisable."""
        out = {"scheme": self.scheme, "N": self.prc.N, "Ts": self.prc.Ts, "q_taps": self.prc.q.taps.tolist(),
               "C": describe_gain(self.C), "Cref": describe_gain(self.Cref)}
        if isinstance(self.switching, SwitchingLaw):
            out.update(sigma=self.switching.sigma, hold=self.switching.hold)
            if self.switching.hold == "event":
                out.update(max_closed=self.switching.closing_limit(self.prc.N),
                           reopen_delay=self.switching.reopen_samples(self.prc.N))
            if self.switching.hold == "event" or self._gated:
                out.update(event_level=self.switching.event_level)
            if self._gated:
                out.update(handover=self.switching.handover)
        elif self.switching is not None:
            out.update(fixed_mode=self.switching.mode)
        if self.switching is not None and self.switching.gate != "action":   # the paper's gate goes unsaid
            out.update(gate=self.switching.gate)
        return out


def describe_gain(C):
    """A controller for JSON settings: a gain as a float, an LTI system as its repr."""
    return float(C) if isinstance(C, numbers.Real) else repr(C)


def _simulate_samples(controller: SchemeController, plant: DiscretePlant, gain, r_sig, dn, k_on, width):
    """Drive the per-sample controller with the true plant; signals as arrays."""
    true_plant = plant_difference(plant, gain)
    step = controller.step
    rows = []
    for k in range(r_sig.size):
        yp = true_plant.output()
        y = yp + dn[k]
        sig = step(r_sig[k], y, k >= k_on)
        true_plant.push(sig[0], yp)
        rows.append((y,) + sig)
    names = ("y",) + SchemeController.SIGNALS
    if width is not None:
        cols = [np.array([np.broadcast_to(v, (width,)) for v in col], dtype=float).T.copy() for col in zip(*rows)]
    else:
        cols = np.array(rows, dtype=float).T
    return dict(zip(names, cols))


def simulate(scheme: str, scenario: Scenario, design: ControllerDesign, *, delta=0.0,
             plant: DiscretePlant | None = None, method: str = "block") -> SimulationResult:
    """Simulate one architecture of the paper sample by sample on a scenario.

    Parameters
    ----------
    scheme : {"prc", "feedforward", "feedback", "switching"}
        Block diagram: Fig. 1, 3, 4 or 6 (``"prc+c"`` and ``"prc+c+switch"`` are the same as
        ``"feedback"`` and ``"switching"``, see :data:`SCHEME_ALIASES`).
    scenario : Scenario
        Time grid, reference, output disturbance, PRC activation time.
    design : ControllerDesign
        The design (:class:`~repswitch.design.ControllerDesign`): model ``P̂``, PRC, ``C``, ``Cref``
        (the paper uses gains 4) and switch rule for ``scheme="switching"`` (default threshold
        :attr:`~repswitch.design.ControllerDesign.sigma`; ``FixedMode(1 or 2)`` holds the switch open
        or closed, the loops of Figs. 9 and 10).  ``P̂`` is also the simulated models.
    delta : float or 1-D array
        Gain error of the true plant, ``P = (1 + delta) plant`` (eq. (21)); an array
        runs a batch.  Values outside ``(-1, 1)`` are allowed (instability is shown).
    plant : DiscretePlant, optional
        The true plant before the gain error; defaults to the model.
    method : {"block", "sample"}
        ``"block"`` (default): :func:`~repswitch.blocksim.simulate_blocks`, the PRC
        computed a block at a time and the fast loop by ``lfilter``; ``"sample"``:
        the per-sample :class:`SchemeController` (the reference implementation).
    """
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    Ts = check_same_ts(model=design.Ts, scenario=scenario.Ts) if isinstance(design, ControllerDesign) else None
    if Ts is not None and scenario.amplitude != 0.0 and abs(scenario.period / Ts - design.N) > 1e-6 * design.N:
        warnings.warn(f"the scenario's period {scenario.period:g} s is {scenario.period / Ts:.6g} samples of "
                      f"Ts = {Ts:g} s, the design's N = {design.N}: the PRC learns a period the disturbance does "
                      f"not have (set N = round(period / Ts), or the scenario's period to N Ts = {design.N * Ts:g} s, "
                      "unless the mismatch is what is studied)", UserWarning, stacklevel=2)
    res = simulate_signals(scheme, design, scenario.reference(), scenario.disturbance(), Ts=Ts, k_on=scenario.k_on,
                           noise=scenario.noise(), delta=delta, plant=plant, method=method)
    res.settings.update(scenario=scenario.name, t_on=scenario.t_on, noise_std=scenario.noise_std,
                        seed=scenario.seed)
    return res


#: Largest magnitude (px) of a signal given to :func:`simulate_signals`: far beyond any image, and far
#: enough below the floating-point range that a stable loop's signals stay finite.
MAX_SIGNAL = 1e100


def _check_size(x: np.ndarray, name: str) -> np.ndarray:
    peak = float(np.max(np.abs(x))) if x.size else 0.0
    if peak > MAX_SIGNAL:
        raise ValueError(f"{name} must stay within +-{MAX_SIGNAL:g} px, got a sample of {peak:.3g}")
    return x


def simulate_signals(scheme: str, design: ControllerDesign, r, d, *, Ts: float | None = None,
                     k_on: int = 0, noise=None, delta=0.0, plant: DiscretePlant | None = None,
                     method: str = "block") -> SimulationResult:
    """Simulate a scheme on given signals ``R[k]`` and ``D[k]`` (e.g. a recorded motion).

    ``r`` and ``d`` (px) are sampled at ``Ts`` (default: the model's); the PRC acts and
    learns from sample ``k_on``; ``noise`` (px) is added to the measured output.  The
    other parameters are those of :func:`simulate`.
    """
    check_choice(method, "method", ("block", "sample"))
    scheme = SCHEME_ALIASES.get(scheme, scheme)
    controller = SchemeController(scheme, design)
    prc = controller.prc
    plant = prc.model if plant is None else plant
    if not isinstance(plant, DiscretePlant):
        raise ValueError(f"plant must be a DiscretePlant, got {type(plant).__name__}")
    Ts = check_same_ts(plant=plant.Ts, model=prc.Ts, signals=prc.Ts if Ts is None else Ts)
    r_sig = check_signal(r, "r")
    d_sig = check_signal(d, "d")
    if r_sig.shape != d_sig.shape:
        raise ValueError(f"r and d must be finite 1-D arrays of the same length, got shapes {r_sig.shape}, "
                         f"{d_sig.shape}")
    if prc.N >= d_sig.size:
        raise ValueError(f"N = {prc.N} must be smaller than the run's {d_sig.size} samples: the PRC would never "
                         "repeat a period; lengthen the run or lower N")
    k_on = check_int(k_on, "k_on", minimum=0)
    for name, sig in (("r", r_sig), ("d", d_sig)):
        _check_size(sig, name)
    if noise is None:
        dn = d_sig
    else:
        noise_sig = check_signal(noise, "noise")
        if noise_sig.shape != d_sig.shape:
            raise ValueError(f"noise must be a finite 1-D array of the length of d ({d_sig.size}), got shape "
                             f"{noise_sig.shape}")
        dn = d_sig + _check_size(noise_sig, "noise")
    if isinstance(delta, np.ndarray) and delta.ndim == 0:
        delta = delta[()]
    batch = isinstance(delta, (list, tuple, np.ndarray))
    delta_arr = check_signal(delta, "delta") if batch else np.asarray(check_finite(delta, "delta"))
    gain = (1.0 + delta_arr) if batch else 1.0 + float(delta_arr)
    if method == "block":
        out = simulate_blocks(scheme, prc, plant, np.atleast_1d(gain), lti_zinv(controller.C, Ts, "C"),
                              lti_zinv(controller.Cref, Ts, "Cref"), controller.switching, r_sig, dn, k_on)
        if not batch:
            out = {c: v[0] for c, v in out.items()}
    else:
        out = _simulate_samples(controller, plant, gain, r_sig, dn, k_on, delta_arr.size if batch else None)
    settings = dict(controller.settings(), t_on=k_on * Ts)
    return SimulationResult(t=np.arange(r_sig.size) * Ts, r=r_sig.copy(), d=d_sig.copy(), **out, scheme=scheme,
                            delta=delta_arr.copy() if batch else float(delta_arr), settings=settings)
