"""Sphinx extension of the repswitch book (loaded by ``book/_config.yml``, ``sphinx: local_extensions``).

What it does to the book, and why:

* **MathJax on every page.** Sphinx loads MathJax only on pages that contain maths; the
  navigation (left sidebar, previous / next links) shows the notebooks' titles, some of which
  contain maths (``02 — Stability of the PRC loop for $\\delta \\in (-1, 1)$``), so pages
  without maths of their own (the report, the status page, the index) would show raw TeX
  there.  The HTML assets policy is set to ``"always"``.
* **Figure captions and anchors from the notebooks' cell metadata.**  A code cell may carry::

      ---
      repswitch:
        figures:                      # one entry per image the cell outputs, in order
        - label: nb01-fig2            # Sphinx label (unique in the book), the figure's anchor
          paper: Fig. 2               # the paper's figure it reproduces, or null (none)
          short: Fig. 2               # link text used by the reproduction report
          caption: What it shows ($\\delta$ maths allowed).
          claims: [fig2-one-period]   # report claims whose evidence is this figure
        label: nb01-law10             # (optional) anchor of the cell itself ...
        short: law (10) vs state space
        claims: [law10-vs-ss]         # ... for claims shown by its printed output
      ---

  Each image output is wrapped in a figure with that caption (starting with the paper's
  figure it reproduces), an ``alt`` text, and the label.  A label whose image is absent (fast
  parameters draw no figures) becomes an anchor at the cell, so that links to it still
  resolve.  An image output without a caption, and malformed metadata, are build warnings
  (the book is built with ``-W``), so every figure of the book has a caption.
  ``repswitch.book.pages`` reads the same metadata to link each claim to its evidence.
* **The book's own figure numbers, apart from the paper's.**  Each caption starts with the
  book's number, "Figure 2.3" for the third figure entry of chapter 02
  (:func:`repswitch.book.pages.figure_number`, which the report's links use too), then names the
  paper's figure it reproduces ("Reproduces the paper's Fig. 2."): the two numberings never read
  alike.  Sphinx's own numbering ("Fig. 1") is off: ``sphinx_jupyterbook_latex`` forces
  ``numfig = True`` when the configuration is read, so it is switched off again here, later.
* **Each script once.**  sphinx-thebe and sphinx-togglebutton add inline configuration scripts
  (no file) once the builder exists; Sphinx keeps each twice (as file ``None`` and as file
  ``""``, so its own de-duplication misses them), and the second ``const THEBE_JS_URL = ...`` is
  a JavaScript error on every page.  The page's script and stylesheet lists are de-duplicated.
* **The book's stylesheet and script** ``static/repswitch.css`` (long code lines wrap, compact
  report tables, captions, the landing page's summary box) and ``static/repswitch.js`` (a link
  to a folded block opens it).  They are not kept in ``book/_static``: once that folder exists,
  jupyter-book adds every ``.js`` file of the static paths as a script of every page, which
  would load each of MathJax's component files (served from ``executed/_static/mathjax``).
* **Generated pages of the book's frame.**  When the builder starts, the block diagrams of the
  paper's Figs. 1, 3, 4, 6 and 7 are drawn by ``repswitch.plotting.diagrams`` into
  ``executed/diagrams/*.svg`` (shown by ``schemes.md``), and the command-line reference,
  ``executed/cli.md`` (included by ``using.md``), is written from ``repswitch.cli.build_parser``:
  a table of the sub-commands and each one's ``--help``, folded.  The API reference's pages
  (``executed/api/``, one per module or subpackage, autodoc) are written too.  All are outputs of
  the code, so they cannot fall behind it.
* **Plain-text page titles.**  A page's ``<title>`` (browser tab) and its title in the search
  index (search results) are plain text:
  the TeX of a chapter's title is reduced to its symbols (``$\\delta \\in (-1, 1)$`` becomes
  ``δ ∈ (-1, 1)``), by the same rules for every page.
* **A redirect page with the book's icon.**  The book's root page is ``intro``, so
  ``sphinx-external-toc`` writes ``index.html`` as a bare ``<meta http-equiv="Refresh">`` line;
  a browser opening it asks for ``/favicon.ico``, which does not exist (a 404 in the console,
  logged or not depending on how fast the redirect happens).  The extension writes that page
  before it, as a small HTML document with the same redirect and the book's icon.
"""
from __future__ import annotations

