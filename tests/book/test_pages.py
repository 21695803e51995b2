"""The book's generated pages (``repswitch.book.pages``) and the evidence behind each claim.

* the reproduction report: a compact claims table (status, claim, paper, ours, shown in) with
  the detail of each claim folded below it, linked to the figure or cell that shows it;
* the landing page's summary: the score computed from the claims, the goals beyond the paper;
* the notebooks' cell metadata (``repswitch:``): every figure captioned, every claim linked to
  exactly one place that shows it, labels unique in the book;
* the book's extension (``book/_ext/repswitch_book.py``): caption maths, metadata validation.

Fast: nothing is executed (notebooks are read with jupytext, the extension is imported).
"""
from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

from repswitch.book import runner as nbrun
from repswitch.book.pages import (build_book, evidence_anchors, report_markdown, score, score_sentence,
                                  summary_markdown, write_pages)
from repswitch.book.results import claim, extension, setting

ROOT = Path(__file__).resolve().parents[2]
PATHS = nbrun.notebook_paths(ROOT / "notebooks")


def _results():
    claims = [claim("a-one", "first quantity", "1", "1.0001", "1e-4", "✓", "01_alpha, Fig. 2", "note one"),
              claim("a-two", "second | piped", "x", "y", "—", "≈", "01_alpha", "note two"),
              claim("a-three", "third", "x", "z", "—", "✗", "somewhere else")]
    ext = [extension("e-one", "a goal", "≤ 1", "0.5", "✓", "02_beta", "beyond note"),
           extension("e-two", "another goal", "≤ 1", "1.2", "≈", "02_beta")]
    return [{"notebook": "01_alpha", "parameters": {"N": 125}, "claims": claims,
             "unspecified_settings": [setting("σ", 63.0, "not given")]},
            {"notebook": "02_beta", "parameters": {}, "claims": [], "extensions": ext, "unspecified_settings": []}]


ANCHORS = {"01_alpha": {"a-one": ("nb01-fig2", "01 · Fig. 2")}, "02_beta": {"e-one": ("nb02-push", "02 · push")}}


def _table(md: str, heading: str) -> list[list[str]]:
    """The rows (cells) of the first pipe table after ``heading``."""
    block = md.split(heading, 1)[1]
    rows = []
    for line in block.splitlines():
        if line.startswith("|"):
            rows.append([c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]])
        elif rows:
            break
    return rows


def test_the_claims_table_is_compact_and_links_each_claim_to_its_evidence():
    md = report_markdown(_results(), {"01_alpha", "02_beta"}, ANCHORS)
    rows = _table(md, "## Claims of the paper")
    assert rows[0] == ["", "claim", "paper", "ours", "shown in"]           # five columns, status first
    body = rows[2:]
    assert len(body) == 3 and all(len(r) == 5 for r in body)
    status, quantity, paper, ours, shown = body[0]
    assert status == "{ref}`✓ <claim-a-one>`"                              # the status opens the details
    assert (quantity, paper, ours) == ("first quantity", "1", "1.0001")
    assert shown == "{ref}`01 · Fig. 2 <nb01-fig2>`"                       # the figure, not just the page
    assert body[1][1] == "second \\| piped" and body[1][4] == "[01_alpha](01_alpha.ipynb)"   # no anchor: the page
    assert body[2][4] == "somewhere else"
    # difference and note are not in the table but in one folded block per claim, named for the link
    assert "1e-4" not in "".join(map(str, body)) and "note one" not in "".join(map(str, body))
    details = md.split("## The claims in detail", 1)[1]
    for cid in ("a-one", "a-two", "a-three"):
        assert f":name: claim-{cid}" in details
    block = details.split(":name: claim-a-one", 1)[1].split("::::", 1)[0]
    assert "**difference:** 1e-4" in block and "**note:** note one" in block
    assert "shown in {ref}`01 · Fig. 2 <nb01-fig2>`" in block
    assert md.count("::::{dropdown}") == 3 + 2 + 1                         # claims, extensions, settings of 01
    # out of a table a pipe stays a pipe: an escaped one would reach the maths as a double bar
    assert "::::{dropdown} ≈ `a-two` · second | piped" in details
    assert "**3 claims**: 1 ✓, 1 ≈, 1 ✗" in md
    assert md.startswith("---\nhtml_theme.sidebar_secondary.remove: true\n---\n")   # the table gets the width


