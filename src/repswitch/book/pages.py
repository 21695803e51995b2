"""The book pages generated from the notebooks' results JSON (:mod:`repswitch.book.results`).

``repswitch book build`` (``make reproduce``) runs :func:`build_book`: :func:`write_pages`, which
collects every ``book/executed/*.json`` into

* ``report.md``: a compact table, one row per claim of the paper (status ✓/≈/✗, claim, paper,
  ours, a link to the figure or cell of the notebook that shows it), the detail of each claim
  (difference, note, where) folded below it, the same for the results beyond the paper, the
  settings the paper does not give (folded per notebook) and the parameters of each notebook;
* ``discussion.md``: the closing chapter (:func:`repswitch.book.discussion.discussion_markdown`);
* ``summary.md``: the reproduction score and the results beyond the paper, included by the
  book's landing page (``book/intro.md``);
* ``status.md``: package versions, per-notebook wall time, the performance goals;
* ``NN_..._notes.md``: the computational notes of each chapter whose results carry ``notes``
  (:func:`repswitch.book.results.note`), listed under the chapter in the table of contents;
* ``_toc.yml``: the table of contents of the notebooks present (slots of notebooks
  not written yet get a placeholder page, so the book builds whether they exist or not).

then ``jupyter-book build`` and the build time into the built status page
(:func:`fill_build_time`).

The links to the evidence come from the notebooks' cell metadata (``repswitch: figures:``
entries and cell labels, each listing the claim ids it shows; see ``book/_ext/repswitch_book.py``,
which turns the same metadata into the figures' captions and anchors).

Only the standard library is used here (no numpy needed to build the report).
"""
from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

from .discussion import discussion_markdown
from .results import STATUSES, load_results
from .runner import TIMINGS, notebook_paths

__all__ = ["report_markdown", "status_markdown", "notes_markdown", "parameters_text", "toc_yaml", "write_pages", "build_book", "fill_build_time",
           "build_sentence", "SLOTS", "figure_number",
           "evidence_anchors", "score", "score_sentence", "summary_markdown"]

#: The book's notebook slots: a missing notebook keeps its place with a placeholder page.
SLOTS = {
    "01": "PRC derivation", "02": "PRC stability", "03": "Feedforward decoupling",
    "04": "Feedback decoupling", "05": "Switching law", "06": "LMI robustness map",
    "07": "Emulated robot traces", "08": "The real design, N = 125",
    "09": "Real breathing (beyond the paper)", "11": "Your own plant",
}
BUILD = "build.json"
#: Performance goals (s) of ``make reproduce`` on a 2-core machine.
GOALS = {"full": 180.0, "fast": 60.0}
VERSIONS = ("numpy", "scipy", "control", "cvxpy", "clarabel", "scs", "matplotlib", "sympy", "jupytext",
            "papermill", "nbclient", "ipykernel", "jupyter-book", "sphinx", "myst-nb", "myst-parser",
            "sphinx-book-theme", "repswitch")


def _cell(text) -> str:
    """Text for a cell of a pipe table: one line, its pipes escaped (also inside maths: the table
    parser unescapes them before the maths is read)."""
    return _line(text).replace("|", "\\|")


def _line(text) -> str:
    """Text on one line outside a table (a title, a bullet): pipes kept as they are, since an
    escaped pipe would reach the maths as ``\\|``, a double bar."""
    return str(text).replace("\n", " ")


def _shown_path(value, root: Path | None):
    """An absolute path as the reader's checkout has it: relative to ``root`` (the repository) when
    inside it, else its last component; any other value unchanged."""
    if not (isinstance(value, str) and value and os.path.isabs(value)):
        return value
    path = Path(value)
    if root is not None:
        try:
            return path.resolve().relative_to(Path(root).resolve()).as_posix() or "."
        except ValueError:
            pass
    return path.name