import re
from pathlib import Path

from docutils import nodes
from sphinx.transforms import SphinxTransform
from sphinx.util import logging

from repswitch.book.pages import figure_number

logger = logging.getLogger(__name__)

STATIC = Path(__file__).resolve().parent / "static"
LABEL = re.compile(r"^[a-z0-9][a-z0-9-]*$")
FIGURE_KEYS = {"label", "paper", "short", "caption", "claims"}
CELL_KEYS = {"figures", "label", "short", "claims"}
_MATH = re.compile(r"(?<!\\)\$(.+?)(?<!\\)\$")


def caption_nodes(text: str) -> list[nodes.Node]:
    """Plain text with inline ``$...$`` maths -> docutils nodes (``\\$`` is a literal dollar)."""
    out, pos = [], 0
    for m in _MATH.finditer(text):
        if m.start() > pos:
            out.append(nodes.Text(text[pos:m.start()].replace("\\$", "$")))
        out.append(nodes.math(m.group(1), m.group(1)))
        pos = m.end()
    if pos < len(text):
        out.append(nodes.Text(text[pos:].replace("\\$", "$")))
    return out


def plain(text: str) -> str:
    """The caption as plain text (``alt`` of the image): maths delimiters and backslashes dropped."""
    text = _MATH.sub(lambda m: m.group(1), text)
    text = re.sub(r"\\([A-Za-z]+)", r"\1", text).replace("{", "").replace("}", "").replace("\\$", "$")
    return re.sub(r"\s+", " ", text).strip()


def paper_phrase(paper) -> str:
    return f"Reproduces the paper's {paper}." if paper else "Not a figure of the paper."


def _problems(meta) -> list[str]:
    """What is wrong with a cell's ``repswitch`` metadata (empty when it is well formed)."""
    if not isinstance(meta, dict):
        return ["metadata 'repswitch' must be a mapping"]
    bad = [f"unknown key {k!r} (allowed: {sorted(CELL_KEYS)})" for k in meta if k not in CELL_KEYS]
    entries = meta.get("figures", [])
    if not isinstance(entries, list):
        return bad + ["'figures' must be a list"]
    for i, fig in enumerate(entries):
        if not isinstance(fig, dict):
            bad.append(f"figures[{i}] must be a mapping")
            continue
        bad += [f"figures[{i}]: unknown key {k!r} (allowed: {sorted(FIGURE_KEYS)})"
                for k in fig if k not in FIGURE_KEYS]
        for key in ("label", "caption", "short"):
            if not isinstance(fig.get(key), str) or not fig.get(key).strip():
                bad.append(f"figures[{i}]: {key!r} is required (a non-empty string)")
        if "paper" not in fig:
            bad.append(f"figures[{i}]: 'paper' is required (the paper's figure it reproduces, or null)")
    labelled = [f for f in entries if isinstance(f, dict)] + ([meta] if "label" in meta or "claims" in meta else [])
    for entry in labelled:
        label = entry.get("label")
        if not isinstance(label, str) or not LABEL.match(label):
            bad.append(f"label {label!r} must be lowercase letters, digits and '-'")
        claims = entry.get("claims", [])
        if not isinstance(claims, list) or not all(isinstance(c, str) for c in claims):
            bad.append(f"{label}: 'claims' must be a list of claim ids")
    if ("label" in meta) != ("short" in meta):
        bad.append("a cell 'label' needs a 'short' link text, and the other way round")
    return bad


def _is_image_bundle(node) -> bool:
    return (isinstance(node, nodes.container) and node.get("nb_element") == "mime_bundle"
            and any(str(c.get("mime_type", "")).startswith("image/") for c in node.children))


