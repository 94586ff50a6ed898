"""``hoisttwin report`` (figures and report of saved runs) and ``hoisttwin replicate``."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any

from hoisttwin.cli.options import add_out, add_overwrite, add_quiet, number, staged_out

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
    add_overwrite(p)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--static", metavar="RUN_DIR",
                   help="static-profile run for Fig. 8 (default: a static RUN_DIR, else one "
                        "is simulated: analytic, zero start, thesis balance-torque error)")
    g.add_argument("--no-static", action="store_true",
                   help="no Fig. 8 (do not simulate a static run)")
    p.add_argument("--friction-coefficient", type=number("--friction-coefficient", "–"),
                   default=None, metavar="MU",
                   help="μ of the running traction margin (default: the machine file's "
                        "[traction], 0.1 for the thesis machine)")
    p.add_argument("--groove", choices=("semicircular", "v", "v_unhardened"), default=None,
                   help="groove shape (default: the machine file's)")
    p.add_argument("--undercut-angle", type=number("--undercut-angle", "degrees"),
                   default=None, metavar="DEG",
                   help="undercut angle β, degrees, ≤ 105 (default: the machine file's)")
    p.add_argument("--groove-angle", type=number("--groove-angle", "degrees"), default=None,
                   metavar="DEG", help="groove angle γ, degrees, ≥ 25 (semicircular) or ≥ 35 "
                                       "(V) (default: the machine file's)")
    p.add_argument("--wrap-angle", type=number("--wrap-angle", "degrees"), default=None,
                   metavar="DEG", help="rope wrap angle α on the sheave, degrees (default: the "
                                       "machine file's)")
    p.add_argument("--friction-factor", type=number("--friction-factor", "–"), default=None,
                   metavar="F", help="groove friction factor f itself (overrides μ and groove "
                                     "for the running margin)")
    p.add_argument("--no-thesis-setting", action="store_true",
                   help="do not simulate the thesis setting (zero start + balance-torque "
                        "error) beside each run's 'cf. thesis' figures")
    add_quiet(p)
    p.set_defaults(func=cmd_report)
    return p


def _check_traction_options(args: argparse.Namespace) -> None:
    """Traction options within the machine file's bounds (:class:`~hoisttwin.params.
    TractionParams`), so that e^(f·α) cannot overflow: μ ≤ 2, f ≤ 2·(f/μ of the groove),
    α ≤ 720° (options that a version of ``report`` does not have are skipped)."""
    from hoisttwin.params import ParameterError

    bounds = {"friction_coefficient": ("--friction-coefficient", 0.0, 2.0, ""),
              "friction_factor": ("--friction-factor", 0.0, 10.0, ""),
              "wrap_angle": ("--wrap-angle", 0.0, 720.0, " degrees"),
              "undercut_angle": ("--undercut-angle", 0.0, 180.0, " degrees"),
              "groove_angle": ("--groove-angle", 0.0, 180.0, " degrees")}
    for attr, (option, low, high, unit) in bounds.items():
        value = getattr(args, attr, None)
        if value is None or not isinstance(value, (int, float)):
            continue
        if not low <= value <= high:
            raise ParameterError(f"{option} {value:g}: expected {low:g} to {high:g}{unit} "
                                 "(the machine file's [traction] bounds)")


def _check_run_dir(text: str, option: str = "RUN_DIR") -> Path:
    from hoisttwin.params import ParameterError

    d = Path(text)
    if not d.is_dir():
        what = "does not exist" if not d.exists() else "is not a folder"
        raise ParameterError(f"{option} {text!r}: {what} (expected the output folder of "
                             "'hoisttwin run')")
    from hoisttwin.io.dataset import is_dataset_case

    if is_dataset_case(d):  # one case of a sweep dataset (OUT/dataset/case=c0007)
        return d
    for name in ("timeseries.csv", "summary.json"):
        # lexists, not is_file: a FIFO or a device under the name is refused by load_run
        # with what it is (and never opened).
        if not os.path.lexists(d / name):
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
    from hoisttwin.io.runs import load_run
    from hoisttwin.params import ParameterError
    from hoisttwin.viz.report import build_report, stderr_printer

    dirs = [_check_run_dir(d) for d in args.run_dirs]
    static_dir = _check_run_dir(args.static, "--static") if args.static else None
    _check_traction_options(args)
    def rad(deg: float | None) -> float | None:
        return None if deg is None else math.radians(deg)

    # Overrides of the machine file's [traction] section (None: keep the file's value).
    overrides = {"friction_coefficient": args.friction_coefficient, "groove": args.groove,
                 "undercut_angle_rad": rad(args.undercut_angle),
                 "groove_angle_rad": rad(args.groove_angle),
                 "wrap_angle_rad": rad(args.wrap_angle), "friction_factor": args.friction_factor}
    # build_report applies them to each run's own machine file and refuses bad values
    # before it writes anything.
    say = stderr_printer(not args.quiet)
    # The name is checked and a hidden sibling folder made before anything is read; the
    # folder is renamed to --out when the report is complete (removed on any failure).
    with staged_out(args, inputs=[*dirs, static_dir]) as folder:
        results = []
        for d in dirs:
            say(f"reading {d}")
            results.append(load_run(d))
        static = None
        if static_dir is not None:
            say(f"reading {static_dir} (static run)")
            static = load_run(static_dir)
            if static.scenario.profile_name != "static":
                raise ParameterError(f"--static {args.static!r}: is a "
                                     f"{static.scenario.profile_name!r}-profile run; expected "
                                     "one of the 'static' profile (hoisttwin run --profile "
                                     "static)")
        names = [d.resolve().name for d in dirs]
        files = build_report(results, folder, static, names=names,
                             traction_overrides=overrides, simulate_static=not args.no_static,
                             thesis_setting=not getattr(args, "no_thesis_setting", False),
                             progress=not args.quiet)
    n_png = sum(1 for p in files.values() if p.suffix == ".png")
    print(f"report of {len(results)} run(s): {n_png} figures, report.html, report.md, "
          f"report.json -> {args.out}")
    return 0


def register_replicate(sub: Any) -> None:
    """Register ``hoisttwin replicate`` on the CLI's subparsers."""
    p = sub.add_parser("replicate", help="thesis replication report (numbers side by side)")
    add_out(p)
    add_overwrite(p)
    add_quiet(p)
    p.set_defaults(func=cmd_replicate)


def cmd_replicate(args: argparse.Namespace) -> int:
    """CLI handler of ``hoisttwin replicate``."""
    from hoisttwin.viz.replication import replicate

    with staged_out(args) as folder:  # renamed to --out when complete
        res = replicate(folder, progress=not args.quiet)
    over = sum(1 for c in res["claims"] if c["deviation"] > 0.10)
    print(f"replication: {len(res['claims'])} claims, {over} deviate by more than 10 % "
          f"(explained in the report) -> {Path(args.out) / 'replication.md'}")
    return 0
