"""The slip step of the segmented MuJoCo twin (docs/segmented_held_car.md, "Noticed").

Sliding on N-link ropes, the kinetic capstan friction is applied once per step and carries
the top link's damping: above a step of about a quarter of m_arc/((e^(f·α)_kin − 1)·c) the
mean friction is wrong. ``plant.segmented.slip_step_limit`` names that step; a segmented
run at the default step whose ropes slid is run again at it, one whose ropes held keeps the
default, and sliding at an explicit larger step is a failure.
The truth: the analytic chain model of the same N (stiff implicit solver, no such limit).
"""

from __future__ import annotations

import dataclasses

import pytest

from hoisttwin.io.scenario_file import build_scenario, load_scenario_file
from hoisttwin.plant import segmented as sg
from hoisttwin.plant.health import SimulationError
from hoisttwin.plant.mujoco_twin import DEFAULT_TIMESTEP_S
from hoisttwin.plant.ropes import SlipCoupling
from hoisttwin.plant.simulate import simulate

N = 20


def stalled(duration_s: float = 0.5):
    return build_scenario(load_scenario_file("en81_car_stalled"), duration_s=duration_s)


def test_slip_step_limit_is_the_measured_fraction_of_the_friction_feedback_time():
    sc = stalled()
    p = sc.params
    law = SlipCoupling.from_params(p)
    c_top = (p.rope.damping_per_stiffness_s * N * p.rope.axial_stiffness_N
             / p.rope.length_beyond_travel_m)  # the stiffest top link, car at the top
    h = sg.slip_step_limit(p, N)
    assert h == pytest.approx(0.25 * law.slip_inertia_kg / (law.kinetic_gain * c_top),
                              rel=1e-12)
    assert 1.5625e-5 < h < 3.125e-5  # between the measured right and wrong steps
    # ∝ 1/N (the top link's damping ∝ N); lumped ropes (N = 1) are far from it
    assert sg.slip_step_limit(p, 2 * N) == pytest.approx(h / 2.0, rel=1e-12)
    assert sg.slip_step_limit(p, 1) > DEFAULT_TIMESTEP_S
    # less friction, a weaker feedback: a larger step (f = 0.05 was right at 3.125e-5 s)
    low = p.replace({"traction.friction_coefficient": 0.05})
    assert sg.slip_step_limit(low, N) > 3.125e-5


def test_the_slip_step_is_taken_only_when_the_ropes_slide():
    sc = stalled()
    assert sg.slack_timestep(sc, N, DEFAULT_TIMESTEP_S) == DEFAULT_TIMESTEP_S
    h = sg.slack_timestep(sc, N, DEFAULT_TIMESTEP_S, sliding=True)
    assert h == DEFAULT_TIMESTEP_S / 8.0  # 1.5625e-5 s: halved below the limit, divides 5 ms
    limit, why = sg.step_limit(sc, N, sliding=True)
    assert h <= limit < 2.0 * h and "sliding" in why
    assert sg.slack_timestep(sc, N, 3.125e-5, sliding=True) == 3.125e-5  # explicit: kept
    # ropes that hold (μ = 0.3 here: T_cw/T_car = 1.94 < e^(f·α)) keep the default step
    held = dataclasses.replace(sc, params=sc.params.replace(
        {"traction.friction_coefficient": 0.3}), duration_s=0.2)
    run = simulate(held, "mujoco", rope="segments", rope_segments=N)
    assert run.solver["timestep_s"] == DEFAULT_TIMESTEP_S and "step_retries" not in run.solver
    assert run.solver["switches"] == 0


def test_sliding_at_an_explicit_step_above_the_limit_is_a_failure():
    with pytest.raises(SimulationError, match=r"slid on the sheave at timestep_s = "
                                              r"3.125e-05 s.*slip_step_limit"):
        simulate(stalled(0.1), "mujoco", rope="segments", rope_segments=N,
                 timestep_s=3.125e-5)


def test_sliding_ropes_at_the_top_landing_agree_with_the_analytic_chain():
    """en81_car_stalled's first 0.5 s: the ropes slide at rest and lift the empty car
    (39 mm). At 3.125e-5 s the twin lifted it 105 mm; run again at its slip step, it
    agrees."""
    sc = stalled(0.5)
    ref = simulate(sc, "analytic", rope="segments", rope_segments=N)
    run = simulate(sc, "mujoco", rope="segments", rope_segments=N)
    assert run.solver["timestep_s"] == DEFAULT_TIMESTEP_S / 8.0
    # diverged at the default step (3 ms: sliding far above the slip step), run again
    assert run.solver["step_retries"] == [{"timestep_s": DEFAULT_TIMESTEP_S,
                                           "because": "diverged"}]
    lift = ref.columns["car_position_m"][-1]
    assert 0.03 < lift < 0.05
    for col in ("car_position_m", "rope_slip_m"):
        diff = abs(run.columns[col] - ref.columns[col]).max()
        assert diff < 1e-4, (col, diff)  # 0.25 % of the lift (measured: 3e-6 m)
