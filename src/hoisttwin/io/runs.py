"""Run folders: read a saved run (``timeseries.csv`` + ``summary.json``) back, and check it.

Writing is :meth:`hoisttwin.plant.result.RunResult.save`; this module is its inverse. A run
folder is checked when it is read, so that a report or a video is never made of a time
series that does not belong to its summary (``docs/reliability.md``):

* ``summary.json`` is a JSON object with the inputs (``scenario``), every parameter
  (``parameters``, validated like a machine file) and the CSV's column list (``columns``);
* its ``files`` entry records the SHA-256 and the shape (rows, columns) of the
  ``timeseries.csv`` it was written with: a changed, cut or swapped file is refused (folders
  of earlier versions have no hash; the other checks still apply);
* the CSV's header is the column list of the summary (at least the contract columns); every
  row has every column; every value is finite (``traction_ratio`` may be infinite: a slack
  rope); time starts at 0, increases strictly, ends at the duration, one row per sample of
  the summary's sample interval;
* its reference columns equal the reference rebuilt from the summary (a time series of
  another profile or duration next to this summary is refused).
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from hoisttwin.constants import TEST_LOAD_FRACTION
from hoisttwin.files import open_input, read_input
from hoisttwin.params import HoistParams, ParameterError, with_layout_defaults
from hoisttwin.plant.result import ALL_COLUMNS, COLUMNS, ENERGY_KEYS, RunResult
from hoisttwin.plant.sampling import sample_times
from hoisttwin.plant.scenario import build_case

__all__ = ["load_run", "check_run_folder", "MAX_SUMMARY_BYTES", "MAX_ROWS"]

#: Largest ``summary.json`` read, bytes (a 50 s run writes ~10 kB).
MAX_SUMMARY_BYTES = 20_000_000
#: Largest ``timeseries.csv`` opened, bytes (the CLI's own limit is 600 MB without --force;
#: the row count of the summary bounds it more tightly below).
MAX_CSV_BYTES = 20_000_000_000
#: Most rows a run folder may claim (the CLI refuses larger runs without --force; 10x that).
MAX_ROWS = 10_000_000
#: Columns that may hold ±inf (a ratio with a slack rope).
_MAY_BE_INFINITE = ("traction_ratio",)
#: Reference columns compared with the reference rebuilt from the summary: name -> tolerance
#: (absolute, in the column's unit; generous: the CSV holds every value to the last bit).
_REFERENCE_CHECK = {"car_position_ref_m": 1e-6, "car_speed_ref_m_s": 1e-6}


def _bad(where: str, what: str) -> ParameterError:
    return ParameterError(f"{where}: {what}")


def _read_summary(json_path: Path, where: str) -> dict[str, Any]:
    try:
        raw = read_input(json_path, "summary.json", max_bytes=MAX_SUMMARY_BYTES,
                         expected="the summary written by 'hoisttwin run'")
    except ParameterError as exc:
        raise _bad(where, str(exc)) from None
    try:
        summary = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise _bad(where, "summary.json is not UTF-8 text: expected the summary written by "
                          "'hoisttwin run'") from None
    except (json.JSONDecodeError, RecursionError) as exc:
        raise _bad(where, f"summary.json is not valid JSON ({' '.join(str(exc).split())})") \
            from None
    if not isinstance(summary, dict):
        raise _bad(where, f"summary.json holds a {type(summary).__name__}: expected a JSON "
                          "object (the summary written by 'hoisttwin run')")
    for key in ("scenario", "parameters"):
        if not isinstance(summary.get(key), dict):
            raise _bad(where, f"summary.json has no object {key!r}: expected the summary "
                              "written by 'hoisttwin run'")
    return summary


def _scenario(summary: dict[str, Any], json_path: Path, where: str) -> Any:
    sc = summary["scenario"]
    missing = [k for k in ("load_kg", "profile", "start", "duration_s",
                           "balance_torque_error_N_m", "sample_interval_s") if k not in sc]
    if missing:
        raise _bad(where, f"summary.json: scenario has no {missing[0]!r}")
    source = sc.get("params_source")
    try:
        params = HoistParams.from_dict(with_layout_defaults(summary["parameters"]),
                                       source=source if isinstance(source, str)
                                       else str(json_path))
        case = sc.get("case")
        if case is not None and not isinstance(case, str):
            raise ParameterError(f"case = {case!r}: expected a case name or null")
        scenario = build_case(load_kg=sc["load_kg"] if case is None else None, case=case,
                              params=params, profile=sc["profile"], start=sc["start"],
                              duration_s=sc["duration_s"],
                              balance_torque_error_N_m=sc["balance_torque_error_N_m"],
                              sample_interval_s=sc["sample_interval_s"],
                              coupling=sc.get("coupling", "noslip"),
                              controller=sc.get("controller", "thesis"),
                              trips=([(t["start_s"], t["distance_m"]) for t in sc["trips"]]
                                     if sc["profile"] == "trips" else None),
                              events=sc.get("events") or None,
                              buffers=sc.get("buffers"),
                              start_position_m=sc.get("start_position_m", 0.0),
                              max_load_fraction=TEST_LOAD_FRACTION)
    except ParameterError as exc:
        raise _bad(where, f"summary.json: {exc}") from None
    except TypeError as exc:  # a value of the wrong JSON type where the code needs another
        raise _bad(where, f"summary.json: {' '.join(str(exc).split())}") from None
    return scenario


def _expected_columns(summary: dict[str, Any], where: str) -> list[str] | None:
    cols = summary.get("columns")
    if cols is None:
        return None
    if not isinstance(cols, dict) or not all(isinstance(c, str) for c in cols):
        raise _bad(where, "summary.json: 'columns' is not an object of column names")
    return list(cols)


def _file_record(summary: dict[str, Any], where: str) -> tuple[str | None, list[int] | None]:
    files = summary.get("files")
    if files is None:
        return None, None
    if not isinstance(files, dict):
        raise _bad(where, "summary.json: 'files' is not an object")
    sha, shape = files.get("timeseries_sha256"), files.get("timeseries_shape")
    if sha is not None and not (isinstance(sha, str) and len(sha) == 64):
        raise _bad(where, "summary.json: files.timeseries_sha256 is not a SHA-256 hex digest")
    if shape is not None and not (isinstance(shape, list) and len(shape) == 2 and all(
            isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape)):
        raise _bad(where, "summary.json: files.timeseries_shape is not [rows, columns]")
    return sha, shape


def _open_csv(path: Path, where: str) -> Any:
    """``timeseries.csv`` opened (binary) if it is a regular file (not a FIFO or a device)."""
    try:
        return open_input(path, "timeseries.csv", max_bytes=MAX_CSV_BYTES,
                          expected="the time series written by 'hoisttwin run'")
    except ParameterError as exc:
        raise _bad(where, str(exc)) from None


def _sha256(path: Path, where: str) -> str:
    h = hashlib.sha256()
    try:
        with _open_csv(path, where) as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError as exc:
        raise _bad(where, f"cannot read timeseries.csv ({exc.strerror or exc})") from None
    return h.hexdigest()


def _read_csv(csv_path: Path, where: str, n_expected: int,
              columns: list[str] | None) -> tuple[list[str], np.ndarray]:
    """Header and values of ``timeseries.csv`` (checked: header, row count, field count)."""
    try:
        with _open_csv(csv_path, where) as fh:
            size = os.fstat(fh.fileno()).st_size
        if size == 0:
            raise _bad(where, "timeseries.csv is empty: expected a header and one row per "
                              "sample")
        n_cols = len(columns) if columns else len(COLUMNS)
        if size > (n_expected + 2) * (n_cols + 1) * 32:
            raise _bad(where, f"timeseries.csv has {size:,} bytes, far more than "
                              f"{n_expected:,} rows: expected the file written with "
                              "summary.json")
        with io.TextIOWrapper(_open_csv(csv_path, where), encoding="utf-8") as fh:
            header = [h.strip() for h in fh.readline().strip().split(",")]
            if not any(header):
                raise _bad(where, "timeseries.csv has no header row")
            if columns is not None and header != columns:
                extra = [h for h in header if h not in columns]
                miss = [c for c in columns if c not in header]
                what = (f"has a column {extra[0]!r} that summary.json does not list" if extra
                        else f"lacks the column {miss[0]!r}" if miss
                        else "has its columns in another order than summary.json")
                raise _bad(where, f"timeseries.csv {what}: expected the file written with it")
            miss = [c for c in COLUMNS if c not in header]
            if miss:
                raise _bad(where, f"timeseries.csv lacks the column {miss[0]!r}")
            unknown = [h for h in header if h not in ALL_COLUMNS]
            if unknown:
                raise _bad(where, f"timeseries.csv has an unknown column {unknown[0]!r}")
            if len(set(header)) != len(header):
                raise _bad(where, "timeseries.csv names a column twice")
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # "Empty input file" is checked below
                data = np.loadtxt(fh, delimiter=",", ndmin=2, dtype=float)
    except UnicodeDecodeError:
        raise _bad(where, "timeseries.csv is not UTF-8 text") from None
    except OSError as exc:
        raise _bad(where, f"cannot read timeseries.csv ({exc.strerror or exc})") from None
    except ValueError as exc:
        if isinstance(exc, ParameterError):
            raise
        raise _bad(where, f"timeseries.csv: {' '.join(str(exc).split())} (row 1 is the line "
                          "after the header)") from None
    if data.size == 0:
        raise _bad(where, "timeseries.csv has a header but no rows")
    if data.shape[1] != len(header):
        raise _bad(where, f"timeseries.csv has {data.shape[1]} values per row for "
                          f"{len(header)} columns")
    return header, data


def _check_values(where: str, header: list[str], data: np.ndarray, scenario: Any) -> None:
    bad = ~np.isfinite(data)
    for j, name in enumerate(header):
        if name in _MAY_BE_INFINITE:
            bad[:, j] = np.isnan(data[:, j])
    if bad.any():
        r, j = (int(k) for k in np.argwhere(bad)[0])
        raise _bad(where, f"timeseries.csv row {r + 1}, column {header[j]!r}: value "
                          f"{data[r, j]!r}: expected a finite number")
    t = data[:, header.index("time_s")]
    dt = np.diff(t)
    if dt.size and not (dt > 0).all():
        k = int(np.argmax(~(dt > 0)))
        raise _bad(where, f"timeseries.csv row {k + 2}: time_s = {t[k + 1]:.10g} s after "
                          f"{t[k]:.10g} s: expected strictly increasing time")
    t_exp = sample_times(scenario)
    if t.size != t_exp.size:
        raise _bad(where, f"timeseries.csv has {t.size} rows: expected {t_exp.size} (0 … "
                          f"{scenario.duration_s:g} s every {scenario.sample_interval_s:g} s, "
                          "as summary.json says)")
    tol = 1e-9 * max(1.0, scenario.duration_s) + 1e-6 * scenario.sample_interval_s
    err = np.abs(t - t_exp)
    if err.max() > tol:
        k = int(np.argmax(err > tol))
        raise _bad(where, f"timeseries.csv row {k + 1}: time_s = {t[k]:.10g} s: expected "
                          f"{t_exp[k]:.10g} s (the samples of summary.json)")
    ref = scenario.reference.sample(t)
    for name, key in (("car_position_ref_m", "position_m"), ("car_speed_ref_m_s", "speed_m_s")):
        if name in header:
            diff = np.abs(data[:, header.index(name)] - np.asarray(ref[key]))
            lim = _REFERENCE_CHECK[name] + 1e-9 * np.abs(np.asarray(ref[key]))
            if (diff > lim).any():
                k = int(np.argmax(diff > lim))
                value = data[k, header.index(name)]
                raise _bad(where, f"timeseries.csv row {k + 1}: {name} = {value:.10g} "
                                  f"differs from the reference of summary.json "
                                  f"({float(np.asarray(ref[key])[k]):.10g}): a time series of "
                                  "another run?")


def load_run(run_dir: str | Path, case: str | None = None) -> RunResult:
    """Read a run written by :meth:`RunResult.save` (or ``hoisttwin run``) back into a RunResult.

    The scenario is rebuilt from ``summary.json`` (parameters included), so derived objects
    such as the reference trajectory are available again. Everything listed in the module
    docstring is checked first.

    A case of a sweep dataset reads the same way: ``load_run("OUT/dataset", case="c0007")``,
    ``load_run("OUT", case="c0007")`` or ``load_run("OUT/dataset/case=c0007")``
    (:func:`hoisttwin.io.dataset.read_case`).

    Raises
    ------
    ParameterError
        If the folder does not hold a readable, consistent run (one line naming the folder,
        the file and what is wrong).
    """
    if case is not None or (Path(run_dir).name.startswith("case=")
                            and not (Path(run_dir) / "summary.json").exists()):
        from hoisttwin.io.dataset import read_case

        return read_case(run_dir, case)
    d = Path(run_dir)
    where = f"run folder {str(d)!r}"
    if not d.is_dir():
        what = "does not exist" if not d.exists() else "is not a folder"
        raise _bad(where, f"{what} (expected the output folder of 'hoisttwin run': "
                          "timeseries.csv + summary.json)")
    csv_path, json_path = d / "timeseries.csv", d / "summary.json"
    for p in (csv_path, json_path):
        if not os.path.lexists(p):
            raise _bad(where, f"missing {p.name} (expected the output of 'hoisttwin run')")
    summary = _read_summary(json_path, where)
    scenario = _scenario(summary, json_path, where)
    columns = _expected_columns(summary, where)
    sha, shape = _file_record(summary, where)
    n_expected = int(math.floor(scenario.duration_s / scenario.sample_interval_s + 1e-9)) + 2
    if n_expected > MAX_ROWS:
        raise _bad(where, f"summary.json describes {n_expected:,} samples: expected at most "
                          f"{MAX_ROWS:,}")
    if sha is not None and _sha256(csv_path, where) != sha:
        raise _bad(where, "timeseries.csv does not belong to summary.json (its SHA-256 "
                          "differs from the one recorded: changed, cut or replaced after it "
                          "was written)")
    header, data = _read_csv(csv_path, where, n_expected, columns)
    if shape is not None and list(data.shape) != shape:
        raise _bad(where, f"timeseries.csv has {data.shape[0]} rows × {data.shape[1]} "
                          f"columns: summary.json recorded {shape[0]} × {shape[1]}")
    _check_values(where, header, data, scenario)
    cols = {name: data[:, i].copy() for i, name in enumerate(header)}
    nan = np.full(data.shape[0], np.nan)
    energy = {k: nan for k in (*ENERGY_KEYS, "W_motor_gross", "E_mech")}
    wall = summary.get("wall_time_s")
    wall = float(wall) if isinstance(wall, (int, float)) and not isinstance(wall, bool) \
        and math.isfinite(wall) and wall >= 0 else 0.0
    solver = summary.get("solver") if isinstance(summary.get("solver"), dict) else {}
    model = summary.get("model") if isinstance(summary.get("model"), str) else "unknown"
    created = summary.get("created_utc") if isinstance(summary.get("created_utc"), str) else ""
    return RunResult(scenario=scenario, model=model, columns=cols, energy=energy,
                     solver=solver, wall_time_s=wall, created=created)


def check_run_folder(run_dir: str | Path) -> None:
    """Check a run folder as :func:`load_run` does, without keeping the result."""
    load_run(run_dir)

