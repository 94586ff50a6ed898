"""Distributed ropes in the MuJoCo twin: each rope as N point masses on spring–damper links.

The thesis lumps each rope's whole mass at its lower end (docs/model.md §2). That overstates
the static stretch — the rope's self-weight stretches it by ρ·g·L²/(2E) per unit area, half
what the same mass hung at the end does — and lowers the rope frequencies. Here each free
rope is N links; docs/ropes.md derives the model and gives the validation.

**Discretisation (a moving mesh).** The free rope of the car side (length L_car = L0 − q4) and
of the counterweight side (L_cw = L0 + L_tot + q4) are each cut into N links of equal length
ℓ = L/N that follow the car position, as the rope pays out over the sheave. Link stiffness
N·E·A/L and damping d·N·E·A/L (the thesis' c = 1e-4·k, stiffness-proportional, so every mode
keeps ζ = d·ω/2), tension-only. Mass is lumped consistently: ρ·A·ℓ on each of the N − 1
interior nodes, ρ·A·ℓ/2 on the end body (car or counterweight), ρ·A·ℓ/2 at the sheave.
Each link's tension in equilibrium is then exactly the continuous rope's tension at its
midpoint, and the total static stretch is exactly (M·g·L + ρ·A·g·L²/2)/(E·A) for every N.

**Coordinates.** The nodes hang from the end body as a nested chain, so that each rope is
one kinematic tree with its car (or counterweight): node N−1 is a child of the end body,
node N−2 a child of node N−1, …, node 1 the top. Node j's slide joint
(``rope_car_node{j}``, ``rope_cw_node{j}``) measures the elongation of the link below it,
u_j = e_{j+1}; its absolute displacement is the end body's plus the elongations below
(car side up +: w_j = q4 + Σ_{k≥j} u_k; counterweight side down +: w_j = q5 − Σ_{k≥j} u_k).
The links are fixed tendons (``rope_car_link{i}``, ``rope_cw_link{i}``, i = 1…N from the
sheave down): e_i = u_{i−1} for i ≥ 2, and the top link closes the loop,
e_1 = q1 + r·q3 − q4 − Σu (car) and e_1 = q1 − r·q3 + q5 − Σu (counterweight), so that the
links sum to the lumped elongations of docs/model.md §1. With N = 1 the links are the
thesis' ropes (but half the rope mass rides on the sheave). Node mass, link stiffness and
damping are written every step, as the lumped twin writes its rope numbers
(``models/README.md``). The transport of rope material through the mesh (the convective
terms of a rope paying out) is left out, as in the thesis' m·q̈ form; the energy
bookkeeping counts the parametric power ½·ṁ·v² + ½·k̇·e² of every node and link, as
docs/model.md §12.

**The rope at the sheave.** The top half-segments ρ·A·ℓ/2 of both ropes move with the rim:
their weight is applied to q1 and q3 (``qfrc_applied``), their mass is added to the sheave
body (q1 inertia, and r²·m to J2); the q1–q3 cross term r·(m_car − m_cw)/2 of their kinetic
energy is left out (≤ 0.3 kg·m of a 2354 kg frame for N = 20).

**Integrator.** The links are stiff: a 0.25 m link of the thesis rope (N = 20, L = 5 m)
vibrates at up to 2·c/ℓ = 4e4 rad/s, where the thesis' damping c = 1e-4·k makes it
overdamped (ζ ≈ 2). Explicit damping of such a mode needs h < 2/(d·ω²) ≈ 1.2e-5 s, so the
twin integrates with MuJoCo's ``implicitfast`` (semi-implicit Euler, velocity forces
implicit): stable for every link mode while h < 2·d (:func:`segment_step_limit`). MuJoCo's
implicit step keeps the damping coupling only between degrees of freedom of one kinematic
tree — between separate trees it keeps the diagonal and drops the coupling, which with
every node a tree of its own made the implicit step act as ~5× the node mass and put the
car-rope mode 7 % low at h = 1.25e-4 s (measured). Hence the nested chain: every link but
the top one lies inside its rope's tree and is integrated exactly; only the top link couples
the rope to the machine, and the coupling the step drops there is restored per step
(:func:`hoisttwin.plant.core.mujoco_step._top_coupling`; docs/segmented_twin.md). The
speed-loop limit (:func:`~hoisttwin.plant.mujoco_twin.speed_loop_step_limit`) holds as for
the lumped twin.

**The hoistway** (docs/hoistway_chain.md §5). With i:1 roping the chain is the bundle of
the i falls in rope coordinates u = i·w. The node joints stay vertical displacements w and
every tendon coefficient of the end joint and the node joints is i (:func:`_add_chain`), so
that a node body's mass i·ρA·L/N is its inertia and its weight alike, as MuJoCo's body mass
is; link stiffness N·E·A/(i·L). Only the rim half-nodes move in u: inertia ρA·L/(2·i·N) on
the sheave, weight ρA·g·L/(2N) applied. The end bodies carry what hangs below them
(compensation, travelling cable), the tie-down pulls them through the core step's block,
the deflector's inertia is in J2. The moving tension sheave is refused.

**The per-step body.** :class:`SegmentedTwin` is a
:class:`~hoisttwin.plant.mujoco_twin.MujocoTwin`: the core's ``before_step`` and
``control_step`` run the drive, events, safety chain, buffers and slip, and
``segment_ropes`` writes the numbers above, in Python or compiled (``callback``).
"""

from __future__ import annotations

import math
import time
from typing import Any

import mujoco
import numpy as np

from hoisttwin import interrupt
from hoisttwin.constants import JOINTS, SLIP_JOINT
from hoisttwin.params import HoistParams, ParameterError
from hoisttwin.plant import native
from hoisttwin.plant.chain_ropes import (
    DEFAULT_SEGMENTS,
    MAX_SEGMENTS,
    ChainState,
    SegmentedRopes,
    chain_link_columns,
    chain_mechanical_energy,
    link_elongations,
    stored_energy_beyond_ropes,
)
from hoisttwin.plant.core import record as rec
from hoisttwin.plant.health import SimulationError, check_recorded
from hoisttwin.plant.mujoco_twin import (
    DEFAULT_TIMESTEP_S,
    INTEGRATORS,
    MujocoDivergenceError,
    MujocoTwin,
    speed_loop_step_limit,
)
from hoisttwin.plant.result import (
    ENERGY_KEYS,
    RunResult,
    energy_balance,
    make_result,
)
from hoisttwin.plant.ropes import (
    SLIP_BODY,
    SlipCoupling,
    tie_down_reference_m,
    tie_down_stiffness,
)
from hoisttwin.plant.sampling import sample_times, stderr_progress
from hoisttwin.plant.scenario import Scenario

__all__ = ["DEFAULT_SEGMENTS", "MAX_SEGMENTS", "SEGMENTED_INTEGRATOR", "ChainState",
           "SegmentedRopes", "SegmentedCoupling", "SegmentedTwin", "simulate_segmented",
           "segment_step_limit", "slip_step_limit", "step_limit", "fixed_top_frequencies",
           "chain_frequencies",
           "static_stretch", "rope_only_model", "rope_only_equilibrium",
           "rope_only_frequencies", "node_joint", "link_tendon"]

