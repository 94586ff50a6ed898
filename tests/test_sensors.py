"""Virtual sensors against hand calculations and the thesis' Figs. 22–23 (issue #4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import THESIS_BALANCE_ERROR_N_M, run

import hoisttwin as ht
from hoisttwin.analysis import sensors as sn
from hoisttwin.io.runs import load_run
from hoisttwin.plant.analytic import STATE_INDEX, AnalyticModel, SolverSettings, integrate
from hoisttwin.plant.result import ENERGY_KEYS, make_result
from hoisttwin.plant.sampling import sample_times

P = ht.thesis_params()
G = P.environment.gravity_m_s2


def _side_masses(result):
    sc = result.scenario
    m2 = sc.params.car.car_mass_kg + sc.load_kg + result["rope_mass_car_kg"]
    m3 = sc.params.car.counterweight_mass_kg + result["rope_mass_cw_kg"]
    return m2, m3


def _at_rest_at(case: str, q4_m: float, duration_s: float = 1.0):
    """Simulate (analytic) the car held at rest at car position ``q4_m`` (static profile).

    The initial state is the exact static equilibrium with the car at ``q4_m``:
    q1 = −(m2+m3)g/k1, q3 from e_car = m2·g/k3, q5 from e_cw = m3·g/k4, q2 = −M_bal/k2, M = 0.
    """
    sc = ht.build_case(case=case, profile="static", duration_s=duration_s)
    model = AnalyticModel(sc)
    k3, k4, _, _, m2, m3 = model.ropes.at(q4_m)
    r = model.r
    q1 = -(m2 + m3) * G / model.k1
    q3 = (m2 * G / k3 - q1 + q4_m) / r
    x0 = np.zeros(len(STATE_INDEX))
    x0[STATE_INDEX["q1"]] = q1
    x0[STATE_INDEX["q2"]] = -model.loop.balance_torque(m2, m3) / model.k2
    x0[STATE_INDEX["q3"]] = q3
    x0[STATE_INDEX["q4"]] = q4_m
    x0[STATE_INDEX["q5"]] = m3 * G / k4 - q1 + r * q3
    model.initial_state = lambda: x0.copy()  # type: ignore[method-assign]
    rhs = model.rhs(0.0, x0)[:11]
    assert np.abs(rhs).max() < 1e-6, "initial state is not at rest"
    t = sample_times(sc)
    x, info = integrate(model, t, SolverSettings("radau", 1e-10, 0.01))
    qi = [STATE_INDEX[f"q{i}"] for i in range(1, 6)]
    vi = [STATE_INDEX[f"v{i}"] for i in range(1, 6)]
    energy = {k: x[:, STATE_INDEX[k]] for k in (*ENERGY_KEYS, "W_motor_gross")}
    return make_result(sc, "analytic", t, x[:, qi], x[:, vi], x[:, STATE_INDEX["M"]], energy,
                       info, 0.0)


# --------------------------------------------------------------------------------------------
# At rest: tensions = weights, traction margin = hand calculation
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["analytic", "mujoco"])
@pytest.mark.parametrize("case", ["case1", "case3"])
def test_at_rest_each_rope_carries_its_weight(case, model):
    r = run(case, model, profile="static", duration=1.0)
    rs = sn.rope_sensors(r)
    m2, m3 = _side_masses(r)
    np.testing.assert_allclose(rs["car_side_mass_kg"], m2, rtol=1e-12)
    np.testing.assert_allclose(rs["rope_tension_car_N"], m2 * G, rtol=1e-6)
    np.testing.assert_allclose(rs["rope_tension_cw_N"], m3 * G, rtol=1e-6)


def test_at_rest_at_the_bottom_landing():
    r = _at_rest_at("case1", -P.rope.travel_m)
    m2, m3 = _side_masses(r)
    np.testing.assert_allclose(r["car_position_m"], -P.rope.travel_m, atol=1e-9)
    np.testing.assert_allclose(r["rope_tension_car_N"], m2 * G, rtol=1e-6)
    np.testing.assert_allclose(r["rope_tension_cw_N"], m3 * G, rtol=1e-6)


def test_default_groove_friction_factor_by_hand():
    a = sn.TractionAssumptions()
    # f = μ·4(cos15° − sin45°)/(π − π/2 − π/6 − sin90° + sin30°) = 0.1·1.03528/0.54720
    f = 0.1 * 4 * (math.cos(math.radians(15)) - math.sin(math.radians(45))) / (
        math.pi - math.pi / 2 - math.pi / 6 - 1.0 + 0.5)
    assert a.effective_friction_factor == pytest.approx(f, rel=1e-12)
    assert a.effective_friction_factor == pytest.approx(0.18920, abs=5e-6)
    assert a.available_ratio == pytest.approx(math.exp(f * math.pi), rel=1e-12)
    assert a.available_ratio == pytest.approx(1.8119, abs=1e-4)
    v = sn.TractionAssumptions(groove="v", groove_angle_rad=math.radians(40))
    assert v.effective_friction_factor == pytest.approx(0.1 / math.sin(math.radians(20)))
    no_undercut = sn.TractionAssumptions(undercut_angle_rad=0.0)
    # β = 0: f = μ·4cos(γ/2)/(π − γ + sin γ)
    assert no_undercut.effective_friction_factor == pytest.approx(
        0.1 * 4 * math.cos(math.radians(15)) / (math.pi - math.pi / 6 + 0.5))
    assert sn.TractionAssumptions(friction_factor=0.3).available_ratio == pytest.approx(
        math.exp(0.3 * math.pi))


def test_static_landing_check_is_the_hand_calculation():
    chk = sn.static_landing_check(P, 0.0)
    rho_a = P.rope.mass_per_length_kg_m  # 7800·5·π·0.01² = 12.252 kg/m
    # Top: m2 = 1350 + 12.252·5 = 1411.26 kg, m3 = 2070 + 12.252·54.7 = 2740.20 kg.
    top, bottom = chk["top"], chk["bottom"]
    assert top["rope_tension_car_N"] == pytest.approx((1350 + rho_a * 5.0) * 9.81, rel=1e-12)
    assert top["rope_tension_cw_N"] == pytest.approx((2070 + rho_a * 54.7) * 9.81, rel=1e-12)
    assert top["traction_ratio"] == pytest.approx(2740.196 / 1411.261, rel=1e-6)
    assert top["traction_ratio"] == pytest.approx(1.94166, abs=1e-5)
    assert top["traction_margin"] == pytest.approx(1.81190 / 1.94166, rel=1e-5)
    assert top["friction_factor_required"] == pytest.approx(math.log(1.941665) / math.pi,
                                                            rel=1e-5)
    # Bottom: m2 = 1350 + 12.252·54.7 = 2020.20 kg (car side), m3 = 2070 + 12.252·5 = 2131.26 kg.
    assert bottom["rope_tension_car_N"] == pytest.approx((1350 + rho_a * 54.7) * 9.81)
    assert bottom["traction_ratio"] == pytest.approx(2131.261 / 2020.196, rel=1e-6)
    assert bottom["traction_margin"] == pytest.approx(1.71748, abs=1e-5)


@pytest.mark.parametrize("landing", ["top", "bottom"])
def test_simulated_traction_margin_at_rest_matches_hand_calculation(landing):
    q4 = 0.0 if landing == "top" else -P.rope.travel_m
    r = _at_rest_at("case1", q4)
    hand = sn.static_landing_check(P, 0.0)[landing]
    tr = sn.traction_sensors(r)
    np.testing.assert_allclose(tr["traction_ratio"], hand["traction_ratio"], rtol=1e-6)
    np.testing.assert_allclose(tr["traction_margin"], hand["traction_margin"], rtol=1e-6)
    np.testing.assert_allclose(tr["friction_factor_required"],
                               hand["friction_factor_required"], rtol=1e-5)
    summ = sn.traction_summary(r)
    assert summ["min_margin"] == pytest.approx(hand["traction_margin"], rel=1e-6)
    assert summ["high_side_at_min"] == "counterweight"
    # Also the ordinary equilibrium start (car 0.21 mm below the top landing): the sag moves
    # 12.25 kg/m · 0.21 mm = 2.6 g of rope, a 2e-6 relative change.
    if landing == "top":
        eq = run("case1", profile="static", duration=1.0)
        np.testing.assert_allclose(sn.traction_sensors(eq)["traction_margin"],
                                   hand["traction_margin"], rtol=1e-5)


def test_traction_edge_cases():
    ratio, side = sn._ratio(np.array([0.0, 0.0, 10.0, 20.0]), np.array([0.0, 5.0, 20.0, 10.0]))
    assert math.isnan(ratio[0])        # no tension at all: no demand
    assert ratio[1] == math.inf         # slack car side
    assert ratio[2] == ratio[3] == 2.0
    assert list(side) == [1.0, 1.0, 1.0, -1.0]
    zero = run("case1", start="zero", err=THESIS_BALANCE_ERROR_N_M, duration=3.0)
    tr = sn.traction_sensors(zero)
    assert math.isnan(tr["traction_margin"][0])   # both ropes unstretched at t = 0
    summ = sn.traction_summary(zero)
    assert np.isfinite(summ["min_margin"]) and summ["t_min_margin_s"] > 0


@pytest.mark.parametrize("kwargs, word", [
    ({"friction_coefficient": 0.0}, "friction_coefficient"),
    ({"groove": "u"}, "groove"),
    ({"undercut_angle_rad": math.radians(120)}, "undercut_angle_rad"),
    ({"wrap_angle_rad": -1.0}, "wrap_angle_rad"),
    ({"friction_factor": -0.1}, "friction_factor"),
])
def test_traction_assumptions_are_validated(kwargs, word):
    with pytest.raises(ht.ParameterError, match=word):
        sn.TractionAssumptions(**kwargs)


# --------------------------------------------------------------------------------------------
# Fig. 22: static stretch and rope stiffness
# --------------------------------------------------------------------------------------------
def test_fig22_static_stretch_and_stiffness_hand_calculation():
    curve = sn.rope_position_curve(P, 0.0, [0.0, -P.rope.travel_m])
    top_mm, bottom_mm = 1e3 * curve["rope_static_stretch_car_m"]
    # m2·g/k3 = 1411.26·9.81/(210e9·1.5708e-3/5) = 0.2098 mm; 2020.20·9.81/6.030e6 = 3.286 mm
    assert round(top_mm, 2) == 0.21 and round(bottom_mm, 1) == 3.3
    k_top, k_bottom = curve["rope_stiffness_car_N_per_m"]
    assert k_top == pytest.approx(6.6e7, rel=0.01) and k_bottom == pytest.approx(6.0e6, rel=0.01)


def test_fig22_along_a_simulated_run():
    r = run("case1")
    rs = sn.rope_sensors(r)
    stretch = rs["rope_static_stretch_car_m"]
    assert 1e3 * stretch.min() == pytest.approx(0.2099, abs=5e-4)
    assert 1e3 * stretch.max() == pytest.approx(3.287, abs=2e-3)
    assert rs["rope_stiffness_car_N_per_m"].max() == pytest.approx(6.597e7, rel=1e-3)
    assert rs["rope_stiffness_car_N_per_m"].min() == pytest.approx(6.030e6, rel=1e-3)
    np.testing.assert_array_equal(rs["car_position_error_ropes_m"], -stretch)
    # Stretch is m2·g/k3 at the simulated car position, sample by sample.
    m2, _ = _side_masses(r)
    np.testing.assert_allclose(stretch, m2 * G / r["rope_stiffness_car_N_per_m"], rtol=1e-12)


# --------------------------------------------------------------------------------------------
# Fig. 23: torque and stator rotation
# --------------------------------------------------------------------------------------------
def _late_average_range(result, values, after_s=5.0):
    avg = sn.smoothed(result, values)
    late = result.time_s > after_s
    return float(avg[late].min()), float(avg[late].max())


def test_fig23_torque_and_stator_ranges_same_order_as_thesis():
    eq = run("case1")
    zero = run("case1", start="zero", err=THESIS_BALANCE_ERROR_N_M)
    for r in (eq, zero):
        ds = sn.drive_sensors(r)
        lo, hi = _late_average_range(r, ds["motor_torque_Nm"])
        assert lo == pytest.approx(-3776, abs=20) and hi == pytest.approx(951, abs=20)
        assert 1e3 < -lo < 1e4 and 1e2 < hi < 1e4  # thesis: −2500 … 2100 N·m
        lo, hi = _late_average_range(r, ds["stator_angle_rad"])
        assert lo == pytest.approx(-9.51e-6, rel=0.01) and hi == pytest.approx(3.776e-5, rel=0.01)
        assert 1e-6 < -lo < 1e-4 and 1e-6 < hi < 1e-4  # thesis: −2.0e-5 … 2.4e-5 rad
        # q2 = −(M + M_bal)/k2 whenever the stator is quasi-static.
        k2 = P.machine.support_rotational_stiffness_N_m_per_rad
        np.testing.assert_allclose(sn.smoothed(r, ds["stator_angle_rad"])[r.time_s > 5],
                                   -sn.smoothed(r, ds["motor_torque_Nm"])[r.time_s > 5] / k2,
                                   atol=5e-7)  # c2/k2 = 0.01 s lag at the steps
    # The thesis' Fig. 23 quantity is M + r·g·(m2 − m3) (its M_bal without the error): with
    # the thesis setting it lands within 10 % of the thesis' −2500 … 2100 N·m, and −/k2 of it
    # within 10 % of its −2.0e-5 … 2.4e-5 rad.
    ds = sn.drive_sensors(zero)
    lo, hi = _late_average_range(zero, ds["torque_nominal_balance_Nm"])
    assert lo == pytest.approx(-2500, rel=0.1) and hi == pytest.approx(2100, rel=0.1)
    k2 = P.machine.support_rotational_stiffness_N_m_per_rad
    assert -hi / k2 == pytest.approx(-2.0e-5, rel=0.1)
    assert -lo / k2 == pytest.approx(2.4e-5, rel=0.1)


# --------------------------------------------------------------------------------------------
# Car, counterweight, frame; both models; files
# --------------------------------------------------------------------------------------------
def test_jerk_follows_the_reference():
    r = run("case1", duration=20.0)
    cs = sn.car_sensors(r)
    t = r.time_s
    m = (t > 1.85) & (t < 2.25)  # first constant-jerk phase of trip 1 (−1.84 m/s³)
    assert cs["car_jerk_m_s3"][m].mean() == pytest.approx(-1.84, rel=0.02)
    smooth_err = sn.smoothed(r, cs["car_jerk_m_s3"]) - sn.smoothed(r, cs["car_jerk_ref_m_s3"])
    assert np.abs(smooth_err).max() < 0.05
    raw = sn.car_sensors(r, jerk_cutoff_hz=None)["car_jerk_m_s3"]
    assert np.abs(raw).max() >= np.abs(cs["car_jerk_m_s3"]).max()


def test_accelerations_are_derivatives_of_the_speeds():
    r = run("case1", duration=20.0)
    t = r.time_s
    cs, cw = sn.car_sensors(r), sn.counterweight_sensors(r)
    for a, v in ((cs["car_accel_m_s2"], r["car_speed_m_s"]),
                 (cw["counterweight_accel_m_s2"], cw["counterweight_speed_m_s"])):
        diff = sn.smoothed(r, np.gradient(v, t)) - sn.smoothed(r, a)
        assert np.abs(diff).max() < 1e-3


def test_frame_load_two_ways():
    rest = run("case1", profile="static", duration=1.0)
    fl = sn.frame_load_sensors(rest)
    m2, m3 = _side_masses(rest)
    np.testing.assert_allclose(fl["frame_load_ropes_N"], (m2 + m3) * G, rtol=1e-6)
    np.testing.assert_allclose(fl["frame_support_force_N"], fl["frame_load_ropes_N"], rtol=1e-6)
    np.testing.assert_allclose(fl["frame_load_with_machine_weight_N"] - fl["frame_load_ropes_N"],
                               P.machine.frame_mass_kg * G)
    moving = sn.frame_load_sensors(run("case1"))
    assert np.abs(moving["frame_support_force_N"] / moving["frame_load_ropes_N"] - 1).max() < 1e-3


def test_both_models_give_the_same_sensors():
    a, m = run("case1", duration=3.0), run("case1", "mujoco", duration=3.0)
    va, vm = sn.virtual_sensors(a), sn.virtual_sensors(m)
    for name, tol in (("rope_tension_car_N", 100.0), ("rope_tension_cw_N", 100.0),
                      ("motor_torque_Nm", 50.0), ("stator_angle_rad", 5e-7),
                      ("frame_load_ropes_N", 200.0), ("traction_margin", 1e-2),
                      ("rope_static_stretch_car_m", 1e-7)):
        assert np.abs(va[name] - vm[name]).max() < tol, name


def test_virtual_sensors_names_units_and_saved_runs(tmp_path):
    r = run("case2", duration=2.0)
    vs = sn.virtual_sensors(r)
    assert list(vs) == list(sn.SENSORS)
    for name, arr in vs.items():
        assert arr.shape == r.time_s.shape, name
        unit = sn.SENSORS[name][0]
        assert unit == "1" or name.endswith(("_s", "_N", "_m", "_kg", "_Nm", "_rad", "_N_per_m",
                                             "_m_s", "_m_s2", "_m_s3")), name
    r.save(tmp_path / "run")
    back = sn.virtual_sensors(load_run(tmp_path / "run"))
    for name in ("rope_tension_cw_N", "traction_margin", "rope_static_stretch_car_m"):
        np.testing.assert_allclose(back[name], vs[name], rtol=1e-8)


def test_ride_quality_per_trip():
    full = run("case1")
    trips = sn.ride_quality(full)
    assert [t["direction"] for t in trips] == ["down", "up"]
    for t in trips:
        m = t["metrics"]
        assert m is not None
        assert m["max_accel_m_s2"] == pytest.approx(1.0, rel=0.05)
        assert m["max_decel_m_s2"] == pytest.approx(1.0, rel=0.05)
        assert m["direction"] == (-1.0 if t["direction"] == "down" else 1.0)
        assert m["max_speed_m_s"] == pytest.approx(6.0, rel=1e-3)
    short = sn.ride_quality(run("case1", duration=3.0))
    assert short[0]["metrics"] is None and "run ends" in short[0]["reason"]
