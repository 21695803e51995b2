"""Recorded traces: CSV files with a JSON sidecar, loaded and validated; never pickled.

A trace ``NAME.csv`` has one header line of column names and one row per frame; its
sidecar ``NAME.json`` describes it::

    {"synthetic": true, "sampling_period_s": 0.04, "period_s": 5.0,
     "columns": ["t", "r_x", ...], "units": {"t": "s", "r_x": "px", ...},
     "time_column": "t", "primary_column": "y_y", ...}

Signals of the image axis ``a`` are named ``<signal>_<a>`` with the signals of
:data:`repswitch.schemes.CSV_COLUMNS` (e.g. ``y_x`` is the measured feature position
``Yd`` along the image axis x).  The sidecar's keys and their types are :data:`SIDECAR_KEYS`,
checked by :func:`check_sidecar`.  :func:`load_trace` raises a ``ValueError`` naming the file
and the key, column or row for a sidecar key of the wrong type, a missing column, a
non-numeric cell, a NaN, a non-uniform or wrong sampling period, or an unknown unit.  Every
text file is read as UTF-8 with or without a byte-order mark, with ``\n`` or ``\r\n`` line ends and
with or without blank lines at its end.  :func:`load_motion` reads a user's CSV of time
and displacement (no sidecar needed).  :func:`load_measurement` reads a stored measurement
(``data/NAME.json``: a costly result a notebook shows, with how it was measured).
"""
from __future__ import annotations

import csv
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._validate import check_choice, check_finite
from ..schemes import CSV_COLUMNS, SimulationResult
from .output import write_columns, write_text
from .paths import data_dir, sidecar_path

__all__ = ["UNITS", "SIDECAR_KEYS", "MAX_NOISE_PX", "check_sidecar", "find_sidecar", "Trace", "load_trace",
           "save_trace", "load_motion", "write_manifest", "check_manifest", "check_listed", "read_json_object",
           "load_measurement", "file_sha256", "MEASUREMENT_KEYS"]

#: Known units and the number of decimals they are written with.
UNITS = {"s": 2, "ms": 1, "px": 3, "px/s": 3, "px*sample": 3, "1": 0}
#: Allowed deviation of a time step from the sampling period, relative.
TS_RTOL = 1e-6
#: Largest noise level (px) a sidecar (or ``--noise-std``) may give: far beyond any image, small
#: enough that the switch threshold designed from it and every loop signal stay finite.
MAX_NOISE_PX = 1e9

#: The keys of a trace's sidecar that the package reads, and what each must be (``required``:
#: present in every sidecar).  Other keys (``description``, ``experiment``, ...) are kept as they are.
SIDECAR_KEYS = {
    "columns": ("a non-empty list of distinct column names (strings)", True),
    "units": (f"an object mapping each column name of 'columns' to its unit, one of {sorted(UNITS)}", True),
    "sampling_period_s": ("a finite number of seconds > 0, the step of the time column", True),
    "time_column": ("a column name (a string) listed in 'columns', in 's' or 'ms'; default 't'", False),
    "primary_column": ("a column name (a string) listed in 'columns'", False),
    "period_s": ("null or a finite number of seconds > 0", False),
    "format": ("a string", False),
    "synthetic": ("true or false", False),
    "controller": ("an object", False),
    "emulator": ("an object", False),
    "emulator.parameters": ("an object", False),
    "emulator.parameters.detection_noise_std_px": (f"a number of px in [0, {MAX_NOISE_PX:g}]", False),
    "emulator.parameters.pixel_size_px": (f"a number of px in [0, {MAX_NOISE_PX:g}]", False),
}


def _number(value, positive: bool) -> bool:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    return ok and (value > 0 if positive else value >= 0)


def _noise(value) -> bool:
    return _number(value, positive=False) and value <= MAX_NOISE_PX


