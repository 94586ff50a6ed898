"""Speed benchmark: one 50 s thesis case, every solver side by side in one run.

Usage::

    .venv/bin/python tools/bench.py [--case case1] [--repeats 3] [--out docs/benchmarks.md]
    .venv/bin/python tools/bench.py --sweep [--sweep-cases 64] [--sweep-duration 50]

Rows: hoisttwin's analytic model (default LSODA with analytic Jacobian; Radau with it), what a
user would otherwise write on the same equations (scipy ``solve_ivp`` RK45 — the thesis'
ode45 — and LSODA without a Jacobian, default and tightened tolerances), and the MuJoCo twin
with its Python callback. Each row: median wall time over the repeats, real-time factor, and
the largest car-position and rotor-angle error against a tight reference (Radau, rtol 1e-10).
The table is printed, written to ``--out`` and into README.md between the bench markers.
All runs are single-threaded Python on one core.

``--sweep`` runs only the sweep benchmark (:func:`sweep_bench`): a load sweep of
``--sweep-cases`` analytic cases (0 … 1385 kg, thesis profile) with ``hoisttwin sweep``'s
engine on 1 and 2 local worker processes, wall time per case; it prints a table and changes
no file.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import hoisttwin as ht
from hoisttwin.files import write_atomic
from hoisttwin.plant.analytic import STATE_INDEX, AnalyticModel, SolverSettings
from hoisttwin.plant.sampling import sample_times

README = Path(__file__).resolve().parents[1] / "README.md"
START, END = "<!-- bench:start -->", "<!-- bench:end -->"


def naive(case: ht.Scenario, method: str, rtol: float, atol: float,
          max_step: float = np.inf) -> Callable[[], dict]:
    """solve_ivp on the same right-hand side, no Jacobian, no restarts, as a user would."""
    model = AnalyticModel(case)
    t = sample_times(case)

    def go() -> dict:
        sol = solve_ivp(model.rhs, (0.0, case.duration_s), model.initial_state(), method=method,
                        t_eval=t, rtol=rtol, atol=atol, max_step=max_step)
        if not sol.success:
            raise RuntimeError(sol.message)
        return {"car": sol.y[STATE_INDEX["q4"]], "rotor": sol.y[STATE_INDEX["q3"]]}
    return go


#: Friction coefficient of the slip rows, and the name of the analytic slip row.
SLIP_MU = 0.145
SLIP_ANALYTIC = "hoisttwin analytic — rope slip on (capstan stick/slip), case1 at μ = 0.145"


def ours(case: ht.Scenario, model: str, **opts: object) -> Callable[[], dict]:
    def go() -> dict:
        r = ht.simulate(case, model, **opts)
        return {"car": r["car_position_m"], "rotor": r["rotor_angle_rad"]}
    return go


def cli_startup(repeats: int = 5) -> list[str]:
    """Median wall time of the light commands (the parser must not import numpy & co.)."""
    exe = Path(sys.executable).with_name("hoisttwin")
    cmd0 = [str(exe)] if exe.exists() else [sys.executable, "-m", "hoisttwin"]
    lines = ["", "Command-line start-up (median of "
             f"{repeats} runs each, wall time of the whole process):", "",
             "| command | median (s) | min (s) | max (s) |", "|---|---|---|---|"]
    for args in (["--help"], ["cases"], ["params"]):
        walls = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            subprocess.run([*cmd0, *args], check=True, stdout=subprocess.DEVNULL)
            walls.append(time.perf_counter() - t0)
        lines.append(f"| `hoisttwin {' '.join(args)}` | {statistics.median(walls):.3f} | "
                     f"{min(walls):.3f} | {max(walls):.3f} |")
    return lines


def sweep_bench(n_cases: int = 64, duration_s: float = 50.0,
                workers: tuple[int, ...] = (1, 2)) -> list[str]:
    """Per-case wall time of an analytic load sweep on 1 and 2 local workers (Markdown lines).

    Each run writes into a fresh temporary folder (the Parquet dataset and tables included, no
    figures), so the time is that of ``hoisttwin sweep --no-figures``.
    """
    import tempfile

    from hoisttwin.analysis.sweep import Axis, build_sweep, run_sweep

    sw = build_sweep(Axis("load_kg", 0.0, 1385.0, n_cases), duration_s=duration_s)
    lines = [f"Sweep: {n_cases} analytic load cases (0 … 1385 kg, thesis profile, "
             f"{duration_s:g} s each), dataset and tables written, no figures. Machine: "
             f"{platform.machine()}, {os.cpu_count()} cores, Python "
             f"{platform.python_version()}.", "",
             "| workers | wall (s) | wall per case (s) | mean case time in its worker (s) "
             "| speed-up |", "|---|---|---|---|---|"]
    base = None
    for w in workers:
        with tempfile.TemporaryDirectory() as tmp:
            print(f"[bench] sweep of {n_cases} cases on {w} worker(s) ...", file=sys.stderr,
                  flush=True)
            t0 = time.perf_counter()
            summary = run_sweep(sw, Path(tmp) / "sweep", workers=w)
            wall = time.perf_counter() - t0
        if summary["counts"]["done"] != n_cases:
            raise RuntimeError(f"sweep bench: {summary['counts']}")
        base = base or wall
        lines.append(f"| {w} | {wall:.2f} | {wall / n_cases:.3f} | "
                     f"{summary['per_case_wall_s']['mean']:.3f} | {base / wall:.2f} |")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="case1")
    ap.add_argument("--repeats", type=int, default=3, help="runs per fast row (median)")
    ap.add_argument("--out", default="docs/benchmarks.md")
    ap.add_argument("--no-readme", action="store_true", help="do not update README.md")
    ap.add_argument("--sweep", action="store_true",
                    help="only the sweep benchmark (1 and 2 workers); prints, writes nothing")
    ap.add_argument("--sweep-cases", type=int, default=64, help="cases of --sweep")
    ap.add_argument("--sweep-duration", type=float, default=50.0,
                    help="simulated time per case of --sweep, s")
    args = ap.parse_args()
    if args.sweep:
        print("\n".join(sweep_bench(args.sweep_cases, args.sweep_duration)))
        return 0
    case = ht.build_case(case=args.case)
    # The slip coupling at a friction where the empty car slips and sticks again (13.9 mm).
    slip = ht.build_case(case=args.case, coupling="slip",
                         overrides={"traction.friction_coefficient": SLIP_MU})
    print("[bench] tight reference (Radau rtol 1e-10) ...", file=sys.stderr)
    ref = ht.simulate(case, settings=SolverSettings("radau", 1e-10, 0.01))
    rows: list[tuple[str, Callable[[], dict], int]] = [
        ("hoisttwin analytic — LSODA + analytic Jacobian (default)", ours(case, "analytic"),
         args.repeats),
        ("hoisttwin analytic — Radau + analytic Jacobian, rtol 1e-6",
         ours(case, "analytic", settings=SolverSettings("radau", 1e-6)), args.repeats),
        ("hoisttwin MuJoCo twin — Euler 1.25e-4 s, Python callback (default)",
         ours(case, "mujoco"), args.repeats),
        ("hoisttwin MuJoCo twin — same, with per-step energy tracking",
         ours(case, "mujoco", track_energy=True), 1),
        (SLIP_ANALYTIC, ours(slip, "analytic"), args.repeats),
        ("hoisttwin MuJoCo twin — rope slip on, same case", ours(slip, "mujoco"), args.repeats),
        ("naive: solve_ivp RK45 (ode45), default tolerances", naive(case, "RK45", 1e-3, 1e-6),
         1),
        ("naive: solve_ivp RK45 (ode45), rtol 1e-6 atol 1e-9", naive(case, "RK45", 1e-6, 1e-9),
         1),
        ("naive: solve_ivp LSODA, no Jacobian, default tolerances",
         naive(case, "LSODA", 1e-3, 1e-6), 1),
        ("naive: solve_ivp LSODA, no Jacobian, rtol 1e-6 atol 1e-9",
         naive(case, "LSODA", 1e-6, 1e-9), 1),
        ("naive: solve_ivp LSODA, no Jacobian, rtol 1e-6 atol 1e-9, max_step 0.01 s",
         naive(case, "LSODA", 1e-6, 1e-9, 0.01), 1),
    ]
    table = []
    slip_ref: dict = {}
    for name, fn, reps in rows:
        walls, out = [], None
        for k in range(reps):
            print(f"[bench] {name} ({k + 1}/{reps}) ...", file=sys.stderr, flush=True)
            t0 = time.perf_counter()
            try:
                out = fn()
            except Exception as exc:  # a failing naive solver is a result too
                out = {"error": f"{type(exc).__name__}: {exc}"}
            walls.append(time.perf_counter() - t0)
        wall = statistics.median(walls)
        if "error" in out:
            table.append((name, wall, reps, float("nan"), float("nan"), out["error"]))
            continue
        note = ""
        if "rope slip" in name:
            # A slip run against the analytic slip run (a tight slip reference is costly).
            if name == SLIP_ANALYTIC:
                slip_ref = out
                table.append((name, wall, reps, float("nan"), float("nan"),
                              f"μ = {SLIP_MU:g}: the reference of the next row"))
                continue
            against = (slip_ref["car"], slip_ref["rotor"])
            note = "error against the analytic slip run"
        else:
            against = (ref["car_position_m"], ref["rotor_angle_rad"])
        ec = float(np.max(np.abs(out["car"] - against[0])))
        er = float(np.max(np.abs(out["rotor"] - against[1])))
        table.append((name, wall, reps, ec, er, note))

    dur = case.duration_s
    head = (f"Case {args.case} (thesis profile, equilibrium start), {dur:g} s simulated, "
            f"sampled every 5 ms. Machine: {platform.machine()}, {os.cpu_count()} cores "
            f"(one used), Python {platform.python_version()}. Wall time: median of the runs "
            f"shown. Error: largest difference from Radau at rtol 1e-10 over the whole run.")
    lines = [head, "", "| solver | wall (s) | runs | × real time | max car-position error (m) "
             "| max rotor-angle error (rad) | note |", "|---|---|---|---|---|---|---|"]
    for name, wall, reps, ec, er, note in table:
        lines.append(f"| {name} | {wall:.2f} | {reps} | {dur / wall:.1f} | {ec:.1e} | "
                     f"{er:.1e} | {note} |")
    lines += ["", "A solver that is never made to sample the reference can step over it: started "
              "at equilibrium, LSODA with tight tolerances takes one step across the whole run "
              "(4 right-hand-side calls) and returns a car that never moved, reporting success. "
              "hoisttwin restarts its solver at every jerk breakpoint of the reference."]
    lines += cli_startup()
    text = "\n".join(lines) + "\n"
    print(text)
    out_path = Path(args.out)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(out_path, lambda fh: fh.write(
        "# Benchmarks\n\nGenerated by `tools/bench.py` (`make bench`).\n\n" + text))
    if not args.no_readme and README.exists():
        body = README.read_text(encoding="utf-8")
        if START in body and END in body:
            pre, rest = body.split(START, 1)
            _, post = rest.split(END, 1)
            write_atomic(README, lambda fh: fh.write(f"{pre}{START}\n{text}{END}{post}"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
