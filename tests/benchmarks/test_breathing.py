"""The real-breathing benchmark (``benchmarks/breathing.py``): a short run prints the goals of issue 9
as one JSON line, the predictive scheme the best, the paper's switched scheme repeating pushes."""


def test_short_benchmark_run_prints_the_goals_of_the_issue_as_one_json_line():
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "benchmarks" / "breathing.py"
    out = subprocess.run([sys.executable, str(script), "--quick", "--workers", "2"], capture_output=True, text=True,
                         check=True, env=dict(os.environ, OPENBLAS_NUM_THREADS="1")).stdout
    line = json.loads(out.strip().splitlines()[-1])
    assert line["best"] == "predictive-rls+memory"
    for key in ("median_R", "worst_R", "median_R_gain_error", "worst_R_gain_error", "max_push_echo_px", "periodic_R",
                "switch_closed_fraction", "seconds"):
        assert key in line
    assert line["median_R"] < 0.3 and line["max_push_echo_px"] <= 5 and line["periodic_R"] <= 0.01
    paper = line["schemes"]["prc+c+switch"]
    assert paper["median_R"] > 1.0 and paper["switch_closed_fraction"] > 0.5     # the issue's measurement
    assert line["schemes"]["c-alone"]["median_R"] == 1.0
