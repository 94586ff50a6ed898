"""Machine parameters (thesis Tables 1 and 2) as typed, validated, documented objects.

The shipped default is the machine Sokka (2018) simulated, read from the data file
``hoisttwin/data/thesis_machine.toml``. Users copy that file and edit it for their own
machine; every key is required and unknown keys are rejected, so a typo cannot silently
fall back to a default.

Only primary quantities are stored; everything derived (rope area, EA, ρA, rope stiffness
and mass at a car position, M_bal) is computed from them in one place
(:mod:`hoisttwin.plant.ropes`).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from hoisttwin.errors import ParameterError

__all__ = [
    "ParameterError",
    "EnvironmentParams",
    "RopeParams",
    "MachineParams",
    "CarParams",
    "DriveParams",
    "TractionParams",
    "LandingParams",
    "APPROACHES",
    "BrakeParams",
    "BufferParams",
    "BUFFER_TYPES",
    "SafetyGearParams",
    "check_safety_chain",
    "governor_trip_window",
    "buffer_stroke_min_m",
    "rated_speed",
    "RopingParams",
    "CompensationParams",
    "TravellingCableParams",
    "HOISTWAY_SECTIONS",
    "HOISTWAY_DEFAULTS",
    "deflector_wrap_angle_deg",
    "OPTIONAL_SECTIONS",
    "LAYOUT_ADDITIONS",
    "with_layout_defaults",
    "GROOVES",
    "UNDERCUT_ANGLE_MAX_DEG",
    "GROOVE_ANGLE_MIN_DEG",
    "check_groove",
    "HoistParams",
    "thesis_params",
    "load_params",
    "THESIS_PARAMS_FILE",
    "thesis_params_text",
    "shipped_machines",
    "machine_params_text",
]

#: The shipped parameter file (thesis machine).
THESIS_PARAMS_FILE = "thesis_machine.toml"


def _spec(unit: str, doc: str, low: float = 0.0, low_inclusive: bool = False,
          high: float = math.inf, choices: tuple[str, ...] = (),
          plausible: tuple[float, float] | None = None, sequence: bool = False,
          boolean: bool = False) -> Any:
    """Field metadata: unit, one-line doc and the bounds (or text choices) the validator uses.

    ``sequence=True``: the value is a list of such numbers (each checked; stored as a tuple).
    ``boolean=True``: the value is true or false (TOML booleans only).

    ``low``/``high`` are what the equations need (a mass > 0); ``plausible`` is the range of
    real elevator machines (with a wide margin), beyond which the model's assumptions and
    the solvers' tolerances no longer hold (``docs/reliability.md`` lists every range).
    """
    return field(metadata={"unit": unit, "doc": doc, "low": low, "low_inclusive": low_inclusive,
                           "high": high, "choices": choices, "plausible": plausible,
                           "sequence": sequence, "boolean": boolean})


class _Validated:
    """Mixin: validate every float field against the bound in its metadata."""

    _section: str = ""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            name = f"{self._section}.{f.name}" if self._section else f.name
            if f.metadata.get("boolean"):
                if not isinstance(value, bool):
                    raise ParameterError(f"{name} = {short_repr(value)}: expected true or false")
                continue
            if f.metadata["choices"]:
                if value not in f.metadata["choices"]:
                    raise ParameterError(f"{name} = {value!r}: expected one of "
                                         f"{', '.join(map(str, f.metadata['choices']))}")
                continue
            if f.metadata.get("sequence"):
                object.__setattr__(self, f.name, _check_sequence(name, value, f.metadata))
                continue
            _check_number(name, value, f.metadata["unit"], f.metadata["low"],
                          f.metadata["low_inclusive"], f.metadata["high"],
                          f.metadata["plausible"])


def _check_number(name: str, value: Any, unit: str, low: float, low_inclusive: bool,
                  high: float = math.inf, plausible: tuple[float, float] | None = None) -> None:
    op = "≥" if low_inclusive else ">"
    upper = f" and ≤ {high:g}" if math.isfinite(high) else ""
    # A key whose range its section checks itself (roping.ratio: 1 or 2) has no lower bound
    # here: "≥ -inf" said nothing.
    lower = f" {op} {low:g}" if math.isfinite(low) else ""
    expected = f"expected a finite number{lower}{upper} {unit}".rstrip()
    if plausible is not None:
        low, high = max(low, plausible[0]), min(high, plausible[1])
        low_inclusive = True
        u = f" {unit}" if unit else ""
        expected += f" (plausible: {plausible[0]:g} to {plausible[1]:g}{u})"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{name} = {short_repr(value)}: {expected}")
    try:
        finite = math.isfinite(value)
    except OverflowError:  # an integer too large for a float (TOML allows any length)
        finite = False
    if not finite or value < low or (value == low and not low_inclusive) or value > high:
        raise ParameterError(f"{name} = {short_repr(value)}: {expected}")


#: Most elements of a list-valued machine-file key (e.g. drive.torque_ripple_orders).
MAX_LIST_LENGTH = 64


def _check_sequence(name: str, value: Any, md: dict[str, Any]) -> tuple[float, ...]:
    """A list of numbers, each within the bounds of ``md``, as a tuple of floats."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)) \
            or len(value) > MAX_LIST_LENGTH:
        raise ParameterError(f"{name} = {short_repr(value)}: expected a list of at most "
                             f"{MAX_LIST_LENGTH} numbers in {md['unit'] or '1'}")
    for i, item in enumerate(value):
        _check_number(f"{name}[{i}]", item, md["unit"], md["low"], md["low_inclusive"],
                      md["high"], md["plausible"])
    return tuple(float(x) for x in value)


def short_repr(value: Any, limit: int = 40) -> str:
    """``repr(value)`` for a message, cut to ``limit`` characters (a TOML integer may have
    thousands of digits)."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit - 12]}…({len(text)} chars)"


#: Plausibility bounds of the reference motion (the fastest lifts reach ~21 m/s, ~1.5 m/s²).
_PROFILE_HIGH = {"jerk_max_m_s3": 100.0, "accel_max_m_s2": 20.0, "speed_max_m_s": 25.0}
#: Landing approaches of the reference (MotionLimits.approach, docs/control.md §7).
APPROACHES = ("none", "creep")
#: Bounds of the approach keys: unit, low, low inclusive, high (creep speeds of traction lifts
#: are a few cm/s to ~0.3 m/s; 2 m/s and 5 m leave a wide margin).
_APPROACH_BOUNDS = {"creep_speed_m_s": ("m/s", 0.0, False, 2.0),
                    "creep_distance_m": ("m", 0.0, True, 5.0),
                    "approach_jerk_m_s3": ("m/s^3", 0.0, True, 100.0)}


@dataclass(frozen=True)
class MotionLimits:
    """Bounds of the reference motion (magnitudes, symmetric in both directions).

    Parameters
    ----------
    jerk_max_m_s3 : float
        Largest jerk magnitude, m/s^3. Default 1.84 (Sokka 2018, Table 2).
    accel_max_m_s2 : float
        Largest acceleration magnitude, m/s^2. Default 1.0 (Table 2).
    speed_max_m_s : float
        Largest speed magnitude (rated speed), m/s. Default 6.0 (Table 2).
    approach : {"none", "creep"}
        Landing approach (not in the thesis; docs/control.md §7). ``"none"``: the time-optimal
        S-curve, the car decelerates straight to rest (the thesis). ``"creep"``: it
        decelerates to ``creep_speed_m_s``, travels ``creep_distance_m`` at that speed, then
        stops with the softer jerk ``approach_jerk_m_s3``. The three keys below are read only
        with ``"creep"``.
    creep_speed_m_s : float
        Creep speed v_c, m/s (> 0, below ``speed_max_m_s``, ≤ 2 m/s). Default 0.1.
    creep_distance_m : float
        Distance travelled at the creep speed, m (≥ 0, ≤ 5 m). Default 0.05.
    approach_jerk_m_s3 : float
        Jerk of the final stop from the creep speed, m/s³ (≥ 0, ≤ ``jerk_max_m_s3``; 0: use
        ``jerk_max_m_s3``). Default 0.5.

    Raises
    ------
    ParameterError
        (a ValueError) If a limit is not a finite number > 0 and within its plausibility
        bound (jerk ≤ 100 m/s³, acceleration ≤ 20 m/s², speed ≤ 25 m/s), or an approach key
        is out of its range; the message names the field, its value and the expected range.
    """

    jerk_max_m_s3: float = 1.84
    accel_max_m_s2: float = 1.0
    speed_max_m_s: float = 6.0
    approach: str = "none"
    creep_speed_m_s: float = 0.1
    creep_distance_m: float = 0.05
    approach_jerk_m_s3: float = 0.5

    def __post_init__(self) -> None:
        """Validate the limits."""
        self._check_approach()
        for name, unit in (
            ("jerk_max_m_s3", "m/s^3"),
            ("accel_max_m_s2", "m/s^2"),
            ("speed_max_m_s", "m/s"),
        ):
            value = getattr(self, name)
            high = _PROFILE_HIGH[name]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"{name} = {short_repr(value)}: expected a finite value "
                                     f"> 0 {unit}")
            try:
                ok = math.isfinite(value) and value > 0.0
            except OverflowError:
                ok = False
            if not ok:
                raise ParameterError(f"{name} = {short_repr(value)}: expected a finite value "
                                     f"> 0 {unit}")
            if value > high:
                raise ParameterError(f"{name} = {value!r}: expected a finite value > 0 and "
                                     f"≤ {high:g} {unit}")
        if self.approach == "creep":
            if self.creep_speed_m_s >= self.speed_max_m_s:
                raise ParameterError(
                    f"creep_speed_m_s = {self.creep_speed_m_s!r}: expected a creep speed below "
                    f"speed_max_m_s = {self.speed_max_m_s:g} m/s")
            if self.approach_jerk_m_s3 > self.jerk_max_m_s3:
                raise ParameterError(
                    f"approach_jerk_m_s3 = {self.approach_jerk_m_s3!r}: expected ≤ "
                    f"jerk_max_m_s3 = {self.jerk_max_m_s3:g} m/s^3 (0: jerk_max_m_s3)")

    def _check_approach(self) -> None:
        """Validate the approach keys' own ranges (relations to the limits: __post_init__)."""
        if not isinstance(self.approach, str) or self.approach not in APPROACHES:
            raise ParameterError(f"approach = {short_repr(self.approach)}: expected one of "
                                 f"{', '.join(APPROACHES)}")
        for name, (unit, low, low_inclusive, high) in _APPROACH_BOUNDS.items():
            _check_number(name, getattr(self, name), unit, low, low_inclusive, high)

    @property
    def stop_jerk_m_s3(self) -> float:
        """Jerk of the final stop of a creep approach, m/s³ (``approach_jerk_m_s3`` or, for
        0, ``jerk_max_m_s3``)."""
        return self.approach_jerk_m_s3 or self.jerk_max_m_s3


