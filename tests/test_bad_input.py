"""Issue 10: a table of bad inputs, tried as a new user would, through the command line, the
notebook runner and the Python API.

Every row must give a clear error naming the parameter (one line, exit status 2 on the
command line; a ``ValueError`` in Python), never a traceback from inside numpy, scipy or
papermill, never a silent answer; and nothing may be written or changed: not the working
folder, not ``data/``.  ``test_the_table_covers_the_classes`` keeps the table honest
(at least 60 rows over at least 10 classes).
"""
from __future__ import annotations

import hashlib
import shutil
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.io.recordings import load_breathing, recordings
from repswitch.cli import main
from repswitch.predictive.eventswitch import EventSwitch
from repswitch.filters import ZeroPhaseFIR, paper_q
from repswitch.plants import DiscretePlant, endoscope_axis
from repswitch.prc import RepetitiveController
from repswitch.predictive.predictors import make_predictor
from repswitch.replay import estimate_period, replay
from repswitch.cli.budget import check_budget
from repswitch.robustness.polytope import loop_polytope
from repswitch.schemes import simulate_signals
from repswitch.signals import resample_linear
from repswitch.switching import SwitchingLaw
from repswitch.io.paths import data_dir

DATA = data_dir()
NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
TRACE = "open_loop_human"
EXT = recordings()[1].name          # the 138 s ExtMarker recording


def _snapshot(folder):
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture
def work(tmp_path):
    for name in (f"{TRACE}.csv", f"{TRACE}.json", EXT, EXT.replace(".csv", ".json")):
        shutil.copy(DATA / name, tmp_path / name)
    t = np.arange(0.0, 30.0, 0.04)
    (tmp_path / "empty.csv").write_text("")
    (tmp_path / "header.csv").write_text("t,y\n")
    (tmp_path / "binary.csv").write_bytes(bytes(range(256)) * 4)
    (tmp_path / "nan.csv").write_text("t,y\n" + "".join(f"{a:.2f},{'nan' if i == 9 else 1.0}\n" for i, a in enumerate(t)))
    (tmp_path / "back.csv").write_text("t,y\n" + "".join(f"{a:.2f},{np.sin(a)}\n" for a in np.r_[t[:50], t[40:]]))
    (tmp_path / "short.csv").write_text("t,y\n" + "".join(f"{a:.2f},{np.sin(a)}\n" for a in t[:20]))
    (tmp_path / "ms.csv").write_text("t,y\n" + "".join(f"{1e3 * a:.0f},{np.sin(a)}\n" for a in t))
    tg = np.r_[t[:300], t[300:] + 20.0]
    (tmp_path / "gap.csv").write_text("t,y\n" + "".join(f"{a:.2f},{np.sin(2 * np.pi * a / 5)}\n" for a in tg))
    noise = np.random.default_rng(0).standard_normal(t.size)
    (tmp_path / "noise.csv").write_text("t,y\n" + "".join(f"{a:.2f},{b}\n" for a, b in zip(t, noise)))
    (tmp_path / "words.csv").write_text("t,y\n" + "".join(f"{a:.2f},one\n" for a in t))
    (tmp_path / "sub").mkdir()
    return tmp_path


def R(*extra):
    """``repswitch replay`` of the emulator's open-loop trace."""
    return ["replay", "--trace", "{dir}/" + TRACE + ".csv", *extra, "--out", "{dir}/o.csv"]


def F(name, *extra):
    """``repswitch replay`` of a CSV made by the fixture."""
    return ["replay", "--trace", "{dir}/" + name, *extra, "--out", "{dir}/o.csv"]


def S(*extra):
    return ["simulate", *extra, "--out", "{dir}/s.csv"]


def C(*extra):
    return ["certify", "--N", "7", *extra, "--json", "{dir}/c.json"]


def M(*extra):
    return ["lmi-map", "--N", "7", *extra, "--json", "{dir}/m.json"]


