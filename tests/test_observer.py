"""The observer (hoisttwin.analysis.observer) and the commands synth and observe.

Truth and estimate come from different backends: the logs are made by ``hoisttwin synth``
with the MuJoCo twin, the observer runs the analytic core (compiled). Tolerances are the
issue's (22): load within 20 kg; car rope tension RMS error ≤ 1.5 % of its mean after 2 s.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hoisttwin import cli
from hoisttwin.analysis.observer import CHANNELS, ESTIMATES, Observer, truth_check
from hoisttwin.io.synthetic import SYNTH_SAMPLE_S, measured_logs, parse_fault, write_logs
from hoisttwin.params import ParameterError
from hoisttwin.plant.scenario import build_case
from hoisttwin.plant.simulate import simulate

ROTOR_ONLY = ("rotor_angle_rad", "rotor_speed_rad_s")


@pytest.fixture(scope="module")
def short_log():
    """4 s of the 320 kg thesis case on the MuJoCo twin: rest, then the first 2.25 s of the
    trip's acceleration (clock offset 0: the trip starts at 1.75 s log time)."""
    from hoisttwin.io.synthetic import SensorModel

    sc = build_case(load_kg=320, duration_s=4.0, sample_interval_s=SYNTH_SAMPLE_S)
    res = simulate(sc, "mujoco")
    return measured_logs(res, runs=1, seed=3, sensors=SensorModel(clock_offset_s=0.0))[0]


def test_step_equals_run_and_short_log_estimate(short_log):
    cols = {"time_s": short_log.columns["time_s"], **short_log.columns}
    ob = Observer()
    res = ob.run(cols)
    # run() is step() sample by sample from a fresh filter: the same numbers bit for bit.
    ob2 = Observer()
    t = cols["time_s"]
    for i in range(300):
        est = ob2.step(float(t[i]), {k: float(v[i]) for k, v in cols.items() if k != "time_s"})
    assert set(est) == set(Observer.columns)
    for name in ("load_kg", "rope_tension_car_N", "car_position_m_sigma"):
        assert est[name] == res[name][299]
    # Every estimate has a finite value and a positive σ.
    for name in ESTIMATES:
        assert np.isfinite(res[name]).all(), name
        assert (res[f"{name}_sigma"] > 0).all() or name == "rope_slip_m", name
    # 2.25 s of acceleration and the rest before it: the load to within 40 kg (one σ of a
    # short log is ~15 kg), the tension after 2 s within 1.5 % RMS.
    chk = truth_check(res, short_log.truth, after_s=2.0)
    assert abs(chk["load_error_kg"]) < 40.0, chk["load_error_kg"]
    assert chk["estimates"]["rope_tension_car_N"]["rms_error_percent_of_mean"] < 1.5
    assert res.summary["per_sample_time_s"]["median"] < 5e-3
    # The filter's own cost per sample (CPU time: the wall time also counts waiting for a
    # core on a shared machine), against the live link's 5 ms budget.
    assert res.summary["per_sample_cpu_time_s"]["p99"] < 5e-3


def test_given_load_estimates_the_torque_offset(short_log):
    """With the load given (--load), the static torque fixes the offset: 12 N·m injected."""
    res = Observer(load_kg=320.0).run({**short_log.columns})
    off, sig = res["torque_offset_Nm"][-1], res["torque_offset_Nm_sigma"][-1]
    assert sig < 5.0 and abs(off - 12.0) < 3 * sig + 2.0, (off, sig)
    assert res["load_kg_sigma"][-1] == 0.0 and res["load_kg"][-1] == 320.0


def test_slip_episode_is_estimated_with_the_car_position():
    """A kinematic 2 mm slip at rest (synth's slip fault) appears in rope_slip_m within 0.2 s
    with the car position, and not at all from the rotor encoder alone (unobservable)."""
    from hoisttwin.io.synthetic import SensorModel

    sc = build_case(load_kg=320, duration_s=1.7, sample_interval_s=SYNTH_SAMPLE_S)
    res = simulate(sc, "mujoco")
    log = measured_logs(res, seed=5, sensors=SensorModel(clock_offset_s=0.0),
                        faults=(parse_fault("slip:0.8:1.0:2"),))[0]
    t = log.columns["time_s"]
    after = np.searchsorted(t, 1.2)
    with_car = Observer().run({**log.columns})
    s, sig = with_car["rope_slip_m"][after], with_car["rope_slip_m_sigma"][after]
    assert abs(s - 2e-3) < max(3 * sig, 0.3e-3), (s, sig)
    rotor = Observer(channels=ROTOR_ONLY).run({**log.columns})
    assert abs(rotor["rope_slip_m"][after]) < 0.5e-3
    assert rotor["rope_slip_m_sigma"][after] < 0.5e-3  # held at 0: its σ is the walk's


