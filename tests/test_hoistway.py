"""The hoistway beyond the thesis: 2:1 roping, compensation ropes, travelling cable and the
deflector sheave (docs/hoistway.md), against hand formulas, on both backends."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin.analysis.sensors import en81_50_checks, static_landing_check
from hoisttwin.errors import ParameterError
from hoisttwin.params import deflector_wrap_angle_deg, thesis_params

G = 9.81
#: The thesis trip: at rest until ~1.7 s, top to bottom landing, at rest again from ~17 s.
DURATION_S = 20.0


def _run(overrides: dict, model: str, load: str = "case1", **kw) -> ht.RunResult:
    sc = ht.build_case(case=load, overrides=overrides, duration_s=DURATION_S, **kw)
    return ht.simulate(sc, model)


def _at(result: ht.RunResult, name: str, t_s: float) -> float:
    i = int(np.searchsorted(result["time_s"], t_s))
    return float(result[name][i])


# -- 2:1 roping -------------------------------------------------------------------------------
def assert_two_to_one_speed_and_tensions(r: ht.RunResult, t_bottom_s: float) -> None:
    """The thesis machine at 2:1, case 2, the thesis trip: at constant 6 m/s (10 s) the rotor
    turns at 2·v/r (1e-4); at rest at the top (1 s) and the bottom (``t_bottom_s``) the
    static tension per fall at the sheave is (m_c + m_L)·g/2 + ρA·g·L_fall within 0.5 %."""
    p = thesis_params()
    v = _at(r, "car_speed_m_s", 10.0)
    assert v == pytest.approx(-6.0, abs=1e-3)
    assert _at(r, "rotor_speed_rad_s", 10.0) == pytest.approx(2 * v / 0.2, rel=1e-4)
    rhoA, L0, travel = p.rope.mass_per_length_kg_m, p.rope.length_beyond_travel_m, \
        p.rope.travel_m
    load = p.cases["case2"]
    for t, q4 in ((1.0, 0.0), (t_bottom_s, -travel)):
        assert abs(_at(r, "car_speed_m_s", t)) < 1e-3  # at rest
        hand_car = (p.car.car_mass_kg + load) * G / 2 + rhoA * G * (L0 - q4)
        hand_cw = p.car.counterweight_mass_kg * G / 2 + rhoA * G * (L0 + travel + q4)
        assert _at(r, "rope_tension_car_N", t) == pytest.approx(hand_car, rel=5e-3)
        assert _at(r, "rope_tension_cw_N", t) == pytest.approx(hand_cw, rel=5e-3)


def assert_two_to_one_car_rope_modes(method: str) -> None:
    """``modes --rope segments`` (``method``) on the 2:1 machine, rated load: the first
    car-rope frequency at the top, middle and bottom against the 2:1 suspension's closed
    form (:func:`two_to_one_frequencies_Hz`) within 0.3 %."""
    from hoisttwin.analysis.modes import modes_along_travel
    from hoisttwin.params import load_params
    from hoisttwin.plant.chain_ropes import SegmentedRopes

    p = load_params("mrl_2to1_1p6ms")
    sc = ht.build_case(case="rated", params=p)
    pos = [0.0, -22.5, -45.0]
    sets = modes_along_travel(sc, pos, method=method, rope="segments", segments=SEGMENTS)
    ro = SegmentedRopes(p, sc.load_kg, SEGMENTS, hoistway=True)
    for q4, ms in zip(pos, sets, strict=True):
        f1 = next(m.frequency_Hz for m in ms.modes if m.family == "car_rope" and m.order == 1)
        hand = two_to_one_frequencies_Hz(ro.lengths(q4)["car"], ro.body_mass("car", q4), 2,
                                         p.rope.axial_stiffness_N, p.rope.mass_per_length_kg_m)
        assert f1 == pytest.approx(hand[0], rel=3e-3), q4


@pytest.mark.parametrize("model", ["analytic", "mujoco"])
def test_two_to_one_rotor_speed_and_tension_per_fall(model):
    """2:1: at constant 6 m/s the rotor turns at 2·v/r = 60 rad/s (r = 0.2 m), and the static
    tension per fall at the sheave is (m_c + m_L)·g/2 + ρA·g·L_fall (one fall's weight hangs
    below the sheave), at the top and at the bottom landing, within 0.5 %."""
    assert_two_to_one_speed_and_tensions(_run({"roping.ratio": 2}, model, load="case2"),
                                         DURATION_S - 0.5)


def test_two_to_one_static_landing_check_is_per_fall():
    """The hand calculation's tensions are per fall (half of 1:1's), their ratio unchanged
    only where the rope masses do not matter: the side masses include i·ρA·L."""
    p = thesis_params()
    one = static_landing_check(p, 320.0)
    two = static_landing_check(p.replace({"roping.ratio": 2}), 320.0)
    rhoA, L0 = p.rope.mass_per_length_kg_m, p.rope.length_beyond_travel_m
    hand = (p.car.car_mass_kg + 320.0) * G / 2 + rhoA * G * L0
    assert two["top"]["rope_tension_car_N"] == pytest.approx(hand, rel=1e-12)
    assert one["top"]["rope_tension_car_N"] == pytest.approx(2 * hand - rhoA * G * L0,
                                                             rel=1e-12)


def test_two_to_one_emergency_braking_mu_uses_rope_speed():
    """EN 81-50's μ = 0.1/(1 + v/10) takes the rope speed, i·v."""
    p = thesis_params().replace({"roping.ratio": 2})
    eb = {c["name"]: c for c in en81_50_checks(p)}["emergency braking, empty car up"]
    assert eb["friction_coefficient"] == pytest.approx(0.1 / (1 + 12.0 / 10.0))


