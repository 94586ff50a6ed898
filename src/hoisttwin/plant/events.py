"""Events during a run: emergency stop, power loss, brake, stalled car, drive fault.

An :class:`Event` happens at a time; :func:`validate_events` checks a list of them against the
run, and :class:`EventPlan` turns them, with the machine's ``[brake]``, into what the plant
needs at any time: whether the drive's torque acts, whether the controller runs, a torque
offset, the brake's available torque and whether the car is held. Both backends and the result
read the same plan (docs/events_model.md).

Semantics (time t of the event):

* ``emergency_stop``: the drive's torque (motor and balance torque) is off from t; the brake
  starts to engage at t + ``brake.delay_s`` and its torque rises linearly to
  ``brake.torque_N_m`` over ``brake.rise_time_s``. The motor torque M (the filter state of
  eq. 13) is 0 from t and stays 0; the controller's integrators (``pi``, ``cascade``) keep
  integrating, their output no longer reaches the rotor.
* ``power_loss``: as ``emergency_stop``, and the controller stops: its integrators freeze.
* ``brake``: the brake engages as above (after the delay); the drive keeps running.
* ``release_brake``: the brake torque is 0 from t.
* ``stall_car``: the car is held at its position from t (a safety gear or an obstacle):
  q4 fixed, q̇4 = 0; the car-side rope stays attached. ``release_car`` lets it go.
* ``drive_fault``: ``value`` in N·m is a torque step added to the drive's torque from t;
  ``value = None``: the drive's torque is lost (no brake is applied).

This module imports nothing heavy (the CLI and the scenario layer read it).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from hoisttwin.params import BrakeParams, ParameterError
from hoisttwin.plant.core.laws import brake_capacity, phase_index

__all__ = ["Event", "EVENT_KINDS", "STOP_KINDS", "validate_events", "EventPlan",
           "DRIVE_FAULT_MAX_N_M"]

#: Event kinds, in the order the documentation lists them.
EVENT_KINDS = ("emergency_stop", "power_loss", "brake", "release_brake", "stall_car",
               "release_car", "drive_fault")
#: Kinds after which the summary measures a stop (distance, time, deceleration).
STOP_KINDS = ("emergency_stop", "power_loss", "brake")
#: Largest torque step of a ``drive_fault``, N·m (|value|): far above any lift machine
#: (the thesis trip peaks at 3.8e3 N·m).
DRIVE_FAULT_MAX_N_M = 1e6


@dataclass(frozen=True)
class Event:
    """One event of a run.

    Attributes
    ----------
    time_s : float
        When it happens, s (0 ≤ t < the run's duration).
    kind : str
        One of :data:`EVENT_KINDS`.
    value : float or None
        ``drive_fault`` only: the torque step in N·m, or None for a lost drive torque.
    """

    time_s: float
    kind: str
    value: float | None = None

    def describe(self) -> dict[str, Any]:
        """JSON-ready description (for summaries)."""
        return {"time_s": self.time_s, "kind": self.kind, "value": self.value}


def _as_event(i: int, item: Any) -> Event:
    if isinstance(item, Event):
        return item
    if isinstance(item, Mapping):
        unknown = sorted(set(item) - {"time_s", "kind", "value"})
        if unknown:
            raise ParameterError(f"events[{i}].{unknown[0]}: unknown key: expected time_s, "
                                 "kind and (drive_fault only) value")
        if "time_s" not in item or "kind" not in item:
            missing = "time_s" if "time_s" not in item else "kind"
            raise ParameterError(f"events[{i}].{missing}: missing (expected time_s in s and "
                                 f"kind, one of {', '.join(EVENT_KINDS)})")
        return Event(item["time_s"], item["kind"], item.get("value"))
    if isinstance(item, (tuple, list)) and len(item) in (2, 3):
        return Event(*item)
    raise ParameterError(f"events[{i}] = {item!r}: expected an Event, a table with time_s, "
                         "kind (and value) or a (time_s, kind[, value]) pair")


def validate_events(events: Iterable[Any] | None, duration_s: float) -> tuple[Event, ...]:
    """Check events against a run of ``duration_s`` seconds; return them sorted by time.

    Parameters
    ----------
    events : iterable of Event, mapping or (time_s, kind[, value])
        The events.
    duration_s : float
        The run's duration, s.

    Raises
    ------
    ParameterError
        One line naming ``events[i].time_s`` (outside 0 ≤ t < duration), ``events[i].kind``
        (not one of :data:`EVENT_KINDS`) or ``events[i].value`` (given for a kind that takes
        none, or not a finite torque in N·m).
    """
    if events is None:
        return ()
    out = []
    for i, item in enumerate(events):
        ev = _as_event(i, item)
        t = ev.time_s
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) \
                or not 0.0 <= t < duration_s:
            raise ParameterError(f"events[{i}].time_s = {t!r}: expected a time in s from 0 to "
                                 f"below the duration ({duration_s:g} s)")
        if ev.kind not in EVENT_KINDS:
            raise ParameterError(f"events[{i}].kind = {ev.kind!r}: expected one of "
                                 f"{', '.join(EVENT_KINDS)}")
        value = ev.value
        if ev.kind == "drive_fault":
            if value is not None and (isinstance(value, bool)
                                      or not isinstance(value, (int, float))
                                      or not math.isfinite(value)
                                      or abs(value) > DRIVE_FAULT_MAX_N_M):
                raise ParameterError(
                    f"events[{i}].value = {value!r}: expected a torque step in N·m "
                    f"(|value| ≤ {DRIVE_FAULT_MAX_N_M:g}) or none (the drive's torque is lost)")
            value = None if value is None else float(value)
        elif value is not None:
            raise ParameterError(f"events[{i}].value = {value!r}: expected none ({ev.kind} "
                                 "takes no value; only drive_fault does)")
        out.append(Event(float(t), ev.kind, value))
    return tuple(sorted(out, key=lambda e: e.time_s))


@dataclass(frozen=True)
class Phase:
    """The discrete state of the plant between two breakpoints of an :class:`EventPlan`.

    Attributes
    ----------
    drive_torque_on : bool
        The drive's torque (M + M_bal) reaches the rotor.
    controller_on : bool
        The controller's states evolve (False after a power loss).
    torque_offset_N_m : float
        Added to the drive's torque while it is on (drive faults), N·m.
    brake_start_s : float or None
        Start of the brake's torque rise, s, while the brake is applied; None while released.
    car_held : bool
        The car is held at its position (stall).
    """

    drive_torque_on: bool = True
    controller_on: bool = True
    torque_offset_N_m: float = 0.0
    brake_start_s: float | None = None
    car_held: bool = False


class EventPlan:
    """The events of a run as a piecewise schedule (shared by both backends and the result).

    Parameters
    ----------
    events : tuple of Event
        Validated events (:func:`validate_events`).
    brake : BrakeParams or None
        The machine's brake; None: no brake (brake events then act with zero torque).
    """

    def __init__(self, events: tuple[Event, ...], brake: BrakeParams | None) -> None:
        self.events = events
        self.brake = brake
        self.brake_torque_N_m = brake.torque_N_m if brake is not None else 0.0
        self.delay_s = brake.delay_s if brake is not None else 0.0
        self.rise_s = brake.rise_time_s if brake is not None else 0.0
        self.kinetic_ratio = brake.kinetic_ratio if brake is not None else 1.0
        # Changes of the discrete state, in time order: (time, what, value).
        changes: list[tuple[float, int, str, Any]] = []
        for n, ev in enumerate(events):
            t = ev.time_s
            if ev.kind in ("emergency_stop", "power_loss"):
                changes.append((t, n, "drive_off", None))
                if ev.kind == "power_loss":
                    changes.append((t, n, "controller_off", None))
                changes.append((t + self.delay_s, n, "brake_on", None))
            elif ev.kind == "brake":
                changes.append((t + self.delay_s, n, "brake_on", None))
            elif ev.kind == "release_brake":
                changes.append((t, n, "brake_off", None))
            elif ev.kind == "stall_car":
                changes.append((t, n, "hold", None))
            elif ev.kind == "release_car":
                changes.append((t, n, "unhold", None))
            elif ev.kind == "drive_fault":
                changes.append((t, n, "drive_off" if ev.value is None else "offset", ev.value))
        changes.sort(key=lambda c: (c[0], c[1]))
        phases: list[tuple[float, Phase]] = [(-math.inf, Phase())]
        ph = Phase()
        for t, _n, what, value in changes:
            kw = dict(ph.__dict__)
            if what == "drive_off":
                kw["drive_torque_on"] = False
            elif what == "controller_off":
                kw["controller_on"] = False
            elif what == "offset":
                kw["torque_offset_N_m"] = ph.torque_offset_N_m + float(value)
            elif what == "brake_on":
                if ph.brake_start_s is None:  # an applied brake stays as it is
                    kw["brake_start_s"] = t
            elif what == "brake_off":
                kw["brake_start_s"] = None
            elif what == "hold":
                kw["car_held"] = True
            elif what == "unhold":
                kw["car_held"] = False
            ph = Phase(**kw)
            phases.append((t, ph))
        self._phase_times = [p[0] for p in phases]
        self._times = np.array(self._phase_times)
        self._phases = [p[1] for p in phases]
        bps = {t for t, *_ in changes}
        for _t, p in phases[1:]:
            if p.brake_start_s is not None and self.rise_s > 0.0:
                bps.add(p.brake_start_s + self.rise_s)  # the kink at the end of the rise
        #: Times at which the plant's equations change (integrators restart there), s.
        self.breakpoints_s: tuple[float, ...] = tuple(sorted(bps))
        #: Times at which the car starts to be held (its speed is set to 0 there), s.
        self.hold_starts_s: tuple[float, ...] = tuple(
            t for (t, p), prev in zip(phases[1:], self._phases[:-1], strict=True)
            if p.car_held and not prev.car_held)

    @property
    def empty(self) -> bool:
        """True without events."""
        return not self.events

    @property
    def phases(self) -> list[tuple[float, Phase]]:
        """The schedule as (start time in s, phase) pairs; the first starts at −inf."""
        return list(zip(self._phase_times, self._phases, strict=True))

    def phase_at(self, t: float) -> Phase:
        """The :class:`Phase` in force at time ``t`` (s; a change at t is in force at t)."""
        return self._phases[phase_index(self._times, t)]

    def brake_capacity(self, phase: Phase, t: float) -> float:
        """Static brake torque available at time ``t`` in ``phase``, N·m (≥ 0)."""
        start = math.nan if phase.brake_start_s is None else phase.brake_start_s
        return brake_capacity(t, start, self.rise_s, self.brake_torque_N_m)

    def describe(self) -> list[dict[str, Any]]:
        """The events as a list of dicts (for summaries)."""
        return [ev.describe() for ev in self.events]
