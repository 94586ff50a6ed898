"""Rope study: lumped vs segmented ropes — validation, modes, trips, resonance map.

Usage::

    .venv/bin/python tools/rope_study.py [--segments N] [--out docs/rope_study.md]

Writes ``docs/rope_study.md`` (every number docs/ropes.md quotes, generated) and, under
``docs/figures/``, ``ropes_campbell_thesis.png`` (resonance map of the thesis machine with
segmented ropes), ``ropes_modes_thesis.png`` (rope modes along the travel, lumped vs
segmented) and ``ropes_car_error.png`` (car-position error, lumped vs segmented twin, and
the difference the lumping error predicts). Takes ~3 min on one core: six segmented runs of
the thesis trips with energy tracking.

1. **Rope alone** (fixed top, mass at the end; :func:`hoisttwin.plant.segmented.
   rope_only_model`): static stretch from MuJoCo's forces against (M·g·L + ρ·A·g·L²/2)/(E·A)
   and the first two frequencies from ``mjd_transitionFD`` against β·tan β = ρ·A·L/M, for the
   car-side and counterweight-side rope at the top, middle and bottom of the travel, N = 1 …
   80.
2. **Modes in the twins** at top, middle and bottom: the analytic Jacobian (lumped), the
   lumped MuJoCo twin and the segmented one.
3. **Trips**: every load case of the thesis machine and of ``mx_rope_corrected`` on the
   lumped and the segmented MuJoCo twin: static stretch, car-position error extremes, ride
   quality, energy balance, and the lumped-vs-segmented difference against the prediction
   ρ·A·(g + a)·L_car²/(2·E·A).
4. **Resonance map** of the thesis machine (case 1), both rope models.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import hoisttwin as ht
from hoisttwin.analysis import modes as md
from hoisttwin.analysis import sensors
from hoisttwin.files import write_atomic
from hoisttwin.plant import segmented as sg
from hoisttwin.plant.analytic import AnalyticModel
from hoisttwin.plant.mujoco_twin import MujocoTwin
from hoisttwin.viz.figures import DPI, FIGURE_SIZE_PX, save_png
from hoisttwin.viz.modes_figures import campbell_figure

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
MACHINES = ("thesis", "mx_rope_corrected")
N_VALUES = (1, 2, 5, 10, 20, 40, 80)


def log(text: str) -> None:
    print(f"[rope study] {text}", file=sys.stderr, flush=True)


def params_of(machine: str) -> ht.HoistParams:
    return ht.thesis_params() if machine == "thesis" else ht.load_params(machine)


def rope_alone(p: ht.HoistParams) -> list[str]:
    """Section 1 as Markdown lines."""
    EA, rA, g = p.rope.axial_stiffness_N, p.rope.mass_per_length_kg_m, \
        p.environment.gravity_m_s2
    L0, Lt = p.rope.length_beyond_travel_m, p.rope.travel_m
    out = ["| rope | L (m) | M (kg) | N | stretch MuJoCo (mm) | vs closed form | lumped "
           "(mm) | f1 (Hz) | f1 error | f2 (Hz) | f2 error |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    worst = {"stretch": 0.0, "f1": 0.0, "f2": 0.0}
    for side, M, lengths in (("car", p.car.car_mass_kg, (L0, L0 + Lt / 2, L0 + Lt)),
                             ("counterweight", p.car.counterweight_mass_kg,
                              (L0 + Lt, L0 + Lt / 2, L0))):
        for L in lengths:
            cf = sg.fixed_top_frequencies(L, M, EA, rA)
            st = sg.static_stretch(L, M, EA, rA, g)
            lumped = (M + rA * L) * g * L / EA
            for n in N_VALUES:
                model = sg.rope_only_model(L, M, EA, rA, n, gravity_m_s2=g)
                data, stretch = sg.rope_only_equilibrium(model)
                f = sg.rope_only_frequencies(model, data)
                e = f / cf[:f.size] - 1.0
                f2 = f"{f[1]:.3f} | {e[1]:+.2e}" if f.size > 1 else "– | –"
                out.append(f"| {side} | {L:g} | {M:g} | {n} | {1e3 * stretch:.5f} | "
                           f"{stretch / st - 1:+.1e} | {1e3 * lumped:.4f} | {f[0]:.4f} | "
                           f"{e[0]:+.2e} | {f2} |")
                if n >= 20:
                    worst["stretch"] = max(worst["stretch"], abs(stretch / st - 1))
                    worst["f1"] = max(worst["f1"], abs(e[0]))
                    worst["f2"] = max(worst["f2"], abs(e[1]))
            out.append(f"| {side} | {L:g} | {M:g} | closed form | {1e3 * st:.5f} | | | "
                       f"{cf[0]:.4f} | | {cf[1]:.3f} | |")
    out.append("")
    out.append(f"Largest deviation for N ≥ 20: static stretch {worst['stretch']:.1e} "
               f"(tolerance 5e-3), f1 {worst['f1']:.1e}, f2 {worst['f2']:.1e} (tolerance 1e-2).")
    return out


def twin_modes(p: ht.HoistParams, segments: int) -> list[str]:
    """Section 2 as Markdown lines (case 1)."""
    sc = ht.build_case(case="case1", params=p)
    model = AnalyticModel(sc)
    lumped = MujocoTwin(sc)
    seg = sg.SegmentedTwin(sc, segments)
    EA, rA = p.rope.axial_stiffness_N, p.rope.mass_per_length_kg_m
    Lt = p.rope.travel_m
    out = ["| position | mode | closed form (fixed top) | analytic, lumped | MuJoCo, lumped "
           f"| MuJoCo, {segments} links | lumped vs segmented |",
           "|---|---|---|---|---|---|---|"]
    for where, q4 in (("top", 0.0), ("middle", -Lt / 2), ("bottom", -Lt)):
        a = md.analytic_modes(model, q4)
        m = md.mujoco_modes(lumped, q4)
        s = md.mujoco_modes(seg, q4)
        L = dict(zip(("car", "cw"), model.ropes.lengths(q4), strict=True))
        for fam, side, M in (("car_rope", "car", p.car.car_mass_kg),
                             ("counterweight_rope", "cw", p.car.counterweight_mass_kg)):
            cf = sg.fixed_top_frequencies(float(L[side]), M, EA, rA)
            for order in (1, 2):
                sm = s.get(fam, order)
                if order == 1:
                    am, mm = a.get(fam), m.get(fam)
                    cells = (f"{am.frequency_Hz:.4f} Hz, ζ {am.damping_ratio:.4f}",
                             f"{mm.frequency_Hz:.4f} Hz, ζ {mm.damping_ratio:.4f}",
                             f"{am.frequency_Hz / sm.frequency_Hz - 1:+.1%}")
                else:
                    cells = ("–", "–", "–")
                out.append(f"| {where} | {md.FAMILY_LABELS[fam]} {order} | "
                           f"{cf[order - 1]:.4f} Hz | {cells[0]} | {cells[1]} | "
                           f"{sm.frequency_Hz:.4f} Hz, ζ {sm.damping_ratio:.4f} | {cells[2]} |")
    return out


def trips(machine: str, p: ht.HoistParams, segments: int) -> tuple[list[str], dict]:
    """Section 3 as Markdown lines; also the case-1 runs (for the figure)."""
    g = p.environment.gravity_m_s2
    EA, rA = p.rope.axial_stiffness_N, p.rope.mass_per_length_kg_m
    out = ["| case | rope | car-rope stretch top / bottom (mm) | trip 1 min error (mm) | "
           "trip 1 stop (mm) | trip 2 min (mm) | trip 2 stop (mm) | pk-pk vibration max "
           "trip 1 / 2 (m/s²) | A95 trip 1 / 2 (m/s²) | energy residual | wall (s) |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    pred_lines = ["Δ = segmented − lumped car-position error; predicted: "
                  "ρ·A·(g + a_ref)·L_car²/(2·E·A) at the same instant (quasi-static "
                  "lumping error of the car rope's stretch). Mean after stop: over the 1 s "
                  "after the trip ends (averages the ringing out); ringing: half the peak-to-"
                  "peak of the lumped twin's error over that second.", "",
                  "| case | trip-1 min: Δ measured / predicted (mm) | trip-2 min: Δ / predicted "
                  "| mean 1 s after stop 1: Δ / predicted | after stop 2: Δ / predicted | "
                  "ringing after stop 1, lumped (mm) | max |Δ − prediction| (mm) |",
                  "|---|---|---|---|---|---|---|"]
    keep: dict = {}
    for case in ("case1", "case2", "case3"):
        sc = ht.build_case(case=case, params=p)
        runs = {}
        t0 = time.perf_counter()
        runs["lumped"] = ht.simulate(sc, "mujoco", track_energy=True)
        runs["lumped"].solver["wall"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        runs["segments"] = sg.simulate_segmented(sc, segments=segments, track_energy=True)
        runs["segments"].solver["wall"] = time.perf_counter() - t0
        log(f"{machine} {case}: lumped {runs['lumped'].solver['wall']:.1f} s, segments "
            f"{runs['segments'].solver['wall']:.1f} s")
        model = AnalyticModel(sc)
        seg_twin = sg.SegmentedTwin(sc, segments)
        for name, r in runs.items():
            s = r.summary()
            kf = s["key_figures"]["trips"]
            if name == "lumped":
                st = [m2 * g * L / EA for m2, L in
                      ((model.ropes.at(q4)[4], model.ropes.lengths(q4)[0])
                       for q4 in (0.0, -p.rope.travel_m))]
            else:
                st = [float(seg_twin.ropes.static_elongations("car", q4).sum())
                      for q4 in (0.0, -p.rope.travel_m)]
            rq = [w["metrics"] for w in sensors.ride_quality(r)]
            eb = s["energy_balance"]["residual_rel_gross_motor_work"]
            label = "lumped" if name == "lumped" else f"{segments} links"
            out.append(
                f"| {case} | {label} | {1e3 * st[0]:.3f} / {1e3 * st[1]:.3f} | "
                f"{1e3 * kf[0]['car_position_error_m']['min']:+.3f} | "
                f"{1e3 * kf[0]['car_position_error_at_stop_m']:+.3f} | "
                f"{1e3 * kf[1]['car_position_error_m']['min']:+.3f} | "
                f"{1e3 * kf[1]['car_position_error_at_stop_m']:+.3f} | "
                f"{rq[0]['max_pk_pk_vibration_m_s2']:.4f} / "
                f"{rq[1]['max_pk_pk_vibration_m_s2']:.4f} | "
                f"{rq[0]['a95_pk_pk_vibration_m_s2']:.4f} / "
                f"{rq[1]['a95_pk_pk_vibration_m_s2']:.4f} | {eb:+.1e} | "
                f"{r.solver['wall']:.1f} |")
        lum, seg = runs["lumped"], runs["segments"]
        delta = seg["car_position_error_m"] - lum["car_position_error_m"]
        L_car = lum["rope_length_car_m"]
        pred = rA * (g + lum["car_accel_ref_m_s2"]) * L_car**2 / (2.0 * EA)
        t = lum.time_s
        trips_ = sc.reference.trips
        kl, ks = (r.summary()["key_figures"]["trips"] for r in (lum, seg))
        cells = []
        for k in (0, 1):  # Δ of the trip minimum; predicted at the segmented minimum's time
            dmin = ks[k]["car_position_error_m"]["min"] - kl[k]["car_position_error_m"]["min"]
            i = int(np.searchsorted(t, ks[k]["car_position_error_m"]["t_min_s"]))
            cells.append(f"{1e3 * dmin:+.4f} / {1e3 * pred[i]:+.4f}")
        ring = 0.0
        for k in (0, 1):
            w = (t >= trips_[k].end_s) & (t <= trips_[k].end_s + 1.0)
            cells.append(f"{1e3 * delta[w].mean():+.4f} / {1e3 * pred[w].mean():+.4f}")
            if k == 0:
                e = lum["car_position_error_m"][w]
                ring = 0.5 * (e.max() - e.min())
        pred_lines.append(f"| {case} | {' | '.join(cells)} | {1e3 * ring:.4f} | "
                          f"{1e3 * np.max(np.abs(delta - pred)):.4f} |")
        if case == "case1":
            keep = {"lumped": lum, "segments": seg, "pred": pred}
    return out + [""] + pred_lines, keep


def modes_figure(sets_l: list, sets_s: list, title: str) -> Figure:
    w, h = FIGURE_SIZE_PX
    fig = Figure(figsize=(w / DPI, h / DPI), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.grid(True, alpha=0.35)
    for sets, ls, name in ((sets_l, "--", "lumped"), (sets_s, "-", "segmented")):
        for (fam, order), c in md.mode_curves(sets).items():
            if fam not in ("car_rope", "counterweight_rope") or order > 2:
                continue
            colour = "#1f5fa8" if fam == "car_rope" else "#d35400"
            ax.plot(c["car_position_m"], c["frequency_Hz"], ls=ls, color=colour,
                    lw=1.8 if order == 1 else 1.0,
                    label=f"{md.FAMILY_LABELS[fam]} {order}, {name}")
    ax.set_yscale("log")
    ax.set_xlabel("car position q4 (m; 0 = top landing)")
    ax.set_ylabel("damped natural frequency (Hz)")
    ax.set_title(title, loc="left", fontsize=9)
    ax.legend(fontsize=8)
    return fig


def error_figure(keep: dict, segments: int) -> Figure:
    w, h = FIGURE_SIZE_PX
    fig = Figure(figsize=(w / DPI, h / DPI), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    a, b = fig.subplots(2, 1, sharex=True)
    for ax in (a, b):
        ax.grid(True, alpha=0.35)
    lum, seg = keep["lumped"], keep["segments"]
    t = lum.time_s
    a.plot(t, 1e3 * lum["car_position_error_m"], color="#1f5fa8", lw=0.9,
           label="lumped ropes (thesis)")
    a.plot(t, 1e3 * seg["car_position_error_m"], color="#d35400", lw=0.9,
           label=f"{segments}-link ropes")
    a.set_ylabel("car-position error (mm)")
    a.set_title("a) car-position error, MuJoCo twin, case 1 (0 kg), thesis trips",
                loc="left", fontsize=9)
    a.legend(fontsize=8)
    b.plot(t, 1e3 * (seg["car_position_error_m"] - lum["car_position_error_m"]),
           color="#222222", lw=0.9, label="segmented − lumped")
    b.plot(t, 1e3 * keep["pred"], color="#c0392b", lw=1.4, ls="--",
           label="predicted: ρA·(g + a_ref)·L_car²/(2EA)")
    b.set_ylabel("difference (mm)")
    b.set_xlabel("time (s)")
    b.set_title("b) the difference is the lumping error of the car rope's stretch",
                loc="left", fontsize=9)
    b.legend(fontsize=8)
    return fig


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, default=sg.DEFAULT_SEGMENTS)
    ap.add_argument("--out", default=str(ROOT / "docs" / "rope_study.md"))
    args = ap.parse_args()
    n = args.segments
    lines = ["# Rope study (generated by `tools/rope_study.py`)", "",
             "Every number of `docs/ropes.md`, regenerated by `.venv/bin/python "
             "tools/rope_study.py`. MuJoCo twins at their default step (1.25e-4 s; lumped: "
             f"Euler, segmented: implicitfast), {n} links per rope, equilibrium start.", ""]
    for machine in MACHINES:
        p = params_of(machine)
        lines += [f"## {machine}", "", f"E·A = {p.rope.axial_stiffness_N:.4g} N, ρ·A = "
                  f"{p.rope.mass_per_length_kg_m:.4g} kg/m, L0 = "
                  f"{p.rope.length_beyond_travel_m:g} m, L_tot = {p.rope.travel_m:g} m.", "",
                  "### 1. Rope alone: fixed top, end mass", ""]
        log(f"{machine}: rope alone")
        lines += rope_alone(p)
        lines += ["", "### 2. Rope modes in the twins (case 1)", ""]
        log(f"{machine}: modes")
        lines += twin_modes(p, n)
        lines += ["", "### 3. Thesis trips, lumped vs segmented MuJoCo twin", ""]
        rows, keep = trips(machine, p, n)
        lines += rows
        sc = ht.build_case(case="case1", params=p)
        pos = md.travel_positions(sc, 101)
        sets_l = md.modes_along_travel(sc, pos)
        sets_s = md.modes_along_travel(sc, pos, method="mujoco", rope="segments", segments=n)
        exc = md.excitations()
        lines += ["", "### 4. Resonance map (case 1): crossings of sheave orders 1, 2, 6, 12 "
                  "with the rope modes", "",
                  "| rope | # | trip | time (s) | car position (m) | speed (m/s) | excitation "
                  "| mode | frequency (Hz) | ζ | sweep (Hz/s) | cycles in half-power band |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        misses: dict = {}
        for name, sets in (("lumped", sets_l), (f"{n} links", sets_s)):
            cross = md.resonance_crossings(sets, sc, exc)
            for i, c in enumerate(cross, start=1):
                lines.append(
                    f"| {name} | {i} | {c['trip']} | {c['time_s']:.3f} | "
                    f"{c['car_position_m']:.2f} | {c['car_speed_m_s']:+.3f} | "
                    f"{c['excitation']} | {md.FAMILY_LABELS[c['mode']]} {c['mode_order']} | "
                    f"{c['frequency_Hz']:.2f} | {c['damping_ratio']:.4f} | "
                    f"{c['sweep_rate_Hz_per_s']:+.2f} | {c['half_power_cycles']:.2f} |")
            misses[name] = md.near_misses(sets, sc, exc)
            if machine == "thesis" and name != "lumped":
                save_png(campbell_figure(sets, sc, exc, cross,
                                         f"thesis machine, case 1, {n}-link ropes",
                                         misses=misses[name]),
                         FIGURES / "ropes_campbell_thesis.png")
        lines += ["", "Near misses (no crossing, closest approach within "
                  f"{100 * md.NEAR_MISS_FRACTION:g} % of the mode):", "",
                  "| rope | trip | time (s) | car position (m) | speed (m/s) | excitation | "
                  "mode | mode (Hz) | excitation (Hz) | gap | half-power widths |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for name, found in misses.items():
            for c in found:
                lines.append(
                    f"| {name} | {c['trip']} | {c['time_s']:.3f} | {c['car_position_m']:.2f} | "
                    f"{c['car_speed_m_s']:+.3f} | {c['excitation']} | "
                    f"{md.FAMILY_LABELS[c['mode']]} {c['mode_order']} | "
                    f"{c['frequency_Hz']:.3f} | {c['excitation_Hz']:.3f} | "
                    f"{100 * c['gap_fraction']:.2f} % | {c['half_power_widths']:.1f} |")
            if not found:
                lines.append(f"| {name} | none | | | | | | | | | |")
        if machine == "thesis":
            save_png(modes_figure(sets_l, sets_s, "Rope modes along the travel, thesis "
                                  f"machine, case 1: lumped (dashed) vs {n} links (solid)"),
                     FIGURES / "ropes_modes_thesis.png")
            save_png(error_figure(keep, n), FIGURES / "ropes_car_error.png")
        lines.append("")
    write_atomic(Path(args.out), "\n".join(lines) + "\n")
    log(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