# -- compensation and travelling cable ----------------------------------------------------
def _sheave_difference(tensions: dict) -> float:
    return tensions["rope_tension_cw_N"] - tensions["rope_tension_car_N"]


def test_full_compensation_balances_hand():
    """Full compensation (ρ_c = ρA): the static difference of the sheave tensions changes
    from car at top to car at bottom by < 3 % of what it changes without (2·ρA·g·travel,
    11.9 kN for the thesis ropes); the hand calculation."""
    p = thesis_params()
    rhoA, travel = p.rope.mass_per_length_kg_m, p.rope.travel_m
    assert 2 * rhoA * G * travel == pytest.approx(11.9e3, rel=0.01)
    bare = static_landing_check(p, 0.0)
    full = static_landing_check(p.replace({"compensation.mass_per_length_kg_m": rhoA,
                                      "compensation.tension_sheave_mass_kg": 800.0,
                                      "compensation.hang_below_m": 3.0}), 0.0)
    change_bare = _sheave_difference(bare["top"]) - _sheave_difference(bare["bottom"])
    change_full = _sheave_difference(full["top"]) - _sheave_difference(full["bottom"])
    assert change_bare == pytest.approx(2 * rhoA * G * travel, rel=1e-9)
    assert abs(change_full) < 0.03 * abs(change_bare)


def compensation_balance(run: Any) -> dict[str, float]:
    """Change of the static sheave-tension difference T_cw − T_car from the car at the top
    (1 s) to the car at the bottom (the end), N, without ("bare") and with full
    compensation ("full"); ``run(overrides)`` gives the thesis trip's RunResult."""
    rhoA = thesis_params().rope.mass_per_length_kg_m
    comp = {"compensation.mass_per_length_kg_m": rhoA,
            "compensation.tension_sheave_mass_kg": 800.0, "compensation.hang_below_m": 3.0}
    diffs = {}
    for label, over in (("bare", {}), ("full", comp)):
        r = run(over)
        top = _at(r, "rope_tension_cw_N", 1.0) - _at(r, "rope_tension_car_N", 1.0)
        bottom = (_at(r, "rope_tension_cw_N", DURATION_S - 0.5)
                  - _at(r, "rope_tension_car_N", DURATION_S - 0.5))
        diffs[label] = top - bottom
    return diffs


