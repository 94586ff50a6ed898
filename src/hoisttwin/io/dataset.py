"""Sweep folders: one Parquet dataset of every case's time series, the case table, the status log.

Layout of a sweep folder (``hoisttwin sweep --out OUT``, docs/sweeps.md)::

    OUT/sweep.json              the sweep definition (a rerun must match it)
    OUT/cases.jsonl             status log: one JSON line per finished or failed attempt
    OUT/cases.parquet, .csv     every case's inputs, status and key figures
    OUT/summary.json            definition, units, counts, wall times, workers
    OUT/dataset/case=c0000/part-0.parquet   one partition (folder) per finished case
    OUT/figures/*.png           (written by hoisttwin.viz.sweep_figures)

The dataset is Hive-partitioned by case id, so ``pyarrow.dataset.dataset(OUT / "dataset",
partitioning="hive")`` reads all cases at once with a ``case`` column. Each partition file
carries the units of its columns (field metadata ``unit``, and the whole map as JSON under the
schema metadata key ``hoisttwin_units``) and the run itself (scenario, parameters, solver; key
``hoisttwin_run``), so one partition reads back into a
:class:`~hoisttwin.plant.result.RunResult` on its own (:func:`read_case`, and
:func:`hoisttwin.io.runs.load_run` with ``case=``). Energy integrals are stored as extra
columns ``energy_<key>_J``.

Every partition is written into a hidden temporary folder and renamed into place, every table
via :func:`hoisttwin.files.write_atomic`, so an interrupted sweep leaves no half-written case.
Each partition carries the SHA-256 of its Parquet file, written with it (the hidden
``.part-0.parquet.sha256`` beside it, which dataset readers skip), and ``summary.json`` the
SHA-256 of both case tables: a resumed sweep re-runs a case whose partition fails its hash,
and :func:`read_case` and :func:`read_cases` refuse one. One sweep at a time writes into a
folder (:meth:`SweepFolder.lock`).
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import math
import os
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hoisttwin import interrupt
from hoisttwin.files import (
    OUTPUT_MARKER,
    OutputPathError,
    inside,
    is_empty_dir,
    is_marked_output,
    jsonable,
    open_input,
    read_input,
    write_atomic,
    write_marker,
)
from hoisttwin.params import HoistParams, ParameterError
from hoisttwin.plant.result import ALL_COLUMNS, ENERGY_KEYS, RunResult
from hoisttwin.plant.sampling import sample_times
from hoisttwin.plant.scenario import build_case
from hoisttwin.version import __version__

__all__ = ["DATASET_DIR", "PARTITION_FILE", "SweepFolder", "is_dataset_case", "case_dir",
           "write_partition", "partition_ok", "read_case", "read_dataset", "write_cases_table",
           "read_cases", "UNITS_KEY", "RUN_KEY", "ENERGY_COLUMNS", "partition_sha256",
           "file_sha256", "MAX_PARTITION_BYTES"]

#: Folder of the Parquet dataset inside a sweep folder.
DATASET_DIR = "dataset"
#: File name of the one Parquet file of a partition.
PARTITION_FILE = "part-0.parquet"
#: Schema-metadata key of the units map (JSON: column -> unit).
UNITS_KEY = "hoisttwin_units"
#: Schema-metadata key of the run description (JSON: model, scenario, parameters, solver ...).
RUN_KEY = "hoisttwin_run"
#: Schema-metadata key of the sweep definition in cases.parquet.
SWEEP_KEY = "hoisttwin_sweep"
#: Energy integral -> its dataset column.
ENERGY_COLUMNS = {k: f"energy_{k}_J" for k in (*ENERGY_KEYS, "W_motor_gross", "E_mech")}
_PREFIX = "case="
#: The hidden file beside a partition's Parquet file holding its SHA-256 (hex).
HASH_FILE = f".{PARTITION_FILE}.sha256"
#: Largest partition or case table opened, bytes (a 50 s case at 5 ms is ≈ 2 MB).
MAX_PARTITION_BYTES = 2_000_000_000
#: Largest ``sweep.json``/``summary.json``/``cases.jsonl`` read back, bytes.
MAX_JSON_BYTES = 50_000_000
MAX_STATUS_BYTES = 2_000_000_000


def file_sha256(path: str | Path, where: str) -> str:
    """SHA-256 (hex) of a regular file (:func:`hoisttwin.files.open_input`'s checks)."""
    h = hashlib.sha256()
    with open_input(path, where, max_bytes=MAX_PARTITION_BYTES,
                    expected="a file written by 'hoisttwin sweep'") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def partition_sha256(part_dir: str | Path) -> str | None:
    """The SHA-256 recorded with a partition when it was written (None: none recorded)."""
    f = Path(part_dir) / HASH_FILE
    if not os.path.lexists(f):
        return None
    try:
        text = read_input(f, str(f), max_bytes=200, expected="a SHA-256").decode("ascii")
    except (ParameterError, UnicodeDecodeError):
        return ""  # unreadable: fails any comparison
    return text.strip()


def _pa() -> Any:
    import pyarrow as pa
    import pyarrow.parquet  # noqa: F401  (registers pa.parquet)

    return pa


# --------------------------------------------------------------------------------------------
# Partitions (one finished case each)
# --------------------------------------------------------------------------------------------
def is_dataset_case(path: str | Path) -> bool:
    """True if ``path`` is one case of a sweep dataset (a ``case=ID`` folder with Parquet).

    Cheap (no pyarrow import): the CLI uses it to accept such folders as RUN_DIR.
    """
    p = Path(path)
    return p.name.startswith(_PREFIX) and p.is_dir() and any(p.glob("*.parquet"))


def case_dir(path: str | Path, case: str | None = None) -> Path:
    """The partition folder of a case.

    Parameters
    ----------
    path : str or Path
        A partition folder (``OUT/dataset/case=c0007``), a dataset folder (``OUT/dataset``) or a
        sweep folder (``OUT``); the latter two need ``case``.
    case : str, optional
        Case id, e.g. ``"c0007"`` (``"case=c0007"`` is accepted too).

    Raises
    ------
    ParameterError
        If no such case was written (naming the path and what was expected).
    """
    p = Path(path)
    if case is None:
        if p.name.startswith(_PREFIX):
            d = p
        else:
            raise ParameterError(f"dataset {str(p)!r}: give a case id (case='c0007') or a case "
                                 f"folder ({DATASET_DIR}/case=c0007)")
    else:
        cid = case[len(_PREFIX):] if case.startswith(_PREFIX) else case
        base = p / DATASET_DIR if (p / DATASET_DIR).is_dir() else p
        d = base / f"{_PREFIX}{cid}"
    if not d.is_dir() or not any(d.glob("*.parquet")):
        known = sorted(x.name[len(_PREFIX):] for x in d.parent.glob(f"{_PREFIX}*"))[:5]
        hint = f" (cases there: {', '.join(known)}{' …' if len(known) == 5 else ''})" \
            if known else ""
        raise ParameterError(f"dataset case {str(d)!r}: not found{hint}; expected a case "
                             "written by 'hoisttwin sweep'")
    return d


def write_partition(dataset_dir: str | Path, case_id: str, columns: Mapping[str, np.ndarray],
                    energy: Mapping[str, np.ndarray], run: Mapping[str, Any]) -> Path:
    """Write one case's time series as the partition ``case=<case_id>``, atomically.

    The file goes into a hidden temporary folder (ignored by dataset readers), which is then
    renamed to ``case=<case_id>``; an older partition of the same case is replaced.

    Parameters
    ----------
    columns : mapping
        Time series by name (:data:`hoisttwin.plant.result.ALL_COLUMNS`).
    energy : mapping
        Energy integrals at the samples, J (stored as :data:`ENERGY_COLUMNS`).
    run : mapping
        JSON-ready description (model, scenario, parameters, solver, wall time ...), stored
        under :data:`RUN_KEY`.
    """
    pa = _pa()
    root = Path(dataset_dir)
    root.mkdir(parents=True, exist_ok=True)
    names, arrays, fields, units = [], [], [], {}
    for name, values in columns.items():
        unit, desc = ALL_COLUMNS.get(name, ("", ""))
        names.append(name)
        arrays.append(np.asarray(values, dtype=np.float64))
        fields.append(pa.field(name, pa.float64(), metadata={"unit": unit,
                                                             "description": desc}))
        units[name] = unit
    for key, col in ENERGY_COLUMNS.items():
        if key in energy:
            names.append(col)
            arrays.append(np.asarray(energy[key], dtype=np.float64))
            fields.append(pa.field(col, pa.float64(), metadata={
                "unit": "J", "description": f"energy integral {key} at the sample times"}))
            units[col] = "J"
    meta = {UNITS_KEY: json.dumps(units), RUN_KEY: json.dumps(jsonable(dict(run))),
            "hoisttwin_tool": f"hoisttwin {__version__}"}
    schema = pa.schema(fields, metadata=meta)
    table = pa.Table.from_arrays([pa.array(a) for a in arrays], schema=schema)
    tmp = Path(tempfile.mkdtemp(prefix=f".{_PREFIX}{case_id}.", suffix=".tmp", dir=root))
    final = root / f"{_PREFIX}{case_id}"
    try:
        pa.parquet.write_table(table, tmp / PARTITION_FILE)
        # The hash goes into the stage with the file: a partition is never without it.
        digest = file_sha256(tmp / PARTITION_FILE, f"dataset case {case_id!r}")
        write_atomic(tmp / HASH_FILE, digest + "\n")
        _publish(tmp, is_dir=True)
        _publish(tmp / PARTITION_FILE)
        if final.exists():
            old = root / f".{_PREFIX}{case_id}.old-{os.getpid()}"
            os.replace(final, old)
            os.replace(tmp, final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


def _publish(path: Path, is_dir: bool = False) -> None:
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, (0o777 if is_dir else 0o666) & ~umask)


def partition_ok(dataset_dir: str | Path, case_id: str, rows: int | None = None,
                 sha256: str | None = None) -> bool:
    """True if the case's partition exists, matches its SHA-256 and its footer reads.

    The hash is ``sha256`` (the one the sweep's status log recorded) or else the one written
    beside the partition; a partition of an earlier version without either is checked by
    its footer only. ``rows``: the row count it must have.
    """
    pa = _pa()
    d = Path(dataset_dir) / f"{_PREFIX}{case_id}"
    f = d / PARTITION_FILE
    expected = sha256 or partition_sha256(d)
    try:
        if expected is not None and file_sha256(f, str(f)) != expected:
            return False
        with open_input(f, str(f), max_bytes=MAX_PARTITION_BYTES,
                        expected="a Parquet file") as fh:
            md = pa.parquet.read_metadata(fh)
    except Exception:  # noqa: BLE001 - any unreadable file is a damaged case
        return False
    return md.num_rows > 0 and (rows is None or md.num_rows == rows)


def read_case(path: str | Path, case: str | None = None) -> RunResult:
    """Read one case of a sweep dataset back into a :class:`~hoisttwin.plant.result.RunResult`.

    ``read_case("OUT/dataset", "c0007")``, ``read_case("OUT", "c0007")`` or
    ``read_case("OUT/dataset/case=c0007")``. The scenario is rebuilt from the partition's
    metadata (parameters included); energy integrals are restored from their columns.

    Raises
    ------
    ParameterError
        If the case does not exist or its file is unreadable.
    """
    pa = _pa()
    d = case_dir(path, case)
    f = d / PARTITION_FILE if os.path.lexists(d / PARTITION_FILE) \
        else sorted(d.glob("*.parquet"))[0]
    recorded = partition_sha256(d)
    if recorded is not None and file_sha256(f, f"dataset case {str(d)!r}: {f.name}") != recorded:
        raise ParameterError(f"dataset case {str(d)!r}: {f.name} fails its recorded SHA-256 "
                             "(changed, cut or replaced after the sweep wrote it; a rerun of "
                             "the sweep into its folder runs the case again)")
    try:
        with open_input(f, f"dataset case {str(d)!r}: {f.name}", max_bytes=MAX_PARTITION_BYTES,
                        expected="a Parquet file written by 'hoisttwin sweep'") as fh:
            table = pa.parquet.read_table(fh)
        meta = table.schema.metadata or {}
        run = json.loads(meta[RUN_KEY.encode()].decode("utf-8"))
        scenario = _scenario(run)
    except (OSError, KeyError, ValueError, pa.ArrowException) as exc:
        raise ParameterError(f"dataset case {str(d)!r}: unreadable ({exc})") from None
    energy_cols = {v: k for k, v in ENERGY_COLUMNS.items()}
    cols: dict[str, np.ndarray] = {}
    energy: dict[str, np.ndarray] = {}
    for name in table.column_names:
        values = table.column(name).to_numpy()
        if name in energy_cols:
            energy[energy_cols[name]] = values
        elif name in ALL_COLUMNS:
            cols[name] = values
    _check_case(d, run, scenario, cols)
    nan = np.full(table.num_rows, np.nan)
    for k in (*ENERGY_KEYS, "W_motor_gross", "E_mech"):
        energy.setdefault(k, nan)
    return RunResult(scenario=scenario, model=run.get("model", "unknown"), columns=cols,
                     energy=energy, solver=run.get("solver", {}),
                     wall_time_s=float(run.get("wall_time_s") or 0.0),
                     created=run.get("created_utc", ""))


def _check_case(d: Path, run: Mapping[str, Any], scenario: Any,
                cols: Mapping[str, np.ndarray]) -> None:
    """The partition belongs to its folder and its own description (else ParameterError)."""
    where = f"dataset case {str(d)!r}"
    cid = run.get("case_id")
    if cid is not None and d.name != f"{_PREFIX}{cid}":
        raise ParameterError(f"{where}: holds case {cid!r} (moved or renamed folder)")
    missing = [c for c in ("time_s", "car_position_ref_m") if c not in cols]
    if missing:
        raise ParameterError(f"{where}: missing column {missing[0]}")
    t = cols["time_s"]
    expected = sample_times(scenario)
    if t.shape != expected.shape or not np.allclose(t, expected, rtol=0.0, atol=1e-12):
        raise ParameterError(f"{where}: time_s is not 0 … {scenario.duration_s:g} s in steps "
                             f"of {scenario.sample_interval_s:g} s")
    ref = scenario.reference.sample(t)["position_m"]
    if not np.allclose(cols["car_position_ref_m"], ref, rtol=0.0, atol=1e-9):
        raise ParameterError(f"{where}: its reference does not match its scenario (a time "
                             "series of another case or profile)")


def _scenario(run: Mapping[str, Any]) -> Any:
    sc = run["scenario"]
    params = HoistParams.from_dict(run["parameters"], source=sc.get("params_source", "dataset"))
    return build_case(load_kg=sc["load_kg"] if sc.get("case") is None else None,
                      case=sc.get("case"), params=params, profile=sc["profile"],
                      start=sc["start"], duration_s=sc["duration_s"],
                      balance_torque_error_N_m=sc["balance_torque_error_N_m"],
                      sample_interval_s=sc["sample_interval_s"],
                      coupling=sc.get("coupling", "noslip"))


def read_dataset(path: str | Path, columns: Sequence[str] | None = None,
                 cases: Iterable[str] | None = None) -> Any:
    """All (or some) cases' time series as one ``pyarrow.Table`` with a ``case`` column.

    Parameters
    ----------
    path : str or Path
        The dataset folder (``OUT/dataset``) or the sweep folder (``OUT``).
    columns : sequence of str, optional
        Columns to read (``case`` is always added).
    cases : iterable of str, optional
        Case ids to read (all by default).
    """
    pa = _pa()
    import pyarrow.dataset as ds

    p = Path(path)
    root = p / DATASET_DIR if (p / DATASET_DIR).is_dir() else p
    first = ds.dataset(root, format="parquet", partitioning="hive")
    # Cases may differ in columns (the slip coupling adds some): read with the union.
    schema = pa.unify_schemas([fr.physical_schema for fr in first.get_fragments()]
                              + [pa.schema([pa.field("case", pa.string())])])
    units: dict[str, str] = {}
    for fr in first.get_fragments():
        units.update(json.loads((fr.physical_schema.metadata or {}).get(UNITS_KEY.encode(),
                                                                          b"{}")))
    units["case"] = ""
    schema = schema.with_metadata({UNITS_KEY: json.dumps(units)})
    data = ds.dataset(root, format="parquet", partitioning=ds.partitioning(
        pa.schema([pa.field("case", pa.string())]), flavor="hive"), schema=schema)
    flt = None
    if cases is not None:
        flt = ds.field("case").isin(list(cases))
    cols = None if columns is None else ["case", *[c for c in columns if c != "case"]]
    return data.to_table(columns=cols, filter=flt)


# --------------------------------------------------------------------------------------------
# The case table
# --------------------------------------------------------------------------------------------
def _csv_cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool | np.bool_):
        return "true" if v else "false"
    if isinstance(v, float | np.floating):
        return "" if not math.isfinite(float(v)) else repr(float(v))
    return str(v)