#: MuJoCo integrator of the segmented twin (implicit link damping, see the module docstring).
SEGMENTED_INTEGRATOR = "implicitfast"
#: Lower end of the link springs' dead band (tension-only links), m.
_SLACK_LENGTH_M = 1e6
_SLIDE = mujoco.mjtJoint.mjJNT_SLIDE
#: Sides: name, joint axis (car side up +, counterweight side down +).
_SIDES = ("car", "cw")
#: The held car's joint equality (q4 fixed; on while the car is held).
_HOLD_MASS_FACTOR = 1e6


def node_joint(side: str, j: int) -> str:
    """Name of node ``j`` (1 … N−1) of rope ``side`` (``"car"``/``"cw"``): body and joint."""
    return f"rope_{side}_node{j}"


def link_tendon(side: str, i: int) -> str:
    """Name of link ``i`` (1 … N, from the sheave down) of rope ``side``."""
    return f"rope_{side}_link{i}"


def static_stretch(length_m: float, end_mass_kg: float, EA_N: float, rho_A_kg_m: float,
                   gravity_m_s2: float) -> float:
    """Static stretch of a hanging rope with an end mass, m: (M·g·L + ρ·A·g·L²/2)/(E·A)."""
    return (end_mass_kg * gravity_m_s2 * length_m
            + 0.5 * rho_A_kg_m * gravity_m_s2 * length_m**2) / EA_N


def fixed_top_frequencies(length_m: float, end_mass_kg: float, EA_N: float,
                          rho_A_kg_m: float, count: int = 2) -> np.ndarray:
    """Longitudinal natural frequencies (Hz) of a rope fixed at the top with a mass at the end.

    The continuous rope: ω = β·c/L, c = √(E·A/(ρ·A)), where β are the roots of
    β·tan β = ρ·A·L/M; root k lies in ((k−1)·π, (k−½)·π).
    """
    from scipy.optimize import brentq

    alpha = rho_A_kg_m * length_m / end_mass_kg
    c = math.sqrt(EA_N / rho_A_kg_m)
    out = []
    for k in range(count):
        lo, hi = k * math.pi + 1e-12, (k + 0.5) * math.pi - 1e-12
        beta = brentq(lambda b: b * math.tan(b) - alpha, lo, hi, xtol=1e-15, rtol=1e-15)
        out.append(beta * c / length_m / (2.0 * math.pi))
    return np.array(out)


def chain_frequencies(length_m: float, end_mass_kg: float, EA_N: float, rho_A_kg_m: float,
                      segments: int, count: int = 2) -> np.ndarray:
    """The lowest ``count`` natural frequencies (Hz) of the N-link discretisation of
    :func:`fixed_top_frequencies`' rope: nodes 1…N (N = the end mass + ρAℓ/2), interior
    node masses ρAℓ, link stiffness N·E·A/L (the top half-node sits on the fixed top)."""
    n = segments
    ell = length_m / n
    k = EA_N / ell
    m = np.full(n, rho_A_kg_m * ell)
    m[-1] = end_mass_kg + 0.5 * rho_A_kg_m * ell
    K = np.zeros((n, n))
    K[0, 0] = k  # link 1: the fixed top to node 1 (index 0)
    for b in range(1, n):  # link b+1: node b (index b−1) to node b+1 (index b)
        a = b - 1
        K[a, a] += k
        K[b, b] += k
        K[a, b] = K[b, a] = -k
    s = 1.0 / np.sqrt(m)
    w2 = np.linalg.eigvalsh(K * s[:, None] * s[None, :])
    return np.sqrt(np.sort(w2)[:count]) / (2.0 * math.pi)


def segment_step_limit(params: HoistParams, segments: int) -> float:
    """Largest stable time step (s) of the N-link ropes with implicit link damping.

    A link mode ω of a stiffness-proportional damped chain (c = d·k) under semi-implicit
    Euler with implicit damping has the one-step map of trace 1 + a − h²ω²a and
    determinant a = 1/(1 + h·d·ω²); it is stable (Jury) while ω²·h·(h − 2d) < 4. With the
    highest chain frequency ω_max = 2·c_w/ℓ_min (c_w = √(E/ρ), ℓ_min = L0/N) that is
    h < d + √(d² + 4/ω_max²): any h < 2d for the thesis' d = 1e-4 s, and the wave (CFL)
    limit ℓ_min/c_w without damping.
    """
    rope = params.rope
    d = rope.damping_per_stiffness_s
    c_wave = math.sqrt(rope.axial_stiffness_N / rope.mass_per_length_kg_m)
    w_max = 2.0 * c_wave / (rope.length_beyond_travel_m / segments)
    return d + math.sqrt(d * d + 4.0 / (w_max * w_max))


#: Events that stop a moving car at once or let it go: its rope goes slack in a wave.
HELD_CAR_EVENTS = ("stall_car", "release_car")


def slack_step_limit(params: HoistParams, segments: int) -> float:
    """Largest stable time step (s) of the N-link ropes while links go slack and taut.

    A slack link has no damping (tension-only, as the analytic chain model); on turning taut
    its spring acts one step before its implicit damping does, an explicit spring alone,
    stable below h·ω_max = 2 with ω_max = 2·c_w/ℓ_min: h < ℓ_min/c_w
    (:func:`segment_step_limit` without damping; 0.25 m / 5189 m/s = 4.8e-5 s for the thesis
    rope and N = 20, where the default 1.25e-4 s is h·ω = 5.2). Runs with a held car
    (:data:`HELD_CAR_EVENTS`) or the zero start need it: measured, case 1 with ``stall_car``
    at 2.5 s diverged 24 steps after the stop at 1.25e-4 s; it ran at 6.25e-5 s (h·ω = 2.6:
    one case, no guarantee), 3.125e-5 s and 1.5625e-5 s.
    """
    rope = params.rope
    c_wave = math.sqrt(rope.axial_stiffness_N / rope.mass_per_length_kg_m)
    return rope.length_beyond_travel_m / segments / c_wave


def needs_slack_step(scenario: Scenario) -> bool:
    """True when a run switches links slack and taut faster than the taut chain does: a
    held car (:data:`HELD_CAR_EVENTS`) or the zero start (every link starts unstretched)."""
    return scenario.start == "zero" or any(ev.kind in HELD_CAR_EVENTS
                                           for ev in scenario.events)


#: The fraction of m_arc/((e^(f·α)_kin − 1)·c) below which the sliding law on N-link ropes
#: is resolved (:func:`slip_step_limit`), measured.
SLIP_STEP_FRACTION = 0.25


