"""Recorded traces and stored measurements (:mod:`repswitch.io.traces`): checksums, loading, bad files rejected,
replay through the switching scheme; the measurement of notebook 08 found in ``data/``, ``REPSWITCH_DATA`` or a
given folder and checked against the ``MANIFEST``."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from repswitch.design import ControllerDesign
from repswitch.cli import main
from repswitch.replay import estimate_period, replay, rms_before_after
from repswitch.schemes import CSV_COLUMNS
from repswitch.signals import MAX_GAP, resample_linear
from repswitch.io import output
from repswitch.io.output import write_columns
from repswitch.io.paths import data_dir, sidecar_path
from repswitch.io.traces import (MEASUREMENT_KEYS, check_manifest, load_measurement, load_motion, load_trace,
                                read_json_object, save_trace)

DATA = data_dir()
CLOSED_LOOP = {"fig13a_prc": "prc", "fig13b_feedback": "feedback", "fig13c_switching": "switching"}


def test_every_file_matches_the_manifest_and_every_trace_is_listed():
    assert check_manifest(DATA) == []
    listed = {line.split()[1] for line in (DATA / "MANIFEST").read_text().splitlines()}
    data_files = {p.name for pattern in ("*.csv", "*.json", "*.npz") for p in DATA.glob(pattern)}
    licences = {p.name for p in DATA.glob("LICENSE*")}                     # the recordings' licence
    assert data_files | licences == listed


def test_a_modified_file_fails_its_checksum(tmp_path):
    for p in DATA.iterdir():
        shutil.copy(p, tmp_path / p.name)
    with open(tmp_path / "open_loop_device.csv", "a") as fh:
        fh.write("60.04,0.000,0.000,0.000,0.000\n")
    assert check_manifest(tmp_path) == ["open_loop_device.csv"]


@pytest.mark.parametrize("name", sorted(p.stem for p in DATA.glob("*.csv") if not p.name.startswith("extmarker_")))
def test_each_trace_loads_with_its_sidecar(name):
    trace = load_trace(DATA / f"{name}.csv", Ts=0.04)
    meta = trace.metadata
    assert meta["synthetic"] is True and "record-traces" in meta["regenerate"]
    assert meta["emulator"]["version"] and meta["period_s"] == 5.0
    assert list(trace.columns) == meta["columns"]
    np.testing.assert_allclose(np.diff(trace.t), 0.04, atol=1e-9)
    if name in CLOSED_LOOP:
        assert meta["controller"]["scheme"] == CLOSED_LOOP[name]
        for ax in "xy":
            res = trace.axis(ax)
            assert all(np.asarray(getattr(res, c)).shape == trace.t.shape for c in CSV_COLUMNS)
        assert meta["units"]["u_y"] == "px/s" and meta["units"]["switch_x"] == "1"


def _copy(tmp_path, name="open_loop_device"):
    for suffix in (".csv", ".json"):
        shutil.copy(DATA / f"{name}{suffix}", tmp_path / f"{name}{suffix}")
    return tmp_path / f"{name}.csv"


def _edit_csv(path, edit):
    lines = path.read_text().splitlines()
    path.write_text("\n".join(edit(lines)) + "\n")


def _edit_json(path, edit):
    side = path.with_suffix(".json")
    meta = json.loads(side.read_text())
    edit(meta)
    side.write_text(json.dumps(meta))


def test_missing_column_is_named(tmp_path):
    p = _copy(tmp_path)
    _edit_csv(p, lambda ls: [",".join(line.split(",")[:-1]) for line in ls])  # drop d_y
    with pytest.raises(ValueError, match="missing column 'd_y'"):
        load_trace(p)


def test_nan_is_named(tmp_path):
    p = _copy(tmp_path)
    _edit_csv(p, lambda ls: ls[:10] + [ls[10].rsplit(",", 1)[0] + ",nan"] + ls[11:])
    with pytest.raises(ValueError, match="column 'd_y' has 1 NaN.*row 11"):
        load_trace(p)


def test_non_numeric_cell_is_named(tmp_path):
    p = _copy(tmp_path)
    _edit_csv(p, lambda ls: ls[:5] + ["0.16,abc," + ls[5].split(",", 2)[2]] + ls[6:])
    with pytest.raises(ValueError, match="column 'y_x', row 6: 'abc' is not a number"):
        load_trace(p)


def test_non_uniform_sampling_is_rejected(tmp_path):
    p = _copy(tmp_path)
    _edit_csv(p, lambda ls: ls[:20] + ls[21:])  # one frame missing
    with pytest.raises(ValueError, match="non-uniform sampling: step 0.08 s at t = 0.72 s"):
        load_trace(p)


def test_wrong_sampling_period_is_rejected(tmp_path):
    p = _copy(tmp_path)
    _edit_json(p, lambda m: m.update(sampling_period_s=0.05))
    with pytest.raises(ValueError, match=r"\.json: key 'sampling_period_s' is 0.05 s, but the time column 't' of "
                                         r"\S+\.csv steps by 0.04 s \(read in 's', key 'units.t'\)$"):
        load_trace(p)
    with pytest.raises(ValueError, match=r"\.json: key 'sampling_period_s' is 0.04 s, expected 0.02 s"):
        load_trace(_copy(tmp_path / ".." / tmp_path.name), Ts=0.02)


def test_unknown_unit_is_rejected(tmp_path):
    p = _copy(tmp_path)
    _edit_json(p, lambda m: m["units"].update(y_x="mm"))
    with pytest.raises(ValueError, match=r"\.json: key 'units.y_x' must be one of the known units .*, got 'mm'"):
        load_trace(p)


def test_missing_sidecar_is_named(tmp_path):
    p = _copy(tmp_path)
    p.with_suffix(".json").unlink()
    with pytest.raises(ValueError, match="sidecar not found"):
        load_trace(p)


def test_save_and_load_round_trip_in_milliseconds(tmp_path):
    t = np.arange(50) * 40.0
    cols = {"t": t, "y_x": np.sin(t / 300.0) * 12.3456789, "switch_x": (t > 1000).astype(float)}
    save_trace(tmp_path / "a.csv", cols, {"t": "ms", "y_x": "px", "switch_x": "1"}, {"synthetic": True})
    tr = load_trace(tmp_path / "a.csv", Ts=0.04)
    np.testing.assert_allclose(tr.t, t / 1000.0)
    np.testing.assert_allclose(tr["y_x"], np.round(cols["y_x"], 3), atol=1e-12)
    assert tr.metadata["sampling_period_s"] == 0.04
    with pytest.raises(ValueError, match="unknown unit 'furlong'"):
        save_trace(tmp_path / "b.csv", cols, {"t": "ms", "y_x": "furlong", "switch_x": "1"}, {})


def test_resample_and_period_estimate_on_known_signals():
    t = np.sort(np.random.default_rng(0).uniform(0.0, 30.0, 3000))
    tk, x = resample_linear(t, 2.0 * t + 1.0, 0.04)  # linear: interpolation is exact
    np.testing.assert_allclose(x, 2.0 * (tk + t[0]) + 1.0, rtol=1e-12)
    tt = np.arange(0, 60, 0.04)
    wave = np.sin(2 * np.pi * tt / 4.3) + 0.5 * np.sin(4 * np.pi * tt / 4.3 + 1.0)
    assert estimate_period(wave, 0.04) == pytest.approx(4.3, abs=0.01)


def test_replay_of_the_open_loop_recording_through_the_switching_scheme():
    trace = load_trace(DATA / "open_loop_device.csv")
    res = replay(trace["y_y"], 0.04, "switching", ControllerDesign.for_recording(5.0, 0.04, noise_std=0.577))
    before, after = rms_before_after(res, 15.0)
    assert before == pytest.approx(np.std(trace["y_y"][trace.t >= 15.0]))
    assert before / after > 30.0  # measured 42 (emulator 1.0.0)
    assert after > 0.5  # the measurement noise (0.58 px) is not cancelled, only the motion
    assert np.all(res.switch[res.t >= 15.0] == 0)  # no false switch on the strictly periodic device


def test_replay_cli_on_a_user_csv_in_ms_and_mm(tmp_path, capsys):
    trace = load_trace(DATA / "open_loop_device.csv")
    user = tmp_path / "motion.csv"
    with open(user, "w") as fh:
        fh.write("time_ms,disp_mm\n")
        for ti, yi in zip(trace.t * 1000.0, trace["y_y"] / 10.0):
            fh.write(f"{ti:.1f},{yi:.4f}\n")
    out = tmp_path / "out.csv"
    argv = ["replay", "--trace", str(user), "--time-column", "time_ms", "--time-unit", "ms", "--scale", "10",
            "--scheme", "switching", "--out", str(out)]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["period_s"] == pytest.approx(5.0, abs=0.02)  # estimated from the data
    assert summary["rms_before_px"] / summary["rms_after_px"] == pytest.approx(summary["reduction_factor"], rel=1e-3)
    assert summary["reduction_factor"] > 20.0
    assert out.read_text().splitlines()[0].split(",") == list(CSV_COLUMNS)
    t, x = load_motion(user, "time_ms", "disp_mm", "ms", 10.0)
    np.testing.assert_allclose(x, trace["y_y"], atol=1e-3)


def test_replay_cli_rejects_a_bad_trace(tmp_path, capsys):
    p = _copy(tmp_path)
    _edit_json(p, lambda m: m["units"].update(t="h"))
    with pytest.raises(SystemExit) as exc:
        main(["replay", "--trace", str(p), "--out", str(tmp_path / "o.csv")])
    assert exc.value.code == 2 and "key 'units.t' must be one of the known units" in capsys.readouterr().err


def test_fig13_figure_has_one_panel_per_experiment_with_its_events():
    import matplotlib

    matplotlib.use("Agg")
    from repswitch.plotting.traces import fig13

    runs = {k: load_trace(DATA / f"{k}.csv") for k in CLOSED_LOOP}
    fig = fig13(runs)
    axes = fig.axes
    assert len(axes) == 3
    # (c): activation at 8 s, steps at 64 s and 87 s, push at 118 s (the paper's timings), as dotted lines
    vlines = sorted(line.get_xdata()[0] for line in axes[2].lines if line.get_linestyle() == ":")
    assert vlines == [8.0, 64.0, 87.0, 118.0]


# -- the linear resampler, the CSV writer, the data folder --------------------------------------

def test_linear_resampling_is_numpy_interp_on_the_loop_grid():
    rng = np.random.default_rng(7)
    t = 3.0 + np.cumsum(rng.uniform(0.03, 0.06, 400))        # irregular, not starting at 0
    x = np.sin(2 * np.pi * t / 4.7) + 0.1 * t**2
    tk, xk = resample_linear(t, x, 0.04)
    n = int(np.floor((t[-1] - t[0]) / 0.04 + 1e-9)) + 1
    grid = t[0] + np.arange(n) * 0.04
    np.testing.assert_array_equal(xk, np.interp(grid, t, x))
    np.testing.assert_array_equal(tk, grid - t[0])                   # the loop's time, from 0
    np.testing.assert_allclose(tk, np.arange(n) * 0.04, rtol=0, atol=1e-12)
    assert t[-1] - 0.04 < t[0] + tk[-1] <= t[-1]


def test_linear_resampling_refuses_a_step_just_over_the_gap_limit():
    t = np.r_[np.arange(100) * 0.04, 3.96 + MAX_GAP * 0.04 * 1.01 + np.arange(100) * 0.04]
    with pytest.raises(ValueError, match=r"gap of 0.202 s after t = 3.96 s, more than 5 median spacings"):
        resample_linear(t, np.ones(t.size), 0.04)
    t[100:] -= 0.02                                          # a step of 0.182 s < 5 * 0.04 s is interpolated
    tk, xk = resample_linear(t, 2.0 * t, 0.04)
    np.testing.assert_allclose(xk, 2.0 * (t[0] + tk), rtol=0, atol=1e-12)


def test_csv_writer_bytes_full_precision_and_fixed_decimals(tmp_path):
    cols = [[0.0, 0.04, 0.08], [1.5, -0.0, 1.0 / 3.0]]
    write_columns(tmp_path / "full.csv", ["t", "y"], cols)
    assert (tmp_path / "full.csv").read_bytes() == b"t,y\r\n0.0,1.5\r\n0.04,-0.0\r\n0.08,0.3333333333333333\r\n"
    write_columns(tmp_path / "fixed.csv", ["t", "y"], cols, decimals=[2, 3], line_end="\n")
    assert (tmp_path / "fixed.csv").read_bytes() == b"t,y\n0.00,1.500\n0.04,0.000\n0.08,0.333\n"
    for kwargs, message in [(dict(names=["t", "y,z"]), "must not contain a comma"),
                            (dict(columns=[[0.0, 1.0], [1.0]]), "same length"),
                            (dict(decimals=[2]), "one integer per column"),
                            (dict(decimals=[2, -1]), r"decimals\[1\] must be >= 0"),
                            (dict(line_end="\r"), "line_end must be")]:
        args = {"names": ["t", "y"], "columns": [[0.0, 1.0], [2.0, 3.0]], **kwargs}
        with pytest.raises(ValueError, match=message):
            write_columns(tmp_path / "bad.csv", **args)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fixed.csv", "full.csv"]


def test_a_failed_write_leaves_the_previous_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "run.csv"
    path.write_bytes(b"previous\n")

    def disk_full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(output.os, "fsync", disk_full)
    with pytest.raises(OSError, match="No space left"):
        write_columns(path, ["t"], [np.arange(1000) * 0.04])
    with pytest.raises(OSError, match="No space left"):
        save_trace(tmp_path / "new.csv", {"t": np.arange(10) * 0.04}, {"t": "s"}, {})
    assert path.read_bytes() == b"previous\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]


def test_save_trace_writes_fixed_decimals_per_unit_and_a_sorted_sidecar(tmp_path):
    cols = {"t": np.arange(3) * 0.04, "y_y": np.array([1.23456, -0.0004, 2.0]), "switch_y": np.array([0.0, 1.0, 1.0])}
    csv_path, side = save_trace(tmp_path / "a.csv", cols, {"t": "s", "y_y": "px", "switch_y": "1"}, {"gain": 0.1 + 0.2})
    assert csv_path.read_bytes() == b"t,y_y,switch_y\n0.00,1.235,0\n0.04,0.000,1\n0.08,2.000,1\n"
    assert side == sidecar_path(csv_path) == tmp_path / "a.json"
    meta = json.loads(side.read_text())
    assert meta == {"columns": ["t", "y_y", "switch_y"], "gain": 0.3, "sampling_period_s": 0.04,
                    "units": {"switch_y": "1", "t": "s", "y_y": "px"}}


def test_data_dir_is_the_environment_folder_or_the_checkout(tmp_path, monkeypatch):
    monkeypatch.setenv("REPSWITCH_DATA", str(tmp_path))
    assert data_dir() == tmp_path
    monkeypatch.setenv("REPSWITCH_DATA", str(tmp_path / "missing"))
    with pytest.raises(ValueError, match="data directory not found .*REPSWITCH_DATA"):
        data_dir()
    monkeypatch.delenv("REPSWITCH_DATA")
    assert data_dir() == DATA == Path(__file__).resolve().parents[2] / "data"


def test_a_sidecar_must_be_a_json_object(tmp_path):
    p = _copy(tmp_path)
    side = p.with_suffix(".json")
    assert read_json_object(side)["sampling_period_s"] == 0.04
    side.write_text("[1, 2]")
    with pytest.raises(ValueError, match=r"open_loop_device.json: must be a JSON object \(\{\.\.\.\}\), got a list"):
        load_trace(p)
    side.write_bytes(b"\xff{}")
    with pytest.raises(ValueError, match="open_loop_device.json: not valid JSON"):
        load_trace(p)


def test_the_stored_first_order_measurement_is_the_one_of_notebook_08():
    m = load_measurement("first_order_n125")
    assert set(MEASUREMENT_KEYS) <= set(m)
    n125 = m["values"]["first_order_n125"]
    assert n125["verdict"] == "inconclusive" and n125["checked_margin"] == -0.031573
    assert [row["N"] for row in m["values"]["first_order_cost_vs_N"]] == [15, 25, 50, 75, 100, 125]
    assert m["measured"]["commit"].startswith("906b9dc") and "lmi.py" in m["regenerate"]["first_order_cost_vs_N"]


def test_a_measurement_is_found_through_repswitch_data_or_a_given_folder(tmp_path, monkeypatch, copy_data):
    d = copy_data(tmp_path)
    expected = load_measurement("first_order_n125")
    assert load_measurement("first_order_n125", d) == expected
    monkeypatch.setenv("REPSWITCH_DATA", str(d))
    assert load_measurement("first_order_n125") == expected


def test_a_changed_measurement_is_refused(tmp_path, copy_data):
    d = copy_data(tmp_path)
    path = d / "first_order_n125.json"
    path.write_text(path.read_text().replace("-0.031573", "-0.031574", 1))
    with pytest.raises(ValueError, match=r"first_order_n125.json: the file differs from .*MANIFEST"):
        load_measurement("first_order_n125", d)


@pytest.mark.parametrize("name, match", [("../first_order_n125", "name must be a file name"),
                                         ("first_order_n125.json", "without '.json'"), ("", "name must be"),
                                         ("absent", "measurement not found")])
def test_bad_measurement_names_are_named(name, match):
    with pytest.raises(ValueError, match=match):
        load_measurement(name)


def test_a_users_measurement_without_its_keys_is_refused(tmp_path):
    (tmp_path / "mine.json").write_text(json.dumps({"values": {}}))         # no MANIFEST: a user's own file
    with pytest.raises(ValueError, match=r"missing key\(s\) \['description', 'measured', 'regenerate'\]"):
        load_measurement("mine", tmp_path)
    (tmp_path / "mine.json").write_text("{")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_measurement("mine", tmp_path)