def write_cases_table(out_dir: str | Path, rows: Sequence[Mapping[str, Any]],
                      units: Mapping[str, str], definition: Mapping[str, Any]
                      ) -> dict[str, Path]:
    """Write ``cases.parquet`` and ``cases.csv`` (one row per case, atomically each).

    Columns are the union of the rows' keys in first-seen order; a missing value is null
    (empty in the CSV). Units go into the Parquet field metadata, the schema metadata
    (:data:`UNITS_KEY`, with the sweep definition under ``hoisttwin_sweep``) and
    ``summary.json``.
    """
    pa = _pa()
    out = Path(out_dir)
    names: list[str] = []
    for r in rows:
        names.extend(k for k in r if k not in names)
    arrays, fields = [], []
    for n in names:
        vals = [r.get(n) for r in rows]
        kind = _kind(vals)
        if kind == "float":
            arr = pa.array([None if v is None else float(v) for v in vals], pa.float64())
        elif kind == "bool":
            arr = pa.array([None if v is None else bool(v) for v in vals], pa.bool_())
        elif kind == "int":
            arr = pa.array(vals, pa.int64())
        else:
            arr = pa.array([None if v is None else str(v) for v in vals], pa.string())
        arrays.append(arr)
        fields.append(pa.field(n, arr.type, metadata={"unit": units.get(n, "")}))
    meta = {UNITS_KEY: json.dumps({n: units.get(n, "") for n in names}),
            SWEEP_KEY: json.dumps(jsonable(dict(definition)))}
    table = pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=meta))
    buf = io.BytesIO()
    pa.parquet.write_table(table, buf)
    pq_path, csv_path = out / "cases.parquet", out / "cases.csv"
    write_atomic(pq_path, buf.getvalue(), binary=True)
    text = io.StringIO()
    w = csv.writer(text, lineterminator="\n")
    w.writerow(names)
    for r in rows:
        w.writerow([_csv_cell(r.get(n)) for n in names])
    raw_csv = text.getvalue().encode("utf-8")
    write_atomic(csv_path, raw_csv, binary=True)
    return {"cases_parquet": pq_path, "cases_csv": csv_path,
            "sha256": {"cases_parquet": hashlib.sha256(buf.getvalue()).hexdigest(),
                       "cases_csv": hashlib.sha256(raw_csv).hexdigest()}}


