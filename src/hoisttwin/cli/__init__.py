"""Command-line interface: a thin layer over the Python API.

Every command lives in a module of this package and registers itself on the sub-parsers;
building the parser imports nothing heavy (numpy, scipy, matplotlib, MuJoCo are imported by
the command that runs), so ``hoisttwin --help``, ``cases`` and ``params`` start fast.

Every user error ends in one line on stderr, ``hoisttwin: error: …``, and exit code 2.
"""

from __future__ import annotations

import argparse
import sys

from hoisttwin.cli import compare, render, report, run
from hoisttwin.cli.options import EXIT_USAGE, Parser, fail

__all__ = ["build_parser", "main", "EXIT_USAGE"]

#: Sub-command registrations in the order ``--help`` lists them.
REGISTRY = (run.register_run, run.register_cases, run.register_params,
            report.register_replicate, compare.register, report.register, render.register,
            run.register_crosscheck)


def build_parser() -> argparse.ArgumentParser:
    """The ``hoisttwin`` argument parser."""
    parser = Parser(prog="hoisttwin", description="hoisttwin — digital twin of an elevator "
                    "hoisting machine (Sokka 2018): analytic 5-DOF model and MuJoCo twin.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for register in REGISTRY:
        register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``hoisttwin`` console script."""
    from hoisttwin.params import ParameterError

    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ParameterError as exc:
        fail(str(exc))
    except KeyboardInterrupt:
        print("hoisttwin: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