def test_extensions_are_a_table_of_their_own_with_their_evidence():
    md = report_markdown(_results(), {"01_alpha", "02_beta"}, ANCHORS)
    rows = _table(md, "## Beyond the paper")
    assert rows[0] == ["", "quantity", "goal", "ours", "shown in"]
    assert rows[2] == ["{ref}`✓ <extension-e-one>`", "a goal", "≤ 1", "0.5", "{ref}`02 · push <nb02-push>`"]
    assert ":name: extension-e-two" in md
    claims_rows = _table(md, "## Claims of the paper")[2:]
    assert not any("a goal" in r[1] for r in claims_rows)                  # never counted as claims


def test_the_score_is_computed_from_the_claims():
    results = _results()
    n = score(results)
    assert (n["claims"], n["✓"], n["≈"], n["✗"], n["extensions"]) == (3, 1, 1, 1, 2)
    assert score_sentence(results) == "3 claims: 1 reproduced, 1 with a documented difference, 1 not reproduced"
    results[0]["claims"].append(claim("a-four", "q", 1, 1, 0, "✓", "01_alpha"))
    assert score_sentence(results).startswith("4 claims: 2 reproduced")


def test_the_landing_summary_has_the_score_then_the_goals_beyond_the_paper():
    md = summary_markdown(_results(), {"01_alpha", "02_beta"})
    score_part, beyond_part = md.split("% beyond")
    assert "**Reproduced: 3 claims: 1 reproduced, 1 with a documented difference, 1 not reproduced**" in score_part
    assert "{doc}`reproduction report </executed/report>`" in score_part
    assert "2 goals" in beyond_part and "**1 met, 1 nearly, 0 missed**" in beyond_part
    assert "{doc}`notebook 02 </executed/02_beta>`" in beyond_part and "<report-extensions>" in beyond_part
    without = summary_markdown(_results()[:1])
    assert "No notebook with results beyond the paper" in without.split("% beyond")[1]


