"""``hoisttwin synth``: SYNTHETIC logs in the measured format, with the truth beside them."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from hoisttwin.cli.options import (
    add_case_group,
    add_model_option,
    add_out,
    add_overwrite,
    add_quiet,
    number,
    override,
    staged_out,
)

__all__ = ["register", "cmd_synth"]

#: Most logs one synth writes.
MAX_RUNS = 100

HELP = "write SYNTHETIC logs (measured format, realistic sensors, faults) with their truth"


def _whole(name: str, lo: int, hi: int | None = None) -> Any:
    def conv(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = lo - 1
        if value < lo or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(
                f"{name} = {text!r}: expected a whole number ≥ {lo}"
                + (f" and ≤ {hi}" if hi is not None else ""))
        return value
    conv.__name__ = name
    return conv


def _noise(text: str) -> tuple[str, float]:
    from hoisttwin.io.sensor_model import NOISE_KEYS

    key, sep, value = text.partition("=")
    if not sep or key not in NOISE_KEYS:
        raise argparse.ArgumentTypeError(
            f"--noise {text!r}: expected KEY=VALUE with KEY one of {', '.join(NOISE_KEYS)}")
    try:
        v = float(value)
    except ValueError:
        v = float("nan")
    if not v >= 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"--noise {text!r}: expected a finite value ≥ 0 "
                                         "(counts/rev, rad/s, m, m/s, m/s², N·m)")
    return key, v


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``hoisttwin synth`` on the CLI's sub-parsers."""
    from hoisttwin.io.sensor_model import FAULT_KINDS, SensorModel

    d = SensorModel()
    p = subparsers.add_parser(
        "synth", help=HELP,
        description="Simulate a case with the twin and write SYNTHETIC logs in the measured "
                    "format of docs/measured_data.md (time_s, rotor_angle_rad, "
                    "rotor_speed_rad_s, car_position_m, car_speed_m_s, car_accel_m_s2, "
                    "motor_torque_Nm) with a sensor model, and beside each log its truth "
                    "(<name>_truth.csv, run's column names) and a JSON sidecar with every "
                    "injected value. Not measured data. See docs/observer.md.")
    add_case_group(p, simulate_verb="simulated ")
    add_model_option(p, default="mujoco")
    # Each log holds a copy of the run (--runs 1000000 ran out of time, not of a check).
    p.add_argument("--runs", type=_whole("--runs", 1, MAX_RUNS), default=1, metavar="N",
                   help=f"number of logs (independent noise; default 1, at most {MAX_RUNS})")
    p.add_argument("--seed", type=_whole("--seed", 0), default=0, metavar="S",
                   help="seed of every random draw (default 0)")
    p.add_argument("--noise", type=_noise, action="append", default=[], metavar="KEY=VALUE",
                   help="sensor noise (std) or resolution: rotor_counts (counts/rev, default "
                        f"{d.rotor_counts_per_rev}), rotor_speed ({d.rotor_speed_noise_rad_s:g} "
                        f"rad/s), car_position ({d.car_position_noise_m:g} m), car_speed "
                        f"({d.car_speed_noise_m_s:g} m/s), car_accel "
                        f"({d.car_accel_noise_m_s2:g} m/s²), torque ({d.torque_noise_Nm:g} N·m)")
    p.add_argument("--torque-offset", type=number("--torque-offset", "N·m"),
                   default=d.torque_offset_Nm, metavar="NM",
                   help=f"offset of the torque channel, N·m (default {d.torque_offset_Nm:g})")
    p.add_argument("--clock-offset", type=number("--clock-offset", "s"),
                   default=d.clock_offset_s, metavar="S",
                   help=f"log clock offset t_log = t_model + S (default {d.clock_offset_s:g})")
    p.add_argument("--fault", action="append", default=[], metavar="KIND:...",
                   help="inject a fault: " + ", ".join(v[0] for v in FAULT_KINDS.values())
                        + " (slip: kinematic, MM of slip from START_S to END_S; load: in "
                          "the MuJoCo twin, +KG added at T_S; stiffness: in the MuJoCo twin, "
                          "the ropes' modulus × FACTOR from T_S, e.g. stiffness:21:0.9; brake: "
                          "the brake drags with NM N·m from START_S to END_S while the drive "
                          "runs, in the plant's brake events)")
    p.add_argument("--brake-test", action="store_true",
                   help="instead of the trips: a service brake test at the top landing "
                        "(the car at rest with --load, up to 125 %% of rated; the brake "
                        "closed; the drive's torque ramped at 1000 N·m/s in the load's "
                        "direction up to --brake-test-torque; a brake_command column), for "
                        "'hoisttwin monitor''s brake_torque detector (docs/monitor.md); a weak "
                        "brake: --set brake.torque_N_m=…")
    p.add_argument("--brake-test-torque", type=number("--brake-test-torque", "N·m"),
                   default=None, metavar="NM",
                   help="largest torque against the closed brake, N·m (default 1.5 × the "
                        "machine's required holding torque, EN 81-20 5.9.2.2.2 as in "
                        "docs/safety_chain.md §4)")
    p.add_argument("--effects", choices=("sensors", "compare"), default="sensors",
                   help="sensors (default): the sensor model above, torque and accelerometer "
                        "columns, the truth beside each log; compare: the example logs of "
                        "docs/measured_data.md §6 for 'hoisttwin compare' (encoder offsets, "
                        "rope creep, speed spikes; four columns, no truth)")
    p.add_argument("--start", choices=("equilibrium", "zero"), default="equilibrium",
                   help="initial state of the simulated run (default equilibrium)")
    p.add_argument("--duration", type=number("--duration", "s"), default=None, metavar="S",
                   help="simulated time, s (default 50: the thesis' two trips; a brake test "
                        "sets its own)")
    p.add_argument("--params", metavar="FILE", help="machine parameter file (TOML)")
    p.add_argument("--set", type=override, action="append", default=[], metavar="KEY=VALUE",
                   help="override one parameter, e.g. --set rope.youngs_modulus_Pa=1.9e11")
    add_out(p)
    add_overwrite(p)
    add_quiet(p)
    p.set_defaults(func=cmd_synth)
    return p