# (class, argv with {dir} for the working folder, words the one-line message must contain)
CLI = [
    ("number out of range", S("--delta", "nan"), ["delta", "finite"]),
    ("number out of range", S("--C", "inf"), ["C"]),
    ("number out of range", S("--N", "0"), ["N", ">="]),
    ("number out of range", S("--N", "5"), ["N must be >= m + d"]),
    ("number out of range", R("--Ts", "0"), ["Ts", "> 0"]),
    ("number out of range", R("--Ts", "-0.04"), ["Ts", "> 0"]),
    ("number out of range", R("--scale", "0"), ["--scale", "non-zero"]),
    ("number out of range", R("--t-on", "nan"), ["t_on", "finite"]),
    ("not a number", S("--N", "abc"), ["--N", "invalid int value"]),
    ("not a number", S("--delta", "x"), ["--delta", "invalid float value"]),
    ("not a number", R("--period", "five"), ["--period", "number of seconds"]),
    ("not a number", ["simulate", "--scheme", "pid", "--out", "{dir}/s.csv"], ["--scheme", "invalid choice"]),
    ("unreadable input file", F("missing.csv"), ["--trace", "file not found"]),
    ("unreadable input file", F("sub"), ["--trace", "file not found"]),
    ("unreadable input file", F("empty.csv"), ["empty.csv"]),
    ("unreadable input file", F("header.csv"), ["header.csv"]),
    ("unreadable input file", F("binary.csv"), ["binary.csv"]),
    ("unreadable input file", F("words.csv"), ["words.csv"]),
    ("bad samples", F("nan.csv"), ["NaN"]),
    ("bad samples", F("back.csv"), ["increase"]),
    ("bad samples", F("short.csv", "--period", "5"), ["two periods"]),
    ("bad samples", F("gap.csv"), ["gap of 20.04 s", "hole"]),
    ("bad samples", F("ms.csv"), ["1000 loop periods", "--time-unit ms"]),
    ("output would destroy or cannot be written", F(TRACE + ".csv")[:-1] + ["{dir}/" + TRACE + ".csv"], ["--out", "input"]),
    ("output would destroy or cannot be written", S()[:-1] + ["{dir}/nowhere/s.csv"], ["--out", "does not exist"]),
    ("output would destroy or cannot be written", S()[:-1] + ["{dir}/sub"], ["--out", "directory"]),
    ("output would destroy or cannot be written", S()[:-1] + [str(DATA / "x.csv")], ["--out", "data directory"]),
    ("output would destroy or cannot be written", C()[:-1] + ["{dir}/sub"], ["--json", "directory"]),
    ("period", R("--period", "0"), ["--period", "> 0"]),
    ("period", R("--period", "-5"), ["--period", "> 0"]),
    ("period", R("--period", "inf"), ["--period", "> 0"]),
    ("period", F("noise.csv"), ["no periodicity", "--period SECONDS"]),
    ("period", F("noise.csv", "--period", "auto"), ["no periodicity"]),
    ("noise level", R("--noise-std", "0"), ["--noise-std", "> 0 px for the switching scheme"]),
    ("noise level", R("--noise-std", "-1"), ["--noise-std", ">= 0"]),
    ("noise level", R("--noise-std", "nan"), ["--noise-std"]),
    ("size beyond the machine", S("--N", "10000000"), ["--N must be smaller than the run's 2501 samples"]),
    ("size beyond the machine", S("--N", "2501"), ["--N must be smaller"]),
    ("robustness parameters", C("--margin", "1e-20"), ["margin", "[1e-09, 1)"]),
    ("robustness parameters", C("--margin", "1"), ["margin", "[1e-09, 1)"]),
    ("robustness parameters", C("--delta-min", "0.3", "--delta-max", "-0.3"), ["delta"]),
    ("robustness parameters", C("--delta-min", "nan"), ["delta"]),
    ("robustness parameters", M("--gains", "a,b"), ["--gains", "comma-separated"]),
    ("robustness parameters", M("--gains", "4", "--tol", "10"), ["--tol", "(0, 0.1]"]),
    ("robustness parameters", M("--gains", "4", "--method", "linear", "--step", "0"), ["--step", "(0, 0.1]"]),
    ("robustness parameters", ["lmi-map", "--N", "0", "--gains", "4", "--json", "{dir}/m.json"], ["--N", ">= 1"]),
    ("robustness parameters", M("--gains", "4", "--workers", "0"), ["--workers", "[1, 64]"]),
    ("robustness parameters", M("--gains", "4", "--workers", "two"), ["--workers", "invalid int value"]),
    ("robustness parameters", M("--gains", "4", "--scheduler", "tcp://"), ["--scheduler", "host:port"]),
    ("robustness parameters", M("--gains", "4", "--cache", "{dir}/nowhere/c"), ["--cache", "does not exist"]),
    ("diverged or unstable loop", S("--C", "-400"), ["diverged", "--C -400"]),
    ("diverged or unstable loop", S("--noise-std", "1e308"), ["diverged"]),
    ("diverged or unstable loop", S("--delta", "3"), ["unstable", "--delta 3"]),
    ("diverged or unstable loop", R("--delta", "5"), ["diverged", "--delta 5"]),
    ("ExtMarker recording", F(EXT, "--axis", "w"), ["axis"]),
    ("ExtMarker recording", F(EXT, "--peak-to-peak", "0"), ["peak_to_peak"]),
    ("ExtMarker recording", F(EXT, "--peak-to-peak", "-3"), ["peak_to_peak"]),
    ("ExtMarker recording", F(EXT, "--Ts", "10"), ["Ts must be in"]),
]


