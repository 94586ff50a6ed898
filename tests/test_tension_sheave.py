"""The compensation's tension sheave as a body of its own (``[compensation] sheave_model =
"moving"``, docs/hoistway.md §3a): statics, its bounce on the compensation ropes, the
energy balance, MuJoCo against the analytic model and the jumps after a buffer strike with
and without the tie-down, against hand formulas and the old (weight-only) law."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import odeint

import hoisttwin as ht
from hoisttwin.errors import ParameterError
from hoisttwin.params import load_params
from hoisttwin.plant.analytic import AnalyticModel
from hoisttwin.plant.core import lumped
from hoisttwin.plant.core.laws import tension_sheave_energy, tension_sheave_forces
from hoisttwin.plant.ropes import tension_sheave_law
from hoisttwin.plant.scenario import Scenario

MOVING = {"compensation.sheave_model": "moving"}
FREE = {"compensation.tie_down": False, "compensation.tie_down_force_limit_N": 0.0}
#: The 6 m/s machine's compensation (src/hoisttwin/data/highrise_6ms.toml).
M_TS_KG, EA_N, HANG_M, TRAVEL_M, RHO_C = 1200.0, 4.1e7, 4.0, 150.0, 5.10
G = 9.81
K_LOOP = EA_N / (2.0 * HANG_M + TRAVEL_M)  # 2.595e5 N/m: the two falls in series


def _at_rest(model: str, over: dict | None = None) -> ht.RunResult:
    """1 s at rest (the trip starts at 2 s), rated load, car at mid-shaft."""
    sc = ht.build_case(case="rated", params="highrise_6ms", overrides={**MOVING, **(over or {})},
                       start_position_m=-60.0, trips=[(2.0, 10.0)], duration_s=1.0)
    return ht.simulate(sc, model)


def test_sheave_law_hand():
    """The law: the loop's tension k·e + c·ė, tension only, both falls alike; the stop
    pushes only beyond its position; the energy terms are ½k·e² and c·ė²."""
    k, c, ks, cs = 2.0e5, 20.0, 1e8, 3e5
    # e = q4 − q5 − 2y − e0 = 0.1 − (−0.02) − 2·(−0.01) − 0.1 = 0.04 m
    args = (0.1, -0.02, 1.0, 0.5, -0.01, 0.1, 0.1, k, c, 0.05, ks, cs)
    T, F = tension_sheave_forces(*args)
    assert T == pytest.approx(k * 0.04 + c * (1.0 - 0.5 - 0.2), rel=1e-12)
    assert F == 0.0  # below the stop
    e, p = tension_sheave_energy(*args)
    assert e == pytest.approx(0.5 * k * 0.04**2, rel=1e-12)
    assert p == pytest.approx(c * 0.3**2, rel=1e-12)
    # the sheave 1 mm beyond the stop, rising at 0.1 m/s: k_s·d + c_s·ẏ, pushing down
    T, F = tension_sheave_forces(0.0, 0.0, 0.0, 0.0, 0.051, 0.1, 0.0, k, c, 0.05, ks, cs)
    assert T == 0.0  # the loop slack (e = −0.102 m): tension only
    assert F == pytest.approx(ks * 1e-3 + cs * 0.1, rel=1e-9)
    # leaving the stop fast: the damper would pull, the stop does not
    assert tension_sheave_forces(0.0, 0.0, 0.0, 0.0, 0.051, -10.0, 0.0, k, c, 0.05, ks,
                                 cs)[1] == 0.0


@pytest.mark.parametrize(("key", "value", "match"), [
    ("compensation.sheave_model", "spring",
     r"compensation.sheave_model = 'spring': expected one of weight, moving"),
    ("compensation.tension_sheave_mass_kg", 0.0,
     r"compensation.tension_sheave_mass_kg = 0: expected > 0 kg with compensation"
     r".sheave_model = \"moving\""),
])
def test_sheave_model_bad_values(key, value, match):
    with pytest.raises(ParameterError, match=match):
        load_params("highrise_6ms").replace({**MOVING, key: value})


def test_weight_model_is_the_default():
    """Shipped machine files keep the weight-only sheave: no sheave states or columns."""
    p = load_params("highrise_6ms")
    assert p.compensation.sheave_model == "weight"
    assert tension_sheave_law(p) is None
    model = AnalyticModel(ht.build_case(case="rated", params=p, duration_s=1.0))
    assert len(model.state_names) == 21 and model.P[lumped.P_TS] == 0.0


@pytest.mark.parametrize("model", ["analytic", "mujoco"])
def test_static_sheave_and_compensation_tensions_hand(model):
    """At rest the sheave hangs on the loop: each fall carries m_ts·g/2 = 5886 N at the
    sheave, so the loop stretches by m_ts·g/(2k) and the sheave sits at y = −m_ts·g/(4k)
    = −11.34 mm (y = 0: unstretched ropes); at the car the fall adds its weight,
    ρ_c·g·(h + L_tot + q4 − y), at the counterweight ρ_c·g·(h − q5 − y). Car and
    counterweight carry what they carried with the sheave's weight in their side masses: the
    hoist-rope tensions are those of the weight model (1e-9). Held still for 1 s (10 nm)."""
    r = _at_rest(model)
    old = ht.simulate(ht.build_case(case="rated", params="highrise_6ms",
                                    start_position_m=-60.0, trips=[(2.0, 10.0)],
                                    duration_s=1.0), model)
    y_hand = -M_TS_KG * G / (4.0 * K_LOOP)
    y = np.asarray(r["tension_sheave_position_m"])
    assert y[0] == pytest.approx(y_hand, rel=1e-9)
    assert np.max(np.abs(y - y_hand)) < 1e-8
    T = np.asarray(r["compensation_tension_sheave_N"])
    assert np.max(np.abs(T - 0.5 * M_TS_KG * G)) < 1e-4 * 0.5 * M_TS_KG * G
    q4, q5 = float(r["car_position_m"][-1]), float(r["counterweight_position_m"][-1])
    yk = float(y[-1])
    assert float(r["compensation_tension_car_N"][-1]) == pytest.approx(
        0.5 * M_TS_KG * G + RHO_C * G * (HANG_M + TRAVEL_M + q4 - yk), rel=1e-4)
    assert float(r["compensation_tension_cw_N"][-1]) == pytest.approx(
        0.5 * M_TS_KG * G + RHO_C * G * (HANG_M - q5 - yk), rel=1e-4)
    assert float(np.max(r["tie_down_force_N"])) == 0.0  # the stop 5 cm above
    for name in ("rope_tension_car_N", "rope_tension_cw_N", "car_position_m"):
        a, b = np.asarray(r[name]), np.asarray(old[name])
        assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(b)) + 1e-9, name


def test_sheave_bounce_frequency():
    """Lifted 5 mm from rest and let go, the sheave bounces on its two falls. On fixed ends
    the stiffness on it is 4k (each fall k, the loop stretching by 2y): ω = √(4k/m_ts)
    = 29.4 rad/s. Car and counterweight are not fixed: on their hoist ropes (k_c = 6.8e5,
    k_w = 4.6e5 N/m at mid-shaft, only 2–3x k) they move with it. The hand model of the
    three masses on those springs (the traction sheave and the frame held; car and
    counterweight with their dynamic masses, the static ones less half the sheave each),

        K = [[k_c + k, −k, −2k], [−k, k_w + k, 2k], [−2k, 2k, 4k]],  M = diag(m2, m3, m_ts),

    gives 31.89 rad/s for the sheave's mode; the simulated bounce is within 0.5 % of it
    (measured 31.86 rad/s, 0.08 %) and 8 % above √(4k/m_ts)."""
    sc = ht.build_case(case="rated", params="highrise_6ms", overrides=MOVING,
                       start_position_m=-60.0, trips=[(5.0, 10.0)], duration_s=4.0)
    model = AnalyticModel(sc)
    x0 = model.initial_state()
    j = lumped.I_SHEAVE
    y_rest = float(x0[j])
    x0[j] += 0.005
    t = np.linspace(0.0, 2.0, 20001)
    x = odeint(lambda y, tk: model.rhs(tk, y), x0, t, Dfun=lambda y, tk: model.jac(tk, y),
               rtol=1e-10, atol=model.atol(1e-2), mxstep=10**6)
    dy = x[:, j] - y_rest
    up = np.nonzero((dy[:-1] < 0.0) & (dy[1:] >= 0.0))[0]
    tc = t[up] - dy[up] * (t[up + 1] - t[up]) / (dy[up + 1] - dy[up])
    omega = 2.0 * math.pi / float(np.mean(np.diff(tc)))
    assert math.sqrt(4.0 * K_LOOP / M_TS_KG) == pytest.approx(29.41, abs=0.01)
    kc, kw, _cc, _cw, m2, m3 = model.ropes.at(float(x0[3]))
    k, half = K_LOOP, 0.5 * M_TS_KG
    K = np.array([[kc + k, -k, -2 * k], [-k, kw + k, 2 * k], [-2 * k, 2 * k, 4 * k]])
    M = np.diag([m2 - half, m3 - half, M_TS_KG])
    omega_hand = float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(M, K)).real)))
    assert omega_hand == pytest.approx(31.89, abs=0.05)
    assert omega == pytest.approx(omega_hand, rel=5e-3)


@pytest.mark.slow
def test_moving_sheave_trip_energy_balance_and_backends_agree():
    """A 60 m trip up at 6 m/s with rated load: the energy balance, with the sheave's kinetic
    and potential energy, the loop's elastic energy and damping, closes to 1e-7 of the gross
    motor work analytic (measured 1.4e-8) and 1e-4 MuJoCo (1.2e-5, its rectangle rule per
    step); MuJoCo and the analytic model agree on car, counterweight and sheave positions
    within 5 µm (measured 2.3, 2.4, 2.1 µm), on the hoist-rope tensions within 1e-4 of their
    peak (2e-5) and on the compensation tension within 2 % of its swing over the trip
    (0.77 N of 229 N: 0.3 %). The sheave follows the hoist ropes' changing stretch
    quasi-statically (−15 … −6 mm)."""
    sc = ht.build_case(case="rated", params="highrise_6ms", overrides=MOVING,
                       start_position_m=-100.0, trips=[(0.5, 60.0)], duration_s=16.0)
    ra = ht.simulate(sc, "analytic")
    rm = ht.simulate(sc, "mujoco", track_energy=True)
    for r, tol in ((ra, 1e-7), (rm, 1e-4)):
        eb = r.summary()["energy_balance"]
        assert abs(eb["residual_rel_gross_motor_work"]) < tol, eb
    assert np.array_equal(ra["time_s"], rm["time_s"])
    for name in ("car_position_m", "counterweight_position_m", "tension_sheave_position_m"):
        assert np.max(np.abs(ra[name] - rm[name])) < 5e-6, name
    for name in ("rope_tension_car_N", "rope_tension_cw_N"):
        assert np.max(np.abs(ra[name] - rm[name])) < 1e-4 * np.max(np.abs(ra[name])), name
    T = np.asarray(ra["compensation_tension_sheave_N"])
    assert np.max(np.abs(T - rm["compensation_tension_sheave_N"])) < 0.02 * np.ptp(T)


def _car_strike(over: dict) -> Scenario:
    """The car with rated load running down near the bottom loses its drive torque (no
    brake): the heavier car side drives it on until it strikes its buffer at ~4.3 m/s."""
    return ht.build_case(case="rated", params="highrise_6ms", overrides=over,
                         start_position_m=-138.0, trips=[(0.5, -11.0)], duration_s=10.0,
                         events=[(4.5, "drive_fault", None)])


def _cw_jump(r: ht.RunResult) -> tuple[float, float]:
    """(car speed at the strike, m/s; how far the counterweight then rises, m)."""
    fc = np.asarray(r["car_buffer_force_N"])
    k = int(np.nonzero(fc > 0.0)[0][0])
    q5 = np.asarray(r["counterweight_position_m"])  # down +
    return float(r["car_speed_m_s"][k]), float(q5[k] - np.min(q5[k:]))


@pytest.mark.slow
def test_counterweight_jump_after_the_car_buffer_strike():
    """After the car strikes its (hydraulic) buffer the counterweight jumps on; the loop
    lifts the sheave (by half the jump) until the tie-down's stop holds it, then stretches.
    Measured (m): 1.135 with the tie-down and 1.621 without on both backends (within 1 %:
    0.01 % and 0.002 %); the weight law of before gives 1.165 and 1.713. The moving sheave
    jumps less although the car strikes faster (4.34 against 4.20 m/s: 1200 kg less
    dragged along in the trip): the old law moves half the sheave with the counterweight
    (600 kg at its speed), the moving sheave rises at half its speed (1200·(1/2)² = 300 kg
    effective) while its weight still costs m_ts·g per 2 m of jump, so the counterweight
    decelerates faster. The stop's peak force is the sheave's impact at ~2 m/s on a stiff
    stop, 677 kN analytic, 688 kN MuJoCo (within 2 %), against 155 kN of the old
    quasi-static law: it grows as √(stop stiffness), see docs/hoistway.md §3a. The energy
    balance closes to 1e-5 of the dissipated work analytic (measured 6e-6) and 3e-3 MuJoCo
    (1.9e-3, halving with the time step: the rectangle rule over the impact)."""
    ra = ht.simulate(_car_strike(MOVING), "analytic")
    rm = ht.simulate(_car_strike(MOVING), "mujoco", track_energy=True)
    fa = ht.simulate(_car_strike({**MOVING, **FREE}), "analytic")
    fm = ht.simulate(_car_strike({**MOVING, **FREE}), "mujoco")
    old = ht.simulate(_car_strike({}), "analytic")
    old_free = ht.simulate(_car_strike(FREE), "analytic")
    v_a, jump_a = _cw_jump(ra)
    assert v_a == pytest.approx(-4.34, abs=0.05)
    assert _cw_jump(old)[0] == pytest.approx(-4.20, abs=0.05)
    assert _cw_jump(rm)[1] == pytest.approx(jump_a, rel=0.01)
    assert _cw_jump(fm)[1] == pytest.approx(_cw_jump(fa)[1], rel=0.01)
    assert jump_a == pytest.approx(1.135, abs=0.01)
    assert _cw_jump(fa)[1] == pytest.approx(1.621, abs=0.01)
    assert _cw_jump(old)[1] == pytest.approx(1.165, abs=0.01)
    assert _cw_jump(old_free)[1] == pytest.approx(1.713, abs=0.01)
    assert "tie_down_force_N" not in fa.columns
    peak_a, peak_m = float(np.max(ra["tie_down_force_N"])), float(np.max(rm["tie_down_force_N"]))
    assert peak_m == pytest.approx(peak_a, rel=0.02)
    assert peak_a > 3.0 * float(np.max(old["tie_down_force_N"]))
    for r, tol in ((ra, 1e-5), (rm, 3e-3)):
        eb = r.summary()["energy_balance"]
        assert abs(eb["residual_J"]) < tol * eb["dissipated_J"], eb
        assert any(w.startswith("tie_down_force_N") for w in r.readouts.warnings)


def test_mujoco_accelerations_match_the_analytic_equations():
    """Derivative level: at random states (car, counterweight and sheave anywhere near rest,
    the loop taut or slack, the sheave below or on the stop) MuJoCo's q̈ — the body on its
    slide joint, the loop and the stop as applied forces, MuJoCo's own gravity — is the
    analytic right-hand side's to 1e-9 relative (measured 1.6e-12)."""
    from hoisttwin.plant.analytic import STATE_INDEX
    from hoisttwin.plant.mujoco_twin import MujocoTwin

    sc = ht.build_case(case="rated", params="highrise_6ms", overrides=MOVING,
                       start_position_m=-60.0, trips=[(1.0, 30.0)], duration_s=20.0)
    twin = MujocoTwin(sc, callback="python")
    am = AnalyticModel(sc)
    x0 = am.initial_state()
    rng = np.random.default_rng(21)
    worst = 0.0
    j = lumped.I_SHEAVE
    for _ in range(100):
        x = x0.copy()
        x[3] += rng.uniform(-40.0, 40.0)
        x[4] = x[3] - x0[3] + x0[4] + rng.normal() * 0.02  # the loop: ±2 cm off its rest
        x[5:10] = rng.normal(size=5) * np.array([1e-3, 1e-3, 30, 6, 6])
        x[j] = x0[j] + rng.uniform(-0.03, 0.06)  # the stop is 5 cm above rest
        x[j + 1] = rng.normal() * 2.0
        t = rng.uniform(0.0, 20.0)
        qacc, _Mdot = twin.accelerations(x[:5], x[5:10], float(x[STATE_INDEX["M"]]), t,
                                         sheave=(float(x[j]), float(x[j + 1])))
        f = am.rhs(t, x)
        ref = np.array([*f[5:10], f[j + 1]])
        worst = max(worst, float(np.max(np.abs(qacc - ref) / (np.abs(ref) + 1e-9))))
    assert worst < 1e-9


