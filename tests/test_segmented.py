"""Segmented ropes (hoisttwin.plant.segmented): closed forms, the twin, the CLI.

Tolerances (docs/ropes.md §3 gives the measured values):

* rope alone, N ≥ 20 links: static stretch (M·g·L + ρ·A·g·L²/2)/(E·A) within 0.5 % (measured
  1e-15: the half-node lumping makes each link carry its midpoint tension); first two
  frequencies against β·tan β = ρ·A·L/M within 1 % (measured ≤ 1.2e-3), converging as 1/N²;
* segmented twin: the rope modes at the twin's step within 0.1 % of those at h = 1e-6 s
  (the nested chain keeps the implicit link damping exact, module docstring);
* thesis trip (slow): energy balance 1e-3 of the gross motor work (measured 1e-5), and the
  lumped-vs-segmented difference of the car-position error within 0.05 mm of the lumping
  error ρ·A·(g + a)·L_car²/(2·E·A) (measured ≤ 0.026 mm, case 1).
"""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin.analysis import modes as md
from hoisttwin.cli import main
from hoisttwin.plant import segmented as sg
from hoisttwin.plant.mujoco_twin import DEFAULT_TIMESTEP_S

P = ht.thesis_params()
EA, RHO_A, G = P.rope.axial_stiffness_N, P.rope.mass_per_length_kg_m, 9.81
L0, LT = P.rope.length_beyond_travel_m, P.rope.travel_m
#: (rope, free length at the top / middle / bottom of the travel, end mass)
ROPES = [("car", L, P.car.car_mass_kg) for L in (L0, L0 + LT / 2, L0 + LT)] + \
        [("cw", L, P.car.counterweight_mass_kg) for L in (L0 + LT, L0 + LT / 2, L0)]


@pytest.mark.parametrize("side,length,mass", ROPES)
def test_rope_alone_static_stretch_with_self_weight(side, length, mass):
    model = sg.rope_only_model(length, mass, EA, RHO_A, 20, gravity_m_s2=G)
    data, stretch = sg.rope_only_equilibrium(model)
    assert np.max(np.abs(data.qacc)) < 1e-6, "not at rest"
    assert np.all(data.ten_length > 0.0), "a link is slack"
    exact = sg.static_stretch(length, mass, EA, RHO_A, G)
    assert stretch == pytest.approx(exact, rel=5e-3)
    # The lumped rope (all its mass at the end) is off by ρ·A·g·L²/(2EA): the check can fail.
    lumped = (mass + RHO_A * length) * G * length / EA
    assert lumped - exact == pytest.approx(RHO_A * G * length**2 / (2 * EA), rel=1e-9)


@pytest.mark.parametrize("side,length,mass", ROPES)
def test_rope_alone_frequencies_vs_closed_form(side, length, mass):
    exact = sg.fixed_top_frequencies(length, mass, EA, RHO_A)
    alpha = RHO_A * length / mass
    beta = exact * 2 * np.pi * length / np.sqrt(EA / RHO_A)
    assert beta * np.tan(beta) == pytest.approx([alpha, alpha], rel=1e-9)
    errors = {}
    for n in (20, 40):
        model = sg.rope_only_model(length, mass, EA, RHO_A, n, gravity_m_s2=G)
        data, _ = sg.rope_only_equilibrium(model)
        f = sg.rope_only_frequencies(model, data)
        errors[n] = np.abs(f / exact - 1.0)
        assert np.all(errors[n] <= 1e-2), (n, f, exact)
        # MuJoCo's chain is the discretisation chain_frequencies describes.
        assert f == pytest.approx(sg.chain_frequencies(length, mass, EA, RHO_A, n), rel=1e-5)
    # Second-order convergence: doubling N divides the error by ~4.
    assert np.all(errors[40] < errors[20] / 3.0)


