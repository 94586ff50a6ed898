"""The EN 81-50 traction tests as simulations (``hoisttwin traction-tests``, docs/events.md).

Each test is a shipped scenario file with a ``[traction_test]`` table naming the EN 81-50
check it simulates (:func:`hoisttwin.analysis.sensors.en81_50_checks`: ``car loading``,
``emergency braking, empty car up``, ``emergency braking, rated load down``, ``car stalled``).
The runner sets the friction coefficient of the slip coupling to the standard's μ for that
condition (``friction = "en81-50"``: 0.1, 0.1/(1 + v/10), 0.2), runs the scenario with the
slip coupling, and judges the simulated motion:

* **must hold** (car loading, emergency braking): the rope slip on the sheave from the
  decisive event (the last ``emergency_stop``/``power_loss``) to the end stays within the
  test's ``tolerance_m`` (largest excursion); emergency braking also needs the car to stop
  (its speed crosses zero; the stop as the run's ``events`` summary measures it), with a mean
  deceleration of at least :data:`MIN_EMERGENCY_DECEL_M_S2` and a peak of at most
  :data:`MAX_DECEL_M_S2` (1 gn, the buffers' average);
* **must slip** (car stalled): once the counterweight rests on its buffer (after the buffer
  contact its speed first falls below :data:`REST_SPEED_M_S`), the car must not be lifted by
  more than ``tolerance_m`` while the drive keeps turning upwards — the ropes slip instead.
  This test runs with distributed ropes (N-link ropes, :data:`STALLED_SEGMENTS`) by default:
  with lumped ropes the counterweight-side rope mass rides on the counterweight body, so
  the buffer carries it too and the tension at the sheave falls below the hanging rope's
  weight that the hand formula keeps (docs/events.md §3). Run on lumped ropes anyway
  (``rope="lumped"``), the verdict is **not evaluable** — a simulated "met" there would be
  a pass the physics does not support: the row then reports the simulated lift and slip
  for information, ``simulated_met`` None and the hand formula as the verdict to use.
  The analytic N-link ropes model the whole hoistway (i:1 roping, compensation, travelling
  cable, tie-down, deflector: docs/hoistway_chain.md), so this holds on every machine. On
  hydraulic buffers, which carry the counterweight's weight only at their solid stop, the
  trip runs the whole stroke and :data:`STALLED_BEYOND_SOLID_M` beyond; a rest with the
  buffer carrying less than :data:`STALLED_WEIGHT_SHARE` of the counterweight's weight is
  not evaluable (the stalled condition was not reached). A verdict that differs from the
  hand formula names, with their sizes, what the static formula lacks (the counterweight
  rope's stretch relief while the ropes still hold, the car coasting, the tie-down);
* any other test in which a buffer is struck is judged with lumped ropes only as long as
  the struck body does not come to rest on its buffer; if it does before the verdict is
  decided, the test runs again on the N-link ropes (analytic), which judge it.

Beside each simulated verdict stands the hand formula of the standard (T1/T2 against
e^(f·α)) for the same machine, so a difference between them is a finding about dynamics
(rope masses, inertia, oscillation), not about the friction model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hoisttwin.analysis.sensors import en81_50_checks
from hoisttwin.constants import DEFAULT_SAMPLE_INTERVAL_S
from hoisttwin.io.scenario_file import ScenarioFile, build_scenario, load_scenario_file
from hoisttwin.io.scenario_file import shipped_scenarios as _shipped
from hoisttwin.params import HoistParams, ParameterError
from hoisttwin.plant.analytic import ShaftLimitError
from hoisttwin.plant.result import RunResult

__all__ = ["verdict_text", "TractionTestResult", "TractionTestReport", "traction_test_scenarios",
           "run_traction_tests", "adapt_to_machine", "judge", "stalled_condition",
           "TABLE_COLUMNS", "STALLED_WEIGHT_SHARE", "STALLED_BEYOND_SOLID_M",
           "MIN_EMERGENCY_DECEL_M_S2", "MAX_DECEL_M_S2", "REST_SPEED_M_S", "STALLED_SEGMENTS"]

#: Smallest mean car deceleration of an emergency stop, m/s² (EN 81-50 §5.11.2: the
#: emergency-braking condition is computed with at least 0.5 m/s²).
MIN_EMERGENCY_DECEL_M_S2 = 0.5
#: Largest car deceleration, m/s²: 1 gn, the average the buffers may impose (EN 81-20).
MAX_DECEL_M_S2 = 9.81
#: Counterweight speed (m/s) below which it is at rest on its buffer (car-stalled test).
REST_SPEED_M_S = 0.02
#: Links per rope of the distributed ropes the car-stalled test runs on (docs/ropes.md: the
#: first two rope modes within 0.2 % at 20 links).
STALLED_SEGMENTS = 20
#: The events after which a "must hold" test is judged (the drive is off from then on).
_STOP_EVENTS = ("emergency_stop", "power_loss")

#: Columns of the table (``traction_tests.csv``), with units in the names.
TABLE_COLUMNS = (
    "test", "scenario", "model", "rope", "check", "must", "friction_coefficient",
    "hand_ratio", "hand_available_ratio", "hand_met", "simulated_met", "simulated_verdict",
    "verdict_reason",
    "slip_distance_m", "stopping_distance_m", "stopping_time_s", "mean_decel_m_s2",
    "peak_decel_m_s2", "car_lift_m", "car_movement_after_brake_m", "peak_tension_car_N",
    "peak_tension_cw_N",
    "min_tension_N", "slack", "counterweight_buffer_peak_force_N", "wall_time_s",
    "adapted_to_machine", "sheave_decel_m_s2",
)


@dataclass(frozen=True)
class TractionTestResult:
    """One simulated traction test: the run, the hand check and the verdict.

    Attributes
    ----------
    name : str
        Scenario name.
    scenario_file : ScenarioFile
        What was run.
    result : RunResult or None
        The simulation (slip coupling); None if the car left the shaft (see ``row``).
    hand : dict
        The standard's hand check for this condition (:func:`en81_50_checks` entry).
    row : dict
        The table row (:data:`TABLE_COLUMNS`).
    """

    name: str
    scenario_file: ScenarioFile
    result: RunResult | None
    hand: dict[str, Any]
    row: dict[str, Any]


@dataclass(frozen=True)
class TractionTestReport:
    """All traction tests of one machine and model."""

    machine: str
    model: str
    tests: list[TractionTestResult] = field(default_factory=list)

    @property
    def rows(self) -> list[dict[str, Any]]:
        """The table, one dict per test."""
        return [t.row for t in self.tests]

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: machine, model, the rows and the hand checks."""
        return {"machine": self.machine, "model": self.model,
                "columns": list(TABLE_COLUMNS), "tests": self.rows,
                "hand_checks": [t.hand for t in self.tests],
                "all_simulated_met": all(t.row["simulated_met"] is True for t in self.tests),
                "not_evaluable": [t.row["test"] for t in self.tests
                                  if t.row["simulated_met"] is None],
                "criteria": {"min_emergency_decel_m_s2": MIN_EMERGENCY_DECEL_M_S2,
                             "max_decel_m_s2": MAX_DECEL_M_S2,
                             "rest_speed_m_s": REST_SPEED_M_S}}


