"""Measured encoder logs: the CSV format, and reading and checking the files of repeated runs.

The format is documented in ``docs/measured_data.md``: optional ``#`` comment lines, a header
row naming :data:`TIME_COLUMN` and any of :data:`LOG_SIGNALS`, then one row per sample.
:func:`read_log` reads one file and checks everything that needs no reference: known column
names (with a suggestion for a misspelt one), numbers everywhere, strictly increasing time
without gaps, a sample step in seconds. :func:`read_logs` reads the files of repeated runs and
checks that they belong together (each file once, the same columns, every ``--map`` entry
used). Column maps and unit scale factors are validated by :func:`check_column_map` and
:func:`check_scales`.

The checks against the scenario's reference (signal ranges, naming the likely unit from
:data:`ALTERNATIVE_UNITS`; time alignment) need the reference and a median prefilter, so they
are in :mod:`hoisttwin.analysis.compare`.
"""

from __future__ import annotations

import csv
import difflib
import hashlib
import io
import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hoisttwin.constants import DEFAULT_SAMPLE_INTERVAL_S
from hoisttwin.files import open_input
from hoisttwin.params import ParameterError

__all__ = [
    "TIME_COLUMN", "LOG_SIGNALS", "AUX_SIGNALS", "COMMAND_SIGNALS", "KNOWN_COLUMNS",
    "SYNTHETIC_MARKER", "DROP",
    "GRID_S", "GAP_FACTOR", "MAX_LOG_STEP_S", "MIN_ROWS", "ALTERNATIVE_UNITS", "MeasuredLog",
    "check_column_map", "check_scales", "read_log", "read_logs",
]

# -- the log format ---------------------------------------------------------------------------

#: Time column every log must have, s.
TIME_COLUMN = "time_s"
#: Signal columns a log may hold: name -> (unit, description). Same names and units as the
#: simulation output (:data:`hoisttwin.plant.result.COLUMNS`).
LOG_SIGNALS: dict[str, tuple[str, str]] = {
    "rotor_angle_rad": ("rad", "rotor angle (encoder on the rotor axle), positive lifts the car"),
    "rotor_speed_rad_s": ("rad/s", "rotor speed (encoder on the rotor axle)"),
    "car_position_m": ("m", "car position (encoder on the car), up positive"),
    "car_speed_m_s": ("m/s", "car speed (encoder on the car), up positive"),
}
#: Further columns a log may hold, read but not compared by ``compare`` (the observer's
#: input and accelerometer, ``hoisttwin observe``): name -> (unit, description).
AUX_SIGNALS: dict[str, tuple[str, str]] = {
    "car_accel_m_s2": ("m/s^2", "car acceleration (accelerometer on the car), up positive"),
    "motor_torque_Nm": ("N·m", "drive torque on the rotor, M + M_bal as in run's columns"),
}
#: Commands the controller logged (not measurements: no noise, never fitted or filtered):
#: name -> (unit, description). The brake command marks a brake test log
#: (``hoisttwin monitor``'s brake_torque detector, docs/monitor.md).
COMMAND_SIGNALS: dict[str, tuple[str, str]] = {
    "brake_command": ("-", "machine brake command: 0 released (lifted), 1 applied (dropped)"),
}
#: Every column name a log may use (after ``--map``).
KNOWN_COLUMNS: tuple[str, ...] = (TIME_COLUMN, *LOG_SIGNALS, *AUX_SIGNALS, *COMMAND_SIGNALS)
#: A comment line containing this word marks a file as synthetic (see hoisttwin.io.synthetic).
SYNTHETIC_MARKER = "SYNTHETIC"
#: ``--map NAME=-`` drops a column.
DROP = "-"

# -- limits of an acceptable log --------------------------------------------------------------

#: Grid the logs are resampled to and compared on, s: the thesis imported its data and
#: sampled its simulation at 0.005 s. The reader's limits below are counted in its steps.
GRID_S = DEFAULT_SAMPLE_INTERVAL_S
#: A step longer than this many median steps is a gap in the log.
GAP_FACTOR = 10.0
#: Coarsest accepted median log step, s: 10 grid steps (0.05 s).
MAX_LOG_STEP_S = 10 * GRID_S
#: Fewest data rows accepted: 1 s at 5 ms.
MIN_ROWS = 200

