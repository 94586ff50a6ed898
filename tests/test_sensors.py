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


@pytest.mark.slow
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
    ({"undercut_angle_rad": math.radians(106)}, "undercut_angle_rad"),   # limit 105°
    ({"groove_angle_rad": math.radians(24)}, "groove_angle_rad"),        # semicircular ≥ 25°
    ({"groove": "v", "groove_angle_rad": math.radians(34)}, "groove_angle_rad"),  # V ≥ 35°
    ({"groove": "v_unhardened", "groove_angle_rad": math.radians(30)}, "groove_angle_rad"),
    ({"undercut_angle_rad": math.radians(100), "groove_angle_rad": math.radians(80)}, "grip"),
    ({"wrap_angle_rad": -1.0}, "wrap_angle_rad"),
    ({"friction_factor": -0.1}, "friction_factor"),
    ({"emergency_deceleration_m_s2": 0.4}, "emergency_deceleration_m_s2"),
])
def test_traction_assumptions_are_validated(kwargs, word):
    with pytest.raises(ht.ParameterError, match=word):
        sn.TractionAssumptions(**kwargs)


@pytest.mark.parametrize("override, word", [
    ({"traction.undercut_angle_deg": 106.0}, r"traction\.undercut_angle_deg = 106.0"),
    ({"traction.groove_angle_deg": 20.0}, r"traction\.groove_angle_deg = 20.0: expected at "
                                          r"least 25"),
    ({"traction.groove": "v", "traction.groove_angle_deg": 30.0}, r"at least 35 deg"),
    ({"traction.undercut_angle_deg": 100.0, "traction.groove_angle_deg": 80.0}, "no grip"),
    ({"traction.emergency_deceleration_m_s2": 0.3}, "emergency_deceleration_m_s2"),
])
def test_machine_file_traction_bounds(override, word):
    with pytest.raises(ht.ParameterError, match=word):
        P.replace(override)
    # the bounds themselves are accepted
    assert P.replace({"traction.undercut_angle_deg": 105.0}).traction.undercut_angle_deg == 105
    assert P.replace({"traction.groove": "v", "traction.groove_angle_deg": 35.0})


def test_groove_factors_by_hand():
    from hoisttwin.plant.traction import groove_factor

    b, g = math.radians(90), math.radians(30)
    # semicircular: 4(cos 15° − sin 45°)/(π − π/2 − π/6 − 1 + 0.5), the same for every condition
    semi = 4 * (math.cos(g / 2) - math.sin(b / 2)) / (math.pi - b - g - math.sin(b) + math.sin(g))
    assert groove_factor("semicircular", b, g) == pytest.approx(semi, rel=1e-15)
    assert groove_factor("semicircular", b, g, "stalled") == pytest.approx(semi, rel=1e-15)
    # hardened V: 1/sin(γ/2), every condition
    g40 = math.radians(40)
    assert groove_factor("v", b, g40) == groove_factor("v", b, g40, "stalled") \
        == pytest.approx(1 / math.sin(g40 / 2))
    # unhardened V: undercut formula while holding, 1/sin(γ/2) when stalled
    hold = 4 * (1 - math.sin(b / 2)) / (math.pi - b - math.sin(b))   # 2.0526 at β = 90°
    assert groove_factor("v_unhardened", b, g40) == pytest.approx(hold, rel=1e-15)
    assert hold == pytest.approx(2.0526, abs=1e-4)
    assert groove_factor("v_unhardened", b, g40, "stalled") == pytest.approx(1 / math.sin(g40 / 2))
    # β = 0 unhardened V: 4/π
    assert groove_factor("v_unhardened", 0.0, g40) == pytest.approx(4 / math.pi)
    with pytest.raises(ValueError, match="condition"):
        groove_factor("v", b, g, "running")


def test_traction_assumptions_come_from_the_machine_file():
    a = sn.TractionAssumptions.from_params(P)
    assert a.friction_coefficient == P.traction.friction_coefficient == 0.1
    assert a.groove == "semicircular" and a.source == "machine file [traction]"
    assert math.degrees(a.undercut_angle_rad) == pytest.approx(90.0)
    assert a.effective_friction_factor == pytest.approx(sn.TractionAssumptions().
                                                        effective_friction_factor)
    # None overrides (CLI options left at their default) fall back to the file
    assert sn.TractionAssumptions.from_params(P, friction_coefficient=None) == a
    o = sn.TractionAssumptions.from_params(P, friction_coefficient=0.12)
    assert o.friction_coefficient == 0.12 and "overrides" in o.source
    # --set traction.friction_coefficient=0.12 reaches the running margin: e^(0.02·1.892·π)
    r = run("case1", profile="static", duration=1.0)
    p12 = P.replace({"traction.friction_coefficient": 0.12})
    m10 = sn.traction_sensors(r)["traction_margin"]
    m12 = sn.traction_sensors(r, sn.TractionAssumptions.from_params(p12))["traction_margin"]
    np.testing.assert_allclose(m12 / m10, math.exp(0.02 * a.groove_factor() * math.pi),
                               rtol=1e-12)
    assert "μ = 0.1 (machine file [traction])" in sn.traction_summary(r)["assumptions"]