@dataclass(frozen=True)
class EnvironmentParams(_Validated):
    """Environment."""

    _section = "environment"
    gravity_m_s2: float = _spec("m/s^2", "gravitational acceleration g",
                                plausible=(0.5, 30.0))


@dataclass(frozen=True)
class RopeParams(_Validated):
    """Hoisting ropes (1:1 roping). Stiffness k = E·A/L, damping c = d·k, mass ρ·A·L."""

    _section = "rope"
    count: int = _spec("", "number of parallel ropes", plausible=(1, 100))
    radius_m: float = _spec("m", "radius of one rope", plausible=(1e-3, 0.05))
    density_kg_m3: float = _spec("kg/m^3", "rope density ρ", plausible=(500.0, 25e3))
    youngs_modulus_Pa: float = _spec("Pa", "Young's modulus E", plausible=(1e8, 1e12))
    damping_per_stiffness_s: float = _spec("s", "rope damping c = d·k", 0.0, True,
                                           plausible=(0.0, 0.1))
    length_beyond_travel_m: float = _spec(
        "m", "L0: car-side rope length with the car at the top", plausible=(0.1, 1000.0))
    travel_m: float = _spec("m", "L_tot: total movement length of the car",
                                    plausible=(1.0, 1000.0))

    def __post_init__(self) -> None:
        super().__post_init__()
        if int(self.count) != self.count:
            raise ParameterError(f"rope.count = {self.count!r}: expected a whole number ≥ 1")

    @property
    def area_m2(self) -> float:
        """Total metallic cross-section A = n·π·r² in m² (Table 1: 5·π·0.01² = 1.571e-3)."""
        return self.count * math.pi * self.radius_m**2

    @property
    def axial_stiffness_N(self) -> float:
        """E·A in N; the rope stiffness of a free length L is E·A/L."""
        return self.youngs_modulus_Pa * self.area_m2

    @property
    def mass_per_length_kg_m(self) -> float:
        """ρ·A in kg/m (12.25 kg/m for the thesis ropes)."""
        return self.density_kg_m3 * self.area_m2


@dataclass(frozen=True)
class MachineParams(_Validated):
    """Hoisting machine: stator frame on rubber pads, rotor with traction sheave."""

    _section = "machine"
    stator_mass_kg: float = _spec("kg", "stator/frame mass (moves with q1)",
                                  plausible=(1.0, 1e5))
    rotor_mass_kg: float = _spec("kg", "rotor/sheave mass (moves with q1)",
                                 plausible=(1.0, 1e5))
    stator_inertia_kg_m2: float = _spec("kg·m^2", "J1: stator/frame moment of inertia",
                                        plausible=(0.01, 1e5))
    rotor_inertia_kg_m2: float = _spec("kg·m^2", "J2: rotor/sheave moment of inertia",
                                       plausible=(0.01, 1e5))
    sheave_radius_m: float = _spec("m", "r: traction sheave radius", plausible=(0.02, 2.0))
    support_stiffness_N_per_m: float = _spec("N/m", "k1: vertical support stiffness",
                                             plausible=(1e5, 1e13))
    support_damping_N_s_per_m: float = _spec("N·s/m", "c1: vertical support damping", 0.0, True,
                                             plausible=(0.0, 1e10))
    support_rotational_stiffness_N_m_per_rad: float = _spec("N·m/rad", "k2: support torsion",
                                                            plausible=(1e3, 1e12))
    support_rotational_damping_N_m_s_per_rad: float = _spec(
        "N·m·s/rad", "c2: support torsional damping", 0.0, True, plausible=(0.0, 1e10))
    # Excitations beyond the thesis (docs/control.md §6); 0 = off.
    imbalance_mass_kg: float = _spec("kg", "rotor imbalance: unbalanced mass m_u (0: none)",
                                     0.0, True, plausible=(0.0, 1e4))
    imbalance_eccentricity_m: float = _spec(
        "m", "rotor imbalance: eccentricity e of m_u; force m_u·e·ω² on the stator", 0.0, True,
        plausible=(0.0, 1.0))

    @property
    def frame_mass_kg(self) -> float:
        """m1 = stator + rotor mass in kg (Table 1: 1750 + 604 = 2354)."""
        return self.stator_mass_kg + self.rotor_mass_kg


@dataclass(frozen=True)
class CarParams(_Validated):
    """Car and counterweight (rope masses excluded; they are added from the car position)."""

    _section = "car"
    car_mass_kg: float = _spec("kg", "m_c: empty car mass", plausible=(10.0, 1e5))
    counterweight_mass_kg: float = _spec("kg", "m_cw: counterweight mass", plausible=(10.0, 1e5))
    max_load_kg: float = _spec("kg", "largest load this machine file allows", 0.0, True,
                                plausible=(0.0, 1e5))


@dataclass(frozen=True)
class DriveParams(_Validated):
    """Speed loop, thesis eq. (13): dM/dt = (Km·(ω_ref − ω) − M)/τ."""

    _section = "drive"
    speed_gain_N_m_s: float = _spec("N·m·s", "Km: motor-specific speed gain",
                                    plausible=(1.0, 1e10))
    time_constant_s: float = _spec("s", "τ: motor time constant", plausible=(1e-5, 10.0))
    # Controller blocks beyond the thesis (hoisttwin.plant.controller, docs/control.md).
    # 0 means "off" / "use the gains as given" for every key below.
    speed_integral_gain_N_m_per_rad: float = _spec(
        "N·m/rad", "Ki: speed-loop integral gain (pi, cascade)", 0.0, True,
        plausible=(0.0, 1e12))
    speed_bandwidth_rad_s: float = _spec(
        "rad/s", "ωn of the speed loop: > 0 designs Kp, Ki by pole placement (0: as given)",
        0.0, True, plausible=(0.0, 1e4))
    speed_damping_ratio: float = _spec("", "ζ of the designed speed loop", 0.0, True,
                                       plausible=(0.0, 10.0))
    position_gain_1_s: float = _spec("1/s", "Kx: position-loop gain (cascade)", 0.0, True,
                                     plausible=(0.0, 1e3))
    position_integral_gain_1_s2: float = _spec(
        "1/s^2", "Kxi: position-loop integral gain (cascade)", 0.0, True,
        plausible=(0.0, 1e4))
    torque_limit_N_m: float = _spec("N·m", "motor torque limit |M + M_bal| (0: none)", 0.0,
                                    True, plausible=(0.0, 1e7))
    torque_rate_limit_N_m_s: float = _spec("N·m/s", "limit of dM/dt (0: none)", 0.0, True,
                                           plausible=(0.0, 1e10))
    torque_ripple_amplitude_N_m: float = _spec(
        "N·m", "torque ripple amplitude A: A·sin(n·q3) on rotor and stator (0: none)", 0.0,
        True, plausible=(0.0, 1e6))
    torque_ripple_order: float = _spec("", "order n of the ripple (per revolution)", 0.0, True,
                                       plausible=(0.0, 1000.0))
    # Ripple at several orders: Σ A_k·sin(n_k·q3), added to the single-order term above.
    torque_ripple_orders: tuple[float, ...] = _spec(
        "", "orders n_k of further ripple terms (list)", 0.0, False, plausible=(0.0, 1000.0),
        sequence=True)
    torque_ripple_amplitudes_N_m: tuple[float, ...] = _spec(
        "N·m", "amplitudes A_k of those terms (list, as long as the orders)", 0.0, True,
        plausible=(0.0, 1e6), sequence=True)

    def __post_init__(self) -> None:
        super().__post_init__()
        n, a = len(self.torque_ripple_orders), len(self.torque_ripple_amplitudes_N_m)
        if n != a:
            raise ParameterError(
                f"drive.torque_ripple_amplitudes_N_m = {list(self.torque_ripple_amplitudes_N_m)}"
                f": expected {n} amplitude(s) in N·m, one per drive.torque_ripple_orders entry")

    def ripple_terms(self) -> tuple[tuple[float, float], ...]:
        """The torque-ripple terms ``(A in N·m, n)`` with A ≠ 0: the single-order key first,
        then the lists (the ripple torque is Σ A·sin(n·q3), docs/control.md §6)."""
        terms = [(self.torque_ripple_amplitude_N_m, self.torque_ripple_order),
                 *zip(self.torque_ripple_amplitudes_N_m, self.torque_ripple_orders,
                      strict=True)]
        return tuple((a, n) for a, n in terms if a != 0.0)


