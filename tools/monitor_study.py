"""Detection delay and false alarms of ``hoisttwin monitor``'s detectors over many seeds.

The numbers of docs/monitor.md §4. Logs are made as ``hoisttwin synth`` makes them (MuJoCo
twin, the issue's sensor model), the detectors run as ``hoisttwin monitor`` runs them:

* clean: short trips (four 6 m trips in 29 s) at several loads × noise seeds — the
  false-alarm count of every time-series detector over ``4 × loads × runs`` trips;
* slip: the same runs with one kinematic slip episode (0.2 s ramp) of each size at a random
  time (rest or travel);
* load change: ±KG in the plant (one MuJoCo run each) on the thesis' two trips (50 s), at
  a random time within the first 0.8 s of a constant-speed phase (``--load-when cruise``)
  or anywhere in 6–11 s of a trip (``--load-when trip``);
* stiffness: the thesis' first trip (20 s), rope modulus −10 % and nominal, noise seeds.

With ``--brake-and-drops`` (docs/monitor.md §5) instead:

* brake drag: the thesis' two trips (50 s) at random loads, the brake dragging with each
  torque for 2 s from a random time inside a trip; its detector's delay and false alarms;
* clean short trips at several loads: the brake-drag detector's false alarms;
* stiffness drop mid-trip: the rope modulus × 0.9 and × 0.8 at a random time of a trip's
  constant-speed phase, and clean logs (the change-point's time error, false alarms);
* brake test: ``synth --brake-test`` logs of brakes of several torques against the thesis
  machine's required 3179 N·m, noise seeds (alarm right or wrong, estimate error).

    python tools/monitor_study.py --brake-and-drops --runs 4

    python tools/monitor_study.py --loads 0,320,700,1000,1385 --runs 5      # 100 clean trips
    python tools/monitor_study.py --quick                                   # a small version
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hoisttwin.analysis.monitor import MonitorSettings, monitor_log, read_injected, score
from hoisttwin.io.measured import read_logs
from hoisttwin.io.synthetic import (
    SYNTH_SAMPLE_S,
    load_change_changes,
    measured_logs,
    parse_fault,
    read_truth,
    write_logs,
)
from hoisttwin.params import thesis_params
from hoisttwin.plant.scenario import build_case
from hoisttwin.plant.simulate import simulate

#: Four 6 m trips (start s, distance m) in 29 s: each 5.0 s long, 1.8 s apart.
SHORT_TRIPS = ((1.0, -6.0), (8.0, 6.0), (15.0, -6.0), (22.0, 6.0))
SHORT_DURATION_S = 29.0


def _short_case(load_kg: float, **kw):
    return build_case(load_kg=load_kg, duration_s=SHORT_DURATION_S,
                      sample_interval_s=SYNTH_SAMPLE_S, trips=SHORT_TRIPS, **kw)


def _monitor(logs, folder: Path, detectors, params):
    """Write the logs, read them back as the CLI does, monitor and score each."""
    paths = write_logs(logs, folder)
    out = []
    for p in paths:
        log = read_logs([p])[0]
        res = monitor_log(log, params, detectors=detectors)
        sc = score(res, read_injected(p), read_truth(p.with_name(p.stem + "_truth.csv")),
                   params)
        out.append((res, sc))
    return out


def clean_and_slip(loads, runs, slips_mm, seed, folder, params, rng):
    clean = {"trips": 0, "false_alarms": {"rope_slip": 0, "load_change": 0,
                                          "load_innovation": 0},
             "thresholds": {"rope_slip_mm": [], "load_change_kg": []}}
    slip = {mm: {"episodes": 0, "detected": 0, "delays_s": [], "false_alarms": 0}
            for mm in slips_mm}
    for li, load in enumerate(loads):
        result = simulate(_short_case(load), "mujoco")
        logs = measured_logs(result, runs=runs, seed=seed + li)
        for (res, sc) in _monitor(logs, folder / f"clean_{li}",
                                  ("rope_slip", "load_change", "load_innovation"), params):
            clean["false_alarms"]["load_innovation"] += sc["load_innovation"]["false_alarms"]
            clean["trips"] += len(SHORT_TRIPS)
            clean["false_alarms"]["rope_slip"] += sc["rope_slip"]["false_alarms"]
            clean["thresholds"]["rope_slip_mm"].append(res.detectors["rope_slip"].threshold
                                                       * 1e3)
            det = res.detectors["load_change"]
            if det.ran:  # short trips have no constant-speed phase: not run (stated)
                clean["false_alarms"]["load_change"] += sc["load_change"]["false_alarms"]
                clean["thresholds"]["load_change_kg"].append(det.threshold)
            else:
                clean["load_change_not_run"] = clean.get("load_change_not_run", 0) + 1
        for mm in slips_mm:
            for r in range(runs):
                t0 = float(rng.uniform(2.0, SHORT_DURATION_S - 2.0))
                f = parse_fault(f"slip:{t0:.3f}:{t0 + 0.2:.3f}:{mm}")
                log = measured_logs(result, runs=1, seed=seed + 1000 + 100 * li + r,
                                    faults=(f,))
                ((res, sc),) = _monitor(log, folder / f"slip_{li}_{mm}_{r}", ("rope_slip",),
                                        params)
                row = sc["rope_slip"]["faults"][0]
                s = slip[mm]
                s["episodes"] += 1
                s["detected"] += row["detected"]
                if row["detected"]:
                    s["delays_s"].append(row["delay_s"])
                s["false_alarms"] += sc["rope_slip"]["false_alarms"]
        print(f"  load {load:g} kg done", file=sys.stderr)
    return clean, slip


#: Constant-speed phases of the thesis' two trips (model time, s; the estimated speed changes
#: by < 0.05 m/s over 1 s there): the load detector's alarm windows.
CRUISE_S = ((9.05, 10.25), (31.05, 32.25))


def load_changes(loads, deltas_kg, seed, folder, params, rng, when="cruise"):
    out = {(d, k): {"changes": 0, "detected": 0, "delays_s": [], "false_alarms": 0}
           for d in deltas_kg for k in ("load_change", "load_innovation")}
    for li, load in enumerate(loads):
        for d in deltas_kg:
            if not 0 <= load + d <= params.car.max_load_kg * 1.5:
                continue
            # In the constant-speed phase of one of the thesis' two trips (model time).
            if when == "cruise":  # within the first 0.8 s of a constant-speed phase
                lo, _hi = CRUISE_S[int(rng.integers(2))]
                t0 = float(rng.uniform(lo, lo + 0.8))
            else:  # anywhere in the middle of a trip (accelerating, cruising, braking)
                t0 = float(rng.uniform(6.0, 11.0) + (22.0 if rng.random() < 0.5 else 0.0))
            f = parse_fault(f"load:{t0:.3f}:{d:g}")
            sc0 = build_case(load_kg=load, duration_s=50.0, sample_interval_s=SYNTH_SAMPLE_S)
            result = simulate(sc0, "mujoco",
                              record_changes=load_change_changes(sc0, (f,)))
            log = measured_logs(result, runs=1, seed=seed + 2000 + li, faults=(f,))
            ((res, sc),) = _monitor(log, folder / f"load_{li}_{d:g}",
                                    ("load_change", "load_innovation"), params)
            for k in ("load_change", "load_innovation"):
                row = sc[k]["faults"][0]
                o = out[(d, k)]
                o["changes"] += 1
                o["detected"] += row["detected"]
                if row["detected"]:
                    o["delays_s"].append(row["delay_s"])
                o["false_alarms"] += sc[k]["false_alarms"]
                o.setdefault("thresholds", []).append(res.detectors[k].threshold)
    return out


def stiffness(runs, seed, folder, params):
    out = {}
    for label, factor in (("minus_10_percent", 0.9), ("nominal", 1.0)):
        e = params.rope.youngs_modulus_Pa * factor
        sc0 = build_case(load_kg=320, duration_s=20.0, sample_interval_s=SYNTH_SAMPLE_S,
                         params=params.replace({"rope.youngs_modulus_Pa": e}))
        result = simulate(sc0, "mujoco")
        logs = measured_logs(result, runs=runs, seed=seed + 3000 + int(factor * 10))
        rows = []
        for res, _sc in _monitor(logs, folder / f"stiff_{label}", ("rope_stiffness",),
                                 params):
            det = res.detectors["rope_stiffness"]
            rows.append({"ran": det.ran, "reason": det.reason, "alarm": bool(det.alarms),
                         "relative_change": det.extra.get("relative_change"),
                         "threshold": det.threshold})
        out[label] = rows
    return out


#: The thesis' two trips, model time s: inside them the car travels (down, then up).
TRIPS_S = ((1.75, 16.58), (23.75, 38.58))


def brake_drags(torques, runs, seed, folder, params, rng):
    """Brake drags of 2 s from a random time inside a trip, random loads."""
    from hoisttwin.io.synthetic import brake_drag_case

    out = {}
    for tq in torques:
        o = out.setdefault(f"{tq:g} N·m", {"drags": 0, "detected": 0, "delays_s": [],
                                          "false_alarms": 0, "thresholds": [],
                                          "other_detectors_alarmed": {}})
        for r in range(runs):
            lo, hi = TRIPS_S[int(rng.integers(2))]
            t0 = float(rng.uniform(lo + 1.0, hi - 3.0))
            load = float(rng.uniform(0.0, params.car.max_load_kg))
            f = parse_fault(f"brake:{t0:.3f}:{t0 + 2.0:.3f}:{tq:g}", plant_faults=True)
            events, over = brake_drag_case(params, (f,))
            sc0 = build_case(load_kg=load, duration_s=50.0, sample_interval_s=SYNTH_SAMPLE_S,
                             params=params, overrides=over, events=events)
            log = measured_logs(simulate(sc0, "mujoco"), runs=1, seed=seed + 5000 + r,
                                faults=(f,))
            ((res, sc),) = _monitor(log, folder / f"drag_{tq:g}_{r}",
                                    ("brake_drag", "load_change", "load_innovation",
                                     "rope_slip"), params)
            row = sc["brake_drag"]["faults"][0]
            o["drags"] += 1
            o["detected"] += row["detected"]
            if row["detected"]:
                o["delays_s"].append(row["delay_s"])
            o["false_alarms"] += sc["brake_drag"]["false_alarms"]
            o["thresholds"].append(res.detectors["brake_drag"].threshold)
            for k in ("load_change", "load_innovation", "rope_slip"):
                if res.detectors[k].alarms:
                    o["other_detectors_alarmed"][k] = o["other_detectors_alarmed"].get(k, 0) + 1
        print(f"  drag {tq:g} N·m done", file=sys.stderr)
    return out


def drag_clean(loads, runs, seed, folder, params):
    out = {"trips": 0, "false_alarms": 0, "thresholds": []}
    for li, load in enumerate(loads):
        result = simulate(_short_case(load), "mujoco")
        logs = measured_logs(result, runs=runs, seed=seed + 6000 + li)
        for res, sc in _monitor(logs, folder / f"dclean_{li}", ("brake_drag",), params):
            out["trips"] += len(SHORT_TRIPS)
            out["false_alarms"] += sc["brake_drag"]["false_alarms"]
            out["thresholds"].append(res.detectors["brake_drag"].threshold)
    return out


#: Constant-speed phases of the thesis' trips, model time s (as CRUISE_S, whole phases).
CRUISE_PHASES_S = ((5.0, 13.3), (27.0, 35.3))


def stiffness_drops(factors, runs, seed, folder, params, rng):
    from hoisttwin.io.synthetic import stiffness_changes

    out = {}
    for factor in (*factors, 1.0):
        rows = []
        for r in range(runs):
            sc0 = build_case(load_kg=float(rng.uniform(0.0, 1000.0)), duration_s=50.0,
                             sample_interval_s=SYNTH_SAMPLE_S)
            faults = ()
            if factor != 1.0:
                lo, hi = CRUISE_PHASES_S[int(rng.integers(2))]
                text = f"stiffness:{rng.uniform(lo, hi):.3f}:{factor:g}"
                faults = (parse_fault(text, plant_faults=True),)
            result = simulate(sc0, "mujoco", record_changes=stiffness_changes(sc0, faults))
            log = measured_logs(result, runs=1, seed=seed + 7000 + r, faults=faults)
            ((res, sc),) = _monitor(log, folder / f"drop_{factor:g}_{r}", ("rope_stiffness",),
                                    params)
            det = res.detectors["rope_stiffness"]
            row = {"load_kg": sc0.load_kg, "ran": det.ran, "reason": det.reason,
                   "alarm": bool(det.alarms),
                   "relative_change_whole_log": det.extra.get("relative_change"),
                   "change_point": det.extra.get("change_point"),
                   "alarm_time_s": det.alarms[0]["time_s"] if det.alarms else None}
            if faults:
                row["true_change_log_s"] = faults[0].time_s + 0.35
            if "rope_stiffness" in sc:
                row.update({k: sc["rope_stiffness"].get(k) for k in
                            ("change_time_error_s", "estimate_error_after")})
            rows.append(row)
        out["nominal" if factor == 1.0 else f"x{factor:g}"] = rows
        print(f"  stiffness ×{factor:g} done", file=sys.stderr)
    return out


def brake_tests(torques, runs, seed, folder, params):
    from hoisttwin.analysis.monitor import required_brake_torque
    from hoisttwin.io.synthetic import brake_test_case

    need = required_brake_torque(params)["required_N_m"]
    out = {"required_N_m": need}
    for tq in torques:
        tested = params.replace({"brake.torque_N_m": tq})
        case = brake_test_case(tested, params.car.max_load_kg, 1.5 * need)
        sc0 = build_case(load_kg=params.car.max_load_kg, params=tested, profile="static",
                         duration_s=case["duration_s"], sample_interval_s=SYNTH_SAMPLE_S,
                         events=case["events"])
        result = simulate(sc0, "mujoco")
        logs = measured_logs(result, runs=runs, seed=seed + 8000 + int(tq),
                             brake_command_s=case["brake_command_s"],
                             extra={"brake_test": {"brake_torque_N_m": tq}})
        rows = []
        for res, sc in _monitor(logs, folder / f"bt_{tq:g}", ("brake_torque",), params):
            det = res.detectors["brake_torque"]
            rows.append({"alarm": bool(det.alarms), "correct": sc["brake_torque"]["correct"],
                         "estimate_N_m": det.extra["holding_torque_N_m"],
                         "sigma_N_m": det.extra["holding_torque_sigma_N_m"],
                         "lower_bound_only": det.extra["lower_bound_only"],
                         "error_N_m": sc["brake_torque"]["estimate_error_N_m"]})
        out[f"{tq:g} N·m"] = rows
    return out


def _stats(x):
    return {"median": float(np.median(x)), "max": float(np.max(x))} if x else None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--loads", default="0,320,700,1000,1385")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--slips-mm", default="2,1,0.5")
    ap.add_argument("--load-changes-kg", default="150,-150,75")
    ap.add_argument("--stiffness-runs", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="2 loads, 2 runs, 1 stiffness run")
    ap.add_argument("--load-when", choices=("cruise", "trip"), default="cruise",
                    help="load changes in a constant-speed phase, or anywhere in 6–11 s of "
                         "a trip")
    ap.add_argument("--only-load", action="store_true", help="the load changes only")
    ap.add_argument("--out", help="write the results as JSON here")
    ap.add_argument("--brake-and-drops", action="store_true",
                    help="the brake drag, stiffness drop and brake test study instead")
    ap.add_argument("--drag-torques", default="150,300,600")
    ap.add_argument("--drop-factors", default="0.9,0.8")
    ap.add_argument("--brake-torques", default="2000,2800,3100,3300,4000")
    a = ap.parse_args(argv)
    if a.brake_and_drops:
        return _brake_and_drops(a)
    loads = [float(x) for x in a.loads.split(",")]
    runs, srun = a.runs, a.stiffness_runs
    if a.quick:
        loads, runs, srun = loads[:2], 2, 1
    params = thesis_params()
    rng = np.random.default_rng(a.seed)
    wall = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        if a.only_load:
            clean = {"trips": 0, "false_alarms": {}, "thresholds": {"rope_slip_mm": [0.0]}}
            slip = {}
        else:
            clean, slip = clean_and_slip(loads, runs,
                                         [float(x) for x in a.slips_mm.split(",")], a.seed,
                                         folder, params, rng)
        loadc = load_changes(loads, [float(x) for x in a.load_changes_kg.split(",")], a.seed,
                             folder, params, rng, a.load_when)
        stiff = stiffness(srun, a.seed, folder, params) if srun > 0 else {}
    th = clean["thresholds"]
    report = {
        "settings": MonitorSettings().__dict__, "loads_kg": loads, "runs_per_load": runs,
        "clean": {"trips": clean["trips"], "false_alarms": clean["false_alarms"],
                  "threshold_rope_slip_mm": [min(th["rope_slip_mm"]), max(th["rope_slip_mm"])],
                  "load_change_not_run_logs": clean.get("load_change_not_run", 0)},
        "slip": {f"{mm:g} mm": {"episodes": s["episodes"], "detected": s["detected"],
                                "delay_s": _stats(s["delays_s"]),
                                "false_alarms": s["false_alarms"]}
                 for mm, s in slip.items()},
        "load_change": {f"{d:+g} kg {k}": {"changes": o["changes"],
                                           "detected": o["detected"],
                                           "delay_s": _stats(o["delays_s"]),
                                           "false_alarms": o["false_alarms"],
                                           "thresholds": [min(o.get("thresholds", [0])),
                                                          max(o.get("thresholds", [0]))]}
                        for (d, k), o in loadc.items()},
        "load_when": a.load_when, "stiffness": stiff, "wall_time_s": time.perf_counter() - wall,
    }
    text = json.dumps(report, indent=2)
    print(text)
    if a.out:
        Path(a.out).write_text(text, "utf-8")
    return 0


def _brake_and_drops(a: argparse.Namespace) -> int:
    params = thesis_params()
    rng = np.random.default_rng(a.seed)
    runs = 2 if a.quick else a.runs
    loads = [float(x) for x in a.loads.split(",")][:2 if a.quick else None]
    wall = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        bt = brake_tests([float(x) for x in a.brake_torques.split(",")], runs, a.seed,
                         folder, params)
        print("  brake tests done", file=sys.stderr)
        clean = drag_clean(loads, max(1, runs // 2), a.seed, folder, params)
        print("  clean drag logs done", file=sys.stderr)
        drags = brake_drags([float(x) for x in a.drag_torques.split(",")], runs, a.seed,
                            folder, params, rng)
        drops = stiffness_drops([float(x) for x in a.drop_factors.split(",")], runs, a.seed,
                                folder, params, rng)
    report = {
        "settings": MonitorSettings().__dict__, "runs": runs,
        "brake_test": bt,
        "brake_drag_clean": {**clean, "thresholds": [min(clean["thresholds"]),
                                                     max(clean["thresholds"])]},
        "brake_drag": {k: {**v, "delay_s": _stats(v.pop("delays_s")),
                           "thresholds": [min(v["thresholds"]), max(v["thresholds"])]}
                       for k, v in drags.items()},
        "stiffness_drop": drops, "wall_time_s": time.perf_counter() - wall}
    text = json.dumps(report, indent=2, default=float)
    print(text)
    if a.out:
        Path(a.out).write_text(text, "utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