def traction_test_scenarios() -> tuple[str, ...]:
    """Names of the shipped scenarios that carry a ``[traction_test]`` table."""
    return tuple(n for n in _shipped() if load_scenario_file(n).traction_test)


def verdict_text(met: bool | None) -> str:
    """``met``, ``NOT met`` or ``not evaluable`` (None: the model cannot support a verdict)."""
    return "not evaluable" if met is None else ("met" if met else "NOT met")


def _decisive_time(sf: ScenarioFile) -> float | None:
    times = [ev["time_s"] for ev in sf.events if ev["kind"] in _STOP_EVENTS]
    return max(times) if times else None


def _sheave_deceleration(result: RunResult, t_event: float) -> float | None:
    """Mean deceleration of the sheave rim, as car speed (r/i)·ω, from the instant the brake
    has its full torque after ``t_event`` until the sheave stops (or the run ends), m/s²;
    None without a brake or when the sheave does not slow."""
    b = result.scenario.params.brake
    if b is None:
        return None
    t = result.time_s
    w = np.abs(np.asarray(result["rotor_speed_rad_s"])) * result.scenario.params.car_radius_m
    i0 = min(int(np.searchsorted(t, t_event + b.delay_s + b.rise_time_s)), t.size - 1)
    still = np.nonzero(w[i0:] < 1e-3)[0]
    i1 = i0 + int(still[0]) if still.size else t.size - 1
    if i1 <= i0 or w[i0] <= w[i1]:
        return None
    return float((w[i0] - w[i1]) / (t[i1] - t[i0]))