def slip_step_limit(params: HoistParams, segments: int) -> float:
    """Largest time step (s) at which the sliding capstan law on N-link ropes is resolved.

    Sliding, the callback applies the kinetic friction F = (e^(f·α)_kin − 1)·T_low on the
    slip coordinate (the rope on the arc, mass m_arc) once per step, and the top link's
    tension T_low carries that link's damping c·ṡ: an explicit velocity feedback of rate
    γ = (e^(f·α)_kin − 1)·c/m_arc, next to the top links' explicit cross-tree coupling
    (core.mujoco_step._top_coupling). Above a fraction of 1/γ the slip speed alternates
    from step to step around its mean and the mean friction is wrong — a wrong result (far
    above it, a divergence). c is the stiffest top link's, d·N·E·A/(i·L0) (the car rope at its
    shortest, L0: the car at the top landing), so the limit holds over the whole shaft.

    The limit is :data:`SLIP_STEP_FRACTION`/γ, the fraction measured on ``en81_car_stalled``
    (the car lifted in 0.5 s against the analytic chain model; wrong above, equal to 4–5
    digits below): N = 10, 20, 40 with f = 0.1 and f = 0.05, 0.08 with N = 20 — five cases
    whose thresholds all lie between 0.22/γ and 0.33/γ (N = 20, f = 0.1: 0.105 m at
    3.125e-5 s against 0.0392 m, 0.03921 m at 1.5625e-5 s). Lumped ropes (N = 1) are far
    from it (3.6e-4 s with the thesis machine's L0).
    """
    law = SlipCoupling.from_params(params)
    rope = params.rope
    c = (rope.damping_per_stiffness_s * segments * rope.axial_stiffness_N
         / (params.roping.ratio * rope.length_beyond_travel_m))
    if law.kinetic_gain <= 0.0 or c <= 0.0:
        return math.inf
    return SLIP_STEP_FRACTION * law.slip_inertia_kg / (law.kinetic_gain * c)


def slack_timestep(scenario: Scenario, segments: int, timestep_s: float, *,
                   sliding: bool = False) -> float:
    """The step a run takes: ``timestep_s``, or, for the default step on a run that
    :func:`needs_slack_step` (or, with ``sliding``, slides on the sheave:
    :func:`slip_step_limit`), the default halved until it is below the limit (halving keeps
    it a whole divisor of the 0.005 s sample interval). An explicit step above the slack
    limit is kept: :class:`SegmentedTwin` refuses it with its message."""
    limit = step_limit(scenario, segments, sliding=sliding)
    if timestep_s != DEFAULT_TIMESTEP_S or limit is None:
        return timestep_s
    while timestep_s > limit[0]:
        timestep_s *= 0.5
    return timestep_s


def step_limit(scenario: Scenario, segments: int, *,
               sliding: bool = False) -> tuple[float, str] | None:
    """The smallest of the step limits a run needs beyond the taut chain's — slack links
    (:func:`slack_step_limit`) and, with ``sliding``, the ropes sliding on the sheave
    (:func:`slip_step_limit`) — and why; None when neither applies."""
    limits = []
    if needs_slack_step(scenario):
        why = "the zero start" if scenario.start == "zero" else "a held car"
        limits.append((slack_step_limit(scenario.params, segments),
                       f"{why} (its links go slack and taut: the slack-link limit for "
                       f"{segments} links, plant.segmented.slack_step_limit)"))
    if sliding and scenario.coupling == "slip":
        limits.append((slip_step_limit(scenario.params, segments),
                       f"ropes sliding on the sheave (the sliding friction on {segments}-link "
                       "ropes, plant.segmented.slip_step_limit)"))
    return min(limits) if limits else None


# -- MJCF ------------------------------------------------------------------------------------
def _add_chain(spec: Any, side: str, n: int, top: list[tuple[str, float]], end_body: str,
               end_joint: str, end_sign: float, length_m: float, ratio: float = 1.0) -> None:
    """Add the N − 1 nested node bodies and the N link tendons of one rope.

    Node N−1 is a child of ``end_body``, node j a child of node j+1; node j's slide joint
    (axis +z) is the elongation of link j+1 (module docstring). ``top``: joints and
    coefficients of the rope's displacement at the sheave rim, and ``end_sign`` that of the
    end body's joint, in the sense of the top link's elongation (car side: e_1 = q1 + r·q3 −
    q4 − Σu, so top = [(q1, 1), (q3, r)] and end_sign = −1). With roping ratio ``ratio`` = i
    the node joints stay vertical displacements and the links are along the chain of the i
    falls (u = i·w, docs/hoistway_chain.md §5): every coefficient of the end joint and of
    the node joints is i times its 1:1 value.
    """
    parent = spec.body(end_body)
    for j in range(n - 1, 0, -1):
        body = parent.add_body(name=node_joint(side, j), pos=[0.0, 0.0, length_m / n])
        body.explicitinertial = True
        body.mass = 1.0  # set per step from the rope
        body.inertia = [1e-3, 1e-3, 1e-3]  # a body that only slides
        body.simple = 0  # its mass changes at run time (docs/model.md §8: dof_M0)
        body.add_joint(name=node_joint(side, j), type=_SLIDE, axis=[0.0, 0.0, 1.0])
        parent = body
    for i in range(1, n + 1):
        tendon = spec.add_tendon(name=link_tendon(side, i))
        tendon.springlength = [-_SLACK_LENGTH_M, 0.0]  # tension-only: a dead band below 0
        if i == 1:
            for joint, coef in top:
                tendon.wrap_joint(joint, coef)
            tendon.wrap_joint(end_joint, ratio * end_sign)
            for j in range(1, n):
                tendon.wrap_joint(node_joint(side, j), -ratio)
        else:
            tendon.wrap_joint(node_joint(side, i - 1), ratio)


class SegmentedCoupling:
    """The rope–sheave coupling of N-link ropes (no slip): installs both chains.

    Passed to :func:`~hoisttwin.plant.mujoco_twin.build_spec` in place of
    :class:`~hoisttwin.plant.ropes.NoSlipCoupling`.
    """

    name = "noslip"
    has_slip = False
    #: The top links: the tendons the case record names as the ropes (TC, TW).
    tendon_names = ("rope_car_link1", "rope_cw_link1")

    def __init__(self, params: HoistParams, segments: int) -> None:
        self.params = params
        self.n = segments
        #: Roping ratio i: the node joints' and end joints' coefficients (:func:`_add_chain`).
        self.ratio = float(params.roping.ratio)
        r = params.machine.sheave_radius_m
        #: The top links' elongation: rim terms and the end body's coefficient, by side.
        self.top = {"car": ([(JOINTS[0], 1.0), (JOINTS[2], r)], -1.0),
                    "cw": ([(JOINTS[0], 1.0), (JOINTS[2], -r)], 1.0)}

    def install(self, spec: Any) -> None:
        """Add the node bodies and link tendons of both ropes to a spec of hoist.xml."""
        rope = self.params.rope
        L0, Ltot = rope.length_beyond_travel_m, rope.travel_m
        _add_chain(spec, "car", self.n, self.top["car"][0], "car", JOINTS[3],
                   self.top["car"][1], L0, self.ratio)
        _add_chain(spec, "cw", self.n, self.top["cw"][0], "counterweight", JOINTS[4],
                   self.top["cw"][1], L0 + Ltot, self.ratio)