def parameters_text(parameters: dict, root: Path | str | None = None) -> str:
    """A notebook's parameters as inline code, ``name = value`` (JSON), comma-separated; an
    absolute path is shown relative to the repository ``root`` (its last component when outside
    it): a machine's folders say nothing to a reader."""
    return ", ".join(f"`{k} = {json.dumps(_shown_path(v, root), ensure_ascii=False)}`"
                     for k, v in parameters.items())


def figure_number(page: str, k: int) -> str:
    """The book's number of the ``k``-th figure entry (from 1) of a chapter page: ``"Figure 2.3"``
    for ``executed/02_prc_stability``; ``""`` for a page that is not a numbered chapter.

    Counted over the ``repswitch: figures:`` entries of the page in order (drawn or not), so the
    caption (``book/_ext/repswitch_book.py``) and the report's links give the same number.
    """
    import re

    m = re.match(r"(\d\d)_", Path(str(page)).name)
    return f"Figure {int(m.group(1))}.{k}" if m else ""


def _where(where: str, pages: set) -> str:
    """A link to the notebook page when ``where`` starts with a notebook name present."""
    import re

    m = re.match(r"(\d\d_[A-Za-z0-9_]+)", str(where))
    if m and m.group(1) in pages:
        doc, rest = m.group(1), str(where)[m.end():]
        rest = re.sub(r"^#[\w-]*", "", rest)  # section anchors are not checked: link the page
        return f"[{_cell(doc)}]({doc}.ipynb)" + (f" {_cell(rest.strip())}" if rest.strip() else "")
    return _cell(where)


def _role_text(text) -> str:
    """Text safe inside a role's explicit title (``{ref}`text <label>```)."""
    return str(text).replace("`", "'").replace("<", "‹").replace(">", "›")


def evidence_anchors(directory) -> dict[str, dict[str, tuple[str, str]]]:
    """Where each claim is shown: ``{notebook: {claim id: (label, link text)}}``.

    Read from the ``repswitch`` metadata of the code cells of the executed notebooks in
    ``directory`` (``NN_name.ipynb``): every ``figures`` entry and the cell's own ``label`` list
    the claim ids they show; the link text of a figure is its number in the book
    (:func:`figure_number`) and the paper's figure it reproduces.  The book's extension (``book/_ext/repswitch_book.py``) makes each
    of those labels an anchor (the figure, or the cell when the figure was not drawn), so a link
    to it always resolves.  Malformed metadata is skipped here (the book build warns about it).
    """
    out: dict[str, dict[str, tuple[str, str]]] = {}
    for path in sorted(Path(directory).glob("[0-9][0-9]_*.ipynb")):
        try:
            cells = json.loads(path.read_text(encoding="utf-8")).get("cells", [])
        except (OSError, json.JSONDecodeError, AttributeError):
            continue
        found: dict[str, tuple[str, str]] = {}
        numbered = 0
        for cell in cells:
            meta = cell.get("metadata", {}).get("repswitch") if isinstance(cell, dict) else None
            if not isinstance(meta, dict):
                continue
            figures = meta.get("figures") if isinstance(meta.get("figures"), list) else []
            for entry in [f for f in figures if isinstance(f, dict)] + [meta]:
                if entry is not meta:
                    numbered += 1
                label, short, claims = entry.get("label"), entry.get("short"), entry.get("claims", [])
                if isinstance(label, str) and isinstance(short, str) and isinstance(claims, list):
                    if entry is meta:                            # the cell itself: its printed output
                        text = f"{path.stem[:2]} · {short}"
                    elif entry.get("paper"):                     # the book's number, then the paper's
                        text = f"{figure_number(path.stem, numbered)} (paper's {entry['paper']})"
                    else:
                        text = f"{figure_number(path.stem, numbered)} · {short}"
                    for c in claims:
                        found.setdefault(str(c), (label, text))
        out[path.stem] = found
    return out


