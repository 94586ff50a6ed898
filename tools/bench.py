"""Speed benchmark: one 50 s thesis case, every solver side by side in one run.

Usage::

    .venv/bin/python tools/bench.py [--case case1] [--repeats 3] [--out docs/benchmarks.md]
    .venv/bin/python tools/bench.py --sweep [--sweep-cases 64] [--sweep-duration 50]
    .venv/bin/python tools/bench.py --no-sweep

Rows: hoisttwin's analytic model (default LSODA with analytic Jacobian; Radau with it), what a
user would otherwise write on the same equations (scipy ``solve_ivp`` RK45 — the thesis'
ode45 — and LSODA without a Jacobian, default and tightened tolerances), and the MuJoCo twin
with its Python and its compiled (numba) callback. Each row: median wall time over the
repeats, real-time factor, and the largest car-position and rotor-angle error against a tight
reference (Radau, rtol 1e-10). All single runs are single-threaded on one core.

Then the compiled callback's one-time cost per process (:func:`first_call`), the sweep
benchmark (:func:`sweep_bench`: a 64-case load sweep with ``hoisttwin sweep``'s engine for
each path — analytic, MuJoCo with the Python callback, MuJoCo compiled — on 1 and 2 local
worker processes, wall time per case) and the issue's floors, met or not (:func:`floors`).
The whole is printed, written to ``--out`` and into README.md between the bench markers.

``--sweep`` runs only the sweep benchmark; it prints the table and changes no file.
``--no-sweep`` leaves it out of the full run.
"""

from __future__ import annotations

import argparse
import math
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
#: The heading from which docs/benchmarks.md keeps what other tools wrote.
KEEP_FROM = "## The plant core, side by side"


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


#: The analytic N-link row (the reference of the segmented MuJoCo rows).
SEGMENTED_ANALYTIC = "hoisttwin analytic — 20-link ropes (plant.core.chain), same case"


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


#: The sweep benchmark's paths: (label, model, callback).
SWEEP_PATHS = (("analytic", "analytic", "auto"), ("MuJoCo, Python callback", "mujoco", "python"),
               ("MuJoCo, compiled callback", "mujoco", "compiled"))


def sweep_bench(n_cases: int = 64, duration_s: float = 50.0,
                workers: tuple[int, ...] = (1, 2),
                paths: tuple[tuple[str, str, str], ...] = SWEEP_PATHS,
                per_case: dict | None = None) -> list[str]:
    """Per-case wall time of a load sweep for each path on 1 and 2 local workers (Markdown).

    Each run writes into a fresh temporary folder (the Parquet dataset and tables included, no
    figures), so the time is that of ``hoisttwin sweep --no-figures``. "Sim per case" is the
    median of the cases' own simulation wall times (``RunResult.wall_time_s``) in their
    workers. ``per_case`` (optional) receives ``{(label, workers): wall per case}``.
    """
    import tempfile

    from hoisttwin.analysis.sweep import Axis, build_sweep, run_sweep

    lines = [f"Sweep: {n_cases} load cases (0 … 1385 kg, thesis profile, {duration_s:g} s "
             f"each), dataset and tables written, no figures. Machine: {platform.machine()}, "
             f"{os.cpu_count()} cores, Python {platform.python_version()}.", "",
             "| path | workers | wall (s) | wall per case (s) | case in its worker, median (s) "
             "| simulation in its worker, median (s) | speed-up vs 1 worker |",
             "|---|---|---|---|---|---|---|"]
    for label, model, callback in paths:
        sw = build_sweep(Axis("load_kg", 0.0, 1385.0, n_cases), duration_s=duration_s,
                         model=model, callback=callback)
        base = None
        for w in workers:
            sims: list[float] = []
            with tempfile.TemporaryDirectory() as tmp:
                print(f"[bench] sweep of {n_cases} cases, {label}, on {w} worker(s) ...",
                      file=sys.stderr, flush=True)
                t0 = time.perf_counter()
                summary = run_sweep(sw, Path(tmp) / "sweep", workers=w,
                                    on_case=lambda rec, out=sims: out.append(
                                        rec.get("sim_wall_s") or math.nan))
                wall = time.perf_counter() - t0
            if summary["counts"]["done"] != n_cases:
                raise RuntimeError(f"sweep bench: {summary['counts']}")
            base = base or wall
            if per_case is not None:
                per_case[(label, w)] = wall / n_cases
            sim = statistics.median(sims) if sims else math.nan
            lines.append(f"| {label} | {w} | {wall:.2f} | {wall / n_cases:.3f} | "
                         f"{summary['per_case_wall_s']['median']:.3f} | {sim:.3f} | "
                         f"{base / wall:.2f} |")
    return lines


