"""hoisttwin sweep: grid and sample, equality with single runs, the dataset, resuming, Dask."""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin.analysis.sweep import (
    MAX_CASES,
    Axis,
    ProgressLine,
    build_sweep,
    case_figures,
    parse_range,
    run_sweep,
)
from hoisttwin.cli import main
from hoisttwin.io.dataset import read_case, read_cases, read_dataset
from hoisttwin.io.runs import load_run
from hoisttwin.params import ParameterError
from hoisttwin.plant.result import COLUMNS

#: The small sweep most tests share: 3 loads, 2 s each (the first trip starts at 1.75 s).
LOADS = (0.0, 1385.0, 3)
DURATION = 2.0
#: Columns of the case table that are timings or placement, not results.
TIMING = ("wall_s", "sim_wall_s")


def small_sweep(**kw):
    return build_sweep(Axis("load_kg", *LOADS), duration_s=kw.pop("duration_s", DURATION), **kw)


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """The small analytic sweep, run once in this process (workers=1)."""
    out = tmp_path_factory.mktemp("sweep") / "s"
    sw = small_sweep()
    summary = run_sweep(sw, out, workers=1)
    return sw, out, summary


def same_table(a: Path, b: Path) -> None:
    """The case tables of two sweep folders are equal (values, nulls, types, units)."""
    import pyarrow.parquet as pq

    ta = pq.read_table(a / "cases.parquet").drop_columns(list(TIMING))
    tb = pq.read_table(b / "cases.parquet").drop_columns(list(TIMING))
    assert ta.column_names == tb.column_names
    for k in ta.column_names:
        assert ta.column(k).equals(tb.column(k)), k
    assert ta.equals(tb, check_metadata=True)
    assert (a / "cases.csv").read_text().splitlines()[0] == \
        (b / "cases.csv").read_text().splitlines()[0]


# ---------------------------------------------------------------------------------------------
# Grid, sample, definition
# ---------------------------------------------------------------------------------------------
def test_grid_is_the_cartesian_product_loads_fastest():
    sw = build_sweep(Axis("load_kg", 0, 1385, 64),
                     [Axis("rope.youngs_modulus_Pa", 1.8e11, 2.2e11, 5)],
                     scenarios=("thesis", "static"), duration_s=1)
    assert len(sw.cases) == 64 * 5 * 2
    assert sw.cases[0]["case_id"] == "c0000" and sw.cases[-1]["case_id"] == "c0639"
    loads = [c["load_kg"] for c in sw.cases[:64]]
    assert loads == list(np.linspace(0, 1385, 64))
    assert {c["rope.youngs_modulus_Pa"] for c in sw.cases[:64]} == {1.8e11}
    assert sorted({c["rope.youngs_modulus_Pa"] for c in sw.cases}) == \
        list(np.linspace(1.8e11, 2.2e11, 5))
    assert [c["scenario"] for c in sw.cases[::320]] == ["thesis", "static"]
    assert sw.varied == ["load_kg", "rope.youngs_modulus_Pa", "scenario"]
    # The scenario of a case is what 'hoisttwin run' builds for the same inputs.
    c = sw.cases[321]
    sc = sw.scenario(c)
    ref = ht.build_case(load_kg=c["load_kg"], profile="static", duration_s=1,
                        overrides={"rope.youngs_modulus_Pa": c["rope.youngs_modulus_Pa"]})
    assert sc == ref


def test_random_sample_is_uniform_in_range_and_reproducible():
    kw = dict(sample=50, seed=7, duration_s=1)
    axes = [Axis("rope.youngs_modulus_Pa", 1.8e11, 2.2e11)]
    a = build_sweep(Axis("load_kg", 100, 900), axes, **kw)
    b = build_sweep(Axis("load_kg", 100, 900), axes, **kw)
    c = build_sweep(Axis("load_kg", 100, 900), axes, **{**kw, "seed": 8})
    assert len(a.cases) == 50
    assert a.cases == b.cases
    assert a.cases != c.cases
    loads = np.array([x["load_kg"] for x in a.cases])
    e = np.array([x["rope.youngs_modulus_Pa"] for x in a.cases])
    assert loads.min() >= 100 and loads.max() <= 900 and np.ptp(loads) > 400
    assert e.min() >= 1.8e11 and e.max() <= 2.2e11
    assert a.definition()["sample"] == 50 and a.definition()["seed"] == 7


