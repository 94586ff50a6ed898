"""Run folders: read a saved run (``timeseries.csv`` + ``summary.json``) back.

Writing is :meth:`hoisttwin.plant.result.RunResult.save`; this module is its inverse.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hoisttwin.params import HoistParams, ParameterError
from hoisttwin.plant.result import ENERGY_KEYS, RunResult
from hoisttwin.plant.scenario import build_case

__all__ = ["load_run"]


def load_run(run_dir: str | Path) -> RunResult:
    """Read a run written by :meth:`RunResult.save` (or ``hoisttwin run``) back into a RunResult.

    The scenario is rebuilt from ``summary.json`` (parameters included), so derived objects
    such as the reference trajectory are available again.

    Raises
    ------
    ParameterError
        If the folder does not hold a readable run.
    """
    d = Path(run_dir)
    csv_path, json_path = d / "timeseries.csv", d / "summary.json"
    for p in (csv_path, json_path):
        if not p.is_file():
            raise ParameterError(f"run folder {str(d)!r}: missing {p.name} "
                                 f"(expected the output of 'hoisttwin run')")
    try:
        summary = json.loads(json_path.read_text(encoding="utf-8"))
        sc = summary["scenario"]
        params = HoistParams.from_dict(summary["parameters"], source=sc.get("params_source",
                                                                           str(json_path)))
        scenario = build_case(load_kg=sc["load_kg"] if sc.get("case") is None else None,
                              case=sc.get("case"), params=params, profile=sc["profile"],
                              start=sc["start"], duration_s=sc["duration_s"],
                              balance_torque_error_N_m=sc["balance_torque_error_N_m"],
                              sample_interval_s=sc["sample_interval_s"],
                              coupling=sc.get("coupling", "noslip"))
        with open(csv_path, encoding="utf-8") as fh:
            header = fh.readline().strip().split(",")
        data = np.loadtxt(csv_path, delimiter=",", skiprows=1, ndmin=2)
    except (KeyError, ValueError, json.JSONDecodeError) as exc:
        raise ParameterError(f"run folder {str(d)!r}: unreadable ({exc})") from None
    cols = {name: data[:, i] for i, name in enumerate(header)}
    nan = np.full(data.shape[0], np.nan)
    energy = {k: nan for k in (*ENERGY_KEYS, "W_motor_gross", "E_mech")}
    return RunResult(scenario=scenario, model=summary.get("model", "unknown"), columns=cols,
                     energy=energy, solver=summary.get("solver", {}),
                     wall_time_s=float(summary.get("wall_time_s") or 0.0),
                     created=summary.get("created_utc", ""))