#: Groove shapes of the traction sheave (formulas in :mod:`hoisttwin.plant.traction`):
#: semicircular (with an undercut β > 0, or without, β = 0), hardened V-groove, unhardened
#: V-groove (EN 81-50 §5.11.2.2, our reading of it).
GROOVES = ("semicircular", "v", "v_unhardened")
#: Largest undercut angle β EN 81-50 admits, degrees (1.83 rad; our reading of the standard).
UNDERCUT_ANGLE_MAX_DEG = 105.0
#: Smallest groove angle γ per groove shape, degrees (EN 81-50: 25° for semicircular grooves,
#: 35° for V-grooves; our reading of the standard).
GROOVE_ANGLE_MIN_DEG = {"semicircular": 25.0, "v": 35.0, "v_unhardened": 35.0}


def check_groove(groove: str, undercut_angle_deg: float, groove_angle_deg: float,
                 prefix: str = "traction.") -> None:
    """Refuse a groove geometry outside EN 81-50's bounds (or without grip).

    Parameters
    ----------
    groove : str
        One of :data:`GROOVES`.
    undercut_angle_deg, groove_angle_deg : float
        β and γ in degrees.
    prefix : str
        Put before the field names in the message.

    Raises
    ------
    ParameterError
        Naming the field, its value and the bound: β above 105°, γ below 25° (semicircular)
        or 35° (V-grooves), or a semicircular groove with β + γ ≥ 180° (no grip, f ≤ 0).
    """
    if groove not in GROOVES:
        raise ParameterError(f"{prefix}groove = {groove!r}: expected one of {', '.join(GROOVES)}")
    b, g = float(undercut_angle_deg), float(groove_angle_deg)
    if not (math.isfinite(b) and 0.0 <= b <= UNDERCUT_ANGLE_MAX_DEG):
        raise ParameterError(f"{prefix}undercut_angle_deg = {undercut_angle_deg!r}: expected "
                             f"0 to {UNDERCUT_ANGLE_MAX_DEG:g} deg (EN 81-50's largest undercut "
                             "angle, 1.83 rad)")
    g_min = GROOVE_ANGLE_MIN_DEG[groove]
    if not (math.isfinite(g) and g_min <= g < 180.0):
        raise ParameterError(f"{prefix}groove_angle_deg = {groove_angle_deg!r}: expected at "
                             f"least {g_min:g} deg (EN 81-50, {groove} groove) and below 180 deg")
    if groove == "semicircular" and b + g >= 180.0:
        raise ParameterError(f"{prefix}undercut_angle_deg = {undercut_angle_deg!r} with "
                             f"{prefix}groove_angle_deg = {groove_angle_deg!r}: the groove has "
                             "no grip (f ≤ 0); expected β + γ < 180 deg")


@dataclass(frozen=True)
class TractionParams(_Validated):
    """Rope–groove friction at the traction sheave: one source for the traction sensor, the
    EN 81-50 traction checks and the slip coupling (capstan law T_high/T_low ≤ e^(f·α), f
    from μ and the groove shape). Groove bounds: :func:`check_groove`."""

    _section = "traction"
    friction_coefficient: float = _spec("", "μ: rope–groove friction coefficient of the "
                                        "running-margin sensor and the slip model", 0.0, False,
                                        2.0)
    groove: str = _spec("", "groove shape", choices=GROOVES)
    undercut_angle_deg: float = _spec("deg", "β: undercut angle (semicircular and unhardened "
                                      "V-grooves; 0: none)", 0.0, True, UNDERCUT_ANGLE_MAX_DEG)
    groove_angle_deg: float = _spec("deg", "γ: groove angle", 0.0, False, 180.0)
    wrap_angle_deg: float = _spec("deg", "α: angle of wrap of the ropes on the sheave", 0.0,
                                  False, 720.0)
    kinetic_friction_ratio: float = _spec("", "μ_kinetic/μ while the ropes slide", 0.0, False,
                                          1.0)
    emergency_deceleration_m_s2: float = _spec(
        "m/s^2", "car deceleration of the EN 81-50 emergency-braking check (≥ 0.5)", 0.5, True,
        9.81)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_groove(self.groove, self.undercut_angle_deg, self.groove_angle_deg)


@dataclass(frozen=True)
class LandingParams:
    """The landings (floors) of the shaft: heights above the lowest landing, and names.

    Not in the thesis (it drives the whole travel). An empty table means the two terminal
    landings, ``bottom`` at 0 m and ``top`` at ``rope.travel_m``. Otherwise ``heights_m``
    starts at 0, rises strictly and ends at ``rope.travel_m`` (checked by
    :class:`HoistParams`); ``names`` is empty (floors by index, 0 = lowest) or names each
    landing. The car position of a landing is ``height − rope.travel_m`` (0 = top landing,
    down negative; :mod:`hoisttwin.plant.landings`).

    Attributes
    ----------
    heights_m : tuple of float
        Landing heights above the lowest landing, m.
    names : tuple of str
        Landing names (letters, digits, ``_-.``), or empty.
    """

    heights_m: tuple[float, ...] = ()
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        md = {"unit": "m", "low": 0.0, "low_inclusive": True, "high": 1e4, "plausible": None}
        heights = _check_sequence("landings.heights_m", self.heights_m, md)
        if heights and (len(heights) < 2 or heights[0] != 0.0 or any(
                b <= a for a, b in zip(heights, heights[1:], strict=False))):
            raise ParameterError(f"landings.heights_m = {short_repr(list(heights), 80)}: "
                                 "expected at least two heights in m, the first 0 (the lowest "
                                 "landing), strictly rising to rope.travel_m; or [] for the two "
                                 "terminal landings")
        names = self.names
        if isinstance(names, (str, bytes)) or not isinstance(names, (list, tuple)):
            raise ParameterError(f"landings.names = {short_repr(names)}: expected a list of "
                                 "landing names")
        for i, name in enumerate(names):
            if not isinstance(name, str) or not name or len(name) > 64 or not all(
                    c.isalnum() or c in "_-." for c in name):
                raise ParameterError(f"landings.names[{i}] = {short_repr(name)}: expected a "
                                     "name of letters, digits, '_', '-' or '.' (1 to 64)")
        if len(set(names)) != len(names):
            raise ParameterError(f"landings.names = {short_repr(list(names), 80)}: expected "
                                 "unique names")
        if names and len(names) != max(len(heights), 2):
            raise ParameterError(
                f"landings.names = {short_repr(list(names), 80)}: expected "
                f"{max(len(heights), 2)} names, one per landing, or [] (floors by index)")
        object.__setattr__(self, "heights_m", heights)
        object.__setattr__(self, "names", tuple(names))