def cmd_synth(args: argparse.Namespace) -> int:
    """Run ``hoisttwin synth``: everything is checked before anything is simulated."""
    from hoisttwin.constants import DEFAULT_SAMPLE_INTERVAL_S
    from hoisttwin.io.synthetic import (
        NOISE_KEYS,
        SYNTH_SAMPLE_S,
        SensorModel,
        SyntheticEffects,
        brake_drag_case,
        load_change_changes,
        measured_logs,
        parse_fault,
        stiffness_changes,
        synthetic_logs,
        write_logs,
    )
    from hoisttwin.params import ParameterError
    from hoisttwin.plant.scenario import build_case
    from hoisttwin.plant.simulate import simulate

    if args.effects == "compare":
        given = [o for o, v in (("--noise", args.noise), ("--fault", args.fault),
                                ("--torque-offset", args.torque_offset
                                 != SensorModel.torque_offset_Nm)) if v]
        if given:
            raise ParameterError(f"{given[0]}: applies to --effects sensors only (the compare "
                                 "example has its own effects, docs/measured_data.md §6)")
    if args.brake_test:
        return _brake_test(args)
    if args.brake_test_torque is not None:
        raise ParameterError("--brake-test-torque: applies to --brake-test only")
    if args.duration is None:
        args.duration = 50.0
    faults = tuple(parse_fault(f, plant_faults=True) for f in args.fault)
    noise: dict[str, float] = {}
    for key, value in args.noise:
        if NOISE_KEYS[key] in noise:
            raise ParameterError(f"--noise {key}=…: given twice: expected each key once")
        # Counts that are not whole reach SensorModel as they are (refused), not truncated.
        noise[NOISE_KEYS[key]] = int(value) if key == "rotor_counts" and value.is_integer() \
            else value
    try:
        sensors = SensorModel(torque_offset_Nm=args.torque_offset,
                              clock_offset_s=args.clock_offset, **noise)
    except ValueError as exc:  # named by the option that gave the field
        option = {"torque_offset_Nm": "--torque-offset", "clock_offset_s": "--clock-offset"
                  }.get(str(exc).split(" =", 1)[0], "--noise")
        raise ParameterError(f"{option}: {exc}") from None
    # The compare example is made from 5 ms samples, as tools/make_synthetic_logs.py always
    # made it (the numbers of docs/measured_data.md §6).
    dt = SYNTH_SAMPLE_S if args.effects == "sensors" else DEFAULT_SAMPLE_INTERVAL_S
    scenario = build_case(load_kg=args.load, case=args.case, params=args.params,
                          overrides=dict(args.set), duration_s=args.duration,
                          start=args.start, sample_interval_s=dt)
    events, brake_overrides = brake_drag_case(scenario.params, faults)
    if events:
        if "brake.torque_N_m" in dict(args.set):
            raise ParameterError("--set brake.torque_N_m=…: with --fault brake:… the drag sets "
                                 "the run's brake torque: expected one of the two")
        scenario = build_case(load_kg=args.load, case=args.case, params=args.params,
                              overrides={**dict(args.set), **brake_overrides},
                              duration_s=args.duration, start=args.start,
                              sample_interval_s=dt, events=events)
    for f in faults:
        kind = f.describe()["kind"]
        if f.end_s > scenario.duration_s:
            raise ParameterError(f"--fault {kind}:{f.start_s:g}:…: ends after the "
                                 f"run ({scenario.duration_s:g} s): expected END_S ≤ --duration")
    changes = load_change_changes(scenario, faults) + stiffness_changes(scenario, faults)
    for f in faults:
        kind = f.describe()["kind"]
        if kind in ("load", "stiffness", "brake") and args.model != "mujoco":
            raise ParameterError(f"--fault {kind}:…: needs --model mujoco (the plant changes "
                                 "in the MuJoCo twin's stepping session)")
    if (changes or events) and args.effects != "sensors":
        raise ParameterError("--fault: applies to --effects sensors only")
    total = scenario.load_kg
    for f in sorted((f for f in faults if f.describe()["kind"] == "load"),
                    key=lambda f: f.start_s):
        total += f.delta_kg
        if not 0.0 <= total <= 1.5 * scenario.params.car.max_load_kg:
            raise ParameterError(f"--fault load:{f.start_s:g}:{f.delta_kg:g}: the load would "
                                 f"be {total:g} kg: expected 0 … "
                                 f"{1.5 * scenario.params.car.max_load_kg:g} kg (1.5 × rated)")
    with staged_out(args, inputs=[args.params]) as folder:
        options = {"record_changes": changes} if changes else {}
        result = simulate(scenario, args.model, progress=not args.quiet, **options)
        if args.effects == "sensors":
            logs = measured_logs(result, runs=args.runs, seed=args.seed, sensors=sensors,
                                 faults=faults)
        else:
            logs = synthetic_logs(result, runs=args.runs, seed=args.seed,
                                  effects=SyntheticEffects(time_offset_s=args.clock_offset))
        paths = write_logs(logs, folder)
        summary = {"synthetic": True, "command": "hoisttwin synth", "model": args.model,
                   "effects": args.effects,
                   "load_kg": float(scenario.load_kg), "seed": args.seed, "runs": args.runs,
                   "logs": [p.name for p in paths],
                   "truth": [f"{log.name}_truth.csv" for log in logs if log.truth is not None],
                   "sensors": logs[0].injected.get("sensors"),
                   "compare_effects": logs[0].injected.get("effects"),
                   "time_offsets_s": [log.injected.get("time_offset_s",
                                                       sensors.clock_offset_s)
                                      for log in logs],
                   "faults": [f.describe() for f in faults],
                   "scenario": scenario.describe()}
        (Path(folder) / "summary.json").write_text(json.dumps(summary, indent=2), "utf-8")
    offsets = ", ".join(f"{x:.4f}" for x in summary["time_offsets_s"])
    print(f"synth: {len(paths)} SYNTHETIC log(s) (not measured data), {args.model} model, "
          f"load {scenario.load_kg:g} kg, seed {args.seed}, {args.effects} effects, clock "
          f"offsets {offsets} s -> {args.out}")
    return 0


