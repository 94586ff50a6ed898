"""``hoisttwin traction-tests``: the EN 81-50 traction tests as simulations (docs/events.md)."""

from __future__ import annotations

import argparse
from typing import Any

from hoisttwin.cli.options import add_model_option, add_out, add_overwrite, add_quiet, override
from hoisttwin.logs import progress_logger

__all__ = ["register", "cmd_traction_tests"]


def cmd_traction_tests(args: argparse.Namespace) -> int:
    """Run every shipped traction-test scenario, write the table and figures, print verdicts.

    Exit 0 when every test was simulated (whatever the verdicts: they are results; the JSON's
    ``all_simulated_met`` says whether all were met), 2 for bad input, 3 if a simulation
    failed.
    """
    from hoisttwin.analysis.traction_tests import run_traction_tests
    from hoisttwin.cli.options import staged_out
    from hoisttwin.params import load_params
    from hoisttwin.viz.traction_report import write_traction_tests

    params = load_params(args.params) if args.params else None

    log = progress_logger(__name__)

    def progress(i: int, n: int, name: str) -> None:
        if not args.quiet:
            log.info(f"traction test {i + 1}/{n}: {name} ({args.model})")

    with staged_out(args, inputs=[args.params], own_subfolders=("runs",)) as folder:
        report = run_traction_tests(params, model=args.model, overrides=dict(args.set),
                                    progress=progress)
        write_traction_tests(report, folder)
    for r in report.rows:
        print(f"{r['test']:<36} hand {'met' if r['hand_met'] else 'NOT met':<8} simulated "
              f"{r['simulated_verdict']:<8} {r['verdict_reason']}")
    print(f"-> {args.out}")
    return 0


def register(sub: Any) -> None:  # noqa: D103
    p = sub.add_parser("traction-tests", help="the EN 81-50 traction tests (car loading, "
                                              "emergency braking, car stalled) as simulations")
    p.add_argument("--params", metavar="FILE", help="machine parameter file (TOML) or a "
                   "shipped machine's name; the scenarios' own machine by default")
    p.add_argument("--set", type=override, action="append", default=[], metavar="KEY=VALUE",
                   help="override one machine parameter (before μ is set per condition)")
    add_model_option(p)
    add_out(p)
    add_overwrite(p)
    add_quiet(p)
    p.set_defaults(func=cmd_traction_tests)