@pytest.mark.parametrize("model", ["analytic", "mujoco"])
def test_full_compensation_balances_simulated(model):
    """The same in a run (at rest at the top, then at the bottom), both backends."""
    diffs = compensation_balance(lambda over: _run(over, model))
    rhoA, travel = thesis_params().rope.mass_per_length_kg_m, thesis_params().rope.travel_m
    assert diffs["bare"] == pytest.approx(2 * rhoA * G * travel, rel=0.01)
    assert abs(diffs["full"]) < 0.03 * diffs["bare"]


def test_compensation_and_cable_masses_hand():
    """What hangs below: the car carries the compensation rope under it plus half the
    tension sheave, and half of every metre of travelling cable it rises; the counterweight
    the compensation rope under it plus half the sheave."""
    p = thesis_params().replace({
        "compensation.mass_per_length_kg_m": 6.0, "compensation.tension_sheave_mass_kg": 900.0,
        "compensation.hang_below_m": 2.5, "travelling_cable.mass_per_length_kg_m": 1.5,
        "travelling_cable.hang_point_m": 25.0, "travelling_cable.loop_below_car_m": 0.8})
    rhoA, L0, travel = p.rope.mass_per_length_kg_m, p.rope.length_beyond_travel_m, \
        p.rope.travel_m
    st = static_landing_check(p, 100.0)
    m_car_bottom = p.car.car_mass_kg + 100.0 + rhoA * (L0 + travel) + 6.0 * 2.5 + 450.0 \
        + 1.5 * 0.8
    m_car_top = p.car.car_mass_kg + 100.0 + rhoA * L0 + 6.0 * (2.5 + travel) + 450.0 \
        + 1.5 * (0.8 + travel / 2)
    m_cw_top = p.car.counterweight_mass_kg + rhoA * (L0 + travel) + 6.0 * 2.5 + 450.0
    assert st["bottom"]["car_side_mass_kg"] == pytest.approx(m_car_bottom, rel=1e-12)
    assert st["top"]["car_side_mass_kg"] == pytest.approx(m_car_top, rel=1e-12)
    assert st["top"]["cw_side_mass_kg"] == pytest.approx(m_cw_top, rel=1e-12)


def test_compensation_lowers_the_emergency_braking_need():
    """With full compensation the f/μ emergency braking needs drops (the issue's 2.70 →
    about 2.03 with its assumptions; here, for the empty car going up at 0.5 m/s²)."""
    p = thesis_params()
    need = {}
    for label, q in (("bare", p), ("full", p.replace(
            {"compensation.mass_per_length_kg_m": p.rope.mass_per_length_kg_m}))):
        checks = {c["name"]: c for c in en81_50_checks(q)}
        need[label] = checks["emergency braking, empty car up"]["groove_factor_limit"]
    assert need["full"] < 0.6 * need["bare"]
    assert 1.9 < need["full"] < 2.2


# -- energy and the two backends ------------------------------------------------------------
HOISTWAY = {"roping.ratio": 2, "compensation.mass_per_length_kg_m": 20.0,
            "compensation.tension_sheave_mass_kg": 600.0, "compensation.hang_below_m": 2.0,
            "travelling_cable.mass_per_length_kg_m": 2.0, "travelling_cable.hang_point_m": 20.0,
            "travelling_cable.loop_below_car_m": 0.5}