def _key_ok(key: str, value) -> bool:
    if key == "columns":
        return (isinstance(value, list) and bool(value) and all(isinstance(c, str) and c for c in value)
                and len(set(value)) == len(value))
    if key == "units":
        return isinstance(value, dict) and all(isinstance(u, str) for u in value.values())
    if key in ("sampling_period_s",):
        return _number(value, positive=True)
    if key == "period_s":
        return value is None or _number(value, positive=True)
    if key in ("time_column", "primary_column", "format"):
        return isinstance(value, str) and bool(value)
    if key == "synthetic":
        return isinstance(value, bool)
    if key in ("controller", "emulator", "emulator.parameters"):
        return isinstance(value, dict)
    return _noise(value)   # the emulator's noise and pixel size


def check_sidecar(meta, side) -> dict:
    """Return the sidecar object ``meta`` (read from the file ``side``) if its keys are as :data:`SIDECAR_KEYS` says.

    The one schema check of a sidecar: :func:`load_trace` then only compares it with its CSV (the
    columns present, the time column's step against ``sampling_period_s``), naming the key at fault.

    Raises
    ------
    ValueError
        Naming ``side`` and the key: not a JSON object, a required key missing, a key of the
        wrong type (e.g. ``"columns": 5``, a noise given as a string) or out of its range (a noise
        above :data:`MAX_NOISE_PX`, an unknown unit), a ``time_column`` or ``primary_column`` not
        in ``columns``, a column without a unit, a time column in a unit other than ``s`` or ``ms``.
    """
    if not isinstance(meta, dict):
        raise ValueError(f"{side}: must be a JSON object ({{...}}), got a {type(meta).__name__}")
    for key, (what, required) in SIDECAR_KEYS.items():
        holder, parts = meta, key.split(".")
        for part in parts[:-1]:
            holder = holder.get(part) if isinstance(holder, dict) else None
        if not isinstance(holder, dict) or parts[-1] not in holder:
            if required:
                raise ValueError(f"{side}: missing key {key!r} ({what})")
            continue
        value = holder[parts[-1]]
        if not _key_ok(key, value):
            raise ValueError(f"{side}: key {key!r} must be {what}, got {json.dumps(value)[:80]}")
    for key, default in (("time_column", "t"), ("primary_column", None)):
        value = meta.get(key, default)
        if value is not None and value not in meta["columns"]:
            given = f"got {value!r}" if key in meta else f"absent, so {value!r}"
            raise ValueError(f"{side}: key {key!r} must be one of 'columns' {meta['columns']}, {given}")
    for name, unit in meta["units"].items():
        if unit not in UNITS:
            raise ValueError(f"{side}: key 'units.{name}' must be one of the known units {sorted(UNITS)}, got {unit!r}")
    missing = [c for c in meta["columns"] if c not in meta["units"]]
    if missing:
        raise ValueError(f"{side}: key 'units' must give the unit of every column of 'columns', it has none for "
                         f"{missing}")
    tcol = meta.get("time_column", "t")
    if tcol in meta["units"] and meta["units"][tcol] not in ("s", "ms"):
        raise ValueError(f"{side}: key 'units.{tcol}' (the time column) must be 's' or 'ms', got "
                         f"{meta['units'][tcol]!r}")
    return meta


def find_sidecar(path) -> Path | None:
    """The JSON sidecar of the data file ``path`` (:func:`~repswitch.io.paths.sidecar_path`) if it is a
    file, ``None`` if there is nothing by that name.

    Raises
    ------
    ValueError
        Something other than a file has the sidecar's name (a directory, ...): named, never taken
        for a missing sidecar.
    """
    side = sidecar_path(path)
    if side.is_dir():
        raise ValueError(f"sidecar {side}: is a directory, not a file; remove it or give the trace's JSON sidecar")
    if side.is_symlink() and not side.exists():
        raise ValueError(f"sidecar {side}: is a link to nothing; remove it or give the trace's JSON sidecar")
    if side.exists() and not side.is_file():
        raise ValueError(f"sidecar {side}: is not a regular file")
    return side if side.is_file() else None


def _text_file(path: Path, what: str) -> Path:
    """``path`` if it is a file; a ``ValueError`` saying it is missing or a directory otherwise."""
    if path.is_dir():
        raise ValueError(f"{what} {path}: is a directory, not a file")
    if not path.is_file():
        raise ValueError(f"{what} not found: {path}")
    return path


