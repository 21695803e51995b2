#!/usr/bin/env python3
"""Check the built book in headless Chromium, page by page, as a reader sees it.

Every HTML page of the built book (``book/_build/html``) is served from 127.0.0.1 and loaded at
1280 x 800 px; once its scripts have run (MathJax typeset, images decoded), the DOM is checked:

* text: no Markdown left unrendered (a table's ``|---|`` rule in the text);
* maths: every ``span.math`` / ``div.math`` holds a rendered ``mjx-container``, no TeX error,
  and no raw TeX (``\\(``, ``\\)``, ``\\[``, ``\\]``, ``$$``, ``$\\cmd``, ``\\cmd``) is left in the
  visible text outside code;
* width: no element of the article (folded blocks opened) reaches past the content area, and
  the page does not scroll sideways;
* images: each is loaded with a non-zero natural size, and shown with a non-zero size;
* figures: every image of a notebook's output is in a figure with a caption, and every figure
  has a caption and a number (Sphinx's, or "Fig. N" / "Table N" in the caption); a PNG is at
  least ``SHARPNESS`` (1.4) times as wide in pixels as it is shown;
* a reader's page: no machine path (``/work/``, ``/home/``, ``/tmp/``, ``site-packages``) in
  the text, no stderr block of a notebook, a page title (``<title>``, the browser's tab) without
  raw TeX, no paragraph over ``MAX_WORDS`` (200) words, no table header that breaks inside a
  word, no reference to an API name that is not documented (a ``py`` cross-reference without
  its link);
* links: every internal link resolves, to an existing file and, for ``#anchor``, to an element
  with that id on the target page; nothing is loaded from outside the book (it works offline);
* console: no error in the JavaScript console (uncaught exceptions, failed loads), no request
  the server answered with an error;
* the landing page: its summary box is above the fold and its score is the report's.

A screenshot of each page is written to ``--screens`` (default ``book/_build/screens``):
``NAME.png`` (the first 800 px, what a reader sees on opening it) and ``NAME.full.png`` (the
whole page), and the results to ``report.json`` there.

Needs Chromium and its driver (Debian packages ``chromium`` and ``chromium-driver``) and the
Python package ``selenium``; it installs nothing.  Exit status: 0 every page passes, 1 some
page has problems, 2 the check cannot run (no browser, driver or built book; the reason is
printed).  The last line reads ``book-check: N passed, M failed``.

    python tools/book_check.py [book/_build/html] [--screens DIR] [--pages intro.html ...]
"""
from __future__ import annotations

import argparse
import base64
import functools
import html.parser
import json
import os
import re
import shutil
import sys
import tempfile
import threading
import time
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import unquote, urlsplit

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_HTML = ROOT / "book" / "_build" / "html"
WIDTH, HEIGHT = 1280, 800
#: Chromium flags: headless, and no background traffic to the (closed) network.
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--disable-dev-shm-usage", "--hide-scrollbars", "--force-device-scale-factor=1",
                  f"--window-size={WIDTH},{HEIGHT}")
#: Folders of the built book that hold assets, not pages.
ASSET_DIRS = {"_static", "_sources", "_images", "_downloads", "_sphinx_design_static"}
PAGE_TIMEOUT = 30.0
#: A redirect page (``<meta http-equiv="refresh" ...>``, the book's index.html).
REFRESH = re.compile(r"<meta[^>]+http-equiv=[\"']?refresh", re.I)
#: Tallest full-page screenshot (px); taller pages are cut there.
MAX_SHOT_HEIGHT = 30000
#: Longest paragraph a reader takes in one pass (words).
MAX_WORDS = 200
#: A PNG must be this many times wider (px) than it is shown, or its text blurs.
SHARPNESS = 1.4


class Unavailable(RuntimeError):
    """The check cannot run here (no browser, no driver package, no built book)."""