def test_lumped_rope_lowers_the_counterweight_rope_frequency():
    """The issue's ≈ 9 %: counterweight rope at the top (54.7 m, 2070 kg)."""
    L, M = L0 + LT, P.car.counterweight_mass_kg
    lumped = np.sqrt(EA / L / (M + RHO_A * L)) / (2 * np.pi)
    exact = sg.fixed_top_frequencies(L, M, EA, RHO_A)[0]
    assert lumped / exact - 1.0 == pytest.approx(-0.084, abs=0.005)


@pytest.fixture(scope="module")
def twin20():
    return sg.SegmentedTwin(ht.build_case(case="case1"), 20)


@pytest.mark.parametrize("q4", [None, -LT / 2, -LT])
def test_twin_equilibrium_is_at_rest(twin20, q4):
    qpos, q4_phys = twin20.equilibrium(q4)
    twin20.set_full_state(qpos, np.zeros(twin20.model.nv), 0.0, q4_phys)
    m2, m3 = twin20.side_masses(q4_phys)
    twin20.data.ctrl[twin20.act_balance] = twin20.loop.balance_torque(m2, m3)
    mujoco.mj_forward(twin20.model, twin20.data)
    # Positions ~50 m and link stiffness up to 1.3e9 N/m on 3 kg nodes: round-off ~1e-5 m/s².
    assert np.max(np.abs(twin20.data.qacc)) < 1e-4
    stretch = float(twin20.ropes.static_elongations("car", q4_phys).sum())
    L = L0 - q4_phys
    assert stretch == pytest.approx(sg.static_stretch(L, P.car.car_mass_kg, EA, RHO_A, G),
                                    rel=1e-12)
    if q4 == -LT:  # the 2.74 mm at the bottom (lumped: 3.29 mm)
        assert stretch == pytest.approx(2.741e-3, abs=1e-6)


def test_twin_rope_modes_at_its_step_equal_the_continuous_ones(twin20):
    fine = sg.SegmentedTwin(ht.build_case(case="case1"), 20, timestep_s=1e-6)
    for q4 in (0.0, -LT):
        a, b = md.mujoco_modes(twin20, q4), md.mujoco_modes(fine, q4)
        for fam in ("car_rope", "counterweight_rope"):
            assert a.get(fam).frequency_Hz == pytest.approx(b.get(fam).frequency_Hz, rel=1e-3)
            assert a.get(fam).damping_ratio == pytest.approx(b.get(fam).damping_ratio,
                                                             rel=1e-2)
        # The sheave is held by the speed loop: the rope modes are those of a fixed top.
        L_car, L_cw = L0 - q4, L0 + LT + q4
        for fam, L, M in (("car_rope", L_car, P.car.car_mass_kg),
                          ("counterweight_rope", L_cw, P.car.counterweight_mass_kg)):
            exact = sg.fixed_top_frequencies(L, M, EA, RHO_A)
            assert a.get(fam, 1).undamped_frequency_Hz == pytest.approx(exact[0], rel=2e-3)


def test_twin_holds_still_at_equilibrium():
    sc = ht.build_case(case="case3", profile="static", duration_s=1.0)
    r = sg.simulate_segmented(sc, segments=10)
    assert np.max(np.abs(r["rotor_angle_rad"])) < 1e-8
    assert np.ptp(r["car_position_m"]) < 1e-8
    # Rope tension at the sheave: everything hanging on the car side.
    m2 = sc.params.car.car_mass_kg + 665.0 + RHO_A * (L0 - r["car_position_m"][0])
    assert r["rope_tension_car_N"][-1] == pytest.approx(m2 * G, rel=1e-6)
    assert np.max(np.abs(r["car_accel_m_s2"])) < 1e-6


@pytest.mark.parametrize("kwargs,words", [
    ({"segments": 0}, "rope_segments = 0"),
    ({"timestep_s": 3e-4}, "timestep_s = 0.0003"),
])
def test_twin_refuses_bad_settings(kwargs, words):
    with pytest.raises(ht.ParameterError, match=words):
        sg.SegmentedTwin(ht.build_case(case="case1"), **kwargs)