def _shown_in(row: dict, notebook: str, pages: set, anchors: dict) -> str:
    """The link to the evidence of a row: its figure or cell when known, else its notebook page."""
    label = anchors.get(notebook, {}).get(str(row.get("id", "")))
    if label is not None and notebook in pages:
        return f"{{ref}}`{_role_text(label[1])} <{label[0]}>`"
    return _where(row.get("where", ""), pages)


def _status_link(row: dict, prefix: str) -> str:
    return f"{{ref}}`{row.get('status', '')} <{prefix}-{_slug(row.get('id', ''))}>`"


def _slug(text) -> str:
    import re

    return re.sub(r"[^a-z0-9]+", "-", str(text).lower()).strip("-") or "row"


def score(results: list[dict]) -> dict:
    """Counts of the paper's claims (``claims``) and of the goals beyond it (``extensions``) by status."""
    claims = [c for r in results for c in r.get("claims", [])]
    ext = [e for r in results for e in r.get("extensions", [])]
    return {"claims": len(claims), **{s: sum(c.get("status") == s for c in claims) for s in STATUSES},
            "extensions": len(ext),
            "extensions_by_status": {s: sum(e.get("status") == s for e in ext) for s in STATUSES}}


def score_sentence(results: list[dict]) -> str:
    """``"30 claims: 26 reproduced, 4 with a documented difference, 0 not reproduced"``."""
    n = score(results)
    return (f"{n['claims']} claim{'s' if n['claims'] != 1 else ''}: {n['✓']} reproduced, "
            f"{n['≈']} with a documented difference, {n['✗']} not reproduced")


def _rows(rows: list[tuple[dict, str]], prefix: str, reference: str, pages: set, anchors: dict) -> list[str]:
    """One line of a compact table per ``(row, notebook)``: status, quantity, ``reference`` (the
    paper's value of a claim, the goal of an extension), ours and where it is shown."""
    return ["| " + " | ".join([_status_link(r, prefix), _cell(r.get("quantity", "")), _cell(r.get(reference, "")),
                               _cell(r.get("ours", "")), _shown_in(r, nb, pages, anchors)]) + " |" for r, nb in rows]


def _details(rows: list[tuple[dict, str]], prefix: str, fields: list[tuple[str, str]], pages: set,
             anchors: dict) -> list[str]:
    """One folded block per row: its full record (the table above keeps only what is read at a glance)."""
    lines = []
    for row, notebook in rows:
        title = f"{row.get('status', '')} `{row.get('id', '')}` · {_line(row.get('quantity', ''))}"
        lines += [f"::::{{dropdown}} {title}", f":name: {prefix}-{_slug(row.get('id', ''))}",
                  ":class-container: repswitch-detail", ""]
        lines += [f"- **{name}:** {_line(row.get(key, '')) or '—'}" for key, name in fields]
        shown = anchors.get(notebook, {}).get(str(row.get("id", "")))
        where = _line(row.get("where", "")) or "—"
        if shown is not None and notebook in pages:
            where += f" — shown in {{ref}}`{_role_text(shown[1])} <{shown[0]}>`"
        lines += [f"- **where:** {where}", "::::", ""]
    return lines