#: Likely wrong units per signal: (factor = value in that unit / value in SI, unit name,
#: the --scale factor that fixes it is 1/factor).
ALTERNATIVE_UNITS: dict[str, tuple[tuple[float, str], ...]] = {
    "rotor_angle_rad": ((180.0 / math.pi, "degrees"), (1.0 / (2.0 * math.pi), "revolutions"),
                        (1e3, "milliradians")),
    "rotor_speed_rad_s": ((180.0 / math.pi, "degrees per second"),
                          (60.0 / (2.0 * math.pi), "rpm"),
                          (1.0 / (2.0 * math.pi), "revolutions per second")),
    "car_position_m": ((1e3, "millimetres"), (1e2, "centimetres"), (1.0 / 0.3048, "feet"),
                       (1.0 / 0.0254, "inches")),
    "car_speed_m_s": ((1e3, "mm/s"), (1e2, "cm/s"), (60.0, "m/min"), (1.0 / 0.3048, "ft/s"),
                      (60.0 / 0.3048, "ft/min")),
}
#: Likely wrong units of time: (factor, name).
_TIME_UNITS = ((1e3, "milliseconds"), (1e6, "microseconds"))

FloatArray = NDArray[np.float64]


# -- one log ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class MeasuredLog:
    """One log file, read and checked by :func:`read_log`.

    Attributes
    ----------
    path : str
        The file as the user named it (used in every message).
    time_s : ndarray
        Sample times, s, strictly increasing.
    columns : dict[str, ndarray]
        Signals by canonical name (:data:`LOG_SIGNALS`), SI units, after ``scales``.
    lines : ndarray of int
        1-based line number in the file of each row (for messages).
    comments : tuple of str
        Comment lines (``#`` stripped).
    sha256 : str
        Hash of the file's bytes.
    renamed : dict[str, str]
        Columns renamed by the column map, file name -> canonical name.
    """

    path: str
    time_s: FloatArray
    columns: dict[str, FloatArray]
    lines: NDArray[np.int64]
    comments: tuple[str, ...]
    sha256: str
    renamed: dict[str, str] = field(default_factory=dict)

    @property
    def synthetic(self) -> bool:
        """Whether a comment line marks the file as synthetic (:data:`SYNTHETIC_MARKER`)."""
        return any(SYNTHETIC_MARKER in c for c in self.comments)

    @property
    def signals(self) -> tuple[str, ...]:
        """Signal columns present, in :data:`LOG_SIGNALS` order."""
        return tuple(s for s in LOG_SIGNALS if s in self.columns)

    @property
    def median_step_s(self) -> float:
        """Median sample step, s."""
        return float(np.median(np.diff(self.time_s)))

    def describe(self) -> dict[str, Any]:
        """JSON-ready description for summaries."""
        return {"file": self.path, "sha256": self.sha256, "rows": int(self.time_s.size),
                "time_span_s": [float(self.time_s[0]), float(self.time_s[-1])],
                "median_step_s": self.median_step_s, "columns": list(self.signals),
                "renamed": dict(self.renamed), "synthetic": self.synthetic,
                "comments": list(self.comments[:20])}


def _unit(name: str) -> str:
    return "s" if name == TIME_COLUMN else {**LOG_SIGNALS, **AUX_SIGNALS,
                                            **COMMAND_SIGNALS}[name][0]


def _suggest(name: str, candidates: Sequence[str]) -> str | None:
    hits = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    if not hits:  # "time" vs "time_s", "car_pos" vs "car_position_m": prefix matches
        hits = [c for c in candidates if c.startswith(name.lower()) or name.lower().startswith(c)]
    return hits[0] if hits else None


def check_column_map(column_map: dict[str, str] | None) -> dict[str, str]:
    """Validate a column map ``{name in the file: canonical name or "-"}``.

    Parameters
    ----------
    column_map : dict or None
        Header renames; ``"-"`` as the target drops the column.

    Returns
    -------
    dict[str, str]
        The map with names stripped of surrounding blanks.

    Raises
    ------
    ParameterError
        If a target is not a known column name (the message suggests the closest).
    """
    out = {}
    for src, dst in (column_map or {}).items():
        src, dst = str(src).strip(), str(dst).strip()
        if not src:
            raise ParameterError(f"--map {src}={dst}: expected NAME_IN_FILE=CANONICAL_NAME")
        if dst != DROP and dst not in KNOWN_COLUMNS:
            hint = _suggest(dst, KNOWN_COLUMNS)
            hint = f"did you mean {hint!r}? " if hint else ""
            raise ParameterError(f"--map {src}={dst}: {dst!r} is not a log column; {hint}"
                                 f"expected one of {', '.join(KNOWN_COLUMNS)} or '-' to drop it")
        out[src] = dst
    return out


