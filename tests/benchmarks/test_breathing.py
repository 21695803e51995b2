"""The real-breathing benchmark (``benchmarks/breathing.py``): a short run prints its goals as one JSON
line, the predictive scheme the best, the paper's switched scheme repeating pushes.  Its ``main`` runs in
this process (its pool of workers forked from it); the script as a process of its own: its exit status."""
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from repswitch.io.output import dumps
from repswitch.io.paths import data_dir

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "breathing.py"


def _benchmark():
    spec = importlib.util.spec_from_file_location("breathing_benchmark", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


benchmark = _benchmark()


def _last_line(capsys, returned):
    """The last line printed, parsed; it is what ``main`` returns (non-finite numbers as null)."""
    line = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert line == json.loads(dumps(returned))
    return line


@pytest.mark.slow
def test_short_benchmark_run_prints_its_goals_as_one_json_line(capsys):
    line = _last_line(capsys, benchmark.main(["--quick", "--workers", "2"]))
    assert line["best"] in ("predictive-rls", "predictive-rls+memory", "predictive-rls-noswitch")
    for key in ("median_R", "worst_R", "median_R_gain_error", "worst_R_gain_error", "max_push_echo_px", "periodic_R",
                "switch_closed_fraction", "seconds"):
        assert key in line
    assert line["median_R"] < 0.3 and line["max_push_echo_px"] <= 5 and line["periodic_R"] <= 0.01
    paper = line["schemes"]["prc+c+switch"]
    assert paper["median_R"] > 1.0 and paper["switch_closed_fraction"] > 0.5     # the paper's law: worse than C alone, mostly closed
    assert line["schemes"]["c-alone"]["median_R"] == 1.0


@pytest.mark.slow
def test_the_benchmark_on_a_users_recordings_runs_those_only_and_lists_every_run(tmp_path, capsys):
    # a user's copy, outside data/, of the first 120 s (10 Hz): a push at 90 s and three periods of 6.7 s after it
    lines = (data_dir() / "extmarker_201205101522-UCC-1-N-138-6.csv").read_text(encoding="utf-8").splitlines()
    mine = tmp_path / "my_recording.csv"
    mine.write_text("\n".join(lines[:1201]) + "\n", encoding="utf-8")
    line = _last_line(capsys, benchmark.main(["--recordings", str(mine), "--workers", "1"]))
    assert line["signals"] == ["my_recording"]
    assert {r["signal"] for r in line["runs"]} == {"my_recording"}
    assert {(r["delta"], r["case"]) for r in line["runs"]} == {(-0.3, "none"), (0.0, "none"), (0.3, "none"),
                                                             (0.0, "push-1s"), (0.0, "push-3s"), (0.0, "held")}
    assert all(set(r) >= {"scheme", "signal", "case", "delta", "R"} for r in line["runs"])
    assert all(r["R"] is not None for r in line["runs"])
    best = [r["R"] for r in line["runs"] if r["scheme"] == line["best"] and r["case"] == "none" and r["delta"] == 0]
    assert best == [line["median_R"]] and 0 < best[0] < 1


@pytest.mark.slow
def test_the_benchmark_on_a_recording_too_short_to_score_says_so_and_exits_2(tmp_path):
    lines = (data_dir() / "extmarker_201205101522-LAC-1-N-138-6.csv").read_text(encoding="utf-8").splitlines()
    short = tmp_path / "short.csv"                    # 60 s at 10 Hz: nothing is scored before 60 s
    short.write_text("\n".join(lines[:601]) + "\n", encoding="utf-8")
    run = subprocess.run([sys.executable, str(SCRIPT), "--recordings", str(short), "--workers", "1"],
                         capture_output=True, text=True, env=dict(os.environ, OPENBLAS_NUM_THREADS="1"))
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert "could be scored on the signals given" in run.stderr
    assert "too short for 'none': it must last more than 60.0 s" in run.stdout
