"""Condition monitoring (hoisttwin.analysis.monitor, ``hoisttwin monitor``) and synth's
load-change fault.

The logs are made by the MuJoCo twin (``hoisttwin synth``'s sensor model), the observer
and the detectors run the analytic core: detector and plant are different backends. The
issue's (22) targets: slip episodes of 2 mm detected within 0.5 s with no false alarm; a
10 % rope-stiffness loss detected over one trip (slow tier). The 100-trip false-alarm
count is tools/monitor_study.py's (docs/monitor.md §4).
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from hoisttwin import cli
from hoisttwin.analysis.monitor import (
    BRAKE_REFUSAL,
    lagged_change,
    monitor_log,
    read_injected,
    robust_sigma,
    score,
)
from hoisttwin.io.measured import read_logs
from hoisttwin.io.synthetic import (
    SYNTH_SAMPLE_S,
    SensorModel,
    load_change_changes,
    measured_logs,
    parse_fault,
    read_truth,
    write_logs,
)
from hoisttwin.params import thesis_params
from hoisttwin.plant.scenario import build_case
from hoisttwin.plant.simulate import simulate


@pytest.fixture(scope="module")
def short_run():
    """4 s of the 320 kg thesis case on the MuJoCo twin: rest, then the trip's start
    (it starts at 1.75 s)."""
    sc = build_case(load_kg=320, duration_s=4.0, sample_interval_s=SYNTH_SAMPLE_S)
    return simulate(sc, "mujoco")


@pytest.fixture(scope="module")
def short_logs(short_run, tmp_path_factory):
    """A clean log and a log with a 2 mm slip from 2.5 to 2.7 s (in the acceleration),
    clock offset 0, written and read back as the CLI reads them."""
    folder = tmp_path_factory.mktemp("monitor_logs")
    sen = SensorModel(clock_offset_s=0.0)
    clean = measured_logs(short_run, seed=11, sensors=sen)
    slip = measured_logs(short_run, seed=12, sensors=sen,
                         faults=(parse_fault("slip:2.5:2.7:2"),))
    (clean_path,) = write_logs(clean, folder / "clean")
    (slip_path,) = write_logs(slip, folder / "slip")
    return clean_path, slip_path


def test_statistics_helpers():
    t = np.arange(0.0, 2.0, 0.005)
    d = lagged_change(t, 3.0 * t, 0.5)
    assert np.isnan(d[t < 0.5 - 1e-12]).all()
    assert np.allclose(d[t >= 0.5], 1.5)  # a ramp of 3/s over 0.5 s
    rng = np.random.default_rng(0)
    x = rng.standard_normal(20000) * 2.0
    x[:100] = 1e3  # a few fault samples do not move the robust σ
    assert robust_sigma(x) == pytest.approx(2.0, rel=0.03)


def test_slip_detected_within_half_a_second_and_clean_log_quiet(short_logs):
    params = thesis_params()
    clean_path, slip_path = short_logs
    for path, expect in ((clean_path, 0), (slip_path, 1)):
        log = read_logs([path])[0]
        res = monitor_log(log, params, detectors=("rope_slip",))
        det = res.detectors["rope_slip"]
        assert det.ran
        # The threshold is 6 × the measured scatter of the slip change (plus the creep
        # allowance), and that scatter is the observer's σ of ŝ within a factor 3: the
        # threshold follows the car position's noise (0.3 mm), not a hand-set number. (On
        # 50 s logs the ratio is 1.0–1.1; these 4 s hold the filter's first seconds and the
        # acceleration, 2.3× measured.)
        sig = det.extra["sigma_d_m"]
        assert det.threshold == pytest.approx(6.0 * sig)
        assert 0.5 < sig / det.extra["observer_slip_sigma_m"] < 3.0
        assert len(det.alarms) == expect, det.alarms
        sc = score(res, read_injected(path), read_truth(path.with_name(
            path.stem + "_truth.csv")), params)
        assert sc["rope_slip"]["false_alarms"] == 0
        if expect:
            (row,) = sc["rope_slip"]["faults"]
            assert row["detected"] and 0.0 <= row["delay_s"] < 0.5, row


def test_slip_needs_the_car_position(short_logs):
    log = read_logs([short_logs[1]])[0]
    cols = {k: v for k, v in log.columns.items() if not k.startswith("car_")}
    log2 = type(log)(**{**log.__dict__, "columns": cols})
    det = monitor_log(log2, thesis_params(),
                      detectors=("rope_slip", "load_innovation", "brake_torque"))
    assert not det.detectors["rope_slip"].ran
    assert "needs car_position_m" in det.detectors["rope_slip"].reason
    assert "needs car_accel_m_s2" in det.detectors["load_innovation"].reason
    assert det.detectors["brake_torque"].reason == BRAKE_REFUSAL
    assert "brake test log" in BRAKE_REFUSAL


def test_load_innovation_quiet_on_a_clean_trip_start(short_logs):
    """The accelerometer-innovation detector on the clean 4 s log (rest, then 2.25 s of
    acceleration): it runs, its threshold is 8 × the measured scatter, and no alarm."""
    log = read_logs([short_logs[0]])[0]
    det = monitor_log(log, thesis_params(), detectors=("load_innovation",)
                      ).detectors["load_innovation"]
    assert det.ran and det.alarms == []
    assert det.threshold == pytest.approx(8.0 * det.extra["sigma_mean_innovation"])
    assert np.nanmax(np.abs(det.statistic)) < det.threshold


def test_load_change_fault_is_in_the_plant():
    """synth's load fault changes the MuJoCo car's mass mid-run (record M2FIX): once the
    change has settled, the twin is the twin built with the new load — the same dynamic
    torque M and car rope tension within 1 N·m and 5 N — except for the balance torque,
    which keeps the start load's value (its load weighing was at the start). The change
    itself is r·g·Δm-sized: the car rope's tension is ~1960 N (200 kg × g) above the
    start's."""
    sc = build_case(load_kg=320, duration_s=6.0, sample_interval_s=0.005)
    f = parse_fault("load:0.5:200")
    changes = load_change_changes(sc, (f,))
    assert changes[0][1] == "M2FIX"
    a = simulate(sc, "mujoco", record_changes=changes)
    c = simulate(build_case(load_kg=520, duration_s=6.0, sample_interval_s=0.005), "mujoco")
    t = a.time_s
    late = t > 5.0  # in the trip (it starts at 1.75 s), transients of the change gone
    assert np.abs(a["dynamic_torque_Nm"][late] - c["dynamic_torque_Nm"][late]).max() < 1.0
    assert np.abs(a["rope_tension_car_N"][late] - c["rope_tension_car_N"][late]).max() < 5.0
    # M_bal = r·g·(m2 − m3) of the start load: 0.2 m · 9.81 m/s² · 200 kg below the 520 kg run's.
    gap = a["balance_torque_Nm"] - c["balance_torque_Nm"]
    assert np.abs(np.abs(gap) - 0.2 * 9.81 * 200.0).max() < 0.01 * 392.4
    rise = a["rope_tension_car_N"][(t > 1.0) & (t < 1.5)].mean() - a["rope_tension_car_N"][
        t < 0.5].mean()
    assert rise == pytest.approx(200.0 * 9.81, rel=0.05)
    log = measured_logs(a, faults=(f,), sensors=SensorModel(clock_offset_s=0.0))[0]
    assert log.truth["load_kg"][0] == 320.0 and log.truth["load_kg"][-1] == 520.0
    assert log.injected["faults"][0]["kind"] == "load"


