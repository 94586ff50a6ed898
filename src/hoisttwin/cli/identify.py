"""``hoisttwin identify``: machine-file parameters fitted to measured logs (docs/identify.md)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hoisttwin.cli.compare import add_column_options, column_options
from hoisttwin.cli.options import (
    add_out,
    add_overwrite,
    add_quiet,
    number,
    staged_out,
)
from hoisttwin.logs import progress_logger

__all__ = ["register", "cmd_identify"]

HELP = "fit machine-file parameters to measured logs (least squares on the twin)"


def _keys(text: str) -> list[str]:
    keys = [k.strip() for k in text.split(",")]
    if not keys or any(not k for k in keys):
        raise argparse.ArgumentTypeError(f"--free {text!r}: expected KEY[,KEY...], machine-file "
                                         "keys section.name, e.g. rope.youngs_modulus_Pa")
    return keys


def _channels(text: str) -> list[str]:
    from hoisttwin.io.measured import AUX_SIGNALS, LOG_SIGNALS

    names = [c.strip() for c in text.split(",")]
    for c in names:
        if c not in LOG_SIGNALS and c not in AUX_SIGNALS:
            raise argparse.ArgumentTypeError(
                f"--channels {c!r}: expected names of "
                f"{', '.join((*LOG_SIGNALS, *AUX_SIGNALS))} separated by commas")
    if len(set(names)) != len(names):  # fitted twice, a channel would weigh double
        raise argparse.ArgumentTypeError(f"--channels {text!r}: a channel given twice: "
                                         "expected each once")
    return names


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``hoisttwin identify`` on the CLI's subparsers."""
    from hoisttwin.constants import CONTROLLERS, STARTS

    p = subparsers.add_parser(
        "identify", help=HELP,
        description="Fit machine-file parameters to logs of the thesis reference by least "
                    "squares on the analytic twin: estimates with 95 % intervals, their "
                    "correlations, and which keys the logs cannot separate. Writes "
                    "identified.toml (loadable with --params) and summary.json. Log format: "
                    "docs/measured_data.md; method: docs/identify.md.")
    p.add_argument("files", nargs="+", metavar="LOG.csv", help="log files (time_s plus signals)")
    p.add_argument("--free", type=_keys, required=True, metavar="KEY[,KEY...]",
                   help="keys to fit, e.g. rope.youngs_modulus_Pa,rope.damping_per_stiffness_s,"
                        "machine.support_stiffness_N_per_m,balance_torque_error_N_m")
    p.add_argument("--params", metavar="FILE", help="machine file the fit starts from (TOML)")
    p.add_argument("--load", type=number("--load", "kg"), metavar="KG",
                   help="load in the car, kg (default: fitted too, as load_kg)")
    p.add_argument("--balance-torque-error", type=number("--balance-torque-error", "N·m"),
                   default=0.0, metavar="NM",
                   help="the controller's M_bal error, N·m (the start value if it is free)")
    p.add_argument("--start", choices=STARTS, default="equilibrium",
                   help="initial state of the simulation (default: equilibrium)")
    p.add_argument("--controller", choices=CONTROLLERS, default="thesis",
                   help="drive controller of the logged machine (default: thesis)")
    add_column_options(p)
    p.add_argument("--align", default="auto", metavar="auto|none|SECONDS",
                   help="start value of each log's clock offset (t_log = t_model + offset): "
                        "estimated from the reference (default), 0, or this value; refined "
                        "in the fit")
    p.add_argument("--channels", type=_channels, default=None, metavar="NAME[,NAME...]",
                   help="channels to fit (default: the encoder channels of the logs; "
                        "car_accel_m_s2 and motor_torque_Nm on request, docs/identify.md)")
    p.add_argument("--duration", type=number("--duration", "s"), default=None, metavar="S",
                   help="simulated time, s (default: the longest log's span)")
    add_out(p)
    add_overwrite(p)
    add_quiet(p)
    p.set_defaults(func=cmd_identify)
    return p


def _align(text: str) -> str | float:
    from hoisttwin.params import ParameterError

    if text in ("auto", "none"):
        return text
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not abs(value) < 3600.0:
        raise ParameterError(f"--align {text!r}: expected auto, none or a time offset in s")
    return value


def cmd_identify(args: argparse.Namespace) -> int:
    """Run ``hoisttwin identify``: every input is checked before the first simulation."""
    from hoisttwin.analysis.identify import identify
    from hoisttwin.params import ParameterError, load_params, thesis_params
    from hoisttwin.viz.identify_report import write_identification

    params = load_params(args.params) if args.params else thesis_params()
    if args.load is not None:
        params.check_load(args.load, "--load")
    if args.duration is not None and not 0.0 < args.duration <= 3600.0:
        raise ParameterError(f"--duration {args.duration:g}: expected 0 < S ≤ 3600 s")
    columns = column_options(args)
    log = progress_logger(__name__)
    progress = None if args.quiet else log.info
    with staged_out(args, inputs=[*args.files, args.params]) as folder:
        ident = identify(args.files, args.free, params=params, load_kg=args.load,
                         balance_torque_error_N_m=args.balance_torque_error,
                         **columns, align=_align(args.align),
                         duration_s=args.duration, channels=args.channels,
                         case_options={"start": args.start, "controller": args.controller},
                         progress=progress)
        files = write_identification(ident, folder)
        s = ident.summary()
    lines = [f"identify {'SYNTHETIC ' if ident.synthetic else ''}{len(ident.logs)} log(s): "
             f"reduced chi-square {s['reduced_chi_square']:.3f} -> {args.out}"]
    for key, e in s["estimates"].items():
        ci = ("not determined" if e["ci95"] is None
              else f"95 % {e['ci95'][0]:.6g} … {e['ci95'][1]:.6g}")
        lines.append(f"  {key} = {e['value']:.6g} {e['unit']} ({ci})"
                     + ("" if e["reliable"] else f" — NOT RELIABLE: {e['unreliable_reason']}"))
    for pair in s["not_separable"]:
        lines.append(f"  not separable: {pair['keys'][0]} and {pair['keys'][1]} "
                     f"(correlation {pair['correlation']:+.3f})")
    for key in s["undetermined"]:
        lines.append(f"  not determined by these logs: {key}")
    if s["ill_conditioned"]:
        lines.append(f"  ill-conditioned (condition number {s['condition_number']:.3g}): the "
                     "logs fix only combinations of these keys")
    print("\n".join(lines))
    if not args.quiet:
        log.info(f"[identify] wrote {', '.join(Path(p).name for p in files.values())}")
    return 0
