"""Ropes and the rope–sheave coupling: the one place rope numbers are derived.

Thesis Section 2.2 and docs/model.md §1–2. With the car at position q4 (m, up positive, 0 at the
top landing), the free rope lengths are

    L_car = L0 − q4,            L_cw = L0 + L_tot + q4,

each side has stiffness k = E·A/L, damping c = d·k (d = 1e-4 s) and a rope mass ρ·A·L that is
lumped on the car / counterweight. With i:1 roping (``[roping] ratio``, i = 1 in the thesis)
each side's rope is i falls of that length: k = E·A/(i·L), mass i·ρA·L, and the car's and
counterweight's travel enters the elongations i times (docs/hoistway.md). The coupling of
the ropes to the sheave gives the rope elongations; without slip (the thesis: enough friction
that the rope never slides)

    e_car = q1 + r·q3 − i·q4,   e_cw = q1 − r·q3 + i·q5,

and with slip (:class:`SlipCoupling`) the rope's displacement s relative to the sheave rim
(+ when the car side moves down relative to the sheave) enters both:
e_car = q1 + r·q3 − s − i·q4, e_cw = q1 − r·q3 + s + i·q5.

The ropes are tension-only (:func:`rope_tension`): T = k·e + c·ė while taut, never a push.

Both backends (analytic and MuJoCo) take every rope number from :class:`RopeModel` and the
coupling from :data:`COUPLINGS`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np

from hoisttwin.constants import JOINTS, SLIP_JOINT
from hoisttwin.params import HoistParams
from hoisttwin.plant.core.laws import (
    TIE_DOWN_STOP_OMEGA_RAD_S,
    TIE_DOWN_STOP_ZETA,
    capstan_low,
    capstan_mode_after,
    capstan_switching,
    rope_state,
    tension,
)
from hoisttwin.plant.traction import Capstan

__all__ = ["RopeModel", "RopeState", "RopeProperties", "rope_tension", "tie_down_stiffness",
           "tie_down_reference_m", "TensionSheave", "tension_sheave_law", "Coupling",
           "NoSlipCoupling", "SlipCoupling", "COUPLINGS", "make_coupling"]


#: The MuJoCo body of the slip joint (installed only by :class:`SlipCoupling`).
SLIP_BODY = "rope_arc"
#: Lower end of the tendon springs' dead band: no rope is ever this much slack, m.
_SLACK_LENGTH_M = 1e6
_SLIDE = 2  # mujoco.mjtJoint.mjJNT_SLIDE; a literal keeps this module free of the mujoco import


@dataclass(frozen=True)
class RopeProperties:
    """Rope quantities at one or many car positions (arrays broadcast like the input)."""

    length_car_m: np.ndarray
    length_cw_m: np.ndarray
    stiffness_car_N_per_m: np.ndarray
    stiffness_cw_N_per_m: np.ndarray
    damping_car_N_s_per_m: np.ndarray
    damping_cw_N_s_per_m: np.ndarray
    rope_mass_car_kg: np.ndarray
    rope_mass_cw_kg: np.ndarray


class RopeState(NamedTuple):
    """Rope numbers at one car position (the integrators' fast scalar path).

    Attributes
    ----------
    stiffness_car_N_per_m, stiffness_cw_N_per_m : float
        k3 = E·A/L_car, k4 = E·A/L_cw.
    damping_car_N_s_per_m, damping_cw_N_s_per_m : float
        c3 = d·k3, c4 = d·k4.
    mass_car_side_kg, mass_cw_side_kg : float
        m2 (car + load + car-side rope) and m3 (counterweight + its rope).
    """

    stiffness_car_N_per_m: float
    stiffness_cw_N_per_m: float
    damping_car_N_s_per_m: float
    damping_cw_N_s_per_m: float
    mass_car_side_kg: float
    mass_cw_side_kg: float


#: :func:`~hoisttwin.plant.core.laws.tension` over arrays (the same law per element).
_tension_array = np.vectorize(tension, otypes=[float])


def rope_tension(stiffness: Any, damping: Any, elongation: Any, rate: Any) -> Any:
    """Tension-only rope: ``k·e + c·ė`` while taut (e > 0), else 0 (N; vectorised).

    The law :func:`hoisttwin.plant.core.laws.tension` applied element by element. A slack
    rope (e ≤ 0) carries nothing and its damping acts only while taut. (In the instant a
    rope goes slack its damping term may be slightly negative: with c = 1e-4·k that needs
    ė < −1e4·e.)
    """
    return _tension_array(stiffness, damping, elongation, rate)


class RopeModel:
    """Position-dependent rope stiffness, damping and lumped masses.

    Parameters
    ----------
    params : HoistParams
        Machine parameters.
    load_kg : float
        Load in the car, kg.
    """

    def __init__(self, params: HoistParams, load_kg: float) -> None:
        rope = params.rope
        self.EA_N = rope.axial_stiffness_N
        self.rho_A_kg_m = rope.mass_per_length_kg_m
        self.damping_per_stiffness_s = rope.damping_per_stiffness_s
        self.L0_m = rope.length_beyond_travel_m
        self.travel_m = rope.travel_m
        #: Roping ratio i: each side's rope is i falls of the lengths of :meth:`lengths`.
        self.ratio = params.roping.ratio
        comp, cable = params.compensation, params.travelling_cable
        #: Mass per metre that hangs below the car / the counterweight and grows as they rise:
        #: the compensation ropes (both) and half the travelling cable's loop (the car), kg/m.
        self.hang_car_kg_m = comp.mass_per_length_kg_m + 0.5 * cable.mass_per_length_kg_m
        self.hang_cw_kg_m = comp.mass_per_length_kg_m
        below = comp.mass_per_length_kg_m * comp.hang_below_m + 0.5 * comp.tension_sheave_mass_kg
        # Masses that do not depend on the car position, with what hangs below car and
        # counterweight at their lowest (car at the bottom / top landing); the rope masses
        # and the hanging parts' growth are added to them by rope_state.
        self.car_side_fixed_kg = (params.car.car_mass_kg + load_kg + below
                                  + cable.mass_per_length_kg_m * cable.loop_below_car_m)
        self.cw_side_fixed_kg = params.car.counterweight_mass_kg + below

    def lengths(self, q4: float) -> tuple[float, float]:
        """Free length of one rope fall (car side, counterweight side) in m at car position
        ``q4`` m (each side has :attr:`ratio` falls)."""
        return self.L0_m - q4, self.L0_m + self.travel_m + q4

    def _state(self, q4: Any) -> tuple[Any, ...]:
        return rope_state(q4, self.L0_m, self.travel_m, self.EA_N, self.damping_per_stiffness_s,
                          self.rho_A_kg_m, self.car_side_fixed_kg, self.cw_side_fixed_kg,
                          float(self.ratio), self.hang_car_kg_m, self.hang_cw_kg_m)

    def at(self, q4: float) -> RopeState:
        """Fast scalar path for integrators: the :class:`RopeState` at car position q4 (m).

        Unpacks as ``(k_car, k_cw, c_car, c_cw, m2, m3)``: k in N/m, c in N·s/m, m2/m3 the
        total car-side / counterweight-side masses in kg.
        """
        return RopeState(*self._state(q4))

    def properties(self, q4: np.ndarray | float) -> RopeProperties:
        """All rope quantities at car position(s) ``q4`` in m (vectorised): the free length
        of one fall, each side's stiffness and damping and the rope mass on each side."""
        q4 = np.asarray(q4, dtype=float)
        L_car, L_cw = self.lengths(q4)
        k_car, k_cw, c_car, c_cw, _m2, _m3 = self._state(q4)
        i = self.ratio
        return RopeProperties(
            length_car_m=L_car, length_cw_m=L_cw,
            stiffness_car_N_per_m=k_car, stiffness_cw_N_per_m=k_cw,
            damping_car_N_s_per_m=c_car, damping_cw_N_s_per_m=c_cw,
            rope_mass_car_kg=self.rho_A_kg_m * i * L_car,
            rope_mass_cw_kg=self.rho_A_kg_m * i * L_cw)

    def side_masses(self, q4: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Total masses m2 (car + load + car-side rope + what hangs below) and m3
        (counterweight + its rope + what hangs below) in kg."""
        k = self._state(np.asarray(q4, dtype=float))
        return k[4], k[5]


def tie_down_stiffness(params: HoistParams) -> tuple[float, float] | None:
    """(k, c) of the compensation loop held by the tie-down, N/m and N·s/m: its E·A over the
    loop's length 2·``hang_below_m`` + L_tot (the same at every car position: what the car
    side loses the counterweight side gains), damping c = d·k with the hoist ropes' d.
    None without a tie-down, and with the moving sheave, whose tie-down is a stop on the
    sheave (:func:`tension_sheave_law`; docs/hoistway.md §3)."""
    comp = params.compensation
    if not comp.tie_down or comp.moving_sheave:  # a moving sheave has its own stop
        return None
    k = comp.axial_stiffness_N / (2.0 * comp.hang_below_m + params.rope.travel_m)
    return k, params.rope.damping_per_stiffness_s * k


def tie_down_reference_m(params: HoistParams, q4_start: float, q5_start: float) -> float:
    """e0 of :func:`~hoisttwin.plant.core.laws.tie_down_tension`: the loop's q4 − q5 at the
    start (at rest: the sheave free) plus twice the tie-down's clearance, m."""
    return q4_start - q5_start + 2.0 * params.compensation.tie_down_clearance_m


class TensionSheave(NamedTuple):
    """The moving tension sheave's law (docs/hoistway.md §3a): the numbers of
    :func:`~hoisttwin.plant.core.laws.tension_sheave_forces` that do not depend on the run's
    start, and the sheave's rest position.

    ``mass_kg``: the sheave with its frame and weight; ``stiffness_N_m``, ``damping_N_s_m``:
    the loop's k = E·A/(2h + L_tot) and c = d·k (the hoist ropes' d); ``stop_stiffness_N_m``,
    ``stop_damping_N_s_m``: the tie-down's stop (0 without a tie-down); ``clearance_m``:
    how far the sheave rises from rest before the stop holds it; ``rest_m``: y at rest on
    the loop, −m·g/(4k) (each fall carries m·g/2 and stretches the loop by 2·y).
    """

    mass_kg: float
    stiffness_N_m: float
    damping_N_s_m: float
    stop_stiffness_N_m: float
    stop_damping_N_s_m: float
    clearance_m: float
    rest_m: float


def tension_sheave_law(params: HoistParams) -> TensionSheave | None:
    """The :class:`TensionSheave` of a machine with ``sheave_model = "moving"``, else None."""
    comp = params.compensation
    if not comp.moving_sheave:
        return None
    m = comp.tension_sheave_mass_kg
    k = comp.axial_stiffness_N / (2.0 * comp.hang_below_m + params.rope.travel_m)
    w = TIE_DOWN_STOP_OMEGA_RAD_S
    ks, cs = (m * w * w, 2.0 * TIE_DOWN_STOP_ZETA * m * w) if comp.tie_down else (0.0, 0.0)
    return TensionSheave(m, k, params.rope.damping_per_stiffness_s * k, ks, cs,
                         comp.tie_down_clearance_m,
                         -m * params.environment.gravity_m_s2 / (4.0 * k))


class Coupling(Protocol):
    """What a rope–sheave coupling provides (the contract both backends rely on).

    A coupling maps the generalised coordinates to the two rope elongations and, in the MuJoCo
    twin, installs the elements that realise that map. Coordinates are the thesis' q1..q5
    plus the slip s (m; identically 0 for a coupling without slip), in this order.

    Attributes
    ----------
    name : str
        Registry name (``--coupling NAME``).
    has_slip : bool
        Whether the coupling has the slip degree of freedom s.
    coefficients : ndarray, shape (2, 6)
        ``e = coefficients @ (q1, q2, q3, q4, q5, s)``: car side, counterweight side.
    tendon_names : tuple[str, str]
        MuJoCo tendons (car side, counterweight side) whose length is the elongation.

    Methods
    -------
    install(spec)
        Add the tendons (and a slip joint, if any) to a ``mujoco.MjSpec`` of hoist.xml.
    elongations(q)
        Rope elongations (car, cw) in m for coordinates of shape (..., 6).
    """

    name: str
    has_slip: bool
    coefficients: np.ndarray
    tendon_names: tuple[str, str]

    def install(self, spec: Any) -> None: ...  # noqa: D102

    def elongations(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...  # noqa: D102


class NoSlipCoupling:
    """Rope–sheave coupling without slip: the rope moves with the sheave rim.

    Elongation of each rope side as a linear map of the generalised coordinates
    (q1 stator vertical, q2 stator rotation, q3 rotor angle, q4 car, q5 counterweight, s slip):
    ``e = coefficients @ q``. The same coefficients define the MuJoCo fixed tendons.
    """

    name = "noslip"
    has_slip = False
    #: Names of the MuJoCo elements this coupling installs (car side, counterweight side).
    tendon_names = ("rope_car", "rope_cw")
    #: Joint names of q1..q5 (and the slip joint) in models/hoist.xml.
    joint_names = (*JOINTS, SLIP_JOINT)

    @classmethod
    def from_params(cls, params: HoistParams) -> NoSlipCoupling:
        """The coupling for a machine (its sheave radius and roping ratio)."""
        return cls(params.machine.sheave_radius_m, params.roping.ratio)

    def __init__(self, sheave_radius_m: float, ratio: int = 1) -> None:
        r, i = sheave_radius_m, float(ratio)
        #: Roping ratio: the car's and counterweight's travel changes i falls.
        self.ratio = ratio
        #: Rows: car-side rope, counterweight-side rope; columns q1..q5, s.
        self.coefficients = np.array([[1.0, 0.0, r, -i, 0.0, -1.0],
                                      [1.0, 0.0, -r, 0.0, i, 1.0]])
        if not self.has_slip:
            self.coefficients[:, 5] = 0.0

    def install(self, spec: Any) -> None:
        """Add the two rope tendons to a ``mujoco.MjSpec`` of ``models/hoist.xml``.

        Each is a fixed tendon whose length is the elongation (``coefficients @ q``). Its
        spring has a dead band below zero length (``springlength = [−∞, 0]``), so it pulls
        with k·e when stretched and carries nothing when slack: a tension-only rope. Stiffness
        and damping are set per step by the runner (damping 0 while slack).
        """
        for name, row in zip(self.tendon_names, self.coefficients, strict=True):
            tendon = spec.add_tendon(name=name)
            tendon.springlength = [-_SLACK_LENGTH_M, 0.0]
            for joint, coef in zip(self.joint_names, row, strict=True):
                if coef != 0.0:
                    tendon.wrap_joint(joint, float(coef))

    def elongations(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rope elongations (car side, counterweight side) in m; ``q`` has shape (..., 6)
        (or (..., 5) without the slip column)."""
        q = np.asarray(q)
        e = q @ self.coefficients[:, :q.shape[-1]].T
        return e[..., 0], e[..., 1]


class SlipCoupling(NoSlipCoupling):
    """Rope–sheave coupling with slip: the capstan (Euler–Eytelwein) law at the sheave.

    One more degree of freedom, the rope's displacement s relative to the sheave rim (m; +
    when the car side moves down relative to the sheave). Its equation of motion is

        m_arc·s̈ = T_car − T_cw + F,

    with m_arc = ρ·A·α·r the rope on the sheave arc and F the friction the groove exerts on
    the rope, Coulomb friction with the capstan limits (exact stick/slip, no regularisation):

    * **stick** (ṡ = 0): F = T_cw − T_car, whatever holds the rope, as long as
      |T_cw − T_car| ≤ F_s = T_low·(e^(f·α) − 1) — i.e. T_high/T_low ≤ e^(f·α);
    * **slide** in direction σ = sign(ṡ): F = −σ·F_k, F_k = T_low·(e^(f_k·α) − 1) with the
      kinetic friction factor f_k = f·``kinetic_friction_ratio``;
    * the rope starts to slide when the needed friction exceeds F_s (σ = sign(T_car − T_cw))
      and sticks again when ṡ returns to zero with the needed friction within F_s.

    Both backends run this same hybrid law (:meth:`mode_after`): the analytic model with
    events located by its solver, the MuJoCo twin by holding or releasing the slip joint in
    its per-step callback.

    The arc's inertia acts on s only: its kinetic energy ½·m_arc·(r·q̇3 − ṡ)² is taken as
    ½·m_arc·ṡ², exact while the sheave stands still, and the rope-on-arc inertia riding with
    the sheave (m_arc·r² = 0.31 kg·m², 0.5 % of J2 for the thesis machine) is left out as the
    thesis lumps all rope mass at the rope ends. docs/slip.md derives this and its sources.
    """

    name = "slip"
    has_slip = True
    #: Mode values: sticking, sliding with ṡ > 0 (car side down), sliding with ṡ < 0.
    STICK, SLIDE_POS, SLIDE_NEG = 0, 1, -1

    def __init__(self, sheave_radius_m: float, capstan: Capstan, arc_mass_kg: float,
                 ratio: int = 1) -> None:
        super().__init__(sheave_radius_m, ratio)
        self.capstan = capstan
        #: Inertia of the slip coordinate, kg (the rope on the wrap arc).
        self.slip_inertia_kg = arc_mass_kg
        # Hot-path constants (the friction functions run ~1e5 times per run).
        self.static_gain = capstan.static_ratio - 1.0
        self.kinetic_gain = capstan.kinetic_ratio - 1.0

    @classmethod
    def from_params(cls, params: HoistParams) -> SlipCoupling:
        """The capstan law of the machine's ``[traction]``; the slip coordinate's inertia is
        the rope on the wrap arc, ρA·α·r."""
        r = params.machine.sheave_radius_m
        capstan = Capstan.from_params(params.traction)
        return cls(r, capstan, params.rope.mass_per_length_kg_m * capstan.wrap_angle_rad * r,
                   params.roping.ratio)

    def install(self, spec: Any) -> None:
        """Add the slip joint (a slide joint on a body of mass m_arc, free of gravity) and the
        two rope tendons, which now include it."""
        body = spec.worldbody.add_body(name=SLIP_BODY)
        body.mass = self.slip_inertia_kg
        body.inertia = [1.0, 1.0, 1.0]  # rotational inertia of a body that cannot rotate
        body.explicitinertial = True
        body.gravcomp = 1.0  # the rope on the arc is carried by the sheave, not free to fall
        body.add_joint(name=SLIP_JOINT, type=_SLIDE, axis=[1.0, 0.0, 0.0])
        super().install(spec)

    def limits(self, t_car: float, t_cw: float) -> tuple[float, float]:
        """(static, kinetic) friction limits F_s, F_k in N; 0 when a side is slack."""
        low = capstan_low(t_car, t_cw)
        return low * self.static_gain, low * self.kinetic_gain

    def friction_force(self, mode: int, t_car: float, t_cw: float) -> float:
        """Friction force on the rope along +s in ``mode``, N (stick: what holds the rope)."""
        if mode == self.STICK:
            return t_cw - t_car
        return -mode * capstan_low(t_car, t_cw) * self.kinetic_gain

    def mode_after(self, t_car: float, t_cw: float) -> int:
        """The mode to continue in at a switching instant (ṡ = 0): stick if the static
        limit holds the tension difference, else slide towards the heavier side."""
        return capstan_mode_after(t_car, t_cw, self.static_gain)

    def switching(self, mode: int, t_car: float, t_cw: float, slip_speed: float) -> float:
        """> 0 where ``mode`` must end (:func:`~hoisttwin.plant.core.laws.capstan_switching`)."""
        return capstan_switching(mode, t_car, t_cw, slip_speed, self.static_gain)

    def friction_array(self, slip_speed: np.ndarray, t_car: np.ndarray, t_cw: np.ndarray,
                       sliding: np.ndarray) -> np.ndarray:
        """Friction force (N) at output samples: the holding force while sticking, the
        kinetic force against the slip while sliding (``sliding``: boolean per sample)."""
        low = np.maximum(np.minimum(t_car, t_cw), 0.0)
        kinetic = -np.sign(slip_speed) * low * self.kinetic_gain
        return np.where(sliding, kinetic, t_cw - t_car)

    def limit_ratio(self, sliding: np.ndarray) -> np.ndarray:
        """e^(f·α) in force: static while sticking, kinetic while sliding."""
        return np.where(sliding, self.capstan.kinetic_ratio, self.capstan.static_ratio)


#: Couplings by name (``Scenario.coupling``, ``--coupling``); each class builds itself for a
#: machine with ``from_params``.
COUPLINGS: dict[str, type[NoSlipCoupling]] = {"noslip": NoSlipCoupling, "slip": SlipCoupling}


def make_coupling(name: str, params: HoistParams) -> NoSlipCoupling:
    """The coupling ``name`` of :data:`COUPLINGS` for a machine.

    Parameters
    ----------
    name : {"noslip", "slip"}
        Registry name.
    params : HoistParams
        Machine parameters (sheave radius; for slip the ``[traction]`` section and the rope
        mass per length).
    """
    if name not in COUPLINGS:
        raise ValueError(f"coupling = {name!r}: expected one of {', '.join(COUPLINGS)}")
    return COUPLINGS[name].from_params(params)
