"""Real breathing recordings (ExtMarker format): loading, time-stamp repair, resampling, scaling to px.

The real recordings of ``data/`` (``extmarker_*.csv``, see ``data/README.md``; CC BY 4.0,
attribution in ``data/LICENSE-extmarker.md``) are the 3-D position of an external marker on
the abdomen of a healthy volunteer, sampled at about 10 Hz.  The format::

    "Frame";"Timestamp";"x";"y";"z"
    0;0;-541,6;-13,6;147,6
    7;117;-541,5;-13,6;146,5
    ...
    0;0;0;0;0

``;``-separated, decimal comma (a dot is accepted too), quotes around the header names
optional.  ``Frame`` is the tracker's frame counter (a 60 Hz clock in the shipped files),
``Timestamp`` is in ms from the start, ``x, y, z`` are presumably mm.  An all-zero last row
is a terminator, not a sample.

Time stamps are checked, not trusted: a stamp out of line with its neighbours (more than
half a median spacing from the prediction of both the frame clock and the row spacing,
each the median of a 5-row window) is rebuilt from the frame clock and its neighbours.
More such stamps than 1 % of the rows (one is always allowed), two consecutive ones, time
still not increasing after the repair, a gap of more than :data:`~repswitch.signals.MAX_GAP` median
spacings, or a median spacing outside 1 ms to 1 s (time in the wrong unit) are errors.

:func:`load_breathing` is the chain the controllers are evaluated with: load, pick an axis,
:func:`~repswitch.signals.resample_polyphase` to the loop rate (anti-aliased), :func:`to_pixels`.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from .._validate import check_choice, check_positive, check_signal
from ..signals import MAX_GAP, resample_polyphase
from . import paths
from .traces import check_listed, read_json_object

__all__ = ["BreathingRecording", "load_extmarker", "robust_peak_to_peak", "pixel_scale",
           "to_pixels", "load_breathing", "recordings", "cycle_lengths", "HEADER", "AXES"]

#: Column names of the header line.
HEADER = ("Frame", "Timestamp", "x", "y", "z")
#: Position axes.
AXES = ("x", "y", "z")
#: Fewest samples a recording must have (terminator excluded).
MIN_SAMPLES = 20
#: A stamp further than this many median spacings from its predictions is out of line.
GLITCH_TOL = 0.5
#: At most this fraction of the rows (and at least one row) may have a repaired stamp.
MAX_GLITCH_FRACTION = 0.01
#: Plausible median spacing of the rows, s.
SPACING_RANGE_S = (1e-3, 1.0)
#: Percentiles whose difference is the robust peak-to-peak of :func:`robust_peak_to_peak`.
PERCENTILES = (0.5, 99.5)

_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?|[+-]?(nan|inf|infinity)", re.IGNORECASE)


@dataclass(frozen=True)
class BreathingRecording:
    """A loaded ExtMarker recording.

    Attributes
    ----------
    t : ndarray
        Time in s, strictly increasing, repaired stamps included.
    position : dict
        Axis name (``"x"``, ``"y"``, ``"z"``) -> position array, in the file's unit (mm, presumed).
    path : Path
        The CSV file.
    repaired_rows : tuple of int
        Data-row indices (0 = first row after the header) whose time stamp was rebuilt.
    terminator : bool
        Whether the file ended with the ``0;0;0;0;0`` terminator row (dropped).
    metadata : dict
        The JSON sidecar (``NAME.json``) when present, else ``{}``.
    """

    t: np.ndarray
    position: dict
    path: Path
    repaired_rows: tuple = ()
    terminator: bool = False
    metadata: dict = field(default_factory=dict)

    def axis(self, name: str = "z") -> np.ndarray:
        """Position along axis ``name`` (``"x"``, ``"y"`` or ``"z"``, the main breathing axis)."""
        check_choice(name, "axis", tuple(self.position))
        return self.position[name]

    @property
    def sampling_period(self) -> float:
        """Median spacing of the time stamps, s (about 0.1 s for ExtMarker)."""
        return float(np.median(np.diff(self.t)))


def _where(path: Path, row: int) -> str:
    return f"{path}: line {row + 2} (data row {row})"


def _parse(path: Path, raw: bytes) -> np.ndarray:
    """The rows of an ExtMarker CSV as a float matrix (terminator included)."""
    try:
        lines = raw.decode("utf-8-sig").splitlines()
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a text file ({exc})") from None
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise ValueError(f"{path}: empty file")
    header = tuple(cell.strip().strip('"').strip() for cell in lines[0].split(";"))
    if header != HEADER:
        raise ValueError(f'{path}: line 1: the header must be "Frame";"Timestamp";"x";"y";"z" '
                         f"(';'-separated), got {lines[0]!r}")
    data = np.empty((len(lines) - 1, len(HEADER)))
    for i, line in enumerate(lines[1:]):
        cells = line.split(";")
        if len(cells) != len(HEADER):
            raise ValueError(f"{_where(path, i)}: {len(cells)} field(s), expected {len(HEADER)} separated by ';'")
        for j, cell in enumerate(cells):
            text = cell.strip().replace(",", ".")
            if not _NUMBER.fullmatch(text):
                raise ValueError(f"{_where(path, i)}, column {HEADER[j]!r}: {cell!r} is not a number")
            data[i, j] = float(text)
            if not math.isfinite(data[i, j]):
                raise ValueError(f"{_where(path, i)}, column {HEADER[j]!r}: {cell!r} is NaN/infinite")
    return data


def _out_of_line(t: np.ndarray, clock: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Stamps further than ``tol`` from the 5-row median prediction of ``clock``; and the prediction."""
    rate = np.median(np.diff(t) / np.diff(clock))
    offset = t - rate * clock
    local = np.median(sliding_window_view(np.pad(offset, 2, mode="reflect"), 5), axis=1)
    return np.abs(offset - local) > tol, rate * clock + local


