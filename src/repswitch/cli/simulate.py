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
from ..schemes import CSV_COLUMNS, SCHEMES, simulate
from ..switching import DEFAULT_KAPPA, DEFAULT_NOISE_STD, HOLDS, SwitchingLaw


#: Largest measurement noise (px) accepted: far beyond any image, small enough for finite signals.
MAX_NOISE_PX = 1e9


def register(sub) -> None:
    p = sub.add_parser("simulate", help="simulate a scheme on a scenario (Figs. 2, 5, 11, 12)",
                       description="Simulate one architecture of the paper on the endoscope axis "
                                   "Ts z^-4/(1 - z^-1), Ts = 0.04 s, and write every signal to a CSV.")
    p.add_argument("--scheme", choices=SCHEMES, default="switching")
    p.add_argument("--scenario", choices=sorted(SCENARIOS), default="fig5")
    p.add_argument("--delta", type=float, default=0.0, help="gain error of the plant, P = (1 + delta) P̂")
    p.add_argument("--C", type=float, default=4.0, help="standard feedback gain (paper: 4)")
    p.add_argument("--cref", type=float, default=4.0, help="feedforward gain (paper: 4)")
    p.add_argument("--N", type=int, default=None, help="samples per period (default: scenario period / Ts)")
    p.add_argument("--q", choices=("paper", "unit"), default="paper", help="robustness filter Q")
    p.add_argument("--sigma", type=float, default=None,
                   help=f"switch threshold on |S| (px samples); default {DEFAULT_KAPPA:g} standard deviations "
                        f"of S in steady state under {DEFAULT_NOISE_STD:g} px measurement noise")
    p.add_argument("--hold", choices=HOLDS, default="period",
                   help="switch closed one period per detection (default) or while |S| > sigma")
    p.add_argument("--noise-std", type=float, default=None, help="measurement noise (px) added to Yd")
    p.add_argument("--out", required=True, help="output CSV file")
    p.set_defaults(func=run)


def run(args) -> int:
    check_output_path(args.out, "--out")              # before any computation
    for value, option in ((args.C, "--C"), (args.cref, "--cref"), (args.delta, "--delta")):
        check_finite(value, option)
    if args.sigma is not None:
        check_positive(args.sigma, "--sigma")
    if args.noise_std is not None and not (math.isfinite(args.noise_std) and 0 <= args.noise_std <= MAX_NOISE_PX):
        raise ValueError(f"--noise-std must be a number of px in [0, {MAX_NOISE_PX:g}], got {args.noise_std:g}")
    changes = {} if args.noise_std is None else {"noise_std": args.noise_std}
    scenario = get_scenario(args.scenario, **changes)
    N = scenario.N if args.N is None else check_int(args.N, "--N", minimum=1)
    samples = int(round(scenario.duration / scenario.Ts)) + 1
    if N >= samples:   # checked before the PRC's memory of N samples is allocated
        raise ValueError(f"--N must be smaller than the run's {samples} samples (scenario {args.scenario}: "
                         f"{scenario.duration:g} s at Ts = {scenario.Ts:g} s), got {N}: the PRC would never "
                         "repeat a period")
    design = ControllerDesign(endoscope_axis(scenario.Ts), N, paper_q() if args.q == "paper" else unit_q(),
                              C=args.C, Cref=args.cref, hold=args.hold,
                              switching=None if args.sigma is None else SwitchingLaw(args.sigma, args.hold))
    with np.errstate(over="ignore", invalid="ignore"):   # a diverged loop is reported below, once
        res = simulate(args.scheme, scenario, design, delta=args.delta)
    noise = getattr(scenario, "noise_std", args.noise_std)
    check_finite_columns(res, CSV_COLUMNS, f"--scheme {args.scheme}, --C {args.C:g}, --cref {args.cref:g}, "
                                           f"--delta {args.delta:g}, "
                                           f"--noise-std {noise:g}, --N {N}")
    res.to_csv(args.out)
    summary = {"out": args.out, "scheme": args.scheme, "scenario": args.scenario, "delta": args.delta, "N": N,
               "samples": int(res.t.size), "peak_error_px": float(abs(res.error).max())}
    if args.scheme == "switching":
        summary["sigma"] = design.law.sigma
    print(dumps(summary))
    return 0
