"""Controller blocks (docs/control.md): thesis, pi, cascade; torque and torque-rate limits."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from conftest import THESIS_BALANCE_ERROR_N_M
from scipy.integrate import solve_ivp

import hoisttwin as ht
from hoisttwin.params import ParameterError
from hoisttwin.plant.analytic import STATE_INDEX as S
from hoisttwin.plant.analytic import STATE_NAMES, AnalyticModel
from hoisttwin.plant.controller import (
    CONTROLLER_STATES,
    DriveController,
    design_pi,
    rigid_body_inertia_kg_m2,
)
from hoisttwin.plant.result import COLUMNS, DRIVE_COLUMNS

P = ht.thesis_params()


@functools.cache
def _run(case: str, controller: str, model: str = "analytic", profile: str = "thesis",
         err: float = 0.0, limit: float = 0.0, duration: float = 50.0):
    sc = ht.build_case(case=case, controller=controller, profile=profile,
                       balance_torque_error_N_m=err, duration_s=duration,
                       overrides={"drive.torque_limit_N_m": limit} if limit else None)
    return ht.simulate(sc, model)


def test_thesis_is_the_default_and_plain():
    sc = ht.build_case(case="case1")
    assert sc.controller == "thesis" and sc.describe()["controller"] == "thesis"
    drive = DriveController.from_params(P, "thesis")
    assert drive.plain and drive.ki == 0.0 and drive.kx == 0.0
    assert drive.kp == P.drive.speed_gain_N_m_s
    with pytest.raises(ParameterError, match="controller"):
        ht.build_case(case="case1", controller="pid")


def test_controller_states_are_appended_last():
    """Existing state indices are unchanged; the controller integrals come last."""
    assert STATE_NAMES[-2:] == CONTROLLER_STATES
    assert S["M"] == 10 and S["W_friction"] == 18


def test_jacobian_of_the_controller_block():
    """The drive rows of the Jacobian against the block's equations differentiated by hand
    (docs/control.md): PI, u = Kp·(v_ref/r − ω) + Ki·ξ_ω, τ·Ṁ = u − M, ξ̇_ω = v_ref/r − ω;
    cascade adds ω_cmd = … + (Kx·e_x + Kxi·ξ_x)/r with e_x = x_ref − q4."""
    for kind in ("pi", "cascade"):
        model = AnalyticModel(ht.build_case(case="case2", controller=kind))
        dr = model.drive
        x = model.initial_state()
        x[S["q4"]] -= 20.0  # the rigid-body motion of the start state: ropes as stretched
        x[S["q3"]] -= 20.0 / dr.sheave_radius_m
        x[S["q5"]] += 20.0
        J = model.jac(10.0, x)
        tau, r = dr.time_constant_s, dr.sheave_radius_m
        hand = {("M", "v3"): -dr.kp / tau, ("M", "xi_speed"): dr.ki / tau,
                ("xi_speed", "v3"): -1.0}
        if kind == "cascade":
            hand.update({("M", "q4"): -dr.kp * dr.kx / (r * tau),
                         ("xi_speed", "q4"): -dr.kx / r,
                         ("M", "xi_position"): dr.kp * dr.kxi / (r * tau),
                         ("xi_position", "q4"): -1.0 if dr.kxi != 0.0 else 0.0,
                         ("xi_speed", "xi_position"): dr.kxi / r})
        for (row, col), value in hand.items():
            assert J[S[row], S[col]] == pytest.approx(value, rel=1e-6, abs=1e-9), (kind, row,
                                                                                 col)


def test_torque_limit_and_anti_windup():
    p = P.replace({"drive.torque_limit_N_m": 3000.0})
    drive = DriveController.from_params(p, "pi")
    # A large speed error: the command saturates at T − M_bal, and the integrator stops
    # while the error drives u further into the limit ...
    w, u, u_sat, Mdot, Mt, dxw, _dxx, sat, _rate, _lim, integ = drive.evaluate(
        0.0, 1.0, 0.0, 0.0, 0.0, -500.0, 0.0, 0.0)
    assert sat and u > u_sat == pytest.approx(3500.0) and dxw == 0.0 and not integ
    # ... but integrates again when the error would pull u out of the limit.
    out = drive.evaluate(0.0, 0.0, 0.0, 1.0, 0.0, -500.0, 1.0, 0.0)
    assert out[7] and out[5] == pytest.approx(-1.0)
    # The torque on the rotor is clipped.
    assert drive.evaluate(0.0, 0.0, 0.0, 0.0, 5000.0, 0.0, 0.0, 0.0)[4] == 3000.0
    # Torque-rate limit.
    q = P.replace({"drive.torque_rate_limit_N_m_s": 1e4})
    assert DriveController.from_params(q, "thesis").evaluate(
        0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)[3] == 1e4


def test_pole_placement_design():
    J = rigid_body_inertia_kg_m2(P, 0.0)
    # J2 + r²·(m_c + m_cw + ρA(2 L0 + L_tot)) = 65 + 0.04·(1350 + 2070 + 12.252·59.7)
    assert J == pytest.approx(65 + 0.04 * (3420 + P.rope.mass_per_length_kg_m * 59.7))
    kp, ki = design_pi(J, 30.0, 0.7)
    assert kp == pytest.approx(2 * 0.7 * 30 * J) and ki == pytest.approx(900 * J)
    p = P.replace({"drive.speed_bandwidth_rad_s": 30.0})
    drive = DriveController.from_params(p, "pi", 320.0)
    assert (drive.kp, drive.ki) == pytest.approx(design_pi(rigid_body_inertia_kg_m2(P, 320.0),
                                                           30.0, 0.7))


def _closed_form_step(t: np.ndarray, wn: float, zeta: float) -> np.ndarray:
    """Step response of (2ζωn·s + ωn²)/(s² + 2ζωn·s + ωn²), ζ < 1."""
    sig, wd = zeta * wn, wn * math.sqrt(1 - zeta**2)
    e = np.exp(-sig * t)
    return 1 - e * (np.cos(wd * t) + sig / wd * np.sin(wd * t)) + 2 * sig / wd * e * np.sin(
        wd * t)


def _overshoot_settling(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    outside = np.flatnonzero(np.abs(y - 1.0) > 0.02)
    return float(y.max() - 1.0), float(t[outside[-1] + 1])


@pytest.mark.parametrize("zeta", [0.5, 0.7])
@pytest.mark.parametrize("wn,motor_filter", [(20.0, False), (5.0, True)])
def test_pi_step_response_on_the_rigid_body(zeta, wn, motor_filter):
    """PI designed by pole placement on J_eq·ω̇ = M: overshoot and 2 % settling time of a
    speed step within 2 % of the closed-form second-order response — on the rigid body with
    the torque command applied directly, and with the thesis' motor filter τ = 1 ms in the
    loop (ωn·τ = 0.005: the filter's lag stays below the 2 %; at ωn = 20 rad/s it is ~3 %)."""
    p = P.replace({"drive.speed_bandwidth_rad_s": wn, "drive.speed_damping_ratio": zeta})
    drive = DriveController.from_params(p, "pi", 0.0)
    J = rigid_body_inertia_kg_m2(P, 0.0)
    w_ref = 1.0  # rad/s step, as a car-speed reference r·ω_ref

    def f(_t, y):
        w, M, xi = y
        out = drive.evaluate(0.0, w_ref * drive.sheave_radius_m, 0.0, w, M, 0.0, xi, 0.0)
        if not motor_filter:
            return [out[2] / J, 0.0, out[5]]
        return [out[4] / J, out[3], out[5]]

    t = np.linspace(0.0, 6.0 / (zeta * wn), 40001)
    sol = solve_ivp(f, (0, t[-1]), [0.0, 0.0, 0.0], t_eval=t, rtol=1e-9, atol=1e-12,
                    method="LSODA")
    os_sim, ts_sim = _overshoot_settling(t, sol.y[0])
    os_cf, ts_cf = _overshoot_settling(t, _closed_form_step(t, wn, zeta))
    assert os_sim == pytest.approx(os_cf, rel=0.02)
    assert ts_sim == pytest.approx(ts_cf, rel=0.02)


def test_short_runs_both_backends_and_columns():
    """pi and cascade run on both backends (0.4 s), with the controller columns."""
    for controller in ("pi", "cascade"):
        a = _run("case1", controller, duration=0.4)
        m = _run("case1", controller, "mujoco", duration=0.4)
        assert list(a.columns) == [*COLUMNS, *DRIVE_COLUMNS] == list(m.columns)
        assert np.max(np.abs(a["car_position_m"] - m["car_position_m"])) < 20e-6
        d = a.summary()["drive"]
        assert d["controller"] == controller and d["peak_torque_N_m"] > 0
    assert list(_run("case1", "thesis", duration=0.4).columns) == list(COLUMNS)


@pytest.mark.slow
def test_pi_removes_the_balance_torque_drift():
    """Static reference, the thesis' −1194.7 N·m error: thesis loop −5.97e-3 rad at 50 s, the
    PI loop below 1e-5 rad (the offset is ΔM/Ki)."""
    r = _run("case1", "pi", profile="static", err=THESIS_BALANCE_ERROR_N_M)
    assert abs(r["rotor_angle_rad"][-1]) < 1e-5
    assert r["rotor_angle_rad"][-1] == pytest.approx(
        THESIS_BALANCE_ERROR_N_M / P.drive.speed_integral_gain_N_m_per_rad, rel=0.02)
    th = _run("case1", "thesis", profile="static", err=THESIS_BALANCE_ERROR_N_M)
    assert th["rotor_angle_rad"][-1] == pytest.approx(-5.97e-3, rel=0.01)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
@pytest.mark.parametrize("err", [0.0, THESIS_BALANCE_ERROR_N_M])
def test_cascade_levels_the_car(case, err):
    """Car-position error 1 s after each stop below 0.5 mm (rope stretch included)."""
    r = _run(case, "cascade", err=err)
    stops = r.summary()["drive"]["stops"]
    assert len(stops) == 2
    for s in stops:
        assert abs(s["levelling_error_m"]) < 0.5e-3
    # The thesis loop leaves the static rope stretch (3.3 mm at the bottom landing).
    th = _run(case, "thesis", err=err).summary()["drive"]["stops"]
    assert abs(th[0]["levelling_error_m"]) > 3e-3


@pytest.mark.slow
def test_torque_limit_is_respected_and_reported():
    """A limit below the trip's peak torque (3.77e3 N·m): never exceeded, reported, and the
    run completes with a larger levelling error."""
    free = _run("case1", "cascade").summary()["drive"]
    assert free["peak_torque_N_m"] > 3600.0 and "time_at_torque_limit_s" not in free
    r = _run("case1", "cascade", limit=3500.0)
    d = r.summary()["drive"]
    assert np.max(np.abs(r["motor_torque_Nm"])) <= 3500.0 * (1 + 1e-12)
    assert d["torque_limit_active"] and d["time_at_torque_limit_s"] > 0.1
    assert r.time_s[-1] == 50.0
    worst = max(abs(s["levelling_error_m"]) for s in d["stops"])
    assert worst > max(abs(s["levelling_error_m"]) for s in free["stops"])


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["thesis", "pi", "cascade"])
def test_mujoco_matches_analytic_with_each_controller(controller):
    a = _run("case2", controller, err=THESIS_BALANCE_ERROR_N_M)
    m = _run("case2", controller, "mujoco", err=THESIS_BALANCE_ERROR_N_M)
    assert np.max(np.abs(a["car_position_m"] - m["car_position_m"])) < 20e-6