class NotebookFigures(SphinxTransform):
    """Captions, labels and ``alt`` texts for the notebooks' figures (before the labels are collected)."""

    default_priority = 500          # after myst-nb built the cells, before ``doctree-read`` (880)

    def _target(self, label: str) -> nodes.target:
        target = nodes.target("", "", names=[label])
        self.document.note_explicit_target(target, target)
        return target

    def apply(self, **kwargs) -> None:
        numbered = 0                        # figure entries of the page so far (drawn or not)
        for cell in list(self.document.findall(nodes.container)):
            if cell.get("nb_element") != "cell_code":
                continue
            where = f"{self.env.docname}, cell {cell.get('cell_index')}"
            images = [b for b in cell.findall(nodes.container) if _is_image_bundle(b)]
            meta = (cell.get("cell_metadata") or {}).get("repswitch")
            if meta is None:
                if images:
                    logger.warning(f"{where}: {len(images)} figure(s) without a caption: add 'repswitch: figures:' "
                                   "to the cell's metadata (book/_ext/repswitch_book.py)", location=cell)
                continue
            problems = _problems(meta)
            if problems:
                for p in problems:
                    logger.warning(f"{where}: {p}", location=cell)
                continue
            entries = meta.get("figures", [])
            if len(images) > len(entries):
                logger.warning(f"{where}: {len(images)} figures but {len(entries)} caption(s) in 'repswitch: figures:'",
                               location=cell)
            anchors = [self._target(meta["label"])] if "label" in meta else []
            for k, entry in enumerate(entries):
                numbered += 1
                if k >= len(images):                 # not drawn (fast parameters): anchor the cell instead
                    anchors.append(self._target(entry["label"]))
                    continue
                bundle = images[k]
                figure = nodes.figure(classes=["repswitch-figure"])
                figure["names"].append(entry["label"])
                self.document.note_explicit_target(figure, figure)
                bundle.replace_self(figure)
                figure += bundle
                number = figure_number(self.env.docname, numbered)
                caption = nodes.caption("", "", nodes.strong("", f"{number}. " if number else ""),
                                        nodes.emphasis("", paper_phrase(entry.get("paper"))), nodes.Text(" "),
                                        *caption_nodes(entry["caption"].strip()))
                figure += caption
                alt = f"{number + '. ' if number else ''}{paper_phrase(entry.get('paper'))} {plain(entry['caption'])}"
                for image in bundle.findall(nodes.image):
                    image["alt"] = alt
            for target in reversed(anchors):
                cell.insert(0, target)


def _add_static_path(app) -> None:
    if str(STATIC) not in app.config.html_static_path:
        app.config.html_static_path.append(str(STATIC))


def _unique_assets(app, pagename, templatename, context, doctree) -> None:
    """Drop repeated scripts and stylesheets (same file or inline body, same attributes)."""
    for key in ("script_files", "css_files"):
        seen, unique = set(), []
        for asset in context.get(key) or []:
            ident = (str(getattr(asset, "filename", asset) or ""),
                     tuple(sorted((getattr(asset, "attributes", None) or {}).items())))
            if ident not in seen:
                seen.add(ident)
                unique.append(asset)
        if key in context:
            context[key] = unique


REDIRECT_PAGE = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{title}</title>
<link rel="icon" href="{icon}">
<meta http-equiv="Refresh" content="0; url={target}">
</head><body><p><a href="{target}">{title}</a></p></body></html>
"""


def _redirect_page(app, exception) -> None:
    """Write ``index.html``: a redirect to the root page, with the book's icon (also over an earlier
    build's bare redirect; when the root page is ``index`` Sphinx writes it and this does nothing)."""
    index = Path(app.outdir) / "index.html"
    root = app.config.root_doc
    if exception is not None or app.builder.name != "html" or root == "index":
        return
    icon = f"_static/{Path(app.config.html_favicon).name}" if app.config.html_favicon else "data:,"
    title = re.sub(r"[<>&\"]", "", str(app.config.html_title or app.config.project))
    index.write_text(REDIRECT_PAGE.format(title=title, icon=icon, target=f"{root}.html"), encoding="utf-8")