def report_markdown(results: list[dict], pages: set | None = None, anchors: dict | None = None,
                    root: Path | str | None = None) -> str:
    """The reproduction report page (MyST Markdown) from the notebooks' results.

    ``anchors`` (:func:`evidence_anchors`) links each claim to the figure or cell that shows it;
    without it (or for a claim it does not list) the link goes to the notebook's page.  ``root``
    (the repository) is where the parameters' paths are shown from (:func:`parameters_text`).
    """
    pages = set(pages if pages is not None else (r["notebook"] for r in results))
    anchors = anchors or {}
    claims = [(c, r["notebook"]) for r in results for c in r.get("claims", [])]
    n = score(results)
    # no right-hand "Contents" column on this page: the claim tables get the full width
    # (book/_ext/static/repswitch.css); the sections are listed under the title instead
    lines = ["---", "html_theme.sidebar_secondary.remove: true", "---", "", "# Reproduction report", "",
             "One row per claim of the paper, each measured by the chapter it links to; the page is "
             "written from the chapters' results each time the book is built.", "",
             f"**{n['claims']} claims**: {n['✓']} ✓, {n['≈']} ≈, {n['✗']} ✗ "
             f"(from {len(results)} notebook(s)).", "",
             "Status: ✓ reproduced within the stated tolerance, ≈ reproduced qualitatively or with a "
             "documented difference, ✗ not reproduced. *Shown in* links to the figure or cell of the notebook "
             "that shows the number; a claim's status links to its details (difference, note, where it is "
             "measured) in {ref}`the claims in detail <report-claim-details>`.", "",
             "On this page: {ref}`claims of the paper <report-claims>`"
             + (" · {ref}`beyond the paper <report-extensions>`" if any(r.get("extensions") for r in results) else "")
             + " · {ref}`claims in detail <report-claim-details>` · {ref}`settings the paper does not give "
             "<report-settings>` · {ref}`parameters <report-parameters>`.", "",
             "(report-claims)=", "## Claims of the paper", "",
             ":::{container} repswitch-claims", "",
             "| | claim | paper | ours | shown in |", "|:-:|---|---|---|---|"]
    lines += _rows(claims, "claim", "paper", pages, anchors) + ["", ":::", ""]
    ext = [(e, r["notebook"]) for r in results for e in r.get("extensions", [])]
    if ext:
        lines += ["(report-extensions)=", "## Beyond the paper (extensions, not claims of the paper)", "",
                  "Results where the paper stops: bounds it does not state, the design at its real $N$, "
                  "real breathing, pushes that are released, the switching law's own signals. Each row has a "
                  "goal set here, not by the paper: ✓ met, ≈ nearly, ✗ missed. Not counted in the claims above.", "",
                  ":::{container} repswitch-claims", "",
                  "| | quantity | goal | ours | shown in |", "|:-:|---|---|---|---|"]
        lines += _rows(ext, "extension", "goal", pages, anchors) + ["", ":::", ""]
    lines += ["(report-claim-details)=", "## The claims in detail", "",
              "One folded block per claim, in the order of the table: everything its notebook recorded.", ""]
    lines += _details(claims, "claim", [("paper", "paper"), ("ours", "ours"), ("difference", "difference"),
                                        ("note", "note")], pages, anchors)
    if ext:
        lines += ["### Beyond the paper", ""]
        lines += _details(ext, "extension", [("goal", "goal"), ("ours", "ours"), ("note", "note")], pages, anchors)
    lines += ["(report-settings)=", "## Settings the paper does not give", "",
              "The values chosen where the paper is silent, and why; one folded block per notebook.", ""]
    for r in results:
        rows = r.get("unspecified_settings", [])
        if not rows:
            continue
        lines += [f"::::{{dropdown}} {_cell(r['notebook'])}: {len(rows)} setting{'s' if len(rows) != 1 else ''}",
                  ":class-container: repswitch-detail", "", f"Notebook: {_where(r['notebook'], pages)}", "",
                  "| setting | value chosen | why |", "|---|---|---|"]
        lines += ["| " + " | ".join([_cell(s.get("setting", "")), _cell(s.get("value", "")), _cell(s.get("why", ""))])
                  + " |" for s in rows]
        lines += ["", "::::", ""]
    lines += ["(report-parameters)=", "## Parameters of the executed notebooks", ""]
    for r in results:
        lines.append(f"- {_where(r['notebook'], pages)}: {parameters_text(r.get('parameters', {}), root)}")
    return "\n".join(lines) + "\n"