def _imbalance_response(speed_m_s: float, model: str = "analytic") -> tuple[float, float]:
    """(measured, single-DOF) amplitude of the stator's vertical response to the imbalance
    force during the cruise of trip 1 at ``speed_m_s``: the run with the imbalance minus the
    same run without it, fitted as a·sin(q3) + b·cos(q3) + c."""
    mu_e = 600.0 * 0.1  # kg·m: large, so the response (~1e-7 m) stands far above tolerances
    limits = {"profile.speed_max_m_s": speed_m_s}
    ref = ht.build_case(case="case1", overrides=limits).reference
    trip = ref.trips[0]
    t_end = round(math.floor(trip.decel_start_s / 0.005) * 0.005, 6)  # on the sample grid
    base = ht.simulate(ht.build_case(case="case1", overrides=limits, duration_s=t_end), model)
    imb = ht.simulate(ht.build_case(case="case1", duration_s=t_end, overrides={
        **limits, "machine.imbalance_mass_kg": 600.0, "machine.imbalance_eccentricity_m": 0.1}),
        model)
    t = imb.time_s
    v_ref = np.abs(imb["car_speed_ref_m_s"])
    cruise = np.flatnonzero(v_ref >= speed_m_s - 1e-12)
    window = (t >= t[cruise[0]] + 0.2) & (t <= t_end - 0.05)
    q3 = imb["rotor_angle_rad"][window]
    dq1 = (imb["stator_vertical_m"] - base["stator_vertical_m"])[window]
    A = np.column_stack([np.sin(q3), np.cos(q3), np.ones_like(q3)])
    a, b, _c = np.linalg.lstsq(A, dq1, rcond=None)[0]
    m = P.machine
    w = speed_m_s / m.sheave_radius_m
    H = 1.0 / abs(complex(m.support_stiffness_N_per_m - m.frame_mass_kg * w**2,
                          m.support_damping_N_s_per_m * w))
    return float(math.hypot(a, b)), mu_e * w**2 * H


