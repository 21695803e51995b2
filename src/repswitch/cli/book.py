"""``repswitch book run | pages | build``: execute the notebooks and build the Jupyter Book.

Folders default to the layout of the repository seen from the current directory
(``notebooks/``, ``book/``, ``book/executed/``); give them explicitly from anywhere else.
"""
from __future__ import annotations

import math
from pathlib import Path

from ..io.output import check_output_dir


def register(sub) -> None:
    p = sub.add_parser("book", help="execute the notebooks with papermill and build the book",
                       description="Execute the notebooks (jupytext .md -> .ipynb -> papermill) and build the "
                                   "Jupyter Book with -W -n --keep-going.")
    verbs = p.add_subparsers(dest="verb", required=True)
    r = verbs.add_parser("run", help="execute notebooks with papermill")
    r.add_argument("names", nargs="*", help="notebook names (default: every NN_*.md of --notebooks)")
    r.add_argument("--fast", action="store_true", help="use each notebook's fast parameters")
    r.add_argument("-p", "--parameter", action="append", metavar="KEY=VALUE",
                   help="override a parameter (value read as YAML), e.g. -p N=100 -p 'deltas=[0.2]'")
    r.add_argument("-j", "--jobs", type=int, default=1, help="notebooks executed at a time (default 1)")
    g = verbs.add_parser("pages", help="write the generated book pages and the table of contents")
    g.add_argument("--build-seconds", type=float, default=None, help="book build time to record")
    b = verbs.add_parser("build", help="pages, then jupyter-book build BOOK -W -n --keep-going (timed)")
    b.add_argument("--book", default="book", help="the Jupyter Book folder (default: book)")
    for q in (r, g, b):
        q.add_argument("--notebooks", default="notebooks", help="folder of the NN_name.md notebooks (default: notebooks)")
        q.add_argument("--out", default=None, help="executed notebooks and generated pages (default: book/executed)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..book.pages import build_book, write_pages
    from ..book.runner import parse_assignments, run_all

    out = Path(args.out) if args.out is not None else Path(getattr(args, "book", "book")) / "executed"
    if args.verb == "run":
        if args.jobs < 1:
            raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
        records = run_all(args.names, out, args.notebooks, fast=args.fast,
                          parameters=parse_assignments(args.parameter), jobs=args.jobs)
        return 0 if all(r["ok"] for r in records) else 1
    check_output_dir(out, "--out", forbidden=[args.notebooks])   # never data/ nor the notebooks' folder
    if args.verb == "build":
        return build_book(args.book, out, args.notebooks)
    if args.build_seconds is not None and not (math.isfinite(args.build_seconds) and args.build_seconds >= 0):
        raise ValueError(f"--build-seconds must be a finite number of seconds >= 0, got {args.build_seconds:g}")
    write_pages(out, args.notebooks, build_seconds=args.build_seconds)
    return 0
