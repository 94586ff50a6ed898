"""``hoisttwin run``, ``cases``, ``params`` and ``crosscheck``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from hoisttwin.cli.options import (
    add_case_group,
    add_machine_options,
    add_model_option,
    add_out,
    add_quiet,
    add_run_options,
    fail,
    scenario_from_args,
)

__all__ = ["register_run", "register_cases", "register_params", "register_crosscheck"]


def _check_out(out: str) -> Path:
    path = Path(out)
    if path.exists() and not path.is_dir():
        fail(f"--out {out!r}: exists and is not a folder")
    return path


def cmd_run(args: argparse.Namespace) -> int:
    """Simulate one case and write ``timeseries.csv`` + ``summary.json``."""
    from hoisttwin.plant.simulate import simulate

    scenario = scenario_from_args(args)
    out = _check_out(args.out)
    result = simulate(scenario, args.model, progress=not args.quiet)
    files = result.save(out)
    kf = result.summary()["key_figures"]
    err = kf["car_position_error_m"]
    print(f"{args.model} {scenario.label}: {scenario.duration_s:g} s simulated in "
          f"{result.wall_time_s:.2f} s; car position error {1e3 * err['min']:+.3f} … "
          f"{1e3 * err['max']:+.3f} mm -> {files['timeseries'].parent}")
    return 0


def cmd_cases(args: argparse.Namespace) -> int:
    """List the named load cases of a machine file."""
    from hoisttwin.params import load_params, thesis_params

    p = load_params(args.params) if args.params else thesis_params()
    print(f"# load cases of {p.source} (max load {p.car.max_load_kg:g} kg)")
    print(f"{'name':<10} {'load_kg':>8}")
    for name, load in p.cases.items():
        print(f"{name:<10} {load:>8g}")
    return 0


def cmd_params(args: argparse.Namespace) -> int:
    """Print the shipped machine file."""
    from hoisttwin.params import thesis_params_text

    sys.stdout.write(thesis_params_text())
    return 0


def cmd_crosscheck(args: argparse.Namespace) -> int:
    """Run both backends on one case; exit 1 if any column differs beyond its tolerance."""
    from hoisttwin.analysis.crosscheck import crosscheck, format_table

    report = crosscheck(scenario_from_args(args), progress=not args.quiet)
    print(format_table(report))
    return 0 if report["pass"] else 1


def _case_options(p: argparse.ArgumentParser) -> None:
    add_case_group(p)
    add_run_options(p)
    add_machine_options(p)


def register_run(sub: Any) -> None:  # noqa: D103
    p = sub.add_parser("run", help=HELP["run"])
    _case_options(p)
    add_out(p)
    add_quiet(p)
    add_model_option(p)
    p.set_defaults(func=cmd_run)


def register_cases(sub: Any) -> None:  # noqa: D103
    p = sub.add_parser("cases", help=HELP["cases"])
    p.add_argument("--params", metavar="FILE", help="machine parameter file (TOML)")
    p.set_defaults(func=cmd_cases)


def register_params(sub: Any) -> None:  # noqa: D103
    p = sub.add_parser("params", help=HELP["params"])
    p.set_defaults(func=cmd_params)


def register_crosscheck(sub: Any) -> None:  # noqa: D103
    p = sub.add_parser("crosscheck", help=HELP["crosscheck"])
    _case_options(p)
    add_quiet(p)
    p.set_defaults(func=cmd_crosscheck)


HELP = {
    "run": "simulate one case and write timeseries.csv + summary.json",
    "cases": "list the named load cases",
    "params": "print the shipped parameter file (copy it to edit)",
    "crosscheck": "run both models and compare them",
}
