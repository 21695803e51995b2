"""Bad input on the command line: one table of what a new user might type.

Every row of ``CLI`` runs ``repswitch.cli.main`` in a working folder of copied traces and
hand-made CSV files (the fixture ``work``, also the current directory) and must give exit
status 2 and one line ``repswitch <command>: error: ...`` naming the parameter (``certify`` and
``lmi-map`` may print progress lines before it), nothing on standard output, no traceback, and
write or change nothing: not the working folder, not ``data/``.  The tests after the table are
the faults that need their own setting: a tampered ``data/`` copy, an OS or memory error raised
inside a command, a disk that fills during a write, Dask missing.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

import repswitch.cli.simulate as cli_simulate
from repswitch.cli import main
from repswitch.io.recordings import recordings
from repswitch.io.paths import data_dir
from repswitch.scenarios import breathing

DATA = data_dir()
NOTEBOOKS = Path(__file__).resolve().parents[2] / "notebooks"
TRACE = "open_loop_human"
EXT = recordings()[1].name          # the 138 s ExtMarker recording
TS = 0.04


NOTEBOOK = """---
jupytext:
  text_representation:
    extension: .md
    format_name: myst
kernelspec:
  display_name: Python 3
  language: python
  name: python3
---

```{code-cell} ipython3
:tags: [parameters]

results_json = RESULTS
```

```{code-cell} ipython3
open(results_json, "w").write("{}")
```
"""


def _snapshot(folder):
    """``{name: (sha256, mtime_ns)}`` of every file under ``folder``."""
    return {str(p.relative_to(folder)): (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _csv(path, t, y):
    np.savetxt(path, np.c_[t, y], delimiter=",", header="t,y", comments="")


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A working folder (and current directory) with copies of a recorded trace and of an
    ExtMarker recording, and CSV files a user might write."""
    monkeypatch.chdir(tmp_path)
    for name in (f"{TRACE}.csv", f"{TRACE}.json", EXT, EXT.replace(".csv", ".json")):
        shutil.copy(DATA / name, tmp_path / name)
    t = np.arange(0.0, 30.0, TS)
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
    _csv(tmp_path / "clean.csv", t, breathing(t, 5.0))                  # a 5 s breathing motion
    _csv(tmp_path / "breathing_ms.csv", 1e3 * t, breathing(t, 5.0))     # its time in ms
    _csv(tmp_path / "breathing_gap.csv", tg, breathing(tg, 5.0))        # a 20 s hole in it
    (tmp_path / "sub").mkdir()
    (tmp_path / "nb_expr").mkdir()      # a notebook whose results name is an expression leading out of --out
    (tmp_path / "nb_expr" / "98_expr.md").write_text(NOTEBOOK.replace("RESULTS", '"../" + "victim.json"'))
    (tmp_path / "victim.json").write_text("keep")
    side = (DATA / f"{TRACE}.json").read_text()
    for name, text in (("side_list", "[]"), ("side_cols", side.replace('"columns": [', '"columns": 5, "x": [')),
                       ("side_noise", side.replace('"detection_noise_std_px": ', '"detection_noise_std_px": "0.2", "x": ')),
                       ("side_period", side.replace('"period_s": 5.0', '"period_s": -5.0'))):
        shutil.copy(DATA / f"{TRACE}.csv", tmp_path / f"{name}.csv")
        (tmp_path / f"{name}.json").write_text(text)
    meta = json.loads(side)
    for name, change in (("side_timecol", {"time_column": "tt"}), ("side_ts", {"sampling_period_s": 0.05}),
                         ("side_ms", {"units": {**meta["units"], "t": "ms"}}),
                         ("side_huge", {"emulator": {**meta["emulator"], "parameters": {
                             **meta["emulator"]["parameters"], "detection_noise_std_px": 1e308}}})):
        shutil.copy(DATA / f"{TRACE}.csv", tmp_path / f"{name}.csv")
        (tmp_path / f"{name}.json").write_text(json.dumps({**meta, **change}))
    shutil.copy(DATA / f"{TRACE}.csv", tmp_path / "side_dir.csv")
    (tmp_path / "side_dir.json").mkdir()
    return tmp_path


def R(*extra):
    """``repswitch replay`` of the emulator's open-loop trace."""
    return ["replay", "--trace", "{dir}/" + TRACE + ".csv", *extra, "--out", "{dir}/o.csv"]


def T(*extra):
    """``repswitch replay`` of the emulator's open-loop trace, ``--out`` in ``extra``."""
    return ["replay", "--trace", "{dir}/" + TRACE + ".csv", *extra]


def F(name, *extra):
    """``repswitch replay`` of a CSV made by the fixture."""
    return ["replay", "--trace", "{dir}/" + name, *extra, "--out", "{dir}/o.csv"]


def W(name, *extra):
    """``repswitch replay`` of a CSV made by the fixture, on paths relative to the working folder."""
    return ["replay", "--trace", name, *extra, "--out", "out.csv"]


