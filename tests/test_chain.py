"""The analytic model with N-link ropes (plant/analytic_chain.py, plant/core/chain.py).

Checked against theory (static equilibrium holds, the energy balance closes, the rope alone
against the fixed-top closed form through `modes`) and against the segmented MuJoCo twin,
the other backend with the same discretisation: car position within 50 µm on the thesis
trip, the first two car-rope frequencies within 0.5 %.
"""

from __future__ import annotations

import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin.plant.analytic_chain import ChainModel, simulate_analytic_chain
from hoisttwin.plant.result import energy_balance


def test_compiled_equals_python():
    """core.chain compiled and as Python give the same bits (random states, slip sliding,
    brake modes, buffers, held car)."""
    from hoisttwin.plant.core import chain, compiled
    from hoisttwin.plant.events import Phase

    rng = np.random.default_rng(3)
    sc = ht.build_case(case="case3", coupling="slip", duration_s=2.0, buffers=True,
                       events=[(1.0, "emergency_stop")])
    m = ChainModel(sc, 6)
    x0 = m.initial_state()
    for k in range(100):
        x = x0 + rng.normal(0.0, 1e-4, x0.size)
        m.mode = int(rng.integers(-1, 2))
        m.brake_mode = [None, 0, 1, -1][k % 4]
        m.phase = Phase(drive_torque_on=bool(k % 3), car_held=k % 5 == 0,
                        brake_start_s=0.5 if k % 2 else None)
        a, b = np.empty(x.size), np.empty(x.size)
        compiled.chain_rhs(1.3, x, m.P, m.D, m.n, *m._tables, np.zeros((4, m.n)), a)
        chain.chain_rhs(1.3, x, m.P, m.D, m.n, *m._tables, np.zeros((4, m.n)), b)
        assert np.array_equal(a, b), k


@pytest.mark.parametrize("segments", [1, 2, 20])
def test_static_equilibrium_holds_still(segments):
    """At rest with a zero reference the equilibrium start does not move (1e-9 m)."""
    sc = ht.build_case(case="case2", profile="static", duration_s=1.0)
    r = simulate_analytic_chain(sc, segments=segments)
    for col in ("car_position_m", "counterweight_position_m", "stator_vertical_m"):
        assert np.max(np.abs(r[col] - r[col][0])) < 1e-9, col


def test_static_tension_at_the_sheave():
    """At rest the tension where each rope leaves the sheave is everything below it,
    (M + ρA·L)·g, for every N (the half-node lumping keeps the static tensions exact)."""
    sc = ht.build_case(case="case1", profile="static", duration_s=0.1)
    p = sc.params
    r = simulate_analytic_chain(sc, segments=20)
    g, rho = p.environment.gravity_m_s2, p.rope.mass_per_length_kg_m
    q4 = float(r["car_position_m"][0])
    L_car = p.rope.length_beyond_travel_m - q4
    L_cw = p.rope.length_beyond_travel_m + p.rope.travel_m + q4
    assert r["rope_tension_car_N"][0] == pytest.approx(
        (p.car.car_mass_kg + rho * L_car) * g, rel=1e-9)
    assert r["rope_tension_cw_N"][0] == pytest.approx(
        (p.car.counterweight_mass_kg + rho * L_cw) * g, rel=1e-9)


def test_energy_balance_closes():
    """W_motor + W_gravity = ΔE_mech + W_dissipated − W_parametric over the first trip's
    acceleration, within 1e-6 of the gross motor work (measured 5e-9)."""
    r = simulate_analytic_chain(ht.build_case(case="case1", duration_s=6.0), segments=10)
    bal = energy_balance(r)
    assert abs(bal["residual_rel_gross_motor_work"]) < 1e-6


def test_mujoco_agrees_over_a_trip_start():
    """5 s of the thesis case 1 (rest, the jerk ramp, acceleration): analytic chain vs the
    segmented MuJoCo twin, 20 links, within 50 µm in car position (measured 0.4 µm)."""
    from hoisttwin.plant.segmented import simulate_segmented

    sc = ht.build_case(case="case1", duration_s=5.0)
    a = simulate_analytic_chain(sc, segments=20)
    m = simulate_segmented(sc, segments=20)
    assert np.max(np.abs(a["car_position_m"] - m["car_position_m"])) < 50e-6
    assert np.max(np.abs(a["rope_tension_cw_N"] - m["rope_tension_cw_N"])) < 0.01 * np.max(
        m["rope_tension_cw_N"])