def _brake_test(args: argparse.Namespace) -> int:
    """``synth --brake-test``: the log of a service brake test (io.synthetic.brake_test_case)."""
    from hoisttwin.analysis.monitor import required_brake_torque
    from hoisttwin.io.synthetic import (
        SYNTH_SAMPLE_S,
        SensorModel,
        brake_test_case,
        measured_logs,
        write_logs,
    )
    from hoisttwin.params import ParameterError, load_params, thesis_params
    from hoisttwin.plant.scenario import build_case
    from hoisttwin.plant.simulate import simulate

    for option, given in (("--fault", args.fault), ("--duration", args.duration is not None),
                          ("--effects compare", args.effects != "sensors"),
                          ("--start zero", args.start != "equilibrium")):
        if given:
            raise ParameterError(f"{option}: not with --brake-test (the test sets the car at "
                                 "rest at the top landing, its own duration and no faults)")
    if args.model != "mujoco":
        raise ParameterError("--brake-test: needs --model mujoco (the test's torque ramp is "
                             "run on the MuJoCo twin's brake and drive events)")
    noise: dict[str, float] = {}
    from hoisttwin.io.synthetic import NOISE_KEYS
    for key, value in args.noise:
        noise[NOISE_KEYS[key]] = int(value) if key == "rotor_counts" else value
    try:
        sensors = SensorModel(torque_offset_Nm=args.torque_offset,
                              clock_offset_s=args.clock_offset, **noise)
    except ValueError as exc:
        raise ParameterError(f"--noise: {exc}") from None
    base = load_params(args.params) if args.params else thesis_params()
    tested = base.replace(dict(args.set))
    if tested.brake is None:
        raise ParameterError("--brake-test: the machine file has no [brake] section "
                             "(torque_N_m, delay_s, rise_time_s): expected one")
    # The requirement is the machine file's (before --set: a weak brake is made with --set
    # brake.torque_N_m and must be tested against what the machine needs).
    required = required_brake_torque(base if base.brake is not None else tested)
    test_torque = (1.5 * required["required_N_m"] if args.brake_test_torque is None
                   else args.brake_test_torque)
    if not 0.0 < test_torque <= 1e5:
        raise ParameterError(f"--brake-test-torque {test_torque:g}: expected 0 < NM ≤ 1e5 N·m")
    load = args.load if args.case is None else base.case_load(args.case)
    probe = build_case(load_kg=load, params=tested, profile="static", duration_s=1.0,
                       max_load_fraction=1.25)
    case = brake_test_case(tested, probe.load_kg, test_torque)
    scenario = build_case(load_kg=probe.load_kg, params=tested, profile="static",
                          duration_s=case["duration_s"], sample_interval_s=SYNTH_SAMPLE_S,
                          events=case["events"], max_load_fraction=1.25)
    info = {"brake_test": {
        "kind": "static torque test against the closed brake, car at rest at the top "
                "landing, drive ramping in the load's direction",
        "brake_torque_N_m": float(tested.brake.torque_N_m),
        "brake_kinetic_ratio": float(tested.brake.kinetic_ratio),
        "required": required,
        "test_torque_N_m": float(test_torque),
        "ramp_N_m_s": case["ramp_N_m_s"], "ramp_step_s": case["ramp_step_s"],
        "ramp_start_s": case["ramp_start_s"], "ramp_end_s": case["ramp_end_s"],
        "ramp_sign": case["ramp_sign"],
        "brake_command_s": list(case["brake_command_s"]),
        "holds": bool(tested.brake.torque_N_m >= test_torque),
        "time": "model time"}}
    with staged_out(args, inputs=[args.params]) as folder:
        result = simulate(scenario, "mujoco", progress=not args.quiet)
        logs = measured_logs(result, runs=args.runs, seed=args.seed, sensors=sensors,
                             brake_command_s=case["brake_command_s"], extra=info)
        paths = write_logs(logs, folder)
        summary = {"synthetic": True, "command": "hoisttwin synth --brake-test",
                   "model": "mujoco", "load_kg": float(scenario.load_kg), "seed": args.seed,
                   "runs": args.runs, "logs": [p.name for p in paths],
                   "truth": [f"{log.name}_truth.csv" for log in logs],
                   "sensors": logs[0].injected.get("sensors"), **info,
                   "scenario": {k: v for k, v in scenario.describe().items()
                                if k != "events"},
                   "events": f"{len(case['events'])} (brake, a drive_fault staircase, "
                             "release_brake)"}
        (Path(folder) / "summary.json").write_text(json.dumps(summary, indent=2), "utf-8")
    print(f"synth: {len(paths)} SYNTHETIC brake test log(s) (not measured data), load "
          f"{scenario.load_kg:g} kg, brake {tested.brake.torque_N_m:g} N·m, test torque "
          f"{test_torque:.0f} N·m (required {required['required_N_m']:.0f} N·m), seed "
          f"{args.seed} -> {args.out}")
    return 0
