"""The browser check of the built book (``tools/book_check.py``).

* Without a browser: the page list and the resolution of links and anchors.
* In headless Chromium (skipped, with the reason, when Chromium, chromedriver or the Python
  package selenium is missing; this test installs nothing, ``.ci/run`` does): the check on a
  small site made here, one page with every problem it must find and one clean page, so that a
  green book check means something.
* The built book itself: ``make book-check`` runs the tool on ``book/_build/html`` after
  ``make reproduce``; here it is run when ``REPSWITCH_BOOK_HTML`` names a built book
  (``REPSWITCH_BOOK_HTML=book/_build/html pytest tests/tools/test_book_check.py``).
"""
from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _tool():
    spec = importlib.util.spec_from_file_location("book_check", ROOT / "tools" / "book_check.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["book_check"] = mod
    spec.loader.exec_module(mod)
    return mod


bc = _tool()


def _browser_or_skip():
    try:
        bc.find_browser()
    except bc.Unavailable as exc:
        pytest.skip(f"no headless browser: {exc}")
    if importlib.util.find_spec("selenium") is None:
        pytest.skip("the Python package selenium is not installed (pip install -r tools/browser-requirements.txt)")


# ------------------------------------------------------------------------------ no browser
def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def test_pages_are_the_html_files_outside_the_asset_folders(tmp_path):
    for rel in ("index.html", "intro.html", "executed/report.html", "_static/x.html", "_sources/y.html",
                "_images/z.html", "_static/mathjax/a.html"):
        _write(tmp_path / rel, "<html></html>")
    assert bc.pages_of(tmp_path) == ["executed/report.html", "index.html", "intro.html"]
    assert bc.screenshot_name("executed/report.html") == "executed_report"


def test_links_resolve_to_files_and_to_anchors_of_the_target_page(tmp_path):
    _write(tmp_path / "a.html", '<html><body><h1 id="top">A</h1><a name="old"></a></body></html>')
    _write(tmp_path / "sub/index.html", "<html></html>")
    _write(tmp_path / "_sources/a.ipynb", "{}")
    origin = "http://127.0.0.1:8000"
    page = f"{origin}/b.html"
    ok = [f"{origin}/a.html", f"{origin}/a.html#top", f"{origin}/a.html#old", f"{origin}/sub/",
          f"{origin}/_sources/a.ipynb", f"{origin}/b.html#here", f"{origin}/b.html", "https://example.org/x",
          "mailto:a@b.c", "javascript:void(0)"]
    for href in ok:
        assert bc.link_problem(href, origin, tmp_path, {"here"}, page) is None, href
    assert "no such file" in bc.link_problem(f"{origin}/missing.html", origin, tmp_path, set(), page)
    assert "no element" in bc.link_problem(f"{origin}/a.html#nope", origin, tmp_path, set(), page)
    assert "no element" in bc.link_problem(f"{origin}/b.html#gone", origin, tmp_path, {"here"}, page)


def test_the_check_says_why_it_cannot_run(tmp_path, monkeypatch):
    with pytest.raises(bc.Unavailable, match="no built book"):
        bc.check_book(tmp_path)
    _write(tmp_path / "index.html", "<html></html>")
    monkeypatch.setenv("CHROMIUM", str(tmp_path / "no-such-browser"))
    with pytest.raises(bc.Unavailable, match="Chromium"):
        bc.check_book(tmp_path)
    assert bc.main([str(tmp_path), "--no-screens"]) == 2


# ------------------------------------------------------------------------------ in Chromium
HEAD = """<!DOCTYPE html><html><head><meta charset="utf-8"><title>t</title>
<link rel="icon" href="data:,">
<style>body{margin:0} article.bd-article{width:600px;margin-left:100px}</style>
<script>window.MathJax = {startup: {promise: Promise.resolve()}};</script>
</head><body><article class="bd-article">"""
TAIL = "</article></body></html>"
PNG = bytes.fromhex("89504e470d0a1a0a0000000d4948445200000001000000010806000000"
                    "1f15c4890000000d49444154789c6360f8cfc0f01f0005ff02ff9e1d3a4d0000000049454e44ae426082")

CLEAN = HEAD + """
<h1 id="top">Clean</h1>
<p>Rendered maths: <span class="math"><mjx-container>x</mjx-container></span>, code <code>\\(raw\\) $$ok$$</code>.</p>
<pre>| a | b |
|---|---|</pre>
<div class="cell_output"><figure><img src="sharp.png" width="20" height="20">
<figcaption>Fig. 1. A caption.</figcaption></figure></div>
<figure><img src="box.svg" width="200"><figcaption><span class="caption-number">Fig. 2 </span>A diagram.</figcaption></figure>
<table><tr><th>overshoot (px)</th><th>median R</th></tr><tr><td>121</td><td>0.28</td></tr></table>
<p>""" + " ".join(["word"] * 200) + """</p>
<p>A <a href="#top"><code class="xref py py-func">repswitch.design</code></a> link.</p>
<details><summary>more</summary><p>folded text</p></details>
<p><a href="#top">up</a> <a href="bad.html">the other page</a> <a href="https://example.org/">out</a></p>
""" + TAIL

BAD = HEAD + """
<h1 id="top">Bad</h1>
<p>Raw maths: <span class="math">\\(\\delta \\in (-1, 1)\\)</span> and a display $$x^2$$ left as text.</p>
<p>A link title with a TeX command: 02 — Stability for \\delta.</p>
<p>| col | col |
|---|---|</p>
<div style="width:900px">a box wider than the article</div>
<details><summary>folded</summary><div style="width:800px">wide inside a folded block</div></details>
<img src="missing.png">
<div class="cell_output"><img src="dot.png"></div>
<p><a href="nowhere.html">broken</a> <a href="clean.html#no-such-anchor">bad anchor</a> <a href="#gone">gone</a></p>
<div class="output stderr"><pre>/work/main/src/repswitch/robustness/lmi.py:88: UserWarning: inaccurate</pre></div>
<p>Installed in /home/user/.venv/lib/python3.11/site-packages/repswitch.</p>
<p>""" + " ".join(["word"] * 201) + """</p>
<figure><img src="wide.png" style="width:20px"><figcaption>Fig. 3. Blurred: 20 px shown, 20 px wide.</figcaption></figure>
<figure><img src="box.svg" width="100"><figcaption>A caption without a number.</figcaption></figure>
<figure><img src="box.svg" width="100"></figure>
<table><tr><th style="width:40px;word-break:break-all">overshoot_px</th></tr><tr><td>1</td></tr></table>
<p>Calls <code class="xref py py-func docutils literal">repswitch.nowhere()</code>.</p>
<p><img src="wide.png" style="width:20px" alt="an icon of the theme, not a figure"></p>
<script>console.error("an error in the console"); null.boom();</script>
""" + TAIL

TEX_TITLE = HEAD.replace("<title>t</title>", "<title>02 — Stability for \\(\\delta \\in (-1, 1)\\)</title>") + "<p>ok</p>" + TAIL

LANDING = HEAD + """
<div style="height:1200px">tall introduction</div>
<div class="repswitch-glance"><p>The paper claims things. <strong>Reproduced: 3 claims: 2 reproduced,
1 with a documented difference, 0 not reproduced</strong>.</p></div>
""" + TAIL

REPORT = HEAD + "<p><strong>4 claims</strong>: 3 ✓, 1 ≈, 0 ✗ (from 2 notebook(s)).</p>" + TAIL


def _png(width: int, height: int) -> bytes:
    """A grey PNG of ``width`` x ``height`` px."""
    import struct
    import zlib

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    rows = b"".join(b"\x00" + b"\x80" * width for _ in range(height))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


@pytest.fixture(scope="module")
def checked(tmp_path_factory):
    _browser_or_skip()
    site = tmp_path_factory.mktemp("site")
    # a redirect as the book writes it (book/_ext: with an icon, or the browser asks for /favicon.ico)
    _write(site / "index.html", '<html><head><link rel="icon" href="data:,">'
           '<meta http-equiv="refresh" content="0; url=clean.html"></head></html>')
    _write(site / "clean.html", CLEAN)
    _write(site / "bad.html", BAD)
    _write(site / "landing.html", LANDING)
    _write(site / "executed/report.html", REPORT)
    _write(site / "tex-title.html", TEX_TITLE)
    (site / "dot.png").write_bytes(PNG)
    (site / "wide.png").write_bytes(_png(20, 4))
    (site / "sharp.png").write_bytes(_png(30, 30))                      # 1.5 x its 20 px
    _write(site / "box.svg", '<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><rect width="10" height="10"/></svg>')
    screens = site.parent / f"{site.name}-screens"
    result = bc.check_book(site, screens, stream=open(os.devnull, "w"))
    return result, {r["page"]: r for r in result["pages"]}, screens


def _kinds(rec):
    return {kind for kind, _ in rec["problems"]}


@pytest.mark.slow
def test_a_clean_page_passes_and_is_screenshot(checked):
    result, pages, screens = checked
    assert pages["clean.html"]["problems"] == []
    assert pages["clean.html"]["mathjax"] == "typeset"
    assert (screens / "clean.png").stat().st_size > 0 and (screens / "clean.full.png").stat().st_size > 0
    assert (screens / "report.json").exists()
    assert pages["index.html"]["redirect"] == "/clean.html" and pages["index.html"]["problems"] == []
    assert (result["passed"], result["failed"]) == (3, 3)           # clean, index, report | bad, landing, tex-title


@pytest.mark.slow
def test_every_kind_of_problem_on_a_page_is_found(checked):
    _, pages, _ = checked
    bad = pages["bad.html"]
    messages = "\n".join(f"[{k}] {m}" for k, m in bad["problems"])
    assert {"maths", "markdown", "width", "image", "figure", "link", "console", "server"} <= _kinds(bad), messages
    assert "1 of 1 maths elements not rendered" in messages
    assert "$$x^2$$" in messages and "\\delta." in messages                 # raw TeX in the visible text
    assert "a box wider than the article" in messages
    assert "wide inside a folded block" in messages                          # folded blocks are opened
    assert "not loaded: missing.png" in messages
    assert "figure without a caption: dot.png" in messages
    assert "nowhere.html: no such file" in messages
    assert "clean.html#no-such-anchor" in messages and "#gone" in messages
    assert "an error in the console" in messages and "boom" in messages
    assert "HTTP 404 for /missing.png" in messages
    assert {"path", "stderr", "paragraph", "sharpness", "table", "api"} <= _kinds(bad), messages
    assert "/work/main/src/repswitch/robustness/lmi.py:88:" in messages and "/home/user/.venv" in messages
    assert "a stderr block is shown" in messages
    assert "a paragraph of 201 words (over 200)" in messages and "of 200 words" not in messages
    assert "PNG wide.png is 20 px wide, shown at 20 px (needs 1.4 x)" in messages
    assert messages.count("PNG wide.png") == 1                         # the icon outside a figure is not one
    assert "figure without a number: box.svg" in messages and "figure without a caption: box.svg" in messages
    assert 'breaks inside the word "overshoot_px"' in messages
    assert "not documented: code.xref" in messages and "repswitch.nowhere()" in messages


@pytest.mark.slow
def test_a_page_title_with_raw_tex_fails(checked):
    _, pages, _ = checked
    problems = pages["tex-title.html"]["problems"]
    assert [k for k, _ in problems] == ["title"], problems
    assert "\\delta" in problems[0][1]


@pytest.mark.slow
def test_the_landing_page_summary_must_be_above_the_fold_and_match_the_report(checked):
    _, pages, _ = checked
    landing = "\n".join(m for _, m in pages["landing.html"]["problems"])
    assert "below the fold" in landing
    assert "differs from the report's counts [4, 3, 1, 0]" in landing
    assert pages["landing.html"]["score"] == [3, 2, 1, 0]


# ------------------------------------------------------------------------------ the built book
def test_the_built_book_passes_the_browser_check():
    html = os.environ.get("REPSWITCH_BOOK_HTML")
    if not html:
        pytest.skip("set REPSWITCH_BOOK_HTML=book/_build/html to check the built book "
                    "(`make book-check` runs the tool)")
    _browser_or_skip()
    result = bc.check_book(Path(html), Path(html).resolve().parent / "screens")
    failed = {r["page"]: r["problems"] for r in result["pages"] if r["problems"]}
    assert not failed, failed
    assert len(result["pages"]) >= 12
