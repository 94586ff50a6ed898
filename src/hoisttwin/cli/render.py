"""``hoisttwin render``: an off-screen animation of a run (docs/rendering.md)."""

from __future__ import annotations

import argparse
import glob
import time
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
from hoisttwin.constants import PROFILES
from hoisttwin.viz.render.settings import (
    CAMERAS,
    DEFAULT_CAMERA,
    DEFAULT_FPS,
    DEFAULT_INSET,
    DEFAULT_SIZE,
    check_scalars,
    check_size,
)

__all__ = ["register", "cmd_render"]

HELP = "animate a run off-screen: MuJoCo scene + live traces -> MP4"
#: Largest --exaggerate: deformations of ~1e-3 m drawn 1e5 times larger fill the shaft.
MAX_EXAGGERATE = 1e5


def _size(text: str) -> tuple[int, int]:
    """Parse ``--size WIDTHxHEIGHT`` (range and parity: :func:`check_size`, after parsing)."""
    w, _, h = text.lower().partition("x")
    try:
        return int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--size {text!r}: expected WIDTHxHEIGHT in px, e.g. 1280x720") from None


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``render`` command to the ``hoisttwin`` sub-command parsers.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``parser.add_subparsers(...)``.

    Returns
    -------
    argparse.ArgumentParser
        The ``render`` parser (its ``func`` default is :func:`cmd_render`).
    """
    p = subparsers.add_parser(
        "render", help=HELP,
        description="Animate a run off-screen (no display needed): the MuJoCo scene beside "
                    "live traces, written as H.264 MP4.")
    add_case_group(p, run_dir=True, simulate_verb="simulate this ")
    add_model_option(p, default="mujoco")
    p.add_argument("--profile", choices=PROFILES, default="thesis",
                   help="reference for --load/--case (default: the thesis' two trips)")
    add_machine_options(p)
    p.add_argument("--start-time", type=number("--start-time", "s"), default=None, metavar="S",
                   help="time of the first frame, s (default: the start of the run)")
    p.add_argument("--duration", type=number("--duration", "s"), default=None, metavar="S",
                   help="animated time, s (default: to the end of the run; --load/--case "
                        "simulate up to start time + duration, or 50 s)")
    p.add_argument("--fps", type=number("--fps", "frames/s"), default=DEFAULT_FPS, metavar="N",
                   help=f"frames per second (default {DEFAULT_FPS:g})")
    p.add_argument("--size", type=_size, default=DEFAULT_SIZE, metavar="WxH",
                   help="frame size in px (default 1280x720)")
    p.add_argument("--camera", default=DEFAULT_CAMERA, metavar="NAME",
                   help="main camera: " + "; ".join(f"{k}: {v}" for k, v in CAMERAS.items())
                   + f" (default {DEFAULT_CAMERA})")
    p.add_argument("--inset", default=DEFAULT_INSET, metavar="NAME",
                   help=f"picture-in-picture camera, or 'none' (default {DEFAULT_INSET})")
    p.add_argument("--no-strip", dest="strip", action="store_false",
                   help="leave out the whole-shaft strip at the left of the frame")
    p.add_argument("--exaggerate", type=number("--exaggerate", "(a factor)"), default=1.0,
                   metavar="X", help="draw stator displacement, tilt and rope stretch X times "
                                     "larger (default 1: true scale); the frame says so")
    p.add_argument("--stills", type=int, default=0, metavar="N",
                   help="also save N evenly spaced frames as OUT_still_<frame>.png")
    p.add_argument("--timing", action="store_true",
                   help="print where the time went (simulation, rendering, panel, encoding)")
    add_out(p, "FILE.mp4", "video file to write")
    add_overwrite(p)
    add_quiet(p)
    p.set_defaults(func=cmd_render)
    return p


def cmd_render(args: argparse.Namespace) -> int:
    """Run ``hoisttwin render``: simulate or load a run, animate it, print one summary line.

    Raises
    ------
    ParameterError
        On any bad option (the CLI reports it as one line, exit code 2).
    """
    from hoisttwin.constants import THESIS_DURATION_S
    from hoisttwin.params import ParameterError
    from hoisttwin.plant.scenario import build_case
    from hoisttwin.viz.render import gl_backend, render_video, scene_spec
    from hoisttwin.viz.render.scene import check_cameras

    out = Path(args.out)
    if out.suffix.lower() != ".mp4":
        raise ParameterError(f"--out {args.out!r}: expected a file name ending in .mp4")
    inset = None if args.inset.lower() == "none" else args.inset
    # Cheap checks first: a typo must not cost a simulation.
    check_size(args.size)
    check_scalars(args.fps, args.exaggerate, args.stills)
    if args.exaggerate > MAX_EXAGGERATE:
        raise ParameterError(f"--exaggerate {args.exaggerate:g}: expected at most "
                             f"{MAX_EXAGGERATE:g} (the rope stretch is ~1e-3 m; more draws "
                             "nothing but overflow)")
    if args.start_time is not None and args.start_time < 0.0:
        raise ParameterError(f"--start-time {args.start_time:g}: expected ≥ 0 s")
    if args.duration is not None and not args.duration > 0.0:
        raise ParameterError(f"--duration {args.duration:g}: expected > 0 s")
    # The video and its stills are written into a hidden folder next to --out and moved
    # into place when complete; the CLI's boundary removes the folder on any failure.
    if args.run is not None:
        from hoisttwin.files import inside
        from hoisttwin.io.dataset import DATASET_DIR, is_dataset_case

        # A video may go into its run folder (it replaces none of the files read), but not
        # into a sweep's dataset: every file there is read as a Parquet partition.
        if (is_dataset_case(args.run) or Path(args.run).name == DATASET_DIR) \
                and inside(out.parent, Path(args.run).parent):
            raise ParameterError(f"--out {args.out!r}: inside the sweep dataset of --run "
                                 f"{args.run!r}: every file there is read as a case; choose a "
                                 "name outside the dataset folder")
    stage = staged_out(args, kind="file", inputs=[args.run, args.params],
                       companions=[f"{glob.escape(out.stem)}_still_*.png"])
    stage.prepare()
    sim_s = load_s = 0.0
    if args.run is not None:
        from hoisttwin.io.runs import load_run

        t0 = time.perf_counter()
        result = load_run(args.run)
        load_s = time.perf_counter() - t0
        gl_backend()
        probe_s = time.perf_counter() - t0 - load_s
    else:
        start = args.start_time or 0.0
        end = start + args.duration if args.duration is not None else THESIS_DURATION_S
        if start >= end:
            raise ParameterError(f"--start-time {start:g}: expected < {end:g} s (the end of "
                                 f"the simulation; give --duration)")
        scenario = build_case(load_kg=args.load, case=args.case, params=args.params,
                              overrides=dict(args.set), profile=args.profile, start=args.start,
                              duration_s=end,
                              balance_torque_error_N_m=args.balance_torque_error,
                              coupling=args.coupling,
                              controller=getattr(args, "controller", "thesis"))
        t0 = time.perf_counter()
        gl_backend()  # before the simulation imports mujoco; and fail before spending it
        probe_s = time.perf_counter() - t0
        model = scene_spec(scenario.params, scenario.load_kg, args.size).compile()  # ≈ 5 ms
        check_cameras({model.camera(i).name for i in range(model.ncam)}, args.camera, inset)
        from hoisttwin.plant.simulate import simulate

        t0 = time.perf_counter()
        result = simulate(scenario, args.model, progress=not args.quiet)
        sim_s = time.perf_counter() - t0
    report = render_video(result, stage.file(), start_s=args.start_time,
                          duration_s=args.duration,
                          fps=args.fps, size=args.size, camera=args.camera, inset=inset,
                          strip=args.strip, exaggerate=args.exaggerate, stills=args.stills,
                          progress=not args.quiet)
    report.seconds["setup"] += probe_s  # the backend probe belongs to the setup
    if sim_s:
        report.seconds["simulation"] = sim_s
    if load_s:
        report.seconds["load"] = load_s
    report.seconds["total"] += sim_s + load_s + probe_s
    stage.commit()
    w, h = report.size
    print(f"rendered {report.frames} frames ({report.frames / report.fps:g} s at "
          f"{report.fps:g} fps, {w}x{h}, camera {args.camera}, {report.backend}) in "
          f"{report.seconds['total']:.1f} s -> {args.out}")
    for still in report.stills:
        print(f"still -> {out.with_name(still.name)}")
    if args.timing:
        print(report.profile_table())
    return 0