#: Share of the counterweight's weight its buffer must carry for the car-stalled condition
#: (the counterweight resting on its buffer, EN 81-50's T2 = the hanging rope alone).
STALLED_WEIGHT_SHARE = 0.9


def stalled_condition(result: RunResult, hand: dict[str, Any], row: dict[str, Any],
                      i0: int) -> None:
    """What a car-stalled verdict rests on, into ``row`` (in place).

    The condition the hand formula takes — the counterweight's weight on its buffer — must
    have been reached after ``i0`` (the buffer carrying :data:`STALLED_WEIGHT_SHARE` of the
    counterweight's weight), else the verdict is not evaluable, never met. A verdict that
    differs from the hand formula names what the formula lacks: the tie-down pulling the
    car down, the counterweight-side tension at the sheave differing from the hanging fall's
    weight (T2), or the car side's (T1) differing from m2·g/i.
    """
    p = result.scenario.params
    g = p.environment.gravity_m_s2
    weight = p.car.counterweight_mass_kg * g
    carried = float(np.max(result["counterweight_buffer_force_N"][i0:]))
    if carried < STALLED_WEIGHT_SHARE * weight:
        row["simulated_met"] = None
        row["verdict_reason"] = (
            f"not evaluable: the counterweight stopped with its buffer carrying "
            f"{1e-3 * carried:.1f} kN of its {1e-3 * weight:.1f} kN weight, so the stalled "
            f"condition was not reached (simulated: {row['verdict_reason']}); use the hand "
            f"formula ({verdict_text(hand['met'])})")
        return
    if row["simulated_met"] == hand["met"]:
        return
    lacks = []
    t1, t2 = float(result["rope_tension_car_N"][i0]), float(result["rope_tension_cw_N"][i0])
    t_slip = t1 / hand["available_ratio"]
    if t2 > t_slip:
        # The ropes hold until the counterweight side has unloaded to T1/e^(f·α); the rope
        # paid out meanwhile is its stretch relief, ΔT·(i·L)/(E·A), the car's i times less.
        lift = (t2 - t_slip) * float(result["rope_length_cw_m"][i0]) / p.rope.axial_stiffness_N
        lacks.append(f"the counterweight rope's stretch: the ropes hold until its tension "
                     f"at the sheave falls from {1e-3 * t2:.2f} kN to T1/e^(f·α) = "
                     f"{1e-3 * t_slip:.2f} kN, the drive lifting the car by ≈ ΔT·L/(E·A) = "
                     f"{1e3 * lift:.1f} mm")
    v = float(result["car_speed_m_s"][i0])
    if v > 0.0:
        lacks.append(f"the car coasting up v²/(2g) = {1e3 * v * v / (2.0 * g):.1f} mm")
    td = result.columns.get("tie_down_force_N")
    if td is not None and float(np.max(td[i0:])) > 0.0:
        lacks.append(f"the tie-down holding the compensation loop with up to "
                     f"{1e-3 * float(np.max(td[i0:])):.1f} kN, pulling the car down")
    what = "; ".join(lacks) if lacks else "the rope and car dynamics after the rest"
    row["verdict_reason"] += (f" — the hand formula says {verdict_text(hand['met'])}; "
                              f"physics the hand formula lacks: {what}")