def summary_markdown(results: list[dict], pages: set | None = None) -> str:
    """The landing page's summary, included by ``book/intro.md``: the reproduction score, computed
    from the report's claims, then (after a ``% beyond`` line, where the page includes the rest)
    the goals beyond the paper, from its extensions."""
    pages = set(pages if pages is not None else (r["notebook"] for r in results))
    n = score(results)
    lines = [f"**Reproduced: {score_sentence(results)}**, each linked to the figure or cell that shows "
             "it in the {doc}`reproduction report </executed/report>`.", "", "% beyond", ""]
    beyond = sorted({r["notebook"] for r in results if r.get("extensions")})
    if n["extensions"]:
        by = n["extensions_by_status"]
        links = ", ".join(f"{{doc}}`notebook {nb[:2]} </executed/{nb}>`" for nb in beyond if nb in pages)
        lines += [f"{n['extensions']} goal{'s' if n['extensions'] != 1 else ''} this repository sets itself "
                  f"beyond the paper ({links}): **{by['✓']} met, {by['≈']} nearly, {by['✗']} missed** "
                  "({ref}`table <report-extensions>`).", ""]
    else:
        lines += ["No notebook with results beyond the paper was executed for this build.", ""]
    return "\n".join(lines)


def _versions() -> list[tuple[str, str]]:
    rows = [("python", platform.python_version())]
    for name in VERSIONS:
        try:
            rows.append((name, metadata.version(name)))
        except metadata.PackageNotFoundError:
            rows.append((name, "not installed"))
    return rows