@dataclass(frozen=True)
class BrakeParams(_Validated):
    """The machine brake (optional section ``[brake]``; not in the thesis): a friction torque
    on the sheave, rotor against stator, that engages ``delay_s`` after the command and rises
    linearly to ``torque_N_m`` over ``rise_time_s`` (plant.events, docs/events_model.md)."""

    _section = "brake"
    torque_N_m: float = _spec("N·m", "static holding torque of the brake at the sheave", 0.0,
                              True, plausible=(0.0, 1e6))
    delay_s: float = _spec("s", "time from the command to the start of the torque rise", 0.0,
                           True, plausible=(0.0, 5.0))
    rise_time_s: float = _spec("s", "time of the linear rise to the full torque", 0.0, True,
                               plausible=(0.0, 5.0))
    kinetic_ratio: float = _spec("", "dynamic (sliding) over static brake torque", 0.0, False,
                                 plausible=(0.1, 1.0))
    sets: int = _spec("", "independent brake sets sharing torque_N_m equally (EN 81-20 "
                      "5.9.2.2.2: two sets, each checked alone)", plausible=(1, 4))

    def __post_init__(self) -> None:
        super().__post_init__()
        if int(self.sets) != self.sets:
            raise ParameterError(f"brake.sets = {self.sets!r}: expected a whole number ≥ 1")

    @property
    def set_torque_N_m(self) -> float:
        """Static holding torque of one brake set, N·m (the sets are equal)."""
        return self.torque_N_m / self.sets


#: Optional keys of the optional sections, with their defaults (every other key is required).
_OPTIONAL_KEYS: dict[str, dict[str, Any]] = {
    "brake": {"kinetic_ratio": 1.0, "sets": 1},
    "buffers": {"type": "linear", "car_orifice_N_s2_m2": 0.0,
                "counterweight_orifice_N_s2_m2": 0.0, "terminal_slowdown": False},
    "safety_gear": {"ascending_trip_speed_m_s": 0.0, "ucm_detection_m": 0.0}}
#: Buffer characteristics offered (``[buffers].type``): a linear spring–damper of the
#: energy-accumulation type, or a hydraulic (energy-dissipation) buffer whose orifice law
#: F = c_h·ẋ²/(1 − x/S) gives a constant deceleration at its design strike
#: (docs/safety_chain.md §1).
BUFFER_TYPES = ("linear", "hydraulic")
#: How the compensation's tension sheave is modelled (docs/hoistway.md §3, §3a).
SHEAVE_MODELS = ("weight", "moving")


@dataclass(frozen=True)
class BufferParams(_Validated):
    """Pit buffers of the car and the counterweight (optional section ``[buffers]``; not in
    the thesis): unilateral linear spring–dampers, force max(0, k·x + c·ẋ) in compression x.

    The car meets its buffer ``car_runby_m`` below the bottom landing (q4 = −L_tot), the
    counterweight ``counterweight_runby_m`` below its position with the car at the top
    landing (q5 = 0)."""

    _section = "buffers"
    car_runby_m: float = _spec("m", "free distance from the car at the bottom landing to its "
                               "buffer", 0.0, True, plausible=(0.0, 2.0))
    counterweight_runby_m: float = _spec(
        "m", "free distance from the counterweight (car at the top landing) to its buffer",
        0.0, True, plausible=(0.0, 2.0))
    car_stroke_m: float = _spec("m", "stroke of the car buffer", plausible=(0.01, 5.0))
    counterweight_stroke_m: float = _spec("m", "stroke of the counterweight buffer",
                                          plausible=(0.01, 5.0))
    stiffness_N_m: float = _spec("N/m", "buffer stiffness k (linear characteristic)",
                                 plausible=(1e3, 1e8))
    damping_N_s_m: float = _spec("N·s/m", "buffer damping c", 0.0, True,
                                 plausible=(0.0, 1e6))
    type: str = _spec("", "buffer characteristic", choices=BUFFER_TYPES)
    car_orifice_N_s2_m2: float = _spec(
        "N·s^2/m^2", "hydraulic: orifice coefficient c_h of the car buffer, F = c_h·ẋ²/(1 − x/S)"
        " (designed for mass m at strike speed v: c_h = m·(g + v²/(2S))/v²)", 0.0, True,
        plausible=(0.0, 1e7))
    counterweight_orifice_N_s2_m2: float = _spec(
        "N·s^2/m^2", "hydraulic: orifice coefficient c_h of the counterweight buffer", 0.0, True,
        plausible=(0.0, 1e7))
    terminal_slowdown: bool = _spec("", "hydraulic: the strokes are reduced because the "
                                    "terminal slowdown is monitored (EN 81-20 5.8.2.2.2)",
                                    boolean=True)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.type == "hydraulic":
            for name in ("car_orifice_N_s2_m2", "counterweight_orifice_N_s2_m2"):
                if not getattr(self, name) > 0.0:
                    raise ParameterError(f"buffers.{name} = {getattr(self, name)!r}: expected "
                                         "an orifice coefficient > 0 N·s^2/m^2 for type = "
                                         "'hydraulic'")


@dataclass(frozen=True)
class SafetyGearParams(_Validated):
    """Overspeed governor and progressive safety gear (optional section ``[safety_gear]``;
    not in the thesis; docs/safety_chain.md §2).

    The governor trips when the car runs down faster than ``governor_trip_speed_m_s``: the
    safety chain switches the drive off and applies the brake (as an emergency stop), and
    ``response_delay_s`` later the gear grips the rails with ``braking_force_N`` (Coulomb,
    against the car's speed) until the car stops, then holds it. With
    ``ascending_trip_speed_m_s`` > 0 an upward overspeed trips the ascending-car overspeed
    protection, which acts on the sheave: the machine brake (EN 81-20 5.6.6)."""

    _section = "safety_gear"
    rated_speed_m_s: float = _spec(
        "m/s", "rated speed v of the lift, which the governor is set for (a run's "
        "profile.speed_max_m_s may be lower)", plausible=(0.1, 25.0))
    braking_force_N: float = _spec("N", "braking force of the progressive safety gear on the "
                                   "rails", plausible=(1e2, 1e7))
    governor_trip_speed_m_s: float = _spec(
        "m/s", "car speed downwards at which the governor trips (EN 81-20 5.6.2.2.1: from "
        "1.15·v to 1.25·v + 0.25/v, v = rated_speed_m_s)", plausible=(0.1, 30.0))
    response_delay_s: float = _spec("s", "from the trip to the gear gripping the rails", 0.0,
                                    True, plausible=(0.0, 2.0))
    ascending_trip_speed_m_s: float = _spec(
        "m/s", "car speed upwards at which the ascending-car overspeed protection applies the "
        "brake (0: none)", 0.0, True, plausible=(0.0, 30.0))
    ucm_detection_m: float = _spec(
        "m", "unintended car movement: distance from the landing at which the car parked there "
        "(doors open, before the first trip) trips the safety chain (0: none; EN 81-20 5.6.7)",
        0.0, True, plausible=(0.0, 0.5))


@dataclass(frozen=True)
class RopingParams(_Validated):
    """Roping of the hoist (optional section ``[roping]``; absent: the thesis' 1:1 roping with
    a single wrap and no deflector sheave).

    ``ratio`` 2 (2:1 roping): the ropes pass under a pulley on the car and over one on the
    counterweight and end at hitches fixed in the shaft head, so the rope and the sheave rim
    move at twice the car's speed, each fall carries half the car-side weight and each side's
    rope is two falls long (docs/hoistway.md §1).

    A deflector sheave (``deflector_radius_m`` > 0) below the traction sheave on the
    counterweight side sets the angle of wrap: the rope runs from the traction sheave to the
    deflector along their common tangent, so α = 90° + asin((r_d − r)/D) − atan2(dy, dx)
    ... (computed by :func:`deflector_wrap_angle_deg`), and the machine file's
    ``traction.wrap_angle_deg`` must agree with it. Its inertia turns with the rope at the rim
    speed: J_d·(r/r_d)² is added to the rotor's inertia.
    """

    _section = "roping"
    # The range is checked in __post_init__ (1 or 2, a whole number, one message for both).
    ratio: int = _spec("", "roping ratio i: 1 (1:1) or 2 (2:1)", -math.inf, True)
    deflector_radius_m: float = _spec("m", "r_d: deflector sheave radius (0: no deflector)",
                                      0.0, True, plausible=(0.0, 2.0))
    deflector_horizontal_m: float = _spec(
        "m", "horizontal distance from the traction sheave's centre to the deflector's, "
        "towards the counterweight", 0.0, True, plausible=(0.0, 10.0))
    deflector_vertical_m: float = _spec(
        "m", "drop of the deflector's centre below the traction sheave's", 0.0, True,
        plausible=(0.0, 10.0))
    deflector_inertia_kg_m2: float = _spec("kg·m^2", "J_d: deflector sheave inertia", 0.0,
                                           True, plausible=(0.0, 1e4))

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.ratio not in (1, 2) or isinstance(self.ratio, bool):
            raise ParameterError(f"roping.ratio = {short_repr(self.ratio)}: expected 1 (1:1 "
                                 "roping) or 2 (2:1 roping)")
        object.__setattr__(self, "ratio", int(self.ratio))
        if self.deflector_radius_m > 0.0 and math.hypot(self.deflector_horizontal_m,
                                                        self.deflector_vertical_m) <= 0.0:
            raise ParameterError("roping.deflector_horizontal_m = 0: expected the deflector "
                                 "away from the traction sheave (horizontal and vertical "
                                 "distances both 0)")

    @property
    def has_deflector(self) -> bool:
        """Whether a deflector sheave sets the wrap angle."""
        return self.deflector_radius_m > 0.0