def judge(result: RunResult, hand: dict[str, Any], sf: ScenarioFile) -> dict[str, Any]:
    """The simulated verdict and the table row of one traction test (see the module text)."""
    tt = sf.traction_test
    tol = float(tt.get("tolerance_m", 1e-3))
    t = result.time_s
    slip = result["rope_slip_m"] if "rope_slip_m" in result.columns else np.zeros_like(t)
    x = result["car_position_m"]
    tc, tw = result["rope_tension_car_N"], result["rope_tension_cw_N"]
    buf = result.columns.get("counterweight_buffer_force_N")
    row: dict[str, Any] = {
        "test": hand["name"], "scenario": sf.name, "model": result.model,
        "rope": result.solver.get("rope", "lumped"), "check": hand["name"],
        "must": hand["must"], "friction_coefficient": hand["friction_coefficient"],
        "hand_ratio": hand["ratio"], "hand_available_ratio": hand["available_ratio"],
        "hand_met": hand["met"], "peak_tension_car_N": float(np.max(tc)),
        "peak_tension_cw_N": float(np.max(tw)),
        "min_tension_N": float(min(np.min(tc), np.min(tw))),
        "slack": bool(min(np.min(tc), np.min(tw)) <= 0.0),
        "counterweight_buffer_peak_force_N": float(np.max(buf)) if buf is not None else None,
        "wall_time_s": result.wall_time_s,
        "stopping_distance_m": None, "stopping_time_s": None, "mean_decel_m_s2": None,
        "peak_decel_m_s2": None, "car_lift_m": None, "car_movement_after_brake_m": None,
        "sheave_decel_m_s2": None,
    }
    if hand["must"] == "hold":
        t0 = _decisive_time(sf)
        if t0 is None:
            raise ParameterError(f"{sf.source}: traction_test.check = {hand['name']!r}: "
                                 "expected an emergency_stop or power_loss event")
        i0 = int(np.searchsorted(t, t0))
        s_win = slip[i0:]
        row["slip_distance_m"] = float(np.max(np.abs(s_win - s_win[0])))
        held = row["slip_distance_m"] <= tol
        reasons = [] if held else [f"ropes slipped {1e3 * row['slip_distance_m']:.1f} mm "
                                   f"(> {1e3 * tol:g} mm)"]
        met = held
        if hand["name"] == "car loading":
            # The brake must hold the car, not only the ropes the sheave: from the instant the
            # brake has its full torque, the car moves no more than the tolerance.
            b = result.scenario.params.brake
            t_full = t0 + (b.delay_s + b.rise_time_s if b is not None else 0.0)
            i1 = min(int(np.searchsorted(t, t_full)), t.size - 1)
            row["car_movement_after_brake_m"] = move = float(np.max(np.abs(x[i1:] - x[i1])))
            if move > tol:
                met = False
                reasons.append(f"the car moved {1e3 * move:.1f} mm after the brake reached "
                               f"full torque (> {1e3 * tol:g} mm): the brake did not hold")
        if hand["name"].startswith("emergency braking"):
            # The stop as the run's summary measures it (plant.result.events_summary): the
            # decisive event's entry.
            stop = next(e for e in (result.readouts.events or {"events": []})["events"]
                        if e["kind"] in _STOP_EVENTS and e["time_s"] == t0)
            for key in ("stopping_distance_m", "stopping_time_s", "mean_decel_m_s2",
                        "peak_decel_m_s2"):
                row[key] = stop.get(key)
            # What the hand formula lacks: the brake decelerates the sheave as its torque
            # dictates, not at the formula's design deceleration a.
            row["sheave_decel_m_s2"] = a_rim = _sheave_deceleration(result, t0)
            a_hand = result.scenario.params.traction.emergency_deceleration_m_s2
            if not held and a_rim is not None and a_rim > a_hand:
                reasons.append(f"the brake decelerates the sheave at {a_rim:.2f} m/s² (at the "
                               f"car) where the hand formula assumes a = {a_hand:g} m/s²: "
                               "physics the hand formula lacks")
            if not stop.get("stopped"):
                met = False
                reasons.append("the car did not stop within the run")
            else:
                if row["mean_decel_m_s2"] < MIN_EMERGENCY_DECEL_M_S2:
                    met = False
                    reasons.append(f"mean deceleration {row['mean_decel_m_s2']:.2f} m/s² < "
                                   f"{MIN_EMERGENCY_DECEL_M_S2:g}")
                if row["peak_decel_m_s2"] > MAX_DECEL_M_S2:
                    met = False
                    reasons.append(f"peak deceleration {row['peak_decel_m_s2']:.2f} m/s² > "
                                   f"{MAX_DECEL_M_S2:g} (1 gn)")
        row["simulated_met"] = bool(met)
        row["verdict_reason"] = "; ".join(reasons) or "ropes held" + (
            ", car stopped within the deceleration limits" if "braking" in hand["name"] else "")
    else:  # must slip: car stalled
        if buf is None:
            raise ParameterError(f"{sf.source}: traction_test.check = {hand['name']!r}: the "
                                 "run has no counterweight buffer force (machine [buffers])")
        # At rest on its buffer: the first sample after the buffer contact at which the
        # counterweight has stopped (the buffer has absorbed the impact).
        touch = np.flatnonzero(buf > 0.0)
        vw = result["counterweight_speed_m_s"]
        on = (touch[0] + np.flatnonzero(np.abs(vw[touch[0]:]) <= REST_SPEED_M_S)
              if touch.size else touch)
        if on.size == 0:
            row.update(simulated_met=False, slip_distance_m=float(np.max(np.abs(slip))),
                       verdict_reason="the counterweight never came to rest on its buffer "
                                      "(extend the upward trip)")
        else:
            i0 = int(on[0])
            lift = float(np.max(x[i0:]) - x[i0])
            row["car_lift_m"] = lift
            row["slip_distance_m"] = slip_d = float(np.max(np.abs(slip[i0:] - slip[i0])))
            lifted, slipped = lift > tol, slip_d > tol
            row["simulated_met"] = bool(not lifted and slipped)
            if not lifted and slipped:
                row["verdict_reason"] = (f"car not lifted ({1e3 * lift:.1f} mm ≤ {1e3 * tol:g} "
                                         f"mm), ropes slipped {1e3 * slip_d:.0f} mm")
            elif lifted:
                row["verdict_reason"] = (f"car lifted {1e3 * lift:.1f} mm after the "
                                         f"counterweight rested on its buffer (> "
                                         f"{1e3 * tol:g} mm)")
            else:
                row["verdict_reason"] = (f"neither lifted ({1e3 * lift:.1f} mm) nor slipped "
                                         f"({1e3 * slip_d:.1f} mm): the drive did not turn on "
                                         "against the resting counterweight")
            stalled_condition(result, hand, row, i0)
    t_rest = _rest_time(result) if row["rope"] == "lumped" else None
    if t_rest is not None and hand["must"] == "hold" and row["simulated_met"] is False:
        # Ropes that slid beyond the tolerance before any body came to rest on its buffer
        # failed while the lumped ropes were valid: that verdict stands.
        t0 = _decisive_time(sf)
        i0 = int(np.searchsorted(t, t0)) if t0 is not None else 0
        i1 = max(int(np.searchsorted(t, t_rest)), i0 + 1)
        early = float(np.max(np.abs(slip[i0:i1] - slip[i0])))
        if early > tol:
            row["verdict_reason"] += (f" (the ropes had slipped {1e3 * early:.1f} mm before "
                                      f"a body came to rest on its buffer at {t_rest:.2f} s)")
            t_rest = None
    if t_rest is not None:
        # The rope mass lumped on a body resting on its buffer rests there too, so the
        # simulated tension at the sheave lacks the hanging rope's weight: the verdict cannot
        # be trusted either way.
        row["verdict_reason"] = (
            f"not evaluable with lumped ropes: the rope mass lumped on a body resting on its "
            f"buffer rests there too, so the tension at the sheave lacks the hanging rope's "
            f"weight (simulated: {row['verdict_reason']}); run with distributed ropes, or "
            f"use the hand formula ({verdict_text(hand['met'])})")
        row["simulated_met"] = None
    row["simulated_verdict"] = verdict_text(row["simulated_met"])
    return {k: row.get(k) for k in TABLE_COLUMNS}


