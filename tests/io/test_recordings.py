"""Real breathing recordings (ExtMarker): shipped files, every format quirk, resampling, scaling to px."""
import hashlib
import json
import shutil

import numpy as np
import pytest

from repswitch.io.paths import data_dir
from repswitch.io.recordings import (MAX_DISPLACEMENT_PX, MIN_MOTION_PX, cycle_lengths, import_recording,
                                    is_extmarker, load_breathing, load_extmarker, main_direction, pixel_scale,
                                    recording_sidecar, recordings, to_pixels)
from repswitch.signals import resample_polyphase, robust_peak_to_peak

DATA = data_dir()
# sha256 of the source files (SHA256SUMS of the copy received; the files must stay byte-identical)
SOURCE_SHA256 = {
    "extmarker_201205101519-LAC-1-T-222-6.csv": "fbab2db89dfabbb92dc6b9c597023baee0a453a3bef9bec74cccc21da930b6eb",
    "extmarker_201205101519-UAC-1-T-222-6.csv": "9fc33f2140039345b34d21a79145df958c158a70832f1a43a2ba16f85b3aeebb",
    "extmarker_201205101519-UCC-1-T-222-6.csv": "ed680038a33b8169c09e7f1adac476468617b2a74d176249b64029ef6405f693",
    "extmarker_201205101522-LAC-1-N-138-6.csv": "4272c024a35fc76ed0314aa8113dfb3b26acf955f9b369c368a0ae85b635db9f",
    "extmarker_201205101522-UAC-1-N-138-6.csv": "c59ff6aab7677d84966cafca71efeccafd8c153f64618b79201eafab513d148b",
    "extmarker_201205101522-UCC-1-N-138-6.csv": "3be5a3eeaa4b8ee87b9e1ab2248a6a157d9f8d1fcf9b51057e8940a88743b3e8",
    "extmarker_201205181211-LAC-1-N-320-6.csv": "8bf621f603f5fc6a59d80d43fbe1748d166de32c956f00cc658324e9646502b5",
    "extmarker_201205181211-UAC-1-N-320-6.csv": "c0a055b5c02a68176d5fcbe5645dd8be2a6500f3338a836d64884f335031bf31",
    "extmarker_201205181211-UCC-1-N-320-6.csv": "63ffe330ff251dd40170c1180529ccaa6fb07105a1b0a9c6907b633fc7a187b0",
}
# rows (terminator excluded), duration (s), repaired data rows, main axis (largest breathing-band RMS)
SESSIONS = {"201205101519": (2220, 221.95, ()), "201205101522": (1383, 138.317, ()),
            "201205181211": (3199, 319.983, (3072,))}
SHIPPED = {n: SESSIONS[n[10:22]] + ("x" if "1211-UCC" in n or "1522-UCC" in n else "z",) for n in SOURCE_SHA256}
LONG = DATA / "extmarker_201205181211-LAC-1-N-320-6.csv"


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_recording_is_the_source_file_and_loads(name):
    path = DATA / name
    assert hashlib.sha256(path.read_bytes()).hexdigest() == SOURCE_SHA256[name]
    rows, duration, repaired, axis = SHIPPED[name]
    rec = load_extmarker(path)
    assert rec.t.size == rows and rec.terminator is True and rec.repaired_rows == repaired
    assert rec.t[0] == 0.0 and rec.t[-1] == pytest.approx(duration, abs=1e-9)
    assert np.all(np.diff(rec.t) > 0) and rec.sampling_period == pytest.approx(0.1, abs=1e-9)
    assert all(rec.axis(a).shape == (rows,) for a in "xyz")
    meta = rec.metadata
    assert meta["synthetic"] is False and meta["format"] == "extmarker" and meta["licence"] == "CC BY 4.0"
    assert meta["sha256"] == SOURCE_SHA256[name] and meta["rows"] == rows and meta["duration_s"] == duration
    assert [r["data_row"] for r in meta["quirks"]["repaired_timestamps"]] == list(repaired)
    assert meta["quirks"]["terminator_row"] is True and meta["primary_axis"] == axis
    assert "xyz"[np.argmax(np.abs(meta["main_direction"]))] == axis
    assert np.linalg.norm(meta["main_direction"]) == pytest.approx(1.0, abs=1e-3)
    assert meta["nominal_sampling_period_s"] == 0.1 and meta["columns"] == ["Frame", "Timestamp", "x", "y", "z"]
    assert meta["source"]["snapshot"] == "051dc384964ede156128cb6127c4fe9a75b85d79"
    assert len(meta["attribution"]) == 2 and "Krilavicius" in meta["attribution"][0]
    assert "Pohl" in meta["attribution"][1]
    assert meta[f"{axis}_robust_peak_to_peak_mm"] == pytest.approx(robust_peak_to_peak(rec.axis(axis)), abs=1e-3)
    assert meta == recording_sidecar(path, name.removeprefix("extmarker_"))     # what the package writes


