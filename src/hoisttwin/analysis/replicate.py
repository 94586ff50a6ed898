"""Thesis replication report: every numeric claim about the thesis' simulation, side by side.

``hoisttwin replicate --out DIR`` runs the thesis set-up (zero start, balance-torque error
−r·g·ρ·A·L_tot, docs/model.md §6) and the consistent model (equilibrium start, no error), and
writes ``replication.md``, ``replication.json`` and comparison figures. ``make run`` also
copies the Markdown to ``docs/replication.md``.

It replicates the thesis' *simulation*, not the machine: the thesis' measured errors were
0.10–0.15 (m, rad), its simulated ones and ours ≈ 4 mm. Claims are grouped by what they
test (:data:`GROUPS`): the four that follow from the fitted balance-torque error are one piece
of evidence, and only the car-position error extremes of Section 3 test that error
independently. The zero-start transient, which does not match, is tested against the
unstated details of the thesis' zero start (:func:`start_transient_variants`).
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.ndimage import uniform_filter1d

from hoisttwin.files import write_atomic
from hoisttwin.params import HoistParams, thesis_params
from hoisttwin.plant.controller import thesis_balance_torque_error_N_m
from hoisttwin.plant.result import RunResult
from hoisttwin.plant.ropes import RopeModel
from hoisttwin.plant.scenario import build_case
from hoisttwin.plant.simulate import simulate

__all__ = ["Claim", "GROUPS", "replicate", "start_transient_variants"]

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


def _fmt(x: float) -> str:
    return f"{x:.3g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.2e}"


def _consistent_rows(runs: dict[str, RunResult]) -> list[str]:
    lines = ["| run | rotor angle after 50 s (rad) | initial speed oscillation (rad/s) | "
             "car error trip 1 min (mm) | trip 2 min (mm) | at end of trip 2 (mm) |",
             "|---|---|---|---|---|---|"]
    for label, fig8, run in (("thesis set-up (zero start, balance error)", "fig8_thesis",
                              "case1_thesis"),
                             ("consistent (equilibrium start, no error)", "fig8_consistent",
                              "case1_consistent")):
        s = runs[fig8]
        w, t = s["rotor_speed_rad_s"], s.time_s
        kf = runs[run].summary()["key_figures"]["trips"]
        lines.append(
            f"| {label} | {s['rotor_angle_rad'][-1]:.2e} | "
            f"{np.max(np.abs(w[t < 1.0] - np.mean(w[t > 20]))):.2e} | "
            f"{1e3 * kf[0]['car_position_error_m']['min']:.2f} | "
            f"{1e3 * kf[1]['car_position_error_m']['min']:.2f} | "
            f"{1e3 * kf[1]['car_position_error_at_stop_m']:.2f} |")
    return lines


def _figures(runs: dict[str, RunResult], out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for key, label in (("fig8_thesis", "thesis set-up"), ("fig8_consistent", "consistent")):
        r = runs[key]
        axes[0].plot(r.time_s, r["rotor_angle_rad"], label=label)
        axes[1].plot(r.time_s, r["rotor_speed_rad_s"], label=label, lw=0.8)
    axes[0].set_ylabel("rotor angle (rad)")
    axes[1].set_ylabel("rotor speed (rad/s)")
    axes[1].set_xlabel("time (s)")
    axes[0].set_title("Static response, zero reference, 0 kg (thesis Fig. 8), analytic model")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend()
    names.append(_save(fig, out / "replication_fig8_static.png"))
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for case in ("case1", "case2", "case3"):
        r = runs[f"{case}_thesis"]
        ax.plot(r.time_s, 1e3 * r["car_position_error_m"], label=f"{r.scenario.label}, thesis "
                "set-up")
    r = runs["case1_consistent"]
    ax.plot(r.time_s, 1e3 * r["car_position_error_m"], "k--", label="case1, consistent")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("car-position error (mm)")
    ax.set_title("Simulated car-position error (thesis Figs. 10c and 21b), analytic model")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    names.append(_save(fig, out / "replication_car_position_error.png"))
    return names


def _save(fig: Any, path: Path) -> str:
    import matplotlib.pyplot as plt

    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.tight_layout()
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
    return path.name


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
            print(f"[replicate] start-transient variant {k}/{len(specs)}: {name}",
                  file=sys.stderr, flush=True)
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


def replicate(out_dir: str | Path, *, progress: bool = True) -> dict[str, Any]:
    """Run the replication set-up and write the report into ``out_dir``.

    Returns
    -------
    dict
        ``claims`` (list of dicts), ``files`` (paths written).
    """
    params = thesis_params()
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
            print(f"[replicate] run {i}/{len(specs)}: {key}", file=sys.stderr, flush=True)
        runs[key] = simulate(build_case(params=params, **kw), "analytic")
    claims = _claims(runs, params, err)
    variants = start_transient_variants(params, progress=progress)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = _figures(runs, out)
    n_fitted = sum(1 for c in claims if c.group == "fitted")
    n_indep = sum(1 for c in claims if c.group == "independent")
    lines = ["# Thesis replication", "",
             "**This replicates the thesis' simulation, not the machine.** The thesis' "
             "measured errors were 0.10–0.15 (m of car position, rad of rotor angle: e.g. "
             "−0.04 … 0.13 m car-position error in its Fig. 10b, −0.82 … 0.66 rad rotor-angle "
             "error in Fig. 9b), its simulated ones ≈ 4 mm; the rows below compare with the "
             "latter. Reproducing them shows that this model is the thesis' model, not that "
             "either describes the real machine (position loop, rope slip, the drive's own "
             "stopping control — thesis Section 4).", "",
             "Generated by `hoisttwin replicate` (analytic model; the MuJoCo twin agrees to "
             "~2 µm, see `outputs/crosscheck.md`). Thesis set-up: zero initial state, thesis "
             f"profile, balance-torque error {err:.1f} N·m = −r·g·ρ·A·L_tot (derivation in "
             "`docs/model.md`). The numbers of the thesis' load cases 2 and 3 are withheld "
             "from our copy; the same setting is applied to them unchanged.", "",
             f"**How much evidence.** The {len(claims)} rows are grouped by what they test. "
             f"The {n_fitted} rows of group A all follow from the one fitted number (the creep "
             "the balance-torque error produces): they are one piece of evidence, not "
             f"{n_fitted}. Only the {n_indep} car-position error extremes of group C test the "
             "fitted error independently; groups E and F check the reference and the rope "
             "formulas without any fit. The start transient (group D) is not reproduced; the "
             "start-transient test below tries the thesis' unstated zero-start details.", "",
             "*What changed:* earlier versions listed every row as if independent, counting "
             "the fitted creep four times, and explained the start-transient mismatch by "
             "'initial state details' without testing any; both are corrected here.", "",
             "| group | where | quantity | thesis | ours | deviation | note |",
             "|---|---|---|---|---|---|---|"]
    for key, (heading, what) in GROUPS.items():
        members = [cl for cl in claims if cl.group == key]
        if not members:
            continue
        lines.append(f"| **{heading}** | | *{what}* | | | | |")
        for cl in members:
            dev = cl.deviation
            flag = " ⚠" if dev > 0.10 else ""
            lines.append(f"| {key} | {cl.where} | {cl.what} | {_fmt(cl.thesis)} {cl.unit} | "
                         f"{_fmt(cl.ours)} {cl.unit} | {100 * dev:.1f} %{flag} | {cl.note} |")
    lines += ["", "⚠ marks deviations over 10 %; each carries its explanation.", "",
              "## Start-transient test", "",
              "The thesis' Fig. 8b (zero reference, zero start) shows an initial rotor-speed "
              f"oscillation of {FIG8_AMPLITUDE_RAD_S:.1e} rad/s that 'decays almost completely "
              "during the first 15 seconds' (read as ≤ 5 % left). The thesis does not say what "
              "its zero start sets for each state, nor whether its rotor speed is absolute or "
              "relative to the stator (its encoder sits between the two). Each variant starts "
              "the same run with one detail changed "
              "(`hoisttwin.analysis.replicate.start_transient_variants`):", "",
              "| variant | what changes | rotor speed | initial amplitude (rad/s) | vs 2.7e-3 | "
              "left after 15 s |", "|---|---|---|---|---|---|"]
    for v in variants:
        lines.append(f"| {v['name']} | {v['detail']} | {v['speed']} | "
                     f"{v['amplitude_rad_s']:.2e} | {100 * v['amplitude_deviation']:.0f} % off | "
                     f"{100 * v['left_after_15_s']:.1f} % |")
    hits = [v["name"] for v in variants if v["reproduces"]]
    by_name = {v["name"]: v["amplitude_rad_s"] for v in variants}
    low = FIG8_AMPLITUDE_RAD_S / by_name["all zero"]
    high = by_name["all zero, speed relative to the stator"] / FIG8_AMPLITUDE_RAD_S
    lines += ["", ("**Result: " + (f"{', '.join(hits)} reproduce(s)" if hits else
                                   "no variant reproduces") + " Fig. 8b's amplitude and decay "
                   "together.**") + " Every pre-loaded initial state makes the transient "
              "smaller, not larger (it removes the stretch the ropes must build up). The "
              f"thesis' amplitude lies between the absolute rotor speed ({low:.1f}× smaller) "
              f"and the speed relative to the stator ({high:.1f}× larger; the stator follows "
              "the motor torque that the speed loop modulates at the counterweight-rope mode). "
              "A larger rope "
              "damping reproduces the decay but not the amplitude. So the earlier explanation "
              "('initial state details') is not supported by this test; what Fig. 8b plots "
              "remains open.", ""]
    lines += ["## Consistent balance and equilibrium start", "",
              "What changes when M_bal matches the gravity loads and the integrators start "
              "at static equilibrium (the thesis' own proposal, Section 4):", ""]
    lines += _consistent_rows(runs)
    lines += ["", "The drift of Fig. 8 and the initial transient of Figs. 8, 10 and 23 are "
              "gone; the car-position error is then the rope stretch alone (Fig. 22a, "
              "−0.21 mm at the top, −3.3 mm at the bottom) plus the small lag of the speed "
              "loop during acceleration.", ""]
    for cs in ("case2", "case3"):
        kf = runs[f"{cs}_thesis"].summary()["key_figures"]["trips"]
        lines.append(f"- {runs[cs + '_thesis'].scenario.label}, thesis set-up: car-position "
                     f"error minima {1e3 * kf[0]['car_position_error_m']['min']:.2f} mm and "
                     f"{1e3 * kf[1]['car_position_error_m']['min']:.2f} mm, "
                     f"{1e3 * kf[1]['car_position_error_at_stop_m']:.2f} mm at the end of "
                     "trip 2.")
    lines += ["", "## Figures", ""] + [f"![{n}]({n})" for n in figs]
    md = "\n".join(lines) + "\n"
    write_atomic(out / "replication.md", lambda fh: fh.write(md))
    data = [{**cl.__dict__, "deviation": cl.deviation} for cl in claims]
    groups = {k: {"heading": h, "what": w, "claims": [c.what for c in claims if c.group == k]}
              for k, (h, w) in GROUPS.items()}
    write_atomic(out / "replication.json", lambda fh: json.dump(
        {"balance_torque_error_N_m": err, "replicates": "the thesis' simulation, not the "
         "machine", "groups": groups, "claims": data, "start_transient_variants": variants},
        fh, indent=2, ensure_ascii=False))
    return {"claims": data, "groups": groups, "start_transient_variants": variants,
            "files": [out / "replication.md", out / "replication.json",
                      *[out / n for n in figs]]}
