"""``hoisttwin compare``: measured encoder logs against the simulation (docs/measured_data.md)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hoisttwin.cli.options import (
    add_case_group,
    add_machine_options,
    add_model_option,
    add_out,
    add_overwrite,
    add_quiet,
    number,
    staged_out,
)
from hoisttwin.logs import progress_logger

__all__ = ["register", "cmd_compare"]

HELP = "compare measured encoder logs with the model (plots + metrics)"


def _pair(option: str, expected: str) -> Callable[[str], tuple[str, str]]:
    """argparse type splitting ``KEY=VALUE`` (errors name the option)."""

    def conv(text: str) -> tuple[str, str]:
        key, sep, value = text.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise argparse.ArgumentTypeError(f"{option} {text!r}: expected {expected}")
        return key.strip(), value.strip()
    conv.__name__ = option
    return conv


def _scale_pair(text: str) -> tuple[str, float]:
    key, value = _pair("--scale", "COLUMN=FACTOR")(text)
    try:
        return key, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--scale {text!r}: expected a number after '='") \
            from None


def _order(text: str) -> int:
    from hoisttwin.constants import DEFAULT_SAMPLE_INTERVAL_S as GRID_S

    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"--median-order {text!r}: expected a whole number ≥ 1 "
                                         f"(samples of {GRID_S:g} s)")
    return value



def add_column_options(p: argparse.ArgumentParser) -> None:
    """``--map`` and ``--scale``: how a log's columns are read (docs/measured_data.md), the
    same on every command that reads logs; :func:`column_options` turns them into the
    arguments of :func:`hoisttwin.io.measured.read_logs`."""
    p.add_argument("--map", type=_pair("--map", "NAME_IN_FILE=CANONICAL_NAME"), action="append",
                   default=[], metavar="NAME=CANONICAL",
                   help="use a column under another name, e.g. --map t=time_s; '=-' drops it")
    p.add_argument("--scale", type=_scale_pair, action="append", default=[],
                   metavar="COLUMN=FACTOR",
                   help="multiply a column to reach SI units, e.g. car_position_m=0.001 for mm")


def column_options(args: argparse.Namespace) -> dict[str, Any]:
    """``column_map`` and ``scales`` for ``read_logs`` from :func:`add_column_options`'s
    options (a key given twice is refused, naming the option)."""
    return {"column_map": _pairs_to_dict("--map", args.map),
            "scales": _pairs_to_dict("--scale", args.scale)}

def register(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``hoisttwin compare`` on the CLI's subparsers.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``parser.add_subparsers(...)`` in :func:`hoisttwin.cli.build_parser`.

    Returns
    -------
    argparse.ArgumentParser
        The ``compare`` parser; its default ``func`` is :func:`cmd_compare`.
    """
    from hoisttwin.constants import DEFAULT_SAMPLE_INTERVAL_S as GRID_S
    from hoisttwin.constants import THESIS_DURATION_S, THESIS_MEDIAN_ORDER

    p = subparsers.add_parser(
        "compare", help=HELP,
        description="Average repeated encoder logs, median filter the speeds, align them with "
                    "the reference and compare measured and simulated errors per trip phase. "
                    "Log format: docs/measured_data.md.")
    p.add_argument("files", nargs="+", metavar="MEASURED.csv",
                   help="log files of repeated runs (time_s plus rotor/car signals)")
    add_case_group(p)
    add_model_option(p)
    p.add_argument("--median-order", type=_order, default=THESIS_MEDIAN_ORDER, metavar="N",
                   help=f"median filter order on the averaged speeds, samples of {GRID_S:g} s "
                        f"(default {THESIS_MEDIAN_ORDER} = 0.5 s as in the thesis; 1 = off)")
    add_column_options(p)
    p.add_argument("--align", default="auto", metavar="auto|none|SECONDS",
                   help="time offset t_log = t_model + offset: estimate per file (default), "
                        "0, or this value")
    p.add_argument("--zero", choices=("start", "none"), default="start",
                   help="remove the position zero offsets seen before the first trip "
                        "(default start)")
    p.add_argument("--duration", type=number("--duration", "s"), default=THESIS_DURATION_S,
                   metavar="S", help="simulated time, s (default 50)")
    add_machine_options(p)
    add_out(p)
    add_overwrite(p)
    add_quiet(p)
    p.set_defaults(func=cmd_compare)
    return p


def _pairs_to_dict(option: str, pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    from hoisttwin.params import ParameterError

    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ParameterError(f"{option} {key}=…: given twice: expected each name once")
        out[key] = value
    return out


def cmd_compare(args: argparse.Namespace) -> int:
    """Run ``hoisttwin compare``: everything is checked before anything is written.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options of :func:`register`.

    Returns
    -------
    int
        0 on success (user errors raise :class:`~hoisttwin.params.ParameterError`, which
        the CLI prints as one line with exit code 2).
    """
    from hoisttwin.analysis.compare import compare_logs
    from hoisttwin.io.measured import GRID_S
    from hoisttwin.plant.scenario import build_case
    from hoisttwin.viz.compare_report import write_comparison

    scenario = build_case(load_kg=args.load, case=args.case, params=args.params,
                          overrides=dict(args.set), start=args.start, duration_s=args.duration,
                          balance_torque_error_N_m=args.balance_torque_error,
                          coupling=args.coupling,
                          controller=getattr(args, "controller", "thesis"),
                          sample_interval_s=GRID_S)
    column_map = _pairs_to_dict("--map", args.map)
    scales = _pairs_to_dict("--scale", args.scale)
    # The output is written into a hidden sibling folder, renamed to --out when complete.
    with staged_out(args, inputs=[*args.files, args.params]) as folder:
        comp = compare_logs(args.files, scenario, model=args.model,
                            median_order=args.median_order, column_map=column_map,
                            scales=scales, align=args.align, zero=args.zero,
                            progress=not args.quiet)
        files = write_comparison(comp, folder)
    files = {k: Path(args.out) / p.name for k, p in files.items()}
    s = comp.summary()
    al = s["alignment"]
    tag = "SYNTHETIC " if comp.synthetic else ""
    msg = (f"compare {tag}{len(comp.logs)} log(s) vs {comp.result.model} {scenario.label}: "
           f"time offset {al['mean_time_offset_s']:+.4f} s (spread "
           f"{al['spread_time_offset_s']:.4f} s)")
    if "car_position_m" in comp.measured:
        e = comp.error("car_position_m", "measured")
        msg += f"; measured car position error {e.min():+.4f} … {e.max():+.4f} m"
    print(f"{msg} -> {files['summary'].parent}")
    if not args.quiet:
        progress_logger(__name__).info(
            f"[compare] wrote {', '.join(p.name for p in files.values())}")
    return 0