def S(*extra):
    return ["simulate", *extra, "--out", "{dir}/s.csv"]


def C(*extra):
    return ["certify", "--N", "7", *extra, "--json", "{dir}/c.json"]


def M(*extra):
    return ["lmi-map", "--N", "7", *extra, "--json", "{dir}/m.json"]


def B(*extra):
    """``repswitch book run`` into ``{dir}/out``: refused before any kernel starts."""
    return ["book", "run", *extra, "--out", "{dir}/out", "--notebooks", str(NOTEBOOKS)]


# (class, argv with {dir} for the working folder, words the one-line message must contain)
CLI = [
    ("number out of range", S("--delta", "nan"), ["--delta", "finite"]),
    ("number out of range", S("--C", "inf"), ["--C", "finite"]),
    ("number out of range", S("--cref", "nan"), ["--cref", "finite"]),
    ("number out of range", S("--sigma", "0"), ["--sigma", "> 0"]),
    ("number out of range", S("--sigma", "nan"), ["--sigma"]),
    ("number out of range", S("--N", "0"), ["N", ">="]),
    ("number out of range", S("--N", "5"), ["N must be >= m + d"]),
    ("number out of range", R("--Ts", "0"), ["Ts", "> 0"]),
    ("number out of range", R("--Ts", "-0.04"), ["Ts", "> 0"]),
    ("number out of range", R("--scale", "0"), ["--scale", "non-zero"]),
    ("number out of range", R("--t-on", "nan"), ["--t-on", "finite"]),
    ("not a number", S("--N", "abc"), ["--N", "invalid int value"]),
    ("not a number", S("--delta", "x"), ["--delta", "invalid float value"]),
    ("not a number", R("--period", "five"), ["--period", "number of seconds"]),
    ("not a number", ["simulate", "--scheme", "pid", "--out", "{dir}/s.csv"], ["--scheme", "invalid choice"]),
    ("unreadable input file", F("missing.csv"), ["--trace", "file not found"]),
    ("unreadable input file", F("sub"), ["--trace", "is a directory"]),
    ("unreadable input file", F("empty.csv"), ["empty.csv"]),
    ("unreadable input file", F("header.csv"), ["header.csv"]),
    ("unreadable input file", F("binary.csv"), ["binary.csv"]),
    ("unreadable input file", F("words.csv"), ["words.csv"]),
    ("bad samples", F("nan.csv"), ["NaN"]),
    ("bad samples", F("back.csv"), ["increase"]),
    ("bad samples", F("short.csv", "--period", "5"), ["two periods"]),
    ("bad samples", F("gap.csv"), ["gap of 20.04 s", "hole"]),
    ("bad samples", F("ms.csv"), ["1000 loop periods", "--time-unit ms"]),
    ("bad samples", W("breathing_ms.csv"), ["1000 loop periods"]),
    ("bad samples", W("breathing_gap.csv"), ["the recording has a hole"]),
    ("output would destroy or cannot be written", F(TRACE + ".csv")[:-1] + ["{dir}/" + TRACE + ".csv"], ["--out", "input"]),
    ("output would destroy or cannot be written", S()[:-1] + ["{dir}/nowhere/s.csv"], ["--out", "does not exist"]),
    ("output would destroy or cannot be written", S()[:-1] + ["{dir}/sub"], ["--out", "directory"]),
    ("output would destroy or cannot be written", S()[:-1] + [str(DATA / "x.csv")], ["--out", "data directory"]),
    ("output would destroy or cannot be written", C()[:-1] + ["{dir}/sub"], ["--json", "directory"]),
    ("output would destroy or cannot be written", T("--out", "{dir}/" + TRACE + ".csv"), ["--out", "input", TRACE + ".csv"]),
    ("output would destroy or cannot be written", T("--out", "{dir}/" + TRACE + ".json"), ["--out", "sidecar", TRACE + ".json"]),
    ("output would destroy or cannot be written", T("--out", "{dir}/./sub/../" + TRACE + ".csv"), ["--out", "input"]),
    ("output would destroy or cannot be written", T("--out", "{dir}/missing/out.csv"), ["--out", "does not exist"]),
    ("output would destroy or cannot be written", T("--out", "{dir}"), ["--out", "directory"]),
    ("output would destroy or cannot be written", T("--out", str(DATA / "new_output.csv")), ["--out", "data directory"]),
    ("output would destroy or cannot be written", ["simulate", "--out", str(DATA / "fig13a_prc.csv")], ["--out", "data directory"]),
    ("output would destroy or cannot be written", ["simulate", "--out", "{dir}/missing/out.csv"], ["--out", "does not exist"]),
    ("output would destroy or cannot be written", M("--gains", "4")[:-1] + ["{dir}/missing/m.json"], ["--json", "does not exist"]),
    ("output would destroy or cannot be written", C()[:-1] + [str(DATA / "c.json")], ["--json", "data directory"]),
    ("period", R("--period", "0"), ["--period", "> 0"]),
    ("period", R("--period", "-5"), ["--period", "> 0"]),
    ("period", R("--period", "inf"), ["--period", "> 0"]),
    ("period", F("noise.csv"), ["no periodicity", "--period SECONDS"]),
    ("period", F("noise.csv", "--period", "auto"), ["no periodicity"]),
    ("period", W("noise.csv"), ["no periodicity found"]),
    ("period", W("clean.csv", "--period", "0"), ["--period must be a number of seconds > 0"]),
    ("noise level", R("--noise-std", "0"), ["--noise-std", "> 0 px for the switching scheme"]),
    ("noise level", R("--noise-std", "-1"), ["--noise-std", "[0, 1e+09]"]),
    ("noise level", R("--noise-std", "nan"), ["--noise-std"]),
    ("noise level", W("clean.csv", "--noise-std", "0"), ["--noise-std must be > 0 px for the switching scheme"]),
    ("noise level", W("clean.csv", "--noise-std", "-1", "--scheme", "predictive"), ["--noise-std must be a number of px in [0, 1e+09]"]),
    ("size beyond the machine", S("--N", "10000000"), ["--N must be an integer in [7, 1250]", "2501 samples"]),
    ("size beyond the machine", S("--N", "2501"), ["--N must be an integer in [7, 1250]"]),
    ("robustness parameters", C("--margin", "1e-20"), ["margin", "[1e-09, 1)"]),
    ("robustness parameters", ["certify", "--N", "15", "--margin", "1e-20", "--json", "{dir}/c.json"],
     ["margin must be a number in [1e-09, 1)", "1e-20"]),
    ("robustness parameters", C("--margin", "1"), ["margin", "[1e-09, 1)"]),
    ("robustness parameters", C("--delta-min", "0.3", "--delta-max", "-0.3"), ["delta"]),
    ("robustness parameters", C("--delta-min", "nan"), ["delta"]),
    ("robustness parameters", M("--gains", "a,b"), ["--gains", "comma-separated"]),
    ("robustness parameters", ["lmi-map", "--gains", "a,b", "--json", "{dir}/m.json"], ["--gains", "comma-separated", "'a,b'"]),
    ("robustness parameters", ["lmi-map", "--gains", ",", "--json", "{dir}/m.json"], ["--gains", "at least one"]),
    ("robustness parameters", ["lmi-map", "--gains", "1,nan", "--json", "{dir}/m.json"], ["--gains", "finite"]),
    ("robustness parameters", M("--gains", "4", "--tol", "10"), ["--tol", "(0, 0.1]"]),
    ("robustness parameters", M("--gains", "4", "--tol", "0"), ["--tol", "(0, 0.1]"]),
    ("robustness parameters", M("--gains", "4", "--tol", "-1e-3"), ["--tol"]),
    ("robustness parameters", M("--gains", "4", "--tol", "inf"), ["--tol"]),
    ("robustness parameters", M("--gains", "4", "--method", "linear", "--step", "0"), ["--step", "(0, 0.1]"]),
    ("robustness parameters", M("--gains", "4", "--method", "linear", "--step", "5"), ["--step", "(0, 0.1]"]),
    ("robustness parameters", ["lmi-map", "--N", "0", "--gains", "4", "--json", "{dir}/m.json"], ["--N", ">= 1"]),
    ("robustness parameters", M("--jacobian", "rotation", "--gains", "4", "--tol-deg", "0"),
     ["--tol-deg must be in (0, 5]", "degrees", "got 0.0"]),
    ("robustness parameters", M("--jacobian", "rotation", "--gains", "4", "--tol-deg", "nan"), ["--tol-deg must be in"]),
    ("robustness parameters", M("--jacobian", "rotation", "--gains", "4", "--polygon-tol", "0.5"),
     ["--polygon-tol must be in (0, 0.1]", "got 0.5"]),
    ("robustness parameters", M("--jacobian", "rotation", "--gains", "4", "--scales", "1,-0.5"),
     ["--scales must list scales s in (0, 10]", "'1,-0.5'"]),
    ("robustness parameters", M("--jacobian", "rotation", "--gains", "4", "--scales", "a"), ["--scales", "numbers"]),
    ("robustness parameters", M("--jacobian", "rotation", "--gains", "4", "--law", "both"), ["--law", "invalid choice"]),
    ("robustness parameters", M("--jacobian", "scale", "--gains", "4"), ["--jacobian", "invalid choice"]),
    ("robustness parameters", ["lmi-map", "--jacobian", "rotation", "--rotation-test", "first-order", "--N", "125",
                               "--json", "{dir}/m.json"],
     ["--N 125: the rotation map of 10 gain(s) x 2 realisation(s)", "first-order test", "the limit is 3600 s",
      "--workers"]),
    ("robustness parameters", ["lmi-map", "--jacobian", "rotation", "--N", "1000", "--json", "{dir}/m.json"],
     ["--N 1000: the rotation map of 10 gain(s) x 2 realisation(s)", "multiplier test", "the limit is 3600 s"]),
    ("robustness parameters", M("--gains", "4", "--workers", "0"), ["--workers", "[1, 64]"]),
    ("robustness parameters", M("--gains", "4", "--workers", "65"), ["--workers", "[1, 64]"]),
    ("robustness parameters", M("--gains", "4", "--workers", "two"), ["--workers", "invalid int value"]),
    ("robustness parameters", M("--gains", "4", "--scheduler", "tcp://"), ["--scheduler", "host:port"]),
    ("robustness parameters", M("--gains", "4", "--scheduler", "nowhere"), ["--scheduler", "host:port"]),
    ("robustness parameters", M("--gains", "4", "--scheduler", "tcp://127.0.0.1:8786", "--workers", "2"),
     ["--workers", "--scheduler"]),
    ("robustness parameters", M("--gains", "4", "--cache", "{dir}/" + TRACE + ".csv"), ["--cache", "not a directory"]),
    ("robustness parameters", M("--gains", "4", "--cache", "{dir}/nowhere/c"), ["--cache", "does not exist"]),
    ("robustness parameters", M("--gains", "4", "--cache", "{dir}/missing/cache"), ["--cache", "does not exist"]),
    ("diverged or unstable loop", S("--C", "-400"), ["C must not destabilise the model", "C = -400", "pole"]),
    ("number out of range", S("--noise-std", "1e308"), ["--noise-std", "[0, 1e+09]"]),
    ("number out of range", S("--noise-std", "-0.1"), ["--noise-std", "[0, 1e+09]"]),
    ("diverged or unstable loop", S("--C", "40"), ["C must not destabilise the model", "C = 40", "pole"]),
    ("diverged or unstable loop", S("--delta", "3"), ["unstable", "--delta 3"]),
    ("diverged or unstable loop", R("--delta", "5"), ["diverged", "--delta 5", "--noise-std"]),
    ("ExtMarker recording", F(EXT, "--axis", "w"), ["axis"]),
    ("ExtMarker recording", F(EXT, "--peak-to-peak", "0"), ["--peak-to-peak", "[1e-06, 1e+09]"]),
    ("ExtMarker recording", F(EXT, "--peak-to-peak", "-3"), ["--peak-to-peak", "[1e-06, 1e+09]"]),
    ("ExtMarker recording", F(EXT, "--Ts", "10"), ["--Ts must be < 0.1113 s", "replay has no --C"]),
    ("ExtMarker recording", F(EXT, "--Ts", "0.0001"), ["--Ts 0.0001 s", "Ts must be in", EXT]),
    ("notebook runner", B("02_prc_stability", "-p", "Nn=100"), ["no parameter 'Nn'"]),
    ("notebook runner", B("02_prc_stability", "-p", "pole_deltas=0.2"), ["must be a list", "pole_deltas=[0.2]"]),
    ("notebook runner", B("02_prc_stability", "-p", "N=12.5"), ["must be an integer"]),
    ("notebook runner", B("02_prc_stability", "-p", "pole_deltas=[0.2"), ["not a YAML value"]),
    ("notebook runner", B("02_prc_stability", "-p", "N"), ["KEY=VALUE"]),
    ("notebook runner", B("99_nothing"), ["no such notebook"]),
    ("notebook runner", B("02_prc_stability", "-p", "results_json=../victim.json"), ["results_json", "plain file name"]),
    ("notebook runner", B("02_prc_stability", "-p", "results_json={dir}/victim.json"), ["results_json", "plain file name"]),
    ("notebook runner", B("02_prc_stability", "-p", "results_json=victim.txt"), ["results_json", "'.json'"]),
    ("notebook runner", ["book", "run", "02_prc_stability", "--out", str(NOTEBOOKS), "--notebooks", str(NOTEBOOKS)],
     ["--out", "the folder", "never writes into"]),
    ("notebook runner", ["book", "pages", "--out", str(DATA), "--notebooks", str(NOTEBOOKS)], ["--out", "data directory"]),
    ("notebook runner", ["book", "build", "--out", str(DATA), "--notebooks", str(NOTEBOOKS)], ["--out", "data directory"]),
    ("notebook runner", ["book", "pages", "--out", str(NOTEBOOKS), "--notebooks", str(NOTEBOOKS)],
     ["--out", "never writes into"]),
    ("notebook runner", ["book", "pages", "--out", "{dir}/pages", "--notebooks", str(NOTEBOOKS), "--build-seconds", "nan"],
     ["--build-seconds", ">= 0"]),
    ("notebook runner", ["book", "run", "--notebooks", "{dir}/nb_expr", "--out", "{dir}/out"],
     ["parameter results_json of 98_expr", "plain string literal", "'../' + 'victim.json'"]),
    ("notebook runner", ["book", "run", "--notebooks", "{dir}/nb_expr", "--out", "{dir}/out", "-p",
                         "results_json=../victim.json"], ["parameter results_json of 98_expr", "plain file name"]),
    ("output policy", ["record-traces", "--out", str(DATA / "sub")], ["--out", "data directory"]),
    ("output policy", ["record-traces", "--out", str(NOTEBOOKS)], ["--out", "never writes into"]),
    ("output policy", ["record-traces", "--out", ""], ["--out must name a folder"]),
    ("output policy", T("--out", "{dir}/keep.csv/"), ["--out", "path separator"]),
    ("notebook runner", ["book", "run", "02_prc_stability", "--out", str(DATA / "executed"), "--notebooks",
                         str(NOTEBOOKS)], ["--out", "data directory"]),
    ("notebook runner", ["book", "run", "02_prc_stability", "--out", "{dir}/" + TRACE + ".csv", "--notebooks",
                         str(NOTEBOOKS)], ["--out", "not a folder"]),
    ("replay in the user's terms", R("--period", "0.01"), ["--period 0.01 s", "N = round(period / Ts) = 0", "N >= 7"]),
    ("replay in the user's terms", R("--Ts", "1"), ["--Ts must be < 0.1113 s", "replay has no --C"]),
    ("replay in the user's terms", R("--Ts", "0.5", "--scheme", "predictive"), ["--Ts must be <", "replay has no --C"]),
    ("replay in the user's terms", R("--scheme", "predictive", "--predictor", "rls", "--period", "1e-9"),
     ["--period 1e-09 s", "N >= 1"]),
    ("replay in the user's terms", R("--scheme", "predictive", "--predictor", "kalman", "--period", "0.01"),
     ["--period 0.01 s", "N >= 1"]),
    ("replay in the user's terms", R("--Ts", "0.1", "--period", "0.3"), ["--period 0.3 s", "N >= 7"]),
    ("replay in the user's terms", R("--scheme", "predictive", "--predictor", "memory", "--period", "0.03"),
     ["--period 0.03 s", "memory predictor", "N >= 7"]),
    ("replay in the user's terms", R("--scheme", "predictive", "--period", "0.28"),
     ["--period 0.28 s", "rls+memory predictor", "N >= 8"]),
    ("replay in the user's terms", R("--scheme", "predictive", "--delta", "-3"), ["--delta -3", "diverged"]),
    ("replay in the user's terms", R("--noise-std", "1e308"), ["--noise-std", "[0, 1e+09]"]),
    ("replay in the user's terms", R("--t-on", "1000"), ["--t-on 1000 s", "the record ends at 60 s"]),
    ("replay in the user's terms", R("--scheme", "predictive", "--t-on", "1000"), ["--t-on 1000 s", "record ends"]),
    ("replay in the user's terms", R("--period", "40"), ["two periods", "--period"]),
    ("replay in the user's terms", R("--delta", "nan"), ["--delta", "finite"]),
    ("replay in the user's terms", R("--noise-std", "-1"), ["--noise-std", "[0, 1e+09]"]),
    ("replay in the user's terms", R("--noise-std", "inf"), ["--noise-std", "[0, 1e+09]"]),
    ("replay in the user's terms", R("--t-on", "-1"), ["--t-on", ">= 0"]),
    ("robust numbers", R("--scale", "1e200"), ["--scale", "at most 1e+09"]),
    ("robust numbers", R("--scale", "1e8"), ["--scale", "more than 1e+09 px"]),
    ("robust numbers", R("--scale", "-inf"), ["--scale"]),
    ("robust numbers", F(EXT, "--peak-to-peak", "1e300"), ["--peak-to-peak", "[1e-06, 1e+09]"]),
    ("robust numbers", F(EXT, "--peak-to-peak", "nan"), ["--peak-to-peak"]),
    ("robust numbers", F(EXT, "--peak-to-peak", "1e-300"), ["--peak-to-peak", "[1e-06, 1e+09]"]),
    ("robust numbers", R("--scale", "1e-30"), ["--scale", "nothing to cancel"]),
    ("robust numbers", R("--period", "1e308"), ["two periods of 1e+308 s", "--period"]),
    ("robust numbers", F("clean.csv", "--value-column", "t", "--time-column", "t"), ["value column must differ"]),
    ("robust numbers", F("clean.csv", "--scale", "1e300"), ["--scale"]),
    ("sidecar schema", F("side_list.csv"), ["side_list.json", "JSON object", "list"]),
    ("sidecar schema", F("side_cols.csv"), ["side_cols.json", "key 'columns'", "got 5"]),
    ("sidecar schema", F("side_noise.csv"), ["side_noise.json", "detection_noise_std_px", '"0.2"']),
    ("sidecar schema", F("side_period.csv"), ["side_period.json", "key 'period_s'", "-5.0"]),
    ("sidecar schema", F("side_timecol.csv"), ["side_timecol.json", "key 'time_column' must be one of 'columns'"]),
    ("sidecar schema", F("side_ts.csv"), ["side_ts.json", "key 'sampling_period_s' is 0.05 s", "steps by 0.04 s"]),
    ("sidecar schema", F("side_ms.csv"), ["side_ms.json", "key 'sampling_period_s'", "key 'units.t'", "factor 1000"]),
    ("sidecar schema", F("side_huge.csv"), ["side_huge.json", "detection_noise_std_px", "[0, 1e+09]"]),
    ("sidecar schema", F("side_dir.csv"), ["side_dir.json", "is a directory"]),
    ("sidecar schema", F("side_dir.csv", "--value-column", "y_y"), ["side_dir.json", "is a directory"]),
    ("checked before any computation", C("--margin", "0"), ["--margin", "[1e-09, 1)"]),
    ("checked before any computation", C("--margin", "nan"), ["--margin"]),
    ("checked before any computation", C("--delta-min", "0.3", "--delta-max", "-0.3"), ["--delta-min", "--delta-max"]),
    ("checked before any computation", C("--rounds", "0"), ["--rounds", ">= 1"]),
    ("checked before any computation", M("--gains", "4", "--margin", "2"), ["--margin", "[1e-09, 1)"]),
    ("checked before any computation", M("--test", "dwell", "--gains", "4", "--margin", "0"), ["--margin"]),
    ("dwell map sized up front", M("--test", "dwell", "--N", "2000", "--gains", "4", "--budget", "5"),
     ["--N 2000", "dwell map", "2 x --budget 5 s", "h and", "--N <="]),
    ("dwell map sized up front", M("--test", "dwell", "--N", "100000", "--gains", "4"),
     ["--N 100000", "dwell map", "GB", "--N <="]),
    ("dwell map sized up front", M("--test", "dwell", "--N", "125", "--gains", "1,2,3,4,5,6,7,8,9,10"),
     ["--N 125", "10 gain(s)", "--N <="]),
    ("dwell map sized up front", M("--test", "dwell", "--gains", "4", "--budget", "1e300"),
     ["--budget must be a number of seconds > 0 and at most 1800", "1e+300"]),
    ("dwell map sized up front", M("--test", "dwell", "--gains", "1,2,3,4,5,6,7,8,9,10", "--budget", "200"),
     ["--budget", "at most 180", "10 gain(s)"]),
    ("dwell map sized up front", M("--test", "dwell", "--N", "15", "--gains", "4", "--budget", "1800"),
     ["--budget must be a number of seconds > 0 and at most 17", "--N 15", "tests of (16)"]),
    *[("design checked first", argv, words) for argv, words in [
        (S("--C", "-4"), ["--C -4: C must be in [0, 11.12]", "C must not destabilise the model"]),
        (S("--C", "1e300"), ["--C 1e+300: C must be in [0, 11.12]"]),
        (S("--C", "12"), ["--C 12: C must be in [0, 11.12]"]),
        (S("--cref", "1e308"), ["--cref 1e+308: Cref must be in [0, 11.12]"]),
        (S("--cref", "-0.5"), ["--cref -0.5: Cref must be in [0, 11.12]"]),
        (S("--N", "1"), ["--N must be an integer in [7, 1250], got 1", "N must be >= m + d = 3 + 4 = 7"]),
        (S("--q", "unit", "--N", "5"), ["--N must be an integer in [7, 1250], got 5", "2 d - 1 = 7"]),
        (S("--N", "2500"), ["--N must be an integer in [7, 1250], got 2500", "scenario fig5 lasts 100 s = 2501 samples",
                            "two periods"]),
        (S("--N", "1251"), ["--N must be an integer in [7, 1250]"]),
        (S("--scenario", "fig2", "--N", "1300"), ["--N", "scenario fig2"]),
        (C("--N", "5"), ["--N must be an integer >= 7, got 5"]),
        (C("--N", "1"), ["--N must be an integer >= 7, got 1"]),
        (C("--C", "20"), ["--C 20: C must be in [0, 11.12]"]),
        (C("--C", "1e300"), ["--C 1e+300: C must be in [0, 11.12]"]),
        (C("--C", "-1"), ["--C -1: C must be in [0, 11.12]"]),
        (M("--N", "6", "--gains", "4"), ["--N must be an integer >= 7, got 6"]),
        (M("--jacobian", "rotation", "--gains", "4,40"), ["--gains entry 40: C must be in [0, 11.12]"]),
        (M("--test", "dwell", "--N", "6", "--gains", "4,9", "--budget", "2"), ["--N must be an integer >= 7, got 6"]),
        (M("--test", "dwell", "--gains", "4,40", "--budget", "2"), ["--gains entry 40: C must be in [0, 11.12]"]),
    ]],
    *[("flags checked before the budget", argv, words) for argv, words in [
        (["lmi-map", "--refute", "--test", "switched", "--json", "{dir}/m.json"], ["--refute needs --backend kyp"]),
        (M("--gains", "4", "--h-min", "0.01"), ["--h-min applies only to --test dwell"]),
        (M("--gains", "4", "--budget", "5", "--dwell", "3"), ["--dwell, --budget apply only to --test dwell"]),
        (M("--gains", "4", "--test", "switched", "--time-varying"), ["--time-varying", "with --test switched"]),
        (M("--test", "dwell", "--gains", "4", "--method", "linear"), ["--method does not apply to --test dwell"]),
        (M("--test", "dwell", "--gains", "4", "--refute", "--step", "0.05"), ["--refute, --step do not apply"]),
        (M("--test", "dwell", "--gains", "4", "--backend", "kyp"), ["--backend does not apply to --test dwell"]),
        (M("--gains", "4", "--scales", "0.9,1.1"), ["--scales applies only to --jacobian rotation"]),
        (M("--jacobian", "rotation", "--gains", "4", "--dwell-rotation", "--law", "per-axis"),
         ["--dwell-rotation applies to --law common"]),
        (M("--gains", "4", "--law", "per-axis", "--tol-deg", "1"), ["--law, --tol-deg apply only to --jacobian"]),
        (M("--jacobian", "rotation", "--gains", "4", "--test", "switched"), ["--test does not apply to --jacobian"]),
        (M("--jacobian", "rotation", "--gains", "4", "--h-min", "0.01", "--backend", "kyp"),
         ["--backend, --h-min do not apply to --jacobian"]),
        (C("--rounds", "3"), ["--rounds applies only to --backend first-order", "--backend kyp"]),
        (C("--rounds", "3", "--max-iter", "10", "--backend", "cvxpy"), ["--rounds, --max-iter apply only"]),
    ]],
]