class SegmentedSlipCoupling(SegmentedCoupling):
    """N-link ropes that may slip on the sheave: the slip joint of
    :class:`~hoisttwin.plant.ropes.SlipCoupling` (a body of its own, the rope on the wrap
    arc), and the top links' tendons gain it as the lumped ropes' tendons do (car: −s,
    counterweight: +s), so the capstan law acts between the top links' tensions. The law,
    its gains and modes are the lumped coupling's (attributes read through to it).
    """

    name = "slip"
    has_slip = True

    def __init__(self, params: HoistParams, segments: int) -> None:
        super().__init__(params, segments)
        self.law = SlipCoupling.from_params(params)
        self.top["car"][0].append((SLIP_JOINT, -1.0))
        self.top["cw"][0].append((SLIP_JOINT, 1.0))

    def __getattr__(self, name: str) -> Any:
        if name == "law":  # (not set yet: while unpickling)
            raise AttributeError(name)
        return getattr(self.law, name)

    def install(self, spec: Any) -> None:
        """The slip body and joint (as the lumped slip coupling), then both chains."""
        body = spec.worldbody.add_body(name=SLIP_BODY)
        body.mass = self.law.slip_inertia_kg
        body.inertia = [1.0, 1.0, 1.0]  # rotational inertia of a body that cannot rotate
        body.explicitinertial = True
        body.gravcomp = 1.0  # the rope on the arc is carried by the sheave, not free to fall
        body.add_joint(name=SLIP_JOINT, type=_SLIDE, axis=[1.0, 0.0, 0.0])
        super().install(spec)


def rope_only_model(length_m: float, end_mass_kg: float, EA_N: float, rho_A_kg_m: float,
                    segments: int, gravity_m_s2: float = 9.81,
                    damping_per_stiffness_s: float = 0.0,
                    timestep_s: float = 1e-6) -> mujoco.MjModel:
    """A rope of N links fixed at the top with a mass at the end, alone (the validation).

    The same chain as the twin's (:func:`_add_chain`); the end body ``end_mass`` slides on
    ``end_z`` (up +). Masses, stiffness and damping are set at build time.
    """
    spec = mujoco.MjSpec()
    spec.option.timestep = timestep_s
    spec.option.integrator = INTEGRATORS[SEGMENTED_INTEGRATOR]
    spec.option.gravity = [0.0, 0.0, -gravity_m_s2]
    end = spec.worldbody.add_body(name="end_mass", pos=[0.0, 0.0, -length_m])
    end.explicitinertial = True
    ell = length_m / segments
    end.mass = end_mass_kg + 0.5 * rho_A_kg_m * ell
    end.inertia = [1.0, 1.0, 1.0]
    end.add_joint(name="end_z", type=_SLIDE, axis=[0.0, 0.0, 1.0])
    # Fixed top: the top link's elongation is 0 − (z_end + Σu).
    _add_chain(spec, "car", segments, [], "end_mass", "end_z", -1.0, length_m)
    model = spec.compile()
    k = EA_N / ell
    for i in range(1, segments + 1):
        t = model.tendon(link_tendon("car", i)).id
        model.tendon_stiffness[t] = k
        model.tendon_damping[t] = damping_per_stiffness_s * k
    for j in range(1, segments):
        model.body_mass[model.body(node_joint("car", j)).id] = rho_A_kg_m * ell
    return model


def rope_only_equilibrium(model: mujoco.MjModel, iterations: int = 3
                          ) -> tuple[mujoco.MjData, float]:
    """Static equilibrium of :func:`rope_only_model` from MuJoCo's own forces.

    Newton's method on the accelerations, q ← q − (∂q̈/∂q)⁻¹·q̈, with the Jacobian by centred
    differences of ``mj_forward`` — independent of :meth:`SegmentedRopes.static_elongations`.
    It starts with every link stretched by 1 µm (at exactly zero stretch the tension-only
    links sit on the corner of their dead band, where a centred difference sees half the
    stiffness). Returns the data at equilibrium and the rope's total stretch, m (minus the
    end mass's displacement; the top is fixed at 0).
    """
    d = mujoco.MjData(model)
    n = model.nq
    end = int(model.joint("end_z").qposadr[0])
    d.qpos[:] = 1e-6  # every node link stretched by 1 µm …
    d.qpos[end] = -1e-6 * n  # … and the top link too (e_1 = −(z_end + Σu))
    eps = 1e-8
    for _ in range(iterations):
        mujoco.mj_forward(model, d)
        acc = d.qacc.copy()
        J = np.empty((n, n))
        q0 = d.qpos.copy()
        for j in range(n):
            d.qpos[:] = q0
            d.qpos[j] += eps
            mujoco.mj_forward(model, d)
            plus = d.qacc.copy()
            d.qpos[j] -= 2.0 * eps
            mujoco.mj_forward(model, d)
            J[:, j] = (plus - d.qacc) / (2.0 * eps)
        d.qpos[:] = q0 - np.linalg.solve(J, acc)
    mujoco.mj_forward(model, d)
    return d, -float(d.qpos[end])


def rope_only_frequencies(model: mujoco.MjModel, data: mujoco.MjData, count: int = 2
                          ) -> np.ndarray:
    """The lowest ``count`` natural frequencies (Hz, |λ|/2π) of :func:`rope_only_model` at the
    state in ``data`` (its equilibrium), by ``mujoco.mjd_transitionFD`` and log(λ)/h."""
    n = 2 * model.nv + model.na
    A = np.zeros((n, n))
    mujoco.mjd_transitionFD(model, data, 1e-6, True, A, None, None, None)
    lam = np.log(np.linalg.eigvals(A).astype(complex)) / model.opt.timestep
    lam = lam[lam.imag > 0.0]
    return np.sort(np.abs(lam))[:count] / (2.0 * math.pi)


