"""The rows of the results JSON (``repswitch.book.results``): what a notebook writes for the report.

Fast: nothing is executed.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from repswitch.book.results import claim, extension, load_results, note, setting, write_results


def test_claim_rows_turn_numbers_into_text_at_four_significant_digits():
    row = claim("c", "a quantity", 0.325, np.float64(-0.96525856162), 1.23456e-13, "✓", "01_x")
    assert (row["paper"], row["ours"], row["difference"]) == ("0.325", "-0.9653", "1.235e-13")
    assert claim("z", "q", 0, "text", True, "≈", "x")["paper"] == "0"
    assert setting("σ", np.float64(63.04), "why")["value"] == "63.04"
    assert setting("deltas", (np.float64(-0.3), 0.3), "why")["value"] == "[-0.3, 0.3]"


def test_rows_refuse_a_status_outside_the_three():
    with pytest.raises(ValueError, match="status"):
        claim("c", "q", 1, 1, 0, "ok", "x")
    with pytest.raises(ValueError, match="status"):
        extension("e", "q", "≤ 1", "0.5", "met", "x")
    with pytest.raises(ValueError, match="'bad'"):
        write_results("unused.json", "01_x", {}, {}, [dict(claim("a", "q", 1, 1, 0, "✓", "x"), id="bad", status="?")], [])


def test_write_results_writes_the_contract_and_load_results_reads_it_back(tmp_path):
    data = write_results(tmp_path / "01_x.json", "01_x", {"N": np.int64(125), "deltas": np.array([-0.3, 0.3])},
                         {"rho": np.float64(0.5), "bad": float("inf")}, [claim("a", "q", 1, 1, 0, "✓", "01_x")],
                         [setting("s", 1, "why")], [extension("e", "q", "≤ 1", "0.5", "✓", "01_x")],
                         [note("Solver", "a margin of 0.25")])
    assert set(data) == {"notebook", "parameters", "results", "claims", "unspecified_settings", "extensions", "notes"}
    assert json.loads((tmp_path / "01_x.json").read_text(encoding="utf-8")) == data
    assert data["parameters"] == {"N": 125, "deltas": [-0.3, 0.3]} and data["results"]["bad"] == "inf"
    plain = write_results(tmp_path / "02_y.json", "02_y", {}, {}, [], [])
    assert "extensions" not in plain and "notes" not in plain            # empty parts are left out
    (tmp_path / "timings.json").write_text('{"notebooks": []}', encoding="utf-8")
    (tmp_path / "03_broken.json").write_text("{not json", encoding="utf-8")
    assert [r["notebook"] for r in load_results(tmp_path)] == ["01_x", "02_y"]


def test_notes_are_titled_text():
    assert note("  Solver ", "\n text \n") == {"title": "Solver", "text": "text"}
    with pytest.raises(ValueError, match="note title"):
        note(" ", "x")
    with pytest.raises(ValueError, match="text must be a string"):
        note("t", 1.0)
