"""The main job (`make run`): the three thesis load cases, written under outputs/.

For each load case (0, 320, 665 kg), thesis profile, equilibrium start, 50 s:
  outputs/<case>-mujoco/    the MuJoCo twin     (timeseries.csv, summary.json)
  outputs/<case>-analytic/  the analytic model  (same files)
and outputs/crosscheck.md, the largest differences between the two; then the thesis
replication report (outputs/replication/, copied to docs/replication.md + docs/figures/),
the report of the three MuJoCo runs (outputs/report/report.html) and, if an off-screen GL
backend is available, an animation of load case 1 (outputs/case1.mp4).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

import hoisttwin as ht
from hoisttwin.analysis.crosscheck import TOLERANCES
from hoisttwin.files import StagedOutput, write_atomic
from hoisttwin.viz.replication import replicate
from hoisttwin.viz.report import build_report

DOCS = Path(__file__).resolve().parents[1] / "docs"

CASES = ("case1", "case2", "case3")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="outputs", help="output folder (default outputs)")
    args = ap.parse_args()
    out = Path(args.out)
    lines = ["# MuJoCo twin vs analytic model, thesis load cases", "",
             "| case | column | max abs diff | tolerance | ok |", "|---|---|---|---|---|"]
    ok_all = True
    t0 = time.perf_counter()
    mujoco_runs = []
    for case in CASES:
        sc = ht.build_case(case=case)
        res = {}
        for model in ("mujoco", "analytic"):
            r = ht.simulate(sc, model, progress=True)
            # Each folder is replaced as a whole (the run folder of an earlier `make run`,
            # with its animation, included): complete, or the old one is kept.
            with StagedOutput(out / f"{case}-{model}", overwrite=True) as folder:
                r.save(folder)
            res[model] = r
            if model == "mujoco":
                mujoco_runs.append(r)
            print(f"[run] {case} {model}: {r.wall_time_s:.2f} s wall "
                  f"({sc.duration_s / r.wall_time_s:.0f}x real time) -> {out}/{case}-{model}",
                  file=sys.stderr)
        for col, tol in TOLERANCES.items():
            d = float(abs(res["mujoco"][col] - res["analytic"][col]).max())
            ok_all &= d <= tol
            verdict = "yes" if d <= tol else "NO"
            lines.append(f"| {case} | {col} | {d:.3e} | {tol:.1e} | {verdict} |")
    write_atomic(out / "crosscheck.md", lambda fh: fh.write("\n".join(lines) + "\n"))
    with StagedOutput(out / "replication", overwrite=True) as folder:
        rep = replicate(folder)
    figs = DOCS / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    md = (out / "replication" / "replication.md").read_text(encoding="utf-8")
    for f in rep["files"]:
        if f.suffix == ".png":
            shutil.copyfile(out / "replication" / f.name, figs / f.name)
            md = md.replace(f"]({f.name})", f"](figures/{f.name})")
    write_atomic(DOCS / "replication.md", lambda fh: fh.write(md))
    with StagedOutput(out / "report", overwrite=True) as folder:
        build_report(mujoco_runs, folder, progress=True)
    print(f"[run] report -> {out / 'report' / 'report.html'}", file=sys.stderr)
    print(f"[run] done in {time.perf_counter() - t0:.1f} s; cross-check "
          f"{'passed' if ok_all else 'FAILED'} -> {out}/crosscheck.md", file=sys.stderr)
    return 0 if ok_all else 1


if __name__ == "__main__":
    raise SystemExit(main())