@dataclass
class Trace:
    """A loaded trace: ``columns`` (name -> float array, time in s), ``metadata`` (the sidecar)."""

    columns: dict
    metadata: dict
    path: Path | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.columns:
            raise ValueError(f"column {name!r} not in trace {self.path}; columns are {list(self.columns)}")
        return self.columns[name]

    @property
    def t(self) -> np.ndarray:
        """Time in s."""
        return self.columns[self.metadata.get("time_column", "t")]

    @property
    def Ts(self) -> float:
        """Sampling period in s."""
        return float(self.metadata["sampling_period_s"])

    def axis(self, axis: str) -> SimulationResult:
        """The signals of one image axis as a :class:`~repswitch.schemes.SimulationResult`."""
        sig = {c: (self.t if c == "t" else self[f"{c}_{axis}"]) for c in CSV_COLUMNS}
        return SimulationResult(**sig, scheme=str(self.metadata.get("controller", {}).get("scheme", "")),
                                settings=dict(self.metadata.get("controller", {})))


def read_json_object(path) -> dict:
    """The JSON object of the file ``path`` (a sidecar, a stored measurement), read as UTF-8.

    Raises
    ------
    ValueError
        Naming the file: not UTF-8 text, not valid JSON, or valid JSON that is not an object.
    """
    path = _text_file(Path(path), "JSON file")
    try:
        obj = json.loads(path.read_text(encoding="utf-8-sig"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(obj, dict):
        raise ValueError(f"{path}: must be a JSON object ({{...}}), got a {type(obj).__name__}")
    return obj


def _read_csv(path: Path):
    """Header and float matrix of a CSV; errors name the row and column."""
    _text_file(path, "trace file")
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.reader(fh))
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a text CSV file (byte {exc.start} is not UTF-8 text)") from None
    except csv.Error as exc:
        raise ValueError(f"{path}: not a readable CSV file ({exc})") from None
    while rows and not "".join(rows[-1]).strip():    # blank lines at the end of the file
        rows.pop()
    if len(rows) < 3:
        raise ValueError(f"{path}: a trace needs a header line and at least two rows")
    header = [h.strip() for h in rows[0]]
    if len(set(header)) != len(header):
        raise ValueError(f"{path}: duplicate column names in the header {header}")
    data = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise ValueError(f"{path}: row {i + 2} has {len(row)} fields, the header has {len(header)}")
        for j, cell in enumerate(row):
            try:
                data[i, j] = float(cell)
            except ValueError:
                raise ValueError(f"{path}: column {header[j]!r}, row {i + 2}: {cell!r} is not a number") from None
    for j, name in enumerate(header):
        bad = ~np.isfinite(data[:, j])
        if bad.any():
            raise ValueError(f"{path}: column {name!r} has {int(bad.sum())} NaN/infinite value(s), "
                             f"first at row {int(np.argmax(bad)) + 2}")
    return header, data


def _check_time(t: np.ndarray, where: str) -> float:
    """Uniform, increasing time (s); return the sampling period."""
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise ValueError(f"{where}: time must increase strictly, but t[{i + 1}] = {t[i + 1]} <= t[{i}] = {t[i]}")
    step = float(np.median(dt))
    if np.max(np.abs(dt - step)) > TS_RTOL * step + 1e-9:
        i = int(np.argmax(np.abs(dt - step)))
        raise ValueError(f"{where}: non-uniform sampling: step {dt[i]:.6g} s at t = {t[i]:.6g} s, "
                         f"median step {step:.6g} s")
    return step


def check_listed(*files) -> None:
    """Raise unless each of ``files`` that the ``MANIFEST`` of their directory lists has the listed sha256.

    Parameters
    ----------
    *files : str or Path
        Files of one directory.  A file the ``MANIFEST`` does not list, or a directory without
        ``MANIFEST``, is a user's own file: not checked.

    Raises
    ------
    ValueError
        A listed file whose sha256 differs (named, with both digests); a malformed ``MANIFEST``.
    """
    files = [Path(f) for f in files]
    listed = _read_manifest(files[0].parent)
    for f in files:
        if listed and f.name in listed and f.is_file():
            actual = file_sha256(f)
            if actual != listed[f.name]:
                raise ValueError(f"{f}: the file differs from {f.parent / 'MANIFEST'}: sha256 expected "
                                 f"{listed[f.name]}, actual {actual} (modified or corrupted; restore it, or "
                                 f"regenerate the data and its MANIFEST)")


def load_trace(path, required=(), Ts: float | None = None) -> Trace:
    """Load and validate a CSV trace and its JSON sidecar.

    Parameters
    ----------
    path : str or Path
        The CSV file; the sidecar is the same name with ``.json``.
    required : iterable of str
        Columns that must be present.
    Ts : float, optional
        Expected sampling period in s (checked against the sidecar and the time column).

    Notes
    -----
    When the directory of ``path`` has a ``MANIFEST`` (``data/`` does), the CSV and its
    sidecar are checked against the sha256 it lists for them; a file it does not list, or
    a file in a directory without ``MANIFEST``, is a user's own file and loads unchecked.

    Raises
    ------
    ValueError
        Missing file, sidecar, or column; a trace or sidecar that is a directory; a sidecar
        refused by :func:`check_sidecar`; non-numeric cell, NaN; non-uniform sampling, or a
        step of the time column other than the sidecar's ``sampling_period_s`` (named as the
        sidecar's key) or than ``Ts``;
        a file whose sha256 differs from the ``MANIFEST`` of its directory, or a malformed
        ``MANIFEST``.
    """
    path = _text_file(Path(path), "trace file")
    side = find_sidecar(path)
    if side is None:
        raise ValueError(f"sidecar not found: {sidecar_path(path)} (use load_motion for a CSV without sidecar)")
    check_listed(path, side)
    meta = check_sidecar(read_json_object(side), side)
    header, data = _read_csv(path)
    for name in list(meta["columns"]) + list(required):
        if name not in header:
            raise ValueError(f"{path}: missing column {name!r} (columns are {header}; the sidecar {side.name} lists "
                             f"{meta['columns']})")
    for name in header:
        if name not in meta["units"]:
            raise ValueError(f"{side}: key 'units' has no unit for the column {name!r} of {path.name}")
    columns = {name: data[:, j].copy() for j, name in enumerate(header)}
    tcol = meta.get("time_column", "t")
    unit = meta["units"][tcol]
    if unit == "ms":
        columns[tcol] = columns[tcol] / 1000.0
    side_ts = float(meta["sampling_period_s"])
    if Ts is not None and not math.isclose(side_ts, Ts, rel_tol=TS_RTOL):
        raise ValueError(f"{side}: key 'sampling_period_s' is {side_ts:g} s, expected {Ts:g} s")
    step = _check_time(columns[tcol], str(path))
    if abs(step - side_ts) > TS_RTOL * side_ts + 1e-9:
        hint = ""
        for factor in (1000.0, 1e-3):
            if math.isclose(step * factor, side_ts, rel_tol=1e-3):
                hint = f"; they differ by a factor {factor:g}: check key 'units.{tcol}'"
        raise ValueError(f"{side}: key 'sampling_period_s' is {side_ts:g} s, but the time column {tcol!r} of "
                         f"{path.name} steps by {step:.6g} s (read in {unit!r}, key 'units.{tcol}'){hint}")
    return Trace(columns, meta, path)


def _round_floats(obj, digits: int = 12):
    """Floats of a JSON-like object to ``digits`` significant digits (last-bit noise of BLAS/libm removed)."""
    if isinstance(obj, float):
        return float(f"{obj:.{digits}g}")
    if isinstance(obj, dict):
        return {k: _round_floats(v, digits) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_round_floats(v, digits) for v in obj]
    return obj


def save_trace(path, columns: dict, units: dict, metadata: dict) -> tuple[Path, Path]:
    """Write ``columns`` to ``path`` (CSV, fixed decimals per unit) and the sidecar; return both paths.

    ``metadata`` is completed with ``columns``, ``units`` and ``sampling_period_s`` (from
    the time column ``metadata.get("time_column", "t")``, which must be uniform); its
    floats are written with 12 significant digits.  The output is byte-for-byte
    reproducible for the same arrays, and insensitive to last-bit differences between
    machines.
    """
    path = Path(path)
    names = list(columns)
    for name in names:
        if units.get(name) not in UNITS:
            raise ValueError(f"unknown unit {units.get(name)!r} for column {name!r}; known units are {sorted(UNITS)}")
    lengths = {name: np.size(columns[name]) for name in names}
    if len(set(lengths.values())) > 1 or any(np.ndim(columns[name]) != 1 for name in names):
        raise ValueError(f"every column must be 1-D and of the same length (rows are written side by side), got "
                         f"lengths {lengths}")
    tcol = metadata.get("time_column", "t")
    t = np.asarray(columns[tcol], dtype=float) / (1000.0 if units[tcol] == "ms" else 1.0)
    Ts = round(_check_time(t, f"column {tcol!r}"), 9)
    write_columns(path, names, [columns[n] for n in names], decimals=[UNITS[units[n]] for n in names], line_end="\n")
    meta = dict(metadata, columns=names, units={n: units[n] for n in names}, sampling_period_s=Ts)
    side = sidecar_path(path)
    write_text(side, json.dumps(_round_floats(meta), indent=1, sort_keys=True) + "\n")
    return path, side


def load_motion(path, time_column: str = "t", value_column: str | None = None, time_unit: str = "s",
                scale: float = 1.0):
    """Read a user's CSV of time and displacement; return ``(t in s, value * scale)``.

    The time may be non-uniform (it is resampled by :func:`repswitch.signals.resample_linear`) but
    must increase strictly.  ``value_column`` defaults to the only column besides time.
    """
    path = Path(path)
    check_choice(time_unit, "time_unit", ("s", "ms"))
    if check_finite(scale, "scale") == 0:
        raise ValueError(f"scale must be non-zero, got {scale!r}")
    header, data = _read_csv(path)
    if time_column not in header:
        raise ValueError(f"{path}: missing time column {time_column!r} (columns are {header})")
    if value_column is None:
        others = [h for h in header if h != time_column]
        if len(others) != 1:
            raise ValueError(f"{path}: give the value column (one of {others})")
        value_column = others[0]
    if value_column not in header:
        raise ValueError(f"{path}: missing value column {value_column!r} (columns are {header})")
    if value_column == time_column:
        raise ValueError(f"{path}: the value column must differ from the time column {time_column!r}")
    t = data[:, header.index(time_column)] / (1000.0 if time_unit == "ms" else 1.0)
    if np.any(np.diff(t) <= 0):
        raise ValueError(f"{path}: time column {time_column!r} must increase strictly")
    with np.errstate(over="ignore"):
        x = data[:, header.index(value_column)] * scale
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{path}: column {value_column!r} times scale = {scale:g} overflows (not finite); "
                         "give a smaller scale")
    return t, x


