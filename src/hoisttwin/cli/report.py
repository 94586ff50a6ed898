"""``hoisttwin report`` (figures and report of saved runs) and ``hoisttwin replicate``."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from hoisttwin.cli.options import add_out, add_quiet, number

__all__ = ["register", "register_replicate", "cmd_report", "cmd_replicate"]


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``hoisttwin report`` on the CLI's sub-parsers (``parser.add_subparsers()``).

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The object returned by ``add_subparsers`` in :func:`hoisttwin.cli.build_parser`.

    Returns
    -------
    argparse.ArgumentParser
        The ``report`` parser (its ``func`` default is :func:`cmd_report`).
    """
    p = subparsers.add_parser(
        "report", help="figures (PNG) + self-contained report.html + report.md from run folders",
        description="Write the thesis' figures, virtual sensors, traction margin and ride "
                    "quality of saved runs ('hoisttwin run --out DIR') as PNGs, a "
                    "self-contained report.html and a report.md.")
    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR",
                   help="run folders (timeseries.csv + summary.json)")
    add_out(p)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--static", metavar="RUN_DIR",
                   help="static-profile run for Fig. 8 (default: a static RUN_DIR, else one "
                        "is simulated: analytic, zero start, thesis balance-torque error)")
    g.add_argument("--no-static", action="store_true",
                   help="no Fig. 8 (do not simulate a static run)")
    p.add_argument("--friction-coefficient", type=number("--friction-coefficient", "–"),
                   default=0.1, metavar="MU",
                   help="rope–groove friction coefficient μ (default 0.1, EN 81-50 loading)")
    p.add_argument("--groove", choices=("semicircular", "v"), default="semicircular",
                   help="groove shape (default semicircular, with undercut)")
    p.add_argument("--undercut-angle", type=number("--undercut-angle", "degrees"),
                   default=90.0, metavar="DEG", help="undercut angle β, degrees (default 90)")
    p.add_argument("--groove-angle", type=number("--groove-angle", "degrees"), default=30.0,
                   metavar="DEG", help="groove angle γ, degrees (default 30)")
    p.add_argument("--wrap-angle", type=number("--wrap-angle", "degrees"), default=180.0,
                   metavar="DEG", help="rope wrap angle α on the sheave, degrees (default 180)")
    p.add_argument("--friction-factor", type=number("--friction-factor", "–"), default=None,
                   metavar="F", help="groove friction factor f itself (overrides μ and groove)")
    add_quiet(p)
    p.set_defaults(func=cmd_report)
    return p


def _check_run_dir(text: str, option: str = "RUN_DIR") -> Path:
    from hoisttwin.params import ParameterError

    d = Path(text)
    if not d.is_dir():
        what = "does not exist" if not d.exists() else "is not a folder"
        raise ParameterError(f"{option} {text!r}: {what} (expected the output folder of "
                             "'hoisttwin run')")
    for name in ("timeseries.csv", "summary.json"):
        if not (d / name).is_file():
            raise ParameterError(f"{option} {text!r}: missing {name} (expected the output "
                                 "folder of 'hoisttwin run')")
    return d


def cmd_report(args: argparse.Namespace) -> int:
    """Run ``hoisttwin report`` (see :func:`add_report_parser`).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``report`` sub-command.

    Returns
    -------
    int
        Exit code, 0 on success.

    Raises
    ------
    ParameterError
        For a bad run folder, ``--out`` that is a file, a ``--static`` run of another
        profile, or invalid traction assumptions — the CLI turns it into one line, exit 2.
    """
    from hoisttwin.analysis.sensors import TractionAssumptions
    from hoisttwin.io.runs import load_run
    from hoisttwin.params import ParameterError
    from hoisttwin.viz.report import build_report, stderr_printer

    dirs = [_check_run_dir(d) for d in args.run_dirs]
    static_dir = _check_run_dir(args.static, "--static") if args.static else None
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {args.out!r}: exists and is not a folder")
    assumptions = TractionAssumptions(
        friction_coefficient=args.friction_coefficient, groove=args.groove,
        undercut_angle_rad=math.radians(args.undercut_angle),
        groove_angle_rad=math.radians(args.groove_angle),
        wrap_angle_rad=math.radians(args.wrap_angle), friction_factor=args.friction_factor)
    say = stderr_printer(not args.quiet)
    results = []
    for d in dirs:
        say(f"reading {d}")
        results.append(load_run(d))
    static = None
    if static_dir is not None:
        say(f"reading {static_dir} (static run)")
        static = load_run(static_dir)
        if static.scenario.profile_name != "static":
            raise ParameterError(f"--static {args.static!r}: is a {static.scenario.profile_name!r}"
                                 "-profile run; expected one of the 'static' profile "
                                 "(hoisttwin run --profile static)")
    names = [d.resolve().name for d in dirs]
    files = build_report(results, out, static, names=names, assumptions=assumptions,
                         simulate_static=not args.no_static, progress=not args.quiet)
    n_png = sum(1 for p in files.values() if p.suffix == ".png")
    print(f"report of {len(results)} run(s): {n_png} figures, report.html, report.md, "
          f"report.json -> {files['report_html'].parent}")
    return 0


def register_replicate(sub: Any) -> None:
    """Register ``hoisttwin replicate`` on the CLI's subparsers."""
    p = sub.add_parser("replicate", help="thesis replication report (numbers side by side)")
    add_out(p)
    add_quiet(p)
    p.set_defaults(func=cmd_replicate)


def cmd_replicate(args: argparse.Namespace) -> int:
    """CLI handler of ``hoisttwin replicate``."""
    from hoisttwin.analysis.replicate import replicate
    from hoisttwin.params import ParameterError

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {args.out!r}: exists and is not a folder")
    res = replicate(out, progress=not args.quiet)
    over = sum(1 for c in res["claims"] if c["deviation"] > 0.10)
    print(f"replication: {len(res['claims'])} claims, {over} deviate by more than 10 % "
          f"(explained in the report) -> {out / 'replication.md'}")
    return 0
