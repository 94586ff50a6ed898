"""``hoisttwin modes``: natural frequencies, damping and the resonance map (docs/ropes.md)."""

from __future__ import annotations

import argparse
from typing import Any

from hoisttwin.cli.options import (
    add_case_group,
    add_out,
    add_overwrite,
    add_quiet,
    number,
    override,
    scenario_from_args,
    staged_out,
)
from hoisttwin.logs import progress_logger

__all__ = ["register", "cmd_modes", "orders_list", "add_rope_options"]

#: Most orders in one list of --orders/--ripple-orders (as drive.torque_ripple_orders).
MAX_ORDERS = 64
#: Rope models (hoisttwin.analysis.modes.ROPES; repeated here so the parser imports no numpy).
ROPES = ("lumped", "segments")


def orders_list(name: str) -> Any:
    """An argparse ``type`` for a comma-separated list of orders per revolution (> 0)."""
    def conv(text: str) -> tuple[float, ...]:
        if not text.strip():
            return ()
        out = []
        for part in text.split(","):
            try:
                value = float(part)
            except ValueError:
                raise argparse.ArgumentTypeError(
                    f"{name} = {text!r}: expected numbers separated by commas, e.g. "
                    "1,2,6,12") from None
            if not value > 0.0 or value == float("inf"):
                raise argparse.ArgumentTypeError(
                    f"{name} = {text!r}: expected orders > 0 (cycles per sheave revolution)")
            out.append(value)
        if len(out) > MAX_ORDERS:  # each order is a curve crossed with every mode
            raise argparse.ArgumentTypeError(
                f"{name}: {len(out)} orders: expected at most {MAX_ORDERS}")
        return tuple(out)
    conv.__name__ = name
    return conv


def _whole(name: str, low: int, high: int) -> Any:
    def conv(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{name} = {text!r}: expected a whole number from {low} to {high}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f"{name} = {text!r}: expected a whole number from {low} to {high}")
        return value
    conv.__name__ = name
    return conv


def add_rope_options(p: argparse.ArgumentParser) -> None:
    """``--rope lumped|segments`` and ``--rope-segments N`` (run, modes)."""
    p.add_argument("--rope", choices=ROPES, default="lumped",
                   help="rope masses lumped at the rope ends (the thesis, default), or ropes "
                        "of --rope-segments links (both backends; modes: MuJoCo)")
    p.add_argument("--rope-segments", type=_whole("--rope-segments", 1, 200), default=20,
                   metavar="N", help="links per rope with --rope segments (default 20)")


def register(sub: Any) -> argparse.ArgumentParser:
    """Register ``hoisttwin modes`` on the CLI's sub-parsers."""
    p = sub.add_parser(
        "modes", help="natural frequencies and damping along the travel, resonance map",
        description="Linearise the hoist at static equilibrium at car positions over the "
                    "whole travel; write the natural frequencies and damping ratios "
                    "(modes.csv), the crossings of the trip's excitation orders with the "
                    "modes (crossings.csv), summary.json, modes.png and campbell.png.")
    add_case_group(p)
    add_rope_options(p)
    p.add_argument("--model", choices=("analytic", "mujoco"), default=None,
                   help="linearisation: the analytic Jacobian (default for lumped ropes) or "
                        "MuJoCo finite differences (mjd_transitionFD; always for segments)")
    p.add_argument("--positions", type=_whole("--positions", 2, 2001), default=101,
                   metavar="N", help="car positions from the top to the bottom landing "
                                     "(default 101)")
    p.add_argument("--orders", type=orders_list("--orders"), default=(1.0, 2.0, 6.0, 12.0),
                   metavar="LIST", help="sheave-rotation orders of the resonance map, cycles "
                                        "per revolution (default 1,2,6,12)")
    p.add_argument("--ripple-orders", type=orders_list("--ripple-orders"), default=(),
                   metavar="LIST", help="motor torque-ripple orders, cycles per sheave "
                                        "revolution (e.g. 6·pole pairs; default none)")
    p.add_argument("--timestep", type=number("--timestep", "s"), default=None, metavar="S",
                   help="MuJoCo time step of the linearised map (default: the twin's)")
    p.add_argument("--params", metavar="FILE", help="machine parameter file (TOML)")
    p.add_argument("--set", type=override, action="append", default=[], metavar="KEY=VALUE",
                   help="override one parameter, e.g. --set rope.youngs_modulus_Pa=1.9e11")
    p.add_argument("--no-check", action="store_true",
                   help="skip the MuJoCo linearisation at top, middle and bottom that checks "
                        "the analytic rope modes")
    p.add_argument("--no-figures", action="store_true",
                   help="write the tables and summary.json only (no modes.png, campbell.png)")
    add_out(p)
    add_overwrite(p)
    add_quiet(p)
    p.set_defaults(func=cmd_modes)
    return p


def cmd_modes(args: argparse.Namespace) -> int:
    """Run ``hoisttwin modes``: exit 0 (2 for bad input, nothing written)."""

    method = args.model or ("mujoco" if args.rope == "segments" else "analytic")
    scenario = scenario_from_args(args)
    from hoisttwin.analysis.modes import modes_study

    log = progress_logger(__name__)

    def progress(done: int, total: int) -> None:
        if not args.quiet and (done == total or done % 20 == 0):
            log.info(f"modes: {done}/{total} positions")

    with staged_out(args, inputs=[args.params]) as folder:
        study = modes_study(scenario, positions=args.positions, method=method, rope=args.rope,
                            segments=args.rope_segments, orders=args.orders,
                            ripple_orders=args.ripple_orders, timestep_s=args.timestep,
                            check=not args.no_check, progress=progress)
        study.save(folder)
        if not args.no_figures:
            from hoisttwin.viz.figures import save_png
            from hoisttwin.viz.modes_figures import campbell_figure, modes_figure

            rope = "lumped ropes" if args.rope == "lumped" else \
                f"{args.rope_segments}-link ropes"
            title = f"{scenario.label}, {rope}, {study.mode_sets[0].method}"
            save_png(modes_figure(study.mode_sets, title), folder / "modes.png")
            save_png(campbell_figure(study.mode_sets, scenario, study.excitation_list,
                                     study.crossings, title, misses=study.misses),
                     folder / "campbell.png")
    chk = study.check
    note = "" if chk is None else (f"; MuJoCo check {'pass' if chk['pass'] else 'FAIL'} "
                                   f"({chk['max_rel_frequency_difference']:.1e})")
    print(f"modes {scenario.label}: {len(study.mode_sets)} positions, "
          f"{len(study.crossings)} crossings, {len(study.misses)} near misses{note} "
          f"-> {args.out}")
    return 0
