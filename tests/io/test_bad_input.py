"""Bad input in files: one table of refusals by the loaders and writers of :mod:`repswitch.io`.

Every row of ``IO`` prepares a copy of ``data/`` (a broken ``MANIFEST``, ...), calls a loader or
writer on it and must get a ``ValueError`` of one line naming the problem, with nothing written
or changed in the folder.  The tests after the table follow one tampered file through the
checks: a changed digit or sidecar is refused by its digest in ``data/MANIFEST``, a file
without a MANIFEST loads unchecked, files the MANIFEST does not list are reported.
"""
from __future__ import annotations

import hashlib
import json
import shutil
from collections import Counter

import numpy as np
import pytest

from repswitch.io.recordings import load_breathing, recordings
from repswitch.io.paths import data_dir
from repswitch.io.traces import check_manifest, load_motion, load_trace, read_json_object, save_trace

DATA = data_dir()


def _snapshot(folder):
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _manifest(text):
    """Write ``text`` as the MANIFEST of a data copy, ``LINE0`` standing for its open_loop_device.csv line."""
    def prepare(d):
        line0 = [ln for ln in (DATA / "MANIFEST").read_text().splitlines() if ln.endswith("  open_loop_device.csv")][0]
        (d / "MANIFEST").write_text(text.replace("LINE0", line0))
    return prepare


BROKEN_MANIFESTS = [
    ("", "the MANIFEST is empty"),
    ("\n", "the MANIFEST is empty"),
    ("\nLINE0\n", "line 1 is blank"),
    ("LINE0\n\nLINE0\n", "line 2 is blank"),
    ("LINE0\n   \nLINE0\n", "line 2 is blank"),
    ("LINE0\nnot-a-digest  open_loop_device.csv\n", "line 2 is malformed"),
    ("LINE0\n" + "0" * 63 + "  open_loop_device.csv\n", "line 2 is malformed"),
    ("LINE0\n" + "g" * 64 + "  open_loop_device.csv\n", "line 2 is malformed"),
    ("LINE0\n" + "0" * 64 + "\n", "line 2 is malformed"),
    ("LINE0\nLINE0\n", "line 2 lists 'open_loop_device.csv' a second time"),
]

def _sidecar(change):
    """Replace the sidecar of ``open_loop_device`` in a copy of ``data/`` (MANIFEST dropped: a user's own file)."""
    def prepare(d):
        (d / "MANIFEST").unlink()
        side = d / "open_loop_device.json"
        meta = json.loads(side.read_text())
        side.write_text(change(meta) if callable(change) else change)
    return prepare


def _set(key, value):
    """The sidecar with ``key`` (dotted for nested objects) set to ``value``, as JSON text."""
    def change(meta):
        holder, parts = meta, key.split(".")
        for part in parts[:-1]:
            holder = holder.setdefault(part, {})
        holder[parts[-1]] = value
        return json.dumps(meta)
    return change


def _drop(key):
    def change(meta):
        meta.pop(key)
        return json.dumps(meta)
    return change


