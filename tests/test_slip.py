"""Rope slip on the sheave (coupling "slip"): both models against the capstan law and each other.

The validations of docs/slip.md: onset at the capstan limit, sliding against the closed-form
capstan solution, the energy balance with friction, μ → large equals ``noslip``, and the
MuJoCo twin against the analytic model (derivative level in a sliding state; the thesis trip
with a slip that re-sticks).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin.analysis.crosscheck import crosscheck
from hoisttwin.params import ParameterError
from hoisttwin.plant import ropes
from hoisttwin.plant.analytic import (
    STATE_INDEX,
    AnalyticModel,
    ShaftLimitError,
    SolverSettings,
)
from hoisttwin.plant.mujoco_twin import MujocoTwin
from hoisttwin.plant.ropes import RopeModel, SlipCoupling, make_coupling
from hoisttwin.plant.traction import groove_factor

MODELS = ("analytic", "mujoco")
#: The file's largest load: a car heavier than the counterweight, which slides down the shaft.
HEAVY_LOAD_KG = 1385.0


def slip_case(mu: float, kinetic: float = 1.0, *, load_kg: float | None = None,
              case: str | None = None, **kw) -> ht.Scenario:
    return ht.build_case(load_kg, case, coupling="slip", **kw,
                         overrides={"traction.friction_coefficient": mu,
                                    "traction.kinetic_friction_ratio": kinetic})


@functools.cache
def static_run(model: str, mu: float, kinetic: float = 1.0, load_kg: float = 0.0):
    """3 s at rest (static profile) from equilibrium at the top landing."""
    return ht.simulate(slip_case(mu, kinetic, load_kg=load_kg, profile="static",
                                 duration_s=3.0), model)


@functools.cache
def thesis_run(model: str, mu: float, duration_s: float = 50.0, **options):
    return ht.simulate(slip_case(mu, case="case1", duration_s=duration_s), model, **options)


def static_ratio_and_critical_mu(load_kg: float) -> tuple[float, float]:
    """T_high/T_low at rest at the top landing, and the μ with e^(f·α) equal to it."""
    sc = ht.build_case(load_kg, profile="static", coupling="slip")
    am = AnalyticModel(sc)
    t_car, t_cw = am.rope_tensions(am.initial_state())
    ratio = max(t_car, t_cw) / min(t_car, t_cw)
    tr = sc.params.traction
    f_per_mu = groove_factor(tr.groove, math.radians(tr.undercut_angle_deg),
                             math.radians(tr.groove_angle_deg))
    return ratio, math.log(ratio) / (f_per_mu * math.radians(tr.wrap_angle_deg))


def test_empty_car_static_ratio():
    """case1 at rest at the top: T_cw/T_car = 1.942 (docs/slip.md), μ_crit = 0.1116."""
    ratio, mu_crit = static_ratio_and_critical_mu(0.0)
    assert ratio == pytest.approx(1.942, abs=5e-4)
    assert mu_crit == pytest.approx(0.1116, abs=1e-4)


@pytest.mark.parametrize("model", MODELS)
def test_onset_at_the_capstan_limit(model):
    """3 % below μ_crit the empty car runs away upwards; 3 % above it the rope holds exactly."""
    _, mu_crit = static_ratio_and_critical_mu(0.0)
    slides = static_run(model, 0.97 * mu_crit)
    s, q4 = slides["rope_slip_m"], slides["car_position_m"]
    assert s[-1] < -50e-3  # the rope slides car side up (counterweight heavier)
    assert q4[-1] - q4[0] > 50e-3
    assert slides["rope_slip_speed_m_s"][-1] < 0.0
    holds = static_run(model, 1.03 * mu_crit)
    assert np.max(np.abs(holds["rope_slip_m"])) < 0.5e-3
    # The exact stick law: not even a creep, and ds/dt is exactly 0 throughout.
    assert np.max(np.abs(holds["rope_slip_m"])) == 0.0
    assert np.all(holds["rope_slip_speed_m_s"] == 0.0)
    assert holds.summary()["slip"]["sliding_intervals_s"] == []


def closed_form_acceleration(sc: ht.Scenario, q4: np.ndarray) -> np.ndarray:
    """Car acceleration (up +) while sliding with the sheave held, rigid ropes, m/s².

    The heavy side H falls with b, the light side L rises with b; the light side's rope is
    the low tension. H: m_H·(g − b) = T_H; L: T_L = m_L·(g + b); the rope on the arc
    (mass m_arc, accelerating with b towards H): m_arc·b = T_H − T_L − F_k with
    F_k = T_L·(R − 1), R = e^(f_k·α). Hence b = g·(m_H − R·m_L)/(m_H + R·m_L + m_arc), at
    the current side masses m2(q4), m3(q4) (the rope masses move with the car).
    """
    p = sc.params
    coupling = make_coupling("slip", p)
    R, m_arc = coupling.capstan.kinetic_ratio, coupling.slip_inertia_kg
    g = p.environment.gravity_m_s2
    m2, m3 = RopeModel(p, sc.load_kg).side_masses(q4)
    car_heavy = m2 > m3
    m_h, m_l = np.where(car_heavy, m2, m3), np.where(car_heavy, m3, m2)
    b = g * (m_h - R * m_l) / (m_h + R * m_l + m_arc)
    return np.where(car_heavy, -b, b)


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize(("mu_fraction", "kinetic"), [(0.5, 1.0), (0.8, 0.7)])
def test_sliding_matches_closed_form_capstan(model, mu_fraction, kinetic):
    """A heavy car at rest, μ below critical: it slides down; the acceleration after the
    transient equals the closed-form capstan solution within 1 %.

    The drive's speed loop holds the sheave (the static profile: rim speed < 1e-5 m/s). The
    measured car speed minus the integral of the closed-form acceleration (evaluated at the
    measured car position) leaves the rope oscillations; its least-squares slope over
    0.5 … 3 s, relative to the mean closed-form acceleration, is the error.
    """
    _, mu_crit = static_ratio_and_critical_mu(HEAVY_LOAD_KG)
    r = static_run(model, mu_fraction * mu_crit, kinetic, HEAVY_LOAD_KG)
    t, q4, v4 = r.time_s, r["car_position_m"], r["car_speed_m_s"]
    a_cf = closed_form_acceleration(r.scenario, q4)
    v_cf = np.concatenate(([0.0], np.cumsum(0.5 * (a_cf[1:] + a_cf[:-1]) * np.diff(t))))
    sel = t >= 0.5
    slope = np.polyfit(t[sel], (v4 - v_cf)[sel], 1)[0]
    a_mean = float(np.mean(a_cf[sel]))
    assert a_mean < -0.04  # sliding down, not creeping
    assert abs(slope / a_mean) < 0.01  # measured: 2e-4
    assert np.max(np.abs(r["rotor_speed_rad_s"])) * r.scenario.params.machine.sheave_radius_m \
        < 1e-4 * abs(a_mean)  # the sheave is held
    assert np.all(r["rope_slip_speed_m_s"][sel] > 0.0)  # sliding throughout the window


@pytest.mark.parametrize("model", MODELS)
def test_energy_balance_with_slip(model):
    """W_motor + W_gravity = ΔE + W_dissipated + W_friction − W_parametric (1e-3 of the
    gross motor work) over the first slide of the thesis trip (μ = 0.145, 5 s)."""
    r = thesis_run(model, 0.145, 5.0, **({"track_energy": True} if model == "mujoco" else {}))
    eb = r.summary()["energy_balance"]
    assert eb["computed"]
    assert eb["friction_work_J"] > 100.0  # measured: 167 J
    assert abs(eb["residual_rel_gross_motor_work"]) < 1e-3  # measured: 1.3e-5 / 1.4e-8
    # The friction work is the integral of the friction power column.
    fp = r["friction_power_W"]
    w = float(np.sum(0.5 * (fp[1:] + fp[:-1]) * np.diff(r.time_s)))
    assert w == pytest.approx(eb["friction_work_J"], rel=2e-2)


@pytest.mark.slow
def test_large_mu_equals_noslip_analytic():
    """μ = 2 (the [traction] bound): the slip coupling reproduces noslip within 1 µm.

    Both runs at rtol 1e-10: at the default 1e-8 the two runs differ by their integration
    tolerance, 2.4e-6 m (the slip driver restarts LSODA on its own switch-check grid).
    """
    st = SolverSettings(rtol=1e-10)
    a = ht.simulate(ht.build_case(case="case1"), settings=st)
    b = ht.simulate(slip_case(2.0, case="case1"), settings=st)
    assert np.all(b["rope_slip_speed_m_s"] == 0.0)
    assert np.max(np.abs(b["car_position_m"] - a["car_position_m"])) < 1e-6  # measured 1.1e-7


@pytest.mark.slow
@pytest.mark.parametrize("duration", [10.0, pytest.param(50.0, marks=pytest.mark.slow)])
def test_large_mu_equals_noslip_mujoco(duration):
    """The MuJoCo twin with μ = 2: identical to noslip (s ≡ 0 enters the tendons as 0)."""
    a = ht.simulate(ht.build_case(case="case1", duration_s=duration), "mujoco")
    b = ht.simulate(slip_case(2.0, case="case1", duration_s=duration), "mujoco")
    assert np.all(b["rope_slip_m"] == 0.0) and np.all(b["rope_slip_speed_m_s"] == 0.0)
    assert np.max(np.abs(b["car_position_m"] - a["car_position_m"])) < 1e-6  # measured 0


@pytest.mark.parametrize("mode", [SlipCoupling.SLIDE_POS, SlipCoupling.SLIDE_NEG,
                                  SlipCoupling.STICK])
def test_accelerations_equal_analytic_rhs_with_slip(mode):
    """Derivative level in each mode: q̈1..q̈5, s̈ and dM/dt equal the analytic rhs (1e-6)."""
    sc = slip_case(0.12, 0.8, case="case2")
    twin, am = MujocoTwin(sc), AnalyticModel(sc)
    am.mode = mode
    rng = np.random.default_rng(7 + mode)
    worst = 0.0
    for _ in range(100):
        q = np.array([rng.normal() * 1e-6, rng.normal() * 1e-4, rng.uniform(-250, 0),
                      rng.uniform(-49.7, 0.0), rng.uniform(0, 49.7), rng.normal() * 0.5])
        # Elongations around the static stretch: mostly taut ropes, some slack.
        kc, kw, _cc, _cw, m2, m3 = am.ropes.at(q[3])
        ec = m2 * 9.81 / kc * (1.0 + 0.7 * rng.normal())
        ew = m3 * 9.81 / kw * (1.0 + 0.7 * rng.normal())
        q[0] = 0.0
        q[2] = (ec + q[3] + q[5]) / am.r  # e_car = r·q3 − q4 − s
        q[4] = ew + am.r * q[2] - q[5]  # e_cw = −r·q3 + q5 + s
        v = rng.normal(size=6) * np.array([1e-3, 1e-3, 30, 6, 6, 0.05])
        v[5] = mode * abs(v[5])  # sliding in its direction; 0 while sticking
        M, t = rng.normal() * 2e3, rng.uniform(0, 50)
        acc, Mdot = twin.accelerations(q, v, M, t, mode)
        x = np.zeros(len(STATE_INDEX))
        for i, name in enumerate(("q1", "q2", "q3", "q4", "q5", "s")):
            x[STATE_INDEX[name]] = q[i]
        for i, name in enumerate(("v1", "v2", "v3", "v4", "v5", "vs")):
            x[STATE_INDEX[name]] = v[i]
        x[STATE_INDEX["M"]] = M
        f = am.rhs(t, x)
        ref = f[[STATE_INDEX[n] for n in ("v1", "v2", "v3", "v4", "v5", "vs")]]
        if mode == SlipCoupling.STICK:
            assert acc[5] == 0.0 and ref[5] == 0.0
        worst = max(worst, np.max(np.abs(acc - ref) / (np.abs(ref) + 1e-9)),
                    abs(Mdot - f[STATE_INDEX["M"]]) / abs(f[STATE_INDEX["M"]]))
    assert worst < 1e-6


def test_mujoco_stops_when_the_car_leaves_the_shaft():
    """Checked at every sample with the analytic model's bounds (0.5·L0 above the top
    landing) and its error: a state shifted 2.6 m up (L0 = 5 m) stops at the first sample."""
    sc = slip_case(0.145, case="case1", duration_s=0.02)
    twin = MujocoTwin(sc)
    x = twin._analytic.initial_state()
    q = x[[STATE_INDEX[n] for n in ("q1", "q2", "q3", "q4", "q5", "s")]]
    q += np.array([0.0, 0.0, 2.6 / twin._analytic.r, 2.6, 2.6, 0.0])  # same elongations
    with pytest.raises(ShaftLimitError, match=r"left the shaft at t = 0\.005 s: car position "
                                              r"\+2\.60 m.*slipped on the sheave"):
        twin.run(np.arange(5) * 0.005, (q, np.zeros(6), 0.0))


def test_slip_needs_euler():
    with pytest.raises(ParameterError, match="Euler only"):
        MujocoTwin(slip_case(0.145, case="case1", duration_s=1.0), integrator="RK4")


@pytest.mark.slow
def test_thesis_trip_slips_and_resticks_mujoco_vs_analytic():
    """case1, μ = 0.145: 13.9 mm of slip in the first acceleration, re-sticking; the twin
    within max(2 %, 0.2 mm) of the analytic slip and 50 µm of its car position."""
    a, m = thesis_run("analytic", 0.145), thesis_run("mujoco", 0.145)
    s_a, s_m = a["rope_slip_m"], m["rope_slip_m"]
    assert s_a[-1] == pytest.approx(-13.9e-3, abs=0.1e-3)  # measured −13.89 mm
    assert abs(s_m[-1] - s_a[-1]) < max(0.02 * abs(s_a[-1]), 0.2e-3)  # measured 0.6 µm
    assert np.max(np.abs(m["car_position_m"] - a["car_position_m"])) < 50e-6  # 3.4 µm
    for r in (a, m):
        slip = r.summary()["slip"]
        assert 2.2 < slip["first_onset_s"] < 2.4  # in the first acceleration
        assert r["rope_slip_speed_m_s"][-1] == 0.0  # sticking again at the end
        assert len(slip["sliding_intervals_s"]) == 3
    assert m.solver["switches"] == a.solver["switches"] == 6


@pytest.mark.slow
def test_crosscheck_with_slip_passes():
    report = crosscheck(slip_case(0.145, case="case1"))
    rows = {r["column"]: r for r in report["rows"]}
    assert report["pass"]
    assert rows["rope_slip_m"]["tolerance"] == pytest.approx(max(0.02 * 13.89e-3, 0.2e-3),
                                                              rel=1e-2)
    assert rows["car_position_m"]["tolerance"] == 50e-6


def test_slip_is_selectable_everywhere():
    assert "slip" in ropes.COUPLINGS
    from hoisttwin.constants import COUPLINGS

    assert COUPLINGS == tuple(ropes.COUPLINGS)


@pytest.mark.slow
def test_cli_run_report_and_picture_show_slip(tmp_path):
    """``--coupling slip`` end to end: the columns, the summary, the report figure, and the
    picture's rope mark, which lags the sheave by s/r."""
    from hoisttwin.cli import main
    from hoisttwin.io.runs import load_run
    from hoisttwin.viz.render.scene import drawn_coordinates, rope_mark_angle
    from hoisttwin.viz.report import build_report

    out = tmp_path / "run"
    assert main(["run", "--case", "case1", "--coupling", "slip", "--duration", "4",
                 "--set", "traction.friction_coefficient=0.145", "--quiet",
                 "--out", str(out)]) == 0
    r = load_run(out)
    assert r.scenario.coupling == "slip"
    s = r["rope_slip_m"]
    assert s[-1] < -5e-3  # the first acceleration slips ≈ −9.8 mm (docs/slip.md)
    summ = r.summary()["slip"]
    assert summ["first_onset_s"] == pytest.approx(2.275, abs=0.01)
    assert summ["total_slip_m"] == pytest.approx(s[-1] - s[0], abs=1e-12)
    files = build_report([r], tmp_path / "rep", simulate_static=False, progress=False)
    assert any(p.name.endswith("_slip.png") for p in files.values() if hasattr(p, "name"))
    t = np.array([1.0, 3.9])
    mark = rope_mark_angle(r, t)
    radius = r.scenario.params.machine.sheave_radius_m
    assert mark - np.interp(t, r.time_s, r["rotor_angle_rad"]) == pytest.approx(
        -np.interp(t, r.time_s, s) / radius, abs=1e-12)
    # Slip is motion, not deformation: exaggerating ×100 moves the car by 100× its rope
    # stretch change, never by 100× the slip (9.8 mm × 100 would be ~1 m).
    q = drawn_coordinates(r, t, 100.0)
    assert np.abs(q[:, 3] - np.interp(t, r.time_s, r["car_position_m"])).max() < 0.2
