"""``repswitch lmi-map`` and ``repswitch certify``: robust stability of the switched loop (§III-B, Fig. 8).

``lmi-map --test dwell`` certifies the loop under the dwell times of the real switching law
(closed runs of at least ``--dwell`` samples, default ``N``) for a constant gain error and writes,
per gain, the certified ``delta_min``, ``delta_max`` beside the destabilising ``unstable_min``,
``unstable_max`` found under the same constraint (:mod:`repswitch.robustness.maps.dwell`).

``lmi-map --jacobian rotation`` maps the two image axes with a wrong Jacobian estimate ``M = s R(theta)``
(:mod:`repswitch.jacobian.maps`): per gain and realisation, the rotation certified by (16) at ``s = 1``
(``theta_max_deg``), the destabilising constant rotation (``theta_unstable_deg``, with the frozen
eigenvalue on the unit circle) and the same pair at every scale of ``--scales`` (the region);
``--rotation-test`` chooses the test of (16) over the polygon of rotations (default: the multiplier
test of the complex-gain channel under ``--law common``, seconds per test at ``N = 125``; the
first-order test on the two axes' states under ``--law per-axis``, hours at ``N = 125``);
``--destabilising-only`` leaves the certificates out; ``--dwell-rotation`` adds the largest constant
rotation with a dwell certificate of the common law (``theta_dwell_deg``).

``lmi-map --workers K`` / ``--scheduler ADDRESS`` run the legs of the searches (with ``--test
dwell``: the rows of the gains) as tasks on a local Dask cluster of ``K`` processes or on a cluster,
``--cache DIR`` keeps one file per finished task so that an interrupted map resumes
(:mod:`repswitch.robustness.maps.distributed`); the rows are those of the serial run.
"""
from __future__ import annotations

import argparse
import math
import re
import sys
import time
from pathlib import Path

from .._validate import check_finite, check_int
from ..io.output import check_output_path, dumps, write_json
from ..jacobian.certificate import TESTS as ROTATION_TESTS_OF
from ..jacobian.loop import LAWS
from ..plants import GAIN_AT
from .budget import ENDOSCOPE_STATES, MAX_SECONDS, Cost, check_budget, estimate, loop_states
from .design import add_design_option, check_period, checked_design, design_file, record
from ..robustness.certificate import DEFAULT_MARGIN
from ..robustness.conditions import KINDS
from ..robustness.dwell.graphs import FORMS, SEQUENCES
from ..robustness.dwell.lyapunov import DWELL_MARGIN
from ..robustness.maps.dwell import STARTS
from ..robustness.maps.region import BACKENDS
from ..robustness.maps.search import METHODS


