"""The MuJoCo twin: compiled model = parameters, derivative and trajectory level vs analytic."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import run

import hoisttwin as ht
from hoisttwin.params import ParameterError
from hoisttwin.plant.analytic import STATE_INDEX, AnalyticModel
from hoisttwin.plant.mujoco_twin import (
    JOINTS,
    MujocoDivergenceError,
    MujocoTwin,
    build_spec,
    speed_loop_step_limit,
)
from hoisttwin.plant.result import COLUMNS
from hoisttwin.plant.ropes import RopeModel


@pytest.fixture(scope="module")
def twin():
    return MujocoTwin(ht.build_case(case="case2"))


def test_compiled_model_matches_parameters(twin, thesis):
    m = twin.model
    mach = thesis.machine
    body = {n: m.body(n).id for n in ("machine", "stator", "sheave", "car", "counterweight")}
    # q1 carries stator + rotor mass (thesis m1 = 2354 kg).
    assert m.body_mass[body["machine"]] + m.body_mass[body["stator"]] == mach.stator_mass_kg
    assert m.body_mass[body["sheave"]] == mach.rotor_mass_kg
    assert m.body_inertia[body["stator"]][1] == mach.stator_inertia_kg_m2
    assert m.body_inertia[body["sheave"]][1] == mach.rotor_inertia_kg_m2
    m2, m3 = RopeModel(thesis, 320.0).side_masses(0.0)
    assert m.body_mass[body["car"]] == pytest.approx(float(m2), rel=1e-15)
    assert m.body_mass[body["counterweight"]] == pytest.approx(float(m3), rel=1e-15)
    for name in ("machine", "stator", "sheave"):
        assert m.body_gravcomp[body[name]] == 1.0
    jz, jt = m.joint("frame_z"), m.joint("frame_tilt")
    assert m.jnt_stiffness[jz.id] == mach.support_stiffness_N_per_m
    assert m.dof_damping[jz.dofadr[0]] == mach.support_damping_N_s_per_m
    assert m.jnt_stiffness[jt.id] == mach.support_rotational_stiffness_N_m_per_rad
    assert m.dof_damping[jt.dofadr[0]] == mach.support_rotational_damping_N_m_s_per_rad
    assert np.allclose(m.opt.gravity, [0, 0, -thesis.environment.gravity_m_s2], rtol=0, atol=0)
    assert m.actuator_dynprm[m.actuator("motor").id][0] == thesis.drive.time_constant_s
    assert m.actuator_actearly[m.actuator("motor").id] == 1
    # Rope tendons: coefficients of the no-slip coupling; spring length 0 with a dead band
    # below it (tension-only ropes).
    r = mach.sheave_radius_m
    for name, expected in (("rope_car", {"frame_z": 1, "sheave": r, "car_z": -1}),
                           ("rope_cw", {"frame_z": 1, "sheave": -r, "cw_z": 1})):
        t = m.tendon(name)
        adr, num = int(m.tendon_adr[t.id]), int(m.tendon_num[t.id])
        got = {m.joint(int(m.wrap_objid[k])).name: m.wrap_prm[k] for k in range(adr, adr + num)}
        assert got == pytest.approx(expected, rel=1e-15)
        low, high = m.tendon_lengthspring[t.id]
        assert high == 0.0 and low <= -1e6


def test_every_element_named():
    spec = build_spec(ht.thesis_params(), 0.0, scene=True)
    m = spec.compile()
    for kind, n in (("body", m.nbody), ("joint", m.njnt), ("geom", m.ngeom), ("site", m.nsite),
                    ("tendon", m.ntendon), ("actuator", m.nu), ("camera", m.ncam),
                    ("light", m.nlight)):
        for i in range(1 if kind == "body" else 0, n):  # body 0 is the world
            assert getattr(m, kind)(i).name, f"unnamed {kind} {i}"
    assert {m.camera(i).name for i in range(m.ncam)} >= {"overview", "machine", "follow_car"}


def test_accelerations_equal_analytic_rhs(twin):
    """Derivative level: 200 random states along the whole travel, 1e-6 relative."""
    am = AnalyticModel(twin.scenario)
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(200):
        q = np.array([rng.normal() * 1e-6, rng.normal() * 1e-4, rng.uniform(-250, 0),
                      rng.uniform(-49.7, 0.0), rng.uniform(0, 49.7)])
        v = rng.normal(size=5) * np.array([1e-3, 1e-3, 30, 6, 6])
        M, t = rng.normal() * 2e3, rng.uniform(0, 50)
        qacc, Mdot = twin.accelerations(q, v, M, t)
        x = np.zeros(len(STATE_INDEX))
        x[:5], x[5:10], x[STATE_INDEX["M"]] = q, v, M
        f = am.rhs(t, x)
        worst = max(worst, np.max(np.abs(qacc - f[5:10]) / (np.abs(f[5:10]) + 1e-12)),
                    abs(Mdot - f[10]) / abs(f[10]))
    assert worst < 1e-6


def test_rope_mass_change_changes_inertia_and_gravity(twin):
    """docs/model.md §8: on a 'simple' body MuJoCo would keep the compile-time inertia."""
    m, d = twin.model, twin.data
    car = m.body("car").id
    dof = int(m.joint("car_z").dofadr[0])
    mujoco.mj_resetData(m, d)
    for mass in (1500.0, 2500.0):
        m.body_mass[car] = mass
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        assert M[dof, dof] == pytest.approx(mass, rel=1e-12)          # inertia follows
        assert d.qfrc_bias[dof] == pytest.approx(mass * 9.81, rel=1e-12)  # and gravity


def test_equilibrium_holds_still_mujoco():
    r = run("case1", model="mujoco", profile="static", duration=10.0)
    assert np.max(np.abs(r["rotor_angle_rad"])) < 1e-8
    assert np.max(np.abs(r["car_position_m"] - r["car_position_m"][0])) < 1e-10


@pytest.mark.slow
@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
def test_trajectory_matches_analytic(case):
    """Trajectory level: car within 20 µm, rotor within 1e-4 rad over the whole 50 s."""
    a, m = run(case), run(case, model="mujoco")
    assert list(m.columns) == list(a.columns) == list(COLUMNS)
    assert np.max(np.abs(m["car_position_m"] - a["car_position_m"])) < 20e-6
    assert np.max(np.abs(m["rotor_angle_rad"] - a["rotor_angle_rad"])) < 1e-4
    assert set(m.summary()) == set(a.summary())


@pytest.mark.slow
def test_mujoco_energy_balance_when_tracked():
    sc = ht.build_case(case="case1", duration_s=20.0)
    eb = ht.simulate(sc, "mujoco", track_energy=True).summary()["energy_balance"]
    assert eb["computed"]
    assert abs(eb["residual_rel_gross_motor_work"]) < 1e-3


def test_timestep_above_stability_limit_is_refused_and_divergence_is_caught():
    p = ht.thesis_params()
    h_max = speed_loop_step_limit(p)
    assert 1.5e-4 < h_max < 1.7e-4
    sc = ht.build_case(case="case1", start="zero", duration_s=1.0, sample_interval_s=0.01)
    with pytest.raises(ParameterError, match="timestep_s"):
        MujocoTwin(sc, timestep_s=2e-4)
    # Past the limit (checks off) the run must stop with a clear error, not loop or reset.
    with pytest.raises(MujocoDivergenceError, match=r"diverged between t = \d"):
        ht.simulate(sc, "mujoco", timestep_s=2.5e-4, check_timestep=False)


@pytest.mark.parametrize("callback", ["python", "compiled"])
def test_divergence_is_named_with_either_callback(callback):
    """The Python callback's float arithmetic raises (ZeroDivisionError in the rope law once
    the state blows up) where the compiled one yields inf and MuJoCo warns: both must end
    as the same named divergence, never as an internal error."""
    sc = ht.build_case(case="case1", overrides={"machine.support_stiffness_N_per_m": 1e13},
                       duration_s=0.05)
    with pytest.raises(MujocoDivergenceError, match="support is too stiff for the time step"):
        ht.simulate(sc, "mujoco", callback=callback)


def test_state_read_by_name(twin):
    assert twin.qadr == [int(twin.model.joint(j).qposadr[0]) for j in JOINTS]