LOAD = lambda d: load_trace(d / "open_loop_device.csv")   # noqa: E731
SIDECARS = [
    ("[]", ["open_loop_device.json", "JSON object", "list"]),
    ("5", ["open_loop_device.json", "JSON object", "int"]),
    ("{", ["open_loop_device.json", "not valid JSON"]),
    (_drop("columns"), ["open_loop_device.json", "missing key 'columns'"]),
    (_drop("sampling_period_s"), ["open_loop_device.json", "missing key 'sampling_period_s'"]),
    (_set("columns", 5), ["open_loop_device.json", "key 'columns'", "got 5"]),
    (_set("columns", []), ["key 'columns'"]),
    (_set("columns", ["t", "t"]), ["key 'columns'", "distinct"]),
    (_set("columns", ["t", 3]), ["key 'columns'"]),
    (_set("units", ["s"]), ["key 'units'"]),
    (_set("units", {"t": 1}), ["key 'units'"]),
    (_set("sampling_period_s", "0.04"), ["key 'sampling_period_s'", '"0.04"']),
    (_set("sampling_period_s", 0), ["key 'sampling_period_s'", "> 0"]),
    (_set("sampling_period_s", True), ["key 'sampling_period_s'"]),
    (_set("sampling_period_s", float("nan")), ["key 'sampling_period_s'"]),
    (_set("period_s", -5.0), ["key 'period_s'"]),
    (_set("period_s", "5"), ["key 'period_s'"]),
    (_set("time_column", 0), ["key 'time_column'"]),
    (_set("primary_column", "nothing"), ["key 'primary_column'", "'nothing'"]),
    (_set("synthetic", "yes"), ["key 'synthetic'"]),
    (_set("emulator", []), ["key 'emulator'"]),
    (_set("emulator.parameters", 3), ["key 'emulator.parameters'"]),
    (_set("emulator.parameters.detection_noise_std_px", "0.2"), ["detection_noise_std_px", '"0.2"']),
    (_set("emulator.parameters.detection_noise_std_px", -1), ["detection_noise_std_px", "[0, 1e+09]", "got -1"]),
    (_set("emulator.parameters.pixel_size_px", None), ["pixel_size_px"]),
    (_set("time_column", "tt"), ["open_loop_device.json", "key 'time_column' must be one of 'columns'", "'tt'"]),
    (_set("emulator.parameters.detection_noise_std_px", 1e308), ["detection_noise_std_px", "[0, 1e+09]", "1e+308"]),
    (_set("emulator.parameters.pixel_size_px", 2e9), ["pixel_size_px", "[0, 1e+09]"]),
    (_set("units.t", "h"), ["open_loop_device.json", "key 'units.t' must be one of the known units", "'h'"]),
    (_set("units.t", "px"), ["open_loop_device.json", "key 'units.t' (the time column) must be 's' or 'ms'"]),
    (_set("units.t", "ms"), ["open_loop_device.json", "key 'sampling_period_s' is 0.04 s", "steps by 4e-05 s",
                             "factor 1000", "key 'units.t'"]),
    (_set("sampling_period_s", 0.05),
     ["open_loop_device.json", "key 'sampling_period_s' is 0.05 s", "steps by 0.04 s"]),
    (lambda meta: json.dumps({**meta, "units": {k: v for k, v in meta["units"].items() if k != "y_x"}}),
     ["open_loop_device.json", "key 'units' must give the unit of every column", "'y_x'"]),
]


def _directory(name):
    def prepare(d):
        (d / name).mkdir()
    return prepare


# (class, prepare(folder) or None, call(folder), words the one-line message must contain)
IO = [
    *[("sidecar schema", _sidecar(change), LOAD, words) for change, words in SIDECARS],
    ("directory", _directory("dir.csv"), lambda d: load_motion(d / "dir.csv"), ["dir.csv", "is a directory"]),
    ("directory", _directory("dir.json"), lambda d: read_json_object(d / "dir.json"), ["dir.json", "is a directory"]),
    ("directory", None, lambda d: load_motion(d / "none.csv"), ["none.csv", "not found"]),
    ("directory", _directory("dir.csv"), lambda d: load_trace(d / "dir.csv"), ["dir.csv", "is a directory"]),
    ("directory", lambda d: ((d / "open_loop_device.json").unlink(), (d / "open_loop_device.json").mkdir()), LOAD,
     ["open_loop_device.json", "is a directory"]),
    ("scaling", None, lambda d: load_motion(d / "open_loop_device.csv", value_column="y_y", scale=1e308),
     ["scale", "overflows", "y_y"]),
    ("scaling", None, lambda d: load_motion(d / "open_loop_device.csv", value_column="y_y", scale=float("nan")),
     ["scale", "finite"]),
    ("scaling", None, lambda d: load_motion(d / "open_loop_device.csv", value_column="y_y", scale=0.0),
     ["scale", "non-zero"]),
    ("recording", None, lambda d: load_breathing(recordings()[0], axis="q"), ["axis"]),
    ("recording", None, lambda d: load_breathing(recordings()[0], Ts=50.0), ["Ts must be in"]),
    ("trace columns", None,
     lambda d: save_trace(d / "a.csv", {"t": np.arange(5) * 0.04, "y_x": np.zeros(4)}, {"t": "s", "y_x": "px"}, {}),
     ["same length", "'t': 5, 'y_x': 4"]),
    *[("broken MANIFEST", _manifest(text), call, [words])
      for text, words in BROKEN_MANIFESTS
      for call in (check_manifest, lambda d: load_trace(d / "open_loop_device.csv"))],
]


