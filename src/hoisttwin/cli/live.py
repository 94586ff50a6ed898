"""``hoisttwin live``: the observer beside the machine, sample by sample (docs/live.md)."""

from __future__ import annotations

import argparse
from typing import Any

from hoisttwin.cli.compare import add_column_options, column_options
from hoisttwin.cli.options import add_out, add_overwrite, add_quiet, number, staged_out
from hoisttwin.logs import progress_logger

__all__ = ["register", "cmd_live"]

HELP = "run the observer live (a replayed log or an OPC UA machine) and publish its estimates"


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``hoisttwin live`` on the CLI's subparsers."""
    p = subparsers.add_parser(
        "live", help=HELP,
        description="Run the observer of 'hoisttwin observe' sample by sample on a replayed "
                    "log (--replay, at --pace) or on a machine's OPC UA server (--source, "
                    "e.g. 'hoisttwin machine'), publish every estimate on an OPC UA server "
                    "(--serve: namespace urn:hoisttwin, object Hoist, run's column names plus "
                    "load_estimate_kg; 127.0.0.1 only) and write what was published to --out "
                    "as observe does, with the latency per sample. docs/live.md.")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--replay", metavar="LOG.csv", help="a log to replay (measured format)")
    src.add_argument("--source", metavar="opc.tcp://HOST:PORT",
                     help="a machine's OPC UA server ('hoisttwin machine --serve')")
    p.add_argument("--pace", type=number("--pace", "× real time"), default=1.0, metavar="X",
                   help="replay pace: 1 wall clock (default), X times faster, 0 as fast as "
                        "possible")
    p.add_argument("--serve", metavar="opc.tcp://127.0.0.1:PORT",
                   help="publish the estimates on an OPC UA server here (127.0.0.1 only)")
    p.add_argument("--params", metavar="FILE", help="machine parameter file (TOML)")
    p.add_argument("--load", type=number("--load", "kg"), metavar="KG",
                   help="known load, kg (default: estimated from the torque)")
    add_column_options(p)  # for --replay
    p.add_argument("--duration", type=number("--duration", "s"), default=None, metavar="S",
                   help="stop after this much sample time, s (default: the whole log, or "
                        "until the source stops)")
    p.add_argument("--idle-timeout", type=number("--idle-timeout", "s"), default=5.0,
                   metavar="S", help="--source: the stream has ended when no sample arrives "
                                     "for this long, s (default 5)")
    p.add_argument("--connect-timeout", type=number("--connect-timeout", "s"), default=30.0,
                   metavar="S", help="--source: keep trying to connect for this long, s "
                                     "(default 30)")
    add_out(p)
    add_overwrite(p)
    add_quiet(p)
    p.set_defaults(func=cmd_live)
    return p