def test_the_glitched_stamp_of_the_320_s_file_is_rebuilt():
    rec = load_extmarker(LONG)
    assert rec.repaired_rows == (3072,)
    assert rec.t[3072] == pytest.approx(18440 / 60, abs=1e-9)  # the file has 614.67 ms; Frame 18440 gives 307,333 ms
    assert rec.t[3071] == 307.233 and rec.t[3073] == 307.45


def test_the_manifest_lists_the_recordings_and_their_sidecars():
    listed = dict(line.split()[::-1] for line in (DATA / "MANIFEST").read_text().splitlines())
    for name, digest in SOURCE_SHA256.items():
        assert listed[name] == digest
        side = name.replace(".csv", ".json")
        assert listed[side] == hashlib.sha256((DATA / side).read_bytes()).hexdigest()
    assert [p.name for p in recordings()] == sorted(SOURCE_SHA256)
    assert (DATA / "LICENSE-extmarker.md").is_file()


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_real_recording_through_load_breathing(name):
    t, d = load_breathing(DATA / name)
    np.testing.assert_allclose(np.diff(t), 0.04, atol=1e-9)
    assert t[0] == 0.0 and t[-1] > SHIPPED[name][1] - 0.1 - 0.04  # up to the last native sample
    assert robust_peak_to_peak(d) == pytest.approx(100.0, rel=0.05) and abs(d.mean()) < 1e-9   # scaled natively
    if "-LAC-" not in name:
        return                                  # weak markers: their spectrum peaks at the drift
    spectrum = np.abs(np.fft.rfft(d))
    f = np.fft.rfftfreq(d.size, 0.04)
    assert 3.0 < 1.0 / f[1 + np.argmax(spectrum[1:])] < 7.0  # measured 4.7, 6.6, 5.9 s


# -- synthetic files with each quirk --------------------------------------------------------------

HEADER = '"Frame";"Timestamp";"x";"y";"z"'


def _rows(n=100):
    """Frame (60 Hz clock, 6 per row), Timestamp (ms), x, y, z of a 5 s breathing."""
    frame = 6.0 * np.arange(n)
    ts = frame * 1000.0 / 60.0
    z = 60.0 + 10.0 * np.sin(2 * np.pi * ts / 5000.0)
    return np.column_stack([frame, ts, np.full(n, -490.5), np.full(n, 4.25), z])


def _write(path, rows, header=HEADER, comma=True, terminator=True):
    lines = [header] + [";".join(f"{v:.6g}" for v in r) for r in rows] + (["0;0;0;0;0"] if terminator else [])
    text = "\r\n".join(lines) + "\r\n"
    path.write_text(text.replace(".", ",") if comma else text)
    return path


def test_decimal_comma_and_dot_give_the_same_recording(tmp_path):
    a = load_extmarker(_write(tmp_path / "a.csv", _rows(), comma=True))
    b = load_extmarker(_write(tmp_path / "b.csv", _rows(), comma=False, terminator=False))
    assert a.terminator is True and b.terminator is False
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_allclose(a.t, np.arange(100) * 0.1, atol=1e-12)
    assert a.axis("x")[0] == -490.5 and a.axis("y")[0] == 4.25
    np.testing.assert_array_equal(a.axis("z"), b.axis("z"))
    assert a.repaired_rows == () and a.metadata == {}