#: TeX commands of the chapters' titles and the text a browser's tab shows for them.
TEX_TEXT = {"delta": "δ", "in": "∈", "sigma": "σ", "infty": "∞", "le": "≤", "ge": "≥", "leq": "≤", "geq": "≥",
            "pm": "±", "approx": "≈", "times": "×", "cdot": "·", "to": "→", "alpha": "α", "beta": "β",
            "gamma": "γ", "omega": "ω", "tau": "τ", "lambda": "λ", "mu": "μ", "pi": "π", "hat": "", "mathrm": "",
            "text": "", "left": "", "right": "", ",": " ", ";": " ", "!": "", "quad": " "}


def plain_title(title: str) -> str:
    """A page title as plain text: maths (``$...$``, ``\\(...\\)``) reduced to symbols.

    ``TEX_TEXT`` maps the commands; any other command loses its backslash, braces and the
    maths delimiters are dropped, and HTML tags (MathJax's spans) are removed.
    """
    text = re.sub(r"<[^>]+>", "", str(title))
    text = text.replace("\\(", "").replace("\\)", "").replace("$", "")
    text = re.sub(r"\\([A-Za-z]+|[,;!])", lambda m: TEX_TEXT.get(m.group(1), m.group(1)), text)
    text = text.replace("{", "").replace("}", "").replace("^", "").replace("_", "")
    return re.sub(r"\s+", " ", text).strip()


def _plain_titles(app, pagename, templatename, context, doctree) -> None:
    """The ``<title>`` of every page (and the page's own title in the navigation data) as plain text."""
    if context.get("title"):
        context["title"] = plain_title(context["title"])


def plain_search_index(text: str) -> str:
    """``searchindex.js`` with the page titles the search shows (``titles``, ``alltitles``) as
    plain text (:func:`plain_title`); the rest unchanged."""
    import json

    prefix, suffix = "Search.setIndex(", ")"
    body = text.strip()
    if not (body.startswith(prefix) and body.endswith(suffix)):
        return text
    data = json.loads(body[len(prefix):-len(suffix)])
    data["titles"] = [plain_title(t) for t in data.get("titles", [])]
    alltitles: dict = {}
    for title, where in data.get("alltitles", {}).items():
        alltitles.setdefault(plain_title(title), []).extend(where)
    data["alltitles"] = alltitles
    return prefix + json.dumps(data, ensure_ascii=False, separators=(",", ":")) + suffix


def _plain_search_titles(app, exception) -> None:
    """The search's page titles as plain text (the tab's title is done by :func:`_plain_titles`)."""
    path = Path(app.outdir) / "searchindex.js"
    if exception is None and app.builder.name == "html" and path.is_file():
        path.write_text(plain_search_index(path.read_text(encoding="utf-8")), encoding="utf-8")


