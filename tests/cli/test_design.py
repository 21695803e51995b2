"""``--design FILE`` (:mod:`repswitch.cli.design`): the commands run on the file's design and record it in
their JSON; without the option they record the endoscope's; options the file sets, a missing or bad
file are refused before anything is computed or written."""
import json
from pathlib import Path

import numpy as np
import pytest

from repswitch.cli import main
from repswitch.io.designfile import load_design
from repswitch.io.output import json_safe

ROOT = Path(__file__).resolve().parents[2]
STAGE = ROOT / "examples" / "stage.toml"
TRACE = ROOT / "data" / "open_loop_device.csv"


def _expected(path=STAGE):
    """The file's record as it reads back from JSON."""
    return json.loads(json.dumps(json_safe(load_design(path).record())))


def _refused(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


@pytest.mark.slow
def test_certify_runs_on_the_file_and_records_it(tmp_path, capsys):
    out = tmp_path / "cert.json"
    assert main(["certify", "--design", str(STAGE), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["design"] == _expected()
    assert (data["N"], data["C"], data["order"]) == (50, 2.0, 223)
    # the memory gate's modes: both keep the event memory 1 / M, whose root z = 1 (M(1) = 1 - Q(1) = 0 for
    # the Hann Q of a stable model) is an eigenvalue, and the closed mode repeats the event's reference
    # (the 50th roots of unity): the quadratic test (16) cannot hold
    assert data["certified"] is False and data["solver_status"] == "unstable_vertex"
    for mode in (1, 2):
        assert data["vertex_spectral_radius"][f"mode{mode}_delta+0.3"] == pytest.approx(1.0, abs=1e-8)
    assert "closed-loop order 223" in capsys.readouterr().err


def test_without_a_design_file_the_json_records_the_endoscope(tmp_path):
    out = tmp_path / "cert.json"
    assert main(["certify", "--N", "7", "--json", str(out)]) == 0
    rec = json.loads(out.read_text())["design"]
    assert rec["plant"] == {"b": [0.04], "a": [1.0, -1.0], "d": 4, "Ts": 0.04}
    assert (rec["N"], rec["C"], rec["Cref"], rec["Q"]["kind"], rec["law"]["gate"]) == (7, 4.0, 4.0, "paper", "action")
    assert "file" not in rec


def test_simulate_runs_the_files_scenario_on_its_grid(tmp_path, capsys):
    out = tmp_path / "sim.csv"
    assert main(["simulate", "--design", str(STAGE), "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["design"] == _expected() and summary["N"] == 50
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table.shape[0] == summary["samples"] == 2001                        # [scenario] duration 20 s at 0.01 s
    assert np.diff(table[:, 0]) == pytest.approx(0.01)
    assert summary["sigma"] == pytest.approx(summary["design"]["law"]["sigma"])
    assert main(["simulate", "--scheme", "feedback", "--out", str(out)]) == 0
    endoscope = json.loads(capsys.readouterr().out)["design"]
    assert endoscope["N"] == 125 and endoscope["plant"]["Ts"] == 0.04


def test_replay_runs_on_the_files_period_and_records_it(tmp_path, capsys):
    out = tmp_path / "rep.csv"
    assert main(["replay", "--trace", str(TRACE), "--design", str(STAGE), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert summary["design"] == _expected() and (summary["N"], summary["period_s"]) == (50, 0.5)
    assert "the PRC learns the design's period" in captured.err                  # the trace's period is 5 s
    assert main(["replay", "--trace", str(TRACE), "--scheme", "feedback", "--out", str(out)]) == 0
    assert json.loads(capsys.readouterr().out)["design"]["N"] == 125


def test_lmi_map_records_the_file(tmp_path):
    out = tmp_path / "map.json"
    assert main(["lmi-map", "--design", str(STAGE), "--gains", "2", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["design"] == _expected() and data["N"] == 50 and data["gains"][0]["C"] == 2.0


@pytest.mark.parametrize("argv, option", [
    (["certify", "--N", "50"], "--N"),
    (["certify", "--C", "2"], "--C"),
    (["lmi-map", "--N", "15"], "--N"),
    (["simulate", "--hold", "event", "--q", "unit"], "--q, --hold"),
    (["replay", "--trace", str(TRACE), "--Ts", "0.01"], "--Ts"),
    (["replay", "--trace", str(TRACE), "--noise-std", "0.5"], "--noise-std"),
])
def test_an_option_the_file_sets_is_refused(tmp_path, capsys, argv, option):
    out = tmp_path / "out.json"
    target = "--json" if argv[0] in ("certify", "lmi-map") else "--out"
    err = _refused(argv + ["--design", str(STAGE), target, str(out)], capsys)
    assert f"{option} cannot be combined with --design {STAGE}" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["certify", "lmi-map", "simulate", "replay"])
def test_a_missing_design_file_is_refused_and_nothing_is_written(tmp_path, capsys, command):
    out = tmp_path / "out.json"
    target = ["--json", str(out)] if command in ("certify", "lmi-map") else ["--out", str(out)]
    trace = ["--trace", str(TRACE)] if command == "replay" else []
    err = _refused([command, *trace, "--design", str(tmp_path / "nothere.toml"), *target], capsys)
    assert f"repswitch {command}: error: design file {tmp_path / 'nothere.toml'}: not found" in err
    assert list(tmp_path.iterdir()) == []


def test_a_bad_design_file_is_refused_naming_the_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(STAGE.read_text(encoding="utf-8").replace("C = 2.0", "C = 20.0"), encoding="utf-8")
    err = _refused(["certify", "--design", str(bad), "--json", str(tmp_path / "c.json")], capsys)
    assert f"design file {bad}: design.C: C must not destabilise the model" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_replay_of_the_predictive_scheme_refuses_a_design_file(tmp_path, capsys):
    err = _refused(["replay", "--trace", str(TRACE), "--scheme", "predictive", "--design", str(STAGE),
                    "--out", str(tmp_path / "r.csv")], capsys)
    assert "--scheme predictive cannot be combined with --design" in err


def test_lmi_map_refuses_a_dynamic_c(tmp_path, capsys):
    pi = tmp_path / "pi.toml"
    pi.write_text(STAGE.read_text(encoding="utf-8").replace("C = 2.0", "C = {num = [1.0, -0.9], den = [1.0, -1.0]}"),
                  encoding="utf-8")
    err = _refused(["lmi-map", "--design", str(pi), "--json", str(tmp_path / "m.json")], capsys)
    assert "lmi-map sweeps a gain C (--gains), and the file's C is dynamic" in err


def _schur(b, a, d, C):
    """Largest root modulus of ``z^n (A(z^-1) + C z^-d B(z^-1))``, the loop of a static gain, by numpy."""
    n = max(len(a) - 1, d + len(b) - 1)
    p = np.zeros(n + 1)
    p[:len(a)] += a
    p[d:d + len(b)] += C * np.asarray(b)
    return max(abs(np.roots(p)))


@pytest.mark.parametrize("b, a, d, Ts, expected", [
    ([0.04], [1.0, -1.0], 4, 0.04, None),            # the endoscope axis: [0, C_max], C_max from the roots
    ([0.5], [1.0, -0.5], 2, 0.01, (-1.0, 2.0)),      # Jury: z^2 - 0.5 z + 0.5 C Schur iff -1 < C < 2
    ([1.0, 0.5], [1.0, -1.6, 0.8], 1, 0.01, None),   # a resonant stable plant
])
def test_stabilising_gains_are_where_the_characteristic_polynomial_is_schur(b, a, d, Ts, expected):
    from repswitch.cli.design import gain_range, stabilising_gains
    from repswitch.plants import DiscretePlant

    [(lo, hi)] = stabilising_gains(DiscretePlant(np.array(b), np.array(a), d, Ts))
    if expected is not None:
        assert (lo, hi) == pytest.approx(expected, abs=1e-9)
    for inside in (lo + 1e-6, 0.5 * (lo + hi), hi - 1e-6):
        assert _schur(b, a, d, inside) < 1.0
    for outside in (lo - 1e-6, hi + 1e-6):
        assert _schur(b, a, d, outside) > 1.0
    shown = gain_range(DiscretePlant(np.array(b), np.array(a), d, Ts))        # rounded inwards to 4 digits
    low, high = (float(x) for x in shown.removeprefix("in [").removesuffix("]").split(", "))
    assert lo <= low <= lo + 1e-3 * max(1.0, abs(lo)) and hi - 1e-3 * abs(hi) <= high <= hi, (shown, lo, hi)


def test_simulate_refuses_a_design_whose_period_the_run_cannot_repeat(tmp_path, capsys):
    short = tmp_path / "short.toml"
    text = STAGE.read_text(encoding="utf-8")
    for old, new in (("duration = 20.0", "duration = 0.9"), ("t_on = 1.0", "t_on = 0.1"), ("[[4.0, 10.0]]", "[]"),
                     ("[[10.15, 20.0]]", "[]")):
        text = text.replace(old, new)
    short.write_text(text, encoding="utf-8")
    err = _refused(["simulate", "--design", str(short), "--out", str(tmp_path / "s.csv")], capsys)
    assert f"--design {short}: its N = 50 is too long for the run" in err
    assert "0.9 s = 91 samples at Ts = 0.01 s" in err and "two periods" in err and "N <= 45" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short.toml"]


def test_a_dwell_map_gain_that_destabilises_the_files_model_is_refused_before_the_map(tmp_path, capsys):
    from repswitch.cli.design import gain_range, stabilising_gains

    model = load_design(STAGE).design.model
    [(lo, hi)] = stabilising_gains(model)
    err = _refused(["lmi-map", "--design", str(STAGE), "--test", "dwell", "--gains", f"2,{hi + 1:g}",
                    "--json", str(tmp_path / "m.json")], capsys)
    assert f"--gains entry {hi + 1:g}: C must be {gain_range(model)} for the model P̂ (Ts = 0.01 s)" in err
    assert list(tmp_path.iterdir()) == []
