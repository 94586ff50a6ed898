"""Analytic 5-DOF model against theory: equilibrium, static stretch, energy, Jacobian, thesis."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import THESIS_BALANCE_ERROR_N_M, run

import hoisttwin as ht
from hoisttwin.plant.analytic import STATE_INDEX as S
from hoisttwin.plant.analytic import AnalyticModel
from hoisttwin.plant.ropes import RopeModel


def test_equilibrium_is_a_fixed_point():
    for case in ("case1", "case2", "case3"):
        model = AnalyticModel(ht.build_case(case=case))
        x = model.initial_state()
        f = model.rhs(0.0, x)[:11]
        # Accelerations are sums of forces ~1e4 N over masses ~1e3 kg; zero to round-off.
        assert np.max(np.abs(f)) < 1e-9
        kc, kw, _, _, m2, m3 = model.ropes.at(x[S["q4"]])
        g = model.g
        # Static stretch m·g/k on both sides, and the pads carry both rope loads.
        assert x[S["q1"]] - x[S["q4"]] == pytest.approx(m2 * g / kc, rel=1e-12)
        assert x[S["q1"]] + x[S["q5"]] == pytest.approx(m3 * g / kw, rel=1e-12)
        assert x[S["q1"]] == pytest.approx(-(m2 + m3) * g / model.k1, rel=1e-12)


def test_static_stretch_top_and_bottom_fig22a(thesis):
    """Thesis Fig. 22a: car-position error due to the ropes 0.21 mm (top), 3.3 mm (bottom)."""
    ropes = RopeModel(thesis, 0.0)
    g = thesis.environment.gravity_m_s2
    for q4, expected in ((0.0, 0.21e-3), (-49.7, 3.3e-3)):
        kc, _, _, _, m2, _ = ropes.at(q4)
        assert m2 * g / kc == pytest.approx(expected, rel=0.03)
    # The simulated car at rest shows the same stretch (consistent balance, equilibrium start).
    r = run("case1")
    t, err = r.time_s, r["car_position_error_m"]
    at_top, at_bottom = err[t < 1.5], err[(t > 19.0) & (t < 23.0)]
    kc_b, _, _, _, m2_b, _ = ropes.at(-49.7)
    assert np.allclose(at_top, -0.21e-3, rtol=0.03)
    # At the bottom the pads (q1) add ~4e-7 m and the sheave has settled; 1 % agreement.
    assert np.allclose(at_bottom, -m2_b * g / kc_b, rtol=0.01)


def test_equilibrium_static_profile_holds_still():
    r = run("case1", profile="static", duration=12.0)
    t = r.time_s
    assert np.max(np.abs(r["rotor_angle_rad"][t >= 10.0])) < 1e-8
    assert np.max(np.abs(r["car_speed_m_s"])) < 1e-9


def test_energy_balance_full_run():
    """∫P_motor + ∫P_gravity = ΔE + W_dissipated − W_parametric, to 1e-3 of the motor work."""
    for case in ("case1", "case3"):
        eb = run(case).summary()["energy_balance"]
        assert abs(eb["residual_rel_gross_motor_work"]) < 1e-3
        # Even without the parametric term (the thesis' bookkeeping) the balance closes to
        # 1e-3 here, because the rope mass moved from one side to the other nearly cancels.
        assert abs(eb["residual_without_parametric_rel"]) < 1e-3
        assert eb["motor_work_gross_J"] > 1e5


def test_jacobian_against_hand_formulas():
    """Entries of the Jacobian (central differences of the compiled equations) against
    eq. (11) + (13) differentiated by hand, at random states near the reference with both
    ropes taut: 1e-6 relative."""
    model = AnalyticModel(ht.build_case(case="case2"))
    m = model.scenario.params.machine
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = model.initial_state()
        x[S["q4"]] = -rng.uniform(1.0, 48.0)
        # Both ropes stretched (e_car = q1 + r·q3 − q4, e_cw = q1 − r·q3 + q5 of 5–20 mm).
        x[S["q3"]] = (x[S["q4"]] + rng.uniform(0.005, 0.02)) / m.sheave_radius_m
        x[S["q5"]] = m.sheave_radius_m * x[S["q3"]] + rng.uniform(0.005, 0.02)
        t = rng.uniform(0, 50)  # moving with the reference, the rotor within ~1e-3 rad/s
        v_ref = model.reference.speed_at(t)
        x[S["v4"]] = v_ref + rng.normal(0, 1e-3)
        x[S["v3"]] = v_ref / m.sheave_radius_m + rng.normal(0, 1e-3)
        J = model.jac(t, x)
        kc, kw, cc, cw, m2, m3 = model.ropes.at(float(x[S["q4"]]))
        r, k1 = m.sheave_radius_m, m.support_stiffness_N_per_m
        hand = {("v1", "q1"): -(k1 + kc + kw) / m.frame_mass_kg,
                ("v4", "q1"): kc / m2, ("v4", "v1"): cc / m2,
                ("v5", "q5"): -kw / m3,
                ("v3", "q3"): -r * r * (kc + kw) / m.rotor_inertia_kg_m2,
                ("v3", "M"): 1.0 / m.rotor_inertia_kg_m2,
                ("v2", "M"): -1.0 / m.stator_inertia_kg_m2,
                ("M", "v3"): -model.drive.kp / model.drive.time_constant_s,
                ("M", "M"): -1.0 / model.drive.time_constant_s,
                ("q4", "v4"): 1.0}
        for (row, col), value in hand.items():
            assert J[S[row], S[col]] == pytest.approx(value, rel=1e-6), (row, col)
        assert J[S["v1"], S["xi_speed"]] == 0.0  # no dependence: exactly zero


def test_profile_reference_columns():
    r = run("case1")
    assert r["rotor_angle_ref_rad"].min() == pytest.approx(-248.5, abs=1e-9)
    assert np.max(np.abs(r["rotor_speed_ref_rad_s"])) == pytest.approx(30.0, abs=1e-9)
    assert r["car_position_ref_m"][-1] == 0.0
    trips = r.scenario.reference.trips
    assert trips[0].end_s == pytest.approx(16.5, abs=0.1)
    assert trips[1].end_s == pytest.approx(38.5, abs=0.1)


@pytest.mark.slow
def test_thesis_fig8_drift():
    """Zero start, zero reference, thesis balance error: 1.2e-4 rad/s, −6e-3 rad at 50 s."""
    r = run("case1", start="zero", profile="static", err=THESIS_BALANCE_ERROR_N_M)
    t = r.time_s
    assert r["rotor_angle_rad"][-1] == pytest.approx(-6e-3, rel=0.05)
    assert np.mean(r["rotor_speed_rad_s"][t > 20]) == pytest.approx(-1.2e-4, rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
def test_thesis_section31_car_position_error(case):
    """Section 3.1 (load case 1): −4.0 mm, −4.2 mm, −1.1 mm within 0.15 mm; the same setting
    must hold for the other cases (their thesis values are withheld: only run and sanity)."""
    r = run(case, start="zero", err=THESIS_BALANCE_ERROR_N_M)
    kf = r.summary()["key_figures"]["trips"]
    first, second = kf[0]["car_position_error_m"]["min"], kf[1]["car_position_error_m"]["min"]
    end2 = kf[1]["car_position_error_at_stop_m"]
    if case == "case1":
        assert first == pytest.approx(-4.0e-3, abs=0.15e-3)
        assert second == pytest.approx(-4.2e-3, abs=0.15e-3)
        assert end2 == pytest.approx(-1.1e-3, abs=0.15e-3)
    else:
        # Thesis Fig. 21b: heavier loads sit further from the reference, same shape.
        base = run("case1", start="zero", err=THESIS_BALANCE_ERROR_N_M)
        b = base.summary()["key_figures"]["trips"]
        assert first < b[0]["car_position_error_m"]["min"] < 0
        assert second < b[1]["car_position_error_m"]["min"] < 0


@pytest.mark.slow
@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
def test_default_solver_accuracy(case):
    """Default solver's car position within 10 µm of a tight-tolerance solution."""
    fast, tight = run(case), run(case, tight=True)
    assert np.max(np.abs(fast["car_position_m"] - tight["car_position_m"])) < 10e-6
