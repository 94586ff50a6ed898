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

__all__ = [
    "ParameterError",
    "EnvironmentParams",
    "RopeParams",
    "MachineParams",
    "CarParams",
    "DriveParams",
    "TractionParams",
    "GROOVES",
    "HoistParams",
    "thesis_params",
    "load_params",
    "THESIS_PARAMS_FILE",
    "thesis_params_text",
]

#: The shipped parameter file (thesis machine).
THESIS_PARAMS_FILE = "thesis_machine.toml"


class ParameterError(ValueError):
    """A user-supplied value is invalid; the message names the field, value and range."""


def _spec(unit: str, doc: str, low: float = 0.0, low_inclusive: bool = False,
          high: float = math.inf, choices: tuple[str, ...] = ()) -> Any:
    """Field metadata: unit, one-line doc and the bounds (or text choices) the validator uses."""
    return field(metadata={"unit": unit, "doc": doc, "low": low, "low_inclusive": low_inclusive,
                           "high": high, "choices": choices})


class _Validated:
    """Mixin: validate every float field against the bound in its metadata."""

    _section: str = ""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            name = f"{self._section}.{f.name}" if self._section else f.name
            if f.metadata["choices"]:
                if value not in f.metadata["choices"]:
                    raise ParameterError(f"{name} = {value!r}: expected one of "
                                         f"{', '.join(f.metadata['choices'])}")
                continue
            _check_number(name, value, f.metadata["unit"], f.metadata["low"],
                          f.metadata["low_inclusive"], f.metadata["high"])


