"""The sensor model and the faults of ``hoisttwin synth`` (no numpy at import: the CLI's
parser reads the defaults and fault kinds from here)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from hoisttwin.constants import DEFAULT_SAMPLE_INTERVAL_S

__all__ = ["SensorModel", "SlipEpisode", "LoadChange", "StiffnessDrop", "BrakeDrag", "Fault",
           "FAULT_KINDS", "NOISE_KEYS", "parse_fault", "STIFFNESS_FACTOR_RANGE",
           "BRAKE_DRAG_MAX_N_M", "PLANT_FAULTS", "PLANT_FAULT_REFUSAL"]


#: ``--noise KEY=VALUE`` keys -> SensorModel field.
NOISE_KEYS = {"rotor_counts": "rotor_counts_per_rev", "rotor_speed": "rotor_speed_noise_rad_s",
              "car_position": "car_position_noise_m", "car_speed": "car_speed_noise_m_s",
              "car_accel": "car_accel_noise_m_s2", "torque": "torque_noise_Nm"}


@dataclass(frozen=True)
class SensorModel:
    """The sensors of a logged machine, as ``hoisttwin synth`` models them.

    Parameters
    ----------
    rotor_counts_per_rev : int
        Rotor encoder resolution, counts/rev (the angle is logged as a whole count × 2π/N).
    rotor_speed_noise_rad_s, car_position_noise_m, car_speed_noise_m_s, car_accel_noise_m_s2,
    torque_noise_Nm : float
        Standard deviation of the white noise on each channel (rad/s, m, m/s, m/s², N·m).
    torque_offset_Nm : float
        Offset of the torque channel, N·m (logged = true + offset), unknown to the observer.
    clock_offset_s : float
        Log clock offset, s: an event at model time t is logged at t + offset.
    sample_interval_s : float
        Log sample interval, s. The torque is logged as the mean over the interval that ends
        at each time stamp (as a drive averages its current).
    """

    rotor_counts_per_rev: int = 65536
    rotor_speed_noise_rad_s: float = 0.003
    car_position_noise_m: float = 3e-4
    car_speed_noise_m_s: float = 5e-3
    car_accel_noise_m_s2: float = 0.02
    torque_noise_Nm: float = 25.0
    torque_offset_Nm: float = 12.0
    clock_offset_s: float = 0.35
    sample_interval_s: float = DEFAULT_SAMPLE_INTERVAL_S

    #: Largest value of each noise (std), torque offset (±) and clock offset (±) — far beyond
    #: any machine's sensors (a 1 m position noise hides the 49.7 m trip's every detail):
    #: beyond them a log is not a model of a sensor but a typo (1e9 used to be written).
    LIMITS = {"rotor_speed_noise_rad_s": 10.0, "car_position_noise_m": 1.0,
              "car_speed_noise_m_s": 10.0, "car_accel_noise_m_s2": 100.0,
              "torque_noise_Nm": 1e6, "torque_offset_Nm": 1e6, "clock_offset_s": 3600.0}
    #: Finest encoder: 2^32 counts/rev (beyond, a count is below a double's resolution of
    #: an angle of a few thousand radians).
    MAX_COUNTS_PER_REV = 2**32

    def __post_init__(self) -> None:
        """Finite values; noise ≥ 0; counts ≥ 1; a positive sample interval; each within
        :attr:`LIMITS`."""
        for name, value in asdict(self).items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ValueError(f"{name} = {value!r}: expected a finite number")
        for name in ("rotor_speed_noise_rad_s", "car_position_noise_m", "car_speed_noise_m_s",
                     "car_accel_noise_m_s2", "torque_noise_Nm"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: expected ≥ 0")
        if self.rotor_counts_per_rev < 1 or int(self.rotor_counts_per_rev) \
                != self.rotor_counts_per_rev:
            raise ValueError(f"rotor_counts_per_rev = {self.rotor_counts_per_rev!r}: expected "
                             "a whole number ≥ 1")
        for name, limit in self.LIMITS.items():
            if abs(getattr(self, name)) > limit:
                raise ValueError(f"{name} = {getattr(self, name)!r}: expected at most "
                                 f"{limit:g} in magnitude")
        if self.rotor_counts_per_rev > self.MAX_COUNTS_PER_REV:
            raise ValueError(f"rotor_counts_per_rev = {self.rotor_counts_per_rev!r}: expected "
                             f"at most 2^32 = {self.MAX_COUNTS_PER_REV}")
        if not 0.0 < self.sample_interval_s <= 0.05:
            raise ValueError(f"sample_interval_s = {self.sample_interval_s!r}: expected "
                             "0 < dt ≤ 0.05 s")


@dataclass(frozen=True)
class SlipEpisode:
    """The rope slides ``slip_m`` on the sheave (car side down) from ``start_s`` to ``end_s``
    (model time), with a smooth (cosine) ramp.

    Kinematic: the car and counterweight positions, speeds and accelerations are shifted by
    the slip; the rope elongations and tensions are those of the run without it (the slide's
    own dynamics are not simulated — the twin's MuJoCo backend has no slip episode).
    """

    start_s: float
    end_s: float
    slip_m: float

    def at(self, t: Any) -> tuple[Any, ...]:
        """(s, ṡ, s̈) at model times ``t`` (array, s), as arrays in m, m/s, m/s²."""
        import numpy as np

        d = self.end_s - self.start_s
        x = np.clip((t - self.start_s) / d, 0.0, 1.0)
        inside = (t > self.start_s) & (t < self.end_s)
        s = self.slip_m * 0.5 * (1.0 - np.cos(math.pi * x))
        sd = np.where(inside, self.slip_m * 0.5 * math.pi / d * np.sin(math.pi * x), 0.0)
        sdd = np.where(inside, self.slip_m * 0.5 * (math.pi / d) ** 2 * np.cos(math.pi * x),
                       0.0)
        return s, sd, sdd

    def describe(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"kind": "slip", "start_s": self.start_s, "end_s": self.end_s,
                "slip_m": self.slip_m, "time": "model time",
                "model": "kinematic: car and counterweight shifted by the slip, rope tensions "
                         "those of the run without it"}


@dataclass(frozen=True)
class _StepFault:
    """A fault that changes the plant in one step at ``time_s`` (model time, s)."""

    time_s: float

    @property
    def start_s(self) -> float:
        """When the fault begins, s (model time)."""
        return self.time_s

    @property
    def end_s(self) -> float:
        """When the fault's change is complete, s (a step: the same time)."""
        return self.time_s


@dataclass(frozen=True)
class LoadChange(_StepFault):
    """The car's load changes by ``delta_kg`` at ``time_s`` (model time), in the plant.

    Not kinematic: the MuJoCo twin's stepping session changes the car side's fixed mass in
    its case record (``M2FIX``, which the callback writes into the car body's mass every
    step) from the first sample at or after ``time_s``; the drive's balance torque stays
    that of the load at the start (its load weighing was done at the start of the run), so
    the speed loop takes up the difference — as a load shifting in a travelling car.
    """

    delta_kg: float

    def describe(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"kind": "load", "start_s": self.time_s, "end_s": self.time_s,
                "delta_kg": self.delta_kg, "time": "model time",
                "model": "in the plant: the MuJoCo twin's car mass changed in its stepping "
                         "session (record M2FIX); balance torque that of the start load"}


@dataclass(frozen=True)
class StiffnessDrop(_StepFault):
    """The ropes' modulus becomes ``factor`` × its value at ``time_s`` (model time), in the
    plant.

    The MuJoCo twin's stepping session changes the case record's ``EA`` (E·A of the rope,
    N, which the callback turns into the rope tendons' stiffness and damping every step)
    from the first sample at or after ``time_s`` — a strand breaking, or the rope's modulus
    lost in one go, mid-trip. Both ropes (car and counterweight side) share the record's
    E·A. The rope damping is the modulus times the damping per stiffness, so it falls with
    it.
    """

    factor: float

    def describe(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"kind": "stiffness", "start_s": self.time_s, "end_s": self.time_s,
                "factor": self.factor, "relative_change": self.factor - 1.0,
                "time": "model time",
                "model": "in the plant: the MuJoCo twin's rope E·A changed in its stepping "
                         "session (record EA), both ropes; the truth's rope tensions scaled "
                         "by the factor from then on"}


@dataclass(frozen=True)
class BrakeDrag:
    """The machine brake drags with ``torque_N_m`` from ``start_s`` to ``end_s`` (model
    time) while the drive keeps running.

    Made with the events of :mod:`hoisttwin.plant.events`: a ``brake`` event
    ``brake.delay_s`` before ``start_s`` (so that the torque starts to rise at ``start_s``,
    over ``brake.rise_time_s``) and a ``release_brake`` at ``end_s``, with the run's brake
    torque set to ``torque_N_m / brake.kinetic_ratio`` so that the sliding brake drags with
    ``torque_N_m`` (against the sheave's motion; at rest it holds up to the static value).
    The speed loop takes the drag up: the drive's torque rises by it.
    """

    start_s: float
    end_s: float
    torque_N_m: float

    def describe(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"kind": "brake", "start_s": self.start_s, "end_s": self.end_s,
                "torque_N_m": self.torque_N_m, "time": "model time",
                "model": "in the plant: brake event (engaging at start_s, rising over "
                         "brake.rise_time_s) and release_brake at end_s; brake.torque_N_m "
                         "of the run = drag / brake.kinetic_ratio; the truth's "
                         "brake_torque_N_m column is the torque that acted"}


#: A fault ``synth`` injects.
Fault = SlipEpisode | LoadChange | StiffnessDrop | BrakeDrag
#: Factors a stiffness drop may have (E after / E before): a rope at 30 % of its modulus is
#: far beyond any discard criterion; above 1 is a stiffening (allowed, up to 1.5).
STIFFNESS_FACTOR_RANGE = (0.3, 1.5)
#: Largest brake drag, N·m: the thesis machine's whole brake torque is of the order of
#: 4e3 N·m; a drag above 2e4 N·m would stop any of the machine files' cars at once.
BRAKE_DRAG_MAX_N_M = 2e4

#: Kinds made in the plant's own stepping session (``hoisttwin synth`` only): a command that
#: plays the twin otherwise (``hoisttwin machine``) refuses them rather than ignore them.
PLANT_FAULTS = ("stiffness", "brake")
#: Why a command other than synth refuses a :data:`PLANT_FAULTS` kind.
PLANT_FAULT_REFUSAL = ("made in the MuJoCo twin's stepping session by 'hoisttwin synth' "
                       "(the rope's E·A changed mid-run, or the brake's events); this command "
                       "does not inject it")
#: ``--fault`` kinds: syntax, and None where implemented or why not (one line).
FAULT_KINDS: dict[str, tuple[str, str | None]] = {
    "slip": ("slip:START_S:END_S:MM", None),
    "stiffness": ("stiffness:T_S:FACTOR", None),
    "load": ("load:T_S:KG", None),
    "brake": ("brake:START_S:END_S:NM", None),
}


#: Largest slip of one episode, mm: 10 m, more than any rope slides before the safety chain
#: stops the car (1e9 mm used to be written).
MAX_SLIP_MM = 10_000.0


def parse_fault(text: str, *, plant_faults: bool = False) -> Fault:
    """A ``--fault`` value as a :class:`SlipEpisode`, :class:`LoadChange`,
    :class:`StiffnessDrop` or :class:`BrakeDrag`; one-line ParameterError otherwise.

    ``plant_faults``: accept the kinds of :data:`PLANT_FAULTS` (``hoisttwin synth``, which
    makes them in its MuJoCo run); other callers get the refusal
    :data:`PLANT_FAULT_REFUSAL`.

    Raises
    ------
    ParameterError
        Unknown kind, wrong field count or value, or a kind the plant cannot simulate.
    """
    from hoisttwin.params import ParameterError

    kind, _, rest = text.partition(":")
    if kind not in FAULT_KINDS:
        raise ParameterError(f"--fault {text!r}: unknown kind {kind!r}: expected one of "
                             + ", ".join(v[0] for v in FAULT_KINDS.values()))
    syntax, refusal = FAULT_KINDS[kind]
    if kind in PLANT_FAULTS and not plant_faults:
        refusal = PLANT_FAULT_REFUSAL
    if refusal is not None:
        raise ParameterError(f"--fault {text!r}: not available: {refusal}")
    fields = rest.split(":") if rest else []
    if kind == "load":
        try:
            t0, kg = (float(f) for f in fields)
        except ValueError:
            raise ParameterError(f"--fault {text!r}: expected {syntax} (time in s of model "
                                 "time, load change in kg, + added)") from None
        if not (math.isfinite(t0) and math.isfinite(kg)) or t0 <= 0 or kg == 0:
            raise ParameterError(f"--fault {text!r}: expected T_S > 0 (s) and a finite, "
                                 "non-zero change in kg")
        return LoadChange(t0, kg)
    if kind == "stiffness":
        lo, hi = STIFFNESS_FACTOR_RANGE
        try:
            t0, factor = (float(f) for f in fields)
        except ValueError:
            raise ParameterError(f"--fault {text!r}: expected {syntax} (time in s of model "
                                 "time, E after / E before, e.g. 0.9 for −10 %)") from None
        if not (math.isfinite(t0) and t0 > 0 and lo <= factor <= hi and factor != 1.0):
            raise ParameterError(f"--fault {text!r}: expected T_S > 0 (s) and FACTOR = E "
                                 f"after / E before in {lo:g} … {hi:g}, not 1")
        return StiffnessDrop(t0, factor)
    if kind == "brake":
        try:
            t0, t1, nm = (float(f) for f in fields)
        except ValueError:
            raise ParameterError(f"--fault {text!r}: expected {syntax} (times in s of model "
                                 "time, drag torque in N·m)") from None
        if not (math.isfinite(t0) and math.isfinite(t1) and 0 < t0 < t1
                and 0 < nm <= BRAKE_DRAG_MAX_N_M):
            raise ParameterError(f"--fault {text!r}: expected 0 < START_S < END_S (s) and a "
                                 f"drag torque 0 < NM ≤ {BRAKE_DRAG_MAX_N_M:g} N·m")
        return BrakeDrag(t0, t1, nm)
    if len(fields) != 3:
        raise ParameterError(f"--fault {text!r}: expected {syntax} (times in s of model "
                             "time, slip in mm)")
    try:
        t0, t1, mm = (float(f) for f in fields)
    except ValueError:
        raise ParameterError(f"--fault {text!r}: expected numbers in {syntax}") from None
    if not (math.isfinite(t0) and math.isfinite(t1) and math.isfinite(mm)) or t1 <= t0 \
            or t0 < 0 or abs(mm) > MAX_SLIP_MM:
        raise ParameterError(f"--fault {text!r}: expected 0 ≤ START_S < END_S (s) and a "
                             f"slip of at most {MAX_SLIP_MM:g} mm either way")
    return SlipEpisode(t0, t1, mm * 1e-3)
