"""The hoistway on the segmented MuJoCo twin (docs/segmented_twin.md, docs/hoistway_chain.md
§5): i:1 roping, compensation ropes and travelling cable on the end bodies, the tie-down and
the deflector, against the analytic chain model with the same 20 links and hand formulas.

Tolerances: car position against the analytic chain model 50 µm (the issue-20 target); 2:1
rotor speed 2·v/r within 1e-4 and the static tension per fall within 0.5 % (as the analytic
chain's test); the emergency stop's stopping distance within 1 %; the static start of a
2:1 machine with tie-down and cable at rest within 1e-8 m.
"""

from __future__ import annotations

import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin.errors import ParameterError
from hoisttwin.params import load_params
from hoisttwin.plant import segmented as sg
from hoisttwin.plant.analytic_chain import simulate_analytic_chain

G = 9.81
SEGMENTS = 20
#: 2:1 on the thesis machine with compensation, a tie-down and a travelling cable.
HOISTWAY = {"roping.ratio": 2, "compensation.mass_per_length_kg_m": 20.0,
            "compensation.tension_sheave_mass_kg": 600.0, "compensation.hang_below_m": 2.0,
            "travelling_cable.mass_per_length_kg_m": 2.0, "travelling_cable.hang_point_m": 20.0,
            "travelling_cable.loop_below_car_m": 0.5}
TIE_DOWN = {**HOISTWAY, "compensation.tie_down": True, "compensation.axial_stiffness_N": 4e7,
            "compensation.tie_down_clearance_m": 0.05, "compensation.tie_down_force_limit_N": 5e4}


def _at(result: ht.RunResult, name: str, t_s: float) -> float:
    i = int(np.searchsorted(result["time_s"], t_s))
    return float(result[name][i])


def _both(sc, **kw) -> tuple[ht.RunResult, ht.RunResult]:
    """The analytic chain model and the segmented twin, 20 links each."""
    return (simulate_analytic_chain(sc, segments=SEGMENTS),
            sg.simulate_segmented(sc, segments=SEGMENTS, **kw))


def test_segmented_twin_refuses_the_moving_tension_sheave():
    """The N-link ropes keep the tension sheave's weight only: the moving sheave is refused
    in one line naming the field and what to use."""
    sc = ht.build_case(case="rated", params="highrise_6ms",
                       overrides={"compensation.sheave_model": "moving"}, duration_s=1.0)
    with pytest.raises(ParameterError, match=r"compensation.sheave_model = 'moving'"):
        ht.simulate(sc, "mujoco", rope="segments")


def test_hoistway_static_start_holds_still_and_matches_the_chain():
    """2:1 + compensation with a tie-down + travelling cable, at rest for 1 s: the twin does
    not move (1e-8 m) and sits where the analytic chain model does (1e-9 m); the tension
    per fall at the sheave is (car + load + what hangs below)·g/2 + ρA·g·L within 1e-6."""
    sc = ht.build_case(case="case2", overrides=TIE_DOWN, profile="static", duration_s=1.0)
    a, m = _both(sc)
    for col in ("car_position_m", "counterweight_position_m", "stator_vertical_m"):
        assert np.ptp(m[col]) < 1e-8, col
        assert abs(m[col][0] - a[col][0]) < 1e-9, col
    p = sc.params
    from hoisttwin.plant.chain_ropes import SegmentedRopes

    ro = SegmentedRopes(p, sc.load_kg, SEGMENTS, hoistway=True)
    q4 = float(m["car_position_m"][0])
    L = p.rope.length_beyond_travel_m - q4
    hand = ro.body_mass("car", q4) * G / 2 + p.rope.mass_per_length_kg_m * G * L
    assert m["rope_tension_car_N"][-1] == pytest.approx(hand, rel=1e-6)


def test_hoistway_compiled_equals_python():
    """The same 2 s of a 2:1 trip with compensation, tie-down and cable on both callbacks:
    the car position within 1e-12 m (the same per-step body, compiled)."""
    sc = ht.build_case(case="case2", overrides=TIE_DOWN, duration_s=2.5)
    py = sg.simulate_segmented(sc, segments=SEGMENTS, callback="python")
    co = sg.simulate_segmented(sc, segments=SEGMENTS, callback="compiled")
    assert co.solver["callback"] != "Python"
    assert np.max(np.abs(py["car_position_m"] - co["car_position_m"])) < 1e-12


@pytest.mark.slow
def test_two_to_one_rotor_speed_and_tension_per_fall_on_the_twin():
    """2:1 on the twin's 20-link ropes, the thesis trip: at constant 6 m/s the rotor turns at
    2·v/r (1e-4); the static tension per fall where the rope leaves the sheave is
    (m_c + m_L)·g/2 + ρA·g·L at the top and the bottom landing within 0.5 %; the car within
    50 µm of the analytic chain model."""
    from test_hoistway import assert_two_to_one_speed_and_tensions

    sc = ht.build_case(case="case2", overrides={"roping.ratio": 2}, duration_s=20.0)
    a, r = _both(sc)
    assert_two_to_one_speed_and_tensions(r, 19.5)
    assert np.max(np.abs(r["car_position_m"] - a["car_position_m"])) < 50e-6


