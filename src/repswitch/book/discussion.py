"""The book's closing *Discussion* chapter, generated from the notebooks' results JSON.

:func:`discussion_markdown` sorts the rows every notebook records (:mod:`repswitch.book.results`)
into the four questions a reader of a reproduction asks:

* **what reproduces**: the paper's claims with status ✓;
* **what differs, and why**: its claims with status ≈ or ✗, each with the difference and the
  note its notebook recorded;
* **what goes beyond the paper**: the goals this repository sets itself that are met (✓);
* **what stays open**: those met only in part (≈) or missed (✗).

Every value shown is copied from the results, so a re-measurement changes the page with no
edit; the framing sentences are fixed.  :func:`repswitch.book.pages.write_pages` writes the page
as ``discussion.md`` beside the report.  Only the standard library is used.
"""
from __future__ import annotations

__all__ = ["discussion_markdown"]


def _text(value) -> str:
    """A value as one line of Markdown (no line breaks, no table pipes)."""
    return " ".join(str(value).split()).replace("|", "\\|")


def _page(notebook: str, pages: set) -> str:
    """A link to the notebook's chapter when it is in the book, else its name."""
    return f"{{doc}}`{notebook[:2]} <{notebook}>`" if notebook in pages else f"`{notebook}`"


def _item(row: dict, notebook: str, pages: set, reference: str, why: bool) -> str:
    """One bullet: the quantity, the reference value and ours; the difference and note when ``why``."""
    parts = [f"**{_text(row.get('quantity', ''))}** ({_page(notebook, pages)}): "
             f"{reference} {_text(row.get(reference, '—')) or '—'}; ours {_text(row.get('ours', '—')) or '—'}."]
    if why:
        diff = _text(row.get("difference", ""))
        if diff and diff not in ("—", "-"):
            parts.append(f"Difference: {diff}.")
        note = _text(row.get("note", ""))
        if note:
            parts.append(note if note.endswith(".") else note + ".")
    return "- " + " ".join(parts)


def _count(n: int, word: str) -> str:
    """``"1 claim"``, ``"3 claims"``."""
    return f"{n} {word}{'' if n == 1 else 's'}"


def _section(title: str, intro: str, items: list[str], empty: str) -> list[str]:
    return [f"## {title}", "", intro, "", *(items or [f"*{empty}*"]), ""]


def discussion_markdown(results: list[dict], pages: set | None = None) -> str:
    """The Discussion chapter (MyST Markdown) from the notebooks' results.

    Parameters
    ----------
    results : list of dict
        The notebooks' results (:func:`repswitch.book.results.load_results`): each with
        ``notebook``, ``claims`` and optionally ``extensions``.
    pages : set of str, optional
        The notebook pages present in the book (links go to them); default: every notebook of
        ``results``.

    Returns
    -------
    str
        The page, with a section per question (reproduced, different, beyond, open).
    """
    pages = set(pages if pages is not None else (r["notebook"] for r in results))
    claims = [(c, r["notebook"]) for r in results for c in r.get("claims", [])]
    ext = [(e, r["notebook"]) for r in results for e in r.get("extensions", [])]
    same = [_item(c, nb, pages, "paper", False) for c, nb in claims if c.get("status") == "✓"]
    differ = [_item(c, nb, pages, "paper", True) for c, nb in claims if c.get("status") in ("≈", "✗")]
    beyond = [_item(e, nb, pages, "goal", False) for e, nb in ext if e.get("status") == "✓"]
    open_ = [_item(e, nb, pages, "goal", True) for e, nb in ext if e.get("status") in ("≈", "✗")]
    lines = ["# Discussion", "",
             f"The chapters check {len(claims)} claims of the paper and set {len(ext)} goals of their own "
             "beyond it. This chapter gathers them by what a reader of a reproduction asks: what the "
             "paper's scheme does as it says, where our numbers differ from the paper's and why, what the "
             "package shows that the paper does not, and what is still open. Each item links to the "
             "chapter that computes it; the {doc}`reproduction report <report>` gives every row in "
             "full, with its tolerance and where it is measured.", ""]
    lines += _section("What reproduces",
                      f"{len(same)} of the {_count(len(claims), 'claim')} reproduced within their stated tolerance: "
                      "the paper's value, then ours.", same, "No claim reproduced in this build.")
    lines += _section("What differs, and why",
                      f"{_count(len(differ), 'claim')} reproduced only qualitatively, or not at all; each with the "
                      "difference and the reason its chapter gives. A difference often comes from what the "
                      "paper does not state: a setting it leaves open, a quantity it shows only as a curve, "
                      "or a test it did not run.", differ, "Every claim is reproduced within its tolerance.")
    lines += _section("What goes beyond the paper",
                      f"{len(beyond)} of the {_count(len(ext), 'goal')} the chapters set themselves beyond the "
                      "paper met: the goal, then what was reached.", beyond,
                      "No goal beyond the paper is met in this build.")
    lines += _section("What stays open",
                      f"{_count(len(open_), 'goal')} met only in part, or missed, and what limits them.", open_,
                      "Every goal beyond the paper is met.")
    return "\n".join(lines) + "\n"
