"""``hoisttwin sweep``: many load cases, locally or on a Dask cluster (docs/sweeps.md)."""

from __future__ import annotations

import argparse
import os
from typing import Any

from hoisttwin.cli.options import (
    add_callback_option,
    add_machine_options,
    add_model_option,
    add_out,
    add_quiet,
    add_run_options,
    fail,
)
from hoisttwin.constants import CONTROLLERS, COUPLINGS, PROFILES

__all__ = ["register", "cmd_sweep"]


def _whole(name: str, low: int) -> Any:
    def conv(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{name} = {text!r}: expected a whole number ≥ {low}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected a whole number ≥ "
                                             f"{low}")
        return value
    conv.__name__ = name
    return conv


def register(sub: Any) -> argparse.ArgumentParser:
    """Register ``hoisttwin sweep`` on the CLI's sub-parsers."""
    p = sub.add_parser(
        "sweep", help="many cases (grid or random sample) -> Parquet dataset, case table, "
                      "figures",
        description="Run a grid (or a random sample) of cases over loads, machine-file keys, "
                    "couplings and scenarios, locally in processes or on a Dask cluster; "
                    "write one Parquet dataset of all time series, cases.parquet/.csv with "
                    "each case's inputs and key figures, summary.json and figures. A rerun "
                    "into the same --out skips finished cases and retries failed ones.")
    p.add_argument("--loads", required=True, metavar="A:B:N",
                   help="loads in the car: N evenly spaced values from A to B kg inclusive "
                        "(or one value A), e.g. 0:1385:64")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=A:B:N",
                   help="vary a machine-file key, e.g. rope.youngs_modulus_Pa=1.8e11:2.2e11:5 "
                        "(repeatable; the grid is every combination)")
    p.add_argument("--sample", type=_whole("--sample", 1), metavar="N",
                   help="instead of the grid, N random points, uniform over the ranges "
                        "(A:B is enough)")
    p.add_argument("--seed", type=_whole("--seed", 0), default=0, metavar="S",
                   help="seed of --sample (default 0: the same sample every time)")
    p.add_argument("--coupling", action="append", choices=COUPLINGS, metavar="NAME",
                   help=f"rope–sheave coupling, repeatable ({', '.join(COUPLINGS)}; default "
                        f"{COUPLINGS[0]})")
    p.add_argument("--profile", action="append", choices=PROFILES, metavar="NAME",
                   help=f"scenario: reference profile, repeatable ({', '.join(PROFILES)}; "
                        "default thesis)")
    p.add_argument("--controller", choices=CONTROLLERS, default="thesis",
                   help="drive controller of every case (default thesis; docs/control.md)")
    add_run_options(p, profile=False)
    add_machine_options(p, coupling=False)
    add_model_option(p)
    add_callback_option(p)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=_whole("--workers", 1), metavar="N",
                   help="local worker processes (default: one per core; 1 runs in this "
                        "process)")
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask distributed cluster: scheduler address "
                        "(tcp://host:8786) or scheduler file")
    add_out(p, what="sweep folder (created; a rerun resumes it)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace a sweep of another definition in --out")
    p.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    add_quiet(p)
    p.set_defaults(func=cmd_sweep)
    return p


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run ``hoisttwin sweep``: exit 0 when every case is done, 1 if some failed."""
    from hoisttwin.analysis.sweep import build_sweep, parse_range
    from hoisttwin.params import ParameterError

    loads = parse_range("--loads", args.loads, need_count=args.sample is None)
    axes = []
    for text in args.vary:
        key, sep, rng = text.partition("=")
        if not sep or not key.strip() or not rng.strip():
            fail(f"--vary {text!r}: expected KEY=A:B:N, e.g. rope.youngs_modulus_Pa="
                 "1.8e11:2.2e11:5")
        axes.append(parse_range("--vary", rng, key.strip(), need_count=args.sample is None,
                                shown=text))
    sweep = build_sweep(loads, axes, couplings=args.coupling or ("noslip",),
                        scenarios=args.profile or ("thesis",), model=args.model,
                        params=args.params, overrides=dict(args.set), start=args.start,
                        balance_torque_error_N_m=args.balance_torque_error,
                        duration_s=args.duration, sample_interval_s=args.sample_interval,
                        sample=args.sample, seed=args.seed, controller=args.controller,
                        callback=args.callback)
    from hoisttwin.analysis.sweep import run_sweep
    from hoisttwin.io.dataset import SweepFolder

    folder = SweepFolder(args.out)
    # The lock covers the figures and the summary written after the cases, too.
    folder.check_output(inputs=[i for i in (args.params, args.scheduler)
                                if i and os.path.lexists(i)])
    # A sweep writes its folder in place: an interrupt keeps what it wrote (to resume).
    from hoisttwin.cli.boundary import written_in_place

    written_in_place(lambda: f"the sweep folder {str(args.out)!r} is kept as far as it got "
                     "(rerun the same command to resume)"
                     if folder.definition_file.is_file() else None)
    with folder.lock():
        summary = run_sweep(sweep, args.out, workers=args.workers, scheduler=args.scheduler,
                            overwrite=args.overwrite, progress=not args.quiet)
        figures: dict[str, Any] = {}
        if not args.no_figures:
            from hoisttwin.viz.sweep_figures import sweep_figures

            try:
                figures = sweep_figures(args.out)
            except ParameterError as exc:
                fail(str(exc))
            summary["files"]["figures"] = sorted(str(p.relative_to(args.out)) for p in
                                                 figures.values())
            folder.write_summary(summary)
    c = summary["counts"]
    per = summary["wall_per_case_s"]
    w = summary["workers"]
    how = f"{w['count']} Dask worker thread(s)" if w["kind"] == "dask" else \
        ("this process" if w["kind"] == "serial" else f"{w['count']} processes")
    ran = (f"{c['ran_this_time']} run now in {summary['wall_time_s']:.1f} s"
           + (f", {per:.3g} s per case on {how}" if per else "")) if c["ran_this_time"] \
        else "nothing left to run"
    print(f"sweep: {c['cases']} cases, {c['done']} done, {c['failed']} failed "
          f"({ran}; {c['skipped_already_done']} already done); {len(figures)} figures "
          f"-> {args.out}")
    damaged = summary.get("resume", {}).get("damaged_rerun") or []
    if damaged:
        print(f"  re-ran {len(damaged)} case(s) whose partition failed its SHA-256: "
              f"{', '.join(damaged[:5])}{' …' if len(damaged) > 5 else ''}")
    for f in summary["failures"][:5]:
        print(f"  failed {f['case_id']}: {f['error']}")
    if len(summary["failures"]) > 5:
        print(f"  … {len(summary['failures']) - 5} more in cases.csv")
    return 0 if c["failed"] == 0 and c["pending"] == 0 else 1
