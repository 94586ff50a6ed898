"""``hoisttwin scenarios``: list the shipped scenario files, or copy them to edit."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["register"]


def cmd_scenarios(args: argparse.Namespace) -> int:
    """Print name and description of each shipped scenario; ``--copy DIR`` writes the files.

    The copy is one unit (a new folder, staged and renamed): an existing folder is refused
    unless ``--overwrite`` replaces it as a whole.
    """
    from hoisttwin.io.scenario_file import load_scenario_file, scenario_text, shipped_scenarios

    names = shipped_scenarios()
    if args.copy:
        from hoisttwin.files import StagedOutput

        with StagedOutput(args.copy, overwrite=args.overwrite, option="--copy") as folder:
            for name in names:
                (folder / f"{name}.toml").write_text(scenario_text(name), "utf-8")
        print(f"{len(names)} scenario files -> {args.copy} (run one with 'hoisttwin run "
              f"--scenario {args.copy}/NAME.toml --out DIR')")
        return 0
    print("# shipped scenarios (hoisttwin run --scenario NAME --out DIR; --copy DIR to edit)")
    width = max(len(n) for n in names)
    for name in names:
        sf = load_scenario_file(name)
        print(f"{name:<{width}}  {sf.description}")
    return 0


def register(sub: Any) -> None:  # noqa: D103
    p = sub.add_parser("scenarios", help="list the shipped scenario files (--copy DIR to edit)")
    p.add_argument("--copy", metavar="DIR", help="copy every shipped scenario file into DIR "
                                                "(a new folder)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing DIR as a whole")
    p.set_defaults(func=cmd_scenarios)
