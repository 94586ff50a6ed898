"""``hoisttwin machine``: the MuJoCo twin played as the physical machine on OPC UA
(docs/live.md)."""

from __future__ import annotations

import argparse
from typing import Any

from hoisttwin.cli.options import add_quiet, number
from hoisttwin.logs import progress_logger

__all__ = ["register", "cmd_machine"]

HELP = "play the MuJoCo twin as the machine: its encoders and torque as OPC UA variables"


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``hoisttwin machine`` on the CLI's subparsers."""
    p = subparsers.add_parser(
        "machine", help=HELP,
        description="Run the MuJoCo twin on the thesis trips at real time as a stand-in for "
                    "the physical machine and publish its encoder and torque channels "
                    "(rotor_angle_rad, rotor_speed_rad_s, car_position_m, car_speed_m_s, "
                    "car_accel_m_s2, motor_torque_Nm, time_s) on an OPC UA server "
                    "(namespace urn:hoisttwin, object Hoist). Listens on 127.0.0.1 only. "
                    "docs/live.md.")
    p.add_argument("--serve", required=True, metavar="opc.tcp://127.0.0.1:PORT",
                   help="where the server listens (127.0.0.1 only)")
    p.add_argument("--load", type=number("--load", "kg"), required=True, metavar="KG",
                   help="load in the car, kg")
    p.add_argument("--params", metavar="FILE", help="machine parameter file (TOML)")
    p.add_argument("--fault", action="append", default=[], metavar="slip:START_S:END_S:MM",
                   help="a kinematic rope-slip episode on the car channels (repeatable), as "
                        "'hoisttwin synth --fault'")
    p.add_argument("--sensors", choices=("realistic", "ideal"), default="realistic",
                   help="realistic: 2^16-count rotor encoder, speed 0.003 rad/s, car 0.3 mm, "
                        "torque 25 N·m noise and a 12 N·m offset (default); ideal: the "
                        "twin's values")
    p.add_argument("--seed", type=int, default=0, help="seed of the sensor noise (default 0)")
    p.add_argument("--duration", type=number("--duration", "s"), default=50.0, metavar="S",
                   help="machine time to play, s (default 50: the thesis' two trips)")
    p.add_argument("--pace", type=number("--pace", "× real time"), default=1.0, metavar="X",
                   help="1 real time (default), X times faster, 0 as fast as it can")
    p.add_argument("--start-delay", type=number("--start-delay", "s"), default=1.0,
                   metavar="S", help="wait this long after the server is up before the "
                                     "first step, s, so that a client can subscribe "
                                     "(default 1)")
    add_quiet(p)
    p.set_defaults(func=cmd_machine)
    return p


def cmd_machine(args: argparse.Namespace) -> int:
    """Run ``hoisttwin machine``: the URL, load, faults and duration are checked first."""
    import json
    import time

    from hoisttwin.analysis.live import play_machine
    from hoisttwin.io.opcua import MACHINE_CHANNELS, Publisher, check_url
    from hoisttwin.io.synthetic import SensorModel, parse_fault
    from hoisttwin.params import ParameterError
    from hoisttwin.plant.scenario import build_case

    check_url(args.serve, "--serve", listen=True)
    if not 0.0 < args.duration <= 3600.0:
        raise ParameterError(f"--duration {args.duration:g}: expected 0 < S ≤ 3600 s")
    if args.pace < 0:
        raise ParameterError(f"--pace {args.pace:g}: expected 0 (as fast as it can) or a "
                             "positive factor of real time")
    if not 0.0 <= args.start_delay <= 60.0:
        raise ParameterError(f"--start-delay {args.start_delay:g}: expected 0 … 60 s")
    faults = [parse_fault(f) for f in args.fault]
    try:
        scenario = build_case(load_kg=args.load, params=args.params, duration_s=args.duration)
    except ParameterError as exc:
        raise ParameterError(str(exc).replace("load_kg =", "--load =", 1)) from None
    for f in faults:  # as synth: a fault the run never reaches would be silently absent
        if f.end_s > args.duration:
            raise ParameterError(f"--fault {f.describe()['kind']}:{f.start_s:g}:…: ends after "
                                 f"the run ({args.duration:g} s): expected END_S ≤ --duration")
    sensors = SensorModel() if args.sensors == "realistic" else None
    log = progress_logger(__name__)
    with Publisher(args.serve, MACHINE_CHANNELS) as pub:
        if not args.quiet:
            log.info(f"[machine] serving {pub.url} (urn:hoisttwin, Objects/Hoist): MuJoCo twin, "
                     f"{args.load:g} kg, {args.duration:g} s at pace {args.pace:g}")
        summary = play_machine(scenario, pub.publish, duration_s=args.duration,
                               pace=args.pace, sensors=sensors, faults=faults, seed=args.seed,
                               on_ready=lambda: time.sleep(args.start_delay))
    print(json.dumps({"machine": summary, "url": args.serve}, separators=(",", ":")))
    return 0