@pytest.mark.slow
def test_mujoco_agrees_over_the_thesis_trips():
    """The issue's check: thesis case 1, 50 s, 20 links, car position within 50 µm."""
    from hoisttwin.plant.segmented import simulate_segmented

    sc = ht.build_case(case="case1")
    a = ht.simulate(sc, "analytic", rope="segments", rope_segments=20)
    m = ht.simulate(sc, "mujoco", rope="segments", rope_segments=20)
    assert a.solver["rope"] == m.solver["rope"] == "segments"
    assert np.max(np.abs(a["car_position_m"] - m["car_position_m"])) < 50e-6
    assert simulate_segmented is not None


def test_modes_agree_with_mujoco():
    """First two car-rope frequencies, analytic chain vs the segmented MuJoCo twin, 20 links:
    within 0.5 % at the middle and the bottom landing at the twin's own step; at the top
    (mode 2 ≈ 510 Hz, where the twin's 8 kHz step shifts it by 2.4 %) with h = 1e-5 s."""
    from hoisttwin.analysis.modes import modes_along_travel

    sc = ht.build_case(case="case1")

    def car_rope(sets):
        return [[m.frequency_Hz for m in ms.modes if m.family == "car_rope" and m.order <= 2]
                for ms in sets]

    a = car_rope(modes_along_travel(sc, [0.0, -24.85, -49.7], method="analytic",
                                    rope="segments", segments=20))
    m = car_rope(modes_along_travel(sc, [-24.85, -49.7], method="mujoco", rope="segments",
                                    segments=20))
    top = car_rope(modes_along_travel(sc, [0.0], method="mujoco", rope="segments",
                                      segments=20, timestep_s=1e-5))
    for fa, fm in zip(a, top + m, strict=True):
        assert len(fa) == len(fm) == 2
        assert np.allclose(fa, fm, rtol=5e-3), (fa, fm)


def test_simulate_api_and_bad_input():
    """ht.simulate reaches the chain model through the registry; bad choices are refused."""
    sc = ht.build_case(case="case1", duration_s=0.5)
    r = ht.simulate(sc, rope="segments", rope_segments=4)
    assert r.solver["rope_segments"] == 4 and r.model == "analytic"
    with pytest.raises(ValueError, match="rope = 'chain'"):
        ht.simulate(sc, rope="chain")
    with pytest.raises(ValueError, match="rope_segments"):
        ht.simulate(sc, rope_segments=4)
    with pytest.raises(ht.ParameterError, match="rope_segments"):
        ht.simulate(sc, rope="segments", rope_segments=0)


def test_emergency_stop_on_segments_both_backends():
    """The shipped emergency stop (rated load down, brake, drive off) on 20-link ropes:
    the analytic chain model and the segmented MuJoCo twin stop the car within 1 % of each
    other (measured 0.14 %), and within 1 % of the lumped ropes."""
    from hoisttwin.io.scenario_file import build_scenario, load_scenario_file

    sc = build_scenario(load_scenario_file("emergency_stop_down"), coupling="noslip")
    stops = {}
    for model, rope in (("analytic", "segments"), ("mujoco", "segments"),
                        ("analytic", "lumped")):
        r = ht.simulate(sc, model, rope=rope, rope_segments=20 if rope == "segments" else None)
        ev = r.readouts.events["events"][0]
        assert ev["stopped"]
        stops[(model, rope)] = ev["stopping_distance_m"]
    ref = stops[("analytic", "segments")]
    for key, dist in stops.items():
        assert dist == pytest.approx(ref, rel=0.01), key


def test_segmented_mujoco_refuses_a_held_car_above_the_slack_step():
    """A held car runs below the slack-link step only (tests/test_segmented_held.py)."""
    from hoisttwin.plant.mujoco_twin import DEFAULT_TIMESTEP_S
    from hoisttwin.plant.segmented import SegmentedTwin

    sc = ht.build_case(case="case1", duration_s=2.0, events=[(1.0, "stall_car")])
    with pytest.raises(ht.ParameterError, match="timestep_s = .*held car"):
        SegmentedTwin(sc, 20, timestep_s=DEFAULT_TIMESTEP_S)