def test_twin_refuses_zero_start_above_the_slack_step():
    """The zero start runs below the slack-link step only (tests/test_segmented_held.py)."""
    with pytest.raises(ht.ParameterError, match="timestep_s = 0.0001: .*zero start"):
        sg.simulate_segmented(ht.build_case(case="case1", start="zero", duration_s=0.1),
                              timestep_s=1e-4)


def test_step_limit_is_the_wave_limit_without_damping():
    p = P.replace({"rope.damping_per_stiffness_s": 0.0})
    c = np.sqrt(EA / RHO_A)
    assert sg.segment_step_limit(p, 20) == pytest.approx(L0 / 20 / c, rel=1e-12)
    # With the thesis' damping every step below 2·d = 2e-4 s is stable, the default too.
    assert sg.segment_step_limit(P, 20) > 2e-4 > DEFAULT_TIMESTEP_S


def test_run_command_with_segments(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", "--case", "case2", "--duration", "2", "--model", "mujoco",
                 "--rope", "segments", "--rope-segments", "5", "--quiet",
                 "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["solver"]["rope"] == "segments" and s["solver"]["rope_segments"] == 5
    assert s["solver"]["method"] == "implicitfast"
    # The default is the thesis' lumped rope, with the lumped twin's solver record.
    out2 = tmp_path / "l"
    assert main(["run", "--case", "case2", "--duration", "2", "--model", "mujoco", "--quiet",
                 "--out", str(out2)]) == 0
    s2 = json.loads((out2 / "summary.json").read_text())
    assert "rope" not in s2["solver"] and s2["solver"]["method"] == "Euler"
    # The analytic model has the same distributed ropes (plant/analytic_chain.py).
    out3 = tmp_path / "a"
    assert main(["run", "--case", "case2", "--duration", "2", "--rope", "segments",
                 "--rope-segments", "5", "--quiet", "--out", str(out3)]) == 0
    s3 = json.loads((out3 / "summary.json").read_text())
    assert s3["solver"]["rope"] == "segments" and s3["model"] == "analytic"
    assert s["solver"]["callback"] == "compiled (numba)"  # auto: compiled where it can
    # The Python callback on request (the same per-step body, core/mujoco_step.py).
    out4 = tmp_path / "p"
    assert main(["run", "--case", "case2", "--duration", "0.5", "--model", "mujoco",
                 "--rope", "segments", "--rope-segments", "5", "--callback", "python",
                 "--quiet", "--out", str(out4)]) == 0
    assert json.loads((out4 / "summary.json").read_text())["solver"]["callback"] == "Python"
    with pytest.raises(SystemExit) as exc:
        main(["run", "--case", "case2", "--rope", "segments", "--model", "analytic",
              "--callback", "compiled", "--quiet", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert "--callback" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_modes_command_with_segments(tmp_path):
    out = tmp_path / "m"
    assert main(["modes", "--case", "case1", "--rope", "segments", "--rope-segments", "5",
                 "--positions", "3", "--no-figures", "--quiet", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["settings"]["rope"] == "segments" and s["mujoco_check"] is None
    top = {(m["mode"], m["order"]): m for m in s["modes_at"]["top"]["modes"]}
    # Five links: five car-rope modes (the fifth is the car on the whole rope, order 1).
    assert sum(1 for k in top if k[0] == "car_rope") == 5
    assert top[("counterweight_rope", 1)]["frequency_Hz"] == pytest.approx(8.146, abs=0.01)


@pytest.mark.slow
def test_thesis_trip_energy_balance_and_lumping_error():
    sc = ht.build_case(case="case1")
    seg = sg.simulate_segmented(sc, segments=20, track_energy=True)
    bal = seg.summary()["energy_balance"]
    assert abs(bal["residual_rel_gross_motor_work"]) < 1e-3
    assert abs(seg.solver["integrator_work"]["residual_with_it_rel"]) < 1e-4
    lum = ht.simulate(sc, "mujoco")
    delta = seg["car_position_error_m"] - lum["car_position_error_m"]
    pred = RHO_A * (G + lum["car_accel_ref_m_s2"]) * lum["rope_length_car_m"] ** 2 / (2 * EA)
    assert np.max(np.abs(delta - pred)) < 5e-5
    # At the bottom landing the segmented car sits higher by the self-weight stretch error.
    t = seg.time_s
    stop = (t >= 16.6) & (t <= 17.6)
    assert delta[stop].mean() == pytest.approx(RHO_A * G * (L0 + LT) ** 2 / (2 * EA), abs=2e-5)
    # The car acceleration column is the car's (the bottom link on the car body).
    dv = np.gradient(seg["car_speed_m_s"], t)
    assert np.max(np.abs(dv - seg["car_accel_m_s2"])[5:-5]) < 0.05


# -- every feature on the segmented twin, against the analytic chain model (N = 20) ----------
# The reference is plant/analytic_chain.py with the same 20 links; tolerances: car position
# within 50 µm in closed loop (measured ≤ 0.6 µm), docs/ropes.md §4.
RIPPLE = {"drive.torque_ripple_orders": [6.0, 12.0],
          "drive.torque_ripple_amplitudes_N_m": [40.0, 20.0]}
CLOSED_LOOP = {
    "pi": dict(controller="pi", duration_s=6.0),
    "cascade": dict(controller="cascade", duration_s=6.0),
    "imbalance_ripple": dict(controller="pi", duration_s=3.0, overrides={
        **RIPPLE, "machine.imbalance_mass_kg": 600.0, "machine.imbalance_eccentricity_m": 0.1}),
    "start_position": dict(start_position_m=-20.0, trips=[(0.5, 10.0)], duration_s=6.0),
}


def _both(segments=20, **kw):
    from hoisttwin.plant.analytic_chain import simulate_analytic_chain

    sc = ht.build_case(case="case1", **kw)
    return sc, simulate_analytic_chain(sc, segments=segments), sg.simulate_segmented(
        sc, segments=segments)


@pytest.mark.parametrize("name", sorted(CLOSED_LOOP))
def test_features_in_closed_loop_match_the_analytic_chain(name):
    sc, a, m = _both(**CLOSED_LOOP[name])
    assert np.max(np.abs(a["car_position_m"] - m["car_position_m"])) < 50e-6
    # motor torque within 2 % of its peak (measured 0.2 % PI, 1.1 % cascade)
    assert np.max(np.abs(a["motor_torque_Nm"] - m["motor_torque_Nm"])) < 0.02 * np.max(
        np.abs(a["motor_torque_Nm"]))
    if name == "imbalance_ripple":  # the excitations act: the ripple column, the stator
        assert np.max(np.abs(m["torque_ripple_Nm"])) > 50.0
        assert np.max(np.abs(m["torque_ripple_Nm"] - a["torque_ripple_Nm"])) < 0.5
        # the stator within 2 % of its swing (measured 1.2 %, 3e-10 m)
        assert np.max(np.abs(a["stator_vertical_m"] - m["stator_vertical_m"])) < 0.02 * \
            np.ptp(a["stator_vertical_m"])
    if name == "start_position":
        assert m["car_position_m"][0] == pytest.approx(a["car_position_m"][0], abs=1e-9)
        assert m["car_position_m"][0] == pytest.approx(-20.0, abs=5e-3)


def test_torque_limit_open_loop_needs_the_top_link_coupling():
    """At the torque limit the car accelerates open loop, where an inertia error shows: the
    coupling MuJoCo's implicit step drops between the top links' trees acts as an extra
    mass c·h at both link ends (0.6 % of the machine's inertia, 4.5 mm after 4 s, ∝ h).
    Restored per step (core.mujoco_step._top_coupling): within 50 µm of the analytic chain
    model (measured 1.0 µm); MuJoCo's step as it is: off by more than 1 mm."""
    from hoisttwin.plant.analytic_chain import simulate_analytic_chain
    from hoisttwin.plant.sampling import sample_times

    sc = ht.build_case(case="case1", duration_s=4.0, controller="pi",
                       overrides={"drive.torque_limit_N_m": 3000.0})
    a = simulate_analytic_chain(sc, segments=20)
    assert np.mean(a["torque_at_limit"]) > 0.5
    m = sg.simulate_segmented(sc, segments=20)
    assert np.max(np.abs(a["car_position_m"] - m["car_position_m"])) < 50e-6
    twin = sg.SegmentedTwin(sc, 20)
    twin.restore_coupling = False
    out = twin.run(sample_times(sc), twin.initial_state())
    assert np.max(np.abs(a["car_position_m"] - out["q"][:, 3])) > 1e-3


# -- events and the safety chain on N-link ropes (stopping distances within 1 %) -------------
def _shipped(name, **kw):
    from hoisttwin.io.scenario_file import build_scenario, load_scenario_file

    return build_scenario(load_scenario_file(name), **kw)


def _safety(sc, track_energy=False):
    from hoisttwin.plant.analytic_chain import simulate_analytic_chain

    a = simulate_analytic_chain(sc, segments=20)
    m = sg.simulate_segmented(sc, segments=20, track_energy=track_energy)
    return a, m, a.summary()["safety"], m.summary()["safety"]


def test_ucm_on_segments_matches_the_analytic_chain():
    """The unintended-car-movement watch on 20-link ropes: detection, trip and the stop
    from the landing within 1 % of the analytic chain model (measured 0.005 %)."""
    a, m, sa, sm = _safety(_shipped("ucm_top_landing", coupling="noslip"))
    ga, gm = sa["governor"], sm["governor"]
    assert gm["kind"] == ga["kind"] == "ucm" and gm["stopped"]
    assert gm["trip_s"] == pytest.approx(ga["trip_s"], abs=2e-3)
    assert gm["stop_distance_from_landing_m"] == pytest.approx(
        ga["stop_distance_from_landing_m"], rel=0.01)
    assert m.solver["safety_chain"]["kind"] == "ucm"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["overspeed_safety_gear_down", "ascending_overspeed_up"])
def test_governor_and_gear_on_segments_match_the_analytic_chain(name):
    """The shipped overspeed scenarios on 20-link ropes: the governor trips at the same
    speed and time (within 1 ms), the stop from the trip within 1 % (measured 0.004 %);
    the gear's hold (the car at rest) keeps the car within 0.1 mm of the analytic chain's,
    and the energy balance closes within 2e-3 of the gross motor work (measured 7e-4, 1e-4)."""
    a, m, sa, sm = _safety(_shipped(name, coupling="noslip"), track_energy=True)
    ga, gm = sa["governor"], sm["governor"]
    assert gm["kind"] == ga["kind"] == "overspeed" and gm["stopped"]
    assert gm["trip_speed_m_s"] == pytest.approx(ga["trip_speed_m_s"], rel=1e-3)
    assert gm["trip_s"] == pytest.approx(ga["trip_s"], abs=1e-3)
    assert gm["stop_distance_from_trip_m"] == pytest.approx(ga["stop_distance_from_trip_m"],
                                                            rel=0.01)
    if ga.get("gear_stop_s") is not None:
        assert gm["gear_stop_s"] == pytest.approx(ga["gear_stop_s"], abs=5e-3)
        held = m.time_s > ga["gear_stop_s"] + 0.05
        assert np.ptp(m["car_position_m"][held]) < 1e-4
    assert abs(m.summary()["energy_balance"]["residual_rel_gross_motor_work"]) < 2e-3


@pytest.mark.slow
def test_hydraulic_buffer_on_segments_matches_the_analytic_chain():
    """The loaded car onto its hydraulic buffer (tests/test_safety_chain.py's case) on 20-link
    ropes: stop compression within 1 % (measured 1e-5), mean and peak deceleration within
    2 % (measured 0.05 %, 0.2 %) of the analytic chain model."""
    import dataclasses

    hyd = {"buffers.type": "hydraulic", "buffers.terminal_slowdown": True,
           "buffers.car_orifice_N_s2_m2": 3400.0,
           "buffers.counterweight_orifice_N_s2_m2": 2600.0, "buffers.stiffness_N_m": 2e3,
           "buffers.damping_N_s_m": 0.0}
    p = dataclasses.replace(ht.thesis_params(), safety_gear=None).replace(hyd)
    sc = ht.build_case(load_kg=1385.0, trips=[(0.5, -49.7)], duration_s=16.0, params=p,
                       events=[(12.5, "drive_fault", None)])
    a, m, sa, sm = _safety(sc)
    ca, cm = sa["buffer_strikes"]["car"], sm["buffer_strikes"]["car"]
    assert cm["stop_compression_m"] == pytest.approx(ca["stop_compression_m"], rel=0.01)
    assert cm["mean_decel_g"] == pytest.approx(ca["mean_decel_g"], rel=0.02)
    assert cm["peak_decel_g"] == pytest.approx(ca["peak_decel_g"], rel=0.02)
    assert "hydraulic" in m.solver["buffers"]


@pytest.mark.slow
def test_emergency_stop_energy_balance_on_segments():
    """The shipped emergency stop with energy tracking (brake, drive off): the stop within
    1 % of the analytic chain (measured 7e-6) and the energy balance within 1e-3 of the
    gross motor work (measured 5e-5)."""
    sc = _shipped("emergency_stop_down", coupling="noslip")
    from hoisttwin.plant.analytic_chain import simulate_analytic_chain

    a = simulate_analytic_chain(sc, segments=20)
    m = sg.simulate_segmented(sc, segments=20, track_energy=True)
    da = a.readouts.events["events"][0]["stopping_distance_m"]
    dm = m.readouts.events["events"][0]["stopping_distance_m"]
    assert dm == pytest.approx(da, rel=0.01)
    assert abs(m.summary()["energy_balance"]["residual_rel_gross_motor_work"]) < 1e-3


@pytest.mark.slow
def test_emergency_stop_with_slip_on_segments():
    """The shipped emergency stop on the slip coupling (the ropes slide on the sheave) on
    20-link ropes: the stopping distance within 1 % and the slip within 2 % of the analytic
    chain model (measured 6e-6 and 3e-6), the same stick/slip switches, and the energy
    balance within 1e-3 (measured 5e-5)."""
    sc = _shipped("emergency_stop_down", coupling="slip")
    from hoisttwin.plant.analytic_chain import simulate_analytic_chain

    a = simulate_analytic_chain(sc, segments=20)
    m = sg.simulate_segmented(sc, segments=20, track_energy=True)
    assert m.solver["switches"] == a.solver["switches"] > 0
    da = a.readouts.events["events"][0]["stopping_distance_m"]
    dm = m.readouts.events["events"][0]["stopping_distance_m"]
    assert dm == pytest.approx(da, rel=0.01)
    sa, sm = np.max(np.abs(a["rope_slip_m"])), np.max(np.abs(m["rope_slip_m"]))
    assert sa > 1.0
    assert sm == pytest.approx(sa, rel=0.02)
    assert abs(m.summary()["energy_balance"]["residual_rel_gross_motor_work"]) < 1e-3


@pytest.mark.slow
def test_slip_on_segments_sticks_exactly():
    """The shipped power loss on the slip coupling, where the ropes hold: on the segmented
    twin (implicitfast) ṡ stays exactly 0 (the slip joint is a tree of its own, its force
    cancelled while sticking), and the stop is within 1 % of the analytic chain model
    (measured 3e-5)."""
    from hoisttwin.plant.analytic_chain import simulate_analytic_chain

    sc = _shipped("power_loss_up_slip", coupling="slip")
    a = simulate_analytic_chain(sc, segments=20)
    m = sg.simulate_segmented(sc, segments=20)
    assert m.solver["switches"] == a.solver["switches"] == 0 and "stick_slip" in m.solver
    assert np.all(m["rope_slip_m"] == 0.0)
    da = a.readouts.events["events"][0]["stopping_distance_m"]
    dm = m.readouts.events["events"][0]["stopping_distance_m"]
    assert dm == pytest.approx(da, rel=0.01)
