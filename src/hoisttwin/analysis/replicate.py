"""Thesis replication report: every numeric claim about the thesis' simulation, side by side.

:func:`replication_runs` runs the thesis set-up (zero start, balance-torque error
−r·g·ρ·A·L_tot, docs/model.md §6) and the consistent model (equilibrium start, no error) and
evaluates the claims; :func:`hoisttwin.viz.replication.write_replication` (``hoisttwin
replicate --out DIR``) writes ``replication.md``, ``replication.json`` and the figures.
``make run`` also copies the Markdown to ``docs/replication.md``.

It replicates the thesis' *simulation*, not the machine: the thesis' measured errors were
0.10–0.15 (m, rad), its simulated ones and ours ≈ 4 mm. Claims are grouped by what they
test (:data:`GROUPS`): the four that follow from the fitted balance-torque error are one piece
of evidence, and only the car-position error extremes of Section 3 test that error
independently. The zero-start transient, which does not match, is tested against the
unstated details of the thesis' zero start (:func:`start_transient_variants`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.ndimage import uniform_filter1d

from hoisttwin.logs import progress_logger
from hoisttwin.params import HoistParams, thesis_params
from hoisttwin.plant.controller import thesis_balance_torque_error_N_m
from hoisttwin.plant.result import RunResult
from hoisttwin.plant.ropes import RopeModel
from hoisttwin.plant.scenario import build_case
from hoisttwin.plant.simulate import simulate

__all__ = ["Claim", "GROUPS", "replication_runs", "start_transient_variants",
           "FIG8_AMPLITUDE_RAD_S", "FIG8_LEFT_AFTER_15_S"]

#: Evidence groups, in report order: key -> (heading, what the group tests). A group whose
#: claims follow from one fitted number is one piece of evidence however many rows it has.
GROUPS: dict[str, tuple[str, str]] = {
    "fitted": (
        "A. The fitted balance-torque error (one piece of evidence)",
        "−1194.7 N·m makes the speed loop creep at ε = 1194.7/Km = 1.19e-4 rad/s; it is fitted "
        "to the Fig. 8 creep (and equals r·g·ρ·A·L_tot, docs/model.md §6). These rows are that "
        "one number counted four times: the Fig. 8 angle is ε·50 s, the Fig. 9c angle error the "
        "same creep during the trips, the Fig. 11c standstill error ε itself. They confirm the "
        "arithmetic, not the model."),
    "fitted_lag": (
        "B. Fitted creep combined with the acceleration lag",
        "Mean speed errors over the acceleration phases: the creep (group A) plus or minus the "
        "speed loop's lag behind the acceleration, which the model computes. Half independent."),
    "independent": (
        "C. Independent tests of the fitted error: Section 3 car-position error",
        "The car-position error is rope stretch (Table 1, no fit), lag and the creep "
        "integrated over the run: its extremes test the fitted error against quantities it was "
        "not fitted to."),
    "transient": (
        "D. Zero-start transient (not reproduced; tested below)",
        "Depends on the thesis' zero initial state and on what Fig. 8b plots; see the "
        "start-transient test."),
    "reference": ("E. Reference trajectory (Table 2)",
                  "The S-curve from the Table 2 limits; no model involved."),
    "ropes": ("F. Rope model (Table 1)", "Hand calculations from Table 1; no simulation."),
    "fig23": ("G. Fig. 23 averages (read off the thesis' plots)",
              "Depend on which torque the thesis plotted (docs/virtual_sensors.md §3)."),
}


@dataclass
class Claim:
    """One numeric statement of the thesis and ours, in one evidence group of :data:`GROUPS`."""

    where: str
    what: str
    thesis: float
    ours: float
    unit: str
    note: str = ""
    group: str = "reference"

    @property
    def deviation(self) -> float:
        """Relative deviation |ours − thesis| / |thesis|."""
        return abs(self.ours - self.thesis) / abs(self.thesis) if self.thesis else math.nan


def _mask(t: np.ndarray, a: float, b: float) -> np.ndarray:
    return (t >= a) & (t < b)


def _claims(runs: dict[str, RunResult], params: HoistParams, err: float) -> list[Claim]:
    c: list[Claim] = []
    fig8 = runs["fig8_thesis"]
    t = fig8.time_s
    w = fig8["rotor_speed_rad_s"]
    steady = float(np.mean(w[t > 20]))
    c += [
        Claim("Fig. 8", "rotor angle after 50 s (zero reference)", -6e-3,
              float(fig8["rotor_angle_rad"][-1]), "rad", "= creep × 50 s", "fitted"),
        Claim("Fig. 8", "steady rotor speed error", 1.2e-4, abs(steady), "rad/s",
              "magnitude; ours creeps backwards (car down), as the thesis' angle. The number "
              "the balance-torque error is fitted to", "fitted"),
        Claim("Fig. 8", "initial speed oscillation amplitude", 2.7e-3,
              float(np.max(np.abs(w[t < 1.0] - steady))), "rad/s",
              "absolute rotor speed from the all-zero state. No variant of the unstated zero "
              "start reproduces 2.7e-3 (start-transient test below): pre-loading any state "
              "lowers it, the speed relative to the stator is 1.4× too large. Not resolved",
              "transient"),
        Claim("Fig. 8", "oscillation left after 15 s, fraction of the initial", 0.05,
              float(np.ptp(w[_mask(t, 14, 15)]) / np.ptp(w[t < 1.0])), "1",
              "thesis: 'decays almost completely during the first 15 seconds', read as ≤ 5 %. "
              "Ours keeps 13 %: its counterweight-rope mode (7.5 Hz, ζ ≈ 0.003, decay time "
              "≈ 7 s) carries most of it. Doubling the rope damping gives 3 % but not the "
              "amplitude (test below). Not resolved", "transient"),
    ]
    r1 = runs["case1_thesis"]
    t = r1.time_s
    kf = r1.summary()["key_figures"]["trips"]
    e = r1["car_position_error_m"]
    start = e[t < 2.0]
    c += [
        Claim("3.1 / Fig. 10c", "car-position error: initial oscillation centre", -2.4e-4,
              float(np.mean(start)), "m", "the car-side static stretch the zero start has to "
              "build up (0.21 mm) plus the first creep", "transient"),
        Claim("3.1 / Fig. 10c", "car-position error: initial oscillation amplitude", 1.7e-4,
              float(np.ptp(start) / 2), "m",
              "zero-start transient: depends on the thesis' zero initial state (start-transient "
              "test below); its centre matches", "transient"),
        Claim("3.1 / Fig. 10c", "car-position error, first-trip minimum", -4.0e-3,
              kf[0]["car_position_error_m"]["min"], "m", "", "independent"),
        Claim("3.1 / Fig. 10c", "car-position error, second-trip (global) minimum", -4.2e-3,
              kf[1]["car_position_error_m"]["min"], "m", "", "independent"),
        Claim("3.1 / Fig. 10c", "car-position error at the end of the second trip", -1.1e-3,
              kf[1]["car_position_error_at_stop_m"], "m", "", "independent"),
        Claim("3.1 / Fig. 9c", "rotor-angle error at the end of the run", -6e-3,
              float(r1["rotor_angle_error_rad"][-1]), "rad",
              "thesis: 'maximum of 6e-3 radians after the simulation is complete'; = creep "
              "× 50 s, as Fig. 8", "fitted"),
    ]
    ew = r1["rotor_speed_error_rad_s"]
    trips = r1.scenario.reference.trips
    acc_pos = _mask(t, trips[0].start_s, trips[0].start_s + 6.54) | _mask(
        t, trips[1].decel_start_s, trips[1].end_s)
    acc_neg = _mask(t, trips[0].decel_start_s, trips[0].end_s) | _mask(
        t, trips[1].start_s, trips[1].start_s + 6.54)
    still = (r1["car_speed_ref_m_s"] == 0) & (t > 2.0)
    # The thesis names these "positive" (1.75 s, 32 s) and "negative" (10 s, 23.75 s)
    # acceleration phases; they are matched here by their start times.
    c += [
        Claim("3.1 / Fig. 11c", "mean speed error, phases starting at 1.75 and 32 s", 1.9e-5,
              abs(float(np.mean(ew[acc_pos]))), "rad/s",
              "magnitude of the mean; in these phases the creep (−1.2e-4) and the "
              "acceleration lag (+1.1e-4) nearly cancel, so a 1 % change in either moves the "
              "mean by ~10 %: a difference of two nearly equal numbers", "fitted_lag"),
        Claim("3.1 / Fig. 11c", "mean speed error, phases starting at 10 and 23.75 s", 2.2e-4,
              abs(float(np.mean(ew[acc_neg]))), "rad/s", "magnitude of the mean: creep + lag",
              "fitted_lag"),
        Claim("3.1 / Fig. 11c", "mean speed error at standstill", 1.2e-4,
              abs(float(np.mean(ew[still]))), "rad/s", "magnitude of the mean: the creep",
              "fitted"),
    ]
    c += [
        Claim("3.1", "first trip: deceleration starts", 10.0, trips[0].decel_start_s, "s"),
        Claim("3.1", "second trip: deceleration starts", 32.0, trips[1].decel_start_s, "s"),
        Claim("3.1", "first trip ends", 16.5, trips[0].end_s, "s"),
        Claim("3.1", "second trip ends", 38.5, trips[1].end_s, "s"),
        Claim("3.1 / Fig. 9a", "rotor reference at the bottom", -248.5,
              float(np.min(r1["rotor_angle_ref_rad"])), "rad"),
        Claim("3.1 / Fig. 11a", "rotor speed reference", 30.0,
              float(np.max(np.abs(r1["rotor_speed_ref_rad_s"]))), "rad/s"),
    ]
    ropes = RopeModel(params, 0.0)
    g = params.environment.gravity_m_s2
    kt, _, _, _, m2t, _ = ropes.at(0.0)
    kb, _, _, _, m2b, _ = ropes.at(-params.rope.travel_m)
    c += [
        Claim("Fig. 22a", "car-position error due to the ropes, top", 0.21e-3, m2t * g / kt, "m",
              group="ropes"),
        Claim("Fig. 22a", "car-position error due to the ropes, bottom", 3.3e-3, m2b * g / kb,
              "m", group="ropes"),
        Claim("Fig. 22b", "car-side rope stiffness, top", 6.6e7, kt, "N/m", group="ropes"),
        Claim("Fig. 22b", "car-side rope stiffness, bottom", 6.0e6, kb, "N/m", group="ropes"),
    ]
    # Fig. 23: "average" values — a 0.5 s moving mean removes the rope oscillations.
    win = int(round(0.5 / r1.scenario.sample_interval_s))
    m = t > 2.0
    k2 = params.machine.support_rotational_stiffness_N_m_per_rad
    torque = uniform_filter1d(r1["motor_torque_Nm"], win)[m]
    stator = uniform_filter1d(r1["stator_angle_rad"], win)[m]
    note = (f"the thesis plots its controller's torque M + M_bal without the {-err:.0f} N·m "
            f"mismatch; ours with it subtracted (the physical torque is "
            f"{torque.min():.0f} … {torque.max():.0f} N·m)")
    c += [
        Claim("Fig. 23a", "average torque on the rotor, minimum", -2.5e3,
              float(torque.min() - err), "N·m",
              note + "; the minimum occurs in the first, still-oscillating trip, where a 0.5 s "
              "mean and a read-off plot differ most", "fig23"),
        Claim("Fig. 23a", "average torque on the rotor, maximum", 2.1e3,
              float(torque.max() - err), "N·m", note, "fig23"),
        Claim("Fig. 23b", "average stator rotation, minimum", -2.0e-5,
              float(-(torque.max() - err) / k2),
              "rad", "stator angle = −torque/k2 at these frequencies; same offset as Fig. 23a "
              f"(ours, physical: {stator.min():.2e} … {stator.max():.2e} rad)", "fig23"),
        Claim("Fig. 23b", "average stator rotation, maximum", 2.4e-5,
              float(-(torque.min() - err) / k2),
              "rad", "follows from the torque minimum above through −torque/k2; the thesis' "
              "'average' values are read off its plots", "fig23"),
    ]
    return c


#: Fig. 8b as the thesis describes it: initial rotor-speed oscillation amplitude (rad/s) and
#: the fraction left after 15 s ("decays almost completely", read as 5 %).
FIG8_AMPLITUDE_RAD_S = 2.7e-3
FIG8_LEFT_AFTER_15_S = 0.05


def _fig8_metrics(t: np.ndarray, w: np.ndarray) -> tuple[float, float]:
    """Initial amplitude about the steady creep (first second) and the fraction left at 14–15 s."""
    steady = float(np.mean(w[t > 20.0]))
    first = t < 1.0
    return (float(np.max(np.abs(w[first] - steady))),
            float(np.ptp(w[_mask(t, 14.0, 15.0)]) / np.ptp(w[first])))


def start_transient_variants(params: HoistParams | None = None, *, duration_s: float = 50.0,
                             progress: bool = False) -> list[dict[str, Any]]:
    """Test the explanation of the Fig. 8 start transient against the thesis' unstated details.

    The thesis starts its integrators at zero but does not say what that means for each
    state, nor whether Fig. 8b's rotor speed is absolute or relative to the stator (the
    machine's encoder sits between the two). Each variant below starts the static-profile
    run (0 kg, balance-torque error −r·g·ρ·A·L_tot, analytic model) from the all-zero state
    with one detail changed, and reports Fig. 8b's two numbers: the initial speed amplitude
    about the steady creep (thesis 2.7e-3 rad/s) and the fraction of the oscillation left
    after 15 s (thesis ≈ 5 %).

    Variants: all zero (ours); stator pre-loaded (q1, q2 at their static values); car-side,
    counterweight-side or both ropes pre-stretched; motor torque starting at −M_bal; rope
    damping doubled (c = 2e-4·k, as if computed from the 2·E·A/L of Table 1's formula); and
    the speed relative to the stator, q̇3 − q̇2, from the all-zero state. The last is larger
    than the absolute speed because the stator follows the oscillating motor torque
    (Km·Δω, quasi-statically q2 ≈ −(M + M_bal)/k2), so q̇2 ≈ Km·ω·Δω/k2 ≈ 4.7·Δω at the
    7.5 Hz counterweight-rope mode.

    Parameters
    ----------
    params : HoistParams, optional
        The machine (thesis machine by default).
    duration_s : float
        Simulated time of each variant, s (≥ 21 s: the creep is taken after 20 s).
    progress : bool
        Progress lines on stderr.

    Returns
    -------
    list of dict
        Per variant: ``name``, ``detail`` (what changed), ``speed`` ("absolute" or
        "relative to the stator"), ``amplitude_rad_s``, ``left_after_15_s`` (–),
        ``amplitude_deviation`` (relative to 2.7e-3) and ``reproduces`` (bool: amplitude
        within 10 % and left ≤ 5 %).
    """
    from hoisttwin.plant.analytic import STATE_INDEX, AnalyticModel, integrate
    from hoisttwin.plant.sampling import sample_times

    p = params or thesis_params()
    g = p.environment.gravity_m_s2
    idx = STATE_INDEX

    def stator(m: Any, x0: np.ndarray) -> None:
        _, _, _, _, m2, m3 = m.ropes.at(0.0)
        x0[idx["q1"]] = -(m2 + m3) * g / m.k1
        x0[idx["q2"]] = -m.loop.balance_torque(m2, m3) / m.k2

    def car_rope(m: Any, x0: np.ndarray) -> None:
        k3, _, _, _, m2, _ = m.ropes.at(0.0)
        x0[idx["q4"]] = -m2 * g / k3

    def cw_rope(m: Any, x0: np.ndarray) -> None:
        _, k4, _, _, _, m3 = m.ropes.at(0.0)
        x0[idx["q5"]] = m3 * g / k4

    def both_ropes(m: Any, x0: np.ndarray) -> None:
        car_rope(m, x0)
        cw_rope(m, x0)

    def torque(m: Any, x0: np.ndarray) -> None:
        _, _, _, _, m2, m3 = m.ropes.at(0.0)
        x0[idx["M"]] = -m.loop.balance_torque(m2, m3)

    specs: list[tuple[str, str, Any, HoistParams]] = [
        ("all zero", "every state 0 (this model's zero start)", None, p),
        ("stator pre-loaded", "q1, q2 at their static values", stator, p),
        ("car rope pre-stretched", "q4 at the car-side static stretch", car_rope, p),
        ("counterweight rope pre-stretched", "q5 at the counterweight-side static stretch",
         cw_rope, p),
        ("both ropes pre-stretched", "q4 and q5 at their static stretch", both_ropes, p),
        ("motor torque starts at −M_bal", "M(0) = −M_bal: no torque on rotor or stator at "
         "t = 0", torque, p),
        ("rope damping doubled", "c = 2e-4·k instead of 1e-4·k", None,
         p.replace({"rope.damping_per_stiffness_s": 2.0 * p.rope.damping_per_stiffness_s})),
    ]
    out: list[dict[str, Any]] = []

    def record(name: str, detail: str, speed: str, t: np.ndarray, w: np.ndarray) -> None:
        amp, left = _fig8_metrics(t, w)
        dev = abs(amp - FIG8_AMPLITUDE_RAD_S) / FIG8_AMPLITUDE_RAD_S
        out.append({"name": name, "detail": detail, "speed": speed, "amplitude_rad_s": amp,
                    "left_after_15_s": left, "amplitude_deviation": dev,
                    "reproduces": bool(dev <= 0.10 and left <= FIG8_LEFT_AFTER_15_S)})

    for k, (name, detail, change, pp) in enumerate(specs, 1):
        if progress:
            progress_logger(__name__).info(
                f"[replicate] start-transient variant {k}/{len(specs)}: {name}")
        sc = build_case(case="case1", params=pp, start="zero", profile="static",
                        balance_torque_error_N_m=thesis_balance_torque_error_N_m(pp),
                        duration_s=duration_s)
        model = AnalyticModel(sc)
        x0 = model.initial_state().copy()
        if change is not None:
            change(model, x0)
        model.initial_state = lambda x0=x0: x0.copy()  # type: ignore[method-assign]
        t = sample_times(sc)
        x, _ = integrate(model, t)
        record(name, detail, "absolute", t, x[:, idx["v3"]])
        if change is None and pp is p:
            record("all zero, speed relative to the stator", "q̇3 − q̇2 (what an encoder "
                   "between stator and rotor reads)", "relative to the stator", t,
                   x[:, idx["v3"]] - x[:, idx["v2"]])
    return out


def replication_runs(params: HoistParams | None = None, *, progress: bool = True
                     ) -> dict[str, Any]:
    """Run the replication set-up and evaluate every claim (no files written).

    Returns
    -------
    dict
        ``params``, ``balance_torque_error_N_m``, ``runs`` (RunResults by key),
        ``claims`` (list of :class:`Claim`) and ``variants`` (the start-transient test,
        :func:`start_transient_variants`). :func:`hoisttwin.viz.replication.write_replication`
        writes them as the report.
    """
    params = params or thesis_params()
    err = thesis_balance_torque_error_N_m(params)
    specs = {
        "fig8_thesis": dict(case="case1", start="zero", profile="static",
                            balance_torque_error_N_m=err),
        "fig8_consistent": dict(case="case1", profile="static"),
        "case1_consistent": dict(case="case1"),
    }
    for case in ("case1", "case2", "case3"):
        specs[f"{case}_thesis"] = dict(case=case, start="zero", balance_torque_error_N_m=err)
    runs = {}
    for i, (key, kw) in enumerate(specs.items(), 1):
        if progress:
            progress_logger(__name__).info(f"[replicate] run {i}/{len(specs)}: {key}")
        runs[key] = simulate(build_case(params=params, **kw), "analytic")
    return {"params": params, "balance_torque_error_N_m": err, "runs": runs,
            "claims": _claims(runs, params, err),
            "variants": start_transient_variants(params, progress=progress)}