def _check(checks, name):
    return next(c for c in checks if c["name"] == name)


def test_en81_50_checks_thesis_machine_by_hand():
    checks = sn.en81_50_checks(P)
    assert [c["name"] for c in checks] == [
        "car loading", "emergency braking, empty car up", "emergency braking, rated load down",
        "car stalled"]
    rho_a, q = P.rope.mass_per_length_kg_m, P.car.max_load_kg  # 12.252 kg/m, 1385 kg
    f_semi = 0.18920 / 0.1
    # Car loading: bottom landing, 1.25·1385 kg; μ = 0.1; must hold.
    c = _check(checks, "car loading")
    m2, m3 = 1350 + 1.25 * q + rho_a * 54.7, 2070 + rho_a * 5.0
    assert c["ratio"] == pytest.approx(m2 / m3, rel=1e-9)            # 1.7602
    assert c["available_ratio"] == pytest.approx(math.exp(0.1 * f_semi * math.pi), rel=1e-4)
    assert c["must"] == "hold" and c["met"] and c["margin"] == pytest.approx(1.0294, abs=1e-4)
    # Emergency braking, empty car at the top going up, a = 0.5: T1 = m3(g+a), T2 = m2(g−a);
    # μ = 0.1/(1 + 6/10) = 0.0625.
    c = _check(checks, "emergency braking, empty car up")
    m2, m3 = 1350 + rho_a * 5.0, 2070 + rho_a * 54.7
    assert c["friction_coefficient"] == pytest.approx(0.0625, rel=1e-12)
    assert c["ratio"] == pytest.approx(m3 * (G + 0.5) / (m2 * (G - 0.5)), rel=1e-9)   # 2.150
    assert not c["met"] and c["margin"] == pytest.approx(1.4499 / 2.1502, rel=1e-3)
    # Car stalled: counterweight on its buffer (only its 54.7 m of rope hangs on that side),
    # empty car at the top, μ = 0.2: the ropes must slip, T1/T2 ≥ e^(f·α) = 3.283.
    c = _check(checks, "car stalled")
    assert c["must"] == "slip" and "must slip" in c["requirement"]
    assert c["ratio"] == pytest.approx((1350 + rho_a * 5.0) / (rho_a * 54.7), rel=1e-9)  # 2.106
    assert c["available_ratio"] == pytest.approx(math.exp(0.2 * f_semi * math.pi), rel=1e-4)
    assert not c["met"]  # 2.106 < 3.283: the machine could haul the empty car up
    assert c["margin"] == pytest.approx(c["ratio"] / c["available_ratio"], rel=1e-12)


def test_emergency_braking_verdict_is_the_groove_not_the_rope_mass():
    # Docs §4: with no rope mass at all, car/counterweight 1350/2070 (1.533) decelerating at
    # 0.5 m/s² with μ = 0.0625 on a single 180° wrap needs f/μ ≥ ln(1.533·10.31/9.31)/(π·0.0625)
    # = 2.70, more than the best undercut U-groove EN 81-50 admits (β = 105°, γ = 25°: 2.22).
    from hoisttwin.plant.traction import groove_factor

    need = math.log(2070 / 1350 * (G + 0.5) / (G - 0.5)) / (math.pi * 0.0625)
    assert need == pytest.approx(2.70, abs=0.005)
    best_u = groove_factor("semicircular", math.radians(105), math.radians(25))
    assert best_u == pytest.approx(2.222, abs=1e-3) and best_u < need
    # the lightest rope the machine file accepts (500 kg/m³: 0.79 kg/m) is close to massless
    light = P.replace({"rope.density_kg_m3": 500.0})
    best = sn.TractionAssumptions.from_params(light, undercut_angle_rad=math.radians(105),
                                              groove_angle_rad=math.radians(25))
    c = _check(sn.en81_50_checks(light, best), "emergency braking, empty car up")
    w = light.rope.mass_per_length_kg_m
    m2, m3 = 1350 + w * 5.0, 2070 + w * 54.7
    assert c["groove_factor_limit"] == pytest.approx(
        math.log(m3 * (G + 0.5) / (m2 * (G - 0.5))) / (math.pi * 0.0625), rel=1e-9)
    assert need < c["groove_factor_limit"] < need + 0.1 and not c["met"]  # 43 kg of rope
    # a hardened 35° V-groove (f/μ = 3.33) meets it; a double wrap (α = 360°) halves the need
    v35 = sn.TractionAssumptions.from_params(light, groove="v",
                                             groove_angle_rad=math.radians(35))
    assert _check(sn.en81_50_checks(light, v35), "emergency braking, empty car up")["met"]
    dw = sn.TractionAssumptions.from_params(light, wrap_angle_rad=2 * math.pi)
    assert _check(sn.en81_50_checks(light, dw), "emergency braking, empty car up")[
        "groove_factor_limit"] == pytest.approx(c["groove_factor_limit"] / 2, rel=1e-9)


