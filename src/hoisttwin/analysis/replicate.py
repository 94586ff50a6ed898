"""Thesis replication report: every numeric claim about the thesis' simulation, side by side.

``hoisttwin replicate --out DIR`` runs the thesis set-up (zero start, balance-torque error
−r·g·ρ·A·L_tot, docs/model.md §6 and docs/model.md) and the consistent model (equilibrium start, no
error), and writes ``replication.md``, ``replication.json`` and comparison figures. ``make run``
also copies the Markdown to ``docs/replication.md``.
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

__all__ = ["Claim", "replicate"]


@dataclass
class Claim:
    """One numeric statement of the thesis and ours."""

    where: str
    what: str
    thesis: float
    ours: float
    unit: str
    note: str = ""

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
              float(fig8["rotor_angle_rad"][-1]), "rad"),
        Claim("Fig. 8", "steady rotor speed error", 1.2e-4, abs(steady), "rad/s",
              "magnitude; ours creeps backwards (car down), as the thesis' angle"),
        Claim("Fig. 8", "initial speed oscillation amplitude", 2.7e-3,
              float(np.max(np.abs(w[t < 1.0] - steady))), "rad/s",
              "depends on the zero initial state's details, which the thesis does not give "
              "(e.g. whether its q1 started unloaded); the decay, governed by the lightly "
              "damped counterweight-rope mode (ζ ≈ 0.003), matches"),
        Claim("Fig. 8", "oscillation left after 15 s, fraction of the initial", 0.05,
              float(np.ptp(w[_mask(t, 14, 15)]) / np.ptp(w[t < 1.0])), "1",
              "thesis: 'decays almost completely during the first 15 seconds', read as ≤ 5 %. "
              "Ours keeps 13 %: its counterweight-rope mode (7.5 Hz, ζ ≈ 0.003, decay time "
              "≈ 7 s) carries most of it; a thesis oscillation dominated by the car-rope mode "
              "(34 Hz, ζ ≈ 0.011, 0.4 s) would decay faster. Not resolved."),
    ]
    r1 = runs["case1_thesis"]
    t = r1.time_s
    kf = r1.summary()["key_figures"]["trips"]
    e = r1["car_position_error_m"]
    start = e[t < 2.0]
    c += [
        Claim("3.1 / Fig. 10c", "car-position error: initial oscillation centre", -2.4e-4,
              float(np.mean(start)), "m"),
        Claim("3.1 / Fig. 10c", "car-position error: initial oscillation amplitude", 1.7e-4,
              float(np.ptp(start) / 2), "m",
              "zero-start transient: its size depends on details of the thesis' zero initial "
              "state that it does not give (see the Fig. 8 amplitude); its centre matches"),
        Claim("3.1 / Fig. 10c", "car-position error, first-trip minimum", -4.0e-3,
              kf[0]["car_position_error_m"]["min"], "m"),
        Claim("3.1 / Fig. 10c", "car-position error, second-trip (global) minimum", -4.2e-3,
              kf[1]["car_position_error_m"]["min"], "m"),
        Claim("3.1 / Fig. 10c", "car-position error at the end of the second trip", -1.1e-3,
              kf[1]["car_position_error_at_stop_m"], "m"),
        Claim("3.1 / Fig. 9c", "rotor-angle error at the end of the run", -6e-3,
              float(r1["rotor_angle_error_rad"][-1]), "rad",
              "thesis: 'maximum of 6e-3 radians after the simulation is complete'"),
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
              "mean by ~10 %: a difference of two nearly equal numbers"),
        Claim("3.1 / Fig. 11c", "mean speed error, phases starting at 10 and 23.75 s", 2.2e-4,
              abs(float(np.mean(ew[acc_neg]))), "rad/s", "magnitude of the mean"),
        Claim("3.1 / Fig. 11c", "mean speed error at standstill", 1.2e-4,
              abs(float(np.mean(ew[still]))), "rad/s", "magnitude of the mean"),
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
        Claim("Fig. 22a", "car-position error due to the ropes, top", 0.21e-3, m2t * g / kt, "m"),
        Claim("Fig. 22a", "car-position error due to the ropes, bottom", 3.3e-3, m2b * g / kb,
              "m"),
        Claim("Fig. 22b", "car-side rope stiffness, top", 6.6e7, kt, "N/m"),
        Claim("Fig. 22b", "car-side rope stiffness, bottom", 6.0e6, kb, "N/m"),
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
              "mean and a read-off plot differ most"),
        Claim("Fig. 23a", "average torque on the rotor, maximum", 2.1e3,
              float(torque.max() - err), "N·m", note),
        Claim("Fig. 23b", "average stator rotation, minimum", -2.0e-5,
              float(-(torque.max() - err) / k2),
              "rad", "stator angle = −torque/k2 at these frequencies; same offset as Fig. 23a "
              f"(ours, physical: {stator.min():.2e} … {stator.max():.2e} rad)"),
        Claim("Fig. 23b", "average stator rotation, maximum", 2.4e-5,
              float(-(torque.min() - err) / k2),
              "rad", "follows from the torque minimum above through −torque/k2; the thesis' "
              "'average' values are read off its plots"),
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
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = _figures(runs, out)
    lines = ["# Thesis replication", "",
             "Generated by `hoisttwin replicate` (analytic model; the MuJoCo twin agrees to "
             "~2 µm, see `outputs/crosscheck.md`). Thesis set-up: zero initial state, thesis "
             f"profile, balance-torque error {err:.1f} N·m = −r·g·ρ·A·L_tot (derivation in "
             "`docs/model.md`). The numbers of the thesis' load cases 2 and 3 are withheld "
             "from our copy; the same setting is applied to them unchanged.", "",
             "| where | quantity | thesis | ours | deviation | note |",
             "|---|---|---|---|---|---|"]
    for cl in claims:
        dev = cl.deviation
        flag = " ⚠" if dev > 0.10 else ""
        lines.append(f"| {cl.where} | {cl.what} | {_fmt(cl.thesis)} {cl.unit} | "
                     f"{_fmt(cl.ours)} {cl.unit} | {100 * dev:.1f} %{flag} | {cl.note} |")
    lines += ["", "⚠ marks deviations over 10 %; each carries its explanation.", "",
              "## Consistent balance and equilibrium start", "",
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
    write_atomic(out / "replication.json", lambda fh: json.dump(
        {"balance_torque_error_N_m": err, "claims": data}, fh, indent=2))
    return {"claims": data, "files": [out / "replication.md", out / "replication.json",
                                      *[out / n for n in figs]]}