def test_header_without_quotes_and_with_spaces_is_accepted(tmp_path):
    rec = load_extmarker(_write(tmp_path / "a.csv", _rows(), header=" Frame ; Timestamp;x ;y; z"))
    assert rec.t.size == 100


def test_one_glitched_stamp_is_repaired_and_reported(tmp_path):
    rows = _rows(200)  # 1 % of the rows may be repaired: 2
    rows[30, 1] = 5.0  # like 614.67 in the 320 s file
    rows[199, 1] = 1.0  # and the last row
    rec = load_extmarker(_write(tmp_path / "a.csv", rows))
    assert rec.repaired_rows == (30, 199)
    assert rec.t[30] == pytest.approx(3.0, abs=1e-9) and rec.t[199] == pytest.approx(19.9, abs=1e-9)


def test_a_glitched_frame_counter_does_not_move_a_good_stamp(tmp_path):
    rows = _rows()
    rows[30, 0] += 4.0  # still increasing
    assert load_extmarker(_write(tmp_path / "a.csv", rows)).repaired_rows == ()


def test_runs_of_glitches_anywhere_are_rebuilt_from_the_frame_clock(tmp_path):
    rows = _rows(200)
    bad = [0, 1, 30, 31, 32, 100, 150, 151, 198, 199]  # first and last rows, runs of 1 to 3
    rows[bad, 1] = rows[bad, 1] / 500.0
    rows[0, 1] = 777.0
    rec = load_extmarker(_write(tmp_path / "a.csv", rows))
    assert rec.repaired_rows == tuple(bad)
    np.testing.assert_allclose(rec.t, np.arange(200) * 0.1, atol=1e-9)


def test_a_clock_reset_is_an_error(tmp_path):
    rows = _rows()
    rows[50:, 1] -= 3000.0  # the stamps jump, the frames do not: a step, not a glitch
    with pytest.raises(ValueError, match=r"line 52 \(data row 50\): from this row on, Timestamp is -3000 ms off what "
                                         r"the Frame clock gives"):
        load_extmarker(_write(tmp_path / "a.csv", rows))


def test_stamps_that_disagree_with_the_frames_everywhere_are_an_error(tmp_path):
    rows = _rows()
    rows[:, 1] = np.sort(np.random.default_rng(0).uniform(0, 9900, 100))
    with pytest.raises(ValueError, match=r"time stamps disagree with the Frame clock .* disagree everywhere"):
        load_extmarker(_write(tmp_path / "a.csv", rows))


def _shipped_rows(name):
    """The data rows (terminator excluded) of a shipped recording as text lines, and its header."""
    lines = (DATA / name).read_text().splitlines()
    return lines[0], lines[1:-1]


def _inject(tmp_path, name, edit):
    header, rows = _shipped_rows(name)
    cells = [r.split(";") for r in rows]
    edit(cells)
    path = tmp_path / name
    path.write_text("\r\n".join([header] + [";".join(c) for c in cells] + ["0;0;0;0;0"]) + "\r\n")
    return path


def _stamp(cells, i, factor):
    cells[i][1] = f"{float(cells[i][1].replace(',', '.')) * factor:.1f}".replace(".", ",")


@pytest.mark.parametrize("name", sorted(SHIPPED))
@pytest.mark.parametrize("bad", [(0,), (0, 1), (-1,), (-2, -1), (10, 11), (10, 11, 12, 500, 900, 901),
                                 tuple(range(300, 320))])
def test_glitches_injected_into_the_shipped_files_are_repaired(tmp_path, name, bad):
    ref = load_extmarker(DATA / name)
    n = ref.t.size
    rows = sorted(i % n for i in bad)
    path = _inject(tmp_path, name, lambda cells: [_stamp(cells, i, 1 / 500) if i else cells[i].__setitem__(1, "777")
                                                  for i in rows])
    rec = load_extmarker(path)
    assert set(rows) <= set(rec.repaired_rows) <= set(rows) | set(ref.repaired_rows)
    np.testing.assert_allclose(rec.t, ref.t, atol=1e-3)          # within the stamps' 1 ms resolution
    for a in "xyz":
        np.testing.assert_array_equal(rec.axis(a), ref.axis(a))