#: Keys of a stored measurement (:func:`load_measurement`).
MEASUREMENT_KEYS = ("description", "measured", "regenerate", "values")


def load_measurement(name: str, directory=None) -> dict:
    """A stored measurement ``NAME.json`` of ``directory``, checked against its ``MANIFEST``.

    A result too costly for a notebook to recompute (e.g. the first-order search on ``P`` of (16)
    at ``N = 125``, minutes) is kept in ``data/`` as one JSON file: what was measured
    (``description``), at which commit, on which machine and with which calls (``measured``), the
    command that measures it again (``regenerate``) and the numbers (``values``); see
    ``data/README.md``.

    Parameters
    ----------
    name : str
        File name without ``.json``, e.g. ``"first_order_n125"``.
    directory : str or Path, optional
        Folder of the file; default :func:`~repswitch.io.paths.data_dir` (``$REPSWITCH_DATA`` or the checkout's
        ``data/``; an installed package needs one of the two).

    Returns
    -------
    dict
        The file's :data:`MEASUREMENT_KEYS` (and any other key it has).

    Raises
    ------
    ValueError
        A ``name`` that is not a plain file name; a missing file; a sha256 other than its
        ``MANIFEST``'s; not valid JSON; a missing key.
    """
    if not isinstance(name, str) or not name or Path(name).name != name or name.endswith(".json"):
        raise ValueError(f"name must be a file name without folder and without '.json', got {name!r}")
    path = (data_dir() if directory is None else Path(directory)) / f"{name}.json"
    if not path.is_file():
        raise ValueError(f"measurement not found: {path} (set REPSWITCH_DATA or pass directory)")
    check_listed(path)
    out = read_json_object(path)
    missing = [key for key in MEASUREMENT_KEYS if key not in out]
    if missing:
        raise ValueError(f"{path}: missing key(s) {missing}; a measurement has {list(MEASUREMENT_KEYS)}")
    return out