@pytest.mark.slow
@pytest.mark.parametrize("speed", [4.0, 5.0, 6.0])
def test_imbalance_matches_the_support_frequency_response(speed):
    """Steady vertical stator response to m_u·e·ω² within 2 % of the single-DOF (k1, c1, m1)
    frequency response, at three cruise speeds (ω = 20, 25, 30 rad/s)."""
    measured, expected = _imbalance_response(speed)
    assert measured == pytest.approx(expected, rel=0.02)


@pytest.mark.slow
def test_imbalance_and_ripple_in_mujoco():
    measured, expected = _imbalance_response(6.0, "mujoco")
    assert measured == pytest.approx(expected, rel=0.02)
    ov = {"machine.imbalance_mass_kg": 600.0, "machine.imbalance_eccentricity_m": 0.1,
          "drive.torque_ripple_amplitude_N_m": 80.0}
    sc = ht.build_case(case="case2", controller="cascade", overrides=ov, duration_s=20.0)
    a, m = ht.simulate(sc), ht.simulate(sc, "mujoco")
    assert np.max(np.abs(a["car_position_m"] - m["car_position_m"])) < 20e-6
    assert np.max(np.abs(a["torque_ripple_Nm"])) == pytest.approx(80.0, rel=1e-3)


def test_saved_cascade_run_reads_back(tmp_path):
    from hoisttwin.io.runs import load_run

    r = _run("case1", "cascade", duration=0.4)
    r.save(tmp_path / "run")
    back = load_run(tmp_path / "run")
    assert back.scenario.controller == "cascade"
    assert np.allclose(back["speed_integral_rad"], r["speed_integral_rad"], rtol=1e-9, atol=0)
    assert back.summary()["drive"]["controller"] == "cascade"