@pytest.mark.parametrize("cls, argv, words", CLI, ids=[f"{c}#{i}" for i, (c, _, _) in enumerate(CLI)])
def test_command_line_bad_input_is_one_line_exit_2_and_writes_nothing(work, capsys, data_stamps, cls, argv, words):
    before, data_before = _snapshot(work), data_stamps()
    argv = [a.replace("{dir}", str(work)) for a in argv]
    with pytest.raises(SystemExit) as exc:          # any other exception is a traceback: a failure
        main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert exc.value.code == 2 and out == "", (out, err)
    assert "Traceback" not in err and lines, err
    assert len(lines) == 1 or argv[0] in ("certify", "lmi-map"), err   # these two print progress lines first
    line = lines[-1]
    assert line.startswith(f"repswitch {argv[0]}: error: "), line
    for word in words:
        assert word in line, (word, line)
    assert _snapshot(work) == before and data_stamps() == data_before


def test_the_table_covers_the_classes():
    classes = Counter(c for c, _, _ in CLI)
    assert len(CLI) >= 60 and len(classes) >= 10, (len(CLI), classes)


# ----------------------------------------------------------------- faults with their own setting

def test_cli_replay_refuses_a_tampered_trace(tmp_path, capsys, copy_data, change_one_digit):
    (tmp_path / "data").mkdir()
    d = copy_data(tmp_path / "data")
    change_one_digit(d / "open_loop_human.csv")
    out = tmp_path / "out.csv"
    with pytest.raises(SystemExit) as exc:
        main(["replay", "--trace", str(d / "open_loop_human.csv"), "--out", str(out)])
    assert exc.value.code == 2
    assert "open_loop_human.csv: the file differs from" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("exc, code, words", [
    (OSError(28, "No space left on device", "sim.csv"), 2, ["No space left on device", "sim.csv"]),
    (PermissionError(13, "Permission denied", "/x/sim.csv"), 2, ["Permission denied"]),
    (MemoryError("Unable to allocate 30 GiB"), 2, ["out of memory", "30 GiB"]),
    (MemoryError(), 2, ["out of memory"]),
    (KeyboardInterrupt(), 130, ["interrupted"]),
])
def test_os_and_memory_errors_are_one_line(monkeypatch, work, capsys, exc, code, words):
    def boom(*args, **kwargs):
        raise exc

    monkeypatch.setattr(cli_simulate, "simulate", boom)
    before = _snapshot(work)
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--out", str(work / "sim.csv")])
    assert info.value.code == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("repswitch simulate: "), err
    for word in words:
        assert word in err[0]
    assert _snapshot(work) == before


