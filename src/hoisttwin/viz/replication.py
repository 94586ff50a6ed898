"""The thesis replication report: writes what :mod:`hoisttwin.analysis.replicate` computes.

``hoisttwin replicate --out DIR`` → ``replication.md``, ``replication.json`` and two figures
(the thesis' Fig. 8 static response and the car-position errors of Figs. 10c/21b).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from hoisttwin.analysis.replicate import (
    FIG8_AMPLITUDE_RAD_S,
    GROUPS,
    replication_runs,
)
from hoisttwin.files import write_atomic
from hoisttwin.plant.result import RunResult
from hoisttwin.viz.figures import DPI, save_png

__all__ = ["replicate", "write_replication"]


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
    names = []
    fig = Figure(figsize=(9, 6.5), dpi=DPI)
    axes = fig.subplots(2, 1, sharex=True)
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
    fig = Figure(figsize=(9, 4.5), dpi=DPI)
    ax = fig.subplots()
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


def _save(fig: Figure, path: Path) -> str:
    fig.tight_layout()
    save_png(fig, path)
    return path.name


def replicate(out_dir: str | Path, *, progress: bool = True) -> dict[str, Any]:
    """Run the replication set-up (:func:`~hoisttwin.analysis.replicate.replication_runs`)
    and write the report into ``out_dir``.

    Returns
    -------
    dict
        ``claims`` (list of dicts), ``files`` (paths written).
    """
    return write_replication(replication_runs(progress=progress), out_dir)


def write_replication(rep: dict[str, Any], out_dir: str | Path) -> dict[str, Any]:
    """Write ``replication.md``, ``replication.json`` and the figures of a
    :func:`~hoisttwin.analysis.replicate.replication_runs` result into ``out_dir``."""
    err, runs = rep["balance_torque_error_N_m"], rep["runs"]
    claims, variants = rep["claims"], rep["variants"]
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