def check_scales(scales: dict[str, float] | None) -> dict[str, float]:
    """Validate unit scale factors ``{canonical name: factor}`` (value_SI = factor · value).

    Parameters
    ----------
    scales : dict or None
        Factor per canonical column (dimensionless; e.g. 1e-3 for a file in mm).

    Returns
    -------
    dict[str, float]
        The checked factors.

    Raises
    ------
    ParameterError
        If a name is not a known column or a factor is not a finite non-zero number.
    """
    out = {}
    for name, factor in (scales or {}).items():
        if name not in KNOWN_COLUMNS:
            hint = _suggest(name, KNOWN_COLUMNS)
            hint = f"did you mean {hint!r}? " if hint else ""
            raise ParameterError(f"--scale {name}={factor}: {name!r} is not a log column; "
                                 f"{hint}expected one of {', '.join(KNOWN_COLUMNS)}")
        if isinstance(factor, bool) or not isinstance(factor, (int, float)) \
                or not math.isfinite(factor) or factor == 0:
            raise ParameterError(f"--scale {name}={factor!r}: expected a finite non-zero factor")
        out[name] = float(factor)
    return out


def read_log(path: str | Path, column_map: dict[str, str] | None = None,
             scales: dict[str, float] | None = None) -> MeasuredLog:
    """Read and check one log file (format: ``docs/measured_data.md``).

    Parameters
    ----------
    path : str or Path
        CSV file: optional ``#`` comment lines, a header row, then one row per sample.
    column_map : dict, optional
        Renames header names to canonical ones (``{"t": "time_s"}``); ``"-"`` drops a column.
    scales : dict, optional
        Multiplies a canonical column by a factor after reading (``{"car_position_m": 1e-3}``
        for a file in mm).

    Returns
    -------
    MeasuredLog
        Times in s, signals in SI units.

    Raises
    ------
    ParameterError
        One line naming the file, the line (1-based, as in an editor) or column, the value
        and what was expected: unreadable file, unknown or missing columns, wrong field
        count, text or NaN in a numeric field, time not strictly increasing, gaps, time not
        in seconds.
    """
    column_map = check_column_map(column_map)
    scales = check_scales(scales)
    name = str(path)
    # A regular file of bounded size only (a FIFO would block, a device never end); the
    # same check guards each of the three reads below.
    _open_log(path).close()
    comments: list[str] = []
    header: list[str] | None = None
    header_line = 0
    keep: dict[int, str] = {}
    # One buffer, column-major, sized by the file's line count (an upper bound of the rows):
    # each signal is a contiguous row of it, and nothing is copied after parsing.
    capacity = _count_lines(path)
    if capacity > MAX_LOG_LINES:  # before the row buffer is allocated
        raise ParameterError(f"{name}: {capacity - 1:,} lines: expected at most "
                             f"{MAX_LOG_LINES:,} (a log of one line per sample; resample it, "
                             "or split it into trips)")
    values = np.empty((0, 0))
    lines = np.empty(capacity, dtype=np.int64)
    n_rows = 0
    pending: list[str] = []
    pending_lines: list[int] = []

    def flush() -> None:
        nonlocal n_rows, values, lines, capacity
        if pending:
            block = _parse_block(name, header or [], keep, pending, pending_lines)
            if values.shape[0] != block.shape[1]:
                values = np.empty((block.shape[1], capacity))
            if n_rows + len(pending) > capacity:  # mixed line ends: grow (rare)
                capacity = 2 * (n_rows + len(pending))
                grown = np.empty((values.shape[0], capacity))
                grown[:, :n_rows] = values[:, :n_rows]
                values = grown
                grown_lines = np.empty(capacity, dtype=np.int64)
                grown_lines[:n_rows] = lines[:n_rows]
                lines = grown_lines
            values[:, n_rows:n_rows + len(pending)] = block.T
            lines[n_rows:n_rows + len(pending)] = pending_lines
            n_rows += len(pending)
            pending.clear()
            pending_lines.clear()

    try:
        # Streamed line by line (universal newlines, a BOM skipped), parsed in blocks of
        # READ_BLOCK_ROWS: memory stays near the size of the numbers themselves.
        with io.TextIOWrapper(_open_log(path), encoding="utf-8-sig", newline=None) as fh:
            for lineno, line in enumerate(fh, start=1):
                stripped = line.strip()
                if not stripped:
                    continue
                if stripped.startswith("#"):
                    if len(comments) < MAX_COMMENTS:
                        comments.append(stripped[1:].strip())
                    continue
                if header is None:
                    header = [f.strip() for f in next(csv.reader([line]))]
                    header_line = lineno
                    keep = _check_header(name, header, header_line, column_map)
                    continue
                pending.append(line)
                pending_lines.append(lineno)
                if len(pending) >= READ_BLOCK_ROWS:
                    flush()
    except UnicodeDecodeError:
        raise ParameterError(f"{name}: not a UTF-8 text file: expected a CSV log "
                             f"(see docs/measured_data.md)") from None
    except OSError as exc:
        raise ParameterError(f"{name}: cannot read ({exc.strerror or exc})") from None
    if header is None:
        raise ParameterError(f"{name}: no header row: expected a CSV header such as "
                             f"'{TIME_COLUMN},{','.join(LOG_SIGNALS)}'")
    flush()
    if n_rows == 0:
        raise ParameterError(f"{name}: no data rows after the header (line {header_line}): "
                             f"expected at least {MIN_ROWS} samples")
    lines = lines[:n_rows]
    data = {col: values[j, :n_rows] for j, col in enumerate(keep.values())}
    for col, factor in scales.items():
        if col in data:
            data[col] *= factor
    t = data.pop(TIME_COLUMN)
    _check_time(name, t, lines)
    for col in COMMAND_SIGNALS:
        if col in data:
            bad = np.flatnonzero((data[col] != 0.0) & (data[col] != 1.0))
            if bad.size:
                raise ParameterError(f"{name}: line {int(lines[bad[0]])}: {col} = "
                                     f"{data[col][bad[0]]:g}: expected 0 (released) or 1 "
                                     "(applied)")
    return MeasuredLog(path=name, time_s=t, columns=data, lines=lines, comments=tuple(comments),
                       sha256=_file_sha256(path),
                       renamed={h: column_map[h] for h in header
                                if h in column_map and column_map[h] != DROP})