#: The run kept for a test whose car left the shaft ends this long before it did, s.
OVERRUN_MARGIN_S = 0.1


def _run_until(sf: ScenarioFile, params: HoistParams, model: str, rope: str,
               segments: int | None, t_fail_s: float | None) -> RunResult | None:
    """The test's run up to :data:`OVERRUN_MARGIN_S` before the car left the shaft (on the
    sample grid), or None if that instant is unknown or too early to keep anything."""
    from hoisttwin.plant.simulate import simulate

    if t_fail_s is None:
        return None
    dt = 0.005  # the scenarios' sample interval (a multiple of every backend's step)
    duration = math.floor((t_fail_s - OVERRUN_MARGIN_S) / dt) * dt
    if duration < 10 * dt:
        return None
    sc = build_scenario(sf, params=params, overrides={}, coupling="slip",
                        duration_s=round(duration, 6))
    return simulate(sc, model, rope=rope, rope_segments=segments)


def _rest_time(result: RunResult) -> float | None:
    """The first time the car or the counterweight is at rest on its buffer (compressed,
    speed below :data:`REST_SPEED_M_S`), s; None if neither ever is."""
    first = None
    t = result.time_s
    for force, speed in (("car_buffer_force_N", "car_speed_m_s"),
                         ("counterweight_buffer_force_N", "counterweight_speed_m_s")):
        f = result.columns.get(force)
        if f is None:
            continue
        k = np.nonzero((np.asarray(f) > 0.0)
                       & (np.abs(np.asarray(result[speed])) <= REST_SPEED_M_S))[0]
        if k.size and (first is None or t[k[0]] < first):
            first = float(t[k[0]])
    return first