def test_a_failed_write_leaves_the_old_file_and_no_temporary(monkeypatch, work, capsys):
    """Disk full in the middle of to_csv: the previous output stays intact, exit 2, no half file."""
    out = work / "sim.csv"
    out.write_text("previous result\n")
    before = _snapshot(work)
    real_fdopen = os.fdopen

    class Full:
        def __init__(self, fh):
            self.fh, self.n = fh, 0

        def write(self, text):
            self.n += 1
            if self.n > 100:
                raise OSError(28, "No space left on device")
            return self.fh.write(text)

        def __getattr__(self, name):
            return getattr(self.fh, name)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return self.fh.__exit__(*exc)

    monkeypatch.setattr("repswitch.io.output.os.fdopen", lambda *a, **k: Full(real_fdopen(*a, **k)))
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--out", str(out)])
    assert exc.value.code == 2
    assert "No space left on device" in capsys.readouterr().err
    assert _snapshot(work) == before


def test_workers_without_dask_say_how_to_install(monkeypatch, work, capsys):
    from repswitch.robustness.maps import distributed

    def missing():
        raise ImportError(f"Dask is not installed; {distributed.INSTALL_HINT}")

    monkeypatch.setattr(distributed, "dask_distributed", missing)
    before = _snapshot(work)
    with pytest.raises(SystemExit) as exc:
        main(["lmi-map", "--N", "7", "--gains", "4", "--workers", "2", "--json", str(work / "m.json")])
    assert exc.value.code == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.startswith("repswitch lmi-map: error: --workers 2 needs Dask") and "pip install 'repswitch[parallel]'" in line
    assert _snapshot(work) == before