def deflector_wrap_angle_deg(sheave_radius_m: float, roping: RopingParams) -> float:
    """Angle of wrap on the traction sheave set by a deflector sheave, degrees.

    The car-side rope leaves the traction sheave (radius r, centre at the origin) vertically;
    the counterweight-side rope runs along the common tangent to the deflector (radius r_d,
    centre dx beside and dy below), both sheaves wrapped in the same sense, then hangs from
    the deflector. The tangent's direction d = (cos θ, sin θ) satisfies
    (C_d − C)·n = r_d − r with the right normal n = (sin θ, −cos θ), i.e.
    dx·sin θ + dy·cos θ = r_d − r, so θ = asin((r_d − r)/D) − atan2(dy, dx) with
    D = |C_d − C|; the rope turns from straight up (car side) to d: α = 90° − θ.
    180° without a deflector.
    """
    if not roping.has_deflector:
        return 180.0
    dx, dy = roping.deflector_horizontal_m, roping.deflector_vertical_m
    D = math.hypot(dx, dy)
    s = (roping.deflector_radius_m - sheave_radius_m) / D
    if not -1.0 < s < 1.0:
        raise ParameterError(f"roping.deflector_horizontal_m = {dx:g}: the deflector "
                             f"(radius {roping.deflector_radius_m:g} m) overlaps the traction "
                             f"sheave (radius {sheave_radius_m:g} m); expected their centres "
                             "further apart than the difference of their radii")
    theta = math.asin(s) - math.atan2(dy, dx)
    alpha = math.degrees(math.pi / 2.0 - theta)
    if not 0.0 < alpha < 180.0:
        raise ParameterError(f"roping.deflector_horizontal_m = {dx:g}: the deflector does "
                             f"not deflect the rope (wrap angle {alpha:.1f}°); expected it "
                             "beside and below the traction sheave, dx + r_d > r")
    return alpha


@dataclass(frozen=True)
class CompensationParams(_Validated):
    """Compensation ropes (optional section ``[compensation]``; absent: none): hung from the
    car's and the counterweight's bottoms round a tension sheave in the pit, they carry their
    own weight below each and half the tension sheave's (docs/hoistway.md §3). With a
    tie-down the tension sheave cannot rise more than ``tie_down_clearance_m``: a car or
    counterweight that jumps then stretches the compensation loop (E·A
    ``axial_stiffness_N`` over its length), which holds it back.

    The compensation ropes hang 1:1 from car and counterweight (any roping ratio of the hoist
    ropes): full compensation is ``mass_per_length_kg_m`` = i·ρA (i the roping ratio).
    """

    _section = "compensation"
    mass_per_length_kg_m: float = _spec("kg/m", "mass per metre of all compensation ropes "
                                        "together (0: none)", 0.0, True, plausible=(0.0, 500.0))
    tension_sheave_mass_kg: float = _spec("kg", "mass of the tension sheave and its frame",
                                          0.0, True, plausible=(0.0, 1e4))
    hang_below_m: float = _spec(
        "m", "compensation rope below the car at the bottom landing (and below the "
        "counterweight with the car at the top landing), to the tension sheave", 0.0, True,
        plausible=(0.0, 50.0))
    tie_down: bool = _spec("", "whether the tension sheave has a tie-down (anti-rebound) "
                           "device", boolean=True)
    tie_down_force_limit_N: float = _spec(
        "N", "largest upward force the tie-down takes (0 with tie_down = false)", 0.0, True,
        plausible=(0.0, 1e6))
    axial_stiffness_N: float = _spec(
        "N", "E·A of all compensation ropes together (needed with tie_down = true)", 0.0, True,
        plausible=(0.0, 1e10))
    tie_down_clearance_m: float = _spec(
        "m", "how far the tension sheave may rise before the tie-down holds it", 0.0, True,
        plausible=(0.0, 1.0))
    sheave_model: str = _spec(
        "", "the tension sheave: \"weight\" (its weight shared by car and counterweight, "
        "the loop rigid while the tie-down is free) or \"moving\" (a body on its guide, hung "
        "on the compensation ropes' stiffness; docs/hoistway.md §3a)", choices=SHEAVE_MODELS)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.tie_down and self.axial_stiffness_N <= 0.0:
            raise ParameterError(f"compensation.axial_stiffness_N = {self.axial_stiffness_N:g}: "
                                 "expected the compensation ropes' E·A > 0 N with "
                                 "compensation.tie_down = true")
        if self.tie_down and not self.fitted:
            raise ParameterError("compensation.tie_down = true: expected compensation ropes "
                                 "(mass_per_length_kg_m > 0) to hold down")
        if self.sheave_model == "moving":
            if self.tension_sheave_mass_kg <= 0.0:
                raise ParameterError(f"compensation.tension_sheave_mass_kg = "
                                     f"{self.tension_sheave_mass_kg:g}: expected > 0 kg with "
                                     "compensation.sheave_model = \"moving\"")
            if self.axial_stiffness_N <= 0.0:
                raise ParameterError(f"compensation.axial_stiffness_N = "
                                     f"{self.axial_stiffness_N:g}: expected the compensation "
                                     "ropes' E·A > 0 N with compensation.sheave_model = "
                                     "\"moving\"")

    @property
    def moving_sheave(self) -> bool:
        """Whether the tension sheave is a body of its own (``sheave_model = "moving"``)."""
        return self.fitted and self.sheave_model == "moving"

    @property
    def fitted(self) -> bool:
        """Whether the lift has compensation ropes."""
        return self.mass_per_length_kg_m > 0.0 or self.tension_sheave_mass_kg > 0.0


@dataclass(frozen=True)
class TravellingCableParams(_Validated):
    """The travelling cable (optional section ``[travelling_cable]``; absent: none): fixed at
    a hang point in the shaft and at the car's bottom, it hangs in a loop whose car-side leg
    is (z_car − z_bottom)/2 + ``loop_below_car_m`` long, so the car carries half of every
    metre it rises (docs/hoistway.md §3)."""

    _section = "travelling_cable"
    mass_per_length_kg_m: float = _spec("kg/m", "mass per metre of the travelling cable(s) "
                                        "(0: none)", 0.0, True, plausible=(0.0, 100.0))
    hang_point_m: float = _spec("m", "height of the fixed end above the bottom landing", 0.0,
                                True, plausible=(0.0, 1000.0))
    loop_below_car_m: float = _spec("m", "cable hanging below the car at the bottom landing",
                                    0.0, True, plausible=(0.0, 20.0))


#: Defaults of the hoistway sections when a machine file leaves them out: 1:1 roping, no
#: deflector, no compensation, no travelling cable (the thesis' machine).
HOISTWAY_DEFAULTS: dict[str, dict[str, Any]] = {
    "roping": {"ratio": 1, "deflector_radius_m": 0.0, "deflector_horizontal_m": 0.0,
               "deflector_vertical_m": 0.0, "deflector_inertia_kg_m2": 0.0},
    "compensation": {"mass_per_length_kg_m": 0.0, "tension_sheave_mass_kg": 0.0,
                     "hang_below_m": 0.0, "tie_down": False, "tie_down_force_limit_N": 0.0,
                     "axial_stiffness_N": 0.0, "tie_down_clearance_m": 0.0,
                     "sheave_model": "weight"},
    "travelling_cable": {"mass_per_length_kg_m": 0.0, "hang_point_m": 0.0,
                         "loop_below_car_m": 0.0},
}


_SECTIONS: dict[str, type] = {
    "environment": EnvironmentParams,
    "rope": RopeParams,
    "machine": MachineParams,
    "car": CarParams,
    "drive": DriveParams,
    "traction": TractionParams,
}
_PROFILE_KEYS = ("jerk_max_m_s3", "accel_max_m_s2", "speed_max_m_s", "approach",
                 "creep_speed_m_s", "creep_distance_m", "approach_jerk_m_s3")
_LANDING_KEYS = ("heights_m", "names")
#: Sections a machine file may leave out (the machine then has no brake / no buffers).
OPTIONAL_SECTIONS: dict[str, type] = {"brake": BrakeParams, "buffers": BufferParams,
                                      "safety_gear": SafetyGearParams}
