"""Command-line interface: a thin layer over the Python API.

Every command lives in a module of this package and registers itself on the sub-parsers;
building the parser imports nothing heavy (numpy, scipy, matplotlib, MuJoCo are imported by
the command that runs), so ``hoisttwin --help``, ``cases`` and ``params`` start fast.

Every failure ends in one line on stderr and a documented exit code (2 bad input, 3 the
simulation failed, 4 I/O, 130 interrupted, …): :mod:`hoisttwin.cli.boundary`,
``docs/reliability.md``. ``--debug`` anywhere on the command line prints the traceback too.
"""

from __future__ import annotations

# The boundary first, before anything else: its import installs the start-up signal handlers.
from hoisttwin.cli import boundary

# isort: split
import argparse
import os
import sys

from hoisttwin.cli import (
    compare,
    fmu,
    identify,
    live,
    machine,
    mjcf,
    modes,
    monitor,
    observe,
    render,
    report,
    run,
    scenarios,
    sweep,
    synth,
    traction,
    view,
)
from hoisttwin.cli.options import EXIT_USAGE, Parser
from hoisttwin.logs import cli_logging
from hoisttwin.version import __version__

__all__ = ["build_parser", "main", "EXIT_USAGE"]

#: Sub-command registrations in the order ``--help`` lists them.
REGISTRY = (run.register_run, run.register_cases, run.register_params,
            report.register_replicate, compare.register, identify.register, report.register,
            render.register,
            run.register_crosscheck, sweep.register, modes.register, scenarios.register,
            traction.register, fmu.register, mjcf.register, view.register, synth.register,
            observe.register, monitor.register, live.register, machine.register)


def build_parser() -> argparse.ArgumentParser:
    """The ``hoisttwin`` argument parser."""
    parser = Parser(prog="hoisttwin", description="hoisttwin — digital twin of an elevator "
                    "hoisting machine (Sokka 2018): analytic 5-DOF model and MuJoCo twin.")
    # argparse's version action prints and exits 0 before the sub-command is required.
    parser.add_argument("--version", action="version", version=f"hoisttwin {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for register in REGISTRY:
        register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``hoisttwin`` console script.

    Returns the command's exit code (0, or 1 for a failed ``crosscheck``); every failure
    prints one line on stderr and raises ``SystemExit`` with its code
    (:mod:`hoisttwin.cli.boundary`). Called without ``argv`` (the console script,
    ``python -m hoisttwin``) it is the process itself and ends it with that code
    (:func:`~hoisttwin.cli.boundary.end_process`: a signal during the interpreter's shutdown
    would otherwise kill it or print a traceback).
    """
    argv_given = argv
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = boundary.take_debug(argv)

    process = argv_given is None  # the hoisttwin process itself, not a caller in-process
    if process and "render" not in argv:
        # MuJoCo picks its OpenGL backend when first imported; left unset that is glfw, whose
        # import probes its library in a child interpreter — a child that a signal strikes
        # too, its traceback printed after our one line. Only `render` draws with OpenGL.
        os.environ.setdefault("MUJOCO_GL", "disable")

    def command() -> int:
        args = build_parser().parse_args(argv)
        # Progress lines are hoisttwin log records; the command line shows them on stderr
        # unless --quiet (hoisttwin.logs).
        with cli_logging(quiet=bool(getattr(args, "quiet", False))):
            return int(args.func(args))

    if not process:
        return boundary.guard(command, debug=debug)
    try:
        code = boundary.guard(command, debug=debug, process=True)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else boundary.EXIT_USAGE
    boundary.end_process(code)  # does not return: no signal may strike during the shutdown
    return code


# Start-up is over: the signals have their previous handlers until a command installs its own.
boundary.end_startup()


if __name__ == "__main__":
    raise SystemExit(main())