def _rests_on_a_buffer(result: RunResult) -> bool:
    """True if the car or the counterweight comes to rest on its buffer (compressed, speed
    below :data:`REST_SPEED_M_S`) at some sample of the run."""
    return _rest_time(result) is not None


def _overrun_row(sf: ScenarioFile, hand: dict[str, Any], model: str, rope: str, why: str
                 ) -> dict[str, Any]:
    row = {k: None for k in TABLE_COLUMNS}
    row.update(test=hand["name"], scenario=sf.name, model=model, rope=rope, check=hand["name"],
               must=hand["must"], friction_coefficient=hand["friction_coefficient"],
               hand_ratio=hand["ratio"], hand_available_ratio=hand["available_ratio"],
               hand_met=hand["met"], simulated_met=False, simulated_verdict="NOT met",
               verdict_reason=f"the car left the shaft beyond a buffer's stroke ({why})")
    return row


#: The travel the shipped emergency-braking scenarios are written for (the thesis machine), m.
_SCENARIO_TRAVEL_M = 49.7


def adapt_to_machine(sf: ScenarioFile, params: HoistParams) -> tuple[ScenarioFile, str]:
    """An emergency-braking test written for the thesis machine, as it applies to another.

    The shipped emergency-braking scenarios run the car over the thesis' whole travel
    (49.7 m) and stop it at 8.5 s, 0.28 s before the reference decelerates, so that the stop
    starts at rated speed close to the far terminal landing (the hand formula's position).
    On a machine with another travel or other motion limits the trip becomes its whole
    travel and the stop the same 0.28 s before its reference decelerates; the run lasts as
    long after the stop as the file's does. Any other scenario is returned as it is.

    Returns
    -------
    tuple
        The scenario to run and a note of what was adapted ('' if nothing).
    """
    import dataclasses

    from hoisttwin.plant.trajectory import MotionLimits, trip_sequence

    check = sf.traction_test.get("check", "")
    if check == "car stalled":
        return _adapt_stalled(sf, params)
    if not check.startswith("emergency braking") or len(sf.trips) != 1 or \
            abs(abs(sf.trips[0].get("distance_m", 0.0)) - _SCENARIO_TRAVEL_M) > 1e-9:
        return sf, ""
    stops = [e for e in sf.events if e.get("kind") in _STOP_EVENTS]
    if len(stops) != 1:
        return sf, ""
    trip = sf.trips[0]
    sign = 1.0 if trip["distance_m"] > 0 else -1.0

    def decel_start(distance: float, limits: MotionLimits) -> float:
        ref = trip_sequence(((trip["start_s"], distance),), limits=limits)
        t = np.linspace(trip["start_s"], ref.trips[0].end_s, 200_001)
        v = np.abs(np.asarray(ref.sample(t)["speed_m_s"]))
        return float(t[np.nonzero(v >= v.max() * (1.0 - 1e-9))[0][-1]])

    from hoisttwin.params import thesis_params

    lead = decel_start(sign * _SCENARIO_TRAVEL_M, thesis_params().profile) - \
        stops[0]["time_s"]
    travel = params.rope.travel_m
    # On the output grid (5 ms): the MuJoCo twin's step divides it, the run's length must be a
    # whole number of steps.
    grid = DEFAULT_SAMPLE_INTERVAL_S
    t_event = round((decel_start(sign * travel, params.profile) - lead) / grid) * grid
    if abs(travel - _SCENARIO_TRAVEL_M) < 1e-9 and abs(t_event - stops[0]["time_s"]) < 1e-6:
        return sf, ""
    # Long enough for the slowest stop the test accepts (MIN_EMERGENCY_DECEL_M_S2).
    after = max(float(sf.settings["duration_s"]) - stops[0]["time_s"],
                params.profile.speed_max_m_s / MIN_EMERGENCY_DECEL_M_S2 + 1.0)
    trips = [{**trip, "distance_m": sign * travel}]
    events = [{**e, "time_s": t_event} if e is stops[0] else e for e in sf.events]
    settings = {**sf.settings, "duration_s": math.ceil((t_event + after) / grid) * grid}
    note = (f"adapted to this machine: trip over its {travel:g} m travel, "
            f"{stops[0]['kind']} at {t_event:.2f} s ({lead:.2f} s before the reference "
            f"decelerates, as the file's {stops[0]['time_s']:g} s on the thesis machine)")
    return dataclasses.replace(sf, trips=trips, events=events, settings=settings), note