@pytest.mark.parametrize("name", sorted(SHIPPED)[::4])
@pytest.mark.parametrize("edit, message", [
    (lambda c: c.__delitem__(slice(400, 430)), r"data row 399\): gap of 3.\d+ s"),                 # a real gap
    (lambda c: c.__setitem__(slice(400, 402), c[400:402][::-1]), r"data row 401\): Frame .* is not after"),
    (lambda c: [c[i].__setitem__(1, f"{float(c[i][1].replace(',', '.')) + 5000:.1f}".replace(".", ",")) for i in range(700, len(c))],
     r"data row 700\): from this row on, Timestamp is \+5000 ms off"),           # a gap of the stamps only
])
def test_what_the_frame_clock_cannot_explain_is_refused(tmp_path, name, edit, message):
    with pytest.raises(ValueError, match=message):
        load_extmarker(_inject(tmp_path, name, edit))


def test_a_gap_is_an_error_naming_where(tmp_path):
    rows = np.delete(_rows(), np.s_[40:50], axis=0)  # 1 s missing
    with pytest.raises(ValueError, match=r"line 41 \(data row 39\): gap of 1.1 s after t = 3.9 s"):
        load_extmarker(_write(tmp_path / "a.csv", rows))


def test_time_in_seconds_is_an_error(tmp_path):
    rows = _rows()
    rows[:, 1] /= 1000.0
    with pytest.raises(ValueError, match="median Timestamp spacing is 0.1 per row; Timestamp must be in ms"):
        load_extmarker(_write(tmp_path / "a.csv", rows))


def test_terminator_row_in_the_middle_is_an_error(tmp_path):
    rows = _rows()
    rows[60] = 0.0
    with pytest.raises(ValueError, match=r"line 62 \(data row 60\): the all-zero row 0;0;0;0;0 is only allowed"):
        load_extmarker(_write(tmp_path / "a.csv", rows))


def test_frame_counter_not_increasing_is_an_error(tmp_path):
    rows = _rows()
    rows[20, 0] = rows[19, 0]
    with pytest.raises(ValueError, match=r"line 22 \(data row 20\): Frame 114 is not after the previous one"):
        load_extmarker(_write(tmp_path / "a.csv", rows))


@pytest.mark.parametrize("edit, message", [
    (lambda ls: ['"Frame";"Time";"x";"y";"z"'] + ls[1:], r"line 1: the header must be"),
    (lambda ls: [ls[0].replace(";", ",")] + ls[1:], r"line 1: the header must be"),
    (lambda ls: ls[:5] + [ls[5] + ";1"] + ls[6:], r"line 6 \(data row 4\): 6 field\(s\), expected 5"),
    (lambda ls: ls[:5] + ["24;400;abc;1;2"] + ls[6:], r"line 6 \(data row 4\), column 'x': 'abc' is not a number"),
    (lambda ls: ls[:5] + ["24;400;1,2,3;1;2"] + ls[6:], r"column 'x': '1,2,3' is not a number"),
    (lambda ls: ls[:5] + ["24;400;1;NaN;2"] + ls[6:], r"line 6 \(data row 4\), column 'y': 'NaN' is NaN/infinite"),
    (lambda ls: ls[:5] + ["24;400;1;2;-inf"] + ls[6:], r"column 'z': '-inf' is NaN/infinite"),
    (lambda ls: ls[:19], r"18 sample\(s\), at least 20 needed"),
    (lambda ls: [], r"empty file"),
])
def test_bad_files_are_named(tmp_path, edit, message):
    path = _write(tmp_path / "bad.csv", _rows())
    path.write_text("\n".join(edit(path.read_text().splitlines())))
    with pytest.raises(ValueError, match=message) as exc:
        load_extmarker(path)
    assert str(path) in str(exc.value)