def _check_number(name: str, value: Any, unit: str, low: float, low_inclusive: bool,
                  high: float = math.inf) -> None:
    op = "≥" if low_inclusive else ">"
    upper = f" and ≤ {high:g}" if math.isfinite(high) else ""
    expected = f"expected a finite number {op} {low:g}{upper} {unit}".rstrip()
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{name} = {value!r}: {expected}")
    if not math.isfinite(value) or value < low or (value == low and not low_inclusive) \
            or value > high:
        raise ParameterError(f"{name} = {value!r}: {expected}")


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

    Raises
    ------
    ValueError
        If a limit is not finite or not strictly positive; the message names the field,
        its value and the expected range.
    """

    jerk_max_m_s3: float = 1.84
    accel_max_m_s2: float = 1.0
    speed_max_m_s: float = 6.0

    def __post_init__(self) -> None:
        """Validate the limits."""
        for name, unit in (
            ("jerk_max_m_s3", "m/s^3"),
            ("accel_max_m_s2", "m/s^2"),
            ("speed_max_m_s", "m/s"),
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} = {value!r}: expected a finite value > 0 {unit}")


@dataclass(frozen=True)
class EnvironmentParams(_Validated):
    """Environment."""

    _section = "environment"
    gravity_m_s2: float = _spec("m/s^2", "gravitational acceleration g")


@dataclass(frozen=True)
class RopeParams(_Validated):
    """Hoisting ropes (1:1 roping). Stiffness k = E·A/L, damping c = d·k, mass ρ·A·L."""

    _section = "rope"
    count: int = _spec("", "number of parallel ropes")
    radius_m: float = _spec("m", "radius of one rope")
    density_kg_m3: float = _spec("kg/m^3", "rope density ρ")
    youngs_modulus_Pa: float = _spec("Pa", "Young's modulus E")
    damping_per_stiffness_s: float = _spec("s", "rope damping c = d·k", 0.0, True)
    length_beyond_travel_m: float = _spec("m", "L0: car-side rope length with the car at the top")
    travel_m: float = _spec("m", "L_tot: total movement length of the car")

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
    stator_mass_kg: float = _spec("kg", "stator/frame mass (moves with q1)")
    rotor_mass_kg: float = _spec("kg", "rotor/sheave mass (moves with q1)")
    stator_inertia_kg_m2: float = _spec("kg·m^2", "J1: stator/frame moment of inertia")
    rotor_inertia_kg_m2: float = _spec("kg·m^2", "J2: rotor/sheave moment of inertia")
    sheave_radius_m: float = _spec("m", "r: traction sheave radius")
    support_stiffness_N_per_m: float = _spec("N/m", "k1: vertical support stiffness")
    support_damping_N_s_per_m: float = _spec("N·s/m", "c1: vertical support damping", 0.0, True)
    support_rotational_stiffness_N_m_per_rad: float = _spec("N·m/rad", "k2: support torsion")
    support_rotational_damping_N_m_s_per_rad: float = _spec(
        "N·m·s/rad", "c2: support torsional damping", 0.0, True)

    @property
    def frame_mass_kg(self) -> float:
        """m1 = stator + rotor mass in kg (Table 1: 1750 + 604 = 2354)."""
        return self.stator_mass_kg + self.rotor_mass_kg


@dataclass(frozen=True)
class CarParams(_Validated):
    """Car and counterweight (rope masses excluded; they are added from the car position)."""

    _section = "car"
    car_mass_kg: float = _spec("kg", "m_c: empty car mass")
    counterweight_mass_kg: float = _spec("kg", "m_cw: counterweight mass")
    max_load_kg: float = _spec("kg", "largest load this machine file allows", 0.0, True)


@dataclass(frozen=True)
class DriveParams(_Validated):
    """Speed loop, thesis eq. (13): dM/dt = (Km·(ω_ref − ω) − M)/τ."""

    _section = "drive"
    speed_gain_N_m_s: float = _spec("N·m·s", "Km: motor-specific speed gain")
    time_constant_s: float = _spec("s", "τ: motor time constant")


#: Groove shapes of the traction sheave (formulas in :mod:`hoisttwin.plant.traction`).
GROOVES = ("semicircular", "v")


@dataclass(frozen=True)
class TractionParams(_Validated):
    """Rope–groove friction at the traction sheave: one source for the traction sensor and the
    slip coupling (capstan law T_high/T_low ≤ e^(f·α), f from μ and the groove shape)."""

    _section = "traction"
    friction_coefficient: float = _spec("", "μ: rope–groove friction coefficient", 0.0, False,
                                        2.0)
    groove: str = _spec("", "groove shape", choices=GROOVES)
    undercut_angle_deg: float = _spec("deg", "β: undercut angle of a semicircular groove (0: "
                                      "none)", 0.0, True, 106.0)
    groove_angle_deg: float = _spec("deg", "γ: groove angle", 0.0, False, 180.0)
    wrap_angle_deg: float = _spec("deg", "α: angle of wrap of the ropes on the sheave", 0.0,
                                  False, 720.0)
    kinetic_friction_ratio: float = _spec("", "μ_kinetic/μ while the ropes slide", 0.0, False,
                                          1.0)
    slip_regularisation_speed_m_s: float = _spec(
        "m/s", "slip speed below which friction is viscous (regularised Coulomb law)", 0.0,
        False, 1e-2)


_SECTIONS: dict[str, type] = {
    "environment": EnvironmentParams,
    "rope": RopeParams,
    "machine": MachineParams,
    "car": CarParams,
    "drive": DriveParams,
    "traction": TractionParams,
}
_PROFILE_KEYS = ("jerk_max_m_s3", "accel_max_m_s2", "speed_max_m_s")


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
        Reference-trajectory limits (Table 2).
    cases : dict[str, float]
        Named load cases, load in kg.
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
    source: str = "thesis default"

    def __post_init__(self) -> None:
        for name, load in self.cases.items():
            self.check_load(load, f"cases.{name}")

    def check_load(self, load_kg: Any, name: str = "load_kg") -> float:
        """Return ``load_kg`` as float, or raise naming the field and the allowed range."""
        hi = self.car.max_load_kg
        expected = f"expected a load from 0 to {hi:g} kg (car.max_load_kg)"
        if isinstance(load_kg, bool) or not isinstance(load_kg, (int, float)):
            raise ParameterError(f"{name} = {load_kg!r}: {expected}")
        if not math.isfinite(load_kg) or not 0.0 <= load_kg <= hi:
            raise ParameterError(f"{name} = {load_kg!r}: {expected}")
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
            out[sec] = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
        out["profile"] = {k: getattr(self.profile, k) for k in _PROFILE_KEYS}
        out["cases"] = dict(self.cases)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "dict") -> HoistParams:
        """Build from a nested dict; every key required, unknown keys rejected."""
        if not isinstance(data, dict):
            raise ParameterError(f"{source}: expected a table of sections")
        expected = [*_SECTIONS, "profile", "cases"]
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
        return cls(**kwargs, source=source)

    def replace(self, overrides: dict[str, Any] | None = None) -> HoistParams:
        """Copy with dotted-key overrides, e.g. ``{"rope.youngs_modulus_Pa": 1.9e11}``."""
        if not overrides:
            return self
        data = self.to_dict()
        for key, value in overrides.items():
            sec, _, name = key.partition(".")
            if sec not in data or (sec != "cases" and name not in data[sec]):
                raise ParameterError(f"override {key!r}: unknown parameter (expected section.key)")
            data[sec][name] = value
        return HoistParams.from_dict(data, source=f"{self.source} + overrides")


def _section_values(data: dict[str, Any], sec: str, names: list[str], source: str) -> dict:
    table = data.get(sec)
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


def load_params(path: str | Path) -> HoistParams:
    """Read a parameter file in the layout of the shipped ``thesis_machine.toml``.

    Raises
    ------
    ParameterError
        If the file cannot be read or parsed, or a value is missing, unknown or out of range.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"params file {str(p)!r}: cannot read ({exc.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"params file {str(p)!r}: not valid TOML ({exc})") from None
    return HoistParams.from_dict(data, source=str(p))


def thesis_params_text() -> str:
    """The shipped machine file of the thesis machine as text (``hoisttwin params`` prints it)."""
    return resources.files("hoisttwin.data").joinpath(THESIS_PARAMS_FILE).read_text("utf-8")


def thesis_params() -> HoistParams:
    """The machine of Sokka (2018), Tables 1–2, from the shipped data file."""
    return HoistParams.from_dict(tomllib.loads(thesis_params_text()), source="thesis default")