@pytest.mark.parametrize("text,expected", [
    ("0:1385:64", (0.0, 1385.0, 64)), ("500", (500.0, 500.0, 1)), ("1e2:2e2:3", (100, 200, 3)),
    ("7:7:1", (7.0, 7.0, 1)),
])
def test_parse_range(text, expected):
    a = parse_range("--loads", text)
    assert (a.low, a.high, a.count) == expected
    assert len(a.grid()) == expected[2]


@pytest.mark.parametrize("text,words", [
    ("5:1:0", ["--loads '5:1:0'", "A ≤ B"]), ("1:5:0", ["N ≥ 1"]), ("a:b:3", ["A:B:N"]),
    ("0:1385", ["A:B:N"]), ("1:2:1.5", ["A:B:N"]), ("1:2:1", ["N = 1 needs A = B"]),
    ("nan:1:2", ["finite"]), ("1:2:3:4", ["A:B:N"]),
])
def test_parse_range_refuses(text, words):
    with pytest.raises(ParameterError) as exc:
        parse_range("--loads", text)
    for w in words:
        assert w in str(exc.value)


def test_build_sweep_refuses_bad_definitions():
    with pytest.raises(ParameterError, match="unknown machine-file key"):
        build_sweep(500, [Axis("rope.stiffness", 1, 2, 2)])
    with pytest.raises(ParameterError, match="also fixed by --set"):
        build_sweep(500, [Axis("rope.youngs_modulus_Pa", 1e11, 2e11, 2)],
                    overrides={"rope.youngs_modulus_Pa": 2e11})
    with pytest.raises(ParameterError, match="1385 kg"):
        build_sweep(Axis("load_kg", 0, 2000, 3))
    with pytest.raises(ParameterError, match="coupling"):
        build_sweep(500, couplings=("sticky",))
    with pytest.raises(ParameterError, match="duration_s"):
        build_sweep(500, duration_s=-1)
    with pytest.raises(ParameterError, match=f"at most {MAX_CASES}"):
        build_sweep(Axis("load_kg", 0, 1000, 1000), [Axis("rope.youngs_modulus_Pa", 1e11,
                                                          2e11, 1000)])


# ---------------------------------------------------------------------------------------------
# A small analytic sweep: equal to single runs, the dataset, the table
# ---------------------------------------------------------------------------------------------
def test_sweep_time_series_equal_single_runs(swept, tmp_path, capsys):
    sw, out, summary = swept
    assert summary["counts"]["done"] == 3 and summary["counts"]["failed"] == 0
    worst = 0.0
    for c in sw.cases:
        ref = ht.simulate(ht.build_case(load_kg=c["load_kg"], duration_s=DURATION))
        got = load_run(out / "dataset", case=c["case_id"])
        assert got.model == "analytic" and got.scenario == ref.scenario
        assert list(got.columns) == list(COLUMNS)
        for k in ref.columns:
            assert np.array_equal(got[k], ref[k]), k  # bit-identical
        worst = max(worst, float(np.max(np.abs(got["car_position_m"] - ref["car_position_m"]))))
        for k in ("W_motor", "E_mech"):
            assert np.array_equal(got.energy[k], ref.energy[k])
        assert got.summary()["energy_balance"]["computed"]
    assert worst <= 1e-9
    # ... and the folder 'hoisttwin run' writes for the same case (its CSV has 10 digits).
    assert main(["run", "--load", "692.5", "--duration", str(DURATION), "--quiet", "--out",
                 str(tmp_path / "run")]) == 0
    run = load_run(tmp_path / "run")
    got = load_run(out, case="c0001")
    assert float(np.max(np.abs(got["car_position_m"] - run["car_position_m"]))) <= 1e-9