def file_sha256(path) -> str:
    """The sha256 of a file's bytes, as ``sha256sum`` prints it (the digests of ``MANIFEST``)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def write_manifest(directory, names) -> Path:
    """``MANIFEST`` in ``sha256sum`` format (``sha256  name`` per line, sorted by name).

    The entries of ``names`` are (re)computed; entries of other files already listed and still
    present (e.g. the real recordings next to regenerated emulator traces) are kept.
    """
    directory = Path(directory)
    out = directory / "MANIFEST"
    entries = {}
    if out.is_file():
        for line in out.read_text(encoding="utf-8-sig").splitlines():
            parts = line.split(maxsplit=1)
            if len(parts) == 2 and (directory / parts[1]).is_file():
                entries[parts[1]] = parts[0]
    entries.update({n: file_sha256(directory / n) for n in names})
    write_text(out, "".join(f"{entries[n]}  {n}\n" for n in sorted(entries)))
    return out


def _read_manifest(directory: Path) -> dict | None:
    """``{name: sha256}`` of ``directory/MANIFEST``, or ``None`` when the directory has none.

    Raises
    ------
    ValueError
        An empty ``MANIFEST``; a blank line before the last entry or a malformed line (not
        ``<64 hex digits>  <name>``, the ``sha256sum`` format), named by its line number; a name
        listed twice.  Blank lines at the end are ignored.
    """
    manifest = Path(directory) / "MANIFEST"
    if not manifest.is_file():
        return None
    entries = {}
    lines = manifest.read_text(encoding="utf-8-sig").splitlines()
    while lines and not lines[-1].strip():            # blank lines at the end of the file
        lines.pop()
    for number, line in enumerate(lines, start=1):
        digest, sep, name = line.partition("  ")
        if not line.strip():
            raise ValueError(f"{manifest}: line {number} is blank; every line must be '<sha256>  <name>'")
        if not (sep and len(digest) == 64 and all(c in "0123456789abcdef" for c in digest.lower())
                and name and name == name.strip()):
            raise ValueError(f"{manifest}: line {number} is malformed, {line!r}; expected '<sha256>  <name>' "
                             "(64 hex digits, two spaces, a file name)")
        if name in entries:
            raise ValueError(f"{manifest}: line {number} lists {name!r} a second time")
        entries[name] = digest.lower()
    if not entries:
        raise ValueError(f"{manifest}: the MANIFEST is empty; it must list every data file (*.csv, *.json) of "
                         f"{directory}")
    return entries


def check_manifest(directory) -> list[str]:
    """Names of the data files of ``directory`` that do not match its ``MANIFEST``.

    Parameters
    ----------
    directory : str or Path
        A directory with a ``MANIFEST`` in ``sha256sum`` format (e.g. :func:`~repswitch.io.paths.data_dir`).

    Returns
    -------
    list of str
        Empty when everything matches.  Otherwise, in ``MANIFEST`` order, the listed files
        whose sha256 differs or that are missing, then, sorted, the data files
        (``*.csv``, ``*.json``) of ``directory`` that the ``MANIFEST`` does not list.

    Raises
    ------
    ValueError
        No ``MANIFEST``, an empty one, or a blank or malformed line (named by its number).
    """
    directory = Path(directory)
    listed = _read_manifest(directory)
    if listed is None:
        raise ValueError(f"no MANIFEST in {directory}")
    bad = [name for name, digest in listed.items()
           if not (directory / name).is_file() or file_sha256(directory / name) != digest]
    unlisted = sorted(p.name for pattern in ("*.csv", "*.json") for p in directory.glob(pattern)
                      if p.is_file() and p.name not in listed)
    return bad + unlisted