@pytest.mark.slow
@pytest.mark.parametrize("machine", ["highrise_6ms", "mrl_2to1_1p6ms"])
def test_hoistway_machines_case_run_match_the_analytic_chain(machine):
    """The shipped hoistway machines (deflector, full compensation with a tie-down and a
    travelling cable at 1:1; 2:1 with a travelling cable), rated load, the case run: the
    car position within 50 µm of the analytic chain model, the rotor speed within 1e-3 of
    its peak, and the twin's energy balance within 1e-3 of the gross motor work."""
    sc = ht.build_case(case="rated", params=load_params(machine))
    a, m = _both(sc, track_energy=True)
    assert np.max(np.abs(m["car_position_m"] - a["car_position_m"])) < 50e-6
    w = np.max(np.abs(a["rotor_speed_rad_s"]))
    assert np.max(np.abs(m["rotor_speed_rad_s"] - a["rotor_speed_rad_s"])) < 1e-3 * w
    assert abs(m.summary()["energy_balance"]["residual_rel_gross_motor_work"]) < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("machine", ["highrise_6ms", "mrl_2to1_1p6ms"])
def test_emergency_stop_on_the_hoistway_machines(machine):
    """An emergency stop at rated speed on the hoistway machines (brake, drive off): the
    stopping distance within 1 % of the analytic chain model's."""
    p = load_params(machine)
    t_stop = 6.0 + p.profile.speed_max_m_s / p.profile.accel_max_m_s2
    sc = ht.build_case(case="rated", params=p, duration_s=t_stop + 10.0,
                       events=[(t_stop, "emergency_stop")])
    a, m = _both(sc)
    da = a.readouts.events["events"][0]["stopping_distance_m"]
    dm = m.readouts.events["events"][0]["stopping_distance_m"]
    assert a.readouts.events["events"][0]["stopped"] and da > 0.1
    assert dm == pytest.approx(da, rel=0.01)


def test_two_to_one_car_rope_mode_on_the_twin_closed_form():
    """`hoisttwin modes --params mrl_2to1_1p6ms --rope segments --model mujoco`, rated load:
    the first car-rope mode at the top, middle and bottom of the travel against the 2:1
    suspension's β·tan β = i·ρA·L/M (docs/hoistway_chain.md §2) within 0.3 %, as the
    analytic chain model's test (measured −0.11 %, −0.013 %, −0.008 %)."""
    from test_hoistway import assert_two_to_one_car_rope_modes

    assert_two_to_one_car_rope_modes("mujoco")


def test_run_command_on_a_hoistway_machine(tmp_path, capsys):
    """`hoisttwin run --params mrl_2to1_1p6ms --model mujoco --rope segments` runs (exit 0,
    the segmented twin's solver record); the moving tension sheave on it is refused: exit 2,
    one line on stderr naming the field, no output folder."""
    import json

    from hoisttwin.cli import main

    out = tmp_path / "r"
    assert main(["run", "--params", "mrl_2to1_1p6ms", "--case", "rated", "--duration", "1",
                 "--model", "mujoco", "--rope", "segments", "--quiet",
                 "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["solver"]["rope"] == "segments" and s["solver"]["method"] == "implicitfast"
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["run", "--params", "highrise_6ms", "--set", "compensation.sheave_model=moving",
              "--case", "rated", "--duration", "1", "--model", "mujoco", "--rope", "segments",
              "--quiet", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "compensation.sheave_model = 'moving'" in err[0]
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_tie_down_jump_after_the_counterweight_strike_on_the_twin():
    """The counterweight strike of tests/test_hoistway.py's ``_jump_case`` (the 6 m/s
    machine, empty car, drive lost near the top; hydraulic buffers, tie-down) on the twin's
    20-link ropes at half the default step: the car's jump and the tie-down's peak force
    within 1 % of the analytic chain model's (measured 4e-5 and 3e-6: 1.2633 m, 181.1 kN);
    the energy balance within 1e-3 of the dissipated work (measured 5.6e-4). At the default
    step the run diverges at 7.10 s (the rope slackening after the strike, as with
    stall_car: docs/segmented_twin.md) and is run again at half of it (solver
    ``step_retries``)."""
    from test_hoistway import _jump, _jump_case

    a = ht.simulate(_jump_case(True), "analytic", rope="segments", rope_segments=SEGMENTS)
    m = ht.simulate(_jump_case(True), "mujoco", rope="segments", rope_segments=SEGMENTS,
                    track_energy=True)
    assert m.solver["timestep_s"] == 6.25e-5
    assert m.solver["step_retries"] == [{"timestep_s": 1.25e-4, "because": "diverged"}]
    (va, ja), (vm, jm) = _jump(a), _jump(m)
    assert vm == pytest.approx(va, rel=1e-3)
    assert jm == pytest.approx(ja, rel=0.01)
    assert np.max(m["tie_down_force_N"]) == pytest.approx(np.max(a["tie_down_force_N"]),
                                                          rel=0.01)
    eb = m.summary()["energy_balance"]
    assert abs(eb["residual_J"]) < 1e-3 * max(eb["motor_work_gross_J"], eb["dissipated_J"])


@pytest.mark.slow
@pytest.mark.parametrize("kw", [{"start": "zero"}, {"events": [(2.5, "stall_car")]}],
                         ids=["zero_start", "stall_car"])
def test_two_to_one_zero_start_and_held_car_match_the_analytic_chain(kw):
    """The zero start (q3 = i·p/r, every link unstretched) and a car stalled while running on
    the 2:1 thesis machine, 3 s at the slack step: the car position within 50 µm and the
    peak car-rope tension within 1 % of the analytic chain model (measured 0.53 µm / 0.07 %,
    0.06 µm / 1e-14)."""
    sc = ht.build_case(case="case2", overrides={"roping.ratio": 2}, duration_s=3.0, **kw)
    a, m = _both(sc)
    assert np.max(np.abs(m["car_position_m"] - a["car_position_m"])) < 50e-6
    assert np.max(m["rope_tension_car_N"]) == pytest.approx(np.max(a["rope_tension_car_N"]),
                                                            rel=0.01)