@pytest.mark.parametrize("cls, argv, words", CLI, ids=[f"{c}#{i}" for i, (c, _, _) in enumerate(CLI)])
def test_command_line_bad_input_is_one_line_exit_2_and_writes_nothing(work, capsys, cls, argv, words):
    before, data_before = _snapshot(work), _snapshot(DATA)
    argv = [a.replace("{dir}", str(work)) for a in argv]
    with pytest.raises(SystemExit) as exc:          # any other exception is a traceback: a failure
        main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert exc.value.code == 2 and out == "", (out, err)
    assert "Traceback" not in err and lines, err
    line = lines[-1]                                 # certify / lmi-map may print progress lines first
    assert line.startswith(f"repswitch {argv[0]}: error: "), line
    for word in words:
        assert word in line, (word, line)
    assert _snapshot(work) == before and _snapshot(DATA) == data_before


# ----------------------------------------------------------------------- notebook runner
RUNNER = [
    ("notebook runner", ["book", "run", "02_prc_stability", "-p", "Nn=100"], ["no parameter 'Nn'"]),
    ("notebook runner", ["book", "run", "02_prc_stability", "-p", "pole_deltas=0.2"], ["must be a list", "pole_deltas=[0.2]"]),
    ("notebook runner", ["book", "run", "02_prc_stability", "-p", "N=12.5"], ["must be an integer"]),
    ("notebook runner", ["book", "run", "02_prc_stability", "-p", "pole_deltas=[0.2"], ["not a YAML value"]),
    ("notebook runner", ["book", "run", "02_prc_stability", "-p", "N"], ["KEY=VALUE"]),
    ("notebook runner", ["book", "run", "99_nothing"], ["no such notebook"]),
]


@pytest.mark.parametrize("cls, argv, words", RUNNER, ids=[f"{c}#{i}" for i, (c, _, _) in enumerate(RUNNER)])
def test_notebook_runner_bad_input_is_one_line_before_any_kernel(tmp_path, capsys, cls, argv, words):
    out_dir = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        main(argv + ["--out", str(out_dir), "--notebooks", str(NOTEBOOKS)])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and "Traceback" not in err[0]
    for word in words:
        assert word in err[0], (word, err)
    assert not out_dir.exists() or not any(out_dir.iterdir())


