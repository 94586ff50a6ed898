"""``hoisttwin run``, ``cases``, ``params`` and ``crosscheck``."""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from typing import Any

from hoisttwin.cli.modes import add_rope_options
from hoisttwin.cli.options import (
    add_callback_option,
    add_case_group,
    add_force,
    add_machine_options,
    add_model_option,
    add_out,
    add_overwrite,
    add_quiet,
    add_run_options,
    check_output_size,
    defer_scenario_defaults,
    scenario_from_args,
    staged_out,
)

__all__ = ["register_run", "register_cases", "register_params", "register_crosscheck"]


def cmd_run(args: argparse.Namespace) -> int:
    """Simulate one case and write ``timeseries.csv`` + ``summary.json`` (as a unit).

    Everything about the input and the output name is checked before the simulation; the
    files are written into a hidden sibling folder that is renamed to ``--out`` at the end.
    """
    from hoisttwin.plant.simulate import simulate

    scenario = scenario_from_args(args)
    size = check_output_size(scenario, args.force)
    if args.callback != "auto" and args.model != "mujoco":
        from hoisttwin.params import ParameterError

        raise ParameterError(f"--callback {args.callback}: applies to --model mujoco only "
                             "(leave it at auto)")
    options = {"callback": args.callback} if args.model == "mujoco" else {}
    # The machine file a scenario file names is an input too (the output may not replace it).
    machine = scenario.params.source if os.path.isfile(scenario.params.source) else None
    with staged_out(args, inputs=[args.params, args.scenario, machine],
                    expected_bytes=size) as folder:
        segments = args.rope_segments if args.rope == "segments" else None
        result = simulate(scenario, args.model, rope=args.rope, rope_segments=segments,
                          progress=not args.quiet, **options)
        if args.rope == "lumped":  # a stop on slipping ropes: the no-slip figure beside it
            from hoisttwin.analysis.readouts import noslip_comparison

            noslip = noslip_comparison(result, **options)
            if noslip is not None:
                result.comparisons["noslip"] = noslip
        result.save(folder)
        if args.scenario:  # the run folder says what it ran: the scenario file beside it
            from hoisttwin.io.scenario_file import scenario_source_text

            (folder / "scenario.toml").write_text(scenario_source_text(args.scenario), "utf-8")
        # The printout is made before the folder is committed: a failure here leaves none.
        summary = result.summary()
        err = summary["key_figures"]["car_position_error_m"]
        lo, hi, where = err["min"], err["max"], ""
        if scenario.events:  # after an event the reference goes on without the car
            t_ev = scenario.events[0].time_s
            before = result["car_position_error_m"][result.time_s <= t_ev]
            lo, hi = float(before.min()), float(before.max())
            where = f" before the first event ({t_ev:g} s)"
        text = [f"{args.model} {scenario.label}: {scenario.duration_s:g} s simulated in "
                f"{result.wall_time_s:.2f} s; car position error{where} {1e3 * lo:+.3f} … "
                f"{1e3 * hi:+.3f} mm -> {args.out}",
                drive_lines(summary["drive"], levelling=not scenario.events)]
        if summary.get("events"):
            text.append(event_lines(summary["events"]))
        for ev in (summary.get("comparisons", {}).get("noslip") or {}).get("events", []):
            if ev["noslip_stopped"]:
                text.append(f"  for comparison only, on ropes that cannot slip: stopped in "
                            f"{ev['noslip_stopping_distance_m']:.3f} m, "
                            f"{ev['noslip_stopping_time_s']:.2f} s")
        if summary.get("safety"):
            text.append(safety_lines(summary["safety"]))
    print("\n".join(text))
    for line in summary["warnings"]:  # one "hoisttwin: warning: …" line each (cli.boundary)
        warnings.warn(line, stacklevel=1)
    return 0


def _num(x: float | None, fmt: str) -> str:
    """``x`` formatted, or "–" where the quantity has no value."""
    return "–" if x is None else format(x, fmt)


def event_lines(events: dict[str, Any]) -> str:
    """One line per event (what the stop measured) and one per struck buffer (docs/events.md)."""
    lines = []
    for ev in events["events"]:
        line = f"{ev['kind']} at {ev['time_s']:.2f} s"
        if ev.get("stopped"):
            line += (f": car stopped in {ev['stopping_distance_m']:.3f} m, "
                     f"{ev['stopping_time_s']:.2f} s (mean {_num(ev['mean_decel_m_s2'], '.2f')}"
                     f", peak {_num(ev['peak_decel_m_s2'], '.2f')} m/s²)")
        elif "stopped" in ev:
            line += ": the car did not stop and stay stopped within the run"
        line += f"; rope slip {1e3 * ev['slip_during_event_m']:+.1f} mm"
        if ev["slack"]:
            line += "; a rope went slack"
        lines.append(line)
    for name, b in (events.get("buffers") or {}).items():
        if b["struck"]:
            lines.append(f"{name} buffer: peak {b['peak_force_N'] / 1e3:.1f} kN at "
                         f"{b['t_peak_force_s']:.2f} s, compression "
                         f"{1e3 * b['peak_compression_m']:.0f} mm of {1e3 * b['stroke_m']:.0f}"
                         + (" (beyond the stroke)" if b["beyond_stroke"] else ""))
    return "\n".join(lines)