@pytest.mark.parametrize("cls, prepare, call, words", IO, ids=[f"{c}#{i}" for i, (c, _, _, _) in enumerate(IO)])
def test_file_bad_input_is_a_one_line_value_error_and_writes_nothing(copy_data, tmp_path, data_stamps, cls, prepare,
                                                                  call, words):
    d = copy_data(tmp_path)
    if prepare is not None:
        prepare(d)
    before, data_before = _snapshot(d), data_stamps()
    with pytest.raises(ValueError) as exc:
        call(d)
    message = str(exc.value)
    assert "\n" not in message.strip(), message
    for word in words:
        assert word in message, (word, message)
    assert _snapshot(d) == before and data_stamps() == data_before


def test_the_table_covers_the_classes():
    classes = Counter(c for c, _, _, _ in IO)
    assert len(IO) >= 20 and len(classes) >= 3, (len(IO), classes)


# ----------------------------------------------------------------------- tampered and unlisted files
def test_one_changed_digit_is_refused_by_load_trace(tmp_path, copy_data, change_one_digit):
    d = copy_data(tmp_path)
    assert load_trace(d / "open_loop_device.csv").t.size == 1501     # the intact copy loads
    expected = [ln.split()[0] for ln in (d / "MANIFEST").read_text().splitlines()
                if ln.endswith("  open_loop_device.csv")][0]
    change_one_digit(d / "open_loop_device.csv")
    with pytest.raises(ValueError, match=rf"open_loop_device.csv: the file differs from .*MANIFEST: "
                                         rf"sha256 expected {expected}, actual [0-9a-f]{{64}}"):
        load_trace(d / "open_loop_device.csv")
    assert check_manifest(d) == ["open_loop_device.csv"]


def test_a_changed_sidecar_is_refused(tmp_path, copy_data):
    d = copy_data(tmp_path)
    side = d / "fig13a_prc.json"
    side.write_text(side.read_text().replace('"period_s": 5.0', '"period_s": 4.0'))
    with pytest.raises(ValueError, match=r"fig13a_prc.json: the file differs from .*MANIFEST"):
        load_trace(d / "fig13a_prc.csv")


def test_a_file_without_manifest_loads_unchecked(tmp_path, change_one_digit):
    for suffix in (".csv", ".json"):
        shutil.copy(DATA / f"open_loop_device{suffix}", tmp_path / f"open_loop_device{suffix}")
    change_one_digit(tmp_path / "open_loop_device.csv")      # a user's own edited file
    assert load_trace(tmp_path / "open_loop_device.csv").t.size == 1501


def test_data_files_the_manifest_does_not_list_are_reported(tmp_path, copy_data):
    d = copy_data(tmp_path)
    shutil.copy(d / "open_loop_device.csv", d / "extra.csv")
    (d / "extra.json").write_text("{}")
    (d / "notes.txt").write_text("not a data file")
    assert check_manifest(d) == ["extra.csv", "extra.json"]
    lines = (d / "MANIFEST").read_text().splitlines()
    (d / "MANIFEST").write_text("\n".join(ln for ln in lines if "fig13b" not in ln) + "\n")
    assert check_manifest(d) == ["extra.csv", "extra.json", "fig13b_feedback.csv", "fig13b_feedback.json"]
    (d / "open_loop_human.json").unlink()
    assert check_manifest(d)[0] == "open_loop_human.json"  # listed but missing


