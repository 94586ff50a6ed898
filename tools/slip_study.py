"""Slip study: rope slip on the sheave per trip vs load and friction coefficient μ.

Usage::

    .venv/bin/python tools/slip_study.py [--params FILE ...] [--out docs/slip_study.md]

For each machine file (default: the shipped thesis machine) and each load × μ of the grid it
runs the thesis trips on the analytic model with the slip coupling and records the slip per
trip, the car-position error at each stop (1 s after the end of the trip) and whether the
run failed (the car left the shaft). Writes a Markdown table and a figure (slip of trip 1 vs
μ, one curve per load) next to it, under ``docs/figures/``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import hoisttwin as ht
from hoisttwin.files import write_atomic
from hoisttwin.plant.analytic import ShaftLimitError
from hoisttwin.plant.traction import Capstan
from hoisttwin.viz.figures import save_png

LOADS_KG = (0.0, 320.0, 665.0, 1000.0, 1385.0)
MUS = (0.11, 0.12, 0.13, 0.14, 0.145, 0.15, 0.16, 0.18, 0.20)


def study(params: ht.HoistParams, loads: tuple[float, ...], mus: tuple[float, ...]
          ) -> list[dict]:
    """One row per (load, μ): slip per trip (m), stop errors (m), or the failure."""
    rows = []
    for load in loads:
        for mu in mus:
            sc = ht.build_case(load_kg=load, params=params, coupling="slip",
                               overrides={"traction.friction_coefficient": mu})
            row = {"load_kg": load, "mu": mu,
                   "e_fa": Capstan.from_params(sc.params.traction).static_ratio}
            t0 = time.perf_counter()
            try:
                r = ht.simulate(sc)
            except ShaftLimitError as exc:
                row.update(failed=str(exc))
            else:
                s = r.summary()
                row.update(failed=None, slip_m=[tr["slip_m"] for tr in s["slip"]["trips"]],
                           stop_err_m=[_stop_error(r, tr.end_s + 1.0)
                                       for tr in sc.reference.trips],
                           friction_J=s["slip"]["friction_energy_J"])
            row["wall_s"] = time.perf_counter() - t0
            print(f"[slip study] {params.source} {load:g} kg μ = {mu:g}: "
                  f"{row.get('slip_m', row['failed'])} ({row['wall_s']:.1f} s)",
                  file=sys.stderr, flush=True)
            rows.append(row)
    return rows


def _stop_error(r: object, t_s: float) -> float:
    t = r.time_s  # type: ignore[attr-defined]
    i = min(int(np.searchsorted(t, t_s)), t.size - 1)
    return float(r["car_position_error_m"][i])  # type: ignore[index]


def figure(results: dict[str, list[dict]]) -> Figure:
    fig = Figure(figsize=(10, 4.2), dpi=100)
    axes = fig.subplots(1, len(results), squeeze=False)[0]
    for ax, (name, rows) in zip(axes, results.items(), strict=True):
        for load in sorted({r["load_kg"] for r in rows}):
            pts = [(r["mu"], abs(r["slip_m"][0]) * 1e3) for r in rows
                   if r["load_kg"] == load and not r["failed"]]
            if pts:
                mu, slip = zip(*pts, strict=True)
                ax.semilogy(mu, np.maximum(slip, 1e-6), "o-", label=f"{load:g} kg")
            bad = [r["mu"] for r in rows if r["load_kg"] == load and r["failed"]]
            if bad:
                ax.semilogy(bad, [2e3] * len(bad), "x", color="k")
        ax.set_xlabel("rope–groove friction coefficient μ (–)")
        ax.set_ylabel("|slip| in trip 1 (mm; × = car left the shaft)")
        ax.set_title(name, fontsize=9)
        ax.set_ylim(1e-6, 5e3)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def table(name: str, rows: list[dict]) -> list[str]:
    lines = [f"### {name}", "",
             "| load (kg) | μ | e^(f·α) | slip trip 1 (mm) | slip trip 2 (mm) | car error at "
             "stop 1 (mm) | at stop 2 (mm) | friction energy (J) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["failed"]:
            lines.append(f"| {r['load_kg']:g} | {r['mu']:g} | {r['e_fa']:.3f} | "
                         f"failed: {r['failed']} | | | | |")
            continue
        s1, s2 = (r["slip_m"] + [math.nan])[:2]
        e1, e2 = r["stop_err_m"][:2]
        lines.append(f"| {r['load_kg']:g} | {r['mu']:g} | {r['e_fa']:.3f} | {1e3 * s1:+.3f} | "
                     f"{1e3 * s2:+.3f} | {1e3 * e1:+.3f} | {1e3 * e2:+.3f} | "
                     f"{r['friction_J']:.0f} |")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", nargs="*", default=[], help="machine files (default: thesis)")
    ap.add_argument("--out", default="docs/slip_study.md")
    args = ap.parse_args()
    machines = [ht.thesis_params()] + [ht.load_params(p) for p in args.params]
    results = {}
    for p in machines:
        results[p.source] = study(p, LOADS_KG, MUS)
    out = Path(args.out)
    fig_path = out.parent / "figures" / "slip_study.png"
    fig_path.parent.mkdir(parents=True, exist_ok=True)
    save_png(figure(results), fig_path)
    lines = ["# Slip study (generated by `tools/slip_study.py`)", "",
             "Thesis trips (down 49.7 m, back up), analytic model, slip coupling, equilibrium "
             "start, thesis speed loop. Slip s: + when the car side moves down relative to the "
             "sheave. Stop errors 1 s after the end of each trip. Groove and wrap as in the "
             "machine file; μ varied.", "", f"![slip vs μ](figures/{fig_path.name})", ""]
    for name, rows in results.items():
        lines += table(name, rows) + [""]
    write_atomic(out, lambda fh: fh.write("\n".join(lines)))
    print(f"wrote {out} and {fig_path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