def _gains(text: str) -> list[float]:
    """``--gains``: comma-separated finite numbers (an ``argparse`` type: the message reaches the user)."""
    try:
        gains = [float(g) for g in text.split(",") if g.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--gains must be a comma-separated list of numbers, got {text!r}") from None
    if not gains:
        raise argparse.ArgumentTypeError(f"--gains must list at least one gain, got {text!r}")
    try:
        return [check_finite(g, "--gains entry") for g in gains]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


#: largest scale accepted by ``lmi-map --scales``
MAX_SCALE = 10.0


def _scales(text: str) -> tuple[float, ...]:
    """``--scales``: comma-separated numbers in ``(0, MAX_SCALE]`` (an ``argparse`` type)."""
    try:
        scales = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--scales must be a comma-separated list of numbers, got {text!r}") from None
    if not scales or not all(math.isfinite(v) and 0.0 < v <= MAX_SCALE for v in scales):
        raise argparse.ArgumentTypeError(f"--scales must list scales s in (0, {MAX_SCALE:g}] (the Jacobian error "
                                         f"s R(theta)), got {text!r}")
    return tuple(sorted(set(scales)))


#: largest bisection resolution accepted by ``lmi-map --tol``: the search interval is (-1, 1)
#: at most, so a resolution above 0.1 would return a handful of points (``--tol 10``: [0, 0])
MAX_TOL = 0.1


def _check_resolution(value, option: str, what: str) -> float:
    """``option`` (a resolution in ``delta``: ``--tol``, ``--step``, ``--h-min``) in ``(0, MAX_TOL]``."""
    if not (math.isfinite(value) and 0.0 < value <= MAX_TOL):
        raise ValueError(f"{option} must be in (0, {MAX_TOL:g}] ({what}), got {value!r}")
    return float(value)


#: largest ``--dwell`` accepted (samples): the default law's dwell is N (125 in the paper's set-up)
MAX_DWELL = 1000


def _check_dwell(dwell, N: int) -> int:
    """``--dwell`` (minimum closed run of the switching law) in ``[1, MAX_DWELL]``; ``None`` is ``N``."""
    if dwell is None:
        return N
    if not 1 <= dwell <= MAX_DWELL:
        raise ValueError(f"--dwell must be an integer in [1, {MAX_DWELL}] (minimum number of samples the switch "
                         f"stays closed; default --N = {N}, the hold rule of the switching law), got {dwell}")
    return int(dwell)


def _workers(args) -> int:
    """Processes the tasks run on: ``--workers``, or up to :data:`MAX_WORKERS` on the cluster of ``--scheduler``."""
    return MAX_WORKERS if args.scheduler is not None else args.workers


def _check_budget(budget, gains: int, workers: int):
    """``--budget`` (seconds per side of each gain) absent, or ``> 0`` and at most the time limit
    :data:`~repswitch.cli.budget.MAX_SECONDS` (times ``workers``) shared by both sides of the ``gains`` gains."""
    largest = MAX_SECONDS * workers / (2 * gains)
    if budget is not None and not (math.isfinite(budget) and 0 < budget <= largest):
        raise ValueError(f"--budget must be a number of seconds > 0 and at most {largest:g} (time allowed per side of "
                         f"each gain: 2 sides x {gains} gain(s) x --budget within the limit of "
                         f"{MAX_SECONDS * workers:g} s on {workers} worker(s)), got {budget!r}")
    return budget


#: largest ``--workers`` accepted: processes of a LocalCluster on this machine (a cluster: ``--scheduler``)
MAX_WORKERS = 64

#: a Dask scheduler address: ``[protocol://]host:port``
_ADDRESS = re.compile(r"^([a-z][a-z0-9+.-]*://)?[^\s/:]+:[0-9]{1,5}$")


def _check_parallel(args) -> None:
    """``--workers`` in ``[1, MAX_WORKERS]``, ``--scheduler`` an address (not with ``--workers``), ``--cache`` a folder."""
    if not 1 <= args.workers <= MAX_WORKERS:
        raise ValueError(f"--workers must be an integer in [1, {MAX_WORKERS}] (processes of a local Dask cluster; "
                         f"1: serial, no Dask), got {args.workers}")
    if args.scheduler is not None:
        if not _ADDRESS.match(args.scheduler):
            raise ValueError(f"--scheduler must be a Dask scheduler address [protocol://]host:port, e.g. "
                             f"tcp://127.0.0.1:8786, got {args.scheduler!r}")
        if args.workers != 1:
            raise ValueError("--workers applies to a local cluster; with --scheduler the cluster's workers are used: "
                             "omit --workers")
    if args.cache is not None:
        path = Path(args.cache)
        if path.exists() and not path.is_dir():
            raise ValueError(f"--cache {args.cache}: exists and is not a directory; give a folder for the task cache")
        if not path.resolve().parent.is_dir():
            raise ValueError(f"--cache {args.cache}: the folder {path.resolve().parent} does not exist")


#: The options of ``lmi-map --test dwell`` alone: attribute of ``args`` and default (given to the parser).
DWELL_OPTIONS = {"--dwell": ("dwell", None), "--dwell-form": ("dwell_form", "auto"),
                 "--dwell-start": ("dwell_start", "pieces"), "--dwell-interior": ("dwell_interior", False),
                 "--dwell-path": ("dwell_path", None), "--h-min": ("h_min", 1e-4), "--budget": ("budget", None),
                 "--time-varying": ("time_varying", False)}
#: The options of ``lmi-map`` that the dwell map does not use (it has its own solver, bisection and
#: certificates): attribute and default.
NOT_DWELL_OPTIONS = {"--backend": ("backend", None), "--refute": ("refute", False),
                     "--method": ("method", "bisection"), "--step": ("step", 0.025)}
#: The options of ``lmi-map --jacobian`` alone: attribute and default (given to the parser).
JACOBIAN_OPTIONS = {"--law": ("law", "common"), "--scales": ("scales", (1.0,)), "--tol-deg": ("tol_deg", 0.1),
                    "--polygon-tol": ("polygon_tol", 0.01), "--destabilising-only": ("destabilising_only", False),
                    "--dwell-rotation": ("dwell_rotation", False), "--rotation-test": ("rotation_test", None)}
#: The options of the scalar map that ``--jacobian`` does not use (its own bisection in degrees, the
#: first-order test over the polygon): attribute and default.
NOT_JACOBIAN_OPTIONS = {**NOT_DWELL_OPTIONS, "--test": ("test", "quadratic"), "--tol": ("tol", 0.001)}
#: Largest ``--tol-deg`` (degrees) and ``--polygon-tol`` (``||.||_2`` of ``M``) accepted.
MAX_TOL_DEG, MAX_POLYGON_TOL = 5.0, 0.1
#: Tests of (16) counted per scale of a rotation row when the map is sized (a bisection to 0.1 deg).
ROTATION_TESTS = 12
#: One multiplier test of the complex-gain channel (:mod:`repswitch.jacobian.kyp`) on the SISO loop's
#: ``n`` states, with the re-check on the two axes' ``2 n``: measured 5 s at ``n = 260`` (``N = 125``,
#: 2 shared cores), 0.12 s at ``n = 40``; time ``n^2`` between them, ``n^3`` counted beyond.
MULTIPLIER_ROTATION_TEST = Cost(260, 6.0, 3.0, 0.4e9, 1.0)
#: The options of ``certify`` that only the first-order backend uses: attribute and default.
FIRST_ORDER_OPTIONS = {"--rounds": ("rounds", 7), "--max-iter": ("max_iter", 200)}


def _given(args, options: dict) -> list[str]:
    """The options of ``options`` whose value in ``args`` is not their default."""
    return [option for option, (dest, default) in options.items() if getattr(args, dest) != default]


def _check_flags(args) -> None:
    """``lmi-map``'s options that only one kind of map uses, refused with the other, before anything is sized."""
    if args.jacobian is not None:
        given = _given(args, {**NOT_JACOBIAN_OPTIONS, **DWELL_OPTIONS})
        if given:
            raise ValueError(f"{', '.join(given)} {'does' if len(given) == 1 else 'do'} not apply to --jacobian (the "
                             f"rotation map bisects theta to --tol-deg with the --rotation-test of (16) over the "
                             f"polygon of rotations); omit {', '.join(given)}")
        return
    given = _given(args, JACOBIAN_OPTIONS)
    if given:
        raise ValueError(f"{', '.join(given)} {'applies' if len(given) == 1 else 'apply'} only to --jacobian "
                         f"rotation (the two-axis map); omit {', '.join(given)}")
    if args.test == "dwell":
        given = _given(args, NOT_DWELL_OPTIONS)
        if given:
            raise ValueError(f"{', '.join(given)} {'does' if len(given) == 1 else 'do'} not apply to --test dwell (it "
                             f"has its own barrier solver, bisection along --tol and chain certificates); omit "
                             f"{', '.join(given)}")
        return
    given = _given(args, DWELL_OPTIONS)
    if given:
        raise ValueError(f"{', '.join(given)} {'applies' if len(given) == 1 else 'apply'} only to --test dwell (the "
                         f"dwell-time map); with --test {args.test} omit {', '.join(given)}")


def _margin(args) -> float:
    """``--margin``, default 1e-6 for the quadratic and switched tests and 1e-9 for the dwell test."""
    if args.margin is not None:
        return args.margin
    return DWELL_MARGIN if getattr(args, "test", None) == "dwell" else DEFAULT_MARGIN


def _check_margin(margin) -> float:
    """``--margin`` as :func:`~repswitch.robustness.certificate.check_margin` accepts it, checked before any work."""
    from ..robustness.certificate import check_margin

    try:
        return check_margin(margin)
    except ValueError as exc:
        raise ValueError(f"--margin: {exc}") from None


def _progress(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def _common(p, N: int, N_help: str) -> None:
    p.add_argument("--N", type=int, default=None, help=f"samples per period of the PRC (default {N}: {N_help})")
    p.add_argument("--gain-at", choices=GAIN_AT, default=None,
                   help="where 1 + delta enters the plant realisation (same transfer function): 'output' reproduces the "
                        "paper's Fig. 8 exactly (C = 4: [-0.325, 0.3]); default 'input', the realisation certified at "
                        "the real N = 125 (notebooks 06 and 08); with --jacobian: where M enters, default both")
    p.add_argument("--backend", choices=BACKENDS, default=None,
                   help="multiplier + KYP Riccati certificate (default for --test quadratic), first-order "
                        "Lyapunov search (default for --test switched), or interior point through cvxpy (small N)")
    p.add_argument("--margin", type=float, default=None,
                   help="normalised LMI margin: smallest eigenvalue / mean eigenvalue of P (default 1e-6; "
                        "1e-9 for --test dwell, plus a rounding floor)")
    p.add_argument("--json", required=True, help="output JSON file")
    add_design_option(p)


def register(sub) -> None:
    p = sub.add_parser("lmi-map", help="largest certified delta interval for several gains C (Fig. 8)",
                       description="For each feedback gain C, search the largest interval [delta_min, "
                                   "delta_max] on which the Lyapunov test certifies the switched loop.")
    _common(p, MAP_N, "the paper's Fig. 8")
    p.add_argument("--gains", type=_gains, default=_gains("1,2,3,4,5,6,7,8,9,10"),
                   help="comma-separated gains C (default 1,...,10); with --design they replace the file's C, "
                        "which must then be a gain")
    p.add_argument("--method", choices=METHODS, default=NOT_DWELL_OPTIONS["--method"][1],
                   help="paper's fixed-step search or bisection along the same path; screened: the bisection on "
                        "the multiplier programme alone first, one Riccati certificate per leg (kyp backend; "
                        "several times faster at N = 125)")
    p.add_argument("--refute", action="store_true",
                   help="quadratic test, kyp backend: per gain, refute (16) with each certified bound moved out by "
                        "the resolution, else by twice it (refuted_min, refuted_max in the JSON: the map is then "
                        "decided to that distance; null where neither is refuted)")
    p.add_argument("--test", choices=KINDS + ("dwell",), default="quadratic",
                   help="common P (16), switched P_i (Daafouz et al. 2002), or dwell: the signals of the switching "
                        "law (closed for at least --dwell samples), constant delta, with destabilising bounds")
    p.add_argument("--step", type=float, default=NOT_DWELL_OPTIONS["--step"][1],
                   help="step of the linear search, in (0, 0.1] (paper: 0.025)")
    p.add_argument("--tol", type=float, default=0.001, help="resolution of the bisection, in (0, 0.1] (default 0.001)")
    d = p.add_argument_group("--test dwell")
    d.add_argument("--dwell", type=int, default=DWELL_OPTIONS["--dwell"][1],
                   help=f"minimum closed run of the switching law in samples, in [1, {MAX_DWELL}] (default --N)")
    d.add_argument("--dwell-form", choices=SEQUENCES + FORMS, default=DWELL_OPTIONS["--dwell-form"][1],
                   help="graph of the dwell-time Lyapunov function: Geromel-Colaneri, the future-dependent runs "
                        "graph, the cycle-boundary graph (solved by constraint generation), auto (gc, then runs "
                        "where gc falls short; runs only up to state dimension 80, N <= 35), or auto+cycles (auto, "
                        "then cycles)")
    d.add_argument("--dwell-start", choices=STARTS, default=DWELL_OPTIONS["--dwell-start"][1],
                   help="where the dwell pieces start: beyond pieces of (16) that extend the quadratic test's "
                        "bounds for [delta, 0] and [0, delta], both realisations (default), at those bounds "
                        "(quadratic), or at delta = 0")
    d.add_argument("--dwell-interior", action="store_true",
                   help="solve again by interior point (cvxpy/Clarabel, about 15 s each at N = 15) the frozen "
                        "problems the barrier method does not certify, where small enough (the gc graph up to "
                        "N = 26): more accurate near the boundary, slower")
    d.add_argument("--dwell-path", choices=FORMS, default=DWELL_OPTIONS["--dwell-path"][1],
                   help="then extend each side by intervals between frozen certificates of this graph with "
                        "interpolated matrices, instead of that graph's pieces (constant delta only; at N = 15 "
                        "gc: one to two minutes in all, cycles: about 20 s per 0.001)")
    d.add_argument("--h-min", type=float, default=DWELL_OPTIONS["--h-min"][1],
                   help="smallest half-width of a certified piece of delta, in (0, 0.1] (default 1e-4; larger: "
                        "faster, stops further from the boundary)")
    d.add_argument("--budget", type=float, default=DWELL_OPTIONS["--budget"][1],
                   help=f"seconds allowed per side of each gain for the certified pieces, > 0 and at most "
                        f"{MAX_SECONDS:g} / (2 x the number of gains) per worker (default: no limit)")
    d.add_argument("--time-varying", action="store_true",
                   help="also certify an interval for a delta varying arbitrarily in it (tv_delta_min/max)")
    j = p.add_argument_group("--jacobian rotation (repswitch.jacobian.maps)")
    j.add_argument("--jacobian", choices=("rotation",), default=None,
                   help="map the two image axes with the Jacobian error M = s R(theta) (the estimate turned by theta, "
                        "scaled by 1/s) instead of a gain error delta: per gain and realisation theta_max_deg "
                        "(certified by (16) at s = 1, theta varying in time), theta_unstable_deg (the destabilising "
                        "constant rotation, with its frozen eigenvalue) and the region (the same at every --scales)")
    j.add_argument("--law", choices=LAWS, default=JACOBIAN_OPTIONS["--law"][1],
                   help="one switch for both axes (default) or a switch per axis (the emulated test bed)")
    j.add_argument("--scales", type=_scales, default=JACOBIAN_OPTIONS["--scales"][1],
                   help="comma-separated scales s > 0 of the region, each in (0, 10] (default 1: the region is the "
                        "arc |theta| <= theta_max at s = 1)")
    j.add_argument("--tol-deg", type=float, default=JACOBIAN_OPTIONS["--tol-deg"][1],
                   help=f"resolution of the bisection on theta, degrees, in (0, {MAX_TOL_DEG:g}] (default 0.1)")
    j.add_argument("--destabilising-only", action="store_true",
                   help="the destabilising rotations and their frozen eigenvalues only, no certificate "
                        "(theta_max_deg null): seconds per gain at any N, where the first-order test of (16) on "
                        "the two axes takes hours (N = 125)")
    j.add_argument("--dwell-rotation", action="store_true",
                   help="also the largest constant rotation with a dwell certificate of the switching law's signals "
                        "(theta_dwell_deg; --law common, hold='period'; about a minute per row at N = 15)")
    j.add_argument("--rotation-test", choices=ROTATION_TESTS_OF, default=JACOBIAN_OPTIONS["--rotation-test"][1],
                   help="the test of (16) over the polygon of rotations: 'multiplier' (the complex-gain channel, "
                        "--law common only; default there) or 'first-order' (the two axes' states; default with "
                        "--law per-axis, hours at N = 125); both re-checked on the two-axis matrices built anew")
    j.add_argument("--polygon-tol", type=float, default=JACOBIAN_OPTIONS["--polygon-tol"][1],
                   help=f"largest distance ||.||_2 of the polygon of matrices M tested from the set of rotations, in "
                        f"(0, {MAX_POLYGON_TOL:g}] (default 0.01; smaller: more vertices, slower, closer)")
    par = p.add_argument_group("tasks (repswitch.robustness.maps.distributed)")
    par.add_argument("--workers", type=int, default=1,
                     help=f"run the legs of the searches (--test dwell: the gains' rows) on a local Dask cluster "
                          f"of this many processes, in [1, {MAX_WORKERS}] (default 1: serial, no Dask; needs "
                          f"repswitch[parallel])")
    par.add_argument("--scheduler", default=None,
                     help="run them on the Dask cluster whose scheduler is at this address (tcp://host:port)")
    par.add_argument("--cache", default=None,
                     help="folder of the per-task cache: an interrupted map resumes from its finished tasks")
    p.set_defaults(func=run_map)

    c = sub.add_parser("certify", help="certify quadratic stability (16) for one gain and interval",
                       description="Quadratic-stability certificate of the switched loop on "
                                   "[delta_min, delta_max], re-checked by eigvalsh.")
    _common(c, CERTIFY_N, "the paper's simulations")
    c.add_argument("--C", type=float, default=None, help="feedback gain (default 4, the paper's)")
    c.add_argument("--delta-min", type=float, default=-0.325)
    c.add_argument("--delta-max", type=float, default=0.3)
    c.add_argument("--test", choices=KINDS, default="quadratic")
    c.add_argument("--rounds", type=int, default=FIRST_ORDER_OPTIONS["--rounds"][1],
                   help="first-order: smoothing levels (budget)")
    c.add_argument("--max-iter", type=int, default=FIRST_ORDER_OPTIONS["--max-iter"][1],
                   help="first-order: L-BFGS iterations per level")
    c.add_argument("--refute", action="store_true",
                   help="kyp backend, quadratic test: if not certified, look for a refutation of (16) (the "
                        "multiplier test's dual, checked by numpy) and add it to the JSON")
    c.set_defaults(func=run_certify)


#: ``--N`` of ``lmi-map`` (Fig. 8) and of ``certify`` (the simulations' period) without ``--design``.
MAP_N, CERTIFY_N = 15, 125

#: The options a design file replaces (:func:`repswitch.cli.design.design_file`).
DESIGN_OPTIONS = {"--N": "N", "--C": "C"}


def _source(args, default_N: int):
    """``(N, source)``: the file of ``--design`` (read and checked) and its ``N``, else ``None`` and ``--N``
    (default ``default_N``)."""
    source = design_file(args, {option: dest for option, dest in DESIGN_OPTIONS.items() if hasattr(args, dest)})
    if source is not None:
        return source.design.N, source
    return check_int(default_N if args.N is None else args.N, "--N", minimum=1), None


def _design(N: int, source, C=None, option: str = "--C"):
    """The design analysed, built and checked before anything is sized, computed or printed
    (:func:`~repswitch.cli.design.checked_design`): the file's (``C`` replaced by the map's gain ``C``, if
    given), else the paper's (:meth:`~repswitch.design.ControllerDesign.paper`, the paper's ``Q``) with
    period ``N`` (:func:`~repswitch.cli.design.check_period`, ``--N``) and gain ``C`` (default 4), which
    ``option`` sets."""
    from dataclasses import replace

    from ..design import ControllerDesign
    from ..filters import paper_q
    from ..plants import endoscope_axis

    if source is not None:
        model = source.design.model
        make = (lambda: source.design) if C is None else (lambda: replace(source.design, C=C))
    else:
        model = endoscope_axis()          # the model of ControllerDesign.paper
        check_period(N, "--N", model, paper_q())
        make = lambda: ControllerDesign.paper(N, 4.0 if C is None else C, q=paper_q())   # noqa: E731
    return checked_design(make, model, {} if C is None else {"C": f"{option} {C:g}"})


def _states(source):
    """The :class:`~repswitch.cli.budget.StateCount` of the analysed loop (:func:`~repswitch.cli.budget.check_budget`)."""
    return ENDOSCOPE_STATES if source is None else loop_states(source.design)


def _backend(args) -> str:
    """The backend named on the command line, else the default for the test."""
    from ..robustness.maps.region import default_backend

    return args.backend if args.backend is not None else default_backend(args.test)


def run_dwell_map(args, N: int, source) -> int:
    """``lmi-map --test dwell``: certified and destabilising bounds per gain (module docstring)."""
    from ..robustness.maps.dwell import DwellSettings, dwell_map

    dwell = _check_dwell(args.dwell, N)
    h_min = _check_resolution(args.h_min, "--h-min", "smallest half-width of a certified piece of delta")
    budget = _check_budget(args.budget, len(args.gains), _workers(args))
    margin = _check_margin(_margin(args))
    settings = DwellSettings(dwell=dwell, gain_at=args.gain_at, form=args.dwell_form, margin=margin, tol=args.tol,
                             h_min=h_min, budget=budget, time_varying=args.time_varying, start=args.dwell_start,
                             interior=args.dwell_interior, path=args.dwell_path)
    design = _design(N, source)
    for C in args.gains:                              # every gain's design, before the map is sized
        _design(N, source, C, "--gains entry")
    _check_dwell_size(N, args, budget, _states(source))
    start = time.perf_counter()
    if args.workers == 1 and args.scheduler is None and args.cache is None:
        rows = dwell_map(design, args.gains, settings, progress=_progress)
    else:
        rows = _tasks(args, lambda distributed, client: distributed.run_dwell_grid(
            design, [N], args.gains, settings, client=client, cache=args.cache).rows[N])
    out = {"N": N, "test": "dwell", "dwell": dwell, "case": "constant delta", "gain_at": args.gain_at,
           "form": args.dwell_form, "start": args.dwell_start, "interior": args.dwell_interior, "path": args.dwell_path,
           "margin": margin,
           "tol": args.tol, "h_min": h_min, "budget": budget,
           "gains": rows, "seconds": time.perf_counter() - start, "design": record(design, source)}
    best = max((r for r in rows if r.get("certified_nominal")), key=lambda r: r["delta_max"] - r["delta_min"],
               default=None)
    out["best"] = None if best is None else {k: best[k] for k in ("C", "delta_min", "delta_max", "unstable_min",
                                                                  "unstable_max")}
    write_json(args.json, out)                       # atomic; non-finite numbers as null
    print(dumps({"json": args.json, "best": out["best"], "seconds": out["seconds"]}))
    return 0


#: Frozen dwell solves counted per side of a gain when ``--budget`` does not bound them (each about
#: one test of (16) with the kyp backend: the gc graph's four conditions on the loop's states)
DWELL_SOLVES_PER_SIDE = 20


def _check_dwell_size(N: int, args, budget, states) -> None:
    """``lmi-map --test dwell`` sized before any work, as the quadratic map (:func:`~repswitch.cli.budget.check_budget`):
    per gain, the bisections of (16) from ``delta = 0`` in both realisations (``--dwell-start`` other than
    zero), then per side ``--budget`` seconds, or :data:`DWELL_SOLVES_PER_SIDE` frozen solves without one."""
    legs = 0 if args.dwell_start == "zero" else 2 * (1 + 2 * math.ceil(math.log2(1.5 / args.tol))) + 2
    frozen = 0 if budget is not None else 2 * DWELL_SOLVES_PER_SIDE
    gains = len(args.gains)
    workers = _workers(args)
    tests = max(1, (legs + frozen) * gains)
    if budget is not None:        # the tests of (16) fit: the time left for the pieces bounds --budget
        spent = estimate(states.at(N), "kyp", "quadratic")[0] * tests
        largest = (MAX_SECONDS * workers - spent) / (2 * gains)
        if largest > 0 and budget > largest:
            raise ValueError(f"--budget must be a number of seconds > 0 and at most {largest:.4g} at --N {N}: the "
                             f"{tests} tests of (16) of the dwell map of {gains} gain(s) take about {spent:.0f} s of "
                             f"the limit of {MAX_SECONDS * workers:g} s on {workers} worker(s), 2 sides x {gains} "
                             f"gain(s) x --budget the rest; got {budget:g}")
    check_budget(N, "kyp", "quadratic", tests=tests, max_seconds=MAX_SECONDS * workers,
                 fixed_seconds=0.0 if budget is None else 2 * budget * gains,
                 what=f"the dwell map of {gains} gain(s) ({legs} tests of (16) and "
                      f"{'2 x --budget ' + format(budget, 'g') + ' s' if budget is not None else str(frozen) + ' frozen dwell solves'}"
                      " per gain)", states=states)


def run_map(args) -> int:
    from ..robustness.maps.region import MapSettings, gain_map

    N, source = _source(args, MAP_N)
    if source is not None and not isinstance(source.design.C, float):
        raise ValueError(f"--design {args.design}: lmi-map sweeps a gain C (--gains), and the file's C is dynamic "
                         "(num / den); give the file a gain C, or certify the dynamic C with `repswitch certify`")
    check_output_path(args.json, "--json")           # before any computation
    _check_resolution(args.tol, "--tol", "resolution of the bisection on delta in (-1, 1)")
    _check_resolution(args.step, "--step", "step of the linear search on delta in (-1, 1)")
    _check_parallel(args)
    _check_flags(args)
    if args.jacobian is not None:
        return run_jacobian_map(args, N, source)
    args.gain_at = _gain_at(args)
    if args.test == "dwell":
        return run_dwell_map(args, N, source)
    args.margin = _check_margin(_margin(args))
    args.backend = _backend(args)
    settings = MapSettings(method=args.method, kind=args.test, backend=args.backend, margin=args.margin,
                           step=args.step, tol=args.tol)
    _check_refute(args)
    design = _design(N, source)
    # sized before any work: a bisection is about 20 tests a gain, a linear search one per step;
    # on K local workers the wall time is about 1/K of the serial one (a cluster: up to MAX_WORKERS)
    per_gain = int(1.0 / args.step) if args.method == "linear" else 20
    check_budget(N, args.backend, args.test, tests=per_gain * len(args.gains), max_seconds=MAX_SECONDS * _workers(args),
                 states=_states(source))
    start = time.perf_counter()
    if args.workers == 1 and args.scheduler is None and args.cache is None:
        rows = gain_map(design, args.gains, settings, args.gain_at, progress=_progress)
    else:
        rows = _tasks(args, lambda distributed, client: distributed.gain_map(
            design, args.gains, settings, args.gain_at, client=client, cache=args.cache))
    if args.refute:
        _refute_rows(rows, design, args)
    out = {"N": N, "method": args.method, "test": args.test, "gain_at": args.gain_at, "backend": args.backend,
           "margin": args.margin, "step": args.step, "tol": args.tol, "gains": rows,
           "seconds": time.perf_counter() - start, "design": record(design, source)}
    best = max((r for r in rows if r["certified_nominal"]), key=lambda r: r["delta_max"] - r["delta_min"],
               default=None)
    out["best"] = None if best is None else {k: best[k] for k in ("C", "delta_min", "delta_max")}
    write_json(args.json, out)                       # atomic; non-finite numbers as null
    print(dumps({"json": args.json, "best": out["best"], "seconds": out["seconds"]}))
    return 0


def _gain_at(args) -> str:
    """``--gain-at``, default ``"input"`` (the maps of delta and ``certify``)."""
    return "input" if args.gain_at is None else args.gain_at


def run_jacobian_map(args, N: int, source) -> int:
    """``lmi-map --jacobian rotation``: certified and destabilising rotations per gain (module docstring)."""
    from ..jacobian.maps import RotationMapSettings, rotation_map

    if not (math.isfinite(args.tol_deg) and 0.0 < args.tol_deg <= MAX_TOL_DEG):
        raise ValueError(f"--tol-deg must be in (0, {MAX_TOL_DEG:g}] (resolution of the bisection on theta, degrees), "
                         f"got {args.tol_deg!r}")
    if not (math.isfinite(args.polygon_tol) and 0.0 < args.polygon_tol <= MAX_POLYGON_TOL):
        raise ValueError(f"--polygon-tol must be in (0, {MAX_POLYGON_TOL:g}] (distance of the polygon of M from the "
                         f"rotations, ||.||_2), got {args.polygon_tol!r}")
    margin = _check_margin(_margin(args))
    if args.dwell_rotation and args.law != "common":
        raise ValueError(f"--dwell-rotation applies to --law common (one switch for both axes), got --law {args.law}")
    if args.rotation_test == "multiplier" and args.law != "common":
        raise ValueError(f"--rotation-test multiplier applies to --law common (the complex-gain loops), got --law "
                         f"{args.law}; use --rotation-test first-order")
    settings = RotationMapSettings(law=args.law, scales=args.scales, tol=args.polygon_tol, tol_deg=args.tol_deg,
                                   margin=margin, certify=not args.destabilising_only, dwell=args.dwell_rotation,
                                   test=args.rotation_test)
    gain_ats = GAIN_AT if args.gain_at is None else (args.gain_at,)
    design = _design(N, source)
    if args.dwell_rotation:
        from ..jacobian.dwell import check_dwell_law

        try:
            check_dwell_law(design)
        except ValueError as exc:
            raise ValueError(f"--dwell-rotation: {exc}") from None
    for C in args.gains:                              # every gain's design, before the map is sized
        _design(N, source, C, "--gains entry")
    rows_count = len(args.gains) * len(gain_ats) * len(set(args.scales) | {1.0})
    n = 2 * _states(source).at(N)                     # the two axes' states
    per_test = (MULTIPLIER_ROTATION_TEST.at(n // 2)[0] if settings.test == "multiplier"
                else estimate(n, "first-order", "quadratic")[0])
    seconds = per_test * ROTATION_TESTS * rows_count
    limit = MAX_SECONDS * _workers(args)
    if seconds > limit and settings.certify:
        raise ValueError(f"--N {N}: the rotation map of {len(args.gains)} gain(s) x {len(gain_ats)} realisation(s) x "
                         f"{len(set(args.scales) | {1.0})} scale(s) ({ROTATION_TESTS} tests of (16) each, "
                         f"{settings.test} test, on the {n} states of the two axes) would need about {seconds:.0f} s (measured costs, "
                         f"repswitch.cli.budget); the limit is {limit:g} s on {_workers(args)} worker(s): fewer "
                         "--gains or --scales, a smaller --N, more --workers, or --destabilising-only")
    start = time.perf_counter()
    run = _tasks(args, lambda distributed, client: rotation_map(design, args.gains, gain_ats, settings,
                                                                client=client, cache=args.cache))
    out = {"N": N, "map": "jacobian", "jacobian": "rotation", "law": args.law, "gain_at": list(gain_ats),
           "scales": list(settings.scales), "tol_deg": args.tol_deg, "polygon_tol": args.polygon_tol, "margin": margin,
           "backend": settings.test if settings.certify else None, "certified": settings.certify,
           "dwell_rotation": settings.dwell, "gains": run.rows, "seconds": time.perf_counter() - start,
           "design": record(design, source)}
    write_json(args.json, out)                       # atomic; non-finite numbers as null
    print(dumps({"json": args.json, "seconds": out["seconds"],
                 "theta_max_deg": {g: {r["C"]: r["theta_max_deg"] for r in rows} for g, rows in run.rows.items()},
                 "theta_unstable_deg": {g: {r["C"]: r["theta_unstable_deg"] for r in rows}
                                        for g, rows in run.rows.items()}}))
    return 0


def _check_refute(args) -> None:
    """``--refute`` of lmi-map and certify: only for (16) with the kyp backend (clear message)."""
    if args.refute and (args.backend != "kyp" or args.test != "quadratic"):
        raise ValueError(f"--refute needs --backend kyp and --test quadratic (a refutation of (16) is the dual of "
                         f"the multiplier test), got --backend {args.backend} --test {args.test}")


def _refute_rows(rows, design, args) -> None:
    """``--refute``: each gain's certified bounds moved out by the resolution (else twice it), refuted or not
    (the loops of ``design`` with the rows' gains)."""
    from dataclasses import replace

    from ..robustness.quadratic.kyp import MultiplierTest
    from ..robustness.refute.multiplier import refuted_bounds

    step = args.step if args.method == "linear" else args.tol
    for r in rows:
        if not r["certified_nominal"]:
            r.update({"refuted_min": None, "refuted_max": None, "refutations": None})
            continue
        test = MultiplierTest(replace(design, C=r["C"]).polytope(args.gain_at), margin=args.margin)
        r.update(refuted_bounds(test, r["delta_min"], r["delta_max"], step))
        _progress(f"C = {r['C']:g}: [{r['delta_min']:+.4f}, {r['delta_max']:+.4f}] certified; refuted within two "
                  f"{'steps' if args.method == 'linear' else 'tolerances'} out: lower "
                  f"{'yes' if r['refuted_min'] is not None else 'no'}, upper {'yes' if r['refuted_max'] is not None else 'no'}")


def _tasks(args, run):
    """``run(distributed, client)`` as tasks (:mod:`repswitch.robustness.maps.distributed`): in this process
    (``client=None``) with ``--cache`` only, else on a local cluster of ``--workers`` or the cluster at
    ``--scheduler``; a progress bar on stderr."""
    from ..robustness.maps import distributed

    if args.workers == 1 and args.scheduler is None:
        return run(distributed, None)
    option = f"--workers {args.workers}" if args.scheduler is None else f"--scheduler {args.scheduler}"
    try:
        distributed.dask_distributed()
    except ImportError as exc:
        raise ValueError(f"{option} needs Dask: {exc}") from None
    with distributed.connect(args.workers, args.scheduler) as client:
        return run(distributed, client)


def run_certify(args) -> int:
    from ..closedloop import spectral_radius
    from ..robustness.certificate import NOT_CERTIFIED, LyapunovResult, unstable_vertex, unstable_vertex_message
    from ..robustness.polytope import check_interval
    from ..robustness.maps.region import make_test

    N, source = _source(args, CERTIFY_N)
    check_output_path(args.json, "--json")           # before any computation
    args.gain_at = _gain_at(args)
    args.margin = _check_margin(_margin(args))
    args.backend = _backend(args)
    C = 4.0 if args.C is None else check_finite(args.C, "--C")
    try:
        lo, hi = check_interval(args.delta_min, args.delta_max)
    except ValueError as exc:
        raise ValueError(f"--delta-min {args.delta_min:g} / --delta-max {args.delta_max:g}: {exc}") from None
    check_int(args.rounds, "--rounds", minimum=1)
    check_int(args.max_iter, "--max-iter", minimum=1)
    given = _given(args, FIRST_ORDER_OPTIONS)
    if given and args.backend != "first-order":
        raise ValueError(f"{', '.join(given)} {'applies' if len(given) == 1 else 'apply'} only to --backend "
                         f"first-order (its smoothing levels and iterations), got --backend {args.backend}")
    _check_refute(args)
    design = _design(N, source, None if source is not None else C)
    seconds, nbytes = check_budget(N, args.backend, args.test, states=_states(source))   # before the loop is built
    start = time.perf_counter()
    _progress(f"estimated {seconds:.0f} s and {nbytes / 1e9:.1f} GB for the {args.test} test with the {args.backend} "
              "backend (repswitch.cli.budget)")
    _progress(f"building the N = {N} loop ({'--design ' + args.design if source is not None else f'C = {C:g}'}, "
              f"delta in [{lo:g}, {hi:g}], gain at {args.gain_at})")
    modes = design.polytope(args.gain_at)
    _progress(f"closed-loop order {modes.n}: {modes.n * (modes.n + 1) // 2} unknowns per P; solving")
    budget = {"rounds": args.rounds, "max_iter": args.max_iter} if args.backend == "first-order" else {}
    bad = unstable_vertex(modes, lo, hi)
    if bad is None:
        test = make_test(modes, args.test, args.backend, args.margin, **budget)
        result = test(lo, hi)
    else:   # decided without a solver (and without the kyp backend's LFT, which a memory gate's loop is not)
        result = LyapunovResult(NOT_CERTIFIED, args.margin, None, None, args.backend, "unstable_vertex", [], 0.0,
                                (lo, hi), unstable_vertex_message(bad), 0)
    rho = {f"mode{m + 1}_delta{d:+g}": spectral_radius(A) for d in (lo, hi) for m, A in enumerate(modes.at(d))}
    out = result.summary()
    if args.refute and bad is not None:   # a vertex that is not Schur stable refutes (16)
        out.update({"refuted": True, "refutation_check": None,
                    "refutation": {"unstable_vertex": {"mode": bad[0] + 1, "delta": bad[1], "spectral_radius": bad[2]}}})
    elif args.refute:
        out.update(_refutation(test, lo, hi, result.certified))
    rec = record(design, source)
    out.update({"N": N, "C": rec["C"], "order": modes.n, "gain_at": args.gain_at, "test": args.test,
                "backend": args.backend,
                "vertex_spectral_radius": rho, "seconds": time.perf_counter() - start,
                "solve_seconds": result.seconds, "design": rec})
    write_json(args.json, out)                       # atomic; non-finite numbers as null
    _progress(f"{result.verdict}: {result.message}")
    keys = ("certified", "verdict", "margin", "solver_status", "seconds") + (("refuted",) if args.refute else ())
    print(dumps({k: out[k] for k in keys}))
    return 0


def _refutation(test, lo: float, hi: float, certified: bool) -> dict:
    """``refuted``, the independent check and the certificate of a refutation of (16) (``--refute``)."""
    from ..robustness.refute.multiplier import refute_quadratic

    if certified:                                   # a refutation cannot exist: not searched
        return {"refuted": False, "refutation_check": None, "refutation": None}
    _progress("not certified: looking for a refutation of (16) (the multiplier test's dual)")
    candidate, check = refute_quadratic(test, lo, hi)
    if check is not None:
        _progress(check.describe())
    else:
        _progress("no refutation found: (16) is undecided on this interval")
    return {"refuted": bool(check is not None and check.refutes),
            "refutation_check": None if check is None else check.summary(),
            "refutation": None if candidate is None else candidate.to_dict()}