def _git_commit(root: Path) -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, check=True).stdout.strip()
        return head + (" (with uncommitted changes)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def status_markdown(timings: dict, build: dict | None, mathjax: str, root: Path) -> str:
    """The environment/status page: versions, per-notebook wall time, performance goals
    (``root``: the repository, for its commit)."""
    lines = ["# Environment and status", "",
             f"Machine: {platform.system()} {platform.machine()}, {os.cpu_count()} CPU core(s); "
             f"repository commit `{_git_commit(root)}`; notebooks executed {timings.get('finished', '?')}.", "",
             "## Execution time", "",
             f"Mode of the last run: **{timings.get('mode', '?')}** parameters "
             "(`make reproduce` = paper settings, `make reproduce FAST=1` = each notebook's fast parameters).", "",
             "| notebook | mode | wall time (s) | status |", "|---|---|---|---|"]
    recs = timings.get("notebooks", [])
    for r in recs:
        lines.append(f"| {r['notebook']} | {r.get('mode', '')} | {r['seconds']:.1f} | "
                     f"{'ok' if r.get('ok') else _cell('FAILED: ' + str(r.get('error')))} |")
    nb_sum = sum(r["seconds"] for r in recs)
    jobs = timings.get("jobs", 1)
    wall = timings.get("total_seconds", nb_sum)
    lines.append(f"| **sum** | | **{nb_sum:.1f}** | |")
    lines += ["", f"Notebooks executed {jobs} at a time (one kernel each, BLAS threads "
                  f"{timings.get('blas_threads', {}).get('OPENBLAS_NUM_THREADS', '?')} per kernel): "
                  f"**{wall:.1f} s** wall-clock for all of them (each row is that notebook's own wall time, "
                  "kernel start included, measured while the other job ran)."]
    lines += ["", build_sentence(timings, build) if build else BUILD_MARKER]
    lines += ["", "## Package versions", "", "| package | version |", "|---|---|"]
    lines += [f"| {n} | {v} |" for n, v in _versions()]
    lines += ["", "## Maths rendering", "", mathjax, ""]
    return "\n".join(lines) + "\n"


#: Stands for the book build time in ``status.md``; replaced in the built HTML (no second build).
BUILD_MARKER = "BOOK-BUILD-TIME-PENDING"


def build_sentence(timings: dict, build: dict) -> str:
    """Book build time, total and verdict against the performance goal (Markdown)."""
    nb_wall = timings.get("total_seconds", sum(r["seconds"] for r in timings.get("notebooks", [])))
    seconds = build.get("seconds", float("nan"))
    text = f"Book build (`jupyter-book build book -W -n --keep-going`): {seconds:.1f} s."
    mode = timings.get("mode", "full")
    goal = GOALS.get(mode)
    if goal:
        total = nb_wall + seconds
        verdict = "met" if total < goal else "**not met**"
        text += (f" Notebooks + book: **{total:.1f} s** against the goal of {goal:.0f} s for the {mode} run "
                 f"on 2 cores: {verdict} (environment creation not counted).")
    return text


def fill_build_time(html_dir, out, seconds: float) -> bool:
    """Write ``build.json`` and put the build time into the built status page (HTML)."""
    import html as _html
    import re

    out = Path(out)
    (out / BUILD).write_text(json.dumps({"seconds": round(seconds, 2)}) + "\n")
    page = Path(html_dir) / "executed" / "status.html"
    if not page.exists():
        return False
    timings = json.loads((out / TIMINGS).read_text()) if (out / TIMINGS).exists() else {}
    md = build_sentence(timings, {"seconds": seconds})
    text = _html.escape(md)
    text = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", text)
    text = re.sub(r"`(.+?)`", r'<code class="docutils literal notranslate"><span class="pre">\1</span></code>', text)
    content = page.read_text(encoding="utf-8")
    if BUILD_MARKER not in content:
        return False
    page.write_text(content.replace(BUILD_MARKER, text), encoding="utf-8")
    return True


def _placeholder(num: str, title: str, reason: str) -> str:
    return (f"# {num} — {title}\n\n*{reason}*\n\nThis slot of the table of contents is kept so that the book's "
            "structure does not change when the notebook lands; its claims will appear in the "
            "{doc}`report` as soon as its results JSON exists.\n")


NOTES = "_notes"


def notes_markdown(result: dict, root: Path | str | None = None) -> str:
    """The computational-notes page of one chapter (MyST Markdown) from its results' ``notes``:
    what a maintainer needs (solver settings, timings, margins, what a re-run measured), kept out of
    the chapter's argument; then the chapter's parameters (paths shown from ``root``, see
    :func:`parameters_text`)."""
    name = result["notebook"]
    lines = [f"# Computational notes: {name[:2]}", "",
             f"Generated from the results of {{doc}}`{name}` (`{name}.json`); a re-run rewrites this page.", ""]
    for n in result.get("notes", []):
        lines += [f"## {n['title']}", "", n["text"], ""]
    params = parameters_text(result.get("parameters", {}), root)
    if params:
        lines += ["## Parameters of this run", "", params, ""]
    return "\n".join(lines)


def toc_yaml(pages: list[str], notes: set | frozenset = frozenset()) -> str:
    """The jupyter-book v1 table of contents (paths relative to ``book/``); a chapter in ``notes``
    gets its computational-notes page (:func:`notes_markdown`) as a section."""
    lines = ["# Generated by repswitch.book.pages.write_pages (make reproduce): do not edit.",
             "format: jb-book", "root: intro", "parts:", "  - caption: The paper", "    chapters:",
             "      - file: schemes", "  - caption: Notebooks", "    chapters:"]
    for p in pages:
        lines.append(f"      - file: executed/{p}")
        if p in notes:
            lines += ["        sections:", f"          - file: executed/{p}{NOTES}"]
    lines += ["  - caption: Results", "    chapters:", "      - file: executed/report",
              "      - file: executed/discussion", "      - file: executed/status",
              "  - caption: The package", "    chapters:", "      - file: using", "      - file: api",
              "        sections:", "          - glob: executed/api/*", "      - file: references"]
    return "\n".join(lines) + "\n"


def _mathjax_note(out: Path) -> str:
    src = out / "_static" / "mathjax" / "SOURCE"
    if src.exists():
        return src.read_text(encoding="utf-8").strip()
    return ("MathJax was not found in `book/executed/_static/mathjax/` (run `make mathjax`); "
            "equations are shown as TeX source.")


def write_pages(out: Path, notebook_dir: Path, build_seconds: float | None = None) -> list[str]:
    """Write ``report.md``, ``summary.md``, ``discussion.md``, ``status.md``, placeholders and ``_toc.yml`` into ``out``
    (the executed notebooks' folder) for the notebooks of ``notebook_dir``; return the pages."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    notebook_dir = Path(notebook_dir)
    if not notebook_dir.is_dir():
        raise ValueError(f"notebook folder not found: {notebook_dir}")
    root = notebook_dir.resolve().parent
    present = {p.stem: p for p in notebook_paths(notebook_dir)}
    slots = {name[:2]: name for name in present}
    pages = []
    for num in sorted(set(SLOTS) | set(slots)):
        if num in slots:
            name = slots[num]
            (out / f"{num}_pending.md").unlink(missing_ok=True)
            if (out / f"{name}.ipynb").exists():
                (out / f"{name}.md").unlink(missing_ok=True)  # stale placeholder: one source per page
                pages.append(name)
                continue
            page = f"{name}"
            text = _placeholder(num, SLOTS.get(num, name[3:].replace("_", " ")),
                                "Notebook present but not executed yet: run `make reproduce`.")
        else:
            page = f"{num}_pending"
            text = _placeholder(num, SLOTS[num], "Notebook not written yet.")
        (out / f"{page}.md").write_text(text, encoding="utf-8")
        pages.append(page)
    results = [r for r in load_results(out) if r["notebook"] in pages]  # no stale JSON of removed notebooks
    for stale in out.glob(f"*{NOTES}.md"):
        stale.unlink()
    noted = {r["notebook"] for r in results if r.get("notes")}
    for r in results:
        if r["notebook"] in noted:
            (out / f"{r['notebook']}{NOTES}.md").write_text(notes_markdown(r, root), encoding="utf-8")
    anchors = evidence_anchors(out)
    (out / "report.md").write_text(report_markdown(results, set(pages), anchors, root), encoding="utf-8")
    (out / "summary.md").write_text(summary_markdown(results, set(pages)), encoding="utf-8")
    (out / "discussion.md").write_text(discussion_markdown(results, set(pages)), encoding="utf-8")
    timings_path = out / TIMINGS
    timings = json.loads(timings_path.read_text()) if timings_path.exists() else {}
    build = None  # the build time of this build is filled into the HTML afterwards (fill_build_time)
    if build_seconds is not None:
        (out / BUILD).write_text(json.dumps({"seconds": round(build_seconds, 2)}) + "\n")
        build = {"seconds": build_seconds}
    (out / "status.md").write_text(status_markdown(timings, build, _mathjax_note(out), root), encoding="utf-8")
    (out / "_toc.yml").write_text(toc_yaml(pages, noted), encoding="utf-8")
    return pages


def build_book(book_dir: Path | str, out: Path | str, notebook_dir: Path | str, stream=sys.stdout) -> int:
    """Generate the pages into ``out`` (the executed notebooks' folder), run
    ``jupyter-book build book_dir -W -n --keep-going`` and time it.

    The build time is then written into the built status page (no second build).
    Returns the exit status of the build.
    """
    book_dir = Path(book_dir)
    if not (book_dir / "_config.yml").is_file():
        raise ValueError(f"--book: no Jupyter Book at {book_dir} (no _config.yml)")
    out = Path(out).resolve()
    jb = Path(sys.executable).with_name("jupyter-book")
    cmd = [str(jb) if jb.exists() else "jupyter-book", "build", str(book_dir), "-W", "-n", "--keep-going",
           "--toc", str(out / "_toc.yml")]
    write_pages(out, notebook_dir)
    t0 = time.perf_counter()
    rc = subprocess.run(cmd).returncode
    seconds = time.perf_counter() - t0
    print(f"{'book build':<32s} {seconds:7.2f} s  (exit {rc})", file=stream, flush=True)
    if rc == 0:
        fill_build_time(book_dir / "_build" / "html", out, seconds)
    return rc