@pytest.mark.slow
def test_hoistway_energy_balance_and_backends_agree():
    """2:1 roping with compensation and a travelling cable: the energy balance closes on
    both backends (1e-3 of the motor work, as the thesis machine), and MuJoCo and the
    analytic model agree in car position within 5 µm and in tensions within 0.1 % (measured:
    residuals 3e-8 and 2e-5, 0.8 µm, 0.03 %)."""
    sc = ht.build_case(case="case2", overrides=HOISTWAY, duration_s=DURATION_S)
    ra = ht.simulate(sc, "analytic")
    rm = ht.simulate(sc, "mujoco", track_energy=True)
    for r in (ra, rm):
        eb = r.summary()["energy_balance"]
        assert abs(eb["residual_rel_gross_motor_work"]) < 1e-3, eb
    t = ra["time_s"]
    assert np.array_equal(t, rm["time_s"])
    assert np.max(np.abs(ra["car_position_m"] - rm["car_position_m"])) < 5e-6
    for name in ("rope_tension_car_N", "rope_tension_cw_N"):
        scale = np.max(np.abs(ra[name]))
        assert np.max(np.abs(ra[name] - rm[name])) < 1e-3 * scale


# -- deflector sheave --------------------------------------------------------------------------
def test_deflector_wrap_angle_geometry():
    """Equal radii: the common tangent is parallel to the line of centres, so the rope
    leaves the sheave atan(dy/dx) below the horizontal: α = 90° + atan(dy/dx). Unequal radii
    against the closed form θ = asin((r_d − r)/D) − atan2(dy, dx)."""
    p = thesis_params()
    ro = p.replace({"roping.deflector_radius_m": 0.2, "roping.deflector_horizontal_m": 0.8,
                    "roping.deflector_vertical_m": 0.6,
                    "traction.wrap_angle_deg": 90 + math.degrees(math.atan(0.75))}).roping
    assert deflector_wrap_angle_deg(0.2, ro) == pytest.approx(
        90 + math.degrees(math.atan(0.6 / 0.8)), abs=1e-9)
    alpha = 90 + math.degrees(math.atan2(0.6, 0.8) - math.asin(0.1 / 1.0))
    q = p.replace({"roping.deflector_radius_m": 0.3, "roping.deflector_horizontal_m": 0.8,
                   "roping.deflector_vertical_m": 0.6, "traction.wrap_angle_deg": alpha})
    assert deflector_wrap_angle_deg(0.2, q.roping) == pytest.approx(alpha, abs=1e-9)
    with pytest.raises(ParameterError, match=r"traction.wrap_angle_deg = 180: the deflector"):
        p.replace({"roping.deflector_radius_m": 0.3, "roping.deflector_horizontal_m": 0.8,
                   "roping.deflector_vertical_m": 0.6})


def test_deflector_inertia_reaches_both_backends():
    """J_d·(r/r_d)² on the rotor: in the analytic record and the MuJoCo sheave body."""
    from hoisttwin.plant.analytic import AnalyticModel
    from hoisttwin.plant.mujoco_twin import MujocoTwin

    p = thesis_params()
    alpha = 90 + math.degrees(math.atan2(0.6, 0.8) - math.asin(0.05 / 1.0))
    over = {"roping.deflector_radius_m": 0.25, "roping.deflector_horizontal_m": 0.8,
            "roping.deflector_vertical_m": 0.6, "roping.deflector_inertia_kg_m2": 4.0,
            "traction.wrap_angle_deg": alpha}
    sc = ht.build_case(case="case1", overrides=over, duration_s=1.0)
    J = p.machine.rotor_inertia_kg_m2 + 4.0 * (0.2 / 0.25) ** 2
    assert AnalyticModel(sc).J2 == pytest.approx(J, rel=1e-12)
    twin = MujocoTwin(sc)
    body = twin.model.body("sheave")
    assert float(body.inertia[1]) == pytest.approx(J, rel=1e-12)