def test_python_and_compiled_callbacks_agree_and_n_link_ropes_refuse():
    """The MuJoCo step's sheave block is one source: the Python and the compiled callback
    give the same bits over a car buffer strike: the car with rated load at the bottom
    landing loses its drive and sinks onto its buffer, the counterweight rises and the loop
    lifts the sheave onto its stop (no clearance). The N-link ropes keep the weight law and
    refuse "moving" with one line."""
    from hoisttwin.plant.analytic_chain import ChainModel
    from hoisttwin.plant.mujoco_twin import simulate_mujoco

    sc = ht.build_case(case="rated", params="highrise_6ms",
                       overrides={**MOVING, "compensation.tie_down_clearance_m": 0.0},
                       start_position_m=-150.0, trips=[(5.0, 10.0)], duration_s=1.5,
                       events=[(0.05, "drive_fault", None)])
    rp = simulate_mujoco(sc, callback="python", track_energy=True)
    rc = simulate_mujoco(sc, callback="compiled", track_energy=True)
    for name in ("car_position_m", "tension_sheave_position_m",
                 "compensation_tension_sheave_N", "tie_down_force_N"):
        assert np.array_equal(np.asarray(rp[name]), np.asarray(rc[name])), name
    assert np.array_equal(rp.energy["W_dissipated"], rc.energy["W_dissipated"])
    assert float(np.max(rc["tie_down_force_N"])) > 0.0
    assert float(np.max(rc["car_buffer_force_N"])) > 0.0
    with pytest.raises(ParameterError, match=r"compensation.sheave_model = 'moving': the "
                                             r"N-link ropes keep the tension sheave's weight"):
        ChainModel(sc, 4)