def test_missing_file_and_unknown_axis_are_named(tmp_path):
    with pytest.raises(ValueError, match="recording not found"):
        load_extmarker(tmp_path / "none.csv")
    with pytest.raises(ValueError, match="is a directory, not a file"):
        load_extmarker(tmp_path)
    for bad in (0.0, float("nan"), 1e300):
        with pytest.raises(ValueError, match="peak_to_peak must be"):
            load_breathing(tmp_path / "a.csv", peak_to_peak=bad)
    rec = load_extmarker(_write(tmp_path / "a.csv", _rows()))
    with pytest.raises(ValueError, match=r"axis must be one of 'x', 'y', 'z', got 'w'"):
        rec.axis("w")
    with pytest.raises(ValueError, match="axis must be one of"):
        load_breathing(tmp_path / "a.csv", axis="w")


def test_a_tampered_copy_is_refused_where_the_manifest_lists_it(tmp_path):
    (tmp_path / "repo").mkdir()
    copy = tmp_path / "repo" / LONG.name
    shutil.copy(LONG, copy)
    shutil.copy(DATA / "MANIFEST", tmp_path / "repo" / "MANIFEST")
    assert load_extmarker(copy).repaired_rows == (3072,)
    copy.write_bytes(LONG.read_bytes().replace(b"129,65", b"129,75"))
    with pytest.raises(ValueError, match=rf"{LONG.name}: the file differs from .*MANIFEST: sha256 expected "
                                         rf"{SOURCE_SHA256[LONG.name]}, actual [0-9a-f]{{64}}"):
        load_extmarker(copy)
    (tmp_path / "repo" / "MANIFEST").write_text("0" * 64 + "  other.csv\n")  # not listed: a user's own file
    assert load_extmarker(copy).t.size == 3199


def test_recordings_are_the_csv_files_with_an_extmarker_sidecar(tmp_path):
    for name in ("b.csv", "a.csv", "c.csv"):
        _write(tmp_path / name, _rows())
    (tmp_path / "a.json").write_text(json.dumps({"format": "extmarker"}))
    (tmp_path / "b.json").write_text(json.dumps({"format": "extmarker"}))
    (tmp_path / "c.json").write_text(json.dumps({"synthetic": True}))
    assert [p.name for p in recordings(tmp_path)] == ["a.csv", "b.csv"]
    assert load_extmarker(tmp_path / "a.csv").metadata == {"format": "extmarker"}
    with pytest.raises(ValueError, match="data_dir must be a directory"):
        recordings(tmp_path / "nowhere")


def test_an_extmarker_file_is_known_by_its_sidecar_or_else_its_header(tmp_path):
    _write(tmp_path / "plain.csv", _rows())                                        # no sidecar: the header
    assert is_extmarker(tmp_path / "plain.csv")
    (tmp_path / "bom.csv").write_bytes(b"\xef\xbb\xbf" + (tmp_path / "plain.csv").read_bytes())
    assert is_extmarker(tmp_path / "bom.csv")
    (tmp_path / "motion.csv").write_text("t,x\n0,1\n")
    assert not is_extmarker(tmp_path / "motion.csv")
    (tmp_path / "motion.json").write_text(json.dumps({"format": "extmarker"}))    # the sidecar decides
    assert is_extmarker(tmp_path / "motion.csv")
    (tmp_path / "plain.json").write_text(json.dumps({"units": {"t": "s"}}))
    assert not is_extmarker(tmp_path / "plain.csv")
    (tmp_path / "plain.json").write_text("{not json")                              # unreadable: not one
    assert not is_extmarker(tmp_path / "plain.csv")


# -- resampling and scaling -----------------------------------------------------------------------