@pytest.mark.slow
def test_report_shows_the_controller_states(tmp_path):
    from hoisttwin.viz.report import build_report

    r = _run("case1", "cascade", limit=3500.0)
    build_report([r], tmp_path / "rep", simulate_static=False, thesis_setting=False)
    md = (tmp_path / "rep" / "report.md").read_text(encoding="utf-8")
    assert "Drive controller and its states" in md and "cascade" in md
    pngs = [p.name for p in (tmp_path / "rep").iterdir() if p.name.endswith("_controller.png")]
    assert len(pngs) == 1 and pngs[0] in md


# ---------------------------------------------------------------------------------------------
# Issue 13: levelling with the creep approach, ripple at several orders, outputs
# ---------------------------------------------------------------------------------------------
CREEP = {"profile.approach": "creep"}


@functools.cache
def _creep_run(case: str, model: str = "analytic", err: float = 0.0):
    sc = ht.build_case(case=case, controller="cascade", balance_torque_error_N_m=err,
                       overrides=CREEP)
    return ht.simulate(sc, model)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
@pytest.mark.parametrize("err", [0.0, THESIS_BALANCE_ERROR_N_M])
def test_cascade_levels_the_car_with_the_creep_approach(case, err):
    """Creep approach (0.1 m/s over 0.05 m, stop at 0.5 m/s³): car-position error 1 s after
    each stop below 0.5 mm (measured ≤ 0.08 mm), at the landings of the thesis trips."""
    r = _creep_run(case, err=err)
    d = r.summary()["drive"]
    assert [s["car_position_ref_m"] for s in d["stops"]] == [-49.7, 0.0]
    for s in d["stops"]:
        assert abs(s["levelling_error_m"]) < 0.5e-3
    # the summary's peak torque is the largest |M + M_bal| of the run, at its time
    k = int(np.argmax(np.abs(r["motor_torque_Nm"])))
    assert d["peak_torque_N_m"] == abs(r["motor_torque_Nm"][k])
    assert d["peak_torque_t_s"] == r.time_s[k]