def test_dataset_is_one_partitioned_parquet_with_units(swept):
    sw, out, _ = swept
    assert sorted(p.name for p in (out / "dataset").iterdir()) == \
        ["case=c0000", "case=c0001", "case=c0002"]
    t = read_dataset(out, columns=["time_s", "car_position_m"])
    assert t.num_rows == 3 * 401
    assert sorted(set(t.column("case").to_pylist())) == ["c0000", "c0001", "c0002"]
    assert t.schema.field("car_position_m").metadata[b"unit"] == b"m"
    units = json.loads(t.schema.metadata[b"hoisttwin_units"])
    assert units["rope_tension_car_N"] == "N" and units["energy_W_motor_J"] == "J"
    one = read_dataset(out / "dataset", cases=["c0001"])
    assert one.num_rows == 401 and "rope_tension_cw_N" in one.column_names
    # load_run takes a case folder, a dataset + case, or the sweep folder + case.
    a = load_run(out / "dataset" / "case=c0001")
    b = read_case(out, "c0001")
    assert np.array_equal(a["rope_tension_cw_N"], b["rope_tension_cw_N"])
    with pytest.raises(ParameterError, match="not found"):
        load_run(out / "dataset", case="c0099")


def test_case_table_has_inputs_key_figures_and_units(swept):
    sw, out, summary = swept
    cols, units = read_cases(out)
    assert list(cols["case_id"]) == ["c0000", "c0001", "c0002"]
    assert list(cols["load_kg"]) == [0.0, 692.5, 1385.0]
    assert units["load_kg"] == "kg" and units["car_position_error_min_m"] == "m"
    assert units["rope_tension_cw_max_N"] == "N" and units["traction_min_margin"] == "-"
    assert units["trip1_max_jerk_m_s3"] == "m/s^3"
    ref = case_figures(ht.simulate(ht.build_case(load_kg=692.5, duration_s=DURATION)))
    for k, v in ref.items():
        got = cols[k][1]
        assert (got == v) or (np.isnan(v) and np.isnan(got)) or (bool(got) == v), k
    # The CSV holds the same table.
    header = (out / "cases.csv").read_text().splitlines()[0].split(",")
    assert header == list(cols)
    assert summary["units"]["cases"]["load_kg"] == "kg"
    assert summary["units"]["timeseries"]["car_position_m"] == "m"
    assert summary["workers"] == {"kind": "serial", "count": 1, "scheduler": None}
    assert summary["per_case_wall_s"]["mean"] > 0


def test_two_local_processes_give_the_same_table(swept, tmp_path):
    _, out, _ = swept
    s = run_sweep(small_sweep(), tmp_path / "p", workers=2)
    assert s["workers"]["kind"] == "processes" and s["workers"]["count"] == 2
    same_table(out, tmp_path / "p")


# ---------------------------------------------------------------------------------------------
# Resuming
# ---------------------------------------------------------------------------------------------
def test_rerun_recomputes_only_missing_or_damaged_cases(swept, tmp_path):
    _, out, _ = swept
    d = tmp_path / "s"
    shutil.copytree(out, d)
    shutil.rmtree(d / "dataset" / "case=c0000")
    part = d / "dataset" / "case=c0002" / "part-0.parquet"
    part.write_bytes(part.read_bytes()[:200])  # cut short
    again = []
    s = run_sweep(small_sweep(), d, workers=1, on_case=again.append)
    assert sorted(r["case_id"] for r in again) == ["c0000", "c0002"]
    assert s["counts"]["skipped_already_done"] == 1 and s["counts"]["done"] == 3
    same_table(out, d)
    again.clear()
    run_sweep(small_sweep(), d, workers=1, on_case=again.append)
    assert again == []  # nothing left


def test_a_failing_case_is_recorded_and_retried(tmp_path):
    sw = build_sweep(500.0, [Axis("rope.damping_per_stiffness_s", -1e-4, 1e-4, 3)],
                     duration_s=1.0)
    s = run_sweep(sw, tmp_path / "f", workers=1)
    assert s["counts"] == {"cases": 3, "done": 2, "failed": 1, "pending": 0, "ran_this_time": 3,
                           "failed_this_time": 1, "skipped_already_done": 0}
    (fail,) = s["failures"]
    assert fail["case_id"] == "c0000"
    assert "rope.damping_per_stiffness_s = -0.0001" in fail["error"]
    cols, _ = read_cases(tmp_path / "f")
    assert list(cols["status"]) == ["failed", "done", "done"]
    assert np.isnan(cols["car_position_error_min_m"][0])
    assert not (tmp_path / "f" / "dataset" / "case=c0000").exists()
    again = []
    run_sweep(sw, tmp_path / "f", workers=1, on_case=again.append)
    assert [r["case_id"] for r in again] == ["c0000"]  # only the failed case is retried


