"""The tables the laws read: the reference profile's segments, the ripple, the event phases.

Contiguous float64 arrays built once per run from the plant's objects, so that the laws of
:mod:`hoisttwin.plant.core.laws` (Python or compiled) evaluate them without objects.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from hoisttwin.plant.events import EventPlan

__all__ = ["profile_tables", "ripple_table", "phase_table"]


def profile_tables(profile: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The coefficient tables of a reference profile, as contiguous float64 arrays.

    Returns ``(starts_s, speed_coef, position_coef)``: the segment starts that
    ``Profile.speed_at`` bisects (``bisect_right``), and per segment ``(t0, v0, a0, j/2)`` and
    ``(t0, p0, v0, a0/2, j/6)`` — the very numbers of its scalar path, so
    :func:`~hoisttwin.plant.core.laws.profile_speed` gives the same bits.

    Raises
    ------
    TypeError
        If ``profile`` does not carry these tables (not a ``Profile``, or a changed layout).
    """
    try:
        starts = np.array(profile._starts_list, dtype=np.float64)
        speed = np.array(profile._speed_coef, dtype=np.float64).reshape(-1, 4)
        position = np.array(profile._position_coef, dtype=np.float64).reshape(-1, 5)
    except (AttributeError, ValueError) as exc:
        raise TypeError(f"reference {type(profile).__name__}: no coefficient tables "
                        f"({exc})") from None
    if not (speed.shape[0] == position.shape[0] == starts.size + 1):
        raise TypeError(f"reference {type(profile).__name__}: coefficient tables of "
                        f"{speed.shape[0]} segments for {starts.size} starts")
    return starts, np.ascontiguousarray(speed), np.ascontiguousarray(position)


def ripple_table(terms: tuple[tuple[float, float], ...]) -> np.ndarray:
    """Torque-ripple terms as rows (A in N·m, order n), shape (n, 2)."""
    return np.ascontiguousarray(np.array(terms, dtype=np.float64).reshape(-1, 2))


def phase_table(plan: EventPlan | None) -> tuple[np.ndarray, np.ndarray]:
    """The event plan's phases as (times, rows): ``times[0]`` = −inf, rows by
    :data:`~hoisttwin.plant.core.record.PHASE_COLUMNS` (brake start NaN while released).
    Without a plan, the one phase of normal operation."""
    phases = plan.phases if plan is not None else [(-math.inf, None)]
    times = np.array([t for t, _ in phases], dtype=np.float64)
    rows = np.zeros((len(phases), 5))
    for k, (_t, ph) in enumerate(phases):
        if ph is None:
            rows[k] = (1.0, 1.0, 0.0, math.nan, 0.0)
        else:
            rows[k] = (float(ph.drive_torque_on), float(ph.controller_on),
                       ph.torque_offset_N_m,
                       math.nan if ph.brake_start_s is None else ph.brake_start_s,
                       float(ph.car_held))
    return times, rows