def test_en81_50_checks_rope_corrected_machine():
    from hoisttwin.params import load_params

    p = load_params("mx_rope_corrected")
    assert p.rope.mass_per_length_kg_m == pytest.approx(8 * 0.35, rel=1e-5)
    assert p.rope.axial_stiffness_N == pytest.approx(8 * 80e9 * 35e-6, rel=1e-5)
    checks = {c["name"]: c for c in sn.en81_50_checks(p)}
    # 2.8 kg/m instead of 12.25: 153.2 kg of rope on the counterweight side with the car at
    # the top instead of 670 kg, so the stalled car now slips (T1/T2 = 1364/153.2 = 8.91
    # ≥ 3.28), but emergency braking still fails on this groove and wrap (needs f/μ ≥ 3.0)
    assert checks["car stalled"]["met"]
    assert checks["car stalled"]["ratio"] == pytest.approx((1350 + 14.0) / (2.8 * 54.7),
                                                           rel=1e-4)
    assert checks["car loading"]["met"]
    assert not checks["emergency braking, empty car up"]["met"]
    assert checks["emergency braking, empty car up"]["groove_factor_limit"] == \
        pytest.approx(3.01, abs=0.01)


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


@pytest.mark.slow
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
    for t, tr in zip(trips, full.scenario.reference.trips, strict=True):
        m = t["metrics"]
        assert m is not None and t["phase_source"] == "reference" and t["not_applicable"] == {}
        assert m["max_accel_m_s2"] == pytest.approx(1.0, rel=0.05)
        assert m["max_decel_m_s2"] == pytest.approx(1.0, rel=0.05)
        assert m["direction"] == (-1.0 if t["direction"] == "down" else 1.0)
        assert m["max_speed_m_s"] == pytest.approx(6.0, rel=1e-3)
        # regions = the reference's jerk breakpoints: constant speed 8.29–10.03 s (trip 1)
        seg = tr.segment_times_s
        assert m["constant_speed_window_start_s"] == pytest.approx(seg[3], abs=0.005)
        assert m["constant_speed_window_end_s"] == pytest.approx(seg[4], abs=0.005)
        assert m["constant_acceleration_window_start_s"] == pytest.approx(seg[1], abs=0.005)
        # the residual car vibration is a few 1e-2 m/s² (measured 0.022 and 0.056), not the
        # 0.18–0.29 m/s² the old 95 %-speed window reported (the Wk high pass's response to
        # the jerk-out); reading the phases from the simulated acceleration instead gives the
        # same within 5 %
        assert 0.01 < m["max_pk_pk_vibration_m_s2"] < 0.08
        assert m["a95_pk_pk_vibration_m_s2"] <= m["max_pk_pk_vibration_m_s2"]
        assert m["n_pk_pk"] >= 30
    measured = sn.ride_quality(full, phases=None)
    for t, u in zip(trips, measured, strict=True):
        assert u["phase_source"] == "measured"
        assert u["metrics"]["max_pk_pk_vibration_m_s2"] == pytest.approx(
            t["metrics"]["max_pk_pk_vibration_m_s2"], rel=0.05)
    short = sn.ride_quality(run("case1", duration=3.0))
    assert short[0]["metrics"] is None and "run ends" in short[0]["reason"]


def test_ride_quality_a95_acceleration_over_the_whole_plateau():
    # Issue: in case 2 trip 2 the old A95 region was 19 samples around an overshoot (A95 =
    # max). Now it is the constant-acceleration phase between the jerk phases, 5.46 s.
    m = sn.ride_quality(run("case2"))[1]["metrics"]
    length = m["constant_acceleration_window_end_s"] - m["constant_acceleration_window_start_s"]
    assert length == pytest.approx(6.0 / 1.0 - 1.0 / 1.84, abs=0.01)   # v/a − a/j
    assert m["a95_accel_m_s2"] < m["max_accel_m_s2"] - 0.005           # 1.050 against 1.064
    assert m["a95_accel_m_s2"] == pytest.approx(1.0, abs=0.06)