def first_call(repeats: int = 1) -> list[str]:
    """The compiled callback's one-time cost per process, cold (empty numba cache) and warm.

    Each measurement is a fresh process that builds one twin (which compiles or loads the
    kernel) and reports ``hoisttwin.plant.native.first_call_s``.
    """
    import tempfile

    code = ("import hoisttwin as ht; from hoisttwin.plant.mujoco_twin import MujocoTwin; "
            "from hoisttwin.plant import native; "
            "MujocoTwin(ht.build_case(case='case1', duration_s=0.1), callback='compiled'); "
            "print(native.first_call_s())")
    out = []
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("cold (empty numba cache: compile)", "warm (numba cache on disk: load)"):
            res = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                 capture_output=True, text=True)
            out.append(f"| {label} | {float(res.stdout.strip()):.2f} |")
    return ["", "Compiled callback, one-time cost per process (numba import, kernel compiled or "
            "loaded from numba's cache, entry point compiled; not part of any run's wall time):",
            "", "| first call | s |", "|---|---|", *out]


#: The issue's floors: real-time factors of single runs, and the sweep's per-case wall time
#: against "today's single run" of the issue (12.7× real time when it was written: 50 s /
#: 12.7 = 3.94 s), against the single Python-callback run measured before the compiled
#: callback (1.79 s, docs/benchmarks.md of that version) and against the one of this run.
FLOOR_MUJOCO_X, FLOOR_ANALYTIC_X, FLOOR_SWEEP_FRACTION = 30.0, 200.0, 1.0 / 3.0
ISSUE_SINGLE_RUN_X = 12.7
PYTHON_CALLBACK_BEFORE_S = 1.79


def floors(table: list, duration_s: float, per_case: dict) -> list[str]:
    """The floors, met or not, from this run's numbers (Markdown lines)."""
    wall = {name: w for name, w, *_ in table}

    def find(text: str) -> float:
        return next((w for n, w in wall.items() if text in n), math.nan)

    analytic = duration_s / find("LSODA + analytic Jacobian (default)")
    compiled = duration_s / find("compiled callback (default)")
    python_s = find("Euler 1.25e-4 s, Python callback")
    lines = ["", "Floors (issue 14), from the numbers above:", "",
             "| floor | measured | met |", "|---|---|---|",
             f"| single MuJoCo run ≥ {FLOOR_MUJOCO_X:g}× real time | {compiled:.1f}× "
             f"(compiled callback) | {'yes' if compiled >= FLOOR_MUJOCO_X else 'no'} |",
             f"| analytic run ≥ {FLOOR_ANALYTIC_X:g}× real time | {analytic:.1f}× | "
             f"{'yes' if analytic >= FLOOR_ANALYTIC_X else 'no'} |"]
    mj = {w: v for (label, w), v in per_case.items() if label == "MuJoCo, compiled callback"}
    if mj:
        best_w = min(mj, key=mj.get)
        best = mj[best_w]
        for ref, what in ((duration_s / ISSUE_SINGLE_RUN_X, "the single run when the issue "
                           f"was written ({ISSUE_SINGLE_RUN_X:g}× real time), the floor as "
                           "stated"),
                          (PYTHON_CALLBACK_BEFORE_S, "the single Python-callback run before "
                           "the compiled callback (stricter)"),
                          (python_s, "the single Python-callback run of this benchmark "
                           "(stricter)")):
            limit = FLOOR_SWEEP_FRACTION * ref
            lines.append(f"| MuJoCo sweep per case ≤ 1/3 of {what} ({ref:.2f} s → "
                         f"{limit:.2f} s) | {best:.2f} s ({best_w} workers) | "
                         f"{'yes' if best <= limit else 'no'} |")
    return lines