def _repair_time(path: Path, frame: np.ndarray, t_ms: np.ndarray) -> tuple[np.ndarray, tuple]:
    """Time in s with the out-of-line stamps rebuilt; and their data-row indices."""
    spacing = float(np.median(np.diff(t_ms)))
    lo, hi = SPACING_RANGE_S
    if not lo * 1e3 <= spacing <= hi * 1e3:
        raise ValueError(f"{path}: the median Timestamp spacing is {spacing:g} per row; Timestamp must be in ms, "
                         f"with a spacing between {lo * 1e3:g} ms and {hi * 1e3:g} ms (is the time in another unit?)")
    by_frame, predicted = _out_of_line(t_ms, frame, GLITCH_TOL * spacing)
    by_row, _ = _out_of_line(t_ms, np.arange(t_ms.size, dtype=float), GLITCH_TOL * spacing)
    rows = np.flatnonzero(by_frame & by_row)
    if np.any(np.diff(rows) == 1):
        i = int(rows[np.flatnonzero(np.diff(rows) == 1)[0]])
        raise ValueError(f"{_where(path, i)} and the next row: two consecutive time stamps out of line, "
                         "cannot repair them")
    allowed = max(1, int(MAX_GLITCH_FRACTION * t_ms.size))
    if rows.size > allowed:
        raise ValueError(f"{path}: {rows.size} time stamps out of line (data rows {rows[:10].tolist()}), "
                         f"at most {allowed} can be repaired; the Timestamp column is not usable")
    t_ms = t_ms.copy()
    t_ms[rows] = predicted[rows]
    dt = np.diff(t_ms)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0)) + 1
        raise ValueError(f"{_where(path, i)}: Timestamp {t_ms[i]:g} ms is not after the previous one "
                         f"({t_ms[i - 1]:g} ms), and not a single out-of-line stamp that could be repaired")
    if np.any(dt > MAX_GAP * spacing):
        i = int(np.argmax(dt > MAX_GAP * spacing))
        raise ValueError(f"{_where(path, i)}: gap of {dt[i] / 1e3:g} s after t = {t_ms[i] / 1e3:g} s, more than "
                         f"{MAX_GAP:g} median spacings ({spacing / 1e3:g} s); the recording has a hole")
    return t_ms / 1e3, tuple(int(i) for i in rows)