def test_upsampling_irregular_10_hz_to_25_hz_matches_the_sine():
    rng = np.random.default_rng(1)
    t = np.arange(600) * 0.1 + rng.uniform(-0.02, 0.02, 600)
    tk, xk = resample_polyphase(t, 3.0 * np.sin(2 * np.pi * 0.2 * t), 0.04)
    np.testing.assert_allclose(np.diff(tk), 0.04, atol=1e-12)
    assert tk[0] == t[0] and t[-1] - 0.1 < tk[-1] <= t[-1]
    inner = (tk > t[0] + 3.0) & (tk < t[-1] - 3.0)
    assert np.max(np.abs(xk - 3.0 * np.sin(2 * np.pi * 0.2 * tk))[inner]) < 1e-3 * 3.0


def test_downsampling_25_hz_to_10_hz_removes_what_would_alias():
    t = np.arange(1500) * 0.04
    slow, fast = np.sin(2 * np.pi * 0.2 * t), 0.5 * np.sin(2 * np.pi * 8.0 * t + 0.3)  # 8 Hz > 5 Hz (new Nyquist)
    tk, xk = resample_polyphase(t, 20.0 + slow + fast, 0.1)
    np.testing.assert_allclose(np.diff(tk), 0.1, atol=1e-12)
    inner = (tk > 3.0) & (tk < t[-1] - 3.0)
    residual = (xk - 20.0 - np.sin(2 * np.pi * 0.2 * tk))[inner]
    assert np.max(np.abs(residual)) < 1e-3  # the 0.2 Hz part kept, and the 8 Hz part gone (< 2 % of 0.5)
    naive = np.interp(tk, t, 20.0 + slow + fast) - 20.0 - np.sin(2 * np.pi * 0.2 * tk)
    assert np.max(np.abs(naive[inner])) > 0.3  # plain interpolation aliases it to 2 Hz


def test_resampling_keeps_a_trend_without_edge_transient():
    t = np.arange(200) * 0.1
    tk, xk = resample_polyphase(t, 100.0 + 2.0 * t, 0.04)
    np.testing.assert_allclose(xk, 100.0 + 2.0 * tk, atol=1e-9)


@pytest.mark.parametrize("Ts, message", [
    (0.0, "Ts must be > 0"), (-0.04, "Ts must be > 0"), (float("nan"), "Ts must be finite"),
    ("0.04", "Ts must be a finite real number"), (True, "Ts must be a finite real number"),
    (0.1 / 60, r"Ts must be in \[0.002, 5\] s \(up- or downsampling at most 50x"),
    (6.0, r"Ts must be in \[0.002, 5\] s"),
])
def test_bad_sampling_period_is_named(Ts, message):
    t = np.arange(100) * 0.1
    with pytest.raises(ValueError, match=message):
        resample_polyphase(t, np.sin(t), Ts)


def test_bad_samples_are_named():
    t = np.arange(10) * 0.1
    with pytest.raises(ValueError, match="same length >= 4"):
        resample_polyphase(t, np.ones(9), 0.04)
    with pytest.raises(ValueError, match=r"t must be a finite 1-D array of at least 4 sample\(s\), got shape \(3,\)"):
        resample_polyphase(t[:3], np.ones(3), 0.04)
    with pytest.raises(ValueError, match=r"x must be a finite 1-D array \(no NaN or infinity\), got 4 non-finite "
                                         r"value\(s\), the first at index 6"):
        resample_polyphase(t, np.where(t > 0.5, np.nan, 1.0), 0.04)
    with pytest.raises(ValueError, match=r"t must increase strictly, but t\[5\]"):
        resample_polyphase(np.r_[t[:5], t[4], t[6:]], np.ones(10), 0.04)


def test_to_pixels_gives_a_robust_peak_to_peak_of_100_px():
    x = 60.0 + 10.0 * np.sin(np.linspace(0, 40 * np.pi, 4000))
    x[[100, 2000]] = [500.0, -300.0]  # tracker spikes do not set the scale
    d = to_pixels(x)
    assert robust_peak_to_peak(d) == pytest.approx(100.0, rel=1e-12) and abs(d.mean()) < 1e-9
    assert robust_peak_to_peak(x) == pytest.approx(20.0, rel=1e-3)
    assert pixel_scale(x, 50.0) == pytest.approx(50.0 / robust_peak_to_peak(x), rel=1e-12)
    with pytest.raises(ValueError, match="x is constant"):
        to_pixels(np.full(50, 64.7))
    with pytest.raises(ValueError, match="peak_to_peak must be > 0"):
        to_pixels(x, peak_to_peak=0.0)
    with pytest.raises(ValueError, match="finite 1-D array"):
        to_pixels([1.0, np.inf, 2.0])