# -- bad input ------------------------------------------------------------------------------
@pytest.mark.parametrize("key, value, match", [
    ("roping.ratio", 3, r"roping.ratio = 3: expected 1 \(1:1 roping\) or 2"),
    ("roping.ratio", 1.5, r"roping.ratio = 1.5: expected 1"),
    ("compensation.tie_down", "yes", r"compensation.tie_down = 'yes': expected true or false"),
    ("compensation.tie_down_force_limit_N", 5e3, "expected 0 with compensation.tie_down"),
    ("travelling_cable.hang_point_m", 80.0, "expected a height within the travel"),
    ("compensation.mass_per_length_kg_m", -1.0, "compensation.mass_per_length_kg_m = -1.0"),
])
def test_hoistway_bad_values(key, value, match):
    with pytest.raises(ParameterError, match=match):
        thesis_params().replace({key: value})


def test_thesis_files_unchanged_by_the_hoistway_sections():
    """A machine without the new sections writes none (saved runs, sweep hashes)."""
    d = thesis_params().to_dict()
    assert not {"roping", "compensation", "travelling_cable"} & set(d)
    two = thesis_params().replace({"roping.ratio": 2}).to_dict()
    assert two["roping"]["ratio"] == 2 and "compensation" not in two


# -- the tie-down of the compensation's tension sheave ----------------------------------------
def test_tie_down_law_hand():
    """The loop held by the tie-down: free (0) until car and counterweight part by e0, then
    k·e + c·ė with k = E·A/(2·hang_below + L_tot) (the highrise machine: 4.1e7/158 N/m)."""
    from hoisttwin.params import load_params
    from hoisttwin.plant.core.laws import tie_down_tension
    from hoisttwin.plant.ropes import tie_down_stiffness

    p = load_params("highrise_6ms")
    k, c = tie_down_stiffness(p)
    assert k == pytest.approx(4.1e7 / 158.0, rel=1e-12)
    assert c == pytest.approx(1e-4 * k, rel=1e-12)
    e0 = 0.1
    assert tie_down_tension(0.05, -0.04, 1.0, 0.0, e0, k, c) == 0.0  # parted by 0.09 < e0
    assert tie_down_tension(0.2, -0.1, 0.5, -0.5, e0, k, c) == pytest.approx(k * 0.2 + c * 1.0)
    assert tie_down_tension(0.2, -0.1, -1e5, 0.0, e0, k, c) == 0.0  # tension only


def _jump_case(tie_down: bool):
    """Empty car running up near the top loses its drive torque (no brake): the heavier
    counterweight drives it on until the counterweight strikes its buffer at ~4 m/s."""
    over = {} if tie_down else {"compensation.tie_down": False,
                                "compensation.tie_down_force_limit_N": 0.0}
    return ht.build_case(load_kg=0.0, params="highrise_6ms", overrides=over,
                         start_position_m=-12.0, trips=[(0.5, 11.0)], duration_s=10.0,
                         events=[(4.5, "drive_fault", None)])


def _jump(r):
    fw = np.asarray(r["counterweight_buffer_force_N"])
    k = int(np.nonzero(fw > 0.0)[0][0])
    return float(r["car_speed_m_s"][k]), float(np.max(r["car_position_m"][k:])
                                               - r["car_position_m"][k])


@pytest.mark.slow
def test_tie_down_limits_the_car_jump_both_backends():
    """After the counterweight strikes its buffer at ~4 m/s the car jumps on; the tie-down
    holds it back by stretching the compensation loop: measured 1.18 m against 1.72 m
    without (the shipped hydraulic buffers). MuJoCo and the analytic model agree on the jump
    within 1 % and on the peak tie-down force within 2 % (measured 0.01 %, 0.001 %); the
    energy balance closes to 1e-3 of the larger of the motor's gross work and the
    dissipated work (the buffer's: measured 7e-6 analytic, 7e-4 MuJoCo, whose explicit step
    integrates the orifice force per step); the force beyond the device's 50 kN limit is a
    warning."""
    ra = ht.simulate(_jump_case(True), "analytic")
    rm = ht.simulate(_jump_case(True), "mujoco", track_energy=True)
    free = ht.simulate(_jump_case(False), "analytic")
    v_a, jump_a = _jump(ra)
    v_m, jump_m = _jump(rm)
    assert v_a == pytest.approx(4.0, abs=0.1)
    assert jump_m == pytest.approx(jump_a, rel=0.01)
    assert "tie_down_force_N" not in free.columns
    assert _jump(free)[1] > 1.3 * jump_a
    fa, fm = float(np.max(ra["tie_down_force_N"])), float(np.max(rm["tie_down_force_N"]))
    assert fm == pytest.approx(fa, rel=0.02)
    for r in (ra, rm):
        eb = r.summary()["energy_balance"]
        scale = max(eb["motor_work_gross_J"], eb["dissipated_J"])
        assert abs(eb["residual_J"]) < 1e-3 * scale, eb
        assert any(w.startswith("tie_down_force_N") for w in r.readouts.warnings)


