"""Side-by-side speed of this checkout against an earlier commit: the plant-core benchmark.

Usage::

    .venv/bin/python tools/bench_core.py --base c23af8f [--repeats 5] [--out FILE.md]

The earlier commit is checked out as a detached git worktree in a temporary folder and run
with this checkout's virtual environment (``PYTHONPATH`` set to its ``src``), so both sides
use the same Python, numpy, scipy, MuJoCo and numba. Each row is timed in a fresh process
per repeat (the compiled kernels come from numba's disk cache, compiled in a warm-up run
first), alternating base and head so that load on the machine hits both alike; the time is
the simulation's own wall time as the run reports it (``summary.json``), without start-up.
Quoted: medians, and the ratio of the medians.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: (label, CLI arguments after ``run``)
ROWS = (
    ("analytic, thesis case 1 (50 s)", ["--case", "case1"]),
    ("MuJoCo compiled, thesis case 1 (50 s)", ["--case", "case1", "--model", "mujoco"]),
    ("MuJoCo, emergency stop down (events, 12 s)",
     ["--scenario", "emergency_stop_down", "--model", "mujoco"]),
)


def run_once(src: Path, args: list[str], out: Path) -> tuple[float, float, str]:
    """(wall s, simulated s, callback) of one run of the CLI from the sources in ``src``."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    subprocess.run([sys.executable, "-m", "hoisttwin", "run", *args, "--quiet", "--overwrite",
                    "--out", str(out)], check=True, env=env, stdout=subprocess.DEVNULL)
    s = json.loads((out / "summary.json").read_text("utf-8"))
    return (float(s["wall_time_s"]), float(s["scenario"]["duration_s"]),
            s["solver"].get("callback", "-"))


def main() -> int:  # noqa: D103
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="the earlier commit (hash or ref)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", type=Path, help="write the Markdown table here")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base),
                        a.base], check=True, capture_output=True)
        try:
            sides = {"base": base / "src", "head": ROOT / "src"}
            rows = []
            for label, args in ROWS:
                times: dict[str, list[float]] = {"base": [], "head": []}
                info = {}
                for side, src in sides.items():  # warm-up: numba compiles into its cache
                    run_once(src, args, Path(tmp) / f"out-{side}")
                for _ in range(a.repeats):
                    for side, src in sides.items():
                        wall, dur, cb = run_once(src, args, Path(tmp) / f"out-{side}")
                        times[side].append(wall)
                        info[side] = (dur, cb)
                med = {k: statistics.median(v) for k, v in times.items()}
                rows.append((label, med, info))
                print(f"{label}: base {med['base']:.3f} s ({info['base'][1]}), head "
                      f"{med['head']:.3f} s ({info['head'][1]}), ratio "
                      f"{med['base'] / med['head']:.2f}", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(base)], check=False, capture_output=True)
    lines = [f"| run | base {a.base} (s, × real time, callback) | this checkout (s, × real "
             "time, callback) | speed-up |", "|---|---|---|---|"]
    for label, med, info in rows:
        cells = [f"{med[k]:.3f} s, {info[k][0] / med[k]:.0f}×, {info[k][1]}"
                 for k in ("base", "head")]
        lines.append(f"| {label} | {cells[0]} | {cells[1]} | "
                     f"{med['base'] / med['head']:.2f}× |")
    text = "\n".join(lines) + f"\n\nMedians of {a.repeats} runs each, alternating.\n"
    print(text)
    if a.out:
        a.out.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