#: How far a car-stalled trip drives on beyond a hydraulic counterweight buffer's solid
#: stop, m (rope travel): the drive keeps turning "up" after the counterweight rests there.
STALLED_BEYOND_SOLID_M = 0.1
#: Time a car-stalled run lasts after its trip's reference has ended, s.
_STALLED_SETTLE_S = 3.0


def _adapt_stalled(sf: ScenarioFile, params: HoistParams) -> tuple[ScenarioFile, str]:
    """The car-stalled trip up, as far as the counterweight needs to rest on its buffer.

    Linear buffers: within the runby and 90 % of the stroke (the buffer carries the
    counterweight's weight well before, and a linear buffer has no solid stop beyond it).
    Hydraulic buffers carry the weight only at the end of their stroke — the orifice law
    resists motion and the weak return spring holds a fraction of it — so the trip runs the
    runby and the whole stroke (as far as a scenario's reference may go), the run lasting
    :data:`_STALLED_SETTLE_S` after the reference has ended; :func:`_beyond_the_stop` then
    drives on beyond the solid stop."""
    import dataclasses

    from hoisttwin.plant.trajectory import trip_sequence

    b = params.buffers
    if b is None or len(sf.trips) != 1 or "distance_m" not in sf.trips[0]:
        return sf, ""
    d = sf.trips[0]["distance_m"]
    if b.type == "hydraulic":
        reach = b.counterweight_runby_m + b.counterweight_stroke_m
        why = (f"the counterweight buffer's runby, its whole stroke and "
               f"{STALLED_BEYOND_SOLID_M:g} m beyond: a hydraulic buffer carries the weight "
               "at its solid stop only")
    else:
        reach = b.counterweight_runby_m + 0.9 * b.counterweight_stroke_m
        if d <= reach:
            return sf, ""
        why = "the counterweight buffer's runby and 90 % of its stroke"
    beyond = STALLED_BEYOND_SOLID_M if b.type == "hydraulic" else 0.0
    trips = [{**sf.trips[0], "distance_m": reach}]
    ref = trip_sequence(((trips[0]["start_s"], reach + beyond),),
                        limits=params.replace(dict(sf.overrides)).profile)
    grid = DEFAULT_SAMPLE_INTERVAL_S
    duration = max(float(sf.settings["duration_s"]),
                   math.ceil((ref.trips[0].end_s + _STALLED_SETTLE_S) / grid) * grid)
    note = (f"adapted to this machine: trip up {reach + beyond:.3f} m instead of {d:g} m "
            f"({why})")
    return dataclasses.replace(sf, trips=trips,
                               settings={**sf.settings, "duration_s": duration}), note


def _beyond_the_stop(scenario: Any) -> Any:
    """The car-stalled run on hydraulic buffers: its trip :data:`STALLED_BEYOND_SOLID_M`
    beyond the counterweight buffer's solid stop, where the drive must turn on against the
    resting counterweight. (A scenario file's reference may not pass the stroke; the shaft
    guard still watches the car — runby, stroke and the overtravel beyond — so a car the
    ropes haul up ends the run as the car leaving the shaft, a verdict of not met.)"""
    import dataclasses

    b = scenario.params.buffers
    if b is None or b.type != "hydraulic" or not scenario.trips or len(scenario.trips) != 1:
        return scenario
    (start, d), = scenario.trips
    return dataclasses.replace(scenario, trips=((start, d + STALLED_BEYOND_SOLID_M),))