def _ipynb(path: Path, cells: list[dict]) -> None:
    nb = {"cells": [{"cell_type": "code", "source": "", "metadata": m, "outputs": [], "execution_count": None}
                    for m in cells], "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    path.write_text(json.dumps(nb), encoding="utf-8")


def test_evidence_anchors_come_from_the_cell_metadata(tmp_path):
    _ipynb(tmp_path / "01_alpha.ipynb", [
        {"repswitch": {"figures": [{"label": "nb01-fig2", "short": "Fig. 2", "paper": "Fig. 2", "caption": "c",
                                    "claims": ["a-one", "a-two"]}]}},
        {"repswitch": {"label": "nb01-cell", "short": "the table", "claims": ["a-three"]}},
        {"repswitch": {"figures": [{"label": "nb01-map", "short": "pole map", "paper": None, "caption": "c",
                                    "claims": ["a-four"]}]}},
        {"repswitch": "not a mapping"}, {"tags": ["parameters"]}])
    (tmp_path / "02_beta.ipynb").write_text("{not json", encoding="utf-8")
    anchors = evidence_anchors(tmp_path)
    assert anchors["01_alpha"] == {"a-one": ("nb01-fig2", "Figure 1.1 (paper's Fig. 2)"),
                                   "a-two": ("nb01-fig2", "Figure 1.1 (paper's Fig. 2)"),
                                   "a-three": ("nb01-cell", "01 · the table"),
                                   "a-four": ("nb01-map", "Figure 1.2 · pole map")}
    assert "02_beta" not in anchors


def test_the_books_figure_numbers_are_per_chapter_and_never_read_like_the_papers():
    from repswitch.book.pages import figure_number
    assert figure_number("executed/02_prc_stability", 3) == "Figure 2.3"
    assert figure_number("10_extra", 1) == "Figure 10.1"
    assert figure_number("executed/report", 1) == ""


def test_write_pages_writes_the_report_and_the_landing_summary(tmp_path):
    notebooks, out = tmp_path / "notebooks", tmp_path / "executed"
    notebooks.mkdir()
    out.mkdir()
    (notebooks / "01_alpha.md").write_text("# x\n", encoding="utf-8")
    results = _results()[0]
    (out / "01_alpha.json").write_text(json.dumps(results, ensure_ascii=False), encoding="utf-8")
    _ipynb(out / "01_alpha.ipynb", [{"repswitch": {"label": "nb01-cell", "short": "cell", "claims": ["a-two"]}}])
    pages = write_pages(out, notebook_dir=notebooks)
    assert "01_alpha" in pages
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "{ref}`01 · cell <nb01-cell>`" in report
    summary = (out / "summary.md").read_text(encoding="utf-8")
    assert "3 claims: 1 reproduced, 1 with a documented difference, 1 not reproduced" in summary


# --------------------------------------------------------------- the notebooks' cell metadata
def _cells(md):
    return [c for c in nbrun.read_notebook(md).cells if c.cell_type == "code"]


def _claim_ids(md) -> list[str]:
    text = "\n".join(c.source for c in _cells(md))
    return re.findall(r"\b(?:claim|extension)\(\s*f?\"([^\"]+)\"", text)


def _entries(md):
    """(kind, entry) of every figure entry and cell anchor of a notebook."""
    for cell in _cells(md):
        meta = cell.metadata.get("repswitch")
        if meta is None:
            continue
        for fig in meta.get("figures", []):
            yield "figure", fig, cell
        if "label" in meta:
            yield "cell", meta, cell


@pytest.mark.parametrize("md", PATHS, ids=[p.stem for p in PATHS])
def test_every_figure_of_a_notebook_has_a_caption_naming_the_papers_figure(md):
    for cell in _cells(md):
        if "plt.show()" not in cell.source:
            continue
        figures = (cell.metadata.get("repswitch") or {}).get("figures", [])
        assert figures, f"{md.name}: a cell that draws a figure has no 'repswitch: figures:' caption"
        for fig in figures:
            assert {"label", "paper", "short", "caption"} <= set(fig), fig
            assert len(fig["caption"].split()) >= 12, f"{fig['label']}: the caption should say what the figure shows"
            assert fig["paper"] is None or re.match(r"Fig\. \d+", fig["paper"]), fig["paper"]


@pytest.mark.parametrize("md", PATHS, ids=[p.stem for p in PATHS])
def test_every_claim_of_a_notebook_links_to_exactly_one_place_that_shows_it(md):
    ids = _claim_ids(md)
    assert ids, f"{md.name} makes no claim"
    shown = [c for _, entry, _ in _entries(md) for c in entry.get("claims", [])]
    assert sorted(shown) == sorted(set(shown)), f"{md.name}: a claim is linked from two places"
    assert set(shown) == set(ids), (f"{md.name}: claims without evidence {sorted(set(ids) - set(shown))}, "
                                    f"evidence for unknown claims {sorted(set(shown) - set(ids))}")


def test_labels_are_unique_in_the_book_and_carry_the_notebook_number():
    labels = []
    for md in PATHS:
        for _, entry, _ in _entries(md):
            assert entry["label"].startswith(f"nb{md.stem[:2]}-"), entry["label"]
            labels.append(entry["label"])
    assert labels and len(labels) == len(set(labels))


def test_the_paper_figures_reproduced_are_captioned_as_such():
    papers = {fig["paper"] for md in PATHS for kind, fig, _ in _entries(md) if kind == "figure" and fig["paper"]}
    assert {"Fig. 2", "Fig. 5", "Fig. 8", "Fig. 11", "Fig. 12"} <= papers
    assert any(p.startswith("Fig. 13") for p in papers)


# --------------------------------------------------------------- the book's extension
def _extension():
    path = ROOT / "book" / "_ext" / "repswitch_book.py"
    spec = importlib.util.spec_from_file_location("repswitch_book", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_captions_render_inline_maths_and_plain_alt_text():
    ext = _extension()
    nodes = ext.caption_nodes(r"gain error $\delta$ of \$5 and $|\delta| < 1$.")
    kinds = [type(n).__name__ for n in nodes]
    assert kinds == ["Text", "math", "Text", "math", "Text"]
    assert nodes[1].astext() == r"\delta" and "$5" in nodes[2].astext()
    assert ext.plain(r"the ratio $|\delta|^{1/N}$") == "the ratio |delta|^1/N"
    assert ext.paper_phrase("Fig. 2") == "Reproduces the paper's Fig. 2." and "Not" in ext.paper_phrase(None)


def test_malformed_cell_metadata_is_reported():
    problems = _extension()._problems
    good = {"figures": [{"label": "nb01-x", "paper": None, "short": "x", "caption": "c", "claims": ["a"]}],
            "label": "nb01-y", "short": "y", "claims": ["b"]}
    assert problems(good) == []
    assert problems("text")
    assert any("unknown key" in p for p in problems({"figure": []}))
    assert any("'paper' is required" in p for p in problems({"figures": [{"label": "nb01-x", "short": "x",
                                                                             "caption": "c"}]}))
    assert any("lowercase" in p for p in problems({"label": "Bad Label", "short": "x", "claims": []}))
    assert any("'short'" in p for p in problems({"label": "nb01-z", "claims": []}))


def test_the_redirect_page_carries_the_books_icon(tmp_path):
    """index.html (root page intro): the redirect and the icon, so no browser asks for /favicon.ico."""
    from types import SimpleNamespace
    ext = _extension()
    app = SimpleNamespace(outdir=str(tmp_path), builder=SimpleNamespace(name="html"),
                          config=SimpleNamespace(root_doc="intro", html_favicon="_ext/favicon.svg",
                                                 html_title="A <b>book</b>", project="p"))
    (tmp_path / "index.html").write_text('<meta http-equiv="Refresh" content="0; url=intro.html" />\n')
    ext._redirect_page(app, None)
    page = (tmp_path / "index.html").read_text()
    assert '<link rel="icon" href="_static/favicon.svg">' in page
    assert '<meta http-equiv="Refresh" content="0; url=intro.html">' in page and "<b>" not in page
    app.config.root_doc = "index"                     # Sphinx's own index page: left alone
    (tmp_path / "index.html").write_text("sphinx")
    ext._redirect_page(app, None)
    assert (tmp_path / "index.html").read_text() == "sphinx"


def test_gap_status_is_met_nearly_met_or_missed():
    from repswitch.book.results import gap_status

    assert gap_status([0.0075, 0.009], 0.01) == "✓"
    assert gap_status([0.0075, 0.046], 0.01) == "≈"                  # one side met
    assert gap_status([0.02, 0.046], 0.01, near=0.05) == "≈"          # both near
    assert gap_status([0.1, 0.49], 0.05) == "✗"
    assert gap_status([None, 0.005], 0.01) == "≈"                     # an unknown gap is never met
    assert gap_status([None, None], 0.01) == "✗"


def test_build_book_refuses_a_folder_without_a_jupyter_book_before_writing(tmp_path):
    with pytest.raises(ValueError, match=r"--book: no Jupyter Book at .*nobook \(no _config.yml\)"):
        build_book(tmp_path / "nobook", tmp_path / "out", ROOT / "notebooks")
    assert not (tmp_path / "out").exists()


def test_pages_read_the_timings_the_runner_writes(tmp_path):
    (tmp_path / nbrun.TIMINGS).write_text(json.dumps({"notebooks": [], "total_seconds": 12.5, "mode": "fast"}))
    pages = write_pages(tmp_path, ROOT / "notebooks")
    assert [p.stem for p in PATHS] == [p for p in pages if not p.endswith("_pending")]
    assert "**12.5 s** wall-clock" in (tmp_path / "status.md").read_text(encoding="utf-8")


def test_a_gap_in_the_numbering_gets_no_page_and_the_chapters_keep_their_order(tmp_path):
    notebooks, out = tmp_path / "notebooks", tmp_path / "executed"
    notebooks.mkdir()
    out.mkdir()
    for name in ("09_iota", "11_kappa"):                    # no 10: a slot of no notebook
        (notebooks / f"{name}.md").write_text("# x\n", encoding="utf-8")
        _ipynb(out / f"{name}.ipynb", [])
    pages = write_pages(out, notebook_dir=notebooks)
    assert not any(p.startswith("10") for p in pages) and pages.index("09_iota") < pages.index("11_kappa")
    toc = [line.strip() for line in (out / "_toc.yml").read_text(encoding="utf-8").splitlines()]
    assert toc.index("- file: executed/09_iota") < toc.index("- file: executed/11_kappa")
    assert not list(out.glob("10_*"))


def test_computational_notes_get_a_page_under_their_chapter(tmp_path):
    from repswitch.book.results import note, write_results
    notebooks, out = tmp_path / "notebooks", tmp_path / "executed"
    notebooks.mkdir()
    out.mkdir()
    for name in ("01_alpha", "02_beta"):
        (notebooks / f"{name}.md").write_text("# x\n", encoding="utf-8")
        _ipynb(out / f"{name}.ipynb", [])
    write_results(out / "01_alpha.json", "01_alpha", {"N": 15}, {}, [], [],
                  notes=[note("Solver", "SCS reached a margin of 0.25 in 3 iterations.")])
    write_results(out / "02_beta.json", "02_beta", {}, {}, [], [])
    (out / "02_beta_notes.md").write_text("stale", encoding="utf-8")
    write_pages(out, notebook_dir=notebooks)
    page = (out / "01_alpha_notes.md").read_text(encoding="utf-8")
    assert "## Solver" in page and "margin of 0.25" in page and "`N = 15`" in page
    assert not (out / "02_beta_notes.md").exists()          # no notes, no page (stale one removed)
    toc = (out / "_toc.yml").read_text(encoding="utf-8")
    assert "executed/01_alpha\n        sections:\n          - file: executed/01_alpha_notes" in toc
    assert "02_beta_notes" not in toc
    with pytest.raises(ValueError, match="note title"):
        note("", "x")
    with pytest.raises(ValueError, match="notes: each entry"):
        write_results(out / "x.json", "x", {}, {}, [], [], notes=["plain text"])


def test_maths_in_a_claim_row_keeps_its_bars_in_the_table_and_in_the_details():
    row = claim("m", "radius $|\\delta|^{1/N}$", "$]-1, 1[$", "$|x| < 1$", "—", "✓", "01_alpha")
    md = report_markdown([{"notebook": "01_alpha", "parameters": {}, "claims": [row], "unspecified_settings": []}])
    assert "| radius $\\|\\delta\\|^{1/N}$ |" in md                     # the table parser unescapes it
    assert "- **ours:** $|x| < 1$" in md and "· radius $|\\delta|^{1/N}$" in md


def test_parameters_show_paths_from_the_repository_never_a_machine_path(tmp_path):
    from repswitch.book.pages import notes_markdown, parameters_text
    root = tmp_path / "repo"
    params = {"data_dir": str(root / "data"), "elsewhere": "/opt/site/recordings", "N": 125, "name": "unit"}
    text = parameters_text(params, root)
    assert text == '`data_dir = "data"`, `elsewhere = "recordings"`, `N = 125`, `name = "unit"`'
    results = [{"notebook": "07_gamma", "parameters": params, "claims": [], "unspecified_settings": []}]
    for page in (report_markdown(results, root=root), notes_markdown({**results[0], "notes": []}, root)):
        assert str(tmp_path) not in page and "/opt/site" not in page and '`data_dir = "data"`' in page