# -- the twin --------------------------------------------------------------------------------
class SegmentedTwin(MujocoTwin):
    """The MuJoCo twin with N-link ropes (module docstring): :class:`MujocoTwin` with the
    coupling :class:`SegmentedCoupling`, stepped by the same per-step body
    (:mod:`hoisttwin.plant.core.mujoco_step`, whose ``segment_ropes`` writes the links, the
    nodes and the rim), in Python or compiled.

    Parameters
    ----------
    scenario : Scenario
        Validated run definition; coupling ``noslip`` only.
    segments : int
        Links per rope, N (1 … :data:`MAX_SEGMENTS`).
    timestep_s : float
        MuJoCo time step, s.
    callback : {"auto", "python", "compiled"}
        The per-step callback, as :class:`MujocoTwin`'s.

    Attributes
    ----------
    model, data
        Compiled MuJoCo model and data.
    dadr, qadr : list of int
        Addresses of q1..q5 (the lumped twin's joints).
    ropes : SegmentedRopes
        The rope numbers by link (``lumped_ropes`` the lumped ones the record carries).
    """

    EVENT_INTEGRATORS = ("Euler", SEGMENTED_INTEGRATOR)
    #: The slip joint is a tree of its own: the implicit step keeps its damping diagonal
    #: only, so cancelling its force still holds ṡ = 0 exactly.
    SLIP_INTEGRATORS = ("Euler", SEGMENTED_INTEGRATOR)

    def __init__(self, scenario: Scenario, segments: int = DEFAULT_SEGMENTS, *,
                 timestep_s: float = DEFAULT_TIMESTEP_S, callback: str = "auto") -> None:
        limit = step_limit(scenario, segments)
        if limit is not None and not 0.0 < timestep_s <= limit[0]:
            raise ParameterError(f"timestep_s = {timestep_s!r}: expected 0 < step ≤ "
                                 f"{limit[0]:.3g} s with {limit[1]}")
        p = scenario.params
        if p.compensation.moving_sheave:  # N-link ropes: the tension sheave's weight only
            raise ParameterError("compensation.sheave_model = 'moving': the N-link ropes keep "
                                 "the tension sheave's weight only (expected 'weight' with "
                                 "rope = 'segments', or rope = 'lumped')")
        # The hoistway of docs/hoistway_chain.md: i:1 roping, what hangs below the end
        # bodies, the tie-down, the deflector's inertia (segment_ropes; §5 there).
        ropes = SegmentedRopes(p, scenario.load_kg, segments, hoistway=True)
        h_loop = speed_loop_step_limit(p, SEGMENTED_INTEGRATOR)
        h_rope = segment_step_limit(p, segments)
        if not 0.0 < timestep_s <= min(h_loop, h_rope):
            raise ParameterError(
                f"timestep_s = {timestep_s!r}: expected 0 < step ≤ {min(h_loop, h_rope):.3g} s "
                f"(speed-loop limit {h_loop:.3g} s, rope-link limit {h_rope:.3g} s for "
                f"{segments} links)")
        self.n = segments
        super().__init__(scenario, timestep_s=timestep_s, integrator=SEGMENTED_INTEGRATOR,
                         callback=callback,
                         coupling=(SegmentedSlipCoupling if scenario.coupling == "slip"
                                   else SegmentedCoupling)(p, segments))
        self.ropes = ropes
        mdl = self.model
        nodes = range(1, segments)  # node j carries u_j = e_{j+1}; index j − 1 below
        self.node_qadr = {s: np.array([mdl.joint(node_joint(s, j)).qposadr[0] for j in nodes],
                                      dtype=int) for s in _SIDES}
        self.node_dadr = {s: np.array([mdl.joint(node_joint(s, j)).dofadr[0] for j in nodes],
                                      dtype=int) for s in _SIDES}
        self.node_body = {s: np.array([mdl.body(node_joint(s, j)).id for j in nodes],
                                      dtype=int) for s in _SIDES}
        self.links = {s: np.array([mdl.tendon(link_tendon(s, i)).id
                                   for i in range(1, segments + 1)], dtype=int) for s in _SIDES}
        for s in _SIDES:
            # Contiguous ids let the per-step body write each rope by its first id: links
            # from the sheave down, node bodies and dofs from the bottom node up.
            for ids in (self.links[s], self.node_body[s][::-1], self.node_dadr[s][::-1]):
                assert ids.size == 0 or np.array_equal(ids, np.arange(ids[0], ids[0] + ids.size))
        self.body_end = {"car": mdl.body("car").id, "cw": mdl.body("counterweight").id}
        self.body_sheave = mdl.body("sheave").id
        #: Work of the top links' implicit damping coupling over the last run, J.
        self.integrator_work = 0.0
        #: Restore the top links' damping coupling that the implicit step drops
        #: (core.mujoco_step._top_coupling); False: MuJoCo's step as it is.
        self.restore_coupling = True

    def _edit_spec(self, spec: mujoco.MjSpec) -> None:
        """The sheave's mass follows the rope at the rim."""
        spec.body("sheave").simple = 0  # its mass and inertia change with the rope at the rim

    def _record_extra(self) -> tuple[dict[str, int], dict[str, float]]:
        """The N-link fields of the case record (:mod:`hoisttwin.plant.core.record`)."""
        d = self.data
        m = self.params.machine
        q4 = float(d.qpos[self.qadr[3]])
        m2, m3 = self.side_masses(q4)
        n = self.n
        first = {s: (int(self.node_body[s][-1]), int(self.node_dadr[s][-1])) if n > 1
                 else (0, 0) for s in _SIDES}
        ints = {"SEG": 1, "NSEG": n, "NBC": first["car"][0], "NBW": first["cw"][0],
                "DNC": first["car"][1], "DNW": first["cw"][1], "BSH": self.body_sheave,
                "SEG_PREV": 0, "SEG_HOLD": 0, "SEG_HEAVY": 0,
                "SEG_FIX": int(self.restore_coupling),
                "TOPC": (int(self.node_body["car"][0]) if n > 1 else self.body_end["car"]),
                "TOPW": (int(self.node_body["cw"][0]) if n > 1 else self.body_end["cw"])}
        floats = {"M_ROTOR": m.rotor_mass_kg,
                  "J_ROTOR": m.rotor_inertia_kg_m2 + self.params.deflector_inertia_at_rotor_kg_m2,
                  "SEG_M2": m2, "SEG_M3": m3, "SEG_WINT": 0.0,
                  "SEG_MHOLD": _HOLD_MASS_FACTOR * self.lumped_ropes.car_side_fixed_kg,
                  "SEG_F1": float(d.qfrc_applied[self.dadr[0]]),
                  "SEG_F3": float(d.qfrc_applied[self.dadr[2]])}
        if tie_down_stiffness(self.params) is not None:
            # The tie-down's reference from this twin's own start (the N-link ropes' static
            # stretch differs from the lumped ropes' that the base record has), as the
            # analytic chain model takes it from its own initial state.
            qpos, _ = self.equilibrium()
            floats["TDE0"] = tie_down_reference_m(self.params, float(qpos[self.qadr[3]]),
                                                  float(qpos[self.qadr[4]]))
        return ints, floats

    # -- rope numbers into the model ---------------------------------------------------------
    def top_masses(self, q4: float) -> dict[str, float]:
        """The half-nodes riding on the sheave rim, kg by side: their inertia in rope
        coordinates, ρA·L/(2·i·N) (their weight is ρA·g·L/(2N): :meth:`top_weights`)."""
        return {s: 0.5 * self.ropes.chain(s, q4).node_mass_kg for s in _SIDES}

    def top_weights(self, q4: float) -> dict[str, float]:
        """The rim half-nodes' weight over g, ρA·L/(2N) by side, kg (= :meth:`top_masses` at
        1:1)."""
        return {s: 0.5 * self.ropes.chain(s, q4).node_gravity_mass_kg for s in _SIDES}

    def set_ropes(self, q4: float) -> None:
        """Write link stiffness/damping (damping off for slack links), node and end masses,
        the rim's rope mass and its weight for car position ``q4`` (m). The link lengths
        (``ten_length``) must be those of the current positions (``mj_tendon``)."""
        mdl, d = self.model, self.data
        m = self.params.machine
        r, g = m.sheave_radius_m, self.ropes.g
        for s in _SIDES:
            c = self.ropes.chain(s, q4)
            links = self.links[s]
            mdl.tendon_stiffness[links] = c.link_stiffness_N_per_m
            mdl.tendon_damping[links] = np.where(d.ten_length[links] > 0.0,
                                                 c.link_damping_N_s_per_m, 0.0)
            # the node joints are vertical displacements: i·ρA·L/N, inertia and weight
            mdl.body_mass[self.node_body[s]] = self.ropes.ratio * c.node_gravity_mass_kg
            mdl.body_mass[self.body_end[s]] = self.ropes.end_mass(s, q4)
        top = self.top_masses(q4)
        weight = self.top_weights(q4)
        m_top = top["car"] + top["cw"]
        mdl.body_mass[self.body_sheave] = m.rotor_mass_kg + m_top
        mdl.body_inertia[self.body_sheave] = (m.rotor_inertia_kg_m2 + r * r * m_top
                                              + self.params.deflector_inertia_at_rotor_kg_m2)
        d.qfrc_applied[:] = 0.0
        d.qfrc_applied[self.dadr[0]] = -g * (weight["car"] + weight["cw"])
        d.qfrc_applied[self.dadr[2]] = -r * g * (weight["car"] - weight["cw"])

    def side_masses(self, q4: float) -> tuple[float, float]:
        """Everything hanging on each side (end, nodes, rim half-node), kg: the lumped m2, m3."""
        m2, m3 = self.ropes.lumped.side_masses(q4)
        return float(m2), float(m3)

    # -- states ------------------------------------------------------------------------------
    def equilibrium(self, q4: float | None = None, rotor_angle_rad: float | None = None
                    ) -> tuple[np.ndarray, float]:
        """Static equilibrium as a full ``qpos`` and the car position of its rope numbers (m).

        With ``q4`` the car is put there (the rotor angle follows; with ``rotor_angle_rad``
        the rotor has that angle instead and the car, counterweight and ropes are shifted
        rigidly — the linearisation point, where ``qpos``'s car position is not q4); without,
        the start state: q3 = p/r (p the scenario's start position) and the car where the
        stretched ropes hold it (a fixed point in q4, as
        :meth:`hoisttwin.plant.analytic_chain.ChainModel.initial_state`).
        """
        ro, p = self.ropes, self.params
        g, r = ro.g, p.machine.sheave_radius_m
        k1 = p.machine.support_stiffness_N_per_m
        i = ro.ratio  # i:1 roping: the rope ends at i·q4, i·q5; the frame carries (m2 + m3)·g/i
        if q4 is None:
            start = self.scenario.start_position_m
            x = start
            for _ in range(50):
                m2, m3 = self.side_masses(x)
                new = (-(m2 + m3) * g / (i * k1) + i * start
                       - float(ro.static_elongations("car", x).sum())) / i
                if new == x:
                    break
                x = new
            q4_phys, q3 = x, i * start / r
        else:
            q4_phys = float(q4)
            m2, m3 = self.side_masses(q4_phys)
            q1 = -(m2 + m3) * g / (i * k1)
            q3 = (i * q4_phys - q1 + float(ro.static_elongations("car", q4_phys).sum())) / r
            if rotor_angle_rad is not None:
                q3 = float(rotor_angle_rad)
        m2, m3 = self.side_masses(q4_phys)
        q1 = -(m2 + m3) * g / (i * k1)
        e_car = ro.static_elongations("car", q4_phys)
        e_cw = ro.static_elongations("cw", q4_phys)
        qpos = np.zeros(self.model.nq)
        qpos[self.qadr[0]] = q1
        qpos[self.qadr[1]] = -self.loop.balance_torque(m2, m3) / p.machine.\
            support_rotational_stiffness_N_m_per_rad
        qpos[self.qadr[2]] = q3
        qpos[self.qadr[3]] = (q1 + r * q3 - float(e_car.sum())) / i
        qpos[self.qadr[4]] = (-q1 + r * q3 + float(e_cw.sum())) / i
        qpos[self.node_qadr["car"]] = e_car[1:] / i  # the node joints: vertical, e/i
        qpos[self.node_qadr["cw"]] = e_cw[1:] / i
        return qpos, q4_phys

    def set_full_state(self, qpos: np.ndarray, qvel: np.ndarray, M: float, q4: float,
                       time_s: float = 0.0) -> None:
        """Write a full state; rope numbers for car position ``q4`` (m)."""
        d = self.data
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        d.act[self.act_adr] = M
        d.time = time_s
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_tendon(self.model, d)
        self.set_ropes(q4)

    def set_linearisation_point(self, q4: float) -> None:
        """Static equilibrium with the car at ``q4`` (m), shifted rigidly so that q3 = 0
        (finite differences about q3 ≈ −250 rad lose digits), controls set; for
        :func:`hoisttwin.analysis.modes.mujoco_modes`."""
        qpos, q4_phys = self.equilibrium(q4, rotor_angle_rad=0.0)
        self.set_full_state(qpos, np.zeros(self.model.nv), 0.0, q4_phys)
        m2, m3 = self.side_masses(q4_phys)
        self.data.ctrl[self.act_motor] = 0.0
        self.data.ctrl[self.act_balance] = self.loop.balance_torque(m2, m3)

    def dof_families(self) -> list[str]:
        """Mode family of each degree of freedom (:data:`hoisttwin.analysis.modes.FAMILIES`)."""
        fam = [""] * self.model.nv
        for name, j in zip(("stator_vertical", "stator_tilt", "drive", "car_rope",
                            "counterweight_rope"), self.dadr, strict=True):
            fam[j] = name
        for s, name in (("car", "car_rope"), ("cw", "counterweight_rope")):
            for j in self.node_dadr[s]:
                fam[int(j)] = name
        return fam

    def link_elongations(self, side: str, q: np.ndarray, qn: np.ndarray) -> np.ndarray:
        """Link elongations (m), shape (samples, N), from the thesis coordinates ``q``
        (samples × 5) and the node joints ``qn`` of rope ``side`` (vertical displacements,
        e/i with roping ratio i; :func:`~hoisttwin.plant.chain_ropes.link_elongations`;
        rates likewise)."""
        i = self.ropes.ratio
        return link_elongations(side, self.params.machine.sheave_radius_m, q,
                                i * np.asarray(qn), i)

    def node_speeds(self, side: str, v: np.ndarray, vn: np.ndarray) -> np.ndarray:
        """Absolute speeds of the nodes (m/s; up + car side, down + counterweight side),
        shape (samples, N − 1): the end body's plus (car) or minus (counterweight) the
        elongation rates of the links below each node."""
        v, vn = np.atleast_2d(v), np.atleast_2d(vn)
        below = np.cumsum(vn[:, ::-1], axis=1)[:, ::-1]  # Σ_{k ≥ j} u̇_k
        return v[:, [3]] + below if side == "car" else v[:, [4]] - below

    # -- states as a run needs them (full qpos/qvel: the nodes too) --------------------------
    def initial_state(self) -> tuple[np.ndarray, np.ndarray, float]:
        """(qpos, qvel, M) of the start: static equilibrium at rest, M = 0, or the zero
        start (:meth:`zero_state`)."""
        if self.scenario.start == "zero":
            return self.zero_state()
        qpos, _ = self.equilibrium()
        return qpos, np.zeros(self.model.nv), 0.0

    def zero_state(self) -> tuple[np.ndarray, np.ndarray, float]:
        """The zero start, as the analytic chain model's: at rest, the stator undeflected,
        car and counterweight at the start position p, q3 = i·p/r (i the roping ratio), every
        link unstretched.

        Each link starts on the corner of its dead band (slack for its first step, without
        its damping): stable at the slack step (:func:`slack_step_limit`) that
        :func:`needs_slack_step` asks for. (A 1 µm stretch, tried first, put 1.3 kN into the
        short car-rope links and lowered the car rope's first peak by 4.7 %.)
        """
        p0 = self.scenario.start_position_m
        qpos = np.zeros(self.model.nq)
        qpos[self.qadr[2]] = self.ropes.ratio * p0 / self.params.machine.sheave_radius_m
        qpos[self.qadr[3]] = p0
        qpos[self.qadr[4]] = p0
        return qpos, np.zeros(self.model.nv), 0.0

    def set_state(self, q: np.ndarray, v: np.ndarray, M: float, time_s: float = 0.0) -> None:
        """Write a full state (``qpos``, ``qvel`` of every joint, node joints included)
        and the rope numbers for its car position."""
        self.set_full_state(np.asarray(q, dtype=float), np.asarray(v, dtype=float), M,
                            float(q[self.qadr[3]]), time_s)

    def run(self, t_samples: np.ndarray, x0: tuple[np.ndarray, np.ndarray, float],
            progress: Any = None) -> dict[str, Any]:
        """Step from the full state ``x0`` = (qpos, qvel, M) and record at ``t_samples``.

        A session of :class:`MujocoTwin` (:meth:`start`, :meth:`advance`, :meth:`stop`).
        Returns the thesis coordinates ``q``, ``v`` (samples × 5), ``M``, the node
        coordinates and rates by side (``qn_car``, ``vn_car``, ``qn_cw``, ``vn_cw``: samples ×
        (N − 1), the elongations of links 2…N: i × the node joints with roping ratio i), the
        energy integrals and ``W_integrator``.

        Raises
        ------
        MujocoDivergenceError
            On a non-finite state or a MuJoCo warning.
        ShaftLimitError
            When the car has left the shaft (checked at every sample).
        """
        h = self.timestep_s
        dts = np.diff(t_samples)
        n_steps = np.rint(dts / h).astype(int)
        if np.any(np.abs(n_steps * h - dts) > 1e-9 * np.maximum(dts, 1.0)) or np.any(n_steps < 1):
            raise ParameterError(f"sample_interval_s = {float(dts[0]):g}: expected a whole "
                                 f"multiple of the MuJoCo time step ({h:g} s), e.g. 0.005 s")
        d = self.data
        n = t_samples.size
        ncol = 5 if self.slip is None else 6  # with slip: s, ṡ as the sixth column
        out: dict[str, Any] = {"q": np.empty((n, ncol)), "v": np.empty((n, ncol)),
                               "M": np.empty(n),
                               "W_integrator": np.zeros(n), "xi_speed": np.zeros(n),
                               "xi_position": np.zeros(n)}
        for s in _SIDES:
            out[f"qn_{s}"] = np.empty((n, self.n - 1))
            out[f"vn_{s}"] = np.empty((n, self.n - 1))
        E = np.zeros((n, self.energy.size))
        ratio = self.ropes.ratio  # node joints (vertical) → link elongations

        def record(i: int) -> None:
            # After mj_step MuJoCo's tendon lengths are those of the step's start; the link
            # elongations at the sample come from the positions (link_elongations).
            out["q"][i] = d.qpos[self._qadr_all]
            out["v"][i] = d.qvel[self._dadr_all]
            out["M"][i] = d.act[self.act_adr]
            for s in _SIDES:
                out[f"qn_{s}"][i] = ratio * d.qpos[self.node_qadr[s]]
                out[f"vn_{s}"][i] = ratio * d.qvel[self.node_dadr[s]]
            E[i] = self.energy
            out["W_integrator"][i] = d.userdata[rec.SEG_WINT]
            out["xi_speed"][i], out["xi_position"][i] = self.xi

        self.start(x0, float(t_samples[0]))
        steps = 0
        try:
            record(0)
            E[0] = 0.0
            # A signal while stepping only sets a flag (a ctypes callback cannot raise);
            # advance checks it after each sample interval.
            with interrupt.deferred():
                for i in range(1, n):
                    steps += self.advance(float(t_samples[i]))
                    record(i)
                    if i % 200 == 0 or i == n - 1:  # finite but absurd: the run failed
                        check_recorded(self.params, t_samples, out["q"], out["v"], out["M"],
                                       max(i - 200, 0), i, cause=self._cause,
                                       limits=self._analytic.limits)
                    if progress is not None and i % 200 == 0:
                        progress(float(t_samples[i]))
            if progress is not None:
                progress(float(t_samples[-1]))
        finally:
            self.integrator_work = float(d.userdata[rec.SEG_WINT])
            self.stop()
        out["steps"] = steps
        out["switches"] = self.switches
        for j, key in enumerate((*ENERGY_KEYS, "W_motor_gross")):
            out[key] = E[:, j] if self.track_energy else np.full(n, np.nan)
        if not self.track_energy:
            out["W_integrator"][:] = np.nan
        return out

    def mechanical_energy(self, rec: dict[str, Any]) -> np.ndarray:
        """Kinetic + elastic energy (J) at the recorded samples
        (:func:`~hoisttwin.plant.chain_ropes.chain_mechanical_energy`)."""
        return chain_mechanical_energy(
            self.ropes, self.params.machine, rec["q"], rec["v"],
            {s: (rec[f"qn_{s}"], rec[f"vn_{s}"]) for s in _SIDES},
            deflector_at_rotor_kg_m2=self.params.deflector_inertia_at_rotor_kg_m2) \
            + stored_energy_beyond_ropes(self.scenario, rec["q"])


