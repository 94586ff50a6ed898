"""Cross-check: run the analytic model and the MuJoCo twin on one scenario and compare."""

from __future__ import annotations

from typing import Any

import numpy as np

from hoisttwin.plant.scenario import Scenario
from hoisttwin.plant.simulate import simulate

__all__ = ["TOLERANCES", "SLIP_TOLERANCES", "slip_tolerance", "tolerances_for", "crosscheck",
           "format_table"]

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

#: With the slip coupling (columns present in both runs only): the rope slip s within
#: max(2 % of the largest slip of the analytic run, 0.2 mm) — :func:`slip_tolerance` — and
#: the car and counterweight positions within 50 µm (the slip adds to them the difference of
#: where the two models detect the onset and the end of each slide, within one MuJoCo step).
#: Measured on case1 with μ = 0.145 (13.9 mm of slip in trip 1, re-sticking): s differs by
#: 0.6 µm, the car position by 3.4 µm.
SLIP_TOLERANCES: dict[str, float] = {
    "car_position_m": 50e-6,
    "counterweight_position_m": 50e-6,
    "rope_slip_m": 0.2e-3,
}
#: Relative part of the rope-slip tolerance (of the analytic run's largest |s|).
SLIP_RELATIVE_TOLERANCE = 0.02


def slip_tolerance(analytic_slip_m: np.ndarray) -> float:
    """Tolerance on ``rope_slip_m``, m: max(2 % of the largest |s|, 0.2 mm)."""
    peak = float(np.max(np.abs(analytic_slip_m))) if np.size(analytic_slip_m) else 0.0
    return max(SLIP_RELATIVE_TOLERANCE * peak, SLIP_TOLERANCES["rope_slip_m"])


def tolerances_for(a: Any, m: Any) -> dict[str, float]:
    """The tolerance per column for two runs: :data:`TOLERANCES`, and with slip (a
    ``rope_slip_m`` column in both) :data:`SLIP_TOLERANCES` over them; only columns present
    in both runs."""
    tol = dict(TOLERANCES)
    if "rope_slip_m" in a.columns and "rope_slip_m" in m.columns:
        tol.update(SLIP_TOLERANCES)
        tol["rope_slip_m"] = slip_tolerance(a["rope_slip_m"])
    return {k: v for k, v in tol.items() if k in a.columns and k in m.columns}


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
    for col, tol in tolerances_for(a, m).items():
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