def test_set_roping_ratio_on_the_command_line(tmp_path):
    """--set roping.ratio=2 (and a switch as true/false) on a machine file without the
    section: the run's summary carries the section."""
    import json

    from hoisttwin.cli import main
    from hoisttwin.cli.options import override

    assert override("compensation.tie_down=true") == ("compensation.tie_down", True)
    assert override("roping.ratio=2") == ("roping.ratio", 2.0)
    out = tmp_path / "two"
    assert main(["run", "--case", "case1", "--set", "roping.ratio=2", "--duration", "2",
                 "--quiet", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["parameters"]["roping"]["ratio"] == 2


# -- the hoistway on the analytic N-link ropes (docs/hoistway.md §6) ---------------------------
SEGMENTS = 20


def _chain(overrides: dict, load: str = "case1", **kw) -> ht.RunResult:
    sc = ht.build_case(case=load, overrides=overrides, duration_s=DURATION_S, **kw)
    return ht.simulate(sc, "analytic", rope="segments", rope_segments=SEGMENTS)


def test_chain_two_to_one_rotor_speed_and_tension_per_fall():
    """2:1 on 20-link ropes: at constant 6 m/s the rotor turns at 2·v/r (1e-4), and the
    static tension per fall where the rope leaves the sheave is (m_c + m_L)·g/2 + ρA·g·L
    at the top and the bottom landing within 0.5 % (measured: 0 and 0.06 %, the residual
    rope oscillation after the stop)."""
    assert_two_to_one_speed_and_tensions(_chain({"roping.ratio": 2}, load="case2"),
                                         DURATION_S - 0.5)


def test_chain_full_compensation_balances():
    """Full compensation on 20-link ropes: the static difference of the sheave tensions,
    car at top vs car at bottom, changes by < 3 % of 2·ρA·g·travel (11.9 kN), against
    ≈ 100 % without compensation."""
    diffs = compensation_balance(_chain)
    rhoA, travel = thesis_params().rope.mass_per_length_kg_m, thesis_params().rope.travel_m
    assert diffs["bare"] == pytest.approx(2 * rhoA * G * travel, rel=0.01)
    assert abs(diffs["full"]) < 0.03 * 2 * rhoA * G * travel


TIE_DOWN = {**HOISTWAY, "compensation.tie_down": True, "compensation.axial_stiffness_N": 4e7,
            "compensation.tie_down_clearance_m": 0.05, "compensation.tie_down_force_limit_N": 5e4}


def test_chain_hoistway_compiled_equals_python_and_holds_still():
    """2:1, compensation with a tie-down and a travelling cable on N-link ropes: the
    compiled right-hand side gives the Python one's bits (random states near the static
    equilibrium, the tie-down stretched in some), and the static start does not move
    (1e-9 m) for N = 1, 2, 20."""
    from hoisttwin.plant.analytic_chain import ChainModel, simulate_analytic_chain
    from hoisttwin.plant.core import chain, compiled
    from hoisttwin.plant.core.lumped import P_TD

    sc = ht.build_case(case="case2", overrides=TIE_DOWN, duration_s=1.0, buffers=True,
                       events=[(0.5, "emergency_stop")])
    m = ChainModel(sc, 6)
    assert m.P[P_TD] == 1.0
    x0 = m.initial_state()
    rng = np.random.default_rng(21)
    for _ in range(50):
        x = x0 + rng.normal(0.0, 1e-3, x0.size)
        a, b = np.empty(x.size), np.empty(x.size)
        compiled.chain_rhs(0.2, x, m.P, m.D, m.n, *m._tables, np.zeros((4, m.n)), a)
        chain.chain_rhs(0.2, x, m.P, m.D, m.n, *m._tables, np.zeros((4, m.n)), b)
        assert np.array_equal(a, b)
    still = ht.build_case(case="case2", overrides=TIE_DOWN, profile="static", duration_s=1.0)
    for n in (1, 2, 20):
        r = simulate_analytic_chain(still, segments=n)
        for col in ("car_position_m", "counterweight_position_m", "stator_vertical_m"):
            assert np.max(np.abs(r[col] - r[col][0])) < 1e-9, (n, col)


def test_chain_hoistway_energy_balance_closes():
    """2:1 + compensation + travelling cable on 20-link ropes, the thesis trip: the energy
    balance closes within 1e-6 of the gross motor work (measured 3e-8); the lumped ropes'
    car position within 1 mm (measured 0.6 mm: the distributed rope mass, below)."""
    sc = ht.build_case(case="case2", overrides=HOISTWAY, duration_s=DURATION_S)
    r = ht.simulate(sc, "analytic", rope="segments", rope_segments=SEGMENTS)
    eb = r.summary()["energy_balance"]
    assert abs(eb["residual_rel_gross_motor_work"]) < 1e-6, eb
    lumped = ht.simulate(sc, "analytic")
    assert np.max(np.abs(r["car_position_m"] - lumped["car_position_m"])) < 1e-3


def distributed_mass_bound_m(p, load_kg: float) -> float:
    """How far the car on N-link ropes may stray from the car on lumped ropes, m.

    The lumped ropes hang the rope's whole weight at its end, the N-link ropes spread it
    along the rope: the static stretch of a fall of length L differs by ρA·g·L²/(2·E·A)
    (per fall at i:1 too, the car moving 1/i of the rope's i·L). And their car-rope modes
    differ — on lumped ropes the whole rope mass moves with the car, on N-link ropes a third
    of it (1.8 % in frequency at the bottom of the 2:1 machine) — so the oscillations an
    acceleration a_max excites, of amplitude a_max/ω1² (ω1 the car-rope mode at the bottom,
    :func:`two_to_one_frequencies_Hz`), drift out of phase: at most twice that amplitude
    apart. Sum at the longest fall: 1.4 + 8.5 mm on the 2:1 machine, 14.5 + 31.9 mm on the
    6 m/s machine."""
    from hoisttwin.plant.chain_ropes import SegmentedRopes

    L = p.rope.length_beyond_travel_m + p.rope.travel_m
    EA, rhoA = p.rope.axial_stiffness_N, p.rope.mass_per_length_kg_m
    bottom = -p.rope.travel_m
    M = SegmentedRopes(p, load_kg, SEGMENTS, hoistway=True).body_mass("car", bottom)
    f1 = two_to_one_frequencies_Hz(L, M, p.roping.ratio, EA, rhoA, count=1)[0]
    return rhoA * G * L**2 / (2.0 * EA) + 2.0 * p.profile.accel_max_m_s2 / (2 * math.pi * f1)**2


@pytest.mark.slow
@pytest.mark.parametrize("machine", ["highrise_6ms", "mrl_2to1_1p6ms"])
def test_chain_vs_lumped_on_the_hoistway_machines(machine):
    """The shipped hoistway machines (deflector, full compensation with a tie-down and a
    travelling cable at 1:1; 2:1 with a travelling cable), rated load, the case run: 20-link
    ropes against lumped ropes, car position within :func:`distributed_mass_bound_m`
    (46.4 mm and 10.0 mm; measured 24.1 mm and 3.3 mm) and following the static-stretch
    difference ρA·g·(L² − L_top²)/(2·E·A) at constant speed within 1 mm; the energy
    balance of the N-link run within 1e-6 (measured 5e-9, 1e-9)."""
    from hoisttwin.params import load_params

    p = load_params(machine)
    sc = ht.build_case(case="rated", params=p)
    ch = ht.simulate(sc, "analytic", rope="segments", rope_segments=SEGMENTS)
    lu = ht.simulate(sc, "analytic")
    assert abs(ch.summary()["energy_balance"]["residual_rel_gross_motor_work"]) < 1e-6
    d = ch["car_position_m"] - lu["car_position_m"]
    assert np.max(np.abs(d)) < distributed_mass_bound_m(p, sc.load_kg)
    q4 = lu["car_position_m"]
    L = p.rope.length_beyond_travel_m - q4
    static = p.rope.mass_per_length_kg_m * G * (L**2 - L[0]**2) / (2 * p.rope.axial_stiffness_N)
    cruise = (np.abs(np.abs(lu["car_speed_m_s"]) - p.profile.speed_max_m_s) < 0.01) \
        & (lu["time_s"] < 30.0)
    assert cruise.sum() > 100
    assert np.max(np.abs(d[cruise] - static[cruise])) < 1e-3


def two_to_one_frequencies_Hz(L: float, M: float, i: int, EA: float, rhoA: float,
                              count: int = 2) -> np.ndarray:
    """The car on i falls of length L fixed at their tops (sheave and hitch), moving
    together: each fall is a rope of mass ρA·L carrying M/i at its end, so
    β·tan β = i·ρA·L/M and f = β·√(E·A/ρA)/(2π·L) (docs/hoistway.md §6)."""
    from scipy.optimize import brentq

    alpha = i * rhoA * L / M
    out = []
    for k in range(count):
        beta = brentq(lambda b: b * math.tan(b) - alpha, k * math.pi + 1e-12,
                      (k + 0.5) * math.pi - 1e-12, xtol=1e-15)
        out.append(beta * math.sqrt(EA / rhoA) / (2 * math.pi * L))
    return np.array(out)


def test_chain_modes_two_to_one_closed_form():
    """``modes --rope segments --model analytic`` on the 2:1 machine, rated load: the first
    car-rope frequency at the top, middle and bottom landing against the 2:1 suspension's
    closed form within 0.3 % (measured 0.16 %, 0.07 %, 0.06 %: the sheave is not quite a
    fixed top); the lumped ropes 1.8 % low at the bottom (their rope mass sits on the car)."""
    assert_two_to_one_car_rope_modes("analytic")


@pytest.mark.slow
def test_chain_tie_down_jump_after_the_counterweight_strike():
    """The counterweight strike of :func:`_jump_case` on 20-link ropes: the tie-down holds
    the car back there too, but the car jumps farther than on lumped ropes (measured 1.263 m
    against 1.179 m, tie-down force 181 against 148 kN): the lumped ropes stop the
    counterweight-side rope's mass (830 kg) with the counterweight, the N-link rope runs on
    over the sheave with the car. Energy balance within 1e-5 of the larger of the gross
    motor work and the dissipated work (measured 1.5e-6)."""
    rc = ht.simulate(_jump_case(True), "analytic", rope="segments", rope_segments=SEGMENTS)
    rl = ht.simulate(_jump_case(True), "analytic")
    v_c, jump_c = _jump(rc)
    assert v_c == pytest.approx(4.0, abs=0.1)
    assert 1.02 * _jump(rl)[1] < jump_c < 1.2 * _jump(rl)[1]
    assert np.max(rc["tie_down_force_N"]) > np.max(rl["tie_down_force_N"])
    eb = rc.summary()["energy_balance"]
    assert abs(eb["residual_J"]) < 1e-5 * max(eb["motor_work_gross_J"], eb["dissipated_J"])