#: Largest log file read, bytes (a 3.1-million-row log of 5 columns is 200 MB).
MAX_LOG_BYTES = 4_000_000_000
#: Most lines of a log: its row buffer is sized by the line count (8 bytes per line and per
#: column), so the count is bounded before anything is allocated (50 million rows at the
#: 1 ms of the comparison grid are 14 h).
MAX_LOG_LINES = 50_000_000


def _open_log(path: str | Path) -> Any:
    """A log opened (binary) if it is a regular file of at most :data:`MAX_LOG_BYTES`."""
    return open_input(path, str(path), max_bytes=MAX_LOG_BYTES,
                      expected="a CSV log file (see docs/measured_data.md)")


#: Data rows parsed at a time by :func:`read_log` (bounded memory for long logs).
READ_BLOCK_ROWS = 1 << 18
#: Comment lines kept per file (a log of comments only would otherwise fill the memory).
MAX_COMMENTS = 10_000


def _count_lines(path: str | Path) -> int:
    """Line count estimate (line breaks + 1) for the row buffer, counted in 1 MB blocks."""
    n = r = 0
    try:
        with _open_log(path) as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                n += block.count(b"\n")
                r += block.count(b"\r")
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read ({exc.strerror or exc})") from None
    return max(n, r) + 1  # \n, \r\n or (old Mac) \r line ends


def _file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    try:
        with _open_log(path) as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read ({exc.strerror or exc})") from None
    return h.hexdigest()


def _parse_block(name: str, header: list[str], keep: dict[int, str], lines: list[str],
                 row_lines: list[int]) -> FloatArray:
    """Kept columns of a block of data lines as floats, shape (rows, kept columns).

    The fast path is numpy's C parser; any line it cannot take (wrong field count, text,
    quotes) sends the block through :func:`_parse_rows`, which names the first bad field.
    """
    idx = list(keep)
    commas = len(header) - 1
    fast = all(line.count(",") == commas for line in lines) and not any('"' in x for x in lines)
    if fast:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                out = np.loadtxt(lines, delimiter=",", usecols=idx, ndmin=2, dtype=float)
        except ValueError:
            fast = False
    if not fast:
        cols = _parse_rows(name, header, keep, list(csv.reader(lines)), row_lines)
        out = np.column_stack([cols[keep[i]] for i in idx])
    bad = ~np.isfinite(out)
    if bad.any():
        r, j = np.argwhere(bad)[0]
        i = idx[j]
        field = next(csv.reader([lines[r]]))[i].strip()
        raise ParameterError(
            f"{name}: line {row_lines[r]}, column {header[i]!r}: value {field!r} is not "
            f"finite: expected a finite number in {_unit(keep[i])} (fill or remove the row)")
    return out