def run_traction_tests(params: HoistParams | str | None = None, *, model: str = "analytic",
                       overrides: dict[str, Any] | None = None,
                       names: tuple[str, ...] | None = None,
                       progress: Any = None, rope: str | None = None) -> TractionTestReport:
    """Run every shipped traction-test scenario (or ``names``) on one machine.

    Parameters
    ----------
    params : HoistParams or path, optional
        The machine; each scenario's own ``machine`` by default.
    model : {"analytic", "mujoco"}
        Backend.
    overrides : dict, optional
        Dotted machine-file keys applied before μ is set for each condition.
    names : tuple of str, optional
        Scenario names; all of :func:`traction_test_scenarios` by default.
    progress : callable, optional
        ``progress(i, n, name)`` before each test.
    rope : {"lumped", "segments"}, optional
        Rope model for every test; by default the car-stalled test runs on distributed
        ropes (:data:`STALLED_SEGMENTS` links) and the others on lumped ropes, rerun on
        distributed ropes when a body comes to rest on its buffer before their verdict is
        decided (lumped ropes cannot judge that, :func:`judge`). Tests on
        distributed ropes run on the analytic model whatever ``model`` says (the reference;
        the segmented MuJoCo twin agrees with it at its slip step, 0.8 mm of a 0.49 m lift
        on the thesis machine, in twice the wall time, docs/segmented_held_car.md); the
        row's ``model`` names the one that ran.
    """
    from hoisttwin.params import load_params
    from hoisttwin.plant.simulate import simulate

    names = names or traction_test_scenarios()
    tests = []
    machine = "per scenario"
    for i, name in enumerate(names):
        if progress is not None:
            progress(i, len(names), name)
        sf = load_scenario_file(name)
        base = params if params is not None else sf.machine
        p = base if isinstance(base, HoistParams) else (
            load_params(base) if base is not None else None)
        if p is None:
            from hoisttwin.params import thesis_params

            p = thesis_params()
        p = p.replace(dict(sf.overrides)).replace(overrides or {})
        sf, adapted = adapt_to_machine(sf, p)
        machine = p.source if params is not None else machine
        checks = {c["name"]: c for c in en81_50_checks(p)}
        check = sf.traction_test.get("check")
        if check not in checks:
            raise ParameterError(f"{sf.source}: traction_test.check = {check!r}: expected one "
                                 f"of {', '.join(checks)}")
        hand = checks[check]
        mu = {}
        if sf.traction_test.get("friction", "en81-50") == "en81-50":
            mu = {"traction.friction_coefficient": hand["friction_coefficient"]}
        scenario = build_scenario(sf, params=p.replace(mu), overrides={}, coupling="slip")
        if check == "car stalled":
            scenario = _beyond_the_stop(scenario)
        # The analytic N-link ropes model the whole hoistway (roping, compensation, cable,
        # tie-down, deflector): the car-stalled test runs on them on every machine.
        test_rope = rope or ("segments" if hand["must"] == "slip" else "lumped")
        segments = STALLED_SEGMENTS if test_rope == "segments" else None
        # The distributed-rope rows are the analytic model's (the row's model column says
        # which): the reference, and twice as fast as the segmented MuJoCo twin, which needs
        # the slip step there (plant.segmented.slip_step_limit, docs/segmented_held_car.md).
        test_model = "analytic" if test_rope == "segments" else model
        try:
            result = simulate(scenario, test_model, rope=test_rope, rope_segments=segments)
        except ShaftLimitError as exc:
            # The car ran beyond a buffer's stroke: a physical outcome of this test (the
            # traction did not stop it), reported as not met, not as a failed simulation.
            # The run up to shortly before that instant is kept, so that the verdict has its
            # run folder and figure like every other.
            row = _overrun_row(sf, hand, test_model, test_rope, str(exc))
            result = _run_until(sf, p.replace(mu), test_model, test_rope, segments, exc.t_s)
            if result is not None:
                judged = judge(result, hand, sf)
                row.update({k: judged[k] for k in (
                    "slip_distance_m", "peak_tension_car_N", "peak_tension_cw_N",
                    "min_tension_N", "slack", "counterweight_buffer_peak_force_N",
                    "wall_time_s")})
            row["adapted_to_machine"] = adapted
            tests.append(TractionTestResult(sf.name, sf, result, hand, row))
            continue
        row = judge(result, hand, sf)
        if rope is None and test_rope == "lumped" and row["simulated_met"] is None:
            # A body came to rest on its buffer while the lumped ropes' verdict still
            # mattered: the distributed ropes (analytic) give the verdict instead.
            try:
                result = simulate(scenario, "analytic", rope="segments",
                                  rope_segments=STALLED_SEGMENTS)
            except ShaftLimitError as exc:
                row = _overrun_row(sf, hand, "analytic", "segments", str(exc))
                result = _run_until(sf, p.replace(mu), "analytic", "segments",
                                    STALLED_SEGMENTS, exc.t_s)
            else:
                row = judge(result, hand, sf)
        row["adapted_to_machine"] = adapted
        tests.append(TractionTestResult(sf.name, sf, result, hand, row))
    return TractionTestReport(machine=machine, model=model, tests=tests)
