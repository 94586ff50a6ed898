"""``hoisttwin observe``: the state observer over logs (docs/observer.md)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hoisttwin.cli.compare import add_column_options, column_options
from hoisttwin.cli.options import (
    add_out,
    add_overwrite,
    add_quiet,
    name_list,
    number,
    override,
    staged_out,
)
from hoisttwin.logs import progress_logger

__all__ = ["register", "cmd_observe"]

HELP = "estimate states, load, torque offset, rope slip and virtual sensors from logs (EKF)"


def _channels(text: str) -> tuple[str, ...]:
    from hoisttwin.analysis.observer import CHANNELS

    return name_list("--channels", text, tuple(CHANNELS), distinct=True)


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``hoisttwin observe`` on the CLI's sub-parsers."""
    p = subparsers.add_parser(
        "observe", help=HELP,
        description="Run an extended Kalman filter on the plant core over each log, with the "
                    "measured drive torque (motor_torque_Nm, M + M_bal) as its input, fusing "
                    "the rotor encoder, car position/speed and car accelerometer present. "
                    "Writes estimates.csv (run's column names, each with <name>_sigma), "
                    "summary.json (load_estimate_kg, load_estimate_sigma_kg, observability) "
                    "and figures. Log format: docs/measured_data.md; method: docs/observer.md.")
    p.add_argument("files", nargs="+", metavar="LOG.csv",
                   help="log files (time_s, motor_torque_Nm and motion channels)")
    p.add_argument("--load", type=number("--load", "kg"), metavar="KG",
                   help="the car's load, kg, if known (then fixed; else estimated)")
    p.add_argument("--channels", type=_channels, metavar="NAME[,NAME...]",
                   help="channels to fuse (default: every one the log has)")
    p.add_argument("--params", metavar="FILE", help="machine parameter file (TOML)")
    p.add_argument("--set", type=override, action="append", default=[], metavar="KEY=VALUE",
                   help="override one machine parameter, e.g. --set roping.ratio=2")
    add_column_options(p)
    p.add_argument("--truth", choices=("auto", "none"), default="auto",
                   help="score against <stem>_truth.csv beside a synthetic log (auto, default)")
    add_out(p)
    add_overwrite(p)
    add_quiet(p)
    p.set_defaults(func=cmd_observe)
    return p


def cmd_observe(args: argparse.Namespace) -> int:
    """Run ``hoisttwin observe``: every log is read and checked before anything is written."""
    import math

    from hoisttwin.analysis.observer import (
        CHANNELS,
        Observer,
        check_log_for_observer,
        truth_check,
    )
    from hoisttwin.io.measured import read_logs
    from hoisttwin.io.synthetic import read_truth
    from hoisttwin.params import ParameterError
    from hoisttwin.viz.observer_report import write_observation

    logs = read_logs(args.files, **column_options(args))
    plans = []
    for log in logs:
        present = check_log_for_observer(log.path, log.columns, log.time_s.size)
        chans = present if args.channels is None else [c for c in args.channels
                                                       if c in present]
        if args.channels is not None:
            missing = [c for c in args.channels if c not in present]
            if missing:
                raise ParameterError(f"{log.path}: --channels {missing[0]}: not in the log "
                                     f"(it has {', '.join(present)})")
            if not any(c in chans for c in CHANNELS[:4]):
                raise ParameterError(f"--channels {','.join(args.channels)}: no motion "
                                     "channel: expected at least one of "
                                     f"{', '.join(CHANNELS[:4])}")
        truth_path = Path(log.path).with_name(Path(log.path).stem + "_truth.csv")
        truth = read_truth(truth_path) if args.truth == "auto" and truth_path.is_file() \
            else None
        plans.append((log, chans, truth))
    try:
        params = args.params
        if args.set:
            from hoisttwin.params import load_params, thesis_params

            params = (load_params(args.params) if args.params else thesis_params()).replace(
                dict(args.set))
        observer = Observer(params, load_kg=args.load)  # checks --load, --params
    except ParameterError as exc:
        raise ParameterError(str(exc).replace("load_kg =", "--load =", 1)) from None
    stems = [Path(log.path).stem for log in logs]
    if len(set(stems)) != len(stems):
        raise ParameterError("observe: two logs have the same file name: expected distinct "
                             "names (each gets its own sub-folder)")
    report = progress_logger(__name__)
    per_log = []
    with staged_out(args, inputs=[*args.files, args.params]) as folder:
        for (log, chans, truth), stem in zip(plans, stems, strict=True):
            obs = Observer(observer.params, load_kg=args.load, channels=chans)
            result = obs.run(log)
            summary = dict(result.summary)
            summary.update({"log": log.describe(), "synthetic": log.synthetic,
                            "method": "extended Kalman filter on the compiled plant core "
                                      "(docs/observer.md)"})
            if truth is not None:
                summary["truth_check"] = truth_check(result, truth)
            sub = Path(folder) if len(logs) == 1 else Path(folder) / stem
            measured = {c: log.columns[c] for c in chans}
            tag = "SYNTHETIC " if log.synthetic else ""
            write_observation(result, sub, measured=measured, truth=truth, summary=summary,
                              title=f"{tag}{stem}: observer, {len(chans)} channel(s) + torque"
                                    f"{'' if truth is None else ', truth in red'}",
                              columns=obs.columns)
            per_log.append(summary)
            if not args.quiet:
                report.info(f"[observe] {stem}: load {summary['load_estimate_kg']:.1f} ± "
                            f"{summary['load_estimate_sigma_kg']:.1f} kg")
        if len(logs) > 1:
            w = [1.0 / max(s["load_estimate_sigma_kg"], 1e-9) ** 2 for s in per_log]
            load = sum(wi * s["load_estimate_kg"] for wi, s in zip(w, per_log, strict=True)) \
                / sum(w)
            top = {"load_estimate_kg": load, "load_estimate_sigma_kg": math.sqrt(1.0 / sum(w)),
                   "combination": "inverse-variance mean of the logs' final estimates "
                                  "(one machine, one load)",
                   "logs": {stem: s for stem, s in zip(stems, per_log, strict=True)}}
            from hoisttwin.viz.observer_report import write_summary

            write_summary(Path(folder) / "summary.json", top)
        else:
            top = per_log[0]
    print(f"observe: {len(logs)} log(s): load {top['load_estimate_kg']:.1f} ± "
          f"{top['load_estimate_sigma_kg']:.1f} kg -> {args.out}")
    return 0