@pytest.mark.slow
@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
def test_mujoco_matches_analytic_with_the_creep_approach(case):
    a, m = _creep_run(case), _creep_run(case, "mujoco")
    assert np.max(np.abs(a["car_position_m"] - m["car_position_m"])) < 20e-6
    for s in m.summary()["drive"]["stops"]:
        assert abs(s["levelling_error_m"]) < 0.5e-3


RIPPLE = {"drive.torque_ripple_orders": [6.0, 12.0],
          "drive.torque_ripple_amplitudes_N_m": [4000.0, 2000.0]}


def _ripple_speed_response(model: str, controller: str) -> list[tuple[float, float]]:
    """(measured, linear model) rotor-speed amplitude for each ripple order during the cruise
    of trip 1 at 6 m/s (ω0 = 30 rad/s): the run with the ripple minus the same run without
    it, fitted as c + Σ a_k·sin(n_k·q3) + b_k·cos(n_k·q3).

    Linear model: the rotor (J2) on its speed loop, the motor filter and both rope branches
    (the car and the counterweight on their ropes at the mean car position of the window),
    ω/T = 1 / Z with Z(s) = J2·s + (Kp + Ki/s)/(1 + τ·s) + Σ r²·(k + c·s)·m / (m·s² + c·s + k).
    At n·ω0 = 180 and 360 rad/s the loop dominates: 1/Km alone is 1.6 % and 6 % off (the
    filter), the rope branches 0.01 %.
    """
    from hoisttwin.plant.ropes import RopeModel

    ref = ht.build_case(case="case1").reference
    t_end = round(math.floor(ref.trips[0].decel_start_s / 0.005) * 0.005, 6)
    kw = {"case": "case1", "controller": controller, "duration_s": t_end}
    base = ht.simulate(ht.build_case(**kw), model)
    rip = ht.simulate(ht.build_case(**kw, overrides=RIPPLE), model)
    t = rip.time_s
    cruise = np.flatnonzero(np.abs(rip["car_speed_ref_m_s"]) >= 6.0 - 1e-12)
    window = (t >= t[cruise[0]] + 0.2) & (t <= t_end - 0.05)
    q3 = rip["rotor_angle_rad"][window]
    dw = (rip["rotor_speed_rad_s"] - base["rotor_speed_rad_s"])[window]
    orders = RIPPLE["drive.torque_ripple_orders"]
    amps = RIPPLE["drive.torque_ripple_amplitudes_N_m"]
    basis = [np.ones_like(q3)]
    for n in orders:
        basis += [np.sin(n * q3), np.cos(n * q3)]
    coef = np.linalg.lstsq(np.column_stack(basis), dw, rcond=None)[0]
    drive = DriveController.from_params(P, controller)
    m, r = P.machine, P.machine.sheave_radius_m
    kc, kw_, cc, cw, m2, m3 = RopeModel(P, 0.0).at(float(np.mean(rip["car_position_m"][window])))
    out = []
    for i, (n, amp) in enumerate(zip(orders, amps, strict=True)):
        s = 1j * n * 6.0 / r
        ropes = sum(r * r * (k + c * s) * mass / (mass * s * s + c * s + k)
                    for k, c, mass in ((kc, cc, m2), (kw_, cw, m3)))
        Z = (m.rotor_inertia_kg_m2 * s + (drive.kp + drive.ki / s) / (1 + drive.time_constant_s * s)
             + ropes / s)
        out.append((math.hypot(coef[1 + 2 * i], coef[2 + 2 * i]), amp / abs(Z)))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("model", ["analytic", "mujoco"])