def test_monitor_cli_writes_alarms_summary_and_figure(short_logs, tmp_path, capsys):
    clean_path, slip_path = short_logs
    out = tmp_path / "mon"
    code = cli.main(["monitor", str(clean_path), str(slip_path), "--detectors",
                     "rope_slip,load_change,brake_torque", "--out", str(out), "--quiet"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "brake_torque: not run" in printed and "1 alarm(s)" in printed
    with open(out / "alarms.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(ln for ln in fh if not ln.startswith("#")))
    assert len(rows) == 1 and rows[0]["detector"] == "rope_slip" and rows[0]["unit"] == "m"
    assert rows[0]["log"] == "slip_synthetic_run_1"
    assert 2.5 <= float(rows[0]["time_s"]) < 3.0
    summary = json.loads((out / "summary.json").read_text())
    entry = summary["logs"]["slip_synthetic_run_1"]
    det = entry["detectors"]["rope_slip"]
    assert "robust scatter" in det["threshold_derivation"] and det["alarm_count"] == 1
    assert entry["truth_check"]["rope_slip"]["faults"][0]["delay_s"] < 0.5
    # 4 s: no constant-speed travel, so the load detector says it did not run.
    assert not entry["detectors"]["load_change"]["ran"]
    assert (out / "detectors_slip_synthetic_run_1.png").stat().st_size > 10_000


def _one_line_exit2(capsys, argv, words, out):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("hoisttwin: error:"), err
    assert "Traceback" not in err
    for w in words:
        assert w in err, f"{w!r} not in {err}"
    assert not out.exists()


@pytest.mark.parametrize("kind,words", [
    ("detectors", ["--detectors", "expected a comma-separated list"]),
    ("load", ["--load = 5000", "kg"]),
    ("notorque", ["no column 'motor_torque_Nm'"]),
    ("missing", ["nothere.csv"]),
])
def test_monitor_bad_input(tmp_path, capsys, kind, words):
    t = np.arange(400) * 0.005
    f = tmp_path / "log.csv"
    if kind == "notorque":
        rows = np.column_stack([t, 0 * t])
        header = "time_s,rotor_angle_rad"
    else:
        rows = np.column_stack([t, 0 * t, 0 * t - 1990])
        header = "time_s,rotor_angle_rad,motor_torque_Nm"
    f.write_text(header + "\n" + "\n".join(",".join(f"{v:g}" for v in r) for r in rows) + "\n")
    extra = {"detectors": ["--detectors", "rope_slip,wobble"], "load": ["--load", "5000"]}
    files = [str(tmp_path / "nothere.csv")] if kind == "missing" else [str(f)]
    out = tmp_path / "out"
    _one_line_exit2(capsys, ["monitor", *files, *extra.get(kind, []), "--out", str(out)],
                    words, out)


def test_synth_load_fault_bad_input(tmp_path, capsys):
    out = tmp_path / "out"
    _one_line_exit2(capsys, ["synth", "--load", "320", "--model", "analytic", "--fault",
                             "load:10:100", "--out", str(out), "--quiet"],
                    ["--fault load", "--model mujoco"], out)
    _one_line_exit2(capsys, ["synth", "--load", "320", "--fault", "load:10:-400",
                             "--out", str(out), "--quiet"], ["would be -80 kg"], out)


@pytest.mark.slow
def test_load_change_in_a_trip_detected_and_clean_trips_quiet(tmp_path):
    """+150 kg at 31.3 s model time, in the constant-speed phase of the second thesis trip
    (31.05–32.25 s): the load estimate's alarm within 1 s, the accelerometer innovation's
    within 0.5 s; the same machine without the change: no alarm of either.
    About 40 s."""
    params = thesis_params()
    sc = build_case(load_kg=320, duration_s=50.0, sample_interval_s=SYNTH_SAMPLE_S)
    f = parse_fault("load:31.3:150")
    for faults, expect in (((f,), 1), ((), 0)):
        res = simulate(sc, "mujoco", record_changes=load_change_changes(sc, faults))
        (path,) = write_logs(measured_logs(res, seed=21, faults=faults),
                             tmp_path / str(expect))
        mon = monitor_log(read_logs([path])[0], params,
                          detectors=("load_change", "load_innovation"))
        scored = score(mon, read_injected(path), read_truth(path.with_name(
            path.stem + "_truth.csv")), params)
        for name, most_s in (("load_change", 1.0), ("load_innovation", 0.5)):
            sco = scored[name]
            assert sco["false_alarms"] == 0, (name, sco)
            if expect:
                assert sco["faults"][0]["detected"], (name, sco)
                assert sco["faults"][0]["delay_s"] < most_s, (name, sco)


@pytest.mark.slow
def test_ten_percent_stiffness_loss_detected_over_one_trip(tmp_path):
    """The thesis' first trip (20 s) with the rope modulus −10 %: alarm; nominal: none.
    About 15 s (two MuJoCo runs, two one-key fits)."""
    params = thesis_params()
    e0 = params.rope.youngs_modulus_Pa
    for factor, expect in ((0.9, 1), (1.0, 0)):
        sc = build_case(load_kg=320, duration_s=20.0, sample_interval_s=SYNTH_SAMPLE_S,
                        params=params.replace({"rope.youngs_modulus_Pa": factor * e0}))
        (path,) = write_logs(measured_logs(simulate(sc, "mujoco"), seed=31),
                             tmp_path / str(expect))
        mon = monitor_log(read_logs([path])[0], params, detectors=("rope_stiffness",))
        det = mon.detectors["rope_stiffness"]
        assert det.ran, det.reason
        assert len(det.alarms) == expect, det.extra
        # Measured within 0.7 points on one trip (docs/monitor.md §4).
        assert abs(det.extra["relative_change"] - (factor - 1.0)) < 0.015


@pytest.mark.slow
def test_short_trips_slip_and_no_false_alarm(tmp_path):
    """A smaller tools/monitor_study.py: 5 logs of four 6 m trips (20 trips, two loads),
    no slip alarm; one 2 mm slip in each, detected within 0.5 s. About 20 s."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
    from monitor_study import clean_and_slip

    clean, slip = clean_and_slip([320.0, 1000.0], 3, [2.0], 5, tmp_path, thesis_params(),
                                 np.random.default_rng(1))
    assert clean["trips"] == 24 and clean["false_alarms"]["rope_slip"] == 0
    s = slip[2.0]
    assert s["detected"] == s["episodes"] == 6 and max(s["delays_s"]) < 0.5
    assert s["false_alarms"] == 0


# -- issue 22 item 3: stiffness drop, brake drag, brake test --------------------------------
@pytest.mark.parametrize("text,words", [
    ("stiffness:9", ["stiffness:T_S:FACTOR"]),
    ("stiffness:9:1.0", ["FACTOR", "not 1"]),
    ("stiffness:9:0.1", ["0.3 … 1.5"]),
    ("stiffness:-1:0.9", ["T_S > 0"]),
    ("brake:8:12", ["brake:START_S:END_S:NM"]),
    ("brake:12:8:300", ["START_S < END_S"]),
    ("brake:8:12:-5", ["0 < NM"]),
    ("brake:8:12:nan", ["0 < NM"]),
])
def test_new_fault_values_refused_in_one_line(text, words):
    """synth's syntax checks; a caller that does not inject plant faults refuses them."""
    from hoisttwin.params import ParameterError

    with pytest.raises(ParameterError) as exc:
        parse_fault(text, plant_faults=True)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(f"--fault {text!r}")
    for w in words:
        assert w in msg, msg
    with pytest.raises(ParameterError, match="not available: made in the MuJoCo twin"):
        parse_fault(text)


def test_stiffness_drop_is_in_the_plant():
    """synth's stiffness fault changes the MuJoCo ropes' E·A mid-run (record EA). The car
    rests at the top landing (static profile): its rope's elongation is e = T·L/(E·A) with
    the tension T set by the weight it carries, so after the drop (and its ringing) e is
    1/0.8 of what it was, within 1 %, while the truth's tension — scaled by the factor from
    the run's k·e + c·ė, which the result derives with the file's E·A — stays the weight's,
    within 0.5 %."""
    from hoisttwin.io.synthetic import stiffness_changes

    sc = build_case(load_kg=320, duration_s=3.0, sample_interval_s=0.005, profile="static")
    f = parse_fault("stiffness:0.5:0.8", plant_faults=True)
    changes = stiffness_changes(sc, (f,))
    assert changes[0][1] == "EA"
    run = simulate(sc, "mujoco", record_changes=changes)
    t = run.time_s
    before, after = t < 0.5, t > 2.5
    e = run["rope_elongation_car_m"]
    assert e[after].mean() / e[before].mean() == pytest.approx(1 / 0.8, rel=0.01)
    log = measured_logs(run, faults=(f,), sensors=SensorModel(clock_offset_s=0.0))[0]
    tc = log.truth["rope_tension_car_N"]
    assert tc[log.truth["model_time_s"] > 2.5].mean() == pytest.approx(
        tc[log.truth["model_time_s"] < 0.5].mean(), rel=0.005)
    e0 = thesis_params().rope.youngs_modulus_Pa
    assert log.truth["rope_youngs_modulus_Pa"][0] == e0
    assert log.truth["rope_youngs_modulus_Pa"][-1] == pytest.approx(0.8 * e0)
    assert log.injected["rope_youngs_modulus_end_Pa"] == pytest.approx(0.8 * e0)


def test_brake_drag_is_in_the_plant():
    """synth's brake fault: the brake (plant.events) drags with 400 N·m from 8.8 to 10.2 s
    while the car travels at 6 m/s (the thesis trip cruises 8.5–10.3 s): the truth's brake torque
    is the drag, and the drive's torque — the speed loop takes the drag up — is the clean
    run's plus the drag within 5 % once the brake's rise and the loop's transient are over
    (9.4–10.2 s). Travelling down (q̇ < 0), the drag pushes up: +400 N·m at the brake,
    −400 N·m more from the drive."""
    from hoisttwin.io.synthetic import brake_drag_case

    params = thesis_params()
    f = parse_fault("brake:8.8:10.2:400", plant_faults=True)
    events, over = brake_drag_case(params, (f,))
    assert events == [(8.8 - params.brake.delay_s, "brake"), (10.2, "release_brake")]
    kw = {"load_kg": 320, "duration_s": 12.0, "sample_interval_s": 0.005}
    drag = simulate(build_case(**kw, overrides=over, events=events), "mujoco")
    clean = simulate(build_case(**kw), "mujoco")
    t = drag.time_s
    w = (t > 9.4) & (t < 10.2)
    assert np.abs(drag["brake_torque_N_m"][w] - 400.0).max() < 1.0
    assert (drag["car_speed_m_s"][w] < -5.9).all()
    extra = drag["motor_torque_Nm"][w] - clean["motor_torque_Nm"][w]
    assert extra.mean() == pytest.approx(-400.0, rel=0.05)
    log = measured_logs(drag, faults=(f,), sensors=SensorModel(clock_offset_s=0.0))[0]
    assert np.abs(log.truth["brake_torque_N_m"][w] - 400.0).max() < 1.0
    assert log.injected["faults"][0] == {**f.describe()}


def test_required_brake_torque_is_the_one_set_rule():
    """The brake test's criterion against plant.safety's hand formula: the thesis machine
    (one set, k = 1): max(1 × 2499.5, 3178.8) N·m; split in two sets sliding at 0.8: each set
    needs imbalance / 0.8, the two together twice that."""
    from hoisttwin.analysis.monitor import required_brake_torque
    from hoisttwin.plant.safety import brake_set_check

    p = thesis_params()
    r = required_brake_torque(p)
    chk = brake_set_check(p)
    assert r["required_N_m"] == pytest.approx(
        max(chk["one_set_rated_load"]["imbalance_torque_N_m"],
            chk["all_sets_125_percent"]["imbalance_torque_N_m"]))
    assert r["required_N_m"] == pytest.approx(3178.8, abs=0.5)
    p2 = p.replace({"brake.sets": 2, "brake.kinetic_ratio": 0.8})
    r2 = required_brake_torque(p2)
    imb = brake_set_check(p2)["one_set_rated_load"]["imbalance_torque_N_m"]
    assert r2["per_set_N_m"] == pytest.approx(imb / 0.8)
    assert r2["required_N_m"] == pytest.approx(max(2 * imb / 0.8, 3178.8 / 0.8), rel=1e-3)


@pytest.fixture(scope="module")
def brake_test_logs(tmp_path_factory):
    """synth --brake-test logs (rated load, top landing): a weak brake of 2800 N·m and a
    sound one of 4000 N·m (the machine needs 3179 N·m), two noise seeds each."""
    folder = tmp_path_factory.mktemp("brake_tests")
    out = {}
    for torque in (2800, 4000):
        for seed in (1, 2):
            d = folder / f"b{torque}_{seed}"
            assert cli.main(["synth", "--brake-test", "--load", "1385", "--set",
                             f"brake.torque_N_m={torque}", "--seed", str(seed), "--out",
                             str(d), "--quiet"]) == 0
            out[(torque, seed)] = d / "synthetic_run_1.csv"
    return out


def test_brake_test_log_has_the_brake_command(brake_test_logs):
    path = brake_test_logs[(2800, 1)]
    log = read_logs([path])[0]
    cmd = log.columns["brake_command"]
    assert set(np.unique(cmd)) == {0.0, 1.0}
    inj = read_injected(path)
    on, off = inj["brake_test"]["brake_command_s"]
    t_model = log.time_s - 0.35
    assert (cmd[(t_model > on + 0.01) & (t_model < off - 0.01)] == 1).all()
    assert (cmd[t_model < on - 0.01] == 0).all()
    assert inj["columns"]["brake_command"] == "-"


def test_brake_torque_estimated_against_the_truth(brake_test_logs):
    """The weak brake: alarm, its holding torque within 40 N·m of the plant's 2800 N·m
    (the detector never saw it; measured +21 N·m: the largest of the 0.1 s averages over
    the slide's plateau lies above it) and within 6 σ; the sound brake: no alarm, a
    lower bound near its 4000 N·m (the sheave moved less than two encoder steps)."""
    params = thesis_params()
    for (torque, _seed), path in brake_test_logs.items():
        res = monitor_log(read_logs([path])[0], params)
        det = res.detectors["brake_torque"]
        assert det.ran, det.reason
        assert not res.detectors["rope_slip"].ran  # a brake test: only the brake detector
        est, sig = det.extra["holding_torque_N_m"], det.extra["holding_torque_sigma_N_m"]
        if torque == 2800:
            assert len(det.alarms) == 1 and det.extra["sheave_moved"]
            assert abs(est - torque) < 40.0 and abs(est - torque) < 6 * sig + 25.0
            assert 2 < sig < 20  # 25 N·m noise over 20 and 200 samples
        else:
            assert det.alarms == [] and est - 3 * sig > det.threshold
            assert est > 0.97 * torque


def test_brake_command_bad_value_refused(tmp_path, capsys):
    t = np.arange(400) * 0.005
    f = tmp_path / "log.csv"
    rows = np.column_stack([t, 0 * t, 0 * t - 1990, np.where(t > 1, 0.5, 0.0)])
    f.write_text("time_s,rotor_angle_rad,motor_torque_Nm,brake_command\n"
                 + "\n".join(",".join(f"{v:g}" for v in r) for r in rows) + "\n")
    out = tmp_path / "out"
    _one_line_exit2(capsys, ["monitor", str(f), "--out", str(out)],
                    ["brake_command = 0.5", "expected 0 (released) or 1 (applied)"], out)


def test_synth_brake_faults_bad_input(tmp_path, capsys):
    out = tmp_path / "out"
    _one_line_exit2(capsys, ["synth", "--load", "320", "--model", "analytic", "--fault",
                             "stiffness:10:0.9", "--out", str(out), "--quiet"],
                    ["--fault stiffness", "--model mujoco"], out)
    _one_line_exit2(capsys, ["synth", "--load", "320", "--fault", "brake:0.1:2:300",
                             "--out", str(out), "--quiet"], ["brake's delay", "0.2"], out)
    _one_line_exit2(capsys, ["synth", "--load", "320", "--fault", "brake:3:5:300",
                             "--fault", "brake:8:9:200", "--out", str(out), "--quiet"],
                    ["one drag torque per run"], out)
    _one_line_exit2(capsys, ["synth", "--load", "320", "--brake-test", "--duration", "20",
                             "--out", str(out), "--quiet"], ["--duration", "--brake-test"],
                    out)
    _one_line_exit2(capsys, ["synth", "--load", "320", "--brake-test-torque", "3000",
                             "--out", str(out), "--quiet"], ["--brake-test only"], out)


@pytest.mark.slow
def test_brake_drag_detected_and_clean_log_quiet(tmp_path):
    """A 300 N·m drag for 2 s in the first trip's constant-speed phase (8–10 s), 320 kg:
    the brake-drag detector alarms within 0.5 s of its start and nowhere else; the same
    trip without the drag: no alarm. About 40 s (two 20 s MuJoCo runs, four observers)."""
    from hoisttwin.io.synthetic import brake_drag_case

    params = thesis_params()
    f = parse_fault("brake:8:10:300", plant_faults=True)
    events, over = brake_drag_case(params, (f,))
    for faults, expect in (((f,), 1), ((), 0)):
        kw = dict(overrides=over, events=events) if faults else {}
        sc = build_case(load_kg=320, duration_s=20.0, sample_interval_s=SYNTH_SAMPLE_S, **kw)
        (path,) = write_logs(measured_logs(simulate(sc, "mujoco"), seed=41, faults=faults),
                             tmp_path / str(expect))
        mon = monitor_log(read_logs([path])[0], params, detectors=("brake_drag",))
        sco = score(mon, read_injected(path), read_truth(path.with_name(
            path.stem + "_truth.csv")), params)["brake_drag"]
        assert sco["false_alarms"] == 0, sco
        if expect:
            assert sco["faults"][0]["detected"] and sco["faults"][0]["delay_s"] < 0.5, sco


@pytest.mark.slow
def test_stiffness_drop_between_trips_detected_with_its_time(tmp_path):
    """The rope modulus × 0.85 at 21 s, between the thesis' two trips (320 kg): the
    stiffness detector alarms and places the change after the drop and no later than the
    end of the second trip's acceleration (23.75–30.3 s model time; the speeds carry the
    modulus only while the car accelerates or brakes), and the modulus refitted after it
    within 3 points of the truth (measured −15.8 %). The part before it holds the start of
    the acceleration after the drop, so its modulus is a mixture (measured −8.3 %) and is
    not checked. About 60 s."""
    from hoisttwin.io.synthetic import stiffness_changes

    params = thesis_params()
    sc = build_case(load_kg=320, duration_s=50.0, sample_interval_s=SYNTH_SAMPLE_S)
    f = parse_fault("stiffness:21:0.85", plant_faults=True)
    res = simulate(sc, "mujoco", record_changes=stiffness_changes(sc, (f,)))
    (path,) = write_logs(measured_logs(res, seed=51, faults=(f,)), tmp_path)
    mon = monitor_log(read_logs([path])[0], params, load_kg=320.0,
                      detectors=("rope_stiffness",))
    det = mon.detectors["rope_stiffness"]
    assert det.ran and len(det.alarms) == 1, det.extra
    t_log = det.alarms[0]["time_s"] - 0.35
    cp = det.extra["change_point"]
    assert 21.0 <= t_log <= 30.3, cp
    assert cp["refit_after"].startswith("least squares"), cp
    assert abs(cp["relative_change_after"] + 0.15) < 0.03, cp
