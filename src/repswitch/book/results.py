"""The results JSON each notebook writes in its last cell (see ``CONTRIBUTING.md``).

A notebook reports what it measured through :func:`write_results`: its parameters, its
results, one :func:`claim` row per claim of the paper it checks (the paper's value, ours, the
difference and a status ✓/≈/✗), :func:`extension` rows for results beyond the paper,
:func:`setting` rows for the settings the paper does not give and :func:`note` entries: the
chapter's *computational notes* (solver settings, timings, margins, what a maintainer needs), which
the book shows on a page of their own beside the chapter, never in its argument.  :mod:`repswitch.book.pages`
turns the files into the reproduction report.  Only the standard library is used.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from .._validate import check_choice

__all__ = ["STATUSES", "claim", "extension", "gap_status", "setting", "note", "write_results", "load_results"]

STATUSES = ("✓", "≈", "✗")


def _plain(x):
    """numpy scalars/arrays -> JSON-friendly Python values (non-finite floats -> strings)."""
    if hasattr(x, "tolist"):
        x = x.tolist()
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return x


def _fmt(x) -> str:
    """A value for a table cell: numbers to 4 significant digits, the rest as text."""
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, (int, float)) or hasattr(x, "dtype"):
        x = float(x)
        return f"{x:.4g}" if x != 0 else "0"
    return str(x)


def claim(id: str, quantity: str, paper, ours, difference, status: str, where: str, note: str = "") -> dict:
    """One row of the reproduction report (shape of CONTRIBUTING.md); values become text."""
    check_choice(status, "status", STATUSES)
    return {"id": id, "quantity": quantity, "paper": _fmt(paper), "ours": _fmt(ours),
            "difference": _fmt(difference), "status": status, "where": where, "note": note}


def extension(id: str, quantity: str, goal, ours, status: str, where: str, note: str = "") -> dict:
    """One row of the report's *beyond the paper* table: a goal of this repository, not a claim of
    the paper (✓ met, ≈ nearly or partly, ✗ missed); kept apart from the paper's claims."""
    check_choice(status, "status", STATUSES)
    return {"id": id, "quantity": quantity, "goal": _fmt(goal), "ours": _fmt(ours), "status": status,
            "where": where, "note": note}


def gap_status(gaps, goal: float, near: float | None = None) -> str:
    """Status of a goal on gaps between bounds (e.g. destabilising minus certified, per side).

    ✓ if every gap is known (not ``None``) and at most ``goal``; ≈ if at least one is at most
    ``near`` (default ``goal``); ✗ otherwise.
    """
    near = goal if near is None else near
    known = [g for g in gaps if g is not None]
    if known and len(known) == len(gaps) and max(known) <= goal:
        return "✓"
    return "≈" if any(g <= near for g in known) else "✗"


def setting(name: str, value, why: str) -> dict:
    """One row of the table of settings the paper does not give."""
    return {"setting": name, "value": _fmt(value) if not isinstance(value, (list, tuple)) else str(_plain(value)),
            "why": why}


def note(title: str, text: str) -> dict:
    """One computational note of a chapter: a titled block of MyST Markdown.

    ``text`` is built by the notebook from the numbers it computed (an f-string over its results),
    so a re-run changes it and nothing is typed by hand.
    """
    if not isinstance(title, str) or not title.strip():
        raise ValueError(f"note title must be a non-empty string, got {title!r}")
    if not isinstance(text, str):
        raise ValueError(f"note {title!r}: text must be a string, got {type(text).__name__}")
    return {"title": title.strip(), "text": text.strip()}


def write_results(path, notebook: str, parameters: dict, results: dict, claims: list, unspecified_settings: list,
                  extensions: list = (), notes: list = ()):
    """Write a notebook's results JSON (validated) and return the dict written.

    ``extensions`` (:func:`extension` rows) are results beyond the paper: they are reported in
    their own table and never counted as claims of the paper.  ``notes`` (:func:`note` entries)
    become the chapter's computational-notes page.
    """
    for c in list(claims) + list(extensions):
        check_choice(c.get("status"), f"claim {c.get('id')!r}: status", STATUSES)
    for n in notes:
        if not (isinstance(n, dict) and set(n) == {"title", "text"}):
            raise ValueError(f"notes: each entry must come from note(title, text), got {n!r}")
    data = {"notebook": notebook, "parameters": _plain(dict(parameters)), "results": _plain(dict(results)),
            "claims": list(claims), "unspecified_settings": list(unspecified_settings)}
    if extensions:
        data["extensions"] = list(extensions)
    if notes:
        data["notes"] = list(notes)
    Path(path).write_text(json.dumps(data, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    return data


def load_results(directory) -> list[dict]:
    """Every results JSON in ``directory`` (files with a ``notebook`` and ``claims`` key), in order."""
    out = []
    for p in sorted(Path(directory).glob("*.json")):
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            continue
        if isinstance(data, dict) and "notebook" in data and "claims" in data:
            out.append(data)
    return out
