"""The Discussion chapter generated from the results (``repswitch.book.discussion``)."""
from __future__ import annotations

from repswitch.book.discussion import discussion_markdown
from repswitch.book.results import claim, extension


def _results():
    return [{"notebook": "01_a", "claims": [claim("c1", "one period", "perfect", 9.3e-13, 9.3e-13, "✓", "01_a"),
                                             claim("c2", "slower | cancel", "more time", 17.6, 10.4, "≈", "01_a",
                                                   "the paper shows a curve")]},
            {"notebook": "09_b", "claims": [],
             "extensions": [extension("e1", "median R", "≤ 0.3", 0.28, "✓", "09_b"),
                            extension("e2", "worst R", "≤ 0.5", 0.641, "✗", "09_b", "sudden deep breaths")]}]


def test_rows_go_to_the_section_of_their_status_with_their_values():
    md = discussion_markdown(_results(), {"01_a"})
    sections = md.split("\n## ")
    titles = [s.splitlines()[0] for s in sections[1:]]
    assert titles == ["What reproduces", "What differs, and why", "What goes beyond the paper", "What stays open"]
    same, differ, beyond, open_ = sections[1:]
    assert "one period" in same and "9.3e-13" in same and "slower" not in same
    assert "slower \\| cancel" in differ and "Difference: 10.4." in differ and "the paper shows a curve." in differ
    assert "median R" in beyond and "0.28" in beyond
    assert "worst R" in open_ and "0.641" in open_ and "sudden deep breaths." in open_
    assert "{doc}`01 <01_a>`" in md and "`09_b`" in md            # a link only to a page present
    assert "check 2 claims of the paper and set 2 goals" in md
    assert "1 of the 2 claims reproduced" in same and "1 claim reproduced only qualitatively" in differ
    assert "1 of the 2 goals" in beyond and "1 goal met only in part" in open_


def test_empty_sections_say_so():
    md = discussion_markdown([{"notebook": "01_a", "claims": []}])
    assert md.count("*") >= 8 and "No claim reproduced in this build." in md