def api_pages(package: str = "repswitch") -> dict[str, str]:
    """The API reference's pages (reStructuredText), one per module or subpackage of ``package``:
    ``{page name: text}``.  A subpackage's page documents the subpackage, then each of its modules
    (at any depth, in the order of the package's files) in a section of its own, with autodoc;
    private modules (``_validate``, ``__main__``) are left out.  Fewer pages than one per module
    keep the build fast: every page renders the whole navigation."""
    import importlib
    import pkgutil

    root = importlib.import_module(package)
    pages = {}
    for info in sorted(pkgutil.iter_modules(root.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        name = f"{package}.{info.name}"
        lines = [name, "=" * len(name), "", f".. automodule:: {name}"]
        if not info.ispkg:
            lines += ["   :members:", "   :show-inheritance:", ""]
        else:
            lines += ["   :no-members:", ""]
            module = importlib.import_module(name)
            subs = [m.name for m in pkgutil.walk_packages(module.__path__, prefix=f"{name}.")
                    if not any(part.startswith("_") for part in m.name.split("."))]
            for sub in sorted(subs):
                lines += [sub, "-" * len(sub), "", f".. automodule:: {sub}", "   :members:",
                          "   :show-inheritance:", ""]
        pages[name] = "\n".join(lines)
    return pages


def _write_api(app) -> None:
    """The API reference's pages into ``executed/api/`` (the table of contents takes them by a
    glob) and their autosummary table into ``executed/api_table.md`` (included by ``api.md``);
    a file is rewritten only when its text changed."""
    folder = Path(app.srcdir) / "executed" / "api"
    folder.mkdir(parents=True, exist_ok=True)
    pages = api_pages()
    for stale in folder.glob("*.rst"):
        if stale.stem not in pages:
            stale.unlink()
    table = "\n".join(["```{eval-rst}", ".. autosummary::", ""] + [f"   {name}" for name in pages] + ["```", ""])
    for path, text in [(folder / f"{name}.rst", text) for name, text in pages.items()] \
            + [(folder.parent / "api_table.md", table)]:
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")


def _write_diagrams(app) -> None:
    """The block diagrams of the paper's schemes, drawn by the package, as SVG (``schemes.md``)."""
    import matplotlib

    matplotlib.use("Agg")
    from repswitch.plotting.diagrams import write_svgs

    write_svgs(Path(app.srcdir) / "executed" / "diagrams")


def cli_markdown() -> str:
    """The command-line reference (MyST): a table of the sub-commands, then each one's ``--help``
    in a folded block, from the parser itself (``repswitch.cli.build_parser``)."""
    import argparse
    import os

    from repswitch.cli import build_parser

    os.environ.setdefault("COLUMNS", "88")        # argparse wraps --help at the terminal's width
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {a.dest: a.help for a in sub._choices_actions}
    lines = ["| command | what it does |", "|---|---|"]
    lines += [f"| `repswitch {name}` | {str(helps.get(name, '')).replace('|', '/')} |" for name in sub.choices]
    lines.append("")
    for name, command in sub.choices.items():
        lines += [f":::{{dropdown}} `repswitch {name} --help`", "", "```text", command.format_help().rstrip(), "```",
                  "", ":::", ""]
    return "\n".join(lines)


def _write_cli(app) -> None:
    path = Path(app.srcdir) / "executed" / "cli.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    text = cli_markdown()
    if not path.exists() or path.read_text(encoding="utf-8") != text:   # unchanged: no rebuild of using.md
        path.write_text(text, encoding="utf-8")


def _prose_constant_docstring(app, what, name, obj, options, lines) -> None:
    """A constant's, attribute's or property's docstring (``#: text``) is prose.  napoleon reads a
    first line ``"Half-length: ..."`` as ``type: description`` and moves the words before the
    colon into a ``:type:`` field; this runs after it and puts them back."""
    if what not in ("data", "attribute", "property"):
        return
    types = [i for i, line in enumerate(lines) if line.startswith(":type: ")]
    if not types:
        return
    head = lines[types[0]][len(":type: "):]
    del lines[types[0]]
    first = next((i for i, line in enumerate(lines) if line.strip()), None)
    if first is None:
        lines.insert(0, head)
    else:
        lines[first] = f"{head}: {lines[first].lstrip()}"


def _public_bases(app, name, obj, options, bases) -> None:
    """Private base classes (``_PredictiveSteps``) are not part of the API, and every class
    derives from ``object``: neither is listed."""
    bases[:] = [b for b in bases if b is not object and not getattr(b, "__name__", "").startswith("_")]


def _import(dotted: str):
    """The object named ``dotted`` (a module, then attributes), or ``None``."""
    import importlib

    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        try:
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


#: Packages whose names the docstrings use (``numpy.ndarray``, ``scipy.signal.lfilter``): the book is
#: built offline, without their inventories, so their names are shown as code, not links.
OTHER_PACKAGES = {"numpy", "np", "scipy", "control", "cvxpy", "matplotlib", "pathlib", "json", "os", "argparse",
                  "dask", "distributed", "concurrent", "typing", "collections", "dataclasses", "hashlib",
                  "subprocess", "io", "sympy", "papermill", "nbformat"}
#: Their short names, as the docstrings' types write them.
OTHER_NAMES = {"ndarray", "Path", "Axes", "Figure", "StateSpace", "TransferFunction", "Generator"}
#: The words of a numpy docstring's type that are prose, not names (``ndarray, shape (k, 2)``).
TYPE_WORDS = re.compile(r"^(shape|[a-z]|[0-9]+|mode|length|complex|px)$")


def _not_ours(target: str) -> bool:
    """A name of Python, of another package, or a word of a type's prose (not this package's API)."""
    import builtins

    root = target.split(".")[0]
    return (root in OTHER_PACKAGES or target in OTHER_NAMES or bool(TYPE_WORDS.match(target))
            or (root == target and hasattr(builtins, target)))


def _as_code(contnode):
    """``contnode`` without the ``xref`` class: code, not a (missing) link."""
    if isinstance(contnode, nodes.Element):
        contnode["classes"] = [c for c in contnode["classes"] if c != "xref"]
    return contnode


def _resolve_python(app, env, node, contnode):
    """Python references a docstring writes without the documented object's full name.

    * A name re-exported by a package (``repswitch.predictive.predictors.Predictor``) or written
      relative to the current module or class resolves to where the object is documented (its
      ``__module__`` and ``__qualname__``);
    * a name written without its module (``:func:`recheck``` in another module) resolves to the
      one documented object whose full name ends with it;
    * a name that exists but is not part of the API (private, or not in the module's
      ``__all__``: ``MIN_SAMPLES``), a name of Python or of another package (``ValueError``,
      ``numpy.ndarray``: the build is offline, without their inventories) and a word of a
      type's prose are shown as code, without a link.

    Anything else stays unresolved, a warning under ``-n``.
    """
    if node.get("refdomain") != "py":
        return None
    from sphinx.util.nodes import make_refnode

    domain = env.get_domain("py")
    target = node.get("reftarget", "").lstrip(".~")
    if not target:
        return None
    module, cls = node.get("py:module"), node.get("py:class")
    candidates = [target] + ([f"{module}.{cls}.{target}"] if module and cls else []) \
        + ([f"{module}.{target}"] if module else [])
    for name in candidates:
        obj = _import(name) if name.startswith("repswitch") else None
        if obj is None:
            continue
        canonical = name
        if getattr(obj, "__module__", None) and getattr(obj, "__qualname__", None):
            canonical = f"{obj.__module__}.{obj.__qualname__}"
        for full in (canonical, name):
            if full in domain.objects:
                entry = domain.objects[full]
                return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, full)
        return _as_code(contnode)             # exists, not documented: code, no link
    if _not_ours(target):
        return _as_code(contnode)
    if target.startswith("_") or "._" in target:
        return None
    matches = [n for n in domain.objects if n.endswith("." + target)]
    if len(matches) == 1:
        entry = domain.objects[matches[0]]
        return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, matches[0])
    return None


def _no_figure_numbers(app, config) -> None:
    config.numfig = False


def setup(app):
    app.set_html_assets_policy("always")
    app.connect("config-inited", _no_figure_numbers, priority=900)   # after sphinx_jupyterbook_latex (500)
    app.connect("builder-inited", _add_static_path)
    app.add_css_file("repswitch.css")
    app.add_js_file("repswitch.js")
    app.connect("html-page-context", _unique_assets, priority=900)   # after every extension added its own
    app.connect("html-page-context", _plain_titles, priority=901)
    app.connect("builder-inited", _write_diagrams)
    app.connect("builder-inited", _write_cli)
    app.connect("builder-inited", _write_api)
    app.connect("autodoc-process-docstring", _prose_constant_docstring, priority=600)  # after napoleon (500)
    app.connect("autodoc-process-bases", _public_bases)
    app.connect("missing-reference", _resolve_python)
    app.add_transform(NotebookFigures)
    app.connect("build-finished", _redirect_page, priority=400)     # before sphinx-external-toc's (500)
    app.connect("build-finished", _plain_search_titles)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