def safety_lines(safety: dict[str, Any]) -> str:
    """The safety chain's readouts, one line each (docs/safety_chain.md): the governor's trip
    and the gear's stop, each buffer strike, the jumps, the brake per set, with verdicts."""
    lines = []
    gov = safety.get("governor")
    if gov and gov.get("kind") == "ucm":
        line = (f"unintended car movement detected {gov['detected_at_m']:.3f} m from the "
                f"landing at {gov['trip_s']:.3f} s")
        if gov.get("stopped"):
            line += f"; stopped {gov['stop_distance_from_landing_m']:.3f} m from it"
        lines += [line, f"  verdict: {gov['verdict']}"]
    elif gov and gov.get("trip_s") is not None:
        lo, hi = gov["trip_window_m_s"]
        line = (f"governor tripped {gov['direction']} at {gov['trip_s']:.3f} s, "
                f"{abs(gov['trip_speed_m_s']):.3f} m/s (window {lo:.2f} … {hi:.2f} m/s)")
        if gov.get("stopped") and gov.get("mean_decel_g") is not None \
                and "stop_distance_from_trip_m" in gov:
            line += (f"; stopped {gov['stop_distance_from_trip_m']:.2f} m after the trip, mean "
                     f"deceleration {gov['mean_decel_g']:.2f} g_n")
        lines.append(line)
        lines.append(f"  verdict: {gov['verdict']}")
        if gov.get("jump"):
            lines.append(f"  jump: {gov['jump']['verdict']}")
    for name, b in (safety.get("buffer_strikes") or {}).items():
        if "mean_decel_g" in b:
            lines.append(f"{name} buffer strike at {b['strike_speed_m_s']:.2f} m/s: mean "
                         f"{b['mean_decel_g']:.2f} g_n, peak {b['peak_decel_g']:.2f} g_n, "
                         f"{b['time_above_2_5_g_s']:.3f} s above 2.5 g_n")
        lines.append(f"  verdict: {b['verdict']}")
        if b.get("jump"):
            lines.append(f"  jump: {b['jump']['verdict']}")
    brake = safety.get("brake_sets")
    if brake:
        lines.append(f"brake per set (EN 81-20 5.9.2.2.2): {brake['verdict']}")
    return "\n".join(lines)


def drive_lines(drive: dict[str, Any], levelling: bool = True) -> str:
    """Peak motor torque (and time at the torque limit), then the levelling error 1 s after
    each stop, one short line each (docs/control.md §3; not with events, whose stops are not
    at a landing)."""
    limit = (f", {drive['time_at_torque_limit_s']:.2f} s at the "
             f"{drive['torque_limit_N_m']:g} N·m limit" if "time_at_torque_limit_s" in drive
             else "")
    lines = [f"{drive['controller']}: peak motor torque {drive['peak_torque_N_m']:.0f} N·m at "
             f"{drive['peak_torque_t_s']:.2f} s{limit}"]
    lines += [f"stop {s['index']} (car at {s['car_position_ref_m']:+.3f} m): levelling error "
              f"{1e3 * s['levelling_error_m']:+.3f} mm at {s['t_s']:.2f} s"
              for s in drive["stops"] if levelling]
    return "\n".join(lines)


def cmd_cases(args: argparse.Namespace) -> int:
    """List the named load cases of a machine file."""
    from hoisttwin.params import load_params, thesis_params

    p = load_params(args.params) if args.params else thesis_params()
    print(f"# load cases of {p.source} (max load {p.car.max_load_kg:g} kg)")
    print(f"{'name':<10} {'load_kg':>8}")
    for name, load in p.cases.items():
        print(f"{name:<10} {load:>8g}")
    return 0


def cmd_params(args: argparse.Namespace) -> int:
    """Print the shipped machine file."""
    from hoisttwin.params import thesis_params_text

    sys.stdout.write(thesis_params_text())
    return 0


def cmd_crosscheck(args: argparse.Namespace) -> int:
    """Run both backends on one case; exit 1 if any column differs beyond its tolerance."""
    from hoisttwin.analysis.crosscheck import crosscheck, format_table

    scenario = scenario_from_args(args)
    check_output_size(scenario, args.force, runs=2)  # nothing is written, but memory counts
    report = crosscheck(scenario, progress=not args.quiet)
    print(format_table(report))
    return 0 if report["pass"] else 1


def _case_options(p: argparse.ArgumentParser, scenario: bool = False) -> None:
    add_case_group(p, scenario=scenario)
    add_run_options(p)
    add_machine_options(p)
    if scenario:
        defer_scenario_defaults(p)


def register_run(sub: Any) -> None:  # noqa: D103
    p = sub.add_parser("run", help=HELP["run"])
    _case_options(p, scenario=True)
    add_out(p)
    add_overwrite(p)
    add_quiet(p)
    add_model_option(p)
    add_callback_option(p)
    add_rope_options(p)
    add_force(p)
    p.set_defaults(func=cmd_run)


def register_cases(sub: Any) -> None:  # noqa: D103
    p = sub.add_parser("cases", help=HELP["cases"])
    p.add_argument("--params", metavar="FILE", help="machine parameter file (TOML)")
    p.set_defaults(func=cmd_cases)


def register_params(sub: Any) -> None:  # noqa: D103
    p = sub.add_parser("params", help=HELP["params"])
    p.set_defaults(func=cmd_params)


def register_crosscheck(sub: Any) -> None:  # noqa: D103
    p = sub.add_parser("crosscheck", help=HELP["crosscheck"])
    _case_options(p)
    add_quiet(p)
    add_force(p)
    p.set_defaults(func=cmd_crosscheck)


HELP = {
    "run": "simulate one case and write timeseries.csv + summary.json",
    "cases": "list the named load cases",
    "params": "print the shipped parameter file (copy it to edit)",
    "crosscheck": "run both models and compare them",
}