def test_rerun_of_another_definition_is_refused_unless_overwrite(swept, tmp_path):
    _, out, _ = swept
    d = tmp_path / "s"
    shutil.copytree(out, d)
    before = sorted(p.name for p in d.rglob("*"))
    with pytest.raises(ParameterError, match=r"differs in: .*duration_s.*--overwrite"):
        run_sweep(small_sweep(duration_s=1.0), d, workers=1)
    assert sorted(p.name for p in d.rglob("*")) == before
    s = run_sweep(small_sweep(duration_s=1.0), d, workers=1, overwrite=True)
    assert s["counts"]["ran_this_time"] == 3
    assert read_case(d, "c0000").time_s[-1] == 1.0


def test_progress_line_counts_and_eta():
    buf = io.StringIO()
    bar = ProgressLine(4, skipped=1, stream=buf, log_interval_s=0.0)
    bar.update(True)
    bar.update(False)
    bar.show(final=True)
    last = buf.getvalue().strip().splitlines()[-1]
    assert last.startswith("sweep: 3/4 cases (1 failed, 1 already done)")
    assert "elapsed" in last and "ETA" in last


# ---------------------------------------------------------------------------------------------
# Dask distributed
# ---------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_table(swept, tmp_path):
    distributed = pytest.importorskip("distributed")
    _, out, _ = swept
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        s = run_sweep(small_sweep(), tmp_path / "d", scheduler=cluster.scheduler_address)
    assert s["workers"]["kind"] == "dask" and s["workers"]["count"] == 2
    assert s["counts"]["done"] == 3
    same_table(out, tmp_path / "d")
    for c in ("c0000", "c0002"):
        a, b = read_case(out, c), read_case(tmp_path / "d", c)
        for k in a.columns:
            assert np.array_equal(a[k], b[k]), k


def test_unreachable_scheduler_is_one_error_nothing_written(tmp_path):
    pytest.importorskip("distributed")
    with pytest.raises(ParameterError, match="--scheduler .*cannot connect"):
        run_sweep(small_sweep(), tmp_path / "x", scheduler="tcp://127.0.0.1:9",
                  scheduler_timeout_s=0.5)
    assert not (tmp_path / "x").exists()