def test_a_utf8_bom_and_lf_line_ends_are_accepted(tmp_path):
    path = _write(tmp_path / "a.csv", _rows())
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes().replace(b"\r\n", b"\n"))
    np.testing.assert_allclose(load_extmarker(path).t, np.arange(100) * 0.1, atol=1e-12)


def test_a_huge_cell_is_named_by_file_row_and_column(tmp_path):
    rows = _rows()
    rows[40, 4] = 1e308
    with pytest.raises(ValueError, match=r"a.csv: line 42 \(data row 40\), column 'z': '1e\+308' is out of range"):
        load_extmarker(_write(tmp_path / "a.csv", rows))


def test_a_tracker_spike_is_refused_by_load_breathing_and_does_not_set_the_scale(tmp_path):
    rows = _rows(600)
    rows[300, 4] = 1e6
    path = _write(tmp_path / "a.csv", rows)
    with pytest.raises(ValueError, match=r"a.csv: line 302 \(data row 300\): z = 1e\+06 lies .* robust peaks to peak "
                                         r"from the median, more than 10"):
        load_breathing(path)
    rows[300, 4] = 60.0 + 3 * 20.0                 # a spike of 3 peaks to peak: kept, the scale unchanged
    _, d = load_breathing(_write(tmp_path / "b.csv", rows))
    assert np.percentile(d, 99.5) - np.percentile(d, 0.5) == pytest.approx(100.0, rel=0.02)


def test_complex_input_is_refused_not_cut_to_its_real_part():
    with pytest.raises(ValueError, match="x must be a finite 1-D array of real numbers, got complex values"):
        to_pixels(np.ones(10) * (1 + 1j))


def test_the_main_direction_is_the_largest_breathing_motion_and_can_be_overridden(tmp_path):
    rows = _rows(600)
    rows[:, 2] = -490.0 + 0.05 * np.arange(600)    # a drift of 30 mm on x: not breathing
    breath = np.sin(2 * np.pi * rows[:, 1] / 4000.0)
    rows[:, 3] = 4.0 + 12.0 * breath                # y and z breathe together, 3 : 4
    rows[:, 4] = 60.0 + 16.0 * breath
    path = _write(tmp_path / "a.csv", rows)
    np.testing.assert_allclose(main_direction(load_extmarker(path)), [0.0, 0.6, 0.8], atol=1e-3)
    _, d = load_breathing(path)
    _, dx = load_breathing(path, axis="x")
    ref = np.sin(2 * np.pi * np.arange(d.size)[50:-50] * 0.04 / 4.0)
    assert np.corrcoef(d[50:-50], ref)[0, 1] > 0.999 and abs(np.corrcoef(dx[50:-50], ref)[0, 1]) < 0.2


def test_import_recording_copies_the_file_writes_its_sidecar_and_lists_both(tmp_path):
    src = DATA / "extmarker_201205101522-UCC-1-N-138-6.csv"
    csv, side = import_recording(src, tmp_path)
    assert csv.read_bytes() == src.read_bytes() and csv.name == src.name
    assert json.loads(side.read_text()) == json.loads(src.with_suffix(".json").read_text())
    listed = dict(line.split()[::-1] for line in (tmp_path / "MANIFEST").read_text().splitlines())
    assert listed == {csv.name: SOURCE_SHA256[csv.name], side.name: hashlib.sha256(side.read_bytes()).hexdigest()}
    bad = tmp_path / "bad.csv"
    bad.write_text("nothing")
    with pytest.raises(ValueError, match="header"):
        import_recording(bad, tmp_path / "elsewhere")
    assert not (tmp_path / "elsewhere").exists()


