"""``hoisttwin mjcf``: the compiled twin of one case as a self-standing MJCF file."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hoisttwin.cli.modes import add_rope_options
from hoisttwin.cli.options import add_case_group, add_out, add_overwrite, override, staged_out

__all__ = ["register", "cmd_mjcf"]


def cmd_mjcf(args: argparse.Namespace) -> int:
    """Write the twin of ``--load``/``--case`` at static equilibrium to ``--out`` (.xml).

    Everything is checked, the model built and compiled before the file appears; it is
    written into a hidden sibling folder and moved into place when complete.
    """
    from hoisttwin.params import ParameterError

    if Path(args.out).suffix.lower() != ".xml":
        raise ParameterError(f"--out {args.out!r}: expected a file name ending in .xml")
    from hoisttwin.plant.scenario import build_case

    scenario = build_case(load_kg=args.load, case=args.case, params=args.params,
                          overrides=dict(args.set))
    stage = staged_out(args, kind="file", inputs=[args.params])
    stage.prepare()
    from hoisttwin.plant.export import mjcf_text

    segments = args.rope_segments if args.rope == "segments" else None
    text = mjcf_text(scenario, rope=args.rope, segments=segments)
    stage.file().write_text(text, encoding="utf-8")
    stage.commit()
    ropes = "lumped ropes" if segments is None else f"{segments}-link ropes"
    print(f"MJCF of {scenario.label}, {ropes}, at static equilibrium (keyframe "
          f"'equilibrium') -> {args.out}")
    return 0


def register(sub: Any) -> None:
    """Register ``hoisttwin mjcf`` on the CLI's sub-parsers."""
    p = sub.add_parser(
        "mjcf", help="write the compiled twin of a case as a self-standing MJCF file",
        description="Write the MuJoCo twin of one case as an MJCF file that loads and holds "
                    "still on its own (no Python callback): masses, inertias and rope "
                    "stiffness of the static equilibrium, the speed loop as a velocity "
                    "actuator, the balance torque as a constant one, a keyframe "
                    "'equilibrium'. What it lacks against the full twin: models/README.md.")
    add_case_group(p)
    add_rope_options(p)
    p.add_argument("--params", metavar="FILE", help="machine parameter file (TOML)")
    p.add_argument("--set", type=override, action="append", default=[], metavar="KEY=VALUE",
                   help="override one parameter, e.g. --set rope.youngs_modulus_Pa=1.9e11")
    add_out(p, metavar="FILE.xml", what="the MJCF file to write (.xml)")
    add_overwrite(p)
    p.set_defaults(func=cmd_mjcf)