@pytest.mark.parametrize("controller", ["thesis", "pi"])
def test_ripple_orders_match_the_linear_frequency_response(model, controller):
    """Orders 6 and 12 at once: each one's steady rotor-speed response within 2 % of the linear
    model (measured: within 0.13 %)."""
    for measured, expected in _ripple_speed_response(model, controller):
        assert measured == pytest.approx(expected, rel=0.02)


@pytest.mark.slow
def test_ripple_orders_mujoco_matches_analytic():
    sc = ht.build_case(case="case2", controller="cascade", duration_s=20.0,
                       overrides={**RIPPLE, "drive.torque_ripple_amplitude_N_m": 80.0})
    a, m = ht.simulate(sc), ht.simulate(sc, "mujoco")
    assert np.max(np.abs(a["car_position_m"] - m["car_position_m"])) < 20e-6
    # the column is the sum of the three terms, the same in both backends
    q3 = a["rotor_angle_rad"]
    expected = 80.0 * np.sin(6.0 * q3) + 4000.0 * np.sin(6.0 * q3) + 2000.0 * np.sin(12.0 * q3)
    np.testing.assert_allclose(a["torque_ripple_Nm"], expected, rtol=0, atol=1e-9)
    assert np.max(np.abs(a["torque_ripple_Nm"] - m["torque_ripple_Nm"])) < 1.0


def test_ripple_terms_and_their_validation():
    """The single-order keys stay the one-element case; the lists add terms; unequal lists
    or bad entries are refused with one line naming the key."""
    d = P.replace({"drive.torque_ripple_amplitude_N_m": 5.0, **RIPPLE}).drive
    assert d.ripple_terms() == ((5.0, 6.0), (4000.0, 6.0), (2000.0, 12.0))
    assert P.drive.ripple_terms() == ()
    one = P.replace({"drive.torque_ripple_orders": [6.0],
                     "drive.torque_ripple_amplitudes_N_m": [5.0]}).drive
    assert one.ripple_terms() == ((5.0, 6.0),)
    for over, words in (
            ({"drive.torque_ripple_orders": [6.0, 12.0],
              "drive.torque_ripple_amplitudes_N_m": [1.0]},
             ["drive.torque_ripple_amplitudes_N_m = [1.0]", "expected 2 amplitude(s)"]),
            ({"drive.torque_ripple_orders": [6.0, -1.0],
              "drive.torque_ripple_amplitudes_N_m": [1.0, 1.0]},
             ["drive.torque_ripple_orders[1] = -1.0", "> 0"]),
            ({"drive.torque_ripple_orders": 6.0}, ["drive.torque_ripple_orders = 6.0", "list"]),
            ({"drive.torque_ripple_orders": [6.0], "drive.torque_ripple_amplitudes_N_m": ["x"]},
             ["drive.torque_ripple_amplitudes_N_m[0] = 'x'", "N·m"])):
        with pytest.raises(ParameterError) as exc:
            P.replace(over)
        msg = str(exc.value)
        assert "\n" not in msg
        for w in words:
            assert w in msg, msg


def test_ripple_orders_short_run_both_backends():
    """0.4 s, two orders with pi: both backends, the excitation column, agreement."""
    sc = ht.build_case(case="case1", controller="pi", duration_s=0.4, overrides=RIPPLE)
    a, m = ht.simulate(sc), ht.simulate(sc, "mujoco")
    assert "torque_ripple_Nm" in a.columns and "torque_ripple_Nm" in m.columns
    assert np.max(np.abs(a["car_position_m"] - m["car_position_m"])) < 20e-6


def test_segmented_ropes_run_the_ripple_lists():
    """The segmented twin runs the core's per-step body: the ripple orders act there too
    (against the analytic chain model: tests/test_segmented.py)."""
    from hoisttwin.plant.segmented import simulate_segmented

    sc = ht.build_case(case="case1", duration_s=0.1, overrides=RIPPLE)
    r = simulate_segmented(sc, segments=4)
    assert np.max(np.abs(r["torque_ripple_Nm"])) > 0.0


