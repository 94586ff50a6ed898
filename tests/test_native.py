"""The compiled per-step callback (plant/native.py) against the Python one: one source.

Both run :mod:`hoisttwin.plant.core.mujoco_step` — as Python on memoryviews, or compiled by
numba. Tolerance: every recorded coordinate (q1..q5, s) within 1e-9 m (rad for q2, q3) and
the other columns within 1e-9 relative. Compiled and Python arithmetic are the same IEEE
operations in the same order, so the runs agree to the last bit in practice (measured: 0.0).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin.cli.options import CALLBACKS as CLI_CALLBACKS
from hoisttwin.params import ParameterError
from hoisttwin.plant import native
from hoisttwin.plant.analytic import STATE_INDEX
from hoisttwin.plant.mujoco_twin import CALLBACKS, MujocoTwin, simulate_mujoco

pytest.importorskip("numba")

TOL_M = 1e-9
COORDS = ("car_position_m", "counterweight_position_m", "rotor_angle_rad", "stator_angle_rad",
          "stator_vertical_m")


def assert_same(a, b, tol=TOL_M):
    """All float columns and energies of two runs within tol (absolute for coordinates,
    relative to the column's scale otherwise)."""
    assert a.columns.keys() == b.columns.keys()
    for name in a.columns:
        x, y = np.asarray(a.columns[name]), np.asarray(b.columns[name])
        if x.dtype.kind != "f":
            assert np.array_equal(x, y), name
            continue
        scale = 1.0 if name in COORDS else max(1.0, float(np.nanmax(np.abs(y), initial=0.0)))
        err = np.nanmax(np.abs(x - y), initial=0.0)
        assert err <= tol * scale, f"{name}: {err:.3g}"
        assert np.array_equal(np.isnan(x), np.isnan(y)), name
    for key in a.energy:
        x, y = np.asarray(a.energy[key]), np.asarray(b.energy[key])
        scale = max(1.0, float(np.nanmax(np.abs(y), initial=0.0)))
        assert np.nanmax(np.abs(x - y), initial=0.0) <= tol * scale, key


def pair(scenario, **options):
    """(compiled, python) runs of one scenario; checks that each ran the callback it names."""
    c = simulate_mujoco(scenario, callback="compiled", **options)
    p = simulate_mujoco(scenario, callback="python", **options)
    assert c.solver["callback"] == native.BACKEND_NAME
    assert p.solver["callback"] == "Python"
    return c, p


def test_coordinates_are_columns():
    r = simulate_mujoco(ht.build_case(case="case1", duration_s=0.05), callback="compiled")
    assert set(COORDS) <= set(r.columns)


@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
def test_thesis_trip_start(case):
    """Start, jerk and acceleration phases of trip 1 (3 s) with energy tracking."""
    c, p = pair(ht.build_case(case=case, duration_s=3.0), track_energy=True)
    assert_same(c, p)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
def test_thesis_trip_whole(case):
    c, p = pair(ht.build_case(case=case))
    assert_same(c, p)
    assert c.solver["steps"] == p.solver["steps"] == 400_000


@pytest.mark.parametrize("controller,overrides", [
    ("pi", {}),
    ("cascade", {"drive.position_integral_gain_1_s2": 0.3}),
    ("cascade", {"drive.torque_limit_N_m": 3000.0, "drive.torque_rate_limit_N_m_s": 1e5}),
    ("thesis", {"drive.torque_limit_N_m": 3000.0, "drive.torque_rate_limit_N_m_s": 1e5}),
])
def test_controllers(controller, overrides):
    """Every controller block, with limits that bind during the acceleration (2.5 s)."""
    sc = ht.build_case(case="case3", controller=controller, overrides=overrides,
                       duration_s=2.5)
    c, p = pair(sc, track_energy=True)
    assert_same(c, p)
    assert np.any(c["speed_integral_rad"] != 0.0) == (controller != "thesis")


def test_imbalance_and_ripple():
    sc = ht.build_case(case="case2", duration_s=3.0, overrides={
        "machine.imbalance_mass_kg": 600.0, "machine.imbalance_eccentricity_m": 0.1,
        "drive.torque_ripple_amplitude_N_m": 80.0})
    c, p = pair(sc, track_energy=True)
    assert_same(c, p)


def test_ripple_at_several_orders():
    """Ripple terms at orders 6 and 12 plus the single-order keys (three terms) run compiled
    and equal the Python callback."""
    sc = ht.build_case(case="case2", duration_s=3.0, overrides={
        "drive.torque_ripple_amplitude_N_m": 80.0,
        "drive.torque_ripple_orders": [6.0, 12.0],
        "drive.torque_ripple_amplitudes_N_m": [400.0, 150.0]})
    c, p = pair(sc, track_energy=True)
    assert_same(c, p)


@pytest.mark.parametrize("events", [
    [(2.0, "emergency_stop")],
    [(1.0, "drive_fault", 300.0), (2.0, "power_loss")],
    [(0.5, "brake"), (1.5, "release_brake"), (2.0, "emergency_stop")],
])
def test_events_run_compiled(events):
    """Events, brake and buffers run in the compiled callback (auto picks it) and equal the
    Python callback, energies included."""
    ev = ht.build_case(case="case3", duration_s=3.0, events=events)
    assert simulate_mujoco(ev, callback="auto").solver["callback"] == native.BACKEND_NAME
    c, p = pair(ev, track_energy=True)
    assert_same(c, p)


def test_stall_and_buffer_run_compiled():
    """The EN 81-50 car-stalled scenario (slip, held car, counterweight on its buffer, drive
    turning up) compiled equals Python."""
    from hoisttwin.io.scenario_file import build_scenario, load_scenario_file

    sc = build_scenario(load_scenario_file("en81_car_stalled"), duration_s=2.0)
    c, p = pair(sc, track_energy=True)
    assert_same(c, p)


def test_slip_slide_and_stop():
    """μ = 0.14: the rope slides during the acceleration and sticks again (2 switches), so
    the kernel's mj_fwdVelocity re-evaluation runs."""
    sc = ht.build_case(case="case1", coupling="slip", duration_s=12.0,
                       overrides={"traction.friction_coefficient": 0.14})
    c, p = pair(sc, track_energy=True)
    assert c.solver["switches"] == p.solver["switches"] == 2
    assert_same(c, p)
    assert np.max(np.abs(c["rope_slip_m"])) > 1e-3  # it did slide


@pytest.mark.slow
def test_slip_whole_trip():
    sc = ht.build_case(case="case1", coupling="slip",
                       overrides={"traction.friction_coefficient": 0.145})
    c, p = pair(sc, track_energy=True)
    assert_same(c, p)


def test_rk4_calls_four_times_per_step():
    """Under RK4 MuJoCo calls the callback four times a step; both callbacks agree."""
    sc = ht.build_case(case="case2", duration_s=1.0)
    c, p = pair(sc, integrator="RK4")
    assert_same(c, p)


def test_auto_is_compiled_for_the_thesis_run():
    twin = MujocoTwin(ht.build_case(case="case2", duration_s=0.1))
    assert native.native_unsupported(twin) is None
    assert twin.callback == "compiled"
    r = simulate_mujoco(ht.build_case(case="case2", duration_s=0.1))
    assert r.solver["callback"] == native.BACKEND_NAME
    assert "callback_fallback" not in r.solver


def test_fallback_and_refusal(monkeypatch):
    """Where the compiled path is unavailable: auto runs Python and says why; compiled is a
    ParameterError naming the reason."""
    monkeypatch.setattr(native, "native_unsupported", lambda twin: "libmujoco was not found")
    sc = ht.build_case(case="case2", duration_s=0.1)
    r = simulate_mujoco(sc)
    assert r.solver["callback"] == "Python"
    assert "libmujoco" in r.solver["callback_fallback"]
    with pytest.raises(ParameterError, match="callback = 'compiled'"):
        MujocoTwin(sc, callback="compiled")
    with pytest.raises(ParameterError, match="callback = 'numba'"):
        MujocoTwin(sc, callback="numba")


def test_lumped_rhs_compiled_equals_python():
    """The analytic right-hand side: core.lumped compiled and as Python give the same bits at
    random states, in every discrete mode (slip sliding, brake held/sliding, car held,
    drive off, buffers compressed)."""
    from hoisttwin.plant.analytic import AnalyticModel
    from hoisttwin.plant.core import compiled, lumped
    from hoisttwin.plant.events import Phase

    rng = np.random.default_rng(7)
    sc = ht.build_case(case="case3", coupling="slip", controller="cascade", duration_s=3.0,
                       events=[(1.0, "emergency_stop")], buffers=True)
    m = AnalyticModel(sc)
    for k in range(200):
        x = m.initial_state() + rng.normal(0.0, 1.0, 21) * np.r_[
            1e-6, 1e-5, 1e-2, 1e-2, 1e-2, 1e-4, 1e-3, 1.0, 1.0, 1.0, 1e2, 1e-3, 1e-2,
            np.zeros(6), 1e-3, 1e-3]
        x[3] = -49.7 - 0.5 * rng.random() if k % 4 == 0 else x[3]  # on the car buffer
        m.mode = int(rng.integers(-1, 2))
        m.brake_mode = [None, 0, 1, -1][k % 4]
        m.phase = Phase(drive_torque_on=bool(k % 3), controller_on=bool(k % 5),
                        torque_offset_N_m=10.0 * (k % 2), brake_start_s=0.5 if k % 2 else None,
                        car_held=k % 7 == 0)
        a, b = np.empty(21), np.empty(21)
        compiled.lumped_rhs(1.7, x, m.P, m.D, *m._tables, a)
        lumped.lumped_rhs(1.7, x, m.P, m.D, *m._tables, b)
        assert np.array_equal(a, b), k


def test_cli_choices_match():
    assert CLI_CALLBACKS == CALLBACKS


def test_compiled_once_per_process():
    d = MujocoTwin(ht.build_case(case="case2", duration_s=0.1)).data
    assert native.compile_kernel(d) is native.compile_kernel(d)
    assert native.first_call_s() is not None and native.first_call_s() > 0.0


def test_callback_finds_its_case_from_d():
    """Two twins (different loads) stepped alternately and on two threads under one installed
    callback: each follows its own (m, d) record and equals its own single run."""
    scenarios = [ht.build_case(load_kg=kg, duration_s=0.5) for kg in (0.0, 1385.0)]
    singles = [simulate_mujoco(sc, callback="compiled") for sc in scenarios]
    twins = []
    for sc in scenarios:
        tw = MujocoTwin(sc, callback="compiled")
        x = tw._analytic.initial_state()  # as simulate_mujoco starts
        q0 = x[[STATE_INDEX[k] for k in ("q1", "q2", "q3", "q4", "q5")]]
        v0 = x[[STATE_INDEX[k] for k in ("v1", "v2", "v3", "v4", "v5")]]
        M0 = float(x[STATE_INDEX["M"]])
        mujoco.mj_resetData(tw.model, tw.data)
        tw.set_state(q0, v0, M0)
        tables = tw.write_record()
        cb = native.install(tw, tables)
        twins.append((tw, tw.data.userdata, tables))
    mujoco.set_mjcb_control(cb)
    try:
        n = int(round(0.25 / twins[0][0].timestep_s))
        for _ in range(n // 40):  # alternate in blocks of one sample interval
            for tw, _r, _t in twins:
                mujoco.mj_step(tw.model, tw.data, nstep=40)
        native.step_many([(tw.model, tw.data) for tw, _r, _t in twins], n, threads=2)
    finally:
        mujoco.set_mjcb_control(None)
    for (tw, record, _t), single in zip(twins, singles, strict=True):
        assert native.read_back(record)["calls"] == 2 * n
        assert abs(tw.data.time - 0.5) < 1e-12
        q4 = float(tw.data.qpos[tw.qadr[3]])
        assert abs(q4 - float(single["car_position_m"][-1])) <= TOL_M


def test_sweep_runs_the_compiled_callback_and_equals_python_runs(tmp_path):
    """The sweep's MuJoCo path is the compiled one (recorded per case) and each case equals the
    single Python-callback run of its scenario within 1e-9 m; a bad --callback is refused."""
    from hoisttwin.analysis.sweep import Axis, build_sweep, run_sweep
    from hoisttwin.io.dataset import read_case

    sw = build_sweep(Axis("load_kg", 0, 1385, 2), model="mujoco", duration_s=0.5)
    assert run_sweep(sw, tmp_path / "m", workers=1)["counts"]["done"] == 2
    for c in sw.cases:
        got = read_case(tmp_path / "m", c["case_id"])
        assert got.solver["callback"] == native.BACKEND_NAME
        ref = simulate_mujoco(ht.build_case(load_kg=c["load_kg"], duration_s=0.5),
                              callback="python")
        for name in COORDS:
            assert float(np.max(np.abs(got[name] - ref[name]))) <= TOL_M, name
    with pytest.raises(ParameterError, match="callback = 'numba'"):
        build_sweep(500.0, model="mujoco", callback="numba")
    with pytest.raises(ParameterError, match="model = 'mujoco' only"):
        build_sweep(500.0, callback="compiled")


def test_concurrent_runs_on_threads():
    """Two compiled runs on two threads at once (a Dask worker with several threads): the one
    callback serves both through their (m, d), and the first to finish does not uninstall it
    under the other. Each equals its single run."""
    from concurrent.futures import ThreadPoolExecutor

    scenarios = [ht.build_case(load_kg=kg, duration_s=t) for kg, t in ((0.0, 0.5),
                                                                        (1385.0, 2.0))]
    singles = [simulate_mujoco(sc, callback="compiled") for sc in scenarios]
    with ThreadPoolExecutor(max_workers=2) as pool:
        both = list(pool.map(lambda sc: simulate_mujoco(sc, callback="compiled"), scenarios))
    for got, ref in zip(both, singles, strict=True):
        for name in COORDS:
            assert float(np.max(np.abs(got[name] - ref[name]))) <= TOL_M, name


def _session_states(callback: str) -> list[tuple]:
    """A stepping session (the FMU's path) with an external speed reference switched on, off
    and changed, and a brake command given while stepping; the state after each leg."""
    scenario = ht.build_case(case="case2", duration_s=10.0, buffers=False)
    tw = MujocoTwin(scenario, callback=callback, live_events=True)
    assert tw.callback == callback
    tw.start(tw.initial_state(), 0.0)
    states = []
    try:
        for t_to, v_ref, brake_at in ((0.2, None, None), (1.0, 0.5, None), (1.5, -0.3, None),
                                      (2.5, 0.0, 1.5), (3.0, None, None)):
            tw.set_speed_reference(v_ref)
            if brake_at is not None:
                tw.set_events([(brake_at, "brake")])
            tw.advance(t_to)
            q, v, M = tw.get_state()
            states.append((q, v, M, tw.outputs()["car_position_ref_m"]))
    finally:
        tw.stop()
    return states


def test_external_speed_reference_same_bits():
    """The record's speed-reference override (VREF_ON, VREF) and the phase table replaced
    while stepping (set_events) give the same bits in the compiled and the Python callback."""
    c, p = _session_states("compiled"), _session_states("python")
    for (qc, vc, Mc, xc), (qp, vp, Mp, xp) in zip(c, p, strict=True):
        assert np.array_equal(qc, qp) and np.array_equal(vc, vp) and Mc == Mp and xc == xp
    # The override acted: 0.8 s at 0.5 m/s from rest, then −0.3 m/s (reference positions).
    assert c[1][3] == pytest.approx(0.5 * 0.8, abs=1e-12)
    assert c[2][3] == pytest.approx(0.4 - 0.3 * 0.5, abs=1e-12)