# ----------------------------------------------------------------- the output policy
@pytest.mark.parametrize("env", ["other", "missing", "parent"])
def test_repswitch_data_never_switches_off_the_protection_of_data(work, capsys, monkeypatch, data_stamps, env):
    """``REPSWITCH_DATA`` pointing at another folder, a missing one or a parent of everything: the
    checkout's ``data/`` is still refused, and a parent folder does not make every output refused."""
    target = {"other": work / "sub", "missing": work / "nowhere", "parent": Path("/")}[env]
    monkeypatch.setenv("REPSWITCH_DATA", str(target))
    data_before = data_stamps()
    with pytest.raises(SystemExit) as exc:
        main(["replay", "--trace", str(work / f"{TRACE}.csv"), "--out", str(DATA / "open_loop_device.csv")])
    assert exc.value.code == 2 and "data directory" in capsys.readouterr().err
    assert data_stamps() == data_before
    assert main(["replay", "--trace", str(work / f"{TRACE}.csv"), "--out", str(work / "ok.csv")]) == 0
    assert (work / "ok.csv").is_file()


def test_a_data_folder_named_by_repswitch_data_is_protected_too(work, capsys, monkeypatch, copy_data):
    (work / "copy").mkdir()
    d = copy_data(work / "copy")
    monkeypatch.setenv("REPSWITCH_DATA", str(d))
    before = _snapshot(d)
    with pytest.raises(SystemExit):
        main(["replay", "--trace", str(work / f"{TRACE}.csv"), "--out", str(d / "new.csv")])
    assert "data directory" in capsys.readouterr().err and _snapshot(d) == before


