"""Safe output files: checked before a run, written atomically, never over an input.

* :func:`check_output_path` is called by every command that writes a file, *before* it
  computes anything: it refuses a path that is a directory, whose folder is missing or
  not writable, that resolves to one of the run's inputs (or an input's ``.json``
  sidecar), or that lies in a protected data folder (:func:`~repswitch.io.paths.protected_data_dirs`:
  the checkout's ``data/`` whatever ``REPSWITCH_DATA`` says, and the data folder it names; the
  recorded traces and their ``MANIFEST``, which only ``repswitch record-traces`` regenerates,
  through :func:`repswitch.io.traces.save_trace`).  :func:`check_output_dir` does the same for
  a command that writes a folder of files (``repswitch book run --out``).
* :func:`atomic_open` writes to a temporary file in the same directory and renames it
  over the target with :func:`os.replace` once the content is complete; on any failure
  the temporary file is removed and the target is left as it was.  The writers built on it:
  :func:`write_columns` (the package's CSV writer), :func:`write_text`, :func:`write_json`.
* No file holds NaN or infinity.  A number that is *undefined* at a sample by design (the
  threshold of the predictive scheme's detector before it has a scale,
  :attr:`repswitch.predictive.controller.PredictiveResult.UNDEFINED`) is an empty field in a CSV
  (``numpy.genfromtxt`` and ``pandas.read_csv`` read it back as NaN) and ``null`` in JSON
  (:func:`json_safe`); only the columns declared undefined may have such fields.  Any other
  non-finite value is an error and nothing is written: :func:`write_columns` refuses it, and
  :func:`check_finite_columns` reports it before, in the terms of the run (a diverged loop is an
  error, not a CSV of NaN rows).
"""
from __future__ import annotations

import json
import math
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .._validate import check_choice, check_int
from .paths import protected_data_dirs, sidecar_path

__all__ = ["OutputPathError", "DivergedError", "check_output_path", "check_output_dir", "check_file_name", "atomic_open", "write_columns", "write_text",
           "write_json", "json_safe", "dumps", "check_finite_columns", "DIVERGENCE_FACTOR"]


class OutputPathError(ValueError):
    """An output path that must not or cannot be written."""


class DivergedError(ValueError):
    """A simulation whose output is not finite (an unstable / diverged loop)."""