# ----------------------------------------------------------------------------- Python API
AXIS = endoscope_axis()
DESIGN15 = ControllerDesign(AXIS, 15, paper_q())
API = [
    ("python: plant and filter", lambda: DiscretePlant(b=[0.04], a=[0.0, 1.0], d=4, Ts=0.04), ["a"]),
    ("python: plant and filter", lambda: DiscretePlant(b=[0.04], a=[1.0, -1.0], d=-1, Ts=0.04), ["d"]),
    ("python: plant and filter", lambda: DiscretePlant(b=[0.04], a=[1.0, -1.0], d=4, Ts=0.0), ["Ts"]),
    ("python: plant and filter", lambda: ZeroPhaseFIR([0.2, 0.8]), ["odd length"]),
    ("python: plant and filter", lambda: ZeroPhaseFIR([0.1, 0.8, 0.2]), ["symmetric"]),
    ("python: plant and filter", lambda: ZeroPhaseFIR([np.nan]), ["finite"]),
    ("python: controller", lambda: RepetitiveController(AXIS, 6, paper_q()), ["N must be >= m + d"]),
    ("python: controller", lambda: RepetitiveController(AXIS, 15.5, paper_q()), ["N must be an integer"]),
    ("python: controller", lambda: RepetitiveController("P", 15), ["model must be a DiscretePlant"]),
    ("python: controller", lambda: RepetitiveController(AXIS.with_gain_error(0.2), 15), ["nominal"]),
    ("python: controller", lambda: SwitchingLaw(0.0), ["sigma", "> 0"]),
    ("python: controller", lambda: SwitchingLaw(1.0, "always"), ["hold"]),
    ("python: controller", lambda: EventSwitch(noise_std=-1.0), ["noise_std", ">= 0"]),
    ("python: controller", lambda: make_predictor("oracle", 4), ["oracle"]),
    ("python: simulation", lambda: simulate_signals("prc", DESIGN15, np.zeros(100), np.zeros(99)), ["same length"]),
    ("python: simulation", lambda: simulate_signals("prc", DESIGN15, np.zeros(100), np.full(100, np.nan)), ["finite"]),
    ("python: simulation", lambda: simulate_signals("lqr", DESIGN15, np.zeros(100), np.zeros(100)), ["scheme"]),
    ("python: simulation", lambda: simulate_signals("prc", DESIGN15, np.zeros(100), np.zeros(100), delta=[]), ["delta"]),
    ("python: simulation", lambda: simulate_signals("prc", DESIGN15, np.zeros(10), np.zeros(10)), ["N = 15", "samples"]),
    ("python: simulation", lambda: replay(np.zeros(100), 0.04, "switching", ControllerDesign.for_recording(5.0, 0.04)), ["two periods"]),
    ("python: motion", lambda: estimate_period(np.ones(30), 0.04), ["too short"]),
    ("python: motion", lambda: estimate_period(np.zeros(3000), 0.04), ["no periodicity"]),
    ("python: motion", lambda: resample_linear([0.0, 1.0, 1.0], [0.0, 1.0, 2.0], 0.04), ["increase"]),
    ("python: motion", lambda: resample_linear([0.0, 1.0], [0.0], 0.04), ["same length"]),
    ("python: motion", lambda: load_breathing(recordings()[0], axis="q"), ["axis"]),
    ("python: motion", lambda: load_breathing(recordings()[0], Ts=50.0), ["Ts must be in"]),
    ("python: robustness", lambda: loop_polytope(ControllerDesign.paper(15, 4.0), gain_at="middle"), ["gain_at"]),
    ("python: robustness", lambda: loop_polytope(ControllerDesign.paper(0, 4.0)), ["N must be >= 1"]),
    ("python: robustness", lambda: check_budget(2000, "kyp"), ["--N 2000", "GB", "--N <="]),
    ("python: robustness", lambda: check_budget(15, "mosek"), ["backend must be one of"]),
]


@pytest.mark.parametrize("cls, call, words", API, ids=[f"{c}#{i}" for i, (c, _, _) in enumerate(API)])
def test_python_bad_input_is_a_value_error_naming_the_parameter(cls, call, words):
    with pytest.raises(ValueError) as exc:          # a numpy/scipy error instead is a failure
        call()
    message = str(exc.value)
    assert "\n" not in message.strip(), message
    for word in words:
        assert word in message, (word, message)


def test_the_table_covers_the_classes():
    rows = CLI + RUNNER + API
    classes = Counter(c for c, _, _ in rows)
    assert len(rows) >= 60 and len(classes) >= 10, (len(rows), classes)
