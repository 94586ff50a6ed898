"""Cross-check: run the analytic model and the MuJoCo twin on one scenario and compare."""

from __future__ import annotations

from typing import Any

import numpy as np

from hoisttwin.plant.scenario import Scenario
from hoisttwin.plant.simulate import simulate

__all__ = ["TOLERANCES", "crosscheck", "format_table"]

#: Largest allowed difference per column (unit of the column). Car position and rotor angle
#: are the acceptance criteria of the MuJoCo twin (20 µm, 1e-4 rad); the others are set at
#: ~10x the differences measured on the thesis cases (tests/test_mujoco.py), so a regression shows.
TOLERANCES: dict[str, float] = {
    "car_position_m": 20e-6,
    "rotor_angle_rad": 1e-4,
    "car_speed_m_s": 1e-3,
    "rotor_speed_rad_s": 5e-3,
    "motor_torque_Nm": 50.0,
    "stator_angle_rad": 5e-7,
    "stator_vertical_m": 1e-8,
    "counterweight_position_m": 20e-6,
    "rope_tension_car_N": 100.0,
    "rope_tension_cw_N": 100.0,
}


def crosscheck(scenario: Scenario, *, progress: bool = False,
               mujoco_options: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run both backends and return the largest differences per column.

    Returns
    -------
    dict
        ``rows``: list of dicts (column, max_abs_diff, at_time_s, tolerance, ok);
        ``pass``: all within tolerance; wall times of both runs.
    """
    a = simulate(scenario, "analytic", progress=progress)
    m = simulate(scenario, "mujoco", progress=progress, **(mujoco_options or {}))
    rows = []
    for col, tol in TOLERANCES.items():
        diff = np.abs(m[col] - a[col])
        i = int(np.argmax(diff))
        rows.append({"column": col, "max_abs_diff": float(diff[i]),
                     "at_time_s": float(a.time_s[i]), "tolerance": tol,
                     "ok": bool(diff[i] <= tol)})
    return {"scenario": scenario.label, "rows": rows, "pass": all(r["ok"] for r in rows),
            "wall_analytic_s": a.wall_time_s, "wall_mujoco_s": m.wall_time_s}


def format_table(report: dict[str, Any]) -> str:
    """Plain-text table of a :func:`crosscheck` report."""
    lines = [f"crosscheck {report['scenario']}: analytic {report['wall_analytic_s']:.2f} s, "
             f"mujoco {report['wall_mujoco_s']:.2f} s wall",
             f"{'column':<28} {'max |diff|':>12} {'at t (s)':>9} {'tolerance':>11}  result"]
    for r in report["rows"]:
        lines.append(f"{r['column']:<28} {r['max_abs_diff']:>12.3e} {r['at_time_s']:>9.3f} "
                     f"{r['tolerance']:>11.1e}  {'ok' if r['ok'] else 'FAIL'}")
    lines.append("PASS" if report["pass"] else "FAIL: differences beyond tolerance")
    return "\n".join(lines)
