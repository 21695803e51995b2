"""``repswitch simulate``: run one scheme of the paper on a named scenario and write a CSV."""
from __future__ import annotations

import math

import numpy as np

from .._validate import check_finite, check_int, check_positive
from ..filters import paper_q, unit_q
from ..design import ControllerDesign
from ..plants import endoscope_axis
from ..scenarios import SCENARIOS, get_scenario
from ..io.output import check_finite_columns, check_output_path, dumps
from ..io.traces import MAX_NOISE_PX
from .design import add_design_option, check_period, checked_design, design_file, record
from ..schemes import CSV_COLUMNS, SCHEMES, simulate
from ..switching import DEFAULT_KAPPA, DEFAULT_NOISE_STD, HOLDS, SwitchingLaw



def register(sub) -> None:
    p = sub.add_parser("simulate", help="simulate a scheme on a scenario (Figs. 2, 5, 11, 12)",
                       description="Simulate one architecture of the paper on the endoscope axis "
                                   "Ts z^-4/(1 - z^-1), Ts = 0.04 s, or on the design of --design FILE (the "
                                   "scenario then on its Ts and period N Ts, with the file's [scenario]), and "
                                   "write every signal to a CSV.")
    p.add_argument("--scheme", choices=SCHEMES, default="switching")
    p.add_argument("--scenario", choices=sorted(SCENARIOS), default="fig5")
    p.add_argument("--delta", type=float, default=0.0, help="gain error of the plant, P = (1 + delta) P̂")
    p.add_argument("--C", type=float, default=None, help="standard feedback gain (default 4, the paper's)")
    p.add_argument("--cref", type=float, default=None, help="feedforward gain (default 4, the paper's)")
    p.add_argument("--N", type=int, default=None, help="samples per period (default: scenario period / Ts)")
    p.add_argument("--q", choices=("paper", "unit"), default=None, help="robustness filter Q (default paper)")
    p.add_argument("--sigma", type=float, default=None,
                   help=f"switch threshold on |S| (px samples); default {DEFAULT_KAPPA:g} standard deviations "
                        f"of S in steady state under {DEFAULT_NOISE_STD:g} px measurement noise")
    p.add_argument("--hold", choices=HOLDS, default=None,
                   help="switch closed one period per detection (period, the default), while |S| > sigma (level) "
                        "or while |S| > sigma and bounded (event)")
    p.add_argument("--noise-std", type=float, default=None, help="measurement noise (px) added to Yd")
    add_design_option(p)
    p.add_argument("--out", required=True, help="output CSV file")
    p.set_defaults(func=run)


#: The options a design file replaces (:func:`repswitch.cli.design.design_file`).
DESIGN_OPTIONS = {"--C": "C", "--cref": "cref", "--N": "N", "--q": "q", "--sigma": "sigma", "--hold": "hold"}


def run(args) -> int:
    check_output_path(args.out, "--out")              # before any computation
    source = design_file(args, DESIGN_OPTIONS)
    check_finite(args.delta, "--delta")
    for value, option in ((args.C, "--C"), (args.cref, "--cref")):
        if value is not None:
            check_finite(value, option)
    if args.sigma is not None:
        check_positive(args.sigma, "--sigma")
    if args.noise_std is not None and not (math.isfinite(args.noise_std) and 0 <= args.noise_std <= MAX_NOISE_PX):
        raise ValueError(f"--noise-std must be a number of px in [0, {MAX_NOISE_PX:g}], got {args.noise_std:g}")
    if source is not None and args.noise_std is not None and "noise_std" in source.scenario_fields:
        raise ValueError(f"--noise-std cannot be combined with --design {args.design}, whose [scenario] sets "
                         "noise_std; change the file or leave out --noise-std")
    changes = {} if args.noise_std is None else {"noise_std": args.noise_std}
    scenario = get_scenario(args.scenario, **changes)
    if source is not None:
        scenario = source.scenario(scenario)
    samples = int(round(scenario.duration / scenario.Ts)) + 1
    longest = (samples - 1) // 2   # checked before the PRC's memory of N samples is allocated
    label = args.scenario + ("" if source is None else f" with the [scenario] of --design {args.design}")
    why = (f"the run of scenario {label} lasts {scenario.duration:g} s = {samples} samples at Ts = "
           f"{scenario.Ts:g} s, and the PRC needs two periods of N samples in it (one to learn, one to repeat)")
    if source is not None:
        design, N = source.design, source.design.N
        if N > longest:
            raise ValueError(f"--design {args.design}: its N = {N} is too long for the run: {why}, so N <= {longest}")
    else:
        model = endoscope_axis(scenario.Ts)
        q = unit_q() if args.q == "unit" else paper_q()
        N = scenario.N if args.N is None else check_int(args.N, "--N", minimum=1)
        check_period(N, "--N" if args.N is not None else "the scenario's N = period / Ts", model, q, longest, why)
        C = 4.0 if args.C is None else args.C
        Cref = 4.0 if args.cref is None else args.cref
        hold = "period" if args.hold is None else args.hold
        design = checked_design(
            lambda: ControllerDesign(model, N, q, C=C, Cref=Cref, hold=hold,
                                     switching=None if args.sigma is None else SwitchingLaw(args.sigma, hold)),
            model, {"C": f"--C {C:g}", "Cref": f"--cref {Cref:g}"})
    with np.errstate(over="ignore", invalid="ignore"):   # a diverged loop is reported below, once
        res = simulate(args.scheme, scenario, design, delta=args.delta)
    noise = getattr(scenario, "noise_std", args.noise_std)
    given = (f"--design {args.design}" if source is not None
             else f"--C {design.C:g}, --cref {design.Cref:g}")
    check_finite_columns(res, CSV_COLUMNS, f"--scheme {args.scheme}, {given}, --delta {args.delta:g}, "
                                           f"--noise-std {noise:g}, --N {N}")
    res.to_csv(args.out)
    summary = {"out": args.out, "scheme": args.scheme, "scenario": args.scenario, "delta": args.delta, "N": N,
               "samples": int(res.t.size), "peak_error_px": float(abs(res.error).max())}
    if args.scheme == "switching":
        summary["sigma"] = design.law.sigma
    summary["design"] = record(design, source)
    print(dumps(summary))
    return 0