# ---------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_cli_sweep_end_to_end_with_figures(tmp_path, capsys):
    out = tmp_path / "cli"
    args = ["sweep", "--loads", "0:1385:2", "--vary", "rope.youngs_modulus_Pa=1.8e11:2.2e11:2",
            "--duration", "1", "--workers", "1", "--out", str(out), "--quiet"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "4 cases, 4 done, 0 failed" in text and "3 figures" in text
    figs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert figs == ["map_load_kg__rope.youngs_modulus_Pa.png", "vs_load_kg.png",
                    "vs_rope.youngs_modulus_Pa.png"]
    assert all((out / "figures" / f).stat().st_size > 10_000 for f in figs)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["varied"] == ["load_kg", "rope.youngs_modulus_Pa"]
    assert len(summary["files"]["figures"]) == 3
    # A rerun has nothing left to do.
    assert main(args) == 0
    assert "nothing left to run; 4 already done" in capsys.readouterr().out
    # A dataset case is a RUN_DIR for the commands that read runs.
    r = load_run(out / "dataset" / "case=c0003")
    assert r.scenario.params.rope.youngs_modulus_Pa == 2.2e11 and r.scenario.load_kg == 1385


def test_cli_sweep_exit_1_when_a_case_failed(tmp_path, capsys):
    out = tmp_path / "f"
    rc = main(["sweep", "--loads", "500", "--vary", "drive.time_constant_s=0:0.002:2",
               "--duration", "0.5", "--workers", "1", "--no-figures", "--quiet",
               "--out", str(out)])
    assert rc == 1
    text = capsys.readouterr().out
    assert "1 failed" in text and "failed c0000: ParameterError: drive.time_constant_s = 0.0" \
        in text


@pytest.mark.parametrize("args,words", [
    (["--loads", "5:1:0"], ["--loads '5:1:0'", "A ≤ B"]),
    (["--loads", "a:b:3"], ["--loads 'a:b:3'", "A:B:N"]),
    (["--loads", "0:1385"], ["--loads '0:1385'", "A:B:N"]),
    (["--loads", "0:5000:3"], ["--loads", "1385 kg"]),
    (["--loads", "0:1385:3", "--vary", "rope.nope=1:2:3"], ["--vary 'rope.nope'", "unknown"]),
    (["--loads", "0:1385:3", "--vary", "rope.youngs_modulus_Pa"], ["--vary", "KEY=A:B:N"]),
    (["--loads", "0:1385:3", "--vary", "rope.youngs_modulus_Pa=1:2:x"],
     ["--vary 'rope.youngs_modulus_Pa=1:2:x'", "A:B:N"]),
    (["--loads", "0:1385:3", "--set", "rope.youngs_modulus_Pa=2e11", "--vary",
      "rope.youngs_modulus_Pa=1e11:2e11:2"], ["--set"]),
    (["--loads", "0:1385:3", "--workers", "0"], ["--workers", "≥ 1"]),
    (["--loads", "0:1385:3", "--sample", "0"], ["--sample", "≥ 1"]),
    (["--loads", "0:1385:3", "--coupling", "sticky"], ["--coupling", "'sticky'"]),
    (["--loads", "0:1385:3", "--duration", "-1"], ["duration_s = -1"]),
    (["--loads", "0:1385:3", "--workers", "2", "--scheduler", "tcp://x:1"], ["--scheduler"]),
])
def test_cli_bad_input_one_line_exit_2_nothing_written(tmp_path, capsys, args, words):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        main(["sweep", *args, "--out", str(out), "--quiet"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("hoisttwin: error:"), err
    for w in words:
        assert w in err, err
    assert not out.exists()


def test_cli_parser_imports_no_dataset_or_cluster_library():
    code = ("import sys, hoisttwin.cli as c; c.build_parser(); "
            "heavy = [m for m in ('numpy', 'pyarrow', 'dask', 'distributed') "
            "if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "", f"building the parser imported {out}"


@pytest.mark.slow
def test_report_reads_a_dataset_case(swept, tmp_path, capsys):
    _, out, _ = swept
    rep = tmp_path / "rep"
    assert main(["report", str(out / "dataset" / "case=c0001"), "--out", str(rep),
                 "--no-static", "--quiet"]) == 0
    assert (rep / "report.html").is_file()
    assert "692.5" in (rep / "report.md").read_text()


@pytest.mark.slow
def test_mujoco_sweep_equals_single_mujoco_runs(tmp_path):
    sw = build_sweep(Axis("load_kg", 0, 1385, 2), model="mujoco", duration_s=0.5)
    s = run_sweep(sw, tmp_path / "m", workers=2)
    assert s["counts"]["done"] == 2
    for c in sw.cases:
        ref = ht.simulate(ht.build_case(load_kg=c["load_kg"], duration_s=0.5), "mujoco")
        got = read_case(tmp_path / "m", c["case_id"])
        assert got.model == "mujoco"
        assert float(np.max(np.abs(got["car_position_m"] - ref["car_position_m"]))) <= 1e-9


def test_a_case_folder_of_another_case_is_refused(swept, tmp_path):
    _, out, _ = swept
    d = tmp_path / "s"
    shutil.copytree(out, d)
    shutil.rmtree(d / "dataset" / "case=c0001")
    shutil.copytree(d / "dataset" / "case=c0002", d / "dataset" / "case=c0001")
    with pytest.raises(ParameterError, match="holds case 'c0002'"):
        load_run(d / "dataset" / "case=c0001")


def test_both_couplings_in_one_sweep(tmp_path):
    from hoisttwin.constants import COUPLINGS

    if "slip" not in COUPLINGS:
        pytest.skip("no slip coupling offered")
    sw = build_sweep(500.0, couplings=("noslip", "slip"), duration_s=0.5)
    s = run_sweep(sw, tmp_path / "c", workers=1)
    assert s["counts"]["done"] == 2 and sw.varied == ["coupling"]
    t = read_dataset(tmp_path / "c", columns=["rope_slip_m"])
    by_case = dict(zip(t.column("case").to_pylist(), t.column("rope_slip_m").to_pylist(),
                       strict=False))
    assert by_case["c0000"] is None and by_case["c0001"] is not None
    ref = ht.simulate(ht.build_case(load_kg=500.0, duration_s=0.5, coupling="slip"))
    got = read_case(tmp_path / "c", "c0001")
    assert np.array_equal(got["rope_slip_m"], ref["rope_slip_m"])