def find_browser() -> tuple[str, str]:
    """Paths of Chromium and chromedriver (``$CHROMIUM``, ``$CHROMEDRIVER``, else the PATH)."""
    browser = os.environ.get("CHROMIUM") or next(
        (p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)
    driver = os.environ.get("CHROMEDRIVER") or shutil.which("chromedriver")
    if not browser or not Path(browser).exists():
        raise Unavailable("no Chromium found (install the Debian package `chromium`, or set CHROMIUM)")
    if not driver or not Path(driver).exists():
        raise Unavailable("no chromedriver found (install the Debian package `chromium-driver`, or set CHROMEDRIVER)")
    return browser, driver


def pages_of(html_dir: Path) -> list[str]:
    """Every HTML page of the built book, relative to ``html_dir`` (assets excluded), sorted."""
    out = []
    for p in sorted(html_dir.rglob("*.html")):
        rel = p.relative_to(html_dir)
        if not (set(rel.parts[:-1]) & ASSET_DIRS):
            out.append(rel.as_posix())
    return out


def screenshot_name(page: str) -> str:
    return page.removesuffix(".html").replace("/", "_") or "index"


# --- the static server -------------------------------------------------------------------------

class _Server:
    """The built book on 127.0.0.1 (a random free port), recording requests answered with an error."""

    def __init__(self, root: Path):
        self.errors: list[tuple[int, str]] = []
        errors = self.errors

        class Handler(SimpleHTTPRequestHandler):
            def __init__(self, *args, **kwargs):
                super().__init__(*args, directory=str(root), **kwargs)

            def log_message(self, *args):      # quiet
                pass

            def log_request(self, code="-", size="-"):
                try:
                    status = int(getattr(code, "value", code))
                except (TypeError, ValueError):
                    return
                if status >= 400:
                    errors.append((status, self.path))

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.origin = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.httpd.shutdown()
        self.httpd.server_close()


# --- anchors of the built pages ------------------------------------------------------------------

class _Ids(html.parser.HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if k == "id" or (k == "name" and tag == "a"):
                self.ids.add(v or "")


@functools.lru_cache(maxsize=None)
def ids_of(path: Path) -> frozenset[str]:
    parser = _Ids()
    parser.feed(path.read_text(encoding="utf-8", errors="replace"))
    return frozenset(parser.ids)


def link_problem(href: str, origin: str, html_dir: Path, page_ids: set[str], page_url: str) -> str | None:
    """Why an internal link does not resolve (``None`` when it does, or when it is external)."""
    parts = urlsplit(href)
    if parts.scheme in ("mailto", "javascript", "data", "tel"):
        return None
    if f"{parts.scheme}://{parts.netloc}" != origin:
        return None                                     # external: not followed (offline)
    page = urlsplit(page_url)
    if parts.path == page.path:                         # same page: the live DOM's ids
        if parts.fragment and unquote(parts.fragment) not in page_ids:
            return f"#{parts.fragment}: no element with this id on the page"
        return None
    target = html_dir / unquote(parts.path).lstrip("/")
    if target.is_dir():
        target = target / "index.html"
    if not target.is_file():
        return f"{unquote(parts.path)}: no such file"
    if parts.fragment and target.suffix == ".html" and unquote(parts.fragment) not in ids_of(target):
        return f"{unquote(parts.path)}#{parts.fragment}: no element with this id there"
    return None


# --- what runs in the page -----------------------------------------------------------------------

WAIT_JS = r"""
const done = arguments[arguments.length - 1];
const t0 = performance.now();
const images = () => Promise.all([...document.images].map(img => {
  img.loading = 'eager';
  return img.complete ? null : new Promise(r => { img.addEventListener('load', r); img.addEventListener('error', r); });
}));
const mathjax = () => new Promise(resolve => {
  const hasMath = document.querySelector('span.math, div.math') !== null;
  (function poll() {
    if (window.MathJax && MathJax.startup && MathJax.startup.promise) {
      MathJax.startup.promise.then(() => resolve('typeset'), e => resolve('error: ' + e));
    } else if (performance.now() - t0 > 8000) {
      resolve(hasMath ? 'MathJax did not start' : 'absent');
    } else { setTimeout(poll, 50); }
  })();
});
Promise.all([mathjax(), images()]).then(([m]) => done(m));
"""

CHECK_JS = r"""
const MAX_WORDS = %(max_words)d, SHARPNESS = %(sharpness)s;
const FIG_NUMBER = /\b(Fig\.|Figure|Table)\s*[0-9A-Z]/;
const out = {problems: [], links: [], ids: [], score: null};
const say = (kind, msg) => out.problems.push([kind, msg]);
const describe = el => {
  let d = el.tagName.toLowerCase();
  if (el.id) d += '#' + el.id;
  if (el.classList.length) d += '.' + [...el.classList].slice(0, 3).join('.');
  const t = (el.innerText || el.getAttribute('alt') || '').trim().replace(/\s+/g, ' ');
  return t ? `${d} "${t.slice(0, 60)}"` : d;
};
const visible = el => el.checkVisibility({checkOpacity: true, checkVisibilityCSS: true});

// maths
const maths = [...document.querySelectorAll('span.math, div.math')];
const raw = maths.filter(m => !m.querySelector('mjx-container'));
if (raw.length) say('maths', `${raw.length} of ${maths.length} maths elements not rendered, e.g. ${describe(raw[0])}`);
for (const e of [...document.querySelectorAll('mjx-merror')].slice(0, 3)) say('maths', 'TeX error: ' + describe(e));
const TEX = /\\[()\[\]]|\$\$|\$\\[A-Za-z]|\\[A-Za-z]{2,}/;
const skip = 'pre, code, kbd, samp, script, style, textarea, mjx-container, .highlight, .MathJax, title';
const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
let rawText = 0;
for (let n = walker.nextNode(); n; n = walker.nextNode()) {
  const el = n.parentElement;
  if (!el || el.closest(skip) || !TEX.test(n.nodeValue) || !visible(el)) continue;
  if (rawText++ < 5) say('maths', `raw TeX in the text: ${describe(el)}: "${n.nodeValue.trim().slice(0, 80)}"`);
}
if (rawText > 5) say('maths', `... ${rawText - 5} more text nodes with raw TeX`);
// Markdown left as text (a table the renderer did not parse shows its |---| rule)
const MD = /\|\s*:?(?:-{3,}|[\u2013\u2014]+):?\s*\|/;   // |---| (or its dashes typeset as – —)
const walker2 = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
for (let n = walker2.nextNode(); n; n = walker2.nextNode()) {
  const el = n.parentElement;
  if (el && !el.closest(skip) && MD.test(n.nodeValue) && visible(el)) {
    say('markdown', `unrendered Markdown table: ${describe(el)}`);
    break;
  }
}

// images
for (const img of document.images) {
  if (!img.complete || img.naturalWidth === 0 || img.naturalHeight === 0)
    say('image', `not loaded: ${img.getAttribute('src')}`);
  else if (visible(img)) {
    const r = img.getBoundingClientRect();
    if (r.width === 0 || r.height === 0) say('image', `shown with zero size: ${img.getAttribute('src')}`);
  }
}
// every image a notebook outputs is a captioned figure
for (const img of document.querySelectorAll('div.cell_output img')) {
  const fig = img.closest('figure');
  const cap = fig && fig.querySelector('figcaption');
  if (!cap || !cap.innerText.trim()) say('figure', `figure without a caption: ${img.getAttribute('src')}`);
}

// a reader's page: no machine path, no stderr block, a plain-text title, paragraphs a reader
// takes in one pass, PNG figures sharp at their size, table headers whole, numbered figures,
// no reference to an API name that is not documented
const PATH = /(\/work\/|\/home\/|\/tmp\/|site-packages)\S*/;
const article0 = document.querySelector('article.bd-article') || document.querySelector('main') || document.body;
const walker3 = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
let paths = 0;
for (let n = walker3.nextNode(); n; n = walker3.nextNode()) {
  const el = n.parentElement;
  const m = PATH.exec(n.nodeValue);
  if (!el || !m || el.closest('script, style')) continue;
  if (paths++ < 3) say('path', `machine path in the page: ${describe(el)}: "${m[0].slice(0, 80)}"`);
}
if (paths > 3) say('path', `... ${paths - 3} more text nodes with a machine path`);
for (const el of [...document.querySelectorAll('div.stderr, div.output.stderr')].slice(0, 3))
  say('stderr', `a stderr block is shown: ${describe(el)}`);
if (TEX.test(document.title) || /\$|\\\(/.test(document.title))
  say('title', `raw TeX in the page title: "${document.title.slice(0, 100)}"`);
for (const el of article0.querySelectorAll('p')) {
  if (el.closest('pre, table, nav, .sig, dt, .cell_output')) continue;
  const words = (el.innerText || '').trim().split(/\s+/).filter(Boolean).length;
  if (words > MAX_WORDS) say('paragraph', `a paragraph of ${words} words (over ${MAX_WORDS}): ${describe(el)}`);
}
for (const img of article0.querySelectorAll('figure img, .cell_output img')) {   // figures, not the theme's icons
  const src = img.currentSrc || img.src || '';
  if (!/\.png($|\?)|^data:image\/png/i.test(src) || !img.complete || !visible(img)) continue;
  const shown = img.getBoundingClientRect().width;
  if (shown > 0 && img.naturalWidth < SHARPNESS * shown)
    say('sharpness', `PNG ${img.getAttribute('src')} is ${img.naturalWidth} px wide, shown at ` +
        `${Math.round(shown)} px (needs ${SHARPNESS} x)`);
}
const brokenTables = new Set();
for (const th of article0.querySelectorAll('th')) {
  const table = th.closest('table');
  if (!visible(th) || brokenTables.has(table)) continue;
  const walker4 = document.createTreeWalker(th, NodeFilter.SHOW_TEXT);
  let broken = null;
  for (let n = walker4.nextNode(); n && !broken; n = walker4.nextNode()) {
    for (const m of n.nodeValue.matchAll(/\S+/g)) {
      const range = document.createRange();
      range.setStart(n, m.index);
      range.setEnd(n, m.index + m[0].length);
      const lines = new Set([...range.getClientRects()].filter(r => r.width > 0).map(r => Math.round(r.top)));
      if (lines.size > 1) { broken = m[0]; break; }
    }
  }
  if (broken) {
    brokenTables.add(table);                  // one report per table
    say('table', `a table header breaks inside the word "${broken.slice(0, 40)}": ${describe(th)}`);
  }
}
for (const fig of article0.querySelectorAll('figure')) {
  const cap = fig.querySelector('figcaption');
  const text = cap ? cap.innerText.trim() : '';
  const src = (fig.querySelector('img') || {getAttribute: () => ''}).getAttribute('src');
  if (!text) say('figure', `figure without a caption: ${src || describe(fig)}`);
  else if (!fig.querySelector('.caption-number') && !FIG_NUMBER.test(text))
    say('figure', `figure without a number: ${src || describe(fig)} "${text.slice(0, 60)}"`);
}
for (const x of [...article0.querySelectorAll('.xref.py')].filter(x => !x.closest('a')).slice(0, 5))
  say('api', `a reference to an API name that is not documented: ${describe(x)}`);

// width: open every folded block, then measure against the article (the content area)
for (const d of document.querySelectorAll('details')) d.open = true;
const article = document.querySelector('article.bd-article') || document.querySelector('main') || document.body;
const box = article.getBoundingClientRect();
const wide = [];
for (const el of article.querySelectorAll('*')) {
  if (el.closest('mjx-assistive-mml')) continue;             // MathJax's off-screen copy for screen readers
  const r = el.getBoundingClientRect();
  if (r.width === 0 || r.height === 0) continue;
  if (r.right <= box.right + 1 && r.left >= box.left - 1) continue;
  if (!visible(el) || wide.some(w => w.contains(el))) continue;
  wide.push(el);
}
for (const el of wide.slice(0, 8))
  say('width', `${describe(el)} spans ${Math.round(el.getBoundingClientRect().left - box.left)}..` +
      `${Math.round(el.getBoundingClientRect().right - box.left)} px of a ${Math.round(box.width)} px content area`);
if (wide.length > 8) say('width', `... ${wide.length - 8} more elements wider than the content area`);
const sw = document.documentElement.scrollWidth;
if (sw > window.innerWidth + 1)
  say('width', `the page scrolls sideways: ${sw} px wide in a ${window.innerWidth} px window`);
for (const d of document.querySelectorAll('details')) d.open = false;

// links and anchors, resources from outside the book
out.links = [...new Set([...document.querySelectorAll('a[href]')].map(a => a.href))];
out.ids = [...document.querySelectorAll('[id], a[name]')].map(e => e.id || e.getAttribute('name'));
for (const e of performance.getEntriesByType('resource'))
  if (!e.name.startsWith(location.origin) && !e.name.startsWith('data:'))
    say('offline', `loaded from outside the book: ${e.name}`);

// the landing page's summary box and score
const glance = document.querySelector('div.repswitch-glance');
if (glance) {
  const r = glance.getBoundingClientRect();
  out.score = glance.innerText.match(
    /(\d+) claims?: (\d+) reproduced, (\d+) with a documented difference, (\d+) not reproduced/);
  if (r.bottom + window.scrollY > window.innerHeight)
    say('landing', `the summary box ends at ${Math.round(r.bottom)} px, below the fold (${window.innerHeight} px)`);
  if (!out.score) say('landing', 'the summary box has no reproduction score ("N claims: a reproduced, ...")');
}
const counts = document.body.innerText.match(/(\d+) claims: (\d+) ✓, (\d+) ≈, (\d+) ✗/);
if (counts) out.counts = counts.slice(1).map(Number);
if (out.score) out.score = out.score.slice(1).map(Number);
return out;
""" % {"max_words": MAX_WORDS, "sharpness": SHARPNESS}


# --- the check -------------------------------------------------------------------------------------

def _selenium():
    """The selenium modules used (``Unavailable`` when the package is missing)."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError as exc:
        raise Unavailable(f"the Python package selenium is not installed ({exc}); "
                          "pip install -c constraints.txt -r tools/browser-requirements.txt") from exc
    return webdriver, Service


def _driver(browser: str, chromedriver: str, profile: str):
    webdriver, Service = _selenium()
    options = webdriver.ChromeOptions()
    options.binary_location = browser
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={profile}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=options, service=Service(executable_path=chromedriver))
    driver.set_page_load_timeout(PAGE_TIMEOUT)
    driver.set_script_timeout(PAGE_TIMEOUT)
    _viewport(driver, HEIGHT)
    return driver


def _console_errors(driver) -> list[str]:
    return [f"{e.get('level')}: {e.get('message', '').strip()[:300]}" for e in driver.get_log("browser")
            if e.get("level") == "SEVERE"]


def _viewport(driver, height: int) -> None:
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                           {"width": WIDTH, "height": height, "deviceScaleFactor": 1, "mobile": False})


def _screenshots(driver, screens: Path, name: str) -> list[str]:
    """``NAME.png``: the first screen; ``NAME.full.png``: the whole page (a viewport as tall as the
    page, so that the layout is the one a reader scrolls through; then back to 1280 x 800)."""
    (screens / f"{name}.png").write_bytes(driver.get_screenshot_as_png())
    height = int(driver.execute_script("return Math.ceil(document.documentElement.scrollHeight)"))
    try:
        _viewport(driver, min(max(height, HEIGHT), MAX_SHOT_HEIGHT))
        shot = driver.execute_cdp_cmd("Page.captureScreenshot", {"format": "png"})
        (screens / f"{name}.full.png").write_bytes(base64.b64decode(shot["data"]))
    finally:
        _viewport(driver, HEIGHT)
        driver.execute_script("window.scrollTo(0, 0)")
    return [f"{name}.png", f"{name}.full.png"]


def check_page(driver, server, html_dir: Path, page: str, screens: Path | None) -> dict:
    """Load one page and check it; returns ``{"page", "problems": [[kind, message], ...], ...}``."""
    t0 = time.perf_counter()
    rec = {"page": page, "problems": [], "screenshots": []}
    url = f"{server.origin}/{page}"
    n_errors = len(server.errors)
    driver.get(url)
    final = driver.current_url
    if REFRESH.search((html_dir / page).read_text(encoding="utf-8", errors="replace")):
        deadline = time.monotonic() + 5.0             # a redirect page (index.html -> intro.html)
        while urlsplit(final).path == urlsplit(url).path and time.monotonic() < deadline:
            time.sleep(0.05)
            final = driver.current_url
        if urlsplit(final).path == urlsplit(url).path:
            rec["problems"].append(["link", "the redirect (meta refresh) did not happen within 5 s"])
    if urlsplit(final).path != urlsplit(url).path:
        problem = link_problem(final, server.origin, html_dir, set(), url)
        rec["redirect"] = urlsplit(final).path
        rec["problems"] += [["link", f"redirects to a missing page: {problem}"]] if problem else []
        rec["problems"] += [["console", m] for m in _console_errors(driver)]
        rec["seconds"] = round(time.perf_counter() - t0, 2)
        return rec
    rec["mathjax"] = driver.execute_async_script(WAIT_JS)
    if str(rec["mathjax"]).startswith(("error", "MathJax did not")):
        rec["problems"].append(["maths", f"MathJax: {rec['mathjax']}"])
    if screens is not None:
        rec["screenshots"] = _screenshots(driver, screens, screenshot_name(page))
    dom = driver.execute_script(CHECK_JS)
    rec["problems"] += dom["problems"]
    ids = set(dom["ids"])
    bad = [p for p in (link_problem(h, server.origin, html_dir, ids, url) for h in dom["links"]) if p]
    rec["problems"] += [["link", p] for p in sorted(set(bad))]
    rec["links"] = len(dom["links"])
    rec["problems"] += [["console", m] for m in _console_errors(driver)]
    rec["problems"] += [["server", f"HTTP {status} for {path}"] for status, path in server.errors[n_errors:]]
    for key in ("score", "counts"):
        if dom.get(key):
            rec[key] = dom[key]
    rec["seconds"] = round(time.perf_counter() - t0, 2)
    return rec


def check_book(html_dir: Path = DEFAULT_HTML, screens: Path | None = None, pages: list[str] | None = None,
               stream=sys.stdout) -> dict:
    """Check every page (or ``pages``) of the built book; returns the results (see ``report.json``)."""
    html_dir = Path(html_dir).resolve()
    if not (html_dir / "index.html").is_file():
        raise Unavailable(f"no built book in {html_dir} (run `make reproduce` or `make book-html`)")
    browser, chromedriver = find_browser()
    _selenium()                                             # before the old screenshots are removed
    pages = pages or pages_of(html_dir)
    if screens is not None:
        screens = Path(screens)
        if screens.exists():
            shutil.rmtree(screens)
        screens.mkdir(parents=True)
    t0 = time.perf_counter()
    profile = tempfile.mkdtemp(prefix="repswitch-chromium-")
    records = []
    try:
        with _Server(html_dir) as server:
            driver = _driver(browser, chromedriver, profile)
            try:
                _console_errors(driver)                     # drop the browser's start-up messages
                for page in pages:
                    rec = check_page(driver, server, html_dir, page, screens)
                    records.append(rec)
                    flag = "ok  " if not rec["problems"] else "FAIL"
                    print(f"{flag} {page:<40s} {rec['seconds']:5.2f} s", file=stream, flush=True)
                    for kind, msg in rec["problems"]:
                        print(f"       [{kind}] {msg}", file=stream, flush=True)
                version = driver.capabilities.get("browserVersion", "?")
            finally:
                driver.quit()
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    _cross_check(records)
    seconds = time.perf_counter() - t0
    result = {"html": str(html_dir), "browser": f"{Path(browser).name} {version}", "viewport": [WIDTH, HEIGHT],
              "seconds": round(seconds, 2), "pages": records,
              "passed": sum(not r["problems"] for r in records), "failed": sum(bool(r["problems"]) for r in records)}
    if screens is not None:
        (screens / "report.json").write_text(json.dumps(result, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    return result


def _cross_check(records: list[dict]) -> None:
    """The landing page's score must be the report's counts (both come from the claims table)."""
    score = next((r for r in records if r.get("score")), None)
    counts = next((r for r in records if r.get("counts")), None)
    if score and counts and score["score"] != counts["counts"]:
        score["problems"].append(["landing", f"score {score['score']} differs from the report's counts "
                                             f"{counts['counts']} ({counts['page']})"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("html", nargs="?", default=str(DEFAULT_HTML), help="the built book (default book/_build/html)")
    ap.add_argument("--screens", default=None, help="screenshot folder (default: screens/ beside the html folder)")
    ap.add_argument("--no-screens", action="store_true", help="take no screenshots")
    ap.add_argument("--pages", nargs="*", help="only these pages (paths relative to the html folder)")
    args = ap.parse_args(argv)
    html_dir = Path(args.html)
    screens = None if args.no_screens else Path(args.screens) if args.screens else html_dir.resolve().parent / "screens"
    try:
        result = check_book(html_dir, screens, args.pages)
    except Unavailable as exc:
        print(f"book-check: cannot run: {exc}")
        return 2
    print(f"book check of {len(result['pages'])} pages in {result['browser']} at {WIDTH} x {HEIGHT} px: "
          f"{result['seconds']:.1f} s" + (f"; screenshots in {screens}" if screens else ""))
    print(f"book-check: {result['passed']} passed, {result['failed']} failed")
    return 0 if result["failed"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