def _kind(values: Sequence[Any]) -> str:
    present = [v for v in values if v is not None]
    if not present:
        return "float"
    if all(isinstance(v, bool | np.bool_) for v in present):
        return "bool"
    if all(isinstance(v, int | np.integer) and not isinstance(v, bool) for v in present):
        return "int"
    if all(isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool)
           for v in present):
        return "float"
    return "str"


def read_cases(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Read ``cases.parquet`` of a sweep folder: columns as numpy arrays, and their units.

    Numbers come back as float arrays (null → NaN), text and flags as object arrays.
    """
    pa = _pa()
    p = Path(path)
    f = p / "cases.parquet" if p.is_dir() else p
    where = f"cases table {str(f)!r}"
    recorded = _recorded_table_hash(f.parent, "cases_parquet")
    if recorded is not None and file_sha256(f, where) != recorded:
        raise ParameterError(f"{where}: fails the SHA-256 summary.json recorded (changed or "
                             "replaced after the sweep wrote it; rerun the sweep into its "
                             "folder to write it again)")
    try:
        with open_input(f, where, max_bytes=MAX_PARTITION_BYTES,
                        expected="the case table written by 'hoisttwin sweep'") as fh:
            table = pa.parquet.read_table(fh)
    except (OSError, pa.ArrowException) as exc:
        raise ParameterError(f"cases table {str(f)!r}: unreadable ({exc})") from None
    units = json.loads((table.schema.metadata or {}).get(UNITS_KEY.encode(), b"{}"))
    cols: dict[str, np.ndarray] = {}
    for name in table.column_names:
        col = table.column(name)
        if pa.types.is_floating(col.type) or pa.types.is_integer(col.type):
            cols[name] = np.asarray(col.to_numpy(zero_copy_only=False), dtype=float)
        else:
            cols[name] = np.asarray(col.to_pylist(), dtype=object)
    return cols, units


def _recorded_table_hash(root: Path, key: str) -> str | None:
    """The SHA-256 of a case table that the sweep folder's ``summary.json`` recorded."""
    f = root / "summary.json"
    if not os.path.lexists(f):
        return None
    try:
        summary = json.loads(read_input(f, str(f), max_bytes=MAX_JSON_BYTES,
                                        expected="the summary of a sweep").decode("utf-8"))
    except (ParameterError, ValueError, RecursionError):
        return None  # summary.json's own readers say what is wrong with it
    sha = (summary.get("files") or {}).get(f"{key}_sha256") if isinstance(summary, dict) \
        else None
    return sha if isinstance(sha, str) else None


# --------------------------------------------------------------------------------------------
# The sweep folder: definition, status log, tables
# --------------------------------------------------------------------------------------------
#: Sweep folders whose lock this process holds (real path -> depth): the lock is re-entrant.
_HELD: dict[str, int] = {}


class SweepFolder:
    """The files of one sweep folder (see the module docstring for the layout)."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.dataset = self.root / DATASET_DIR
        self.definition_file = self.root / "sweep.json"
        self.status_file = self.root / "cases.jsonl"
        self.summary_file = self.root / "summary.json"
        self.figures = self.root / "figures"

    #: Files and folders a sweep writes (``--overwrite`` removes these and nothing else).
    OWNED = ("sweep.json", "cases.jsonl", "cases.parquet", "cases.csv", "summary.json",
             DATASET_DIR, "figures")

    #: The lock file (``flock``; the kernel releases it when its sweep ends, killed or not;
    #: a sweep that ends removes it).
    LOCK = ".sweep.lock"

    def _bad(self, what: str) -> OutputPathError:
        return OutputPathError(f"--out {str(self.root)!r}: {what}")

    def is_sweep(self) -> bool:
        """Whether the folder is a sweep folder (it holds a sweep's ``sweep.json``)."""
        try:
            body = json.loads(read_input(self.definition_file, "sweep.json",
                                         max_bytes=MAX_JSON_BYTES,
                                         expected="a sweep definition").decode("utf-8"))
        except (ParameterError, ValueError, RecursionError):
            return False
        return isinstance(body, dict) and str(body.get("tool", "")).startswith("hoisttwin") \
            and isinstance(body.get("definition"), dict)

    def check_output(self, inputs: Iterable[str | Path | None] = ()) -> None:
        """Refuse an ``--out`` a sweep may not write into (before anything is written).

        It must be new, empty or a sweep folder — not a run folder, a report or the user's own
        files (a sweep writes ``summary.json``, ``dataset/`` and ``figures/`` in place) — and
        no input (``--params``, a scheduler file) may be inside it.
        """
        from hoisttwin.files import check_name_lengths

        check_name_lengths(self.root, "--out")
        for i in inputs:
            if i is not None and str(i) and inside(i, self.root):
                raise self._bad(f"the input {str(i)!r} is inside it: choose an output "
                                "outside the inputs")
        if not os.path.lexists(self.root):
            return
        if not self.root.is_dir():
            raise self._bad("exists and is not a folder: expected a sweep folder")
        # What a sweep killed at its very start leaves is not the user's: the lock, the mark,
        # an empty dataset folder.
        names = sorted(n for n in os.listdir(self.root) if n not in (self.LOCK, OUTPUT_MARKER)
                       and not (n == DATASET_DIR and is_empty_dir(self.dataset)))
        if names and not self.is_sweep():
            shown = ", ".join(repr(n) for n in names[:3]) + (" …" if len(names) > 3 else "")
            raise self._bad(f"holds files that a sweep did not write ({shown}; no sweep.json): "
                            "refusing to write into it; choose a new or an empty folder")

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the folder's lock while a sweep writes into it (refused if another holds it).

        Raises
        ------
        OutputPathError
            Another sweep is writing into the folder (its process id is named).
        """
        key = os.path.realpath(self.root)
        if _HELD.get(key):  # this process holds it already (the CLI around run_sweep)
            _HELD[key] += 1
            try:
                yield
            finally:
                _HELD[key] -= 1
            return
        created = not os.path.lexists(self.root)
        self.root.mkdir(parents=True, exist_ok=True)
        path = self.root / self.LOCK
        fd = self._acquire(path)
        try:
            _HELD[key] = 1
            try:
                with interrupt.at_hard_stop(lambda: path.unlink(missing_ok=True)):
                    yield
            finally:
                _HELD.pop(key, None)
                # Removed while still held, so a finished sweep leaves no lock file. A sweep
                # that opened this file before the unlink finds, once it holds it, that the
                # name no longer leads to it, and takes the lock anew (_acquire).
                with contextlib.suppress(OSError):
                    path.unlink()
        finally:
            # A folder this call made and nothing was written into (the sweep was refused,
            # e.g. its scheduler unreachable): removed again, so a refusal leaves nothing.
            if created and not os.listdir(self.root):
                with contextlib.suppress(OSError):
                    self.root.rmdir()
            os.close(fd)  # releases the lock

    def _acquire(self, path: Path) -> int:
        """Open and ``flock`` the lock file at ``path`` (refused if another sweep holds it);
        its descriptor, holding the lock."""
        import fcntl

        for _ in range(100):  # each retry means another sweep ended just now: bounded
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NONBLOCK | os.O_CLOEXEC, 0o666)
            try:
                if not stat.S_ISREG(os.fstat(fd).st_mode):
                    raise self._bad(f"{self.LOCK} is not a regular file: remove it")
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    holder = os.pread(fd, 64, 0).decode("ascii", "replace").strip() or "?"
                    raise self._bad(f"another sweep (process {holder}) is writing into it: "
                                    "wait for it to finish, or choose another --out") from None
                try:
                    same = os.path.samestat(os.stat(path), os.fstat(fd))
                except FileNotFoundError:
                    same = False
                if same:
                    os.ftruncate(fd, 0)
                    os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
                    return fd
            except BaseException:
                os.close(fd)
                raise
            os.close(fd)  # the sweep that held it removed it as it ended: open the new one
        raise self._bad(f"{self.LOCK} keeps being replaced: another program is using it")

    def remove_stale_stages(self) -> list[str]:
        """Remove the hidden stage folders of partitions a killed sweep left (names)."""
        gone = []
        if not self.dataset.is_dir():
            return gone
        with os.scandir(self.dataset) as entries:
            stages = list(entries)
        for e in stages:
            if e.name.startswith(f".{_PREFIX}") and (e.name.endswith(".tmp")
                                                      or ".old-" in e.name):
                if e.is_dir(follow_symlinks=False):
                    shutil.rmtree(e.path, ignore_errors=True)
                else:
                    os.unlink(e.path)
                gone.append(e.name)
        return sorted(gone)

    def stored_definition(self) -> dict[str, Any] | None:
        """The definition of the sweep already in this folder, or None."""
        if not os.path.lexists(self.definition_file):
            return None
        try:
            raw = read_input(self.definition_file, "sweep.json", max_bytes=MAX_JSON_BYTES,
                             expected="a sweep definition")
            return json.loads(raw.decode("utf-8"))["definition"]
        except (ParameterError, KeyError, TypeError, ValueError, RecursionError):
            raise ParameterError(f"--out {str(self.root)!r}: unreadable sweep.json (use "
                                 "--overwrite to start the sweep afresh)") from None

    def clear(self) -> None:
        """Remove what an earlier sweep wrote here (only the files a sweep owns)."""
        for name in (*self.OWNED, OUTPUT_MARKER):
            p = self.root / name
            if p.is_dir():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()

    def start(self, definition: Mapping[str, Any]) -> None:
        """Create the folder and write the definition (kept if it is already there)."""
        self.root.mkdir(parents=True, exist_ok=True)
        self.dataset.mkdir(exist_ok=True)
        if not is_marked_output(self.root):
            write_marker(self.root, "hoisttwin sweep")
        if not self.definition_file.is_file():
            body = {"tool": f"hoisttwin {__version__}", "definition": jsonable(dict(definition))}
            write_atomic(self.definition_file, lambda fh: json.dump(body, fh, indent=2))

    def statuses(self) -> dict[str, dict[str, Any]]:
        """Last status record per case id from ``cases.jsonl`` (unreadable lines skipped)."""
        out: dict[str, dict[str, Any]] = {}
        if not os.path.lexists(self.status_file):
            return out
        raw = open_input(self.status_file, f"--out {str(self.root)!r}: cases.jsonl",
                         max_bytes=MAX_STATUS_BYTES, expected="the status log of a sweep")
        with io.TextIOWrapper(raw, encoding="utf-8", errors="replace") as fh:
            for line in fh:
                try:
                    rec = json.loads(line)
                except ValueError:
                    continue  # a line cut by a crash: that case runs again
                if isinstance(rec, dict) and "case_id" in rec:
                    out[rec["case_id"]] = rec
        return out

    def record(self, rec: Mapping[str, Any]) -> None:
        """Append one status record (one line, flushed and synced)."""
        line = json.dumps(jsonable(dict(rec)), allow_nan=False) + "\n"
        with open(self.status_file, "a", encoding="utf-8") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())

    def read_summary(self) -> dict[str, Any]:
        """``summary.json`` of the sweep (a regular file of bounded size, a JSON object).

        Raises
        ------
        ParameterError
            Missing, not a regular file, too large, not JSON or not an object.
        """
        where = f"sweep folder {str(self.root)!r}: summary.json"
        raw = read_input(self.summary_file, where, max_bytes=MAX_JSON_BYTES,
                         expected="the summary written by 'hoisttwin sweep'")
        try:
            summary = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError):
            raise ParameterError(f"{where}: not JSON: expected the summary written by "
                                 "'hoisttwin sweep'") from None
        if not isinstance(summary, dict):
            raise ParameterError(f"{where}: not a JSON object: expected the summary written "
                                 "by 'hoisttwin sweep'")
        return summary

    def write_summary(self, summary: Mapping[str, Any]) -> Path:
        """Write ``summary.json`` atomically."""
        write_atomic(self.summary_file,
                     lambda fh: json.dump(jsonable(dict(summary)), fh, indent=2))
        return self.summary_file