def _retry_step(scenario: Scenario, segments: int, asked_s: float,
                timestep_s: float) -> float | None:
    """The step to run again at after a divergence at ``timestep_s``, or None (give up).

    Only for the default step (an explicit one is the user's). With the slip coupling: the
    slip step (far above it sliding diverges: ``en81_car_stalled`` within 3 ms at the
    default). Otherwise half the step, down to the slack-link limit: a rope that slackens
    and turns taut again (after a buffer strike, a jump) needs it as a held car does
    (measured: the 6 m/s machine's counterweight strike with a tie-down diverged at 7.10 s
    at the default step and ran at half of it).
    """
    if asked_s != DEFAULT_TIMESTEP_S:
        return None
    if scenario.coupling == "slip":
        h = slack_timestep(scenario, segments, asked_s, sliding=True)
        return h if h < timestep_s else None
    if timestep_s <= slack_step_limit(scenario.params, segments):
        return None
    return 0.5 * timestep_s


def simulate_segmented(scenario: Scenario, *, segments: int = DEFAULT_SEGMENTS,
                       progress: bool = False, timestep_s: float = DEFAULT_TIMESTEP_S,
                       track_energy: bool = False, callback: str = "auto") -> RunResult:
    """Run a scenario on the segmented MuJoCo twin and return the common RunResult.

    Columns are those of every backend (:func:`~hoisttwin.plant.result.make_result`), with
    three read from the links rather than from the lumped formulas: ``rope_tension_car_N``
    and ``rope_tension_cw_N`` are the tension where the rope leaves the sheave (the top
    link's, plus the weight of the half-node at the rim), and ``car_accel_m_s2`` is the
    bottom link's tension on the car body, T_N/m_car − g. ``rope_elongation_*`` are the sums
    of the link elongations (the lumped definition), ``rope_stiffness_*`` the series
    stiffness E·A/L. ``callback`` picks the per-step callback as for the lumped twin
    (:class:`~hoisttwin.plant.mujoco_twin.MujocoTwin`); the solver JSON says which ran.
    """
    asked_s = timestep_s
    timestep_s = slack_timestep(scenario, segments, asked_s)
    t = sample_times(scenario)
    wall = 0.0
    retries: list[dict[str, Any]] = []  # runs at a larger default step, and why not kept
    while True:
        twin = SegmentedTwin(scenario, segments, timestep_s=timestep_s, callback=callback)
        twin.track_energy = track_energy
        if twin.callback == "compiled":
            native.compile_kernel(twin.data)  # once per process, outside the run's wall time
        x0 = twin.initial_state()
        cb = stderr_progress(scenario.duration_s, f"mujoco (segments) {scenario.label}") \
            if progress else None
        wall0 = time.perf_counter()
        try:
            rec_ = twin.run(t, x0, progress=cb)
        except MujocoDivergenceError:
            smaller = _retry_step(scenario, segments, asked_s, timestep_s)
            if smaller is None:
                raise
            retries.append({"timestep_s": timestep_s, "because": "diverged"})
            timestep_s = smaller
            continue
        finally:
            wall += time.perf_counter() - wall0
        # Sliding on N-link ropes is resolved only below the slip step (slip_step_limit);
        # a run whose ropes held needs no such step, so the step is chosen after the fact.
        slid = twin.slip is not None and (twin.switches > 0
                                          or twin.start_mode != SlipCoupling.STICK)
        h_slip = slip_step_limit(scenario.params, segments) if slid else math.inf
        if timestep_s <= h_slip:
            break
        if asked_s != DEFAULT_TIMESTEP_S:
            raise SimulationError(
                f"segmented twin: the ropes slid on the sheave at timestep_s = {asked_s:g} s, "
                f"above the step that resolves sliding on {segments}-link ropes "
                f"({h_slip:.3g} s, plant.segmented.slip_step_limit): not a result; expected "
                f"a step ≤ {h_slip:.3g} s, or the default (chosen then)")
        retries.append({"timestep_s": timestep_s, "because": "the ropes slid on the sheave"})
        timestep_s = slack_timestep(scenario, segments, asked_s, sliding=True)
    energy = {k: rec_[k] for k in (*ENERGY_KEYS, "W_motor_gross")}
    used = native.BACKEND_NAME if twin.callback == "compiled" else "Python"
    solver = {"backend": f"MuJoCo {mujoco.__version__} (models/hoist.xml + {segments}-link "
                         f"ropes), {used} callback",
              "callback": used,
              "rope": "segments", "rope_segments": segments,
              "method": SEGMENTED_INTEGRATOR, "timestep_s": timestep_s, "steps": rec_["steps"],
              "rope_update": "every step, in mjcb_control, at the predicted next car position",
              "energy_integration": "rectangle rule per step" if track_energy else "off",
              "columns_from_links": ["rope_tension_car_N", "rope_tension_cw_N",
                                     "car_accel_m_s2"]}
    if twin.fallback_reason is not None and callback == "auto":
        solver["callback_fallback"] = twin.fallback_reason
    if retries:
        solver["step_retries"] = retries  # each not kept; wall_time_s counts every run
    if twin.restore_coupling:
        solver["top_link_coupling"] = ("the top links' damping coupling that the implicit "
                                       "step drops between trees, applied per step "
                                       "(core.mujoco_step._top_coupling)")
    if scenario.events or scenario.buffers_active:
        solver["events"] = ("brake: friction loss on tendon motor_gap set per step; buffers: "
                            "contact pairs (solref/solimp from [buffers]) or the orifice law "
                            "in mjcb_control; held car: its mass × 1e6 and its joint's forces "
                            "cancelled in mjcb_control (the nodes keep their speeds)")
    if twin.safety:
        solver["safety_chain"] = dict(twin.safety)
    if twin.slip is not None:
        solver["switches"] = rec_["switches"]
        solver["stick_slip"] = ("per step in mjcb_control: stick cancels the slip joint's "
                                "force (ṡ = 0 exactly), slide applies the kinetic capstan "
                                "force; between the top links' tensions")
    if twin.hydraulic:
        solver["buffers"] = ("hydraulic: the orifice law applied in mjcb_control "
                             "(qfrc_applied on car_z and cw_z)")
    drive = {"xi_speed": rec_["xi_speed"], "xi_position": rec_["xi_position"]}
    result = make_result(scenario, "mujoco", t, rec_["q"], rec_["v"], rec_["M"], energy, solver,
                         wall, drive_states=drive)
    result.columns.update(chain_link_columns(
        twin.ropes, scenario.params.machine.sheave_radius_m, rec_["q"], rec_["v"],
        {s: (rec_[f"qn_{s}"], rec_[f"vn_{s}"]) for s in _SIDES}, result.columns))
    result.energy["E_mech"] = twin.mechanical_energy(rec_)
    result.energy["W_integrator"] = rec_["W_integrator"]
    if track_energy:
        bal = energy_balance(result)
        w_int = float(rec_["W_integrator"][-1])
        gross = bal["motor_work_gross_J"]
        result.solver["integrator_work"] = {
            "note": "work of the top links' damping coupling that MuJoCo's implicit step "
                    "drops between kinematic trees (an O(h) integrator error), plus that of "
                    "the force restoring it (core.mujoco_step._top_coupling); the energy "
                    "balance's residual is minus this",
            "work_J": w_int, "rel_gross_motor_work": w_int / gross,
            "residual_with_it_rel": (bal["residual_J"] + w_int) / gross}
    return result