def test_run_prints_peak_torque_and_levelling(tmp_path, capsys):
    from hoisttwin.cli import main

    # 19 s: the creep trip ends at 17.85 s, its levelling error is read 1 s later.
    code = main(["run", "--case", "case1", "--controller", "cascade", "--duration", "19",
                 "--set", "profile.approach=creep", "--quiet", "--out", str(tmp_path / "r")])
    assert code == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].startswith("cascade: peak motor torque ") and "N·m at" in lines[1]
    assert lines[2].startswith("stop 1 (car at -49.700 m): levelling error ")
    assert len(lines) == 3
    # the saved creep run reads back with its approach and the same reference
    from hoisttwin.io.runs import load_run

    back = load_run(tmp_path / "r")
    assert back.scenario.params.profile.approach == "creep"
    assert back.scenario.reference.trips[0].creep_start_s is not None


def test_sweep_passes_the_controller_through(tmp_path):
    from hoisttwin.analysis.sweep import build_sweep
    from hoisttwin.cli import build_parser

    sw = build_sweep((0.0, 320.0, 2), controller="cascade", duration_s=1.0)
    assert {sw.scenario(c).controller for c in sw.cases} == {"cascade"}
    assert sw.definition()["controller"] == "cascade"
    assert "controller" not in build_sweep(0.0, duration_s=1.0).definition()
    args = build_parser().parse_args(["sweep", "--loads", "0:10:2", "--controller", "pi",
                                      "--out", str(tmp_path / "s")])
    assert args.controller == "pi"
    with pytest.raises(ParameterError, match="controller = 'pid'"):
        build_sweep(0.0, controller="pid", duration_s=1.0)


def test_controller_figure_only_for_runs_with_controller_states():
    from hoisttwin.viz.figures import FIGURE_SIZE_PX, controller_figure, png_bytes

    r = _run("case1", "cascade", duration=0.4)
    fig = controller_figure(r)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert "speed (rad/s)" in labels and "torque (N·m)" in labels
    assert "ξ_ω (mrad)" in labels and "ξ_x (mm·s)" in labels
    assert "car-position error (mm)" in labels
    assert png_bytes(fig)[:4] == b"\x89PNG" and FIGURE_SIZE_PX == (1100, 760)
    with pytest.raises(ValueError, match="no controller-state columns"):
        controller_figure(_run("case1", "thesis", duration=0.4))


def test_old_summary_without_the_issue13_keys_reads_back(tmp_path):
    """A run saved before the approach, floor-table and ripple-list keys still loads."""
    import json

    from hoisttwin.io.runs import load_run

    r = _run("case1", "cascade", duration=0.4)
    r.save(tmp_path / "run")
    path = tmp_path / "run" / "summary.json"
    summary = json.loads(path.read_text(encoding="utf-8"))
    pars = summary["parameters"]
    del pars["landings"]
    for key in ("approach", "creep_speed_m_s", "creep_distance_m", "approach_jerk_m_s3"):
        del pars["profile"][key]
    for key in ("torque_ripple_orders", "torque_ripple_amplitudes_N_m"):
        del pars["drive"][key]
    path.write_text(json.dumps(summary), encoding="utf-8")
    back = load_run(tmp_path / "run")
    assert back.scenario.params.profile.approach == "none"
    assert back.scenario.params.landings.heights_m == ()
    np.testing.assert_array_equal(back["car_position_ref_m"], r["car_position_ref_m"])


@pytest.mark.slow
def test_ride_quality_reads_creep_trips():
    """ISO 18738-1 figures of a creep run: every trip complete, the deceleration phase ends
    at rest (creep included), the softer stop lowers nothing the standard reads from the main
    deceleration (its plateau is still a_max)."""
    from hoisttwin.analysis import sensors

    r = _creep_run("case1")
    trips = sensors.ride_quality(r)
    assert [t["direction"] for t in trips] == ["down", "up"]
    for t, tr in zip(trips, r.scenario.reference.trips, strict=True):
        m = t["metrics"]
        assert m is not None and t["phase_source"] == "reference"
        assert m["max_decel_m_s2"] == pytest.approx(1.0, rel=0.05)
        assert m["max_speed_m_s"] == pytest.approx(6.0, rel=1e-3)
        assert tr.segment_times_s[7] == tr.end_s > tr.stop_start_s > tr.creep_start_s