@pytest.mark.parametrize("extra", [["--t-on", "1000"], ["--scheme", "predictive", "--period", "5", "--t-on", "1000"],
                                   ["--scheme", "predictive", "--period", "200", "--predictor", "rls"]])
def test_a_run_that_fails_leaves_the_output_file_as_it_was(work, capsys, extra):
    keep = work / "k.csv"
    keep.write_text("keep\n")
    with pytest.raises(SystemExit) as exc:
        main(["replay", "--trace", str(work / EXT), *extra, "--out", str(keep)])
    assert exc.value.code == 2 and keep.read_text() == "keep\n", capsys.readouterr().err
    assert sorted(p.name for p in work.iterdir() if p.name.startswith(".")) == []   # no temporary file left


@pytest.mark.parametrize("argv", [C("--C", "20"), C("--N", "5"), M("--test", "dwell", "--N", "6", "--gains", "4"),
                                  M("--test", "dwell", "--gains", "4,40"), ["lmi-map", "--refute", "--test", "switched",
                                                                           "--json", "{dir}/m.json"]])
def test_the_design_and_the_flags_are_checked_before_anything_is_printed(work, capsys, argv):
    """certify and lmi-map print their budget and progress only for a design they have built and checked."""
    with pytest.raises(SystemExit) as exc:
        main([a.replace("{dir}", str(work)) for a in argv])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.count("\n") == 1 and err.startswith(f"repswitch {argv[0]}: error: "), err


