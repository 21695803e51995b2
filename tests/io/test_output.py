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


def test_an_undefined_value_is_an_empty_field_and_reads_back_as_nan(tmp_path):
    import numpy as np

    from repswitch.io.output import write_columns

    out = tmp_path / "u.csv"
    sigma = np.array([np.nan, np.nan, 2.5, 0.125])
    write_columns(out, ["t", "sigma"], [[0.0, 0.04, 0.08, 0.12], sigma], undefined=["sigma"])
    assert out.read_bytes().decode().split("\r\n") == ["t,sigma", "0.0,", "0.04,", "0.08,2.5", "0.12,0.125", ""]
    back = np.genfromtxt(out, delimiter=",", names=True)
    assert np.array_equal(np.isnan(back["sigma"]), np.isnan(sigma)) and list(back["sigma"][2:]) == [2.5, 0.125]


@pytest.mark.parametrize("columns, undefined, words", [
    ([[0.0, 1.0], [1.0, float("nan")]], (), ["column 'y'", "nan", "row 3"]),
    ([[0.0, 1.0], [float("inf"), 1.0]], ("y",), ["column 'y'", "inf", "row 2"]),
    ([[0.0, float("nan")], [1.0, 1.0]], ("y",), ["column 't'", "row 3"]),
    ([[0.0, 1.0], [1.0, 1.0]], ("z",), ["undefined must name columns", "'z'"]),
])
def test_a_non_finite_value_is_refused_and_nothing_is_written(tmp_path, columns, undefined, words):
    from repswitch.io.output import write_columns

    out = tmp_path / "x.csv"
    out.write_text("keep")
    with pytest.raises(ValueError) as exc:
        write_columns(out, ["t", "y"], columns, undefined=undefined)
    for word in words:
        assert word in str(exc.value), (word, str(exc.value))
    assert out.read_text() == "keep" and sorted(p.name for p in tmp_path.iterdir()) == ["x.csv"]