def load_extmarker(path) -> BreathingRecording:
    """Load, check and repair an ExtMarker CSV.

    Parameters
    ----------
    path : str or Path
        The CSV file.  When its directory has a ``MANIFEST`` listing it, its sha256 is checked.
        The JSON sidecar (same name, ``.json``), when present, becomes ``metadata``.

    Returns
    -------
    BreathingRecording

    Raises
    ------
    ValueError
        Naming the file and the row: missing or empty file, wrong header, wrong field count,
        non-numeric or NaN/infinite cell, an all-zero row that is not the last one, fewer than
        :data:`MIN_SAMPLES` samples, ``Frame`` not increasing, time stamps not repairable (see
        the module docstring), a gap, a median spacing outside 1 ms to 1 s, a checksum that
        differs from the ``MANIFEST`` or a malformed ``MANIFEST``
        (:func:`~repswitch.io.traces.check_listed`), an unreadable sidecar.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"recording not found: {path}")
    check_listed(path)
    raw = path.read_bytes()
    data = _parse(path, raw)
    zero = ~data.any(axis=1)
    terminator = bool(zero.size and zero[-1])
    if terminator:
        data, zero = data[:-1], zero[:-1]
    if zero.any():
        raise ValueError(f"{_where(path, int(np.argmax(zero)))}: the all-zero row 0;0;0;0;0 is only allowed as the "
                         "last row (terminator)")
    if len(data) < MIN_SAMPLES:
        raise ValueError(f"{path}: {len(data)} sample(s), at least {MIN_SAMPLES} needed")
    frame = data[:, 0]
    if np.any(np.diff(frame) <= 0):
        i = int(np.argmax(np.diff(frame) <= 0)) + 1
        raise ValueError(f"{_where(path, i)}: Frame {frame[i]:g} is not after the previous one ({frame[i - 1]:g}); "
                         "the Frame column must increase")
    t, repaired = _repair_time(path, frame, data[:, 1])
    side = paths.sidecar_path(path)
    metadata = read_json_object(side) if side.is_file() else {}
    position = {}
    for j, name in enumerate(AXES, start=2):
        position[name] = data[:, j].copy()
        position[name].flags.writeable = False
    t.flags.writeable = False
    return BreathingRecording(t, position, path, repaired, terminator, metadata)


def robust_peak_to_peak(x) -> float:
    """Difference between the 99.5th and the 0.5th percentile of ``x`` (isolated spikes ignored)."""
    lo, hi = np.percentile(check_signal(x, "x", 2), PERCENTILES)
    return float(hi - lo)


def pixel_scale(x, peak_to_peak: float = 100.0) -> float:
    """Factor (px per unit of ``x``) that makes the robust peak-to-peak of ``x`` equal ``peak_to_peak`` px.

    Raises
    ------
    ValueError
        ``peak_to_peak`` not positive and finite; ``x`` not finite, or constant (robust
        peak-to-peak 0).
    """
    peak_to_peak = check_positive(peak_to_peak, "peak_to_peak")
    spread = robust_peak_to_peak(x)
    if not spread > 0:
        raise ValueError("x is constant (robust peak-to-peak, 99.5th minus 0.5th percentile, is 0): "
                         "cannot scale it to px")
    return peak_to_peak / spread


def to_pixels(x, peak_to_peak: float = 100.0) -> np.ndarray:
    """``x`` minus its mean, scaled by :func:`pixel_scale` (robust peak-to-peak ``peak_to_peak`` px)."""
    x = check_signal(x, "x", 2)
    return (x - x.mean()) * pixel_scale(x, peak_to_peak)


def load_breathing(path, Ts: float = 0.04, axis: str = "z", peak_to_peak: float = 100.0):
    """A recording as a target motion for the controllers: ``(t, d_px)`` at the loop period ``Ts``.

    :func:`load_extmarker`, the position along ``axis``, :func:`~repswitch.signals.resample_polyphase`
    onto ``t[0] + k Ts``,
    :func:`to_pixels` (zero mean, robust peak-to-peak ``peak_to_peak`` px).
    """
    rec = load_extmarker(path)
    t, x = resample_polyphase(rec.t, rec.axis(axis), Ts)
    return t, to_pixels(x, peak_to_peak)


def recordings(data_dir=None) -> list[Path]:
    """The CSV files of ``data_dir`` (default: the repository's ``data/``) whose sidecar has
    ``"format": "extmarker"``, sorted by name."""
    directory = paths.data_dir() if data_dir is None else Path(data_dir)
    if not directory.is_dir():
        raise ValueError(f"data_dir must be a directory, got {directory}")
    return [p for p in sorted(directory.glob("*.csv"))
            if paths.sidecar_path(p).is_file() and read_json_object(paths.sidecar_path(p)).get("format") == "extmarker"]


def cycle_lengths(d, Ts: float, band=(0.1, 0.8)) -> np.ndarray:
    """Lengths (s) of the breathing cycles of ``d``: rising zero crossings of ``d`` band-passed to
    ``band`` Hz (zero-phase Butterworth, order 2; an analysis tool, not causal)."""
    from scipy import signal

    d = check_signal(d, "d", 2)
    Ts = check_positive(Ts, "Ts")
    lo, hi = (check_positive(f, "band") for f in band)
    if not lo < hi < 0.5 / Ts:
        raise ValueError(f"band must satisfy 0 < low < high < the Nyquist frequency {0.5 / Ts:g} Hz, got {band}")
    if d.size < 3 * int(1 / (lo * Ts)):
        raise ValueError(f"d is too short ({d.size * Ts:g} s) for cycles longer than 1/{lo:g} s")
    sos = signal.butter(2, [lo, hi], btype="band", fs=1 / Ts, output="sos")
    x = signal.sosfiltfilt(sos, d - np.mean(d))
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    crossings = (up + x[up] / (x[up] - x[up + 1])) * Ts       # linear interpolation of the crossing
    return np.diff(crossings)