def cmd_live(args: argparse.Namespace) -> int:
    """Run ``hoisttwin live``: options, log and URLs are checked before anything runs."""
    import math
    import signal
    from pathlib import Path

    import numpy as np

    from hoisttwin import interrupt
    from hoisttwin.analysis.live import (
        LOAD_ESTIMATE,
        follow,
        published_names,
        replay_samples,
        source_samples,
    )
    from hoisttwin.analysis.observer import (
        CHANNELS,
        INPUT,
        Observer,
        ObserverResult,
        check_log_for_observer,
        observability,
    )
    from hoisttwin.interrupt import Interrupted
    from hoisttwin.io.measured import read_logs
    from hoisttwin.io.opcua import Publisher, Source, check_url
    from hoisttwin.params import ParameterError
    from hoisttwin.viz.observer_report import write_observation

    if args.pace < 0:
        raise ParameterError(f"--pace {args.pace:g}: expected 0 (as fast as possible) or a "
                             "positive factor of real time")
    if args.source and args.pace != 1.0:
        raise ParameterError("--pace: applies to --replay only (a source sets its own pace)")
    if args.source and (args.map or args.scale):
        raise ParameterError("--map/--scale: apply to --replay only")
    if args.serve:
        check_url(args.serve, "--serve", listen=True)
    if args.source:
        check_url(args.source, "--source", listen=False)
    if args.duration is not None and not 0.0 < args.duration <= 3600.0:
        raise ParameterError(f"--duration {args.duration:g}: expected 0 < S ≤ 3600 s")
    if not 0.0 <= args.connect_timeout <= 600.0:
        raise ParameterError(f"--connect-timeout {args.connect_timeout:g}: expected 0 … 600 s")
    if not 0.1 <= args.idle_timeout <= 600.0:
        raise ParameterError(f"--idle-timeout {args.idle_timeout:g}: expected 0.1 … 600 s")
    log = None
    if args.replay:
        log = read_logs([args.replay], **column_options(args))[0]
        channels = check_log_for_observer(log.path, log.columns, log.time_s.size)
        budget = log.median_step_s / args.pace if args.pace > 0 else log.median_step_s
    else:
        channels = list(CHANNELS)  # what the machine publishes; absent ones are skipped
        budget = 0.005
    try:
        observer = Observer(args.params, load_kg=args.load, channels=channels)
    except ParameterError as exc:
        raise ParameterError(str(exc).replace("load_kg =", "--load =", 1)) from None
    # The first step loads the compiled filter (~0.4 s), which would otherwise delay the
    # first samples and every one queued behind them.
    observer.warm_up()
    report = progress_logger(__name__)
    names = published_names(observer.columns)
    with staged_out(args, inputs=[args.replay, args.params]) as folder:
        pub = Publisher(args.serve, names) if args.serve else None
        source = Source(args.source, idle_timeout_s=args.idle_timeout,
                        connect_timeout_s=args.connect_timeout) if args.source else None
        try:
            if pub is not None:
                pub.start()
                if not args.quiet:
                    report.info(f"[live] serving {pub.url} (urn:hoisttwin, Objects/Hoist): "
                                f"{len(names)} variables")
            if log is not None:
                t = log.time_s
                cols = {k: log.columns[k] for k in (INPUT, *channels)}
                if args.duration is not None:
                    keep = t - t[0] <= args.duration + 1e-9
                    t, cols = t[keep], {k: v[keep] for k, v in cols.items()}
                stream = replay_samples(t, cols, args.pace)
                max_samples = None
            else:
                assert source is not None
                source.connect()
                if not args.quiet:
                    report.info(f"[live] subscribed to {source.url}: {', '.join(source.names)}")
                stream = source_samples(source)
                max_samples = (None if args.duration is None
                               else int(math.floor(args.duration / budget + 1e-9)))
            # A signal ends the stream, not the command: what was published so far is
            # written below, then the signal is reported (exit 128 + it).
            run = follow(stream, observer, publish=pub.publish if pub else None,
                         channels=channels, budget_s=budget, max_samples=max_samples,
                         keep_on_interrupt=True)
        finally:
            if source is not None:
                source.close()
            if pub is not None:
                pub.stop()
        stopped_by = run.interrupted_by
        if stopped_by is not None:
            if run.time_s.size < 2:
                raise Interrupted(stopped_by)  # nothing worth keeping: nothing written
            # The boundary ignores any further signal (this one is being handled); the flag
            # is cleared so that the output of the samples so far can be moved into place.
            interrupt.clear()
        if run.time_s.size < 2:
            where = args.source or args.replay
            raise ParameterError(f"{where}: {run.time_s.size} samples received: expected a "
                                 "stream of samples (is the machine running?)")
        used = [c for c in channels if np.isfinite(run.measured[c]).any()]
        summary = {
            "load_estimate_kg": float(run.columns["load_kg"][-1]),
            "load_estimate_sigma_kg": float(run.columns["load_kg_sigma"][-1]),
            "load_given": args.load is not None,
            "torque_offset_estimate_Nm": float(run.columns["torque_offset_Nm"][-1]),
            "torque_offset_sigma_Nm": float(run.columns["torque_offset_Nm_sigma"][-1]),
            "channels_used": used, "input": INPUT,
            "observability": observability(used, args.load is not None),
            "samples": int(run.time_s.size),
            "time_span_s": [float(run.time_s[0]), float(run.time_s[-1])],
            "source": ({"replay": log.describe(), "pace": args.pace} if log is not None
                       else {"opcua": args.source, "variables": list(source.names)}),
            "synthetic": bool(log.synthetic) if log is not None else True,
            "served": ({"url": args.serve, "namespace": "urn:hoisttwin", "object": "Hoist",
                        "variables": list(names)} if args.serve else None),
            "published_load_variable": LOAD_ESTIMATE,
            **run.summary,
            "interrupted": (None if stopped_by is None else
                            f"{signal.Signals(stopped_by).name}: the stream was stopped; "
                            "these are the samples published until then (figures not "
                            "drawn, to end within 2 s)"),
            "method": "extended Kalman filter on the compiled plant core (docs/observer.md), "
                      "sample by sample (docs/live.md)"}
        result = ObserverResult(time_s=run.time_s, columns=run.columns, summary=summary)
        tag = "SYNTHETIC " if summary["synthetic"] else ""
        what = Path(args.replay).stem if log is not None else args.source
        write_observation(result, folder, measured={c: run.measured[c] for c in used},
                          summary=summary, columns=observer.columns,
                          title=f"{tag}{what}: live observer ({', '.join(used)})",
                          figures=stopped_by is None)
    if stopped_by is not None:
        raise Interrupted(stopped_by)  # "after the output was complete (it is kept)"
    lat = run.summary["latency_per_sample"]
    print(f"live {tag}{what}: {lat['samples']} samples, load {summary['load_estimate_kg']:.1f} "
          f"± {summary['load_estimate_sigma_kg']:.1f} kg; latency median "
          f"{1e3 * lat['median_s']:.3f} ms, p99 {1e3 * lat['p99_s']:.3f} ms, "
          f"{lat['deadline_misses']} deadline misses -> {args.out}")
    return 0
