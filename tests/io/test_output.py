"""The writers of :mod:`repswitch.io.output`: an atomic replace that keeps the file's mode, JSON
without NaN or infinities, and a new output path beside the inputs accepted."""
import json

import pytest

from repswitch.io.output import atomic_open, check_output_path, dumps, write_json


def test_atomic_open_replaces_and_keeps_the_mode(tmp_path):
    target = tmp_path / "a.txt"
    target.write_text("old")
    target.chmod(0o640)
    with atomic_open(target) as fh:
        fh.write("new")
        assert target.read_text() == "old"           # not visible before the rename
    assert target.read_text() == "new" and (target.stat().st_mode & 0o777) == 0o640
    with pytest.raises(RuntimeError):
        with atomic_open(target) as fh:
            fh.write("half")
            raise RuntimeError("stop")
    assert target.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_json_never_holds_nan(tmp_path):
    obj = {"a": float("nan"), "b": [float("inf"), -float("inf"), 1.5], "c": {"d": 2}}
    assert json.loads(dumps(obj)) == {"a": None, "b": [None, None, 1.5], "c": {"d": 2}}
    write_json(tmp_path / "x.json", obj)
    text = (tmp_path / "x.json").read_text()
    assert "NaN" not in text and "Infinity" not in text


def test_check_output_path_accepts_a_new_file(tmp_path):
    assert check_output_path(tmp_path / "new.csv", inputs=[tmp_path / "in.csv"]) == tmp_path / "new.csv"