def _check_header(name: str, header: list[str], line: int,
                  column_map: dict[str, str]) -> dict[int, str]:
    """Map header fields to canonical names; return {field index: canonical name}."""
    if len(header) == 1:
        for sep, what in ((";", "semicolons"), ("\t", "tabs")):
            if sep in header[0]:
                raise ParameterError(
                    f"{name}: line {line}: columns are separated by {what}: expected "
                    f"comma-separated values with '.' as the decimal point")
    keep: dict[int, str] = {}
    seen: dict[str, int] = {}
    for i, raw in enumerate(header):
        col = column_map.get(raw, raw)
        where = f"{name}: line {line}, column {i + 1}"
        if not raw:
            raise ParameterError(f"{where}: empty column name: expected one of "
                                 f"{', '.join(KNOWN_COLUMNS)}")
        if col == DROP:
            continue
        if col not in KNOWN_COLUMNS:
            hint = _suggest(raw, KNOWN_COLUMNS)
            fix = (f"did you mean {hint!r}? (rename it or pass --map {raw}={hint})" if hint
                   else f"expected one of {', '.join(KNOWN_COLUMNS)} "
                        f"(rename it with --map {raw}=NAME or drop it with --map {raw}=-)")
            raise ParameterError(f"{where}: unknown column {raw!r}: {fix}")
        if col in seen:
            raise ParameterError(f"{where}: column {raw!r} gives {col!r} a second time "
                                 f"(also column {seen[col] + 1}): expected each column once")
        seen[col] = i
        keep[i] = col
    if TIME_COLUMN not in seen:
        hint = next((h for h in header if _suggest(h, (TIME_COLUMN,))), None)
        fix = f" (is {hint!r} the time? pass --map {hint}={TIME_COLUMN})" if hint else ""
        raise ParameterError(f"{name}: line {line}: no column {TIME_COLUMN!r}: expected the "
                             f"sample time in seconds{fix}")
    if not any(c in LOG_SIGNALS for c in seen):
        what = (f"only {TIME_COLUMN!r}" if len(seen) == 1 else
                f"no motion signal (only {', '.join(repr(c) for c in seen)})")
        raise ParameterError(f"{name}: line {line}: {what}: expected at least one "
                             f"of {', '.join(LOG_SIGNALS)}")
    return keep


def _parse_rows(name: str, header: list[str], keep: dict[int, str], rows: list[list[str]],
                row_lines: list[int]) -> dict[str, FloatArray]:
    """Rows to float columns {canonical name: values}; the first bad field is an error."""
    n_fields = len(header)
    idx = list(keep)
    out = np.empty((len(rows), len(idx)))
    for r, (fields, lineno) in enumerate(zip(rows, row_lines, strict=True)):
        if len(fields) != n_fields:
            raise ParameterError(f"{name}: line {lineno}: {len(fields)} values: expected "
                                 f"{n_fields}, one per header column")
        try:
            out[r] = [float(fields[i]) for i in idx]
        except ValueError:
            for j, i in enumerate(idx):
                text = fields[i].strip()
                col = keep[i]
                try:
                    out[r, j] = float(text)
                except ValueError:
                    what = "empty value" if not text else f"{text!r} is not a number"
                    raise ParameterError(
                        f"{name}: line {lineno}, column {header[i]!r}: {what}: expected a "
                        f"number in {_unit(col)}") from None
    bad = ~np.isfinite(out)
    if bad.any():
        r, j = np.argwhere(bad)[0]
        i = idx[j]
        raise ParameterError(
            f"{name}: line {row_lines[r]}, column {header[i]!r}: value "
            f"{rows[r][i].strip()!r} is not finite: expected a finite number in "
            f"{_unit(keep[i])} (fill or remove the row)")
    return {keep[i]: out[:, j].copy() for j, i in enumerate(idx)}