#: How the numbers are taken (the head of docs/benchmarks.md).
METHOD = """\
Method. Every row is measured in this one run, on this machine, side by side: single runs are
`hoisttwin.simulate` calls in this process (wall time of the whole call: twin or model built,
simulated, RunResult made), the median of the runs shown; the compiled callback's one-time
cost is measured in fresh processes (cold: an empty numba cache; warm: the cache the cold one
wrote) and is not in any run's wall time; the sweep rows run `hoisttwin sweep`'s engine
(`run_sweep`, dataset and tables written, no figures) on 1 and 2 local worker processes, and
"wall per case" is the sweep's wall time over its cases. The machine has 2 cores that other
work may share while the benchmark runs, so the 2-worker rows and their speed-up are the
noisiest numbers here. The floors of issue 14 are evaluated at the end from these numbers:
met or not, as measured.

The MuJoCo twin's step itself (MuJoCo's position and velocity stages, ~2.3 µs per step on
this machine for this 6-body model, 400 000 steps per 50 s run) is what remains with the
compiled callback, which costs ~0.1–0.2 µs per call against ~2 µs for the Python one; a single
MuJoCo run therefore cannot go much beyond ~50× real time at the default 1.25e-4 s step.
Stepping several twins in one process on threads (`hoisttwin.plant.native.step_many`) gives
the same parallelism as the sweep's worker processes on 2 cores (measured 1.45–1.75 µs per
case-step with 2–4 threads against 2.44 µs on one), so the sweep keeps its process pool.
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="case1")
    ap.add_argument("--repeats", type=int, default=3, help="runs per fast row (median)")
    ap.add_argument("--out", default="docs/benchmarks.md")
    ap.add_argument("--no-readme", action="store_true", help="do not update README.md")
    ap.add_argument("--sweep", action="store_true",
                    help="only the sweep benchmark (1 and 2 workers); prints, writes nothing")
    ap.add_argument("--no-sweep", action="store_true",
                    help="leave the sweep benchmark out of the full run")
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
        ("hoisttwin MuJoCo twin — Euler 1.25e-4 s, Python callback",
         ours(case, "mujoco", callback="python"), args.repeats),
        ("hoisttwin MuJoCo twin — Euler 1.25e-4 s, compiled callback (default)",
         ours(case, "mujoco", callback="compiled"), args.repeats),
        ("hoisttwin MuJoCo twin — Python callback, with per-step energy tracking",
         ours(case, "mujoco", track_energy=True, callback="python"), 1),
        ("hoisttwin MuJoCo twin — compiled callback, with per-step energy tracking",
         ours(case, "mujoco", track_energy=True, callback="compiled"), 1),
        (SLIP_ANALYTIC, ours(slip, "analytic"), args.repeats),
        ("hoisttwin MuJoCo twin — rope slip on, same case, Python callback",
         ours(slip, "mujoco", callback="python"), args.repeats),
        ("hoisttwin MuJoCo twin — rope slip on, same case, compiled callback",
         ours(slip, "mujoco", callback="compiled"), args.repeats),
        (SEGMENTED_ANALYTIC, ours(case, "analytic", rope="segments", rope_segments=20), 1),
        ("hoisttwin segmented MuJoCo twin — 20-link ropes, same case, Python callback",
         ours(case, "mujoco", rope="segments", rope_segments=20, callback="python"), 1),
        ("hoisttwin segmented MuJoCo twin — 20-link ropes, same case, compiled callback",
         ours(case, "mujoco", rope="segments", rope_segments=20, callback="compiled"), 1),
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
    seg_ref: dict = {}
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
        if "20-link ropes" in name:
            # N-link ropes against the analytic chain model (the lumped reference differs by
            # the ropes' self-weight stretch, docs/ropes.md §6).
            if name == SEGMENTED_ANALYTIC:
                seg_ref = out
                table.append((name, wall, reps, float("nan"), float("nan"),
                              "the reference of the next two rows"))
                continue
            against = (seg_ref["car"], seg_ref["rotor"])
            note = "error against the analytic chain run"
        elif "rope slip" in name:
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
    lines += first_call()
    per_case: dict = {}
    if not args.no_sweep:
        lines += ["", *sweep_bench(args.sweep_cases, args.sweep_duration, per_case=per_case)]
    lines += floors(table, dur, per_case)
    lines += cli_startup()
    text = "\n".join(lines) + "\n"
    print(text)
    out_path = Path(args.out)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    # Sections other tools keep in the same file (tools/bench_core.py's "The plant core")
    # survive a rewrite: everything from the first "## " heading that this run does not make.
    kept = ""
    if out_path.exists():
        old = out_path.read_text(encoding="utf-8")
        mark = old.find(KEEP_FROM)
        kept = "\n" + old[mark:] if mark >= 0 else ""
    write_atomic(out_path, lambda fh: fh.write(
        "# Benchmarks\n\nGenerated by `tools/bench.py` (`make bench`).\n\n" + METHOD + "\n"
        + text + kept))
    if not args.no_readme and README.exists():
        body = README.read_text(encoding="utf-8")
        if START in body and END in body:
            pre, rest = body.split(START, 1)
            _, post = rest.split(END, 1)
            write_atomic(README, lambda fh: fh.write(f"{pre}{START}\n{text}{END}{post}"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