def test_certify_refuses_a_margin_before_building_the_loop(work, capsys):
    with pytest.raises(SystemExit):
        main(["certify", "--N", "125", "--margin", "0", "--json", str(work / "c.json")])
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--margin" in err and "building" not in err


def test_a_sidecar_and_a_csv_with_bom_and_crlf_replay_as_the_originals(work, capsys):
    for suffix in (".csv", ".json"):
        text = (work / f"{TRACE}{suffix}").read_text()
        (work / f"bom{suffix}").write_bytes(b"\xef\xbb\xbf" + text.replace("\r\n", "\n").replace("\n", "\r\n").encode())
    assert main(["replay", "--trace", str(work / f"{TRACE}.csv"), "--out", str(work / "a.csv")]) == 0
    assert main(["replay", "--trace", str(work / "bom.csv"), "--out", str(work / "b.csv")]) == 0
    assert (work / "a.csv").read_bytes() == (work / "b.csv").read_bytes()


def test_blank_lines_at_the_end_of_a_csv_replay_as_the_original(work, capsys):
    (work / "tail.csv").write_text((work / "clean.csv").read_text() + "\n\n")
    assert main(["replay", "--trace", str(work / "clean.csv"), "--out", str(work / "a.csv")]) == 0
    assert main(["replay", "--trace", str(work / "tail.csv"), "--out", str(work / "b.csv")]) == 0
    assert (work / "a.csv").read_bytes() == (work / "b.csv").read_bytes()