def _check_time(name: str, t: FloatArray, lines: NDArray[np.int64]) -> None:
    """Enough rows, strictly increasing, a step in seconds, no gaps."""
    if t.size < MIN_ROWS:
        raise ParameterError(f"{name}: {t.size} data rows: expected at least {MIN_ROWS} "
                             f"({MIN_ROWS * GRID_S:g} s at {GRID_S:g} s)")
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0])
        a, b = t[k], t[k + 1]
        what = (f"{TIME_COLUMN} = {float(b):.10g} s repeats line {lines[k]} (duplicated time "
                f"stamp)" if b == a else
                f"{TIME_COLUMN} = {float(b):.10g} s is before {float(a):.10g} s on line "
                f"{lines[k]}")
        raise ParameterError(f"{name}: line {lines[k + 1]}: {what}: expected strictly "
                             f"increasing time stamps")
    step = float(np.median(dt))
    if step > MAX_LOG_STEP_S:
        # In ms (µs) a 5 ms log has a median step of 5 (5000): the step would fit in s.
        unit = next(((f, u) for f, u in _TIME_UNITS if 1e-4 <= step / f <= MAX_LOG_STEP_S),
                    None)
        looks = (f"; looks like {unit[1]} (convert it or pass --scale {TIME_COLUMN}="
                 f"{1.0 / unit[0]:g})") if unit else ""
        raise ParameterError(f"{name}: column {TIME_COLUMN!r}: median step {step:g}: expected "
                             f"seconds with a step ≤ {MAX_LOG_STEP_S:g} s (the comparison grid "
                             f"is {GRID_S:g} s){looks}")
    gaps = np.flatnonzero(dt > GAP_FACTOR * step)
    if gaps.size:
        k = int(gaps[0])
        raise ParameterError(
            f"{name}: line {lines[k + 1]}: gap of {dt[k]:.6g} s in {TIME_COLUMN} after line "
            f"{lines[k]} ({t[k]:.6g} s → {t[k + 1]:.6g} s): expected steps of about {step:g} s "
            f"(the median step), at most {GAP_FACTOR:g}× that")



# -- the logs of repeated runs ----------------------------------------------------------------

def read_logs(paths: Sequence[str | Path], column_map: dict[str, str] | None = None,
              scales: dict[str, float] | None = None) -> list[MeasuredLog]:
    """Read and check the logs of repeated runs of one reference.

    Parameters
    ----------
    paths : sequence of path
        Log files (format: ``docs/measured_data.md``), one per run.
    column_map : dict, optional
        Header renames ``{name in the file: canonical name or "-"}`` (:func:`read_log`).
    scales : dict, optional
        Unit factors ``{canonical name: factor}``, SI value = factor · value in the file.

    Returns
    -------
    list of MeasuredLog
        In the order of ``paths``.

    Raises
    ------
    ParameterError
        No file, a file given twice (also under another name), a bad column map or scale
        factor, any error of :func:`read_log`, a ``--map`` entry that no file uses, or files
        with different columns.
    """
    if not paths:
        raise ParameterError("no log files given: expected one or more CSV files")
    seen: dict[str, str] = {}
    for p in paths:
        # Resolved, so that a run given once by a relative and once by an absolute path or a
        # link is not averaged in twice.
        key = os.path.realpath(p)
        if key in seen:
            raise ParameterError(f"{p}: given twice (also as {seen[key]}): expected each run once")
        seen[key] = str(p)
    column_map = check_column_map(column_map)
    scales = check_scales(scales)
    logs = [read_log(p, column_map, scales) for p in paths]
    _check_map_used(column_map, logs, paths)
    _check_same_columns(logs)
    return logs


def _check_map_used(column_map: dict[str, str], logs: list[MeasuredLog],
                    paths: Sequence[str | Path]) -> None:
    """A rename that no file needs is most likely a typo of a header name."""
    for src, dst in column_map.items():
        if not any(src in log.renamed for log in logs) and dst != DROP:
            raise ParameterError(f"--map {src}={dst}: no file has a column {src!r} (columns "
                                 f"of {paths[0]}: {', '.join(logs[0].signals)}, …)")


def _check_same_columns(logs: list[MeasuredLog]) -> None:
    """The runs are averaged signal by signal, so each must have the same signals."""
    first = logs[0]
    for log in logs[1:]:
        if log.signals != first.signals:
            missing = [s for s in first.signals if s not in log.signals]
            extra = [s for s in log.signals if s not in first.signals]
            other, cols = (log, missing) if missing else (first, extra)
            ref = first if missing else log
            raise ParameterError(
                f"{other.path}: no column {cols[0]!r}, which {ref.path} has: expected the "
                f"same columns in every run (drop it with --map {cols[0]}=-)")