def test_observer_refuses_bad_input():
    with pytest.raises(ParameterError, match="channels: unknown 'car_jerk'"):
        Observer(channels=("car_jerk",))
    with pytest.raises(ParameterError, match="load_kg = 5000"):
        Observer(load_kg=5000.0)
    ob = Observer()
    t = np.arange(300) * 0.005
    with pytest.raises(ParameterError, match="no column 'motor_torque_Nm'"):
        ob.run({"time_s": t, "rotor_angle_rad": 0 * t})
    with pytest.raises(ParameterError, match="no motion channel"):
        ob.run({"time_s": t, "motor_torque_Nm": 0 * t, "car_accel_m_s2": 0 * t})
    with pytest.raises(ParameterError, match="50 samples: expected at least 200"):
        ob.run({"time_s": t[:50], "motor_torque_Nm": 0 * t[:50], "rotor_angle_rad": 0 * t[:50]})
    ob.step(0.0, {"motor_torque_Nm": -1990.0, "rotor_angle_rad": 0.0})
    with pytest.raises(ParameterError, match="expected a finite torque"):
        ob.step(0.005, {"motor_torque_Nm": math.nan, "rotor_angle_rad": 0.0})
    with pytest.raises(ParameterError, match="after the previous sample"):
        ob.step(0.0, {"motor_torque_Nm": -1990.0, "rotor_angle_rad": 0.0})


def test_fault_parsing():
    f = parse_fault("slip:10:10.5:2")
    s, sd, _ = f.at(np.array([9.0, 10.25, 11.0]))
    assert s[0] == 0 and s[2] == pytest.approx(2e-3) and s[1] == pytest.approx(1e-3)
    assert sd[1] == pytest.approx(2e-3 * math.pi / 2 / 0.5 / 2 * 2)  # peak of a cosine ramp
    load = parse_fault("load:5:100")
    assert (load.time_s, load.delta_kg) == (5.0, 100.0)
    # stiffness and brake are synth's (plant_faults=True, tests/test_monitor.py); any other
    # caller refuses them.
    for text, words in (("stiffness:10:0.9", "made in the MuJoCo twin"),
                        ("load:5", "load:T_S:KG"),
                        ("load:5:0", "non-zero"), ("load:0:50", "T_S > 0"),
                        ("brake:50", "not available"), ("wobble:1", "unknown kind"),
                        ("slip:3:2:1", "START_S < END_S")):
        with pytest.raises(ParameterError, match=words):
            parse_fault(text)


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


@pytest.mark.parametrize("args,words", [
    (["--load", "320", "--fault", "stiffness:10:2"], ["FACTOR", "0.3 … 1.5"]),
    (["--load", "320", "--fault", "slip:1:2"], ["expected slip:START_S:END_S:MM"]),
    (["--load", "320", "--noise", "torque=-1"], ["--noise", "≥ 0"]),
    (["--load", "320", "--noise", "wind=1"], ["KEY one of"]),
    (["--load", "9999"], ["load"]),
    (["--load", "320", "--runs", "0"], ["--runs", "≥ 1"]),
    (["--load", "320", "--duration", "5", "--fault", "slip:4:6:2"], ["ends after the run"]),
    (["--load", "320", "--effects", "compare", "--noise", "torque=3"],
     ["--noise: applies to --effects sensors only"]),
])
def test_synth_bad_input(tmp_path, capsys, args, words):
    out = tmp_path / "out"
    _one_line_exit2(capsys, ["synth", *args, "--out", str(out), "--quiet"], words, out)


def _write_log(path, header, rows):
    path.write_text(header + "\n" + "\n".join(",".join(f"{v:g}" for v in r) for r in rows)
                    + "\n")


