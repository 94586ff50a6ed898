"""The FMU export (``hoisttwin fmu``, docs/fmu.md): built with pythonfmu, run by fmpy.

The FMU steps the MuJoCo twin itself (a stepping session of ``MujocoTwin``), so with no input
connected it must give the run's numbers: case 1 against ``hoisttwin run --case case1 --model
mujoco`` within 10 µm in car position (measured: 0, the same bits; the CSV's 12 digits
leave ≤ 1e-10 m). Against the analytic model the difference is the twin's (1.65 µm over 50 s).
Tolerances of the input tests are stated at each test.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin import cli

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from hoisttwin.io.fmu import build_fmu  # noqa: E402
from hoisttwin.params import thesis_params  # noqa: E402
from hoisttwin.plant.fmu_slave import INPUTS, OUTPUTS, PARAMETERS  # noqa: E402

#: The virtual sensors the FMU must give under the run's column names.
SENSORS = ("car_position_m", "car_speed_m_s", "rotor_angle_rad", "rotor_speed_rad_s",
           "motor_torque_Nm", "rope_tension_car_N", "rope_tension_cw_N", "stator_angle_rad",
           "stator_vertical_m", "car_position_error_m")
STEP_S = 0.005  # the run's sample interval: one communication step per sample


@pytest.fixture(scope="module")
def fmu(tmp_path_factory) -> Path:
    return build_fmu(tmp_path_factory.mktemp("fmu") / "hoist.fmu", thesis_params(), 0.0)


def _simulate(fmu: Path, stop_s: float, **kw):
    return fmpy.simulate_fmu(str(fmu), stop_time=stop_s, step_size=STEP_S,
                             output_interval=STEP_S, output=list(SENSORS) + [
                                 "car_position_ref_m", "brake_torque_N_m"], **kw)


def _csv(folder: Path) -> dict[str, np.ndarray]:
    with open(folder / "timeseries.csv") as fh:
        names = fh.readline().strip().split(",")
    data = np.loadtxt(folder / "timeseries.csv", delimiter=",", skiprows=1)
    return {n: data[:, i] for i, n in enumerate(names)}


def test_model_description_validates(fmu, capsys):
    """fmpy's own validation of modelDescription.xml passes; the variables are there with
    their causality, units in the descriptions, and a 50 s / 5 ms default experiment."""
    md = fmpy.read_model_description(str(fmu), validate=True)
    fmpy.dump(str(fmu))
    assert "Co-Simulation" in capsys.readouterr().out
    assert md.fmiVersion == "2.0" and md.coSimulation is not None
    by = {v.name: v for v in md.modelVariables}
    assert set(SENSORS) <= set(OUTPUTS)
    for name in OUTPUTS:
        assert by[name].causality == "output" and by[name].type == "Real", name
        assert by[name].description.endswith("]"), name  # "… [unit]"
    for name in INPUTS:
        assert by[name].causality == "input", name
    assert by["use_speed_reference"].type == by["brake_applied"].type == "Boolean"
    for name in PARAMETERS:
        assert by[name].causality == "parameter", name
    assert by["load_kg"].start in ("0", 0.0, "0.0")
    assert by["machine_file"].type == "String"
    assert float(md.defaultExperiment.stopTime) == 50.0
    assert float(md.defaultExperiment.stepSize) == STEP_S


def _compare_with_run(fmu: Path, tmp_path: Path, duration_s: float) -> dict[str, float]:
    r = _simulate(fmu, duration_s)
    code = cli.main(["run", "--quiet", "--case", "case1", "--model", "mujoco", "--duration",
                     f"{duration_s:g}", "--out", str(tmp_path / "run")])
    assert code == 0
    run = _csv(tmp_path / "run")
    assert np.allclose(r["time"], run["time_s"], rtol=0, atol=1e-9)
    diff = {n: float(np.max(np.abs(r[n] - run[n]))) for n in SENSORS}
    assert diff["car_position_m"] <= 10e-6, diff
    analytic = ht.simulate(ht.build_case(case="case1", duration_s=duration_s))
    d_an = float(np.max(np.abs(r["car_position_m"] - analytic["car_position_m"])))
    assert d_an <= 20e-6, d_an  # the MuJoCo twin vs the analytic model (tests/test_mujoco.py)
    return diff


def test_case1_alone_reproduces_run(fmu, tmp_path):
    """No input connected: the FMU follows the machine file's trips and equals `hoisttwin
    run --case case1 --model mujoco` (first 4 s: start and the first trip's jerk and
    acceleration phases; the full 50 s is the slow test below)."""
    diff = _compare_with_run(fmu, tmp_path, 4.0)
    assert diff["car_position_m"] <= 1e-9


@pytest.mark.slow
def test_case1_whole_run(fmu, tmp_path):
    """Both thesis trips, 50 s (≈ 6 s of wall time on an idle 2-core machine, 27 s loaded)."""
    _compare_with_run(fmu, tmp_path, 50.0)


def test_runs_in_a_fresh_process(fmu, tmp_path):
    """A master process that never imported hoisttwin (fmpy alone, another folder): the FMU's
    entry script imports the installed hoisttwin itself, as on a target."""
    import subprocess
    import sys

    code = ("import sys, fmpy; r = fmpy.simulate_fmu(sys.argv[1], stop_time=0.1, "
            "step_size=0.005, output=['car_position_m']); "
            "print(len(r), r['car_position_m'][-1])")
    def master() -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-c", code, str(fmu)], cwd=tmp_path,
                              capture_output=True, text=True, timeout=120)

    out = master()
    if out.returncode == -6 and "corrupted" in out.stderr and out.stdout.strip():
        # Open bug, seen 3 times in 14 runs on a heavily loaded machine and 0 in ~80 on a
        # quieter one: glibc aborts the fmpy process at its exit ("corrupted double-linked
        # list") after the results were printed. Not understood yet (docs/fmu.md, Limits);
        # one more run must then exit cleanly.
        warnings.warn(f"FMU master aborted at exit: {out.stderr.strip()}", stacklevel=1)
        out = master()
    assert out.returncode == 0, out.stderr
    n, q4 = out.stdout.split()
    assert int(n) == 21 and abs(float(q4)) < 1e-3  # at rest at the top landing (static sag)


def _inputs(rows: list[tuple[float, float, bool, bool]]) -> np.ndarray:
    dtype = [("time", np.float64), ("speed_reference_m_s", np.float64),
             ("use_speed_reference", np.bool_), ("brake_applied", np.bool_)]
    return np.array(rows, dtype=dtype)


def test_speed_reference_input_moves_the_car(fmu):
    """A connected reference, ramped from 0 to −0.5 m/s over 0.5 s (fmpy interpolates real
    inputs linearly; the FMU holds each value over its step), then constant: from 1 s to 2 s
    the car travels 0.5 m down within 1 mm (the drive's filter lag has settled by 1 s; what
    remains is the rope's oscillation, ~0.1 mm), its reference position is the input's
    integral, and the car follows it within 5 mm."""
    u = _inputs([(0.0, 0.0, True, False), (0.5, -0.5, True, False),
                 (2.0, -0.5, True, False)])
    r = _simulate(fmu, 2.0, input=u)
    t = r["time"]
    i1, i2 = int(np.argmin(np.abs(t - 1.0))), int(np.argmin(np.abs(t - 2.0)))
    travel = r["car_position_m"][i2] - r["car_position_m"][i1]
    assert travel == pytest.approx(-0.5, abs=1e-3)
    # The reference position: the integral of the input as the FMU held it per step,
    # −0.5·(2 − 0.25) m with the ramp's average (−0.125 m over 0.5 s) in it.
    assert r["car_position_ref_m"][i2] == pytest.approx(-0.125 - 0.5 * 1.5, abs=2e-3)
    assert np.max(np.abs(r["car_position_error_m"])) < 5e-3
    assert abs(r["car_speed_m_s"][i2] + 0.5) < 5e-3


def test_brake_input_equals_the_brake_event(fmu):
    """brake_applied switched on at 0.5 s (no speed input: the thesis reference) is the
    scenario event (0.5 s, "brake"): the same bits as `simulate_mujoco` with that event. The
    brake engages at 0.7 s and is fully up at 0.8 s; until the trip starts (1.75 s) it holds
    the rotor against the stator: the car creeps less than 1e-7 m over 0.8 … 1.7 s; during
    the trip the drive (which keeps running) overpowers it and it slides at its torque."""
    from hoisttwin.plant.mujoco_twin import simulate_mujoco

    u = _inputs([(0.0, 0.0, False, False), (0.5, 0.0, False, True),
                 (3.0, 0.0, False, True)])
    r = _simulate(fmu, 3.0, input=u)
    ref = simulate_mujoco(ht.build_case(case="case1", duration_s=3.0,
                                        events=[(0.5, "brake")], buffers=False))
    assert np.array_equal(r["car_position_m"], ref["car_position_m"])
    assert np.array_equal(r["brake_torque_N_m"], ref["brake_torque_N_m"])
    t = r["time"]
    held = (t >= 0.8) & (t <= 1.7)
    assert np.ptp(r["car_position_m"][held]) < 1e-7
    sliding = (t > 2.5)
    assert np.all(np.abs(r["brake_torque_N_m"][sliding]) == pytest.approx(4000.0))


def test_brake_input_at_a_landing(fmu):
    """A stop as a lift controller makes it: the connected reference ramps to −0.5 m/s and
    back to 0 at 1.5 s, the brake is applied at 1.6 s (up at 1.9 s). Over 2.9 … 3.9 s the car
    moves less than 1e-5 m and the rotor stays within 3e-6 rad of the stator (measured:
    5.1e-6 m, 1.2e-6 rad, the decaying rope and stator-pad oscillation of the stop); the
    brake then works at its torque (4000 N·m), because the drive keeps holding the rotor at
    zero absolute speed while the stator swings on its pads."""
    u = _inputs([(0.0, 0.0, True, False), (0.5, -0.5, True, False), (1.0, -0.5, True, False),
                 (1.5, 0.0, True, False), (1.6, 0.0, True, True), (3.9, 0.0, True, True)])
    fmpy_out = fmpy.simulate_fmu(str(fmu), stop_time=3.9, step_size=STEP_S,
                                 output_interval=STEP_S, input=u,
                                 output=["car_position_m", "rotor_angle_rad", "stator_angle_rad",
                                         "brake_torque_N_m"])
    t = fmpy_out["time"]
    late = t >= 2.9
    assert np.all(fmpy_out["brake_torque_N_m"][t < 1.8] == 0.0)  # the delay: not yet engaged
    assert np.ptp(fmpy_out["car_position_m"][late]) < 1e-5
    gap = fmpy_out["rotor_angle_rad"] - fmpy_out["stator_angle_rad"]
    assert np.ptp(gap[late]) < 3e-6
    assert np.max(np.abs(fmpy_out["brake_torque_N_m"][late])) == pytest.approx(4000.0)


def _logged(fmu: Path, **kw) -> tuple[object, list[str]]:
    lines: list[str] = []

    def logger(_env, _name, _status, _category, message):
        lines.append(message.decode() if isinstance(message, bytes) else str(message))

    try:
        result = fmpy.simulate_fmu(str(fmu), debug_logging=True, logger=logger, **kw)
    except fmpy.fmi1.FMICallException as exc:
        result = exc
    return result, lines


def test_bad_step_and_bad_parameter_are_reported(fmu):
    """A step that is no multiple of the twin's 1.25e-4 s is refused (fmi2Discard: fmpy ends
    the run there) and a load out of range fails the initialisation, each with one
    ``hoisttwin:`` line in the FMU's log naming the value."""
    r, lines = _logged(fmu, stop_time=0.05, step_size=0.0051, output_interval=0.0051)
    assert r["time"][-1] == 0.0
    assert any(x.startswith("hoisttwin: step to t = 0.0051 s") for x in lines), lines
    r, lines = _logged(fmu, stop_time=0.05, step_size=STEP_S, start_values={"load_kg": -5.0})
    assert isinstance(r, Exception) and "ExitInitializationMode" in str(r)
    assert any(x.startswith("hoisttwin: load_kg = -5.0") for x in lines), lines


# -- bad input to `hoisttwin fmu`: one stderr line, exit 2, nothing written ---------------------

def _tree(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.mark.parametrize("argv, words", [
    (["--out", "{tmp}/a.fmu", "--load", "-5"], ["--load = -5", "0 to 1385 kg"]),
    (["--out", "{tmp}/a.fmu", "--params", "{tmp}/missing.toml"], ["params file", "cannot read"]),
    (["--out", "{tmp}/a.fmu", "--params", "{tmp}/bad.toml"], ["not valid TOML"]),
    (["--out", "{tmp}/exists.fmu"], ["exists", "--overwrite"]),
    (["--out", "{tmp}/a.zip"], ["--out", "ending in .fmu"]),
    (["--out", "{tmp}/a.fmu", "--case", "case9"], ["case = 'case9'"]),
])
def test_bad_input(argv, words, tmp_path, capsys, monkeypatch):
    (tmp_path / "bad.toml").write_text("[machine\n")
    (tmp_path / "exists.fmu").write_bytes(b"not an FMU")
    monkeypatch.chdir(tmp_path)
    before = _tree(tmp_path)
    capsys.readouterr()
    try:
        code = cli.main(["fmu", *(a.replace("{tmp}", str(tmp_path)) for a in argv)])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hoisttwin: "), err
    for w in words:
        assert w in lines[0], lines[0]
    assert _tree(tmp_path) == before
    assert (tmp_path / "exists.fmu").read_bytes() == b"not an FMU"


def test_cli_writes_the_fmu(tmp_path, capsys):
    """`hoisttwin fmu --case case3 --overwrite` replaces an FMU; the load is its default."""
    out = tmp_path / "h.fmu"
    out.write_bytes(b"old")
    assert cli.main(["fmu", "--case", "case3", "--overwrite", "--out", str(out)]) == 0
    assert "-> " in capsys.readouterr().out
    md = fmpy.read_model_description(str(out), validate=True)
    start = {v.name: v.start for v in md.modelVariables}
    assert float(start["load_kg"]) == 665.0
    assert sorted(os.listdir(tmp_path)) == ["h.fmu"]