def check_output_path(path, option: str = "--out", inputs=()) -> Path:
    """Return ``Path(path)`` if it can be written safely; raise :class:`OutputPathError` otherwise.

    ``inputs`` are the files the run reads; the output may be none of them nor any of
    their ``.json`` sidecars.  Files in a protected data folder
    (:func:`~repswitch.io.paths.protected_data_dirs`) are always refused.
    """
    if path is None or str(path).strip() == "":
        raise OutputPathError(f"{option} must name a file, got {path!r}")
    if str(path).endswith(("/", os.sep)):
        raise OutputPathError(f"{option} {path}: ends with a path separator, so it names a folder; give a file name")
    out = Path(path)
    target = out.resolve()
    if target.is_dir():
        raise OutputPathError(f"{option} {path}: is a directory; give a file name")
    for item in inputs:
        if item is None:
            continue
        item = Path(item).resolve()
        for protected in (item, sidecar_path(item)):
            if target == protected:
                kind = "input" if protected == item else "input's JSON sidecar"
                raise OutputPathError(f"{option} {path}: is the {kind} {item.name if protected == item else protected.name}"
                                      f"; refusing to overwrite it, choose another file")
    for data in protected_data_dirs():
        if target == data or data in target.parents:
            raise OutputPathError(f"{option} {path}: is inside the repository's data directory {data}; "
                                  f"refusing to write there (use `repswitch record-traces` to regenerate it)")
    folder = target.parent
    if not folder.is_dir():
        raise OutputPathError(f"{option} {path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputPathError(f"{option} {path}: the folder {folder} is not writable")
    if target.exists() and not target.is_file():
        raise OutputPathError(f"{option} {path}: exists and is not a regular file")
    return out


def check_output_dir(path, option: str = "--out", forbidden=()) -> Path:
    """Return ``Path(path)`` if a command may write its files into that folder (created later if missing).

    Refused: an empty name, an existing path that is not a folder, a folder whose parent is
    missing, one of the folders ``forbidden`` (e.g. the notebooks' folder, whose paired files the
    output would replace) and any folder inside a protected data folder
    (:func:`~repswitch.io.paths.protected_data_dirs`).  Raises :class:`OutputPathError` naming ``option``.
    """
    if path is None or str(path).strip() == "":
        raise OutputPathError(f"{option} must name a folder, got {path!r}")
    out = Path(path)
    target = out.resolve()
    if target.exists() and not target.is_dir():
        raise OutputPathError(f"{option} {path}: exists and is not a folder")
    for item in forbidden:
        if item is not None and target == Path(item).resolve():
            raise OutputPathError(f"{option} {path}: is the folder {item}, which this command never writes into "
                                  "(its files would be replaced); give another folder")
    for data in protected_data_dirs():
        if target == data or data in target.parents:
            raise OutputPathError(f"{option} {path}: is inside the repository's data directory {data}; "
                                  "refusing to write there")
    if not target.exists() and not target.parent.is_dir():
        raise OutputPathError(f"{option} {path}: the folder {target.parent} does not exist")
    return out


def check_file_name(name, option: str, suffix: str | None = None) -> str:
    """Return ``name`` if it is a plain file name (no folder, not ``.`` or ``..``, ending in ``suffix``).

    A results name given by the user is written inside the output folder and nowhere else:
    ``../x.json``, an absolute path or ``sub/x.json`` are refused with a ``ValueError`` naming ``option``.
    """
    text = name if isinstance(name, str) else None
    if (not text or text in (".", "..") or Path(text).name != text or "/" in text or "\\" in text
            or text != text.strip() or "\0" in text):
        raise ValueError(f"{option} must be a plain file name (no folder; written inside the output folder), "
                         f"got {name!r}")
    if suffix is not None and (not text.endswith(suffix) or text == suffix):
        raise ValueError(f"{option} must be a file name ending in {suffix!r}, got {name!r}")
    return text


def _default_mode(target: Path) -> int:
    try:
        return target.stat().st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


@contextmanager
def atomic_open(path, mode: str = "w", **kwargs):
    """Open a temporary file next to ``path`` for writing; rename it to ``path`` on success.

    On an exception inside the block (or while flushing / renaming) the temporary file
    is removed and ``path`` is not touched.  ``mode`` is ``"w"`` or ``"wb"``.
    """
    check_choice(mode, "mode", ("w", "wb"))
    target = Path(path)
    folder = target.resolve().parent
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _default_mode(target.resolve()))
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def write_columns(path, names, columns, decimals=None, line_end: str = "\r\n", undefined=()) -> None:
    r"""Write equal-length 1-D columns as a CSV, atomically (:func:`atomic_open`).

    The file is the header line ``names`` (comma-separated) and one line per sample.  It is
    the one CSV writer of the package: :meth:`repswitch.schemes.SimulationResult.to_csv` and
    :meth:`repswitch.predictive.controller.PredictiveResult.to_csv` write with the defaults,
    :func:`repswitch.io.traces.save_trace` the traces of ``data/`` with fixed decimals.

    Parameters
    ----------
    path : str or Path
        The file; nothing is written unless every row is (on failure ``path`` is unchanged).
    names : sequence of str
        Column names; none may contain a comma, a quote or a line break.
    columns : sequence of array_like
        One 1-D float column per name, all of the same length.
    decimals : sequence of int, optional
        Fixed decimals of each column (values rounded half to even, ``-0`` written as ``0``);
        default: every value as ``repr(float)``, the shortest text that reads back exactly.
    line_end : {"\r\n", "\n"}
        End of each line: ``"\r\n"`` (the CSV standard, RFC 4180) by default.
    undefined : sequence of str
        Names of the columns in which NaN means "not defined at this sample": written as an empty
        field (the output policy of the module docstring).

    Raises
    ------
    ValueError
        A name with a separator in it, columns of different lengths or not 1-D, ``decimals``
        not one non-negative integer per column, an unknown ``line_end``, a name of ``undefined``
        that is not a column; an infinity, or a NaN outside the ``undefined`` columns (named with
        its first row; nothing written).
    """
    names = [str(n) for n in names]
    for name in names:
        if any(c in name for c in ',"\r\n'):
            raise ValueError(f"names must not contain a comma, a quote or a line break, got {name!r}")
    check_choice(line_end, "line_end", ("\r\n", "\n"))
    cols = [np.asarray(c, dtype=float) for c in columns]
    lengths = {name: col.size for name, col in zip(names, cols)}
    if len(cols) != len(names) or len(set(lengths.values())) > 1 or any(col.ndim != 1 for col in cols):
        raise ValueError(f"columns must be {len(names)} 1-D arrays (one per name) of the same length, got "
                         f"{len(cols)} of lengths {lengths}")
    undefined = set(undefined)
    if not undefined <= set(names):
        raise ValueError(f"undefined must name columns among {names}, got {sorted(undefined - set(names))}")
    for name, col in zip(names, cols):
        bad = np.isinf(col) if name in undefined else ~np.isfinite(col)
        if bad.any():
            k = int(np.argmax(bad))
            raise ValueError(f"column {name!r} has {int(bad.sum())} non-finite value(s), the first {col[k]!r} at "
                             f"row {k + 2}; a file never holds NaN or infinity (nothing written)")
    if decimals is None:
        cells = [[repr(float(x)) for x in col] for col in cols]
    else:
        decimals = list(decimals)
        if len(decimals) != len(cols):
            raise ValueError(f"decimals must give one integer per column ({len(cols)}), got {len(decimals)}")
        cells = [_fixed(col, check_int(k, f"decimals[{j}]", minimum=0))
                 for j, (col, k) in enumerate(zip(cols, decimals))]
    cells = [[c if math.isfinite(x) else "" for c, x in zip(col_cells, col)] if name in undefined else col_cells
             for name, col_cells, col in zip(names, cells, cols)]
    with atomic_open(path, "w", newline="") as fh:
        fh.write(",".join(names) + line_end)
        for row in zip(*cells):
            fh.write(",".join(row) + line_end)


