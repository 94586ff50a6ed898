"""``hoisttwin view``: a run replayed in the browser (docs/viewer.md)."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from hoisttwin.cli.options import (
    add_case_group,
    add_machine_options,
    add_model_option,
    add_run_options,
    defer_scenario_defaults,
    number,
    scenario_from_args,
)

__all__ = ["register", "cmd_view"]


def _check_port(host: str, port: int) -> None:
    """Refuse a port another program listens on (ParameterError), by binding it for a moment
    as the viewer's server will (the server's own bind still decides: this only saves the
    simulation before it)."""
    import socket

    from hoisttwin.params import ParameterError

    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as http.server does
        try:
            s.bind((host, port))
        except OSError as exc:
            raise ParameterError(f"--port {port}: cannot listen on {host}:{port} "
                                 f"({exc.strerror or exc}); give another port or 0 (a free "
                                 "one)") from None


def _port(text: str) -> int:
    """An argparse ``type`` for ``--port``: an integer 0 … 65535 (0: a free port)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--port = {text!r}: expected an integer 0 (a free port) … 65535") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(
            f"--port = {value}: expected an integer 0 (a free port) … 65535")
    return value


def _open_browser(url: str) -> None:
    """Open ``url`` in a browser tab where there is a desktop to show it.

    On Linux without a display (an SSH session, a container) Python's ``webbrowser`` falls
    back to a text browser (lynx, w3m) that would take over this terminal: there the address
    printed is the way in, and no browser is started.
    """
    import os
    import webbrowser

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        print("hoisttwin view: no display here: open the address in a browser (over SSH: "
              "ssh -L PORT:127.0.0.1:PORT, with --port PORT)", flush=True)
        return
    webbrowser.open(url)


def cmd_view(args: argparse.Namespace) -> int:
    """Serve the viewer of a saved run (RUN_DIR) or of a case simulated now, until Ctrl-C
    (or ``--stop-after S``)."""
    from hoisttwin.params import ParameterError
    from hoisttwin.viz.viewer import ViewerServer, check_loopback

    check_loopback(args.host)  # before any simulation: a refused host costs nothing
    given = [name for name, value in (("RUN_DIR", args.run_dir), ("--load", args.load),
                                      ("--case", args.case), ("--scenario", args.scenario))
             if value is not None]
    if len(given) != 1:
        what = "none" if not given else " and ".join(given)
        raise ParameterError(f"view: expected one of RUN_DIR, --load KG, --case NAME or "
                             f"--scenario FILE (got {what})")
    if args.stop_after is not None and args.stop_after <= 0:
        raise ParameterError(f"--stop-after = {args.stop_after:g}: expected a time > 0 s")
    if args.port:  # a port in use is refused before a simulation, not after it
        _check_port(args.host, args.port)
    if args.run_dir is not None:
        from hoisttwin.io.runs import load_run

        result = load_run(args.run_dir)
    else:
        from hoisttwin.plant.simulate import simulate

        result = simulate(scenario_from_args(args), args.model, progress=not args.quiet)
    server = ViewerServer(result, host=args.host, port=args.port)
    with server:
        print(f"hoisttwin view: {result.scenario.label} ({result.model}) at {server.url} "
              f"— Ctrl-C stops it", flush=True)
        if not args.no_browser:
            _open_browser(server.url)
        deadline = None if args.stop_after is None else time.monotonic() + args.stop_after
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.1 if deadline is None else min(0.1, deadline - time.monotonic()))
    sys.stdout.flush()
    return 0


def register(sub: Any) -> None:
    """Register ``hoisttwin view`` on the CLI's sub-parsers."""
    p = sub.add_parser(
        "view", help="replay a run in the browser: the hoist, a time slider, error and "
                     "tensions",
        description="Open a run in the browser: the hoist drawn in its shaft (machine, "
                    "turning sheave, ropes, car, counterweight), a time slider and play "
                    "button, and the car-position error and rope tensions against time with "
                    "a cursor. Give a run folder (hoisttwin run --out DIR) or a case to "
                    "simulate now. Listens on a loopback address only (docs/viewer.md).")
    p.add_argument("run_dir", nargs="?", metavar="RUN_DIR",
                   help="a folder written by 'hoisttwin run' (or a sweep case, "
                        "OUT/dataset/case=c0007)")
    add_case_group(p, simulate_verb="simulate this ", scenario=True)
    add_run_options(p)
    add_machine_options(p)
    defer_scenario_defaults(p)
    add_model_option(p)
    p.add_argument("--host", default="127.0.0.1",
                   help="loopback address to listen on (127.0.0.1, ::1 or localhost; "
                        "default 127.0.0.1): no other is accepted")
    p.add_argument("--port", type=_port, default=0, metavar="P",
                   help="port (default 0: a free one, printed)")
    p.add_argument("--no-browser", action="store_true",
                   help="do not open a browser tab (print the address only)")
    p.add_argument("--stop-after", type=number("--stop-after", "s"), default=None,
                   metavar="S", help="stop serving after S seconds (default: at Ctrl-C)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=cmd_view)
