"""The design file (:mod:`repswitch.io.designfile`): the stage example read back value for value, its
loop's order counted from its blocks, every form of each key, and a refusal naming the file and the
key for every bad key, type and value."""
import json
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.filters import paper_q
from repswitch.io.designfile import DesignFileError, design_record, load_design
from repswitch.plants import endoscope_axis
from repswitch.scenarios import get_scenario
from repswitch.switching import SwitchingLaw

STAGE = Path(__file__).resolve().parents[2] / "examples" / "stage.toml"


def _hann(m):
    """The Hann taps cos^2(pi i / (2 (m + 1))), |i| <= m, summing to 1, written out."""
    taps = np.array([np.cos(np.pi * i / (2 * (m + 1))) ** 2 for i in range(-m, m + 1)])
    return taps / taps.sum()


def _learning_gain(b, a, taps, points=4097):
    """max_w |A / B Q| on [0, pi] from the polynomials directly."""
    w = np.linspace(0, np.pi, points)
    z = np.exp(-1j * w)
    q = sum(t * np.exp(-1j * w * i) for i, t in zip(range(-(len(taps) // 2), len(taps) // 2 + 1), taps))
    return np.max(np.abs(np.polyval(a[::-1], z) / np.polyval(b[::-1], z) * q))


def test_the_stage_file_round_trips_to_its_values():
    raw = tomllib.loads(STAGE.read_text(encoding="utf-8"))
    loaded = load_design(STAGE)
    rec = loaded.record()
    assert json.loads(json.dumps(rec, allow_nan=False)) == rec                  # JSON values only
    assert rec["plant"] == {k: raw["plant"][k] for k in ("b", "a", "d", "Ts")}
    assert (rec["N"], rec["period"]) == (50, pytest.approx(0.5))
    assert rec["C"] == raw["design"]["C"] == 2.0
    assert rec["Cref"] == raw["design"]["Cref"] == {"num": [1.1, -1.0], "den": [1.0, -1.0]}
    assert rec["defaulted"] == []
    # Q: the Hann filter of the smallest m whose learning gain max |P̂^-1 Q| is within the file's bound 10
    b, a = np.array(raw["plant"]["b"]), np.array(raw["plant"]["a"])
    m = next(m for m in range(10) if _learning_gain(b, a, _hann(m)) <= raw["design"]["q"]["max_learning_gain"])
    assert m == 3
    assert rec["Q"]["kind"] == "designed" and rec["Q"]["taps"] == pytest.approx(_hann(m), abs=1e-15)
    assert rec["Q"]["options"] == {"band": 2.0, "max_learning_gain": 10.0}
    law = rec["law"]
    assert (law["rule"], law["hold"], law["gate"], law["kappa"]) == ("switching", "event", "memory", 4.0)
    # sigma = kappa noise_std ||h||_2, h = W (1 - Q z^-N): the window of S (11) on E = -(1 - Q z^-N) n
    N, d, taps = 50, raw["plant"]["d"], _hann(m)
    window = np.zeros(N - d + N // 2 + 1)
    window[N - d - N // 2:] = 1.0
    memory = np.zeros(N + m + 1)
    memory[0], memory[N - m:] = 1.0, -taps
    assert law["sigma"] == pytest.approx(4.0 * 1.0 * np.linalg.norm(np.convolve(window, memory)), rel=1e-12)
    assert (law["max_closed"], law["reopen_delay"]) == (3 * 50, 50 // 2) and rec["noise_std"] == 1.0
    assert (law["event_level"], law["handover"]) == (5.0, 5)
    assert loaded.design.law == SwitchingLaw(law["sigma"], "event", "memory")


def test_the_stage_loop_has_the_order_of_its_blocks():
    design = load_design(STAGE).design
    m, d, N, na = design.q.m, design.model.d, design.N, design.model.a.size - 1
    plant = max(na, d + design.model.b.size - 1)                       # P and P̂: 3 states each
    # memory gate: delay z^-(N - m - d), G = A Q_c / B (order na + 2 m), memory 1 / (1 - Q z^-N) (N + m),
    # and the event's reference (N), a second G and the event memory
    prc = 2 * (na + 2 * m) + 2 * (N + m)
    assert [A.shape[0] for A in design.mode_matrices(0.0)] == [2 * plant + (N - m - d) + prc + N] * 2
    assert design.mode_matrices(0.0)[0].shape[0] == 223
    # the paper's gate on the same design: the order 113 of the stage's loop (110 for the endoscope's)
    paper_gate = replace(design, switching=SwitchingLaw(design.law.sigma, "period", "action"))
    assert paper_gate.mode_matrices(0.0)[0].shape[0] == 113


def _write(tmp_path, text, name="d.toml", encoding="utf-8"):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


PLANT = '[plant]\nb = [0.02, 0.015]\na = [1.0, -1.6, 0.64]\nd = 2\nTs = 0.01\n'


def test_every_form_of_each_key(tmp_path):
    base = load_design(_write(tmp_path, PLANT + "[design]\nN = 50\n")).design
    assert base.defaulted == ("q", "C", "Cref") and np.array_equal(base.q.taps, paper_q().taps)
    assert design_record(base)["defaulted"] == ["q", "C", "Cref"] and design_record(base)["Q"]["kind"] == "paper"
    assert load_design(_write(tmp_path, PLANT + "[design]\nperiod = 0.5\n")).design.N == 50
    unit = load_design(_write(tmp_path, PLANT + '[design]\nN = 50\nq = "unit"\nC = 1\nCref = 1\n')).record()
    assert unit["Q"] == {"kind": "unit", "taps": [1.0]} and unit["C"] == 1.0
    taps = load_design(_write(tmp_path, PLANT + '[design]\nN = 50\nq = [0.25, 0.5, 0.25]\n')).record()["Q"]
    table = load_design(_write(tmp_path, PLANT + '[design]\nN = 50\n[design.q]\nkind = "taps"\n'
                                                 'taps = [0.25, 0.5, 0.25]\n')).record()["Q"]
    assert taps == table == {"kind": "taps", "taps": [0.25, 0.5, 0.25]}
    # a PI C(z^-1) = (1 - 0.9 z^-1) / (1 - z^-1) and a FIR Cref(z^-1) = 1.5 + 0.5 z^-1 (den[0] = 2 normalised)
    pi = load_design(_write(tmp_path, PLANT + '[design]\nN = 50\nC = {num = [1.0, -0.9], den = [1.0, -1.0]}\n'
                                              'Cref = {num = [3.0, 1.0], den = [2.0]}\n'))
    assert pi.record()["C"] == {"num": [1.0, -0.9], "den": [1.0, -1.0]}
    assert pi.record()["Cref"] == {"num": [1.5, 0.5], "den": [1.0]}
    for z in np.exp(1j * np.array([0.3, 2.0])):
        assert complex(pi.design.C(z)) == pytest.approx((1 - 0.9 / z) / (1 - 1 / z))
        assert complex(pi.design.Cref(z)) == pytest.approx(1.5 + 0.5 / z)
    sigma = load_design(_write(tmp_path, PLANT + '[design]\nN = 50\n[law]\nhold = "level"\nsigma = 25.0\n'
                                                 'noise_std = 0\n')).record()["law"]
    assert sigma == {"rule": "switching", "hold": "level", "gate": "action", "sigma": 25.0}   # no null
    event = load_design(_write(tmp_path, PLANT + '[design]\nN = 50\n[law]\nhold = "event"\nmax_closed = 60\n'
                                                 'reopen_delay = 0\nkappa = 5\nnoise_std = 0.5\nevent_level = 2\n'))
    assert (event.design.law.max_closed, event.design.law.reopen_delay) == (60, 0)
    assert event.design.law.event_level == 2.0 and event.record()["law"]["event_level"] == 2.0
    assert "handover" not in event.record()["law"]                  # gate = "action": no event memory
    gated = load_design(_write(tmp_path, PLANT + DESIGN + LAW + "handover = 8\n"))
    assert gated.design.law.handover == 8 and gated.record()["law"]["handover"] == 8
    assert event.record()["law"]["max_closed"] == 60 and event.record()["law"]["reopen_delay"] == 0
    assert event.record()["law"]["kappa"] == 5.0
    assert event.design.law.sigma == pytest.approx(replace(event.design, switching=None).sigma)


def test_the_scenario_table_runs_on_the_designs_grid(tmp_path):
    loaded = load_design(STAGE)
    sc = loaded.scenario(get_scenario("fig5"))
    assert (sc.Ts, sc.period, sc.N, sc.duration, sc.t_on) == (0.01, 0.5, 50, 20.0, 1.0)
    assert sc.disturbance_steps == ((10.15, 20.0),) and sc.reference_steps == ((4.0, 10.0),)
    plain = load_design(_write(tmp_path, PLANT + "[design]\nN = 50\n"))
    assert plain.scenario(get_scenario("fig5")).disturbance_steps == get_scenario("fig5").disturbance_steps


def test_a_byte_order_mark_is_read(tmp_path):
    text = STAGE.read_text(encoding="utf-8")
    with_bom = load_design(_write(tmp_path, text, encoding="utf-8-sig")).record()
    assert {k: v for k, v in with_bom.items() if k != "file"} == {k: v for k, v in load_design(STAGE).record().items()
                                                                  if k != "file"}


def test_the_endoscope_record_is_the_papers_design():
    rec = design_record(ControllerDesign.paper(125))
    assert rec["plant"] == {"b": [0.04], "a": [1.0, -1.0], "d": 4, "Ts": 0.04}
    assert (rec["N"], rec["period"], rec["Q"]["kind"], rec["C"], rec["Cref"]) == (125, 5.0, "paper", 4.0, 4.0)
    assert rec["Q"]["taps"] == paper_q().taps.tolist()
    assert rec["law"]["hold"] == "period" and rec["law"]["gate"] == "action" and rec["law"]["kappa"] == 4.0
    assert design_record(replace(ControllerDesign(endoscope_axis(), 125), C=3.0))["defaulted"] == ["q", "Cref"]


DESIGN = "[design]\nN = 50\nC = 2\nCref = 2\n"
LAW = '[law]\nhold = "event"\ngate = "memory"\n'


@pytest.mark.parametrize("text, key, says", [
    ("[plnt]\nb = [1]\n" + PLANT + DESIGN, "plnt", "[plant], [design], [law], [scenario]"),
    ("N = 50\n" + PLANT + DESIGN, "N: unknown", "tables"),
    (PLANT, "[design]", "missing"),
    (DESIGN, "[plant]", "missing"),
    (PLANT.replace("b = [0.02, 0.015]", "bb = [0.02, 0.015]") + DESIGN, "plant.bb", "b, a, d, Ts"),
    (PLANT.replace("d = 2\n", "") + DESIGN, "plant.d", "missing"),
    (PLANT.replace("[0.02, 0.015]", '"0.02"') + DESIGN, "plant.b", "array of finite numbers"),
    (PLANT.replace("[0.02, 0.015]", "[]") + DESIGN, "plant.b", "non-empty array"),
    (PLANT.replace("[0.02, 0.015]", "[0.02, nan]") + DESIGN, "plant.b", "finite numbers"),
    (PLANT.replace("d = 2", "d = 1.5") + DESIGN, "plant.d", "integer >= 1"),
    (PLANT.replace("d = 2", "d = 0") + DESIGN, "plant.d", "integer >= 1"),
    (PLANT.replace("d = 2", "d = true") + DESIGN, "plant.d", "a boolean"),
    (PLANT.replace("Ts = 0.01", "Ts = -0.01") + DESIGN, "plant.Ts", "> 0"),
    (PLANT.replace("[1.0, -1.6, 0.64]", "[2.0, -1.6]") + DESIGN, "plant.a", "monic"),
    (PLANT.replace("[0.02, 0.015]", "[0.0, 0.015]") + DESIGN, "plant.b", "non-zero"),
    (PLANT.replace("[0.02, 0.015]", "[0.01, 0.015]") + DESIGN, "plant", "minimum phase"),
    (PLANT.replace("[1.0, -1.6, 0.64]", "[1.0, -2.0]") + DESIGN, "plant", "stable or have integral effect"),
    (PLANT + "[design]\nC = 2\n", "design.N", "exactly one of N"),
    (PLANT + "[design]\nN = 50\nperiod = 0.5\n", "design.period", "not both"),
    (PLANT + "[design]\nN = 2\n", "design.N", "N must be >= m + d = 3 + 2"),
    (PLANT + "[design]\nN = 20000000\n", "design.N", "[1, 1e+07]"),
    (PLANT + "[design]\nN = '50'\n", "design.N", "integer"),
    (PLANT + "[design]\nperiod = 0.505\n", "design.period", "whole number of samples"),
    (PLANT + "[design]\nperiod = 0.02\n", "design.period", "N = 2 samples"),
    (PLANT + DESIGN + 'q = "hann"\n', "design.q", "'paper', 'unit', an array"),
    (PLANT + DESIGN + 'q = "designed"\n', "design.q", "[design.q] with kind = 'designed'"),
    (PLANT + DESIGN + "q = [0.5, 0.5]\n", "design.q", "odd length"),
    (PLANT + DESIGN + "q = 1\n", "design.q", "an integer"),
    (PLANT + DESIGN + "[design.q]\nband = 2.0\n", "design.q.kind", "missing"),
    (PLANT + DESIGN + '[design.q]\nkind = "fancy"\n', "design.q.kind", "'paper', 'unit', 'taps', 'designed'"),
    (PLANT + DESIGN + '[design.q]\nkind = "designed"\n', "design.q.band", "missing"),
    (PLANT + DESIGN + '[design.q]\nkind = "designed"\nband = 60.0\n', "design.q.band", "Nyquist"),
    (PLANT + DESIGN + '[design.q]\nkind = "designed"\nband = 2.0\nmargin = 1.5\n', "design.q.margin", "below 1"),
    (PLANT + DESIGN + '[design.q]\nkind = "designed"\nband = 2.0\nmax_m = -1\n', "design.q.max_m", ">= 0"),
    (PLANT + DESIGN + '[design.q]\nkind = "unit"\nband = 2.0\n', "design.q.band", "the keys of [design.q] are kind"),
    (PLANT + DESIGN + '[design.q]\nkind = "taps"\n', "design.q.taps", "missing"),
    (PLANT + DESIGN.replace("C = 2", "C = 10"), "design.C", "must not destabilise"),
    (PLANT + DESIGN.replace("Cref = 2", "Cref = 10"), "design.Cref", "must not destabilise"),
    (PLANT + DESIGN.replace("C = 2", 'C = "two"'), "design.C", "a finite number (a gain) or a table"),
    (PLANT + DESIGN.replace("C = 2", "C = {num = [1.0], den = [0.0, 1.0]}"), "design.C.den", "den[0]"),
    (PLANT + DESIGN.replace("C = 2", "C = {num = [1.0]}"), "design.C.den", "missing"),
    (PLANT + DESIGN.replace("C = 2", "C = {num = [1.0], den = [1.0], gain = 2}"), "design.C.gain", "num, den"),
    (PLANT + DESIGN + '[law]\nhold = "sometimes"\n', "law.hold", "'period', 'level', 'event'"),
    (PLANT + DESIGN + '[law]\ngate = "both"\n', "law.gate", "'action', 'memory'"),
    (PLANT + DESIGN + "[law]\nkappa = 4\nsigma = 30\n", "law.sigma", "not both"),
    (PLANT + DESIGN + "[law]\nkappa = true\n", "law.kappa", "finite number"),
    (PLANT + DESIGN + "[law]\nkappa = -1\n", "law.kappa", "> 0"),
    (PLANT + DESIGN + "[law]\nnoise_std = 0\n", "law.noise_std", "> 0 px"),
    (PLANT + DESIGN + "[law]\nnoise_std = -1\n", "law.noise_std", ">= 0"),
    (PLANT + DESIGN + "[law]\nmax_closed = 60\n", "law.max_closed", "hold = 'event' only"),
    (PLANT + DESIGN + LAW + "max_closed = 0\n", "law.max_closed", ">= 1"),
    (PLANT + DESIGN + '[law]\nhold = "period"\nreopen_delay = 5\n', "law.reopen_delay", "hold = 'event' only"),
    (PLANT + DESIGN + LAW + "reopen_delay = -1\n", "law.reopen_delay", "integer >= 0, got -1"),
    (PLANT + DESIGN + LAW + "reopen_delay = 2.5\n", "law.reopen_delay", "integer >= 0, got 2.5 (a number)"),
    (PLANT + DESIGN + "[law]\nevent_level = 2\n", "law.event_level", "hold = 'event' or gate = 'memory' only"),
    (PLANT + DESIGN + LAW + "event_level = 0.5\n", "law.event_level", ">= 1"),
    (PLANT + DESIGN + '[law]\nhold = "event"\nhandover = 3\n', "law.handover", "gate = 'memory' only"),
    (PLANT + DESIGN + LAW + "handover = 0\n", "law.handover", ">= 1"),
    (PLANT + DESIGN + "[law]\nthreshold = 3\n", "law.threshold",
     "hold, gate, kappa, sigma, noise_std, max_closed, reopen_delay, event_level, handover"),
    (PLANT + DESIGN + "law = 3\n", "design.law", "unknown key"),
    (PLANT + DESIGN + "[scenario]\nduration = 0\n", "scenario.duration", "> 0"),
    (PLANT + DESIGN + "[scenario]\ndisturbance_steps = [[1, 2, 3]]\n", "scenario.disturbance_steps", "pairs"),
    (PLANT + DESIGN + "[scenario]\nperiod = 5\n", "scenario.period", "duration, t_on"),
    (PLANT + DESIGN + "[scenario]\nshape_n = 0\n", "scenario.shape_n", ">= 1"),
    ("[plant\nb = [1]\n", "not valid TOML", "line 1"),
    (PLANT + PLANT, "not valid TOML", "plant"),
])
def test_a_bad_file_is_refused_naming_the_file_and_the_key(tmp_path, text, key, says):
    path = _write(tmp_path, text)
    with pytest.raises(DesignFileError) as info:
        load_design(path)
    message = str(info.value)
    assert message.startswith(f"design file {path}: ") and key in message and says in message, message
    assert "\n" not in message


def test_a_missing_or_unreadable_file_is_refused(tmp_path):
    with pytest.raises(DesignFileError, match=r"design file .*nothere.toml: not found"):
        load_design(tmp_path / "nothere.toml")
    with pytest.raises(DesignFileError, match="is a directory"):
        load_design(tmp_path)
    path = tmp_path / "latin1.toml"
    path.write_bytes(PLANT.encode() + b"# \xe9\n" + DESIGN.encode())
    with pytest.raises(DesignFileError, match=r"latin1.toml: not UTF-8 text"):
        load_design(path)
