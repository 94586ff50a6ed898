"""The held car (``stall_car``) and the zero start on the segmented MuJoCo twin, against
the analytic chain model (both N = 20, case 1; docs/segmented_held_car.md gives the numbers).

Tolerances, each with what was measured at the slack step 3.125e-5 s:

* slack step: ℓ_min/c_w exactly (closed form); the default step halved until below it;
* zero start, 2 s: first peak of each rope's tension within 0.5 % (measured 2e-4 car rope,
  2e-6 counterweight rope), car and counterweight within 10 µm (0.6 µm, 3.1 µm), energy
  balance within 1 % of the mechanical energy's change (−0.11 J of 92 J);
* car stalled at 2.5 s while running down at 0.48 m/s, 3 s: the held car does not move
  (|q̇4| < 1e-6 m/s, measured 2.2e-8; before the heavy car's second stop it crept on at
  h·q̈4 of the stopping step, 0.0105 m/s after a stop from 2.98 m/s), car within 1 µm of
  the analytic position (3e-8 m), counterweight within 20 µm (3.5e-6 m), the counterweight
  rope's peak within 0.1 % (1e-5), the car rope's tension once the slack wave has settled
  (t ≥ 2.7 s) within 1 % (< 1e-3), energy balance within 2e-3 of the gross motor work
  (−2.2e-4). The car rope's snap peaks in the first 0.1 s are not compared: the first-order
  step resolves the snaps only for h·ω_max ≪ 1 (sampled peak 1.3 kN analytic; 3.3, 7.5,
  4.2, 2.1, 1.2 kN at h/2 … h/32, the slack step h/4);
* released at 2.55 s: the snatch of the falling car (test docstring).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin.cli import main
from hoisttwin.plant import segmented as sg
from hoisttwin.plant.mujoco_twin import DEFAULT_TIMESTEP_S

P = ht.thesis_params()
N = 20


def test_slack_step_limit_is_the_undamped_link_limit():
    rope = P.rope
    c_wave = math.sqrt(rope.axial_stiffness_N / rope.mass_per_length_kg_m)
    h = sg.slack_step_limit(P, N)
    assert h == pytest.approx(rope.length_beyond_travel_m / N / c_wave, rel=1e-12)
    # h·ω_max = 2 at the limit, ω_max = 2·c_w/ℓ_min the chain's highest link mode
    assert h * 2.0 * c_wave / (rope.length_beyond_travel_m / N) == pytest.approx(2.0)
    # below the taut chain's limit: it is the slack links that need the smaller step
    assert h < sg.segment_step_limit(P, N)


def test_slack_timestep_halves_the_default_only_when_needed():
    plain = ht.build_case(case="case1")
    held = ht.build_case(case="case1", events=[(2.5, "stall_car")])
    zero = ht.build_case(case="case1", start="zero")
    assert sg.slack_timestep(plain, N, DEFAULT_TIMESTEP_S) == DEFAULT_TIMESTEP_S
    limit = sg.slack_step_limit(P, N)
    for sc in (held, zero):
        h = sg.slack_timestep(sc, N, DEFAULT_TIMESTEP_S)
        assert limit / 2.0 < h <= limit
        assert h == DEFAULT_TIMESTEP_S / 4.0  # 3.125e-5 s: still divides the 5 ms samples
    # an explicit step is the user's: kept, and refused by the twin when above the limit
    assert sg.slack_timestep(zero, N, 1e-4) == 1e-4
    with pytest.raises(ht.ParameterError, match="timestep_s = 0.0001: .*zero start"):
        sg.SegmentedTwin(zero, N, timestep_s=1e-4)


def test_run_command_zero_start_on_segments(tmp_path):
    """`hoisttwin run --start zero` on the segmented twin runs at the slack step and says so
    in summary.json; it refused before."""
    out = tmp_path / "z"
    assert main(["run", "--case", "case1", "--duration", "0.2", "--model", "mujoco",
                 "--rope", "segments", "--start", "zero", "--quiet", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["solver"]["rope"] == "segments" and s["solver"]["rope_segments"] == N
    assert s["solver"]["timestep_s"] == DEFAULT_TIMESTEP_S / 4.0


def _pair(scenario):
    analytic = ht.simulate(scenario, "analytic", rope="segments", rope_segments=N)
    twin = ht.simulate(scenario, "mujoco", rope="segments", rope_segments=N, track_energy=True)
    assert twin.solver["timestep_s"] == pytest.approx(DEFAULT_TIMESTEP_S / 4.0)
    return analytic, twin


@pytest.mark.slow
def test_zero_start_against_the_analytic_chain():
    a, m = _pair(ht.build_case(case="case1", duration_s=2.0, start="zero"))
    t = a["time_s"]
    for col, t_peak in (("rope_tension_car_N", 0.015), ("rope_tension_cw_N", 0.06)):
        # the drop onto the unstretched ropes: its first peak, at the same sample
        assert t[np.argmax(a[col])] == pytest.approx(t_peak)
        assert np.max(m[col]) == pytest.approx(np.max(a[col]), rel=5e-3), col
    assert np.max(np.abs(m["car_position_m"] - a["car_position_m"])) < 1e-5
    assert np.max(np.abs(m["counterweight_position_m"] - a["counterweight_position_m"])) < 1e-5
    # measured −0.11 J of a 92 J change of the mechanical energy
    balance = m.summary()["energy_balance"]
    assert abs(balance["residual_J"]) < 0.01 * abs(balance["delta_mechanical_energy_J"])


@pytest.mark.slow
def test_car_stalled_while_running_against_the_analytic_chain():
    t_stall = 2.5
    a, m = _pair(ht.build_case(case="case1", duration_s=3.0,
                               events=[(t_stall, "stall_car")]))
    t = a["time_s"]
    held = t > t_stall + 0.006  # MuJoCo stops the car at the first step after t_stall
    assert np.all(m["car_held"][held] == 1.0)
    # the heavy car (1e6 × its mass) keeps ~1e-6 of an acceleration: 2.2e-8 m/s after 0.5 s
    assert np.max(np.abs(m["car_speed_m_s"][held])) < 1e-6
    assert abs(a["car_speed_m_s"][np.searchsorted(t, t_stall)]) > 0.4  # it was running (0.48 m/s)
    assert np.max(np.abs(m["car_position_m"] - a["car_position_m"])) < 1e-6
    assert np.max(np.abs(m["counterweight_position_m"] - a["counterweight_position_m"])) < 2e-5
    after = t > t_stall
    assert np.max(m["rope_tension_cw_N"][after]) == pytest.approx(
        np.max(a["rope_tension_cw_N"][after]), rel=1e-3)
    # the stop's kinetic energy booked as dissipated, the second stop's too (measured −2.2e-4)
    assert abs(m.summary()["energy_balance"]["residual_rel_gross_motor_work"]) < 2e-3
    settled = t >= t_stall + 0.2
    np.testing.assert_allclose(m["rope_tension_car_N"][settled],
                               a["rope_tension_car_N"][settled], rtol=1e-2)


@pytest.mark.slow
def test_car_released_into_its_slack_rope_against_the_analytic_chain():
    """Held at 2.5 s, let go at 2.55 s: the car falls into the rope paid out meanwhile and
    snatches it (a peak of ≈ 244 kN). The snatch's peak within 2 %
    (measured 0.16 %), car within 2 mm (0.85 mm), counterweight within 20 µm (0.3 µm)."""
    a, m = _pair(ht.build_case(case="case1", duration_s=3.5,
                               events=[(2.5, "stall_car"), (2.55, "release_car")]))
    t = a["time_s"]
    after = t > 2.55
    peak = np.max(a["rope_tension_car_N"][after])
    assert peak > 5.0 * a["rope_tension_car_N"][-1]  # it is a snatch
    assert np.max(m["rope_tension_car_N"][after]) == pytest.approx(peak, rel=2e-2)
    assert np.all(m["car_held"][after] == 0.0)
    assert np.max(np.abs(m["car_position_m"] - a["car_position_m"])) < 2e-3
    assert np.max(np.abs(m["counterweight_position_m"] - a["counterweight_position_m"])) < 2e-5