def test_bom_and_crlf_load_as_the_original(tmp_path):
    """A trace and its sidecar saved with a UTF-8 byte-order mark and CRLF line ends load as the originals."""
    for suffix in (".csv", ".json"):
        text = (DATA / f"open_loop_device{suffix}").read_text()
        (tmp_path / f"t{suffix}").write_bytes(b"\xef\xbb\xbf" + text.replace("\n", "\r\n").encode())
    a, b = load_trace(DATA / "open_loop_device.csv"), load_trace(tmp_path / "t.csv")
    assert list(a.columns) == list(b.columns) and a.metadata == b.metadata
    assert all(np.array_equal(a.columns[k], b.columns[k]) for k in a.columns)
    t, x = load_motion(tmp_path / "t.csv", value_column="y_y")
    assert np.array_equal(x, a["y_y"])


def test_a_manifest_with_bom_and_crlf_is_read_as_the_original(tmp_path, copy_data):
    d = copy_data(tmp_path)
    text = (d / "MANIFEST").read_text()
    (d / "MANIFEST").write_bytes(b"\xef\xbb\xbf" + text.replace("\n", "\r\n").encode())
    assert check_manifest(d) == [] and load_trace(d / "open_loop_device.csv").t.size == 1501


@pytest.mark.parametrize("tail", ["\n\n", "\r\n\r\n\r\n", "\n   \n\t\n"])
def test_blank_lines_at_the_end_load_as_the_original(tmp_path, copy_data, tail):
    """A trace, its sidecar, a user's CSV and a MANIFEST ending in blank lines read as the originals."""
    for suffix in (".csv", ".json"):
        text = (DATA / f"open_loop_device{suffix}").read_text()
        (tmp_path / f"t{suffix}").write_bytes(b"\xef\xbb\xbf" + (text + tail).encode())
    a, b = load_trace(DATA / "open_loop_device.csv"), load_trace(tmp_path / "t.csv")
    assert a.metadata == b.metadata and all(np.array_equal(a.columns[k], b.columns[k]) for k in a.columns)
    assert np.array_equal(load_motion(tmp_path / "t.csv", value_column="y_y")[1], a["y_y"])
    (tmp_path / "data").mkdir()
    d = copy_data(tmp_path / "data")
    (d / "MANIFEST").write_text((d / "MANIFEST").read_text() + tail)
    assert check_manifest(d) == [] and load_trace(d / "open_loop_device.csv").t.size == 1501


def test_a_blank_line_inside_a_csv_is_named(tmp_path):
    lines = (DATA / "open_loop_device.csv").read_text().splitlines()
    (tmp_path / "t.csv").write_text("\n".join(lines[:10] + [""] + lines[10:]) + "\n")
    with pytest.raises(ValueError, match=r"t.csv: row 11 has 0 fields, the header has 5"):
        load_motion(tmp_path / "t.csv", value_column="y_y")


def test_a_sidecar_without_time_column_needs_a_column_t(tmp_path):
    for suffix in (".csv", ".json"):
        shutil.copy(DATA / f"open_loop_device{suffix}", tmp_path / f"t{suffix}")
    meta = json.loads((tmp_path / "t.json").read_text())
    meta.pop("time_column", None)
    meta["columns"] = [c for c in meta["columns"] if c != "t"]
    (tmp_path / "t.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"t.json: key 'time_column' must be one of 'columns' .*, absent, so 't'"):
        load_trace(tmp_path / "t.csv")
    (tmp_path / "t.json").unlink()
    (tmp_path / "t.json").symlink_to(tmp_path / "nowhere.json")
    with pytest.raises(ValueError, match=r"t.json: is a link to nothing"):
        load_trace(tmp_path / "t.csv")
