"""The book's frame in its extension (``book/_ext/repswitch_book.py``) and table of contents."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from repswitch.book.pages import toc_yaml

ROOT = Path(__file__).resolve().parents[2]


def _extension():
    path = ROOT / "book" / "_ext" / "repswitch_book.py"
    spec = importlib.util.spec_from_file_location("repswitch_book_frame", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_page_titles_are_plain_text():
    ext = _extension()
    assert ext.plain_title(r"02 — Stability of the PRC loop for $\delta \in (-1, 1)$") == \
        "02 — Stability of the PRC loop for δ ∈ (-1, 1)"
    assert ext.plain_title(r"06 — Robust stability, \(N = 15\), $\sigma_{n}$") == "06 — Robust stability, N = 15, σn"
    assert ext.plain_title("<span class='math'>$x^2$</span> and text") == "x2 and text"
    assert ext.plain_title("Reproduction report") == "Reproduction report"


def test_a_constants_prose_docstring_is_given_back_its_words():
    ext = _extension()
    lines = ["a missing notebook keeps its place with a placeholder page.", "", ":type: The book's notebook slots"]
    ext._prose_constant_docstring(None, "data", "SLOTS", None, {}, lines)
    assert lines == ["The book's notebook slots: a missing notebook keeps its place with a placeholder page.", ""]
    kept = ["Text.", "", ":type: int"]
    ext._prose_constant_docstring(None, "function", "f", None, {}, kept)
    assert kept == ["Text.", "", ":type: int"]                      # only constants, attributes, properties


def test_the_command_line_reference_lists_every_sub_command():
    md = _extension().cli_markdown()
    for name in ("book", "lmi-map", "certify", "simulate", "record-traces", "replay"):
        assert f"| `repswitch {name}` |" in md and f":::{{dropdown}} `repswitch {name} --help`" in md
    assert md.count("```text") == 6 and "usage: repswitch simulate" in md


def test_the_table_of_contents_has_the_frame_around_the_chapters():
    toc = toc_yaml(["01_a", "02_b"])
    order = [line.strip() for line in toc.splitlines() if "file:" in line or "caption:" in line or "glob:" in line]
    assert order == ["- caption: The paper", "- file: schemes", "- caption: Notebooks", "- file: executed/01_a",
                     "- file: executed/02_b", "- caption: Results", "- file: executed/report",
                     "- file: executed/discussion", "- file: executed/status", "- caption: The package",
                     "- file: using", "- file: api", "- glob: executed/api/*", "- file: references"]


def test_names_of_python_and_other_packages_are_not_the_apis():
    ext = _extension()
    for name in ("numpy.ndarray", "scipy.signal.lfilter", "control.interconnect", "ValueError", "object",
                 "ndarray", "Path", "shape", "k", "2"):
        assert ext._not_ours(name), name
    for name in ("repswitch.nowhere", "recheckk", "SwitchingLaw", "numpyish.x"):
        assert not ext._not_ours(name), name


def test_the_search_shows_plain_page_titles():
    ext = _extension()
    index = ('Search.setIndex({"docnames":["a","b"],"titles":["02 \\u2014 Stability for <span class=\\"math\\">'
             '\\\\(\\\\delta \\\\in (-1, 1)\\\\)</span>","Report"],"alltitles":{"02 \\u2014 Stability for '
             '\\\\delta \\\\in (-1, 1)":[[0,null]],"Report":[[1,null]]},"terms":{"x":[0]}})')
    out = ext.plain_search_index(index)
    assert '"titles":["02 — Stability for δ ∈ (-1, 1)","Report"]' in out
    assert '"alltitles":{"02 — Stability for δ ∈ (-1, 1)":[[0,null]],"Report":[[1,null]]}' in out
    assert '"terms":{"x":[0]}' in out and out.startswith("Search.setIndex(") and out.endswith(")")
    assert ext.plain_search_index("not an index") == "not an index"


def test_the_api_reference_has_a_page_per_module_or_subpackage_with_every_public_module():
    import pkgutil

    import repswitch

    pages = _extension().api_pages()
    top = sorted(f"repswitch.{m.name}" for m in pkgutil.iter_modules(repswitch.__path__) if not m.name.startswith("_"))
    assert sorted(pages) == top and "repswitch.switching" in pages
    every = [m.name for m in pkgutil.walk_packages(repswitch.__path__, prefix="repswitch.")
             if not any(p.startswith("_") for p in m.name.split("."))]
    documented = [line.split(":: ")[1] for text in pages.values() for line in text.splitlines()
                  if line.startswith(".. automodule:: ")]
    assert sorted(documented) == sorted(every)                      # each public module once
    assert ".. automodule:: repswitch.robustness.dwell.barrier\n   :members:" in pages["repswitch.robustness"]
    assert "repswitch.__main__" not in "".join(pages.values())
