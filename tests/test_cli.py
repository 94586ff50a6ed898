"""CLI: outputs, contract columns, one-line errors with exit code 2 and nothing written."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from hoisttwin.cli import main

#: CSV columns promised by issue #2 — a contract users' scripts rely on.
CONTRACT = ["time_s", "car_position_m", "car_position_ref_m", "car_speed_m_s",
            "car_speed_ref_m_s", "rotor_angle_rad", "rotor_angle_ref_rad", "rotor_speed_rad_s",
            "rotor_speed_ref_rad_s", "motor_torque_Nm", "dynamic_torque_Nm",
            "stator_vertical_m", "stator_angle_rad", "counterweight_position_m",
            "rope_length_car_m", "rope_length_cw_m", "rope_stiffness_car_N_per_m",
            "rope_stiffness_cw_N_per_m", "rope_mass_car_kg", "rope_mass_cw_kg",
            "rope_tension_car_N", "rope_tension_cw_N"]


@pytest.mark.parametrize("model", ["analytic", "mujoco"])
def test_run_writes_self_describing_outputs(tmp_path, model, capsys):
    out = tmp_path / "run"
    assert main(["run", "--case", "case1", "--duration", "3", "--model", model,
                 "--out", str(out)]) == 0
    with open(out / "timeseries.csv") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert all(c in header for c in CONTRACT)
    assert len(rows) - 1 == 601  # 0 … 3 s at 5 ms
    summary = json.loads((out / "summary.json").read_text())
    assert summary["model"] == model
    assert summary["scenario"]["load_kg"] == 0.0
    assert summary["columns"]["car_position_m"]["unit"] == "m"
    assert summary["parameters"]["rope"]["youngs_modulus_Pa"] == 210e9
    assert summary["wall_time_s"] > 0
    assert not list(out.glob(".*.tmp"))


def test_cases_lists_named_cases(capsys):
    assert main(["cases"]) == 0
    text = capsys.readouterr().out
    for name, load in (("case1", "0"), ("case2", "320"), ("case3", "665")):
        assert name in text and load in text


def test_params_prints_the_shipped_file(capsys):
    assert main(["params"]) == 0
    assert "youngs_modulus_Pa = 210e9" in capsys.readouterr().out


@pytest.mark.parametrize("args,words", [
    (["--load", "-5"], ["load_kg = -5", "0 to 1385 kg"]),
    (["--load", "abc"], ["--load", "'abc'", "kg"]),
    (["--case", "case9"], ["case = 'case9'", "case1"]),
    (["--case", "case1", "--duration", "-1"], ["duration_s = -1", "s"]),
    (["--case", "case1", "--duration", "ten"], ["--duration", "'ten'"]),
    (["--case", "case1", "--start", "hot"], ["--start", "'hot'"]),
    (["--case", "case1", "--profile", "wavy"], ["--profile", "'wavy'"]),
    (["--case", "case1", "--balance-torque-error", "nan"], ["--balance-torque-error", "finite"]),
    (["--case", "case1", "--set", "rope.nope=1"], ["rope.nope", "unknown parameter"]),
    (["--case", "case1", "--set", "rope.count"], ["--set", "section.key=value"]),
    (["--case", "case1", "--params", "/nonexistent.toml"], ["/nonexistent.toml", "cannot read"]),
    (["--case", "case1", "--sample-interval", "0"], ["sample_interval_s = 0"]),
    (["--case", "case1", "--model", "simulink"], ["--model", "'simulink'"]),
])
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, args, words):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "hoisttwin.cli", "run", *args, "--out",
                           str(out)], capture_output=True, text=True)
    assert proc.returncode == 2
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("hoisttwin: error:")
    assert "Traceback" not in err
    for w in words:
        assert w in err, err
    assert not out.exists()


def test_bad_params_file_unknown_key(tmp_path):
    f = tmp_path / "m.toml"
    text = subprocess.run([sys.executable, "-m", "hoisttwin.cli", "params"], capture_output=True,
                          text=True).stdout
    f.write_text(text.replace("travel_m = 49.7", "travel_m = 49.7\ntravel_ft = 163"))
    out = tmp_path / "o"
    proc = subprocess.run([sys.executable, "-m", "hoisttwin.cli", "run", "--case", "case1",
                           "--params", str(f), "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "unknown key rope.travel_ft" in proc.stderr
    assert not out.exists()


def test_crosscheck_passes_on_short_run(capsys):
    assert main(["crosscheck", "--case", "case3", "--duration", "6", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "car_position_m" in text and "PASS" in text


def test_out_is_a_file(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(SystemExit) as exc:
        main(["run", "--case", "case1", "--duration", "1", "--out", str(f)])
    assert exc.value.code == 2
    assert Path(f).read_text() == "x"


@pytest.mark.slow
def test_saved_run_reads_back(tmp_path):
    """load_run rebuilds the scenario and columns from the files (the values to the last bit:
    tests/test_result_api.py)."""
    import numpy as np

    import hoisttwin as ht
    from hoisttwin.io.runs import load_run

    r = ht.simulate(ht.build_case(load_kg=500, duration_s=3, start="zero"))
    r.save(tmp_path)
    back = load_run(tmp_path)
    assert back.scenario.load_kg == 500 and back.scenario.start == "zero"
    assert list(back.columns) == list(r.columns)
    for name in r.columns:
        assert np.array_equal(back[name], r[name]), name