#: Sections with defaults (:data:`HOISTWAY_DEFAULTS`): a machine file may leave them out, and
#: ``--set roping.ratio=2`` works on any machine.
HOISTWAY_SECTIONS: dict[str, type] = {"roping": RopingParams, "compensation": CompensationParams,
                                      "travelling_cable": TravellingCableParams}


@dataclass(frozen=True)
class HoistParams:
    """All parameters of one hoisting machine, plus its named load cases.

    Attributes
    ----------
    environment, rope, machine, car, drive
        Sections of Table 1.
    traction : TractionParams
        Rope–groove friction (not in the thesis; EN 81-50 design values by default).
    profile : MotionLimits
        Reference-trajectory limits (Table 2) and the landing approach.
    cases : dict[str, float]
        Named load cases, load in kg.
    landings : LandingParams
        The floor table (default: the two terminal landings).
    source : str
        Where the values came from (file path or "thesis default"), for summaries.
    """

    environment: EnvironmentParams
    rope: RopeParams
    machine: MachineParams
    car: CarParams
    drive: DriveParams
    traction: TractionParams
    profile: MotionLimits
    cases: dict[str, float]
    landings: LandingParams = field(default_factory=LandingParams)
    source: str = "thesis default"
    brake: BrakeParams | None = None
    buffers: BufferParams | None = None
    safety_gear: SafetyGearParams | None = None
    roping: RopingParams = field(default_factory=lambda: RopingParams(
        **HOISTWAY_DEFAULTS["roping"]))
    compensation: CompensationParams = field(default_factory=lambda: CompensationParams(
        **HOISTWAY_DEFAULTS["compensation"]))
    travelling_cable: TravellingCableParams = field(default_factory=lambda: (
        TravellingCableParams(**HOISTWAY_DEFAULTS["travelling_cable"])))

    def __post_init__(self) -> None:
        for name, load in self.cases.items():
            check_case_name(name)
            self.check_load(load, f"cases.{name}")
        check_time_scales(self)
        check_safety_chain(self)
        top, travel = (self.landings.heights_m or (0.0,))[-1], self.rope.travel_m
        if self.landings.heights_m and abs(top - travel) > 1e-9 * max(travel, 1.0):
            heights = short_repr(list(self.landings.heights_m), 80)
            raise ParameterError(f"landings.heights_m = {heights}: expected the top landing "
                                 f"at rope.travel_m = {travel:g} m (it is at {top:g} m)")
        if self.roping.has_deflector:
            alpha = deflector_wrap_angle_deg(self.machine.sheave_radius_m, self.roping)
            if abs(alpha - self.traction.wrap_angle_deg) > 0.5:
                raise ParameterError(
                    f"traction.wrap_angle_deg = {self.traction.wrap_angle_deg:g}: the deflector "
                    f"geometry of [roping] gives {alpha:.2f} deg; expected that value (±0.5)")
        tc = self.travelling_cable
        if tc.hang_point_m > travel:
            raise ParameterError(f"travelling_cable.hang_point_m = {tc.hang_point_m:g}: "
                                 f"expected a height within the travel, 0 to {travel:g} m")
        c = self.compensation
        if not c.tie_down and c.tie_down_force_limit_N != 0.0:
            raise ParameterError(f"compensation.tie_down_force_limit_N = "
                                 f"{c.tie_down_force_limit_N:g}: expected 0 with "
                                 "compensation.tie_down = false")

    @property
    def roping_ratio(self) -> int:
        """i: 1 for 1:1 roping, 2 for 2:1."""
        return self.roping.ratio

    @property
    def car_radius_m(self) -> float:
        """r/i: the car's travel per radian of the sheave, m (the sheave radius at 1:1)."""
        return self.machine.sheave_radius_m / self.roping.ratio

    @property
    def deflector_inertia_at_rotor_kg_m2(self) -> float:
        """J_d·(r/r_d)²: the deflector's inertia as seen by the rotor (0 without one)."""
        ro = self.roping
        if not ro.has_deflector:
            return 0.0
        return ro.deflector_inertia_kg_m2 * (self.machine.sheave_radius_m
                                             / ro.deflector_radius_m) ** 2

    def check_load(self, load_kg: Any, name: str = "load_kg", max_fraction: float = 1.0
                   ) -> float:
        """Return ``load_kg`` as float, or raise naming the field and the allowed range.

        ``max_fraction`` > 1 admits an overload (EN 81-20's car-loading test: 1.25 times the
        rated load ``car.max_load_kg``).
        """
        hi = self.car.max_load_kg * max_fraction
        expected = (f"expected a load from 0 to {hi:g} kg (car.max_load_kg)" if max_fraction == 1
                    else f"expected a load from 0 to {hi:g} kg ({max_fraction:g} × "
                         "car.max_load_kg)")
        if isinstance(load_kg, bool) or not isinstance(load_kg, (int, float)):
            raise ParameterError(f"{name} = {short_repr(load_kg)}: {expected}")
        try:
            ok = math.isfinite(load_kg) and 0.0 <= load_kg <= hi
        except OverflowError:  # a TOML integer too large for a float
            ok = False
        if not ok:
            raise ParameterError(f"{name} = {short_repr(load_kg)}: {expected}")
        return float(load_kg)

    def case_load(self, name: str) -> float:
        """Load in kg of the named case."""
        if name not in self.cases:
            known = ", ".join(sorted(self.cases))
            raise ParameterError(f"case = {name!r}: expected one of {known}")
        return self.cases[name]

    # -- conversion ---------------------------------------------------------------------
    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Nested dict in the layout of the TOML file (round-trips through :meth:`from_dict`)."""
        out: dict[str, dict[str, Any]] = {}
        for sec in _SECTIONS:
            obj = getattr(self, sec)
            out[sec] = {f.name: list(v) if isinstance(v := getattr(obj, f.name), tuple) else v
                        for f in dataclasses.fields(obj)}
        out["profile"] = {k: getattr(self.profile, k) for k in _PROFILE_KEYS}
        out["cases"] = dict(self.cases)
        out["landings"] = {k: list(getattr(self.landings, k)) for k in _LANDING_KEYS}
        for sec in OPTIONAL_SECTIONS:
            obj = getattr(self, sec)
            if obj is not None:
                out[sec] = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
        for sec in HOISTWAY_SECTIONS:  # written only when not the default (the thesis' files)
            table = {f.name: getattr(getattr(self, sec), f.name)
                     for f in dataclasses.fields(getattr(self, sec))}
            if table != HOISTWAY_DEFAULTS[sec]:
                out[sec] = table
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "dict") -> HoistParams:
        """Build from a nested dict; every key required, unknown keys rejected."""
        if not isinstance(data, dict):
            raise ParameterError(f"{source}: expected a table of sections")
        expected = [*_SECTIONS, "profile", "cases", "landings", *OPTIONAL_SECTIONS,
                    *HOISTWAY_SECTIONS]
        for sec in data:
            if sec not in expected:
                raise ParameterError(
                    f"{source}: unknown section [{sec}]: expected one of {', '.join(expected)}")
        kwargs: dict[str, Any] = {}
        for sec, klass in _SECTIONS.items():
            names = [f.name for f in dataclasses.fields(klass)]
            kwargs[sec] = klass(**_section_values(data, sec, names, source))
        prof = _section_values(data, "profile", list(_PROFILE_KEYS), source)
        try:
            kwargs["profile"] = MotionLimits(**prof)
        except (TypeError, ValueError) as exc:
            # MotionLimits names the field, value and range; add the section.
            raise ParameterError(f"profile.{exc}") from None
        cases = data.get("cases", {})
        if not isinstance(cases, dict) or not cases:
            raise ParameterError(f"{source}: [cases] must name at least one load case")
        kwargs["cases"] = dict(cases)
        kwargs["landings"] = LandingParams(**_section_values(data, "landings",
                                                             list(_LANDING_KEYS), source))
        for sec, klass in OPTIONAL_SECTIONS.items():
            if sec not in data:
                continue
            names = [f.name for f in dataclasses.fields(klass)]
            table = data[sec]
            if isinstance(table, dict):
                table = {**_OPTIONAL_KEYS.get(sec, {}), **table}
            kwargs[sec] = klass(**_section_values({sec: table}, sec, names, source))
        for sec, klass in HOISTWAY_SECTIONS.items():
            if sec not in data:
                continue
            names = [f.name for f in dataclasses.fields(klass)]
            table = data[sec]
            if isinstance(table, dict):
                table = {**HOISTWAY_DEFAULTS[sec], **table}
            kwargs[sec] = klass(**_section_values({sec: table}, sec, names, source))
        return cls(**kwargs, source=source)

    def replace(self, overrides: dict[str, Any] | None = None) -> HoistParams:
        """Copy with dotted-key overrides, e.g. ``{"rope.youngs_modulus_Pa": 1.9e11}``."""
        if not overrides:
            return self
        data = self.to_dict()
        for key, value in overrides.items():
            sec, _, name = str(key).partition(".")
            if sec in HOISTWAY_SECTIONS and sec not in data:
                data[sec] = dict(HOISTWAY_DEFAULTS[sec])
            if sec == "cases" and not name.strip():
                raise ParameterError(f"override {key!r}: expected cases.NAME=KG (a load case "
                                     "name after 'cases.')")
            if sec in OPTIONAL_SECTIONS and sec not in data:
                raise ParameterError(f"override {key!r}: this machine file has no [{sec}] "
                                     "section (add it to the file)")
            if sec not in data or (sec != "cases" and name not in data[sec]):
                raise ParameterError(f"override {key!r}: unknown parameter (expected section.key)")
            data[sec][name] = value
        return HoistParams.from_dict(data, source=f"{self.source} + overrides")


#: Fastest rate (1/s) a machine's equations may have: each value in its plausible range can
#: still combine into a mode no solver resolves in reasonable time (a light stator on stiff,
#: heavily damped pads: c2/J1 = 7e7 1/s took LSODA minutes). The thesis machine's fastest
#: rate is Km/J2 = 1.5e5 1/s; this allows ~70x more.
MAX_RATE_PER_S = 1e7


def time_scales(p: HoistParams) -> dict[str, tuple[float, str]]:
    """Fastest rates of the equations, 1/s, with the fields that set each.

    Natural frequencies sqrt(k/m) and damping rates c/m of the support (vertical, rotation),
    of the ropes at their stiffest (free length L0, against the lighter of car and
    counterweight and the sheave through r²/J2, rope masses left out), and of the drive
    (Km/J2, 1/τ).
    """
    m, rope, car, drive = p.machine, p.rope, p.car, p.drive
    k_rope = rope.axial_stiffness_N / rope.length_beyond_travel_m
    inv_m = 1.0 / min(car.car_mass_kg, car.counterweight_mass_kg) \
        + m.sheave_radius_m ** 2 / m.rotor_inertia_kg_m2
    m1 = m.frame_mass_kg
    return {
        "support vertical frequency sqrt(k1/m1)": (
            math.sqrt(m.support_stiffness_N_per_m / m1),
            "machine.support_stiffness_N_per_m, machine.stator_mass_kg, machine.rotor_mass_kg"),
        "support vertical damping rate c1/m1": (
            m.support_damping_N_s_per_m / m1,
            "machine.support_damping_N_s_per_m, machine.stator_mass_kg, machine.rotor_mass_kg"),
        "support rotation frequency sqrt(k2/J1)": (
            math.sqrt(m.support_rotational_stiffness_N_m_per_rad / m.stator_inertia_kg_m2),
            "machine.support_rotational_stiffness_N_m_per_rad, machine.stator_inertia_kg_m2"),
        "support rotation damping rate c2/J1": (
            m.support_rotational_damping_N_m_s_per_rad / m.stator_inertia_kg_m2,
            "machine.support_rotational_damping_N_m_s_per_rad, machine.stator_inertia_kg_m2"),
        "rope frequency sqrt(EA/L0 · (1/m + r²/J2))": (
            math.sqrt(k_rope * inv_m),
            "rope.youngs_modulus_Pa, rope.count, rope.radius_m, rope.length_beyond_travel_m, "
            "car masses, machine.rotor_inertia_kg_m2"),
        "rope damping rate d·EA/L0 · (1/m + r²/J2)": (
            rope.damping_per_stiffness_s * k_rope * inv_m,
            "rope.damping_per_stiffness_s and the rope stiffness"),
        "drive gain rate Km/J2": (drive.speed_gain_N_m_s / m.rotor_inertia_kg_m2,
                                  "drive.speed_gain_N_m_s, machine.rotor_inertia_kg_m2"),
    }


def check_time_scales(p: HoistParams) -> None:
    """Refuse a machine whose fastest rate exceeds :data:`MAX_RATE_PER_S` (see there)."""
    rates = time_scales(p)
    name = max(rates, key=lambda k: rates[k][0])
    rate, fields = rates[name]
    if rate > MAX_RATE_PER_S:
        raise ParameterError(f"{name} = {rate:.3g} 1/s (from {fields}): expected ≤ "
                             f"{MAX_RATE_PER_S:g} 1/s — each value is plausible, together they "
                             "make a mode too fast to simulate (thesis machine: 1.5e5 1/s)")


def governor_trip_window(rated_speed_m_s: float) -> tuple[float, float]:
    """The governor's tripping speed window for a progressive safety gear, m/s.

    From 1.15·v (at least 115 % of the rated speed) to 1.25·v + 0.25/v, as the project reads
    EN 81-20 5.6.2.2.1 (the same window is quoted for IS 14669, e.g.
    https://infralens.in/code/IS-14669-1999, with v + 0.25/v for other gears).
    """
    v = rated_speed_m_s
    return 1.15 * v, 1.25 * v + 0.25 / v


def buffer_stroke_min_m(rated_speed_m_s: float, g_m_s2: float, terminal_slowdown: bool
                        ) -> float:
    """Least stroke of an energy-dissipation buffer, m (the project's reading of EN 81-20
    5.8.2.2.2): the gravity stopping distance at 115 % of the rated speed, (1.15·v)²/(2·g)
    (0.0674·v² at g = 9.81); with the terminal slowdown monitored, half of it for v ≤ 4 m/s,
    a third above."""
    full = (1.15 * rated_speed_m_s) ** 2 / (2.0 * g_m_s2)
    if not terminal_slowdown:
        return full
    return full / (2.0 if rated_speed_m_s <= 4.0 else 3.0)


def rated_speed(p: HoistParams) -> float:
    """The lift's rated speed, m/s: ``safety_gear.rated_speed_m_s``, else the reference's
    ``profile.speed_max_m_s``."""
    return p.safety_gear.rated_speed_m_s if p.safety_gear is not None \
        else p.profile.speed_max_m_s


def check_safety_chain(p: HoistParams) -> None:
    """Refuse a governor trip speed outside :func:`governor_trip_window` and a hydraulic
    buffer shorter than :func:`buffer_stroke_min_m` (one line naming the field)."""
    sg = p.safety_gear
    v = rated_speed(p)
    if sg is not None:
        lo, hi = governor_trip_window(v)
        for name in ("governor_trip_speed_m_s", "ascending_trip_speed_m_s"):
            x = getattr(sg, name)
            if name == "ascending_trip_speed_m_s" and x == 0.0:
                continue
            if not lo <= x <= hi:
                raise ParameterError(
                    f"safety_gear.{name} = {x!r}: expected {lo:.3g} … {hi:.3g} m/s (EN 81-20 "
                    f"5.6.2.2.1: 1.15·v to 1.25·v + 0.25/v, v = safety_gear.rated_speed_m_s = "
                    f"{v:g})")
    b = p.buffers
    if b is not None and b.type == "hydraulic":
        need = buffer_stroke_min_m(v, p.environment.gravity_m_s2, b.terminal_slowdown)
        for name in ("car_stroke_m", "counterweight_stroke_m"):
            if getattr(b, name) < need * (1.0 - 1e-9):
                how = ("reduced for the monitored terminal slowdown" if b.terminal_slowdown
                       else "no terminal slowdown: buffers.terminal_slowdown = false")
                raise ParameterError(
                    f"buffers.{name} = {getattr(b, name)!r}: expected ≥ {need:.3g} m for a "
                    f"hydraulic buffer at v = {v:g} m/s ({how}; EN 81-20 5.8.2.2.2)")


def bounds_table(skip: tuple[str, ...] = ("traction",)) -> str:
    """The accepted range of every machine-file value as a Markdown table
    (``docs/reliability.md`` holds a copy; a test keeps them equal). ``[traction]`` is left
    out by default: its bounds follow EN 81-50 (:func:`check_groove`). The optional sections
    ``[brake]`` and ``[buffers]`` and the hoistway's (``[roping]``, ``[compensation]``,
    ``[travelling_cable]``) are listed after the required ones."""
    rows = ["| key | unit | required | plausible range |", "|---|---|---|---|"]
    for sec, klass in {**_SECTIONS, **OPTIONAL_SECTIONS, **HOISTWAY_SECTIONS}.items():
        if sec in skip:
            continue
        for f in dataclasses.fields(klass):
            md = f.metadata
            if md.get("boolean"):
                rows.append(f"| `{sec}.{f.name}` | | true or false | |")
                continue
            if sec == "roping" and f.name == "ratio":
                rows.append(f"| `{sec}.{f.name}` | | 1 or 2 | |")
                continue
            if md["choices"]:
                rows.append(f"| `{sec}.{f.name}` | | one of {', '.join(map(str, md['choices']))} "
                            "| |")
                continue
            op = "≥" if md["low_inclusive"] else ">"
            req = f"{op} {md['low']:g}" + (f", ≤ {md['high']:g}" if math.isfinite(md["high"])
                                            else "")
            pl = md["plausible"]
            rng = f"{pl[0]:g} … {pl[1]:g}" if pl else ""
            if md.get("sequence"):
                req = f"list of ≤ {MAX_LIST_LENGTH}, each {req}"
            rows.append(f"| `{sec}.{f.name}` | {md['unit']} | {req} | {rng} |")
    for name, high in _PROFILE_HIGH.items():
        unit = {"jerk_max_m_s3": "m/s^3", "accel_max_m_s2": "m/s^2"}.get(name, "m/s")
        rows.append(f"| `profile.{name}` | {unit} | > 0 | ≤ {high:g} |")
    rows.append(f"| `profile.approach` | | one of {', '.join(APPROACHES)} | |")
    for name, (unit, low, low_inclusive, high) in _APPROACH_BOUNDS.items():
        rows.append(f"| `profile.{name}` | {unit} | {'≥' if low_inclusive else '>'} {low:g}, "
                    f"≤ {high:g} | |")
    rows.append("| `landings.heights_m` | m | [] or from 0, strictly rising, to "
                "`rope.travel_m` | |")
    rows.append("| `landings.names` | | [] or one unique name per landing (letters, digits, "
                "`_-.`) | |")
    rows.append("| `cases.NAME` | kg | 0 … `car.max_load_kg`; NAME of letters, digits, `_-.` | |")
    return "\n".join(rows)


#: Largest machine file read, bytes (the shipped one has ~3.5 kB).
MAX_PARAMS_FILE_BYTES = 1_000_000


def check_case_name(name: Any) -> str:
    """A load case name: letters, digits, ``_``, ``-`` and ``.`` (not empty, no blanks)."""
    text = str(name)
    if not text or not all(c.isalnum() or c in "_-." for c in text) or len(text) > 64:
        raise ParameterError(f"cases.{short_repr(text)}: expected a case name of letters, "
                             "digits, '_', '-' or '.' (1 to 64 characters)")
    return text


def _section_values(data: dict[str, Any], sec: str, names: list[str], source: str) -> dict:
    table = data.get(sec)
    if sec in data and not isinstance(table, dict):
        raise ParameterError(f"{source}: [{sec}] = {short_repr(table)}: expected a table "
                             f"(section) of keys")
    if not isinstance(table, dict):
        raise ParameterError(f"{source}: missing section [{sec}]")
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise ParameterError(
            f"{source}: unknown key {sec}.{unknown[0]}: expected one of {', '.join(names)}")
    missing = [n for n in names if n not in table]
    if missing:
        raise ParameterError(f"{source}: missing key {sec}.{missing[0]}")
    return {n: table[n] for n in names}


#: Machine-file keys added after the first layout of the file, with the values that reproduce
#: what the tool computed before them: the controller blocks and excitations (limits and
#: excitations off; the pi/cascade gains unused by the thesis loop), then the landing approach
#: and the ripple lists (no approach, no extra ripple terms). A file (or a saved run's
#: parameters) that lacks *all* keys of one addition in a section is of the earlier layout and
#: gets them (:func:`with_layout_defaults`); one that lacks only some is refused as usual
#: (a missing key is more likely a typo than an old file).
LAYOUT_ADDITIONS: tuple[dict[str, dict[str, Any]], ...] = (
    {"drive": {"speed_integral_gain_N_m_per_rad": 2e8, "speed_bandwidth_rad_s": 0.0,
               "speed_damping_ratio": 0.7, "position_gain_1_s": 0.5,
               "position_integral_gain_1_s2": 0.0, "torque_limit_N_m": 0.0,
               "torque_rate_limit_N_m_s": 0.0, "torque_ripple_amplitude_N_m": 0.0,
               "torque_ripple_order": 6.0},
     "machine": {"imbalance_mass_kg": 0.0, "imbalance_eccentricity_m": 0.0}},
    {"drive": {"torque_ripple_orders": [], "torque_ripple_amplitudes_N_m": []},
     "profile": {"approach": "none", "creep_speed_m_s": 0.1, "creep_distance_m": 0.05,
                 "approach_jerk_m_s3": 0.5}},
)


def with_layout_defaults(data: Any) -> Any:
    """``data`` (a machine file's tables) with the keys of :data:`LAYOUT_ADDITIONS` filled in
    where a section lacks all keys of one addition, an empty ``[landings]`` table (the two
    terminal landings) and the thesis' ``[traction]`` when it has none. Anything else is
    returned as it is."""
    if not isinstance(data, dict):
        return data
    out = dict(data)
    for added in LAYOUT_ADDITIONS:
        for sec, keys in added.items():
            body = out.get(sec)
            if isinstance(body, dict) and not any(k in body for k in keys):
                out[sec] = {**body, **keys}
    out.setdefault("landings", {"heights_m": [], "names": []})
    if "traction" not in out:
        # The first layout had no [traction] (the slip coupling and the EN 81-50 checks came
        # later): the shipped thesis machine's assumptions, which nothing of that layout read.
        out["traction"] = dict(tomllib.loads(thesis_params_text())["traction"])
    return out


def shipped_machines() -> tuple[str, ...]:
    """Names of the machine files shipped in ``hoisttwin/data`` (without ``.toml``).

    ``thesis_machine`` (the thesis' Tables 1–2) and ``mx_rope_corrected`` (the same machine
    with rope data an engineer would use, docs/virtual_sensors.md §4.5).
    """
    files = resources.files("hoisttwin.data").iterdir()
    return tuple(sorted(f.name[:-5] for f in files if f.name.endswith(".toml")))


def machine_params_text(name: str) -> str:
    """The text of a shipped machine file by name (``thesis_machine``, ``mx_rope_corrected``).

    Raises
    ------
    ParameterError
        For a name that is not shipped.
    """
    stem = name[:-5] if name.endswith(".toml") else name
    if stem not in shipped_machines():
        raise ParameterError(f"machine {name!r}: not a shipped machine file; expected one of "
                             f"{', '.join(shipped_machines())}")
    return resources.files("hoisttwin.data").joinpath(f"{stem}.toml").read_text("utf-8")


def _shipped_name(path: str | Path) -> str | None:
    """``path`` as the name of a shipped machine file, if it is one and no such file exists."""
    text = str(path)
    p = Path(text)
    if p.exists() or p.name != text:  # a real file, or a path with a folder: not a name
        return None
    stem = text[:-5] if text.endswith(".toml") else text
    return stem if stem in shipped_machines() else None


def load_params(path: str | Path) -> HoistParams:
    """Read a parameter file in the layout of the shipped ``thesis_machine.toml``.

    ``path`` may also be the name of a shipped machine file (:func:`shipped_machines`, e.g.
    ``"mx_rope_corrected"``, with or without ``.toml``) when no file of that name exists in
    the current folder.

    Raises
    ------
    ParameterError
        If the file cannot be read or parsed, or a value is missing, unknown or out of range.
    """
    name = _shipped_name(path)
    if name is not None:
        return HoistParams.from_dict(tomllib.loads(machine_params_text(name)),
                                     source=f"shipped machine {name}")
    p = Path(path)
    data = read_toml(p, f"params file {str(p)!r}",
                     hint=f"shipped machines: {', '.join(shipped_machines())}",
                     layout="a machine file in the layout of 'hoisttwin params'")
    return HoistParams.from_dict(with_layout_defaults(data), source=str(p))


def read_toml(p: Path, where: str, *, hint: str, layout: str) -> dict[str, Any]:
    """Read a TOML file of at most :data:`MAX_PARAMS_FILE_BYTES`, one-line errors.

    ``where`` names the file in messages (e.g. ``params file 'x.toml'``), ``hint`` is added to
    a read error (what could be meant instead) and ``layout`` says what was expected.
    """
    from hoisttwin.files import read_input

    # Only a regular file of bounded size: a FIFO would block, /dev/zero never end.
    raw = read_input(p, where, max_bytes=MAX_PARAMS_FILE_BYTES, hint=hint,
                     expected=f"a TOML file ({layout})")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{where}: not UTF-8 text (byte {exc.start}): expected a TOML "
                             "file in UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{where}: not valid TOML ({' '.join(str(exc).split())})") from None
    except RecursionError:
        raise ParameterError(f"{where}: not valid TOML (nested too deeply)") from None


def thesis_params_text() -> str:
    """The shipped machine file of the thesis machine as text (``hoisttwin params`` prints it)."""
    return resources.files("hoisttwin.data").joinpath(THESIS_PARAMS_FILE).read_text("utf-8")


def thesis_params() -> HoistParams:
    """The machine of Sokka (2018), Tables 1–2, from the shipped data file."""
    return HoistParams.from_dict(tomllib.loads(thesis_params_text()), source="thesis default")
