"""Analytic 5-DOF model against theory: equilibrium, static stretch, energy, Jacobian, thesis."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import THESIS_BALANCE_ERROR_N_M, run

import hoisttwin as ht
from hoisttwin.plant.analytic import N_MECH, AnalyticModel
from hoisttwin.plant.analytic import STATE_INDEX as S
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


def test_jacobian_matches_finite_differences():
    model = AnalyticModel(ht.build_case(case="case2"))
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = model.initial_state()
        x[:11] += rng.normal(size=11) * np.array(
            [1e-6, 1e-5, 50, 20, 20, 1e-3, 1e-3, 10, 3, 3, 1e3])
        x[S["q4"]] = -rng.uniform(0.0, 49.7)
        t = rng.uniform(0, 50)
        J = model.jac(t, x)
        Jn = np.empty_like(J)
        for i in range(x.size):
            h = 1e-5 * max(abs(x[i]), 1e-3) if i < N_MECH else 1.0
            xp, xm = x.copy(), x.copy()
            xp[i] += h
            xm[i] -= h
            Jn[:, i] = (model.rhs(t, xp) - model.rhs(t, xm)) / (2 * h)
        scale = np.abs(Jn).max(axis=1, keepdims=True) + 1e-30
        # Central differences (h = 1e-5 relative): truncation + round-off stay below 1e-6.
        assert np.max(np.abs(J - Jn) / scale) < 1e-5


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


def test_scalar_jacobian_is_bit_identical_to_the_vector_form():
    """The thesis setting's scalar Jacobian (``_jac_plain``) equals the vector form bit for
    bit on random states (both ropes taut and either slack; ripple and imbalance on), and a
    run with either gives the same states and solver work — equal to round-off is not
    enough: LSODA's method switching reacts to it (docs in ``AnalyticModel.jac``)."""
    import hoisttwin as ht
    from hoisttwin.plant.analytic import AnalyticModel, integrate
    from hoisttwin.plant.sampling import sample_times

    rng = np.random.default_rng(7)
    spread = np.array([1e-4, 1e-4, 3.0, 5.0, 5.0, 1e-3, 1e-2, 30.0, 6.0, 6.0, 2000.0])
    for case, overrides in (("case1", {}), ("case3", {
            "machine.imbalance_mass_kg": 5.0, "machine.imbalance_eccentricity_m": 0.01,
            "drive.torque_ripple_orders": [6.0, 12.0],
            "drive.torque_ripple_amplitudes_N_m": [40.0, 10.0]})):
        model = AnalyticModel(ht.build_case(case=case, overrides=overrides))
        x0 = model.initial_state()
        for k in range(300):
            x = x0.copy()
            x[:11] += rng.normal(size=11) * spread
            x[3] = np.clip(x[3], -49.0, 0.0)
            x[0] += (0.05, -0.08, 0.0)[k % 3]  # slacken one rope or the other
            assert np.array_equal(model._jac_plain(x), model._jac_general(0.0, x)), (case, k)
    sc = ht.build_case(case="case2", duration_s=20.0)
    t = sample_times(sc)
    fast = AnalyticModel(sc)
    slow = AnalyticModel(sc)
    slow.jac = lambda tt, x: slow._jac_general(tt, x)
    (xa, ia), (xb, ib) = integrate(fast, t), integrate(slow, t)
    assert np.array_equal(xa, xb) and ia["nfev"] == ib["nfev"] and ia["njev"] == ib["njev"]