@pytest.mark.parametrize("kind,words", [
    ("notorque", ["no column 'motor_torque_Nm'"]),
    ("nomotion", ["no motion signal"]),
    ("short", ["rows"]),
    ("channels", ["--channels car_position_m: not in the log"]),
    ("load", ["--load", "kg"]),
])
def test_observe_bad_input(tmp_path, capsys, kind, words):
    n = 100 if kind == "short" else 400
    t = np.arange(n) * 0.005
    f = tmp_path / "log.csv"
    extra: list[str] = []
    if kind == "notorque":
        _write_log(f, "time_s,rotor_angle_rad", np.column_stack([t, 0 * t]))
    elif kind == "nomotion":
        _write_log(f, "time_s,motor_torque_Nm,car_accel_m_s2", np.column_stack([t, 0 * t, 0 * t]))
    else:
        _write_log(f, "time_s,rotor_angle_rad,motor_torque_Nm",
                   np.column_stack([t, 0 * t, 0 * t - 1990]))
        if kind == "channels":
            extra = ["--channels", "car_position_m"]
        if kind == "load":
            extra = ["--load", "-3"]
    out = tmp_path / "out"
    _one_line_exit2(capsys, ["observe", str(f), "--out", str(out), "--quiet", *extra], words,
                    out)


def test_observe_cli_on_short_synth_log(short_log, tmp_path, capsys):
    d = tmp_path / "logs"
    write_logs([short_log], d)
    out = tmp_path / "obs"
    assert cli.main(["observe", str(d / "synthetic_run_1.csv"), "--out", str(out),
                     "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert {"load_estimate_kg", "load_estimate_sigma_kg", "observability", "truth_check",
            "channels_used"} <= set(s)
    header = (out / "estimates.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time_s" and "rope_tension_car_N_sigma" in header
    assert (out / "channels.png").stat().st_size > 10_000
    assert (out / "virtual_sensors.png").stat().st_size > 10_000


# -- the accuracy, over loads and seeds (slow: three MuJoCo runs of 50 s) ---------
LOADS_KG = (0.0, 700.0, 1385.0)
SEEDS = (1, 2)


@pytest.fixture(scope="module")
def full_logs():
    out = {}
    for load in LOADS_KG:
        sc = build_case(load_kg=load, sample_interval_s=SYNTH_SAMPLE_S)
        res = simulate(sc, "mujoco")
        for seed in SEEDS:
            out[load, seed] = measured_logs(res, runs=1, seed=seed)[0]
    return out


@pytest.mark.slow
@pytest.mark.parametrize("channels", [CHANNELS, ROTOR_ONLY], ids=["all", "rotor+torque"])
def test_accuracy_over_loads_and_seeds(full_logs, channels):
    rows = []
    for (load, seed), log in full_logs.items():
        res = Observer(channels=channels).run({**log.columns})
        chk = truth_check(res, log.truth, after_s=2.0)
        t = chk["estimates"]["rope_tension_car_N"]
        rows.append((load, seed, chk["load_error_kg"], res.summary["load_estimate_sigma_kg"],
                     t["rms_error_percent_of_mean"], t["coverage_1sigma"],
                     chk["estimates"]["load_kg"]["coverage_1sigma"],
                     res.summary["per_sample_time_s"]["median"],
                     res.summary["per_sample_time_s"]["p99"],
                     res.summary["per_sample_cpu_time_s"]["p99"]))
    print("\nload seed load_err sigma T_rms% T_cov load_cov median_s p99_s cpu_p99_s")
    for r in rows:
        print(" ".join(f"{v:.4g}" for v in r))
    for load, seed, err, _sig, rms, *_ in rows:
        assert abs(err) <= 20.0, (load, seed, err)
        assert rms <= 1.5, (load, seed, rms)


@pytest.mark.slow
def test_compare_reads_synth_logs(full_logs, tmp_path, capsys):
    """``hoisttwin compare`` works on ``synth``'s logs (it ignores torque and accelerometer)
    and recovers the injected clock offset (0.35 s) to 2 ms, as test_compare.py does."""
    d = tmp_path / "logs"
    write_logs([full_logs[700.0, 1]], d)
    out = tmp_path / "cmp"
    assert cli.main(["compare", str(d / "synthetic_run_1.csv"), "--load", "700", "--out",
                     str(out), "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    offset = s["alignment"]["per_file"][0]["time_offset_s"]
    assert abs(offset - 0.35) < 2e-3, offset