# -- properties: any pattern of glitches the frame clock explains is rebuilt ----------------------
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(runs=st.lists(st.tuples(st.integers(0, 299), st.integers(1, 8), st.sampled_from([1 / 500, 0.0, 3.0, -1.0])),
                     max_size=6),
       jitter=st.booleans())
def test_property_glitch_runs_anywhere_are_rebuilt_exactly(tmp_path, runs, jitter):
    rows = _rows(300)
    if jitter:                                          # 6 or 7 frames per row, as the tracker does
        rows[:, 0] = np.cumsum(np.r_[0, np.where(np.arange(299) % 9 == 4, 7, 6)])
        rows[:, 1] = np.round(rows[:, 0] * 1000 / 60)
    clean = rows[:, 1] / 1e3
    bad = sorted({i for start, n, _ in runs for i in range(start, min(start + n, 300))})
    for start, n, factor in runs:
        rows[start:start + n, 1] = rows[start:start + n, 1] * factor - (5000.0 if factor == 0 else 0.0)
    hit = [i for i in bad if abs(rows[i, 1] / 1e3 - clean[i]) > 0.05]
    rec = load_extmarker(_write(tmp_path / "p.csv", rows))
    assert set(hit) <= set(rec.repaired_rows)
    np.testing.assert_allclose(rec.t, clean, atol=1e-3)


X20 = 20.0 * np.sin(2 * np.pi * np.arange(1500) * 0.04 / 5.0)


@pytest.mark.parametrize("call, words", [
    (lambda: to_pixels(X20, 1e300), ["peak_to_peak must be in [1e-06, 1e+09] px, got 1e+300"]),
    (lambda: to_pixels(X20, 1e-7), ["peak_to_peak must be in [1e-06, 1e+09] px"]),
    (lambda: pixel_scale(X20, 2e9), ["peak_to_peak must be in"]),
    (lambda: to_pixels(X20, 1j), ["peak_to_peak must be a finite real number"]),
    (lambda: to_pixels(np.r_[X20, 1e308, -1e308]),
     ["x: scaled to a robust peak to peak of 100 px it reaches beyond 1e+09 px", "x[1500] = 1e+308", "outlier"]),
    (lambda: to_pixels(np.r_[X20, 1e12]), ["x[1500] = 1e+12", "robust peaks to peak from the median"]),
    (lambda: pixel_scale(np.r_[np.zeros(10), np.full(10, 5e-324)]), ["too small to scale", "largest float"]),
    (lambda: pixel_scale(np.full(20, 3.0)), ["x is constant"]),
    (lambda: to_pixels([[1.0, 2.0], [3.0]]), ["x", "ragged"]),
    (lambda: to_pixels(np.ones(10, dtype=bool)), ["x", "booleans"]),
    (lambda: pixel_scale("abc"), ["x", "'abc'"]),
    (lambda: cycle_lengths([[1.0, 2.0], [3.0]], 0.04), ["d", "ragged"]),
])
def test_bad_input_to_the_scaling_is_a_value_error_naming_it(call, words):
    with pytest.raises(ValueError) as exc:
        call()
    message = str(exc.value)
    assert "\n" not in message and all(w in message for w in words), message


@pytest.mark.parametrize("power", [-900, -340, 0, 330, 1000])
def test_the_scaling_to_px_is_exactly_scale_invariant_and_bounded(power):
    """``x 2^p`` gives the same px to the last bit for every ``p`` that leaves no sample subnormal (values
    near both ends of the float range included); the limits of the range of ``peak_to_peak`` are accepted."""
    ref = to_pixels(X20)
    np.testing.assert_array_equal(to_pixels(X20 * 2.0 ** power), ref)
    assert robust_peak_to_peak(ref) == pytest.approx(100.0, rel=1e-12)
    for ptp in (MIN_MOTION_PX, MAX_DISPLACEMENT_PX):
        px = to_pixels(X20 * 2.0 ** power, ptp)
        assert robust_peak_to_peak(px) == pytest.approx(ptp, rel=1e-12) and np.abs(px).max() <= MAX_DISPLACEMENT_PX
