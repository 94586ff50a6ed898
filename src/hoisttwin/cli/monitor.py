"""``hoisttwin monitor``: condition monitoring on logs, alarms with their times
(docs/monitor.md)."""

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

__all__ = ["register", "cmd_monitor"]

HELP = ("condition monitoring: rope slip, load change, rope stiffness loss, brake drag and "
        "brake test alarms from logs")


def _detectors(text: str) -> tuple[str, ...]:
    from hoisttwin.analysis.monitor import DETECTORS

    return name_list("--detectors", text, tuple(DETECTORS), distinct=True)


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``hoisttwin monitor`` on the CLI's sub-parsers."""
    p = subparsers.add_parser(
        "monitor", help=HELP,
        description="Run the observer (as 'hoisttwin observe') over each log and watch its "
                    "estimates: rope slip on the sheave, a load change while the car "
                    "travels, rope stiffness loss (a fit of the rope modulus, as 'hoisttwin "
                    "identify', with the time of a change), a dragging brake while the "
                    "car travels (the torque offset of a second observer); the brake "
                    "torque detector needs a brake test log (a brake_command column, "
                    "'hoisttwin synth --brake-test') and says so otherwise. "
                    "Every threshold is derived from the log's own noise. Writes alarms.csv, "
                    "summary.json (thresholds and how derived, alarms; detection delay and "
                    "false alarms where a synthetic log has its truth beside it) and a "
                    "figure per log. See docs/monitor.md.")
    p.add_argument("files", nargs="+", metavar="LOG.csv",
                   help="log files (time_s, motor_torque_Nm and motion channels)")
    p.add_argument("--load", type=number("--load", "kg"), metavar="KG",
                   help="the car's load, kg, if known (fixed: no load-change detector)")
    p.add_argument("--detectors", type=_detectors, metavar="NAME[,NAME...]",
                   help="detectors to run (default all: rope_slip, load_change, "
                        "load_innovation, rope_stiffness, brake_drag, brake_torque)")
    p.add_argument("--params", metavar="FILE", help="machine parameter file (TOML)")
    p.add_argument("--set", type=override, action="append", default=[], metavar="KEY=VALUE",
                   help="override one machine parameter, e.g. --set roping.ratio=2")
    add_column_options(p)
    p.add_argument("--truth", choices=("auto", "none"), default="auto",
                   help="score against <stem>_truth.csv and <stem>.json beside a synthetic "
                        "log (auto, default)")
    add_out(p)
    add_overwrite(p)
    add_quiet(p)
    p.set_defaults(func=cmd_monitor)
    return p


def cmd_monitor(args: argparse.Namespace) -> int:
    """Run ``hoisttwin monitor``: every log is read and checked before anything is written."""
    from hoisttwin.analysis.monitor import (
        DETECTORS,
        MonitorSettings,
        monitor_log,
        read_injected,
        score,
    )
    from hoisttwin.analysis.observer import check_log_for_observer
    from hoisttwin.io.measured import read_logs
    from hoisttwin.io.synthetic import read_truth
    from hoisttwin.params import ParameterError, load_params, thesis_params
    from hoisttwin.viz.monitor_report import write_alarms, write_figure
    from hoisttwin.viz.observer_report import write_summary

    columns = column_options(args)
    logs = read_logs(args.files, **columns)
    for log in logs:
        check_log_for_observer(log.path, log.columns, log.time_s.size)
    params = load_params(args.params) if args.params else thesis_params()
    if args.set:
        params = params.replace(dict(args.set))
    max_load = params.car.max_load_kg
    if args.load is not None and not 0.0 <= args.load <= max_load:
        raise ParameterError(f"--load = {args.load:g}: expected 0 … {max_load:g} kg (the "
                             "machine file's car.max_load_kg)")
    stems = [Path(log.path).stem for log in logs]
    if len(set(stems)) != len(stems):  # same names in different folders: name the folder
        stems = [f"{Path(log.path).parent.name}_{Path(log.path).stem}" for log in logs]
    if len(set(stems)) != len(stems):
        raise ParameterError("monitor: two logs have the same folder and file name: expected "
                             "distinct logs (each gets its own figure)")
    detectors = args.detectors or tuple(DETECTORS)
    settings = MonitorSettings()
    report = progress_logger(__name__)
    results, per_log = [], {}
    with staged_out(args, inputs=[*args.files, args.params]) as folder:
        for log, stem in zip(logs, stems, strict=True):
            res = monitor_log(log, params, load_kg=args.load, detectors=detectors,
                              settings=settings, **columns)
            entry: dict[str, Any] = {"log": log.describe(), "synthetic": log.synthetic,
                                     "detectors": {n: d.summary()
                                                   for n, d in res.detectors.items()},
                                     "figure": f"detectors_{stem}.png"}
            truth_path = Path(log.path).with_name(Path(log.path).stem + "_truth.csv")
            injected = read_injected(log.path)
            shaded = []
            if args.truth == "auto" and truth_path.is_file() and injected is not None:
                scored = score(res, injected, read_truth(truth_path), params,
                               settings=settings)
                entry["truth_check"] = scored
                off = scored["clock_offset_s"]
                kinds = {"slip": ("rope_slip",), "load": ("load_change", "load_innovation"),
                         "brake": ("brake_drag",)}
                shaded = [{"detector": d, "start_log_s": f["start_s"] + off,
                           "end_log_s": f["end_s"] + off}
                          for f in injected.get("faults", []) if f.get("kind") in kinds
                          for d in kinds[f["kind"]]]
            tag = "SYNTHETIC " if log.synthetic else ""
            write_figure(Path(folder) / f"detectors_{stem}.png", res,
                         title=f"{tag}{stem}: monitor", faults=shaded)
            results.append((stem, res))
            per_log[stem] = entry
            if not args.quiet:
                report.info(f"[monitor] {stem}: {len(res.alarms())} alarm(s)")
        write_alarms(Path(folder) / "alarms.csv", results)
        refused = sorted({d.reason for _, r in results for d in r.detectors.values()
                          if not d.ran and d.reason})
        summary = {"command": "hoisttwin monitor",
                   "synthetic": any(log.synthetic for log in logs),
                   "method": "detectors on the estimates of the extended Kalman filter of "
                             "'hoisttwin observe' (docs/monitor.md)",
                   "settings": settings.__dict__, "detectors_requested": list(detectors),
                   "not_run": refused,
                   "alarm_count": sum(len(r.alarms()) for _, r in results),
                   "alarms_file": "alarms.csv", "logs": per_log}
        write_summary(Path(folder) / "summary.json", summary)
    for line in refused:
        print(f"monitor: {line}")
    print(f"monitor: {len(logs)} log(s), {summary['alarm_count']} alarm(s) -> {args.out}")
    return 0