def _fixed(values: np.ndarray, decimals: int) -> list[str]:
    """``values`` as text with ``decimals`` decimals (``-0`` as ``0``)."""
    rounded = np.round(values, decimals) + 0.0  # + 0.0 turns -0.0 into 0.0
    return [f"{v:.{decimals}f}" for v in rounded]


def write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


def json_safe(obj):
    """``obj`` with every non-finite float (NaN, +-inf) replaced by ``None`` (JSON ``null``)."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def dumps(obj, **kwargs) -> str:
    """:func:`json.dumps` of :func:`json_safe` ``(obj)``, never emitting NaN or Infinity."""
    return json.dumps(json_safe(obj), allow_nan=False, **kwargs)


def write_json(path, obj, indent: int | None = 1) -> None:
    """Write ``obj`` as strict JSON (non-finite numbers as ``null``) to ``path`` atomically."""
    write_text(path, dumps(obj, indent=indent) + "\n")


#: a run whose signals exceed this factor times the size of its inputs (reference and
#: disturbance, at least 1 px) has diverged even if every number is still finite
DIVERGENCE_FACTOR = 1e6


def check_finite_columns(result, columns, what: str, inputs=("r", "d"),
                         factor: float = DIVERGENCE_FACTOR, undefined=()) -> None:
    """Raise :class:`DivergedError` naming ``what`` unless the run stayed finite and bounded.

    Every column of ``columns`` must be finite, and no column other than ``t`` may exceed
    ``factor * max(1, max |input|)`` over the columns ``inputs`` (a stable loop keeps its
    signals of the size of its reference and disturbance; an unstable one grows
    geometrically).  In the columns ``undefined`` a NaN is a value not defined at that sample
    (an empty field of the CSV, :func:`write_columns`), checked only where it is defined.
    ``what`` describes the run, e.g. ``"--C -400, --delta 0, --noise-std 0.2"``.
    """
    t = np.asarray(getattr(result, "t", []), dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        scale = max([1.0] + [float(np.nanmax(np.abs(np.asarray(getattr(result, c), dtype=float)), initial=0.0))
                             for c in inputs if hasattr(result, c)])
    limit = factor * scale if math.isfinite(scale) else math.inf
    first = None
    for name in columns:
        col = np.asarray(getattr(result, name), dtype=float)
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(col) if name == "t" else ~(np.abs(col) <= limit)
        if name in undefined:
            bad &= ~np.isnan(col)
        if bad.any():
            k = int(np.argmax(bad.reshape(col.shape[0], -1).any(axis=1))) if col.ndim else 0
            if first is None or k < first[1]:
                first = (name, k, bool(np.isfinite(col.reshape(-1)[k]) if col.ndim == 1 else False))
    if first is not None:
        name, k, finite = first
        when = f", t = {t[k]:g} s" if t.ndim == 1 and k < t.size else ""
        how = f"exceeds {limit:.3g}" if finite else "is not finite"
        raise DivergedError(f"the loop is unstable / diverged with {what}: {name} {how} from sample {k}"
                            f"{when}; no file written")
