"""The MuJoCo twin: ``models/hoist.xml`` filled from HoistParams, stepped with a Python speed loop.

Structure (see ``models/README.md``):

* :func:`build_spec` loads the MJCF, sets every physical number from the parameters and lets the
  rope–sheave coupling (:class:`~hoisttwin.plant.ropes.NoSlipCoupling`) install its tendons.
* :class:`MujocoTwin` holds the compiled model, reads and writes the state *by name* in the
  thesis coordinates q1..q5, and provides the per-step callback: the speed-loop command
  ``ctrl = Km·(ω_ref − ω)`` (the actuator's filter state is the torque M of eq. 13), the balance
  torque from the current masses, and the rope update (stiffness E·A/L, damping 1e-4·E·A/L,
  lumped rope masses ρ·A·L on the car and counterweight bodies). With the slip coupling
  (:class:`~hoisttwin.plant.ropes.SlipCoupling`: joint ``rope_slip``) the callback also runs
  the stick/slide friction law on the slip joint (:meth:`MujocoTwin.make_callback`).
* :func:`simulate_mujoco` runs a scenario and returns the common RunResult.
* :mod:`hoisttwin.plant.native` compiles the same callback (numba); ``callback="auto"`` (the
  default) runs the compiled one wherever it applies, the Python one otherwise.

Why the rope update happens inside the control callback: MuJoCo evaluates spring forces and
gravity (``mj_fwdVelocity``) *before* it calls ``mjcb_control``, so values written there take
effect at the next evaluation. The callback therefore evaluates the rope properties at the
position the car will have at the next evaluation, ``q4 + h·v4`` — exact for the first-order
integrators up to O(h²·a) (≈ 1e-8 m of rope length at h = 1e-4 s). Doing it there lets
``mj_step(nstep=…)`` run whole output intervals natively with one Python call per step.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from hoisttwin import interrupt
from hoisttwin.assets import MECHANISM_FILE, SCENE_FILE, model_file
from hoisttwin.constants import JOINTS, SLIP_JOINT
from hoisttwin.params import HoistParams, ParameterError
from hoisttwin.plant import native
from hoisttwin.plant.analytic import STATE_INDEX, AnalyticModel
from hoisttwin.plant.controller import DriveController, SpeedLoop
from hoisttwin.plant.core import lumped, mujoco_step
from hoisttwin.plant.core import record as rec
from hoisttwin.plant.core.laws import brake_capacity, phase_index
from hoisttwin.plant.core.tables import phase_table, profile_tables, ripple_table
from hoisttwin.plant.events import EventPlan, validate_events
from hoisttwin.plant.health import SimulationError, check_recorded, check_trajectory, step_cause
from hoisttwin.plant.result import BRAKE_SLIDING_SPEED_RAD_S, ENERGY_KEYS, RunResult, make_result
from hoisttwin.plant.ropes import (
    NoSlipCoupling,
    RopeModel,
    SlipCoupling,
    make_coupling,
    tension_sheave_law,
)
from hoisttwin.plant.safety import safety_record
from hoisttwin.plant.sampling import sample_times, stderr_progress
from hoisttwin.plant.scenario import Scenario

__all__ = ["JOINTS", "build_spec", "MujocoTwin", "simulate_mujoco",
           "speed_loop_step_limit",
           "DEFAULT_TIMESTEP_S", "DEFAULT_INTEGRATOR", "MujocoDivergenceError", "CALLBACKS"]

#: Chosen by the convergence study (docs/convergence.md): with Euler the error against a tight
#: analytic solution is ~2e-8 m at any step up to the stability limit of the speed loop
#: (≈ 1.55e-4 s for the thesis drive); 1.25e-4 s keeps 20 % margin and divides 5 ms.
DEFAULT_TIMESTEP_S = 1.25e-4
DEFAULT_INTEGRATOR = "Euler"
#: Per-step callback choices (:class:`MujocoTwin`, ``hoisttwin run --callback``).
CALLBACKS = ("auto", "python", "compiled")
INTEGRATORS = {"Euler": mujoco.mjtIntegrator.mjINT_EULER,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               "RK4": mujoco.mjtIntegrator.mjINT_RK4}


def speed_loop_step_limit(params: HoistParams, integrator: str = DEFAULT_INTEGRATOR) -> float:
    """Largest stable MuJoCo time step (s) for the explicit speed loop.

    The loop closes through the Python callback, so MuJoCo integrates it explicitly. On the
    rotor alone (the ropes are ~100x softer than the loop), semi-implicit Euler with the
    exact filter gives the per-step map with trace 2 − a − G and determinant 1 − a, where
    a = 1 − e^(−h/τ) and G = a·Km·h/J2; it is stable while G < 4 − 2a (Jury criterion).
    For RK4 the limit is taken as 2/ω_n, ω_n = sqrt(Km/(τ·J2)) (measured: 2e-4 s diverges).
    """
    Km, tau = params.drive.speed_gain_N_m_s, params.drive.time_constant_s
    J2 = params.machine.rotor_inertia_kg_m2
    if integrator == "RK4":
        return 2.0 / math.sqrt(Km / (tau * J2))
    lo, hi = 0.0, 1.0
    for _ in range(200):  # bisection on the Jury condition (monotone in h)
        h = 0.5 * (lo + hi)
        a = 1.0 - math.exp(-h / tau)
        lo, hi = (h, hi) if a * Km * h / J2 < 4.0 - 2.0 * a else (lo, h)
    return lo


class MujocoDivergenceError(SimulationError):
    """The MuJoCo simulation became non-finite or raised a warning."""


def build_spec(params: HoistParams, load_kg: float, *, scene: bool = False,
               coupling: NoSlipCoupling | None = None,
               timestep_s: float = DEFAULT_TIMESTEP_S,
               integrator: str = DEFAULT_INTEGRATOR,
               buffers: bool = False) -> mujoco.MjSpec:
    """Load the MJCF and set every physical number from ``params``.

    Parameters
    ----------
    params : HoistParams
        Machine parameters.
    load_kg : float
        Load in the car, kg (sets the initial car mass).
    scene : bool
        Load ``scene.xml`` (shaft, landings, lights, cameras) instead of ``hoist.xml``.
    coupling : NoSlipCoupling, optional
        The rope–sheave coupling to install; no-slip by default.
    timestep_s : float
        MuJoCo time step, s.
    integrator : {"Euler", "implicitfast", "RK4"}
        MuJoCo integrator.
    buffers : bool
        Let the pit buffers act: contacts on, the buffer pads placed from ``[buffers]``
        (their contact parameters are set on the compiled model, :func:`set_buffer_contacts`).
    """
    spec = mujoco.MjSpec.from_file(str(model_file(SCENE_FILE if scene else MECHANISM_FILE)))
    m, r = params.machine, params.machine.sheave_radius_m
    L0, Ltot = params.rope.length_beyond_travel_m, params.rope.travel_m
    spec.option.timestep = timestep_s
    spec.option.integrator = INTEGRATORS[integrator]
    spec.option.gravity = [0.0, 0.0, -params.environment.gravity_m_s2]

    # q1 carries stator + rotor mass (m1); the stator mass is split between the sliding
    # "machine" body and the tilting "stator" body (halving is exact in floating point).
    _inertial(spec.body("machine"), m.stator_mass_kg / 2, m.stator_inertia_kg_m2)
    _inertial(spec.body("stator"), m.stator_mass_kg / 2, m.stator_inertia_kg_m2)
    # The rotor with a deflector sheave turning at the rope's speed (params.RopingParams).
    _inertial(spec.body("sheave"), m.rotor_mass_kg,
              m.rotor_inertia_kg_m2 + params.deflector_inertia_at_rotor_kg_m2)
    ropes = RopeModel(params, load_kg)
    m2, m3 = (float(x) for x in ropes.side_masses(0.0))
    _inertial(spec.body("car"), m2, 1.0)
    _inertial(spec.body("counterweight"), m3, 1.0)

    # MuJoCo 4 stiffness/damping are polynomial coefficients (a, b, c): linear term only.
    joint = spec.joint("frame_z")
    joint.stiffness = [m.support_stiffness_N_per_m, 0.0, 0.0]
    joint.damping = [m.support_damping_N_s_per_m, 0.0, 0.0]
    joint = spec.joint("frame_tilt")
    joint.stiffness = [m.support_rotational_stiffness_N_m_per_rad, 0.0, 0.0]
    joint.damping = [m.support_rotational_damping_N_m_s_per_rad, 0.0, 0.0]
    spec.actuator("motor").dynprm[0] = params.drive.time_constant_s

    # Geometry: origin at the sheave axis; ropes leave the rim at x = ∓r; at q = 0 the car rope
    # end hangs L0 below the sheave and the counterweight rope end L0 + L_tot below it.
    spec.site("rope_car_top").pos = [-r, 0.0, 0.0]
    spec.site("rope_cw_top").pos = [r, 0.0, 0.0]
    spec.body("car").pos = [-r, 0.0, -L0]
    spec.body("counterweight").pos = [r, 0.0, -(L0 + Ltot)]
    disc = spec.geom("sheave_disc")
    disc.size = [r, disc.size[1], 0.0]
    for name in ("sheave_spoke_a", "sheave_spoke_b"):
        g = spec.geom(name)
        g.size = [min(g.size[0], 0.95 * r), g.size[1], min(g.size[2], 0.95 * r)]
    if scene:  # every parameter-dependent height of the shaft has its one home there
        from hoisttwin.plant.scene import place_scene

        place_scene(spec, params)

    (coupling or NoSlipCoupling.from_params(params)).install(spec)
    _add_tension_sheave(spec, params)
    if params.buffers is not None:  # -- pit buffers (docs/events_model.md §6)
        b = params.buffers
        if buffers:  # contacts act only in runs with buffers; the pads are placed always
            spec.option.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        # The pads sit so that the striker spheres (centred on the rope ends) touch them
        # exactly at the buffer positions: car at q4 = −L_tot − runby (car body z = −L0 + q4),
        # counterweight at q5 = runby (its body z = −(L0 + L_tot) − q5).
        rho_c = spec.geom("car_striker").size[0]
        rho_w = spec.geom("cw_striker").size[0]
        spec.geom("car_buffer").pos = [-r, 0.0, -L0 - Ltot - b.car_runby_m - rho_c]
        spec.geom("cw_buffer").pos = [r, 0.0, -(L0 + Ltot) - b.counterweight_runby_m - rho_w]
    return spec


#: Impedance of the buffer contacts (MuJoCo's smallest, mjMINIMP): the contact force is then
#: the direct spring–damper of solref to a relative error of ~1e-4 (see set_buffer_contacts).
BUFFER_IMPEDANCE = 1e-4


def set_buffer_contacts(model: mujoco.MjModel, params: HoistParams, load_kg: float) -> None:
    """Set the buffer pairs' solref/solimp so that MuJoCo's contact force is the linear
    buffer max(0, k·x + c·ẋ) of ``[buffers]`` (docs/events_model.md §3).

    A frictionless contact with impedance d (solimp dmin = dmax = d) and direct solref
    (−κ, −β) has stiffness K = κ/d², damping B = β/d and regulariser R = (1 − d)/d·Â (Â the
    compile-time inverse weight, ``body_invweight0``). Alone, its force is
    f = (a_ref − a0)/(A + R) with a_ref = −B·v − d·K·r (r = −x the penetration, v = −ẋ),
    A = 1/m the true inverse mass. So f = (κ/d·x + β/d·ẋ)/(A + R) − a0/(A + R), and
    κ = k·d·(A + R), β = c·d·(A + R) give f = k·x + c·ẋ − a0/(A + R): the last term is
    d·m̂·a0 ≈ 4 N for the car in free fall (m̂ = 1/Â), 4e-5 of a 1e5 N buffer force. A is
    taken at the buffer position (rope masses at the car's and the counterweight's strike);
    the solver clamps f ≥ 0 (unilateral).
    """
    b = params.buffers
    assert b is not None
    ropes = RopeModel(params, load_kg)
    d = BUFFER_IMPEDANCE
    for pair, body, q4 in (("car_buffer_contact", "car",
                            -params.rope.travel_m - b.car_runby_m),
                           ("cw_buffer_contact", "counterweight", b.counterweight_runby_m)):
        m2, m3 = (float(x) for x in ropes.side_masses(q4))
        A = 1.0 / (m2 if body == "car" else m3)
        A_hat = float(model.body_invweight0[model.body(body).id, 0])
        R = (1.0 - d) / d * A_hat
        i = model.pair(pair).id
        model.pair_solref[i] = [-b.stiffness_N_m * d * (A + R), -b.damping_N_s_m * d * (A + R)]
        model.pair_solimp[i] = [d, d, 0.001, 0.5, 2.0]


#: The moving tension sheave's body and slide joint (up +), added by :func:`build_spec`.
TENSION_SHEAVE_BODY, TENSION_SHEAVE_JOINT = "tension_sheave", "tension_sheave_z"


def _add_tension_sheave(spec: mujoco.MjSpec, params: HoistParams) -> None:
    """The compensation's moving tension sheave (``sheave_model = "moving"``), if any: a body
    of its mass on a vertical slide joint in the pit, centred between car and counterweight
    ``hang_below_m`` below the bottom landing (the drawing's place; the dynamics do not
    depend on it). Its ropes and tie-down are forces the callback applies from the laws
    (:func:`~hoisttwin.plant.core.mujoco_step.tension_sheave_step`), not tendons: the loop
    couples three joints, is tension-only with damping only while taut, and the stop is
    one-sided — a tendon's spring would need the same switching per step, and a contact
    could not be the stop's law exactly."""
    law = tension_sheave_law(params)
    if law is None:
        return
    L0, Ltot = params.rope.length_beyond_travel_m, params.rope.travel_m
    body = spec.worldbody.add_body(
        name=TENSION_SHEAVE_BODY,
        pos=[0.0, 0.0, -(L0 + Ltot) - params.compensation.hang_below_m])
    body.add_joint(name=TENSION_SHEAVE_JOINT, type=mujoco.mjtJoint.mjJNT_SLIDE,
                   axis=[0.0, 0.0, 1.0])
    r = params.machine.sheave_radius_m
    body.add_geom(name="tension_sheave_disc", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                  size=[r, 0.03, 0.0], quat=[0.7071067811865476, 0.7071067811865476, 0.0, 0.0],
                  contype=0, conaffinity=0, group=1, mass=0.0)
    _inertial(body, law.mass_kg, 1.0)


def _inertial(body: Any, mass_kg: float, inertia_kg_m2: float) -> None:
    body.explicitinertial = True
    body.mass = mass_kg
    body.ipos = [0.0, 0.0, 0.0]
    # Rotation is about y only; x/z inertias only need to satisfy the triangle inequality.
    body.inertia = [inertia_kg_m2, inertia_kg_m2, inertia_kg_m2]


class MujocoTwin:
    """Compiled MuJoCo model of one scenario, with by-name state access and the callback.

    Parameters
    ----------
    scenario : Scenario
        Validated run definition.
    timestep_s : float
        MuJoCo time step, s.
    integrator : {"Euler", "implicitfast", "RK4"}
        MuJoCo integrator.
    scene : bool
        Compile the scene (for rendering) rather than the bare mechanism.
    check_timestep : bool
        Refuse a step above :func:`speed_loop_step_limit` (off only to study divergence).
    callback : {"auto", "python", "compiled"}
        Which per-step callback runs: the Python one (:meth:`make_callback`), the same source
        compiled (:mod:`hoisttwin.plant.native`), or ``auto``: compiled unless
        :func:`~hoisttwin.plant.native.native_unsupported` names a reason, then Python.
    live_events : bool
        Keep the callback's event branch on although the scenario has no events, so that
        events (the FMU's brake commands) can be given while stepping (:meth:`set_events`).
    coupling : NoSlipCoupling, optional
        The rope–sheave coupling to install instead of the scenario's (the segmented twin's
        N-link ropes, :class:`~hoisttwin.plant.segmented.SegmentedCoupling`).
    """

    #: Integrators with which the callback runs once per step, as events need (RK4 calls
    #: it four times per step).
    EVENT_INTEGRATORS: tuple[str, ...] = ("Euler",)
    #: Integrators with which cancelling the slip joint's force holds ṡ = 0 exactly.
    SLIP_INTEGRATORS: tuple[str, ...] = ("Euler",)

    def __init__(self, scenario: Scenario, *, timestep_s: float = DEFAULT_TIMESTEP_S,
                 integrator: str = DEFAULT_INTEGRATOR, scene: bool = False,
                 check_timestep: bool = True, callback: str = "auto",
                 live_events: bool = False, coupling: NoSlipCoupling | None = None) -> None:
        if callback not in CALLBACKS:
            raise ParameterError(
                f"callback = {callback!r}: expected one of {', '.join(CALLBACKS)}")
        if integrator not in INTEGRATORS:
            raise ParameterError(
                f"integrator = {integrator!r}: expected one of {', '.join(INTEGRATORS)}")
        self.scenario = scenario
        p = scenario.params
        h_max = speed_loop_step_limit(p, integrator)
        if not 0.0 < timestep_s or (check_timestep and timestep_s > h_max):
            raise ParameterError(
                f"timestep_s = {timestep_s!r}: expected 0 < step ≤ {h_max:.3g} s (stability "
                f"limit of the speed loop with {integrator} for Km, τ and J2 of this machine)")
        self.params = p
        self.coupling = coupling if coupling is not None else make_coupling(scenario.coupling,
                                                                            p)
        #: The slip coupling, or None (no slip degree of freedom).
        self.slip: SlipCoupling | None = (self.coupling if self.coupling.has_slip
                                          else None)
        if self.slip is not None and integrator not in self.SLIP_INTEGRATORS:
            # The stick phase holds ṡ at exactly 0 by cancelling the slip joint's force in
            # the callback, which MuJoCo calls once per step only with Euler (four times per
            # step with RK4; implicitfast couples the dofs through the implicit damping).
            raise ParameterError(f"integrator = {integrator!r}: the slip coupling runs with "
                                 f"{' or '.join(self.SLIP_INTEGRATORS)} only")
        if (scenario.events or live_events) and integrator not in self.EVENT_INTEGRATORS:
            # The callback holds the car and switches the drive per step; it runs once per
            # step only with Euler (four times with RK4).
            raise ParameterError(f"integrator = {integrator!r}: runs with events run with "
                                 f"{' or '.join(self.EVENT_INTEGRATORS)} only")
        # Hydraulic buffers are no contacts: MuJoCo's contact force cannot be c_h·ẋ²; the
        # callback applies the orifice law (core.mujoco_step.safety_forces) instead.
        self.hydraulic = (scenario.buffers_active and p.buffers is not None
                          and p.buffers.type == "hydraulic")
        self.spec = build_spec(p, scenario.load_kg, scene=scene, coupling=self.coupling,
                               timestep_s=timestep_s, integrator=integrator,
                               buffers=scenario.buffers_active and not self.hydraulic)
        self.spec.nuserdata = native.RECORD_SIZE  # the compiled callback's case record
        self._edit_spec(self.spec)
        self.model = self.spec.compile()
        if scenario.buffers_active and not self.hydraulic:
            set_buffer_contacts(self.model, p, scenario.load_kg)
        #: What the safety chain did in the last run (trip, gear), read back at stop().
        self.safety: dict[str, Any] = {}
        self.data = mujoco.MjData(self.model)
        self.timestep_s = timestep_s
        self.integrator = integrator
        self.ropes = RopeModel(p, scenario.load_kg)
        #: The lumped rope numbers the case record carries (also for N-link ropes).
        self.lumped_ropes = self.ropes
        self.loop = SpeedLoop.from_params(p, scenario.balance_torque_error_N_m)
        #: The controller block (docs/control.md) and its integrals ξ_ω, ξ_x (a list: indexing
        #: it in the callback yields Python floats).
        self.drive = DriveController.from_params(p, scenario.controller, scenario.load_kg)
        self.xi = [0.0, 0.0]
        mdl = self.model
        self.qadr = [int(mdl.joint(j).qposadr[0]) for j in JOINTS]
        self.dadr = [int(mdl.joint(j).dofadr[0]) for j in JOINTS]
        self.tendon_car = mdl.tendon(self.coupling.tendon_names[0]).id
        self.tendon_cw = mdl.tendon(self.coupling.tendon_names[1]).id
        self.body_car = mdl.body("car").id
        self.body_cw = mdl.body("counterweight").id
        self.act_motor = mdl.actuator("motor").id
        self.act_balance = mdl.actuator("balance").id
        self.act_adr = int(mdl.actuator_actadr[self.act_motor])
        self.energy = np.zeros(len(ENERGY_KEYS) + 1)  # + gross motor work
        self.track_energy = False
        # Where the car has left the shaft, and the message, as in the analytic model.
        self._analytic = AnalyticModel(scenario)
        #: Slip joint addresses (None without slip), stick/slip mode, mode switches of a run.
        self.slip_qadr = self.slip_dadr = None
        if self.slip is not None:
            self.slip_qadr = int(mdl.joint(SLIP_JOINT).qposadr[0])
            self.slip_dadr = int(mdl.joint(SLIP_JOINT).dofadr[0])
        self.mode = SlipCoupling.STICK
        self.switches = 0
        #: The moving tension sheave's joint addresses (None: its weight in the side masses)
        #: and half its mass, which the static side masses hold and the dynamics' do not.
        self.sheave_qadr = self.sheave_dadr = None
        self._sheave_share_kg = self._analytic._sheave_share_kg()
        if self._analytic.sheave is not None:
            self.sheave_qadr = int(mdl.joint(TENSION_SHEAVE_JOINT).qposadr[0])
            self.sheave_dadr = int(mdl.joint(TENSION_SHEAVE_JOINT).dofadr[0])
        # -- events (plant.events; docs/events_model.md) ----------------------------------
        #: The events as a schedule (None without events). The brake is MuJoCo's friction
        #: loss on the ``motor_gap`` tendon (q3 − q2, rotor against stator), set per step to
        #: the torque available; its friction constraint is made stiff (timeconst 2h,
        #: impedance 0.9999) so that it holds with a creep of ~1e-7 rad/s.
        self.plan: EventPlan | None = EventPlan(scenario.events, p.brake) \
            if scenario.events or live_events else None
        self.tendon_gap = mdl.tendon("motor_gap").id
        if self.plan is not None:
            mdl.tendon_solref_fri[self.tendon_gap] = [2.0 * timestep_s, 1.0]
            mdl.tendon_solimp_fri[self.tendon_gap] = [0.9999, 0.9999, 0.001, 0.5, 2.0]
        if self.plan is None and not self._can_constrain():
            # No constraint can arise in this run (the brake's friction loss is set only with
            # events, contacts only with mechanical buffers): skip MuJoCo's constraint stage,
            # ~6 % of a lumped step. With nefc = 0 the step is the same arithmetic.
            mdl.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        #: Which callback :meth:`run` installs ("python" or "compiled"), and why not compiled.
        self.fallback_reason = None if callback == "python" else native.native_unsupported(self)
        if callback == "compiled" and self.fallback_reason is not None:
            raise ParameterError(f"callback = 'compiled': not available for this run "
                                 f"({self.fallback_reason}); expected auto or python")
        self.callback = "python" if callback == "python" or self.fallback_reason else "compiled"
        if callback == "compiled":  # asked for: compile now (once per process), fail early
            native.compile_kernel(self.data)

    def _can_constrain(self) -> bool:
        """Whether the compiled model has anything that makes a constraint: contacts, joint or
        tendon limits, equality constraints, friction loss."""
        m = self.model
        contacts = not m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        return bool(contacts or m.neq or m.jnt_limited.any() or m.tendon_limited.any()
                    or m.dof_frictionloss.any() or m.tendon_frictionloss.any())

    # -- state by name (thesis coordinates) -------------------------------------------------
    def initial_state(self) -> tuple[np.ndarray, np.ndarray, float]:
        """(q, v, M) of the scenario's initial state, the analytic model's (both backends
        start from it); with slip s = 0 and ṡ = 0 as sixth entries."""
        x = self._analytic.initial_state()
        q_names = ["q1", "q2", "q3", "q4", "q5"] + (["s"] if self.slip is not None else [])
        v_names = ["v1", "v2", "v3", "v4", "v5"] + (["vs"] if self.slip is not None else [])
        return (x[[STATE_INDEX[n] for n in q_names]], x[[STATE_INDEX[n] for n in v_names]],
                float(x[STATE_INDEX["M"]]))

    def get_state(self) -> tuple[np.ndarray, np.ndarray, float]:
        """(q1..q5, their rates, M) from the MuJoCo state; with slip q and v have the slip s
        (joint ``rope_slip``) and ṡ as a sixth entry."""
        d = self.data
        q, v = d.qpos[self.qadr], d.qvel[self.dadr]
        if self.slip is not None:
            q = np.append(q, d.qpos[self.slip_qadr])
            v = np.append(v, d.qvel[self.slip_dadr])
        return q.copy(), v.copy(), float(d.act[self.act_adr])

    def set_state(self, q: np.ndarray, v: np.ndarray, M: float, time_s: float = 0.0) -> None:
        """Write thesis coordinates into MuJoCo and set rope properties for this state.

        ``q``, ``v``: q1..q5 and their rates, with slip optionally s and ṡ as a sixth entry
        (0 if left out).
        """
        d = self.data
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        d.qpos[self.qadr] = q[:5]
        d.qvel[self.dadr] = v[:5]
        if self.slip is not None:
            d.qpos[self.slip_qadr] = q[5] if q.size > 5 else 0.0
            d.qvel[self.slip_dadr] = v[5] if v.size > 5 else 0.0
        d.act[self.act_adr] = M
        d.time = time_s
        self.set_ropes(float(q[3]), self.coupling.elongations(q))

    def set_ropes(self, q4: float, elongations: tuple[float, float] = (1.0, 1.0)
                  ) -> tuple[float, float]:
        """Set tendon stiffness/damping and body masses for car position ``q4`` (m).

        ``elongations`` (car, cw side, m) switch each rope's damping off while it is slack
        (tension-only ropes; the spring's dead band handles the stiffness). Returns the side
        masses (m2, m3) in kg.
        """
        kc, kw, cc, cw, m2, m3 = self.ropes.at(q4)
        mdl = self.model
        mdl.tendon_stiffness[self.tendon_car] = kc
        mdl.tendon_stiffness[self.tendon_cw] = kw
        mdl.tendon_damping[self.tendon_car] = cc if elongations[0] > 0.0 else 0.0
        mdl.tendon_damping[self.tendon_cw] = cw if elongations[1] > 0.0 else 0.0
        share = self._sheave_share_kg  # 0 unless the sheave moves (AnalyticModel's record)
        mdl.body_mass[self.body_car] = m2 - share
        mdl.body_mass[self.body_cw] = m3 - share
        return m2, m3

    def accelerations(self, q: np.ndarray, v: np.ndarray, M: float,
                      time_s: float = 0.0, mode: int | None = None,
                      sheave: tuple[float, float] | None = None) -> tuple[np.ndarray, float]:
        """MuJoCo's q̈ (thesis coordinates) and dM/dt at a state — the derivative-level check.

        With slip, ``q`` and ``v`` carry s and ṡ as a sixth entry, q̈ has s̈ as its sixth, and
        the friction on the slip joint is the one the callback applies in ``mode``
        (:attr:`SlipCoupling.STICK <hoisttwin.plant.ropes.SlipCoupling.STICK>` by default:
        whatever holds the rope, so s̈ = 0). With the moving tension sheave, ``sheave`` is
        its (y_ts in m, v_ts in m/s) (at rest on the loop if not given), the loop's and the
        stop's forces are applied as the callback applies them, and q̈ ends with ÿ_ts.
        """
        self.set_state(q, v, M, time_s)
        if self.sheave_qadr is not None:
            y, vy = sheave if sheave is not None else (
                float(self._analytic.initial_state()[lumped.I_SHEAVE]), 0.0)
            self.data.qpos[self.sheave_qadr] = y
            self.data.qvel[self.sheave_dadr] = vy
        m2, m3 = self.ropes.side_masses(float(q[3]))
        d = self.data
        d.ctrl[self.act_motor] = self.loop.speed_command(
            self.scenario.reference.speed_at(time_s), float(v[2]))
        d.ctrl[self.act_balance] = self.loop.balance_torque(float(m2), float(m3))
        # The callback is not installed here: ctrl is written above, so mj_forward reads it.
        # actearly makes the force use the *next* filter state M + (ctrl − M)(1 − e^(−h/τ)),
        # a property of the discrete step, not of the equations; switch it off so that the
        # torque is the state's M, as in eq. (11).
        early = int(self.model.actuator_actearly[self.act_motor])
        self.model.actuator_actearly[self.act_motor] = 0
        try:
            d.qfrc_applied[:] = 0.0
            if self.sheave_qadr is not None:  # the callback's law (mujoco_step), as Python
                R = d.userdata
                self.write_record()
                T = mujoco_step.tension_sheave_step(R, R.view(np.int64), d.qpos, d.qvel,
                                                    d.qfrc_applied)[0]
                d.qfrc_applied[self.dadr[3]] = -T
                d.qfrc_applied[self.dadr[4]] = T
            mujoco.mj_forward(self.model, d)
            if self.slip is not None:
                # The friction of ``mode`` from the tendon forces of this evaluation, as the
                # callback applies it; then evaluate again with it.
                d.qfrc_applied[self.slip_dadr] = self._slip_force(
                    self.slip.STICK if mode is None else mode)
                mujoco.mj_forward(self.model, d)
        finally:
            self.model.actuator_actearly[self.act_motor] = early
        dadr = self.dadr if self.slip is None else [*self.dadr, self.slip_dadr]
        if self.sheave_qadr is not None:
            dadr = [*dadr, self.sheave_dadr]
        return d.qacc[dadr].copy(), float(d.act_dot[self.act_adr])

    def rope_tensions(self) -> tuple[float, float]:
        """(T_car, T_cw) in N as MuJoCo applies them at the current evaluation.

        From the tendon state and the stiffness/damping in force: k·max(e, 0) + c·ė (the
        spring's dead band below zero elongation; c is 0 while the rope is slack).
        """
        mdl, d = self.model, self.data
        out = []
        for t in (self.tendon_car, self.tendon_cw):
            e = float(d.ten_length[t])
            out.append(float(mdl.tendon_stiffness[t]) * (e if e > 0.0 else 0.0)
                       + float(mdl.tendon_damping[t]) * float(d.ten_velocity[t]))
        return out[0], out[1]

    def _slip_force(self, mode: int) -> float:
        """The force on the slip joint in ``mode`` at the current evaluation, N (the callback's
        law, for the checks): stick: −(passive force), so s̈ = 0; slide σ: −σ·F_k."""
        assert self.slip is not None
        if mode == self.slip.STICK:
            return -float(self.data.qfrc_passive[self.slip_dadr])
        return self.slip.friction_force(mode, *self.rope_tensions())

    # -- the per-step callback ------------------------------------------------------------
    def write_record(self) -> tuple[np.ndarray, ...]:
        """Write the case record (:mod:`hoisttwin.plant.core.record`) into ``d->userdata``.

        Both callbacks read their parameters and keep their states (stick/slip mode and
        switches, ξ, energies, the held car) there. Call after ``mj_resetData`` (which clears
        ``userdata``) and after the state and the stick/slip mode are set for the run.
        Returns the tables the callback reads (reference segments, ripple, phase table);
        they must stay alive while the twin steps.
        """
        d = self.data
        R = d.userdata
        I = R.view(np.int64)
        R[:] = 0.0
        p, loop, ro, drive = self.params, self.loop, self.lumped_ropes, self.drive
        m = p.machine
        h = self.timestep_s
        tables = (*profile_tables(self.scenario.reference),
                  ripple_table(p.drive.ripple_terms()), *phase_table(self.plan))
        imb = m.imbalance_mass_kg * m.imbalance_eccentricity_m
        buf = p.buffers if self.scenario.buffers_active else None
        plan = self.plan
        # The governor watches in runs with events (as the analytic model).
        sg = p.safety_gear if plan is not None else None
        ints = {
            "N_STARTS": tables[0].size, "NRIP": tables[3].shape[0], "NPH": tables[4].size,
            "NQ": self.model.nq, "NV": self.model.nv, "NU": self.model.nu, "NA": self.model.na,
            "NTEN": self.model.ntendon, "NBODY": self.model.nbody,
            "I3": self.qadr[2], "I4": self.qadr[3], "I5": self.qadr[4],
            "TC": self.tendon_car, "TW": self.tendon_cw, "TG": self.tendon_gap,
            "BC": self.body_car, "BW": self.body_cw, "AM": self.act_motor,
            "AB": self.act_balance, "AA": self.act_adr,
            "JS": self.slip_dadr if self.slip is not None else 0,
            "SLIP": self.slip is not None, "TRACK": self.track_energy,
            "TD": self._analytic.P[lumped.P_TD] != 0.0,
            "EXCITE": imb != 0.0 or tables[3].shape[0] > 0, "THESIS": drive.kind == "thesis",
            "POSLOOP": drive.kx != 0.0 or drive.kxi != 0.0, "EVENTS": plan is not None,
            "BUFFERS": buf is not None, "MODE": self.mode, "SWITCHES": self.switches,
            "BTYPE": self.hydraulic, "TRIPPED": 0, "GEAR": 0,
            "TS": self.sheave_qadr is not None, "ITS": self.sheave_qadr or 0,
            "JTS": self.sheave_dadr or 0,
        }
        for name, j in zip(("J1", "J2", "J3", "J4", "J5"), self.dadr, strict=True):
            ints[name] = j
        floats = {
            "RADIUS": loop.sheave_radius_m, "G": loop.gravity_m_s2,
            "RG": loop.sheave_radius_m * loop.gravity_m_s2, "ERR": loop.balance_torque_error_N_m,
            "H": h, "C1": m.support_damping_N_s_per_m,
            "C2": m.support_rotational_damping_N_m_s_per_rad,
            "RHOA": ro.rho_A_kg_m, "EA": ro.EA_N, "DPS": ro.damping_per_stiffness_s,
            "LBEYOND": ro.L0_m, "LTOT": ro.travel_m,
            # the analytic model's (the static side masses less half a moving sheave each)
            "M2FIX": self._analytic.P[lumped.P_M2FIX], "M3FIX": self._analytic.P[lumped.P_M3FIX],
            "FILT": 1.0 - math.exp(-h / loop.time_constant_s),
            "IMB": imb, "TAU": drive.time_constant_s,
            "GAIN_S": self.slip.static_gain if self.slip is not None else 0.0,
            "GAIN_K": self.slip.kinetic_gain if self.slip is not None else 0.0,
            "TSHIFT": 0.0 if self.integrator == "RK4" else 0.5 * h,
            "KP": drive.kp, "KI": drive.ki, "KX": drive.kx, "KXI": drive.kxi,
            "TLIM": drive.torque_limit_N_m, "RH": drive.torque_rate_limit_N_m_s * h,
            "BRAKE_T": plan.brake_torque_N_m if plan is not None else 0.0,
            "BRAKE_RISE": plan.rise_s if plan is not None else 0.0,
            "BRAKE_KIN": plan.kinetic_ratio if plan is not None else 1.0,
            "W_STICK": BRAKE_SLIDING_SPEED_RAD_S,
            "KB": buf.stiffness_N_m if buf is not None else 0.0,
            "CB": buf.damping_N_s_m if buf is not None else 0.0,
            "ZC": -ro.travel_m - buf.car_runby_m if buf is not None else 0.0,
            "ZW": buf.counterweight_runby_m if buf is not None else 0.0,
            "RR": ro.ratio, "HC": ro.hang_car_kg_m, "HW": ro.hang_cw_kg_m,
            # The tie-down's law as the analytic model has it (one source).
            **{k: self._analytic.P[getattr(lumped, f"P_{k}")] for k in ("TDE0", "TDK", "TDC")},
            "CHC": buf.car_orifice_N_s2_m2 if buf is not None else 0.0,
            "CHW": buf.counterweight_orifice_N_s2_m2 if buf is not None else 0.0,
            "SC": buf.car_stroke_m if buf is not None else 1.0,
            "SW": buf.counterweight_stroke_m if buf is not None else 1.0,
            "GEAR_DELAY": sg.response_delay_s if sg is not None else 0.0,
            "BRAKE_DELAY": plan.delay_s if plan is not None else 0.0,
            **safety_record(sg, self.scenario),
            # the moving tension sheave's law as the analytic model has it (one source)
            **{k: self._analytic.P[getattr(lumped, f"P_{k}")]
               for k in ("TSM", "TSE0", "TSK", "TSC", "TSY0", "TSSK", "TSSC")},
        }
        more_ints, more_floats = self._record_extra()
        ints.update(more_ints)
        floats.update(more_floats)
        if drive.sheave_radius_m != loop.sheave_radius_m:  # one r for both, as in the params
            raise RuntimeError("controller and speed loop radii differ")
        for name, value in ints.items():
            I[getattr(rec, name)] = int(value)
        for name, value in floats.items():
            R[getattr(rec, name)] = float(value)
        if plan is not None:
            # The brake's friction loss at the start (the callback sets it one step ahead).
            k = phase_index(tables[4], d.time)
            self.model.tendon_frictionloss[self.tendon_gap] = brake_capacity(
                d.time, tables[5][k, 3], plan.rise_s, plan.brake_torque_N_m)
        return tables

    def _edit_spec(self, spec: mujoco.MjSpec) -> None:
        """Change the spec before it is compiled (none here; the segmented twin's hook)."""

    def _record_extra(self) -> tuple[dict[str, int], dict[str, float]]:
        """More case-record fields (none here; the segmented twin's N-link ropes)."""
        return {}, {}

    def make_callback(self, tables: tuple[np.ndarray, ...]) -> Any:
        """The Python ``mjcb_control``: :mod:`hoisttwin.plant.core.mujoco_step` run as Python
        on memoryviews of MuJoCo's arrays (indexing one yields a Python float, ~3x cheaper
        than a numpy scalar); the compiled callback (:mod:`hoisttwin.plant.native`) runs the
        same functions compiled. Needs the record written (:meth:`write_record`)."""
        d, mdl = self.data, self.model
        R = memoryview(d.userdata)
        I = memoryview(d.userdata.view(np.int64))
        arrays = tuple(memoryview(a) for a in (
            d.qpos, d.qvel, d.ctrl, d.act, d.ten_length, d.ten_velocity,
            mdl.tendon_stiffness, mdl.tendon_damping, mdl.tendon_frictionloss,
            d.qfrc_passive, d.qfrc_applied, d.qfrc_bias, mdl.body_mass))
        qvel, bmass = arrays[1], arrays[12]
        pht, phf = tables[4], tables[5]
        before, step = mujoco_step.before_step, mujoco_step.control_step
        fwd_velocity = mujoco.mj_fwdVelocity
        if int(I[rec.SEG]) == 0:
            def callback(_m: Any, _d: Any) -> None:
                t = d.time
                if before(R, I, t, qvel, bmass, pht, phf):
                    fwd_velocity(mdl, d)
                step(R, I, t, *arrays, *tables)

            return callback
        # N-link ropes: core.mujoco_step.segment_ropes after the step, as the compiled entry
        seg_arrays = (*(arrays[i] for i in (0, 1, 4, 5, 6, 7, 10, 12)),
                      memoryview(mdl.body_inertia.reshape(-1)),
                      memoryview(d.xfrc_applied.reshape(-1)))
        seg = mujoco_step.segment_ropes

        def seg_callback(_m: Any, _d: Any) -> None:
            t = d.time
            if before(R, I, t, qvel, bmass, pht, phf):
                fwd_velocity(mdl, d)
            step(R, I, t, *arrays, *tables)
            seg(R, I, *seg_arrays)

        return seg_callback

    # -- a stepping session: start → advance … → stop (run, the FMU) ----------------------
    def start(self, x0: tuple[np.ndarray, np.ndarray, float], t0_s: float = 0.0, *,
              hold: bool = True) -> None:
        """Begin stepping from ``x0`` = (q, v, M) at ``t0_s`` (s): state, record, callback.

        With slip, q and v carry s and ṡ as a sixth entry; the session starts in the mode
        :meth:`SlipCoupling.mode_after <hoisttwin.plant.ropes.SlipCoupling.mode_after>` gives
        at ``x0``. ``hold=True`` installs the per-step callback and MuJoCo's warning handler
        (both process-global) until :meth:`stop`, as one run needs; ``hold=False`` installs
        them only inside each :meth:`advance`, so that sessions of several twins (several
        FMU instances in one process) can interleave. Call :meth:`stop` when done.
        """
        q0, v0, M0 = x0
        mujoco.mj_resetData(self.model, self.data)
        self.set_state(q0, v0, M0, float(t0_s))
        if self.sheave_qadr is not None:  # at rest on the loop, as the analytic start
            self.data.qpos[self.sheave_qadr] = self._analytic.initial_state()[lumped.I_SHEAVE]
            self.data.qvel[self.sheave_dadr] = 0.0
        self.energy[:] = 0.0
        self.xi[:] = [0.0, 0.0]
        self.switches = 0
        if self.slip is not None:
            mujoco.mj_forward(self.model, self.data)  # tendon state of x0 (no callback yet)
            self.mode = self.slip.mode_after(*self.rope_tensions())
        #: The stick/slip mode the session started in (sliding from the start, or not).
        self.start_mode = self.mode
        self._tables = self.write_record()  # alive while stepping
        record = self.data.userdata
        self.energy, self.xi = native.energy_view(record), native.xi_view(record)
        self._cb = (native.install(self, self._tables) if self.callback == "compiled"
                    else self.make_callback(self._tables))
        self._mj_log: list[str] = []  # MuJoCo's warnings go into our message, not a log file
        self._cause = step_cause(self.params, self.scenario.load_kg, self.timestep_s,
                                 self.integrator,
                                 speed_loop_step_limit(self.params, self.integrator))
        self._qadr_all = self.qadr if self.slip is None else [*self.qadr, self.slip_qadr]
        self._dadr_all = self.dadr if self.slip is None else [*self.dadr, self.slip_dadr]
        self._ref_position_m: float | None = None  # the external reference's x_ref, m
        self._hold = hold
        self._installed = False
        self._session = True
        if hold:
            self._install()

    def _require_session(self, what: str) -> None:
        if not getattr(self, "_session", False):
            raise RuntimeError(f"MujocoTwin.{what}: no stepping session (call start first)")

    def _install(self) -> None:
        self._warn_handler = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(self._mj_log.append)
        if self.callback == "python":
            mujoco.set_mjcb_control(self._cb)
        else:  # shared by concurrent compiled runs (threads): installed while any runs
            native.acquire(self._cb)
        self._installed = True

    def _uninstall(self) -> None:
        if not self._installed:
            return
        self._installed = False
        if self.callback == "python":
            mujoco.set_mjcb_control(None)
        else:
            native.release()
        mujoco.set_mju_user_warning(self._warn_handler)

    def advance(self, t_to_s: float, recorded: tuple | None = None) -> int:
        """Step the session to ``t_to_s`` (s, a whole number of time steps ahead); the steps.

        ``recorded`` (times, q, v, M so far) only sharpens the divergence message.

        Raises
        ------
        ParameterError
            If ``t_to_s`` is not a whole number (≥ 1) of time steps after the twin's time.
        MujocoDivergenceError
            On a non-finite state or a MuJoCo warning, naming the time and the likely cause.
        ShaftLimitError
            When the car has left the shaft, as the analytic model.
        """
        self._require_session("advance")
        d, h = self.data, self.timestep_s
        t_last = float(d.time)
        dt = float(t_to_s) - t_last
        k = int(round(dt / h))
        # (MuJoCo's time is a running sum: after millions of steps it is off the grid by
        # ~1e-8 s, so the check allows a thousandth of a step.)
        if k < 1 or abs(k * h - dt) > max(1e-9 * max(dt, 1.0), 1e-3 * h):
            raise ParameterError(f"step to t = {t_to_s!r} s from {t_last:.9g} s: expected a "
                                 f"whole multiple of the MuJoCo time step ({h:g} s)")
        if not self._hold:
            self._install()
        try:
            self._step(k, t_last, recorded)
        finally:
            if not self._hold:
                self._uninstall()
        interrupt.check()
        if self._ref_position_m is not None:  # the external reference, held over the steps
            self._ref_position_m += float(d.userdata[rec.VREF]) * (k * h)
        self._check_samples(np.array([float(t_to_s)]), np.array([float(d.time)]),
                            d.qpos[None, self._qadr_all], d.warning.number[None, :], 0, 1,
                            t_last, lambda _i: recorded)
        return k

    def _step(self, k: int, t_last: float, recorded: tuple | None) -> None:
        """``mj_step`` ``k`` steps; the Python callback's arithmetic errors as divergence."""
        try:
            mujoco.mj_step(self.model, self.data, nstep=k)
        except ArithmeticError as exc:
            raise self._callback_divergence(exc, t_last, recorded) from None

    def _callback_divergence(self, exc: ArithmeticError, t_last: float,
                             recorded: tuple | None) -> MujocoDivergenceError:
        # The Python callback's float arithmetic raises (a rope length through zero) where
        # the compiled one yields inf/NaN and MuJoCo warns: the same divergence.
        return MujocoDivergenceError(self._divergence_message(
            t_last, [], recorded, self._cause,
            what=f"non-finite value in the Python callback: {type(exc).__name__}"))

    def _check_samples(self, t_samples: np.ndarray, times: np.ndarray, qp: np.ndarray,
                       warnings: np.ndarray, i0: int, i1: int, t_before: float,
                       recorded: Any) -> None:
        """Raise at the first of samples ``i0 … i1 − 1`` that diverged or left the shaft.

        Rows ``i0 … i1 − 1`` after each interval: ``times`` the twin's time, ``qp`` its
        q1..q5 (and s), ``warnings`` MuJoCo's warning counters — against the intended
        ``t_samples``; ``t_before`` is the time of the last sample before ``i0``,
        ``recorded(i)`` the (times, q, v, M) before sample ``i`` for the divergence message.

        On divergence MuJoCo warns, and on some warnings resets the state and restarts time
        at 0; any of the three ends the session here instead of stepping on.
        """
        d, h = self.data, self.timestep_s
        q4 = qp[:, 3]
        bad = (~np.isfinite(qp).all(axis=1) | (np.abs(times - t_samples[i0:i1]) > 0.5 * h)
               | warnings.any(axis=1))
        out = ~((self._analytic.q4_min < q4) & (q4 < self._analytic.q4_max))
        if not (bad.any() or out.any()):
            return
        j = int(np.argmax(bad)) if bad.any() else q4.size
        if out.any() and int(np.argmax(out)) < j:
            k = int(np.argmax(out))
            raise self._analytic.shaft_error(float(times[k]), float(q4[k]))
        # (Building the per-warning wrappers costs ~135 µs: only here, on failure.)
        names = [mujoco.mjtWarning(w).name for w, x in enumerate(d.warning) if x.number]
        t_ok = t_before if j == 0 else float(t_samples[i0 + j - 1])
        raise MujocoDivergenceError(self._divergence_message(t_ok, names, recorded(i0 + j),
                                                             self._cause))

    def set_speed_reference(self, speed_m_s: float | None) -> None:
        """Follow an external car-speed reference (m/s, up +) from now on, held until the
        next call; None: the scenario's reference again (at its own time).

        The callback reads it from the record (``VREF_ON``, ``VREF``) instead of the profile;
        the reference position the outputs compare with is then its integral, continued
        from the profile's position where the external reference took over.
        """
        self._require_session("set_speed_reference")
        R = self.data.userdata
        I = R.view(np.int64)
        if speed_m_s is None:
            I[rec.VREF_ON] = 0
            R[rec.VREF] = 0.0
            self._ref_position_m = None
            return
        if not math.isfinite(speed_m_s):
            raise ParameterError(f"speed reference = {speed_m_s!r}: expected a finite speed "
                                 "in m/s")
        if self._ref_position_m is None:
            self._ref_position_m = float(self.scenario.reference.position_at(self.data.time))
        I[rec.VREF_ON] = 1
        R[rec.VREF] = float(speed_m_s)

    def set_events(self, events: Any) -> None:
        """Replace the session's events (the brake commands of the FMU) while stepping.

        ``events`` as :func:`~hoisttwin.plant.events.validate_events` takes them; those
        before the twin's time must be the ones already in force (the schedule is rebuilt
        from the whole list, so the past stays as it was). The twin must have been built
        with ``live_events=True`` (or with events), so that the callback's event branch is on.
        """
        self._require_session("set_events")
        if self.plan is None:
            raise RuntimeError("set_events: the twin was built without live_events")
        ev = validate_events(events, self.scenario.duration_s)
        self.scenario = dataclasses.replace(self.scenario, events=ev)
        self.plan = EventPlan(ev, self.params.brake)
        pht, phf = phase_table(self.plan)
        self._tables = (*self._tables[:4], pht, phf)
        I = self.data.userdata.view(np.int64)
        I[rec.NPH] = pht.size
        if self.callback == "compiled":
            native.install(self, self._tables)  # the new tables' addresses
        else:
            self._cb = self.make_callback(self._tables)
            if self._installed:
                mujoco.set_mjcb_control(self._cb)
        # The callback set the brake's friction loss for this instant from the old schedule.
        t = float(self.data.time)
        cap = brake_capacity(t, phf[phase_index(pht, t), 3], self.plan.rise_s,
                             self.plan.brake_torque_N_m)
        w = float(self.data.qvel[self.dadr[2]] - self.data.qvel[self.dadr[1]])
        ws = BRAKE_SLIDING_SPEED_RAD_S
        self.model.tendon_frictionloss[self.tendon_gap] = (
            cap if -ws < w < ws else self.plan.kinetic_ratio * cap)

    def outputs(self) -> dict[str, float]:
        """The run's columns (:data:`~hoisttwin.plant.result.ALL_COLUMNS` names) at the
        twin's current time, derived by :func:`~hoisttwin.plant.result.make_result` from
        the state, as a run derives them at its samples."""
        self._require_session("outputs")
        t = np.array([float(self.data.time)])
        q, v, M = self.get_state()
        reference = None
        if self._ref_position_m is not None:
            # The external reference is held constant over each step: no acceleration.
            reference = {"position_m": np.array([self._ref_position_m]),
                         "speed_m_s": np.array([float(self.data.userdata[rec.VREF])]),
                         "accel_m_s2": np.zeros(1)}
        energy = {k: np.array([x if self.track_energy else np.nan])
                  for k, x in zip((*ENERGY_KEYS, "W_motor_gross"), self.energy, strict=True)}
        drive = {"xi_speed": np.array([self.xi[0]]), "xi_position": np.array([self.xi[1]])}
        res = make_result(self.scenario, "mujoco", t, q[None, :], v[None, :], np.array([M]),
                          energy, {}, 0.0, drive_states=drive, reference=reference,
                          sheave=self.sheave_state())
        return {name: float(col[0]) for name, col in res.columns.items()}

    def sheave_state(self) -> dict[str, np.ndarray] | None:
        """The moving tension sheave's ``y_ts`` (m) and ``v_ts`` (m/s) now, as arrays of one
        (:func:`~hoisttwin.plant.result.make_result`'s ``sheave``); None without it."""
        if self.sheave_qadr is None:
            return None
        return {"y_ts": np.array([float(self.data.qpos[self.sheave_qadr])]),
                "v_ts": np.array([float(self.data.qvel[self.sheave_dadr])])}

    def stop(self) -> None:
        """End the session: uninstall the callback and read back its integrated state
        (stick/slip mode, switches, energies, ξ). Safe to call twice."""
        if not getattr(self, "_session", False):
            return
        self._session = False
        self._uninstall()
        back = native.read_back(self.data.userdata)  # the state the callback integrated
        self.mode, self.switches = back["mode"], back["switches"]
        R = self.data.userdata
        I = R.view(np.int64)
        self.safety = {}
        if int(I[rec.TRIPPED]) != 0:
            down = int(I[rec.TRIPPED]) == -1
            v_trip = float(R[rec.V_TRIP])
            self.safety = {"kind": "ucm" if int(I[rec.TRIPPED]) == 2 else "overspeed",
                           "trip_s": float(R[rec.T_TRIP]), "trip_speed_m_s": v_trip,
                           "direction": "down" if v_trip < 0.0 else "up",
                           "gear_engage_s": (float(R[rec.T_TRIP] + R[rec.GEAR_DELAY]) if down
                                             else None)}
            if int(I[rec.GEAR]) == 2:
                self.safety["gear_stop_s"] = float(R[rec.T_GEAR_STOP])
        self.energy, self.xi = back["energy"], [float(x) for x in back["xi"]]

    def run(self, t_samples: np.ndarray, x0: tuple[np.ndarray, np.ndarray, float],
            progress: Any = None,
            record_changes: Sequence[tuple[float, str, float]] = ()) -> dict[str, np.ndarray]:
        """Step from ``x0`` and record the thesis coordinates at ``t_samples`` (s).

        ``record_changes`` are (t_s, field, value): from the first sample at or after t_s
        on, the case record's ``field`` (:mod:`hoisttwin.plant.core.record`, e.g. ``M2FIX``,
        the car side's fixed mass in kg, which the callback writes into the car body's mass
        every step) holds ``value`` — a plant that changes during the run (a fault).

        A session (:meth:`start`, :meth:`advance` per sample, :meth:`stop`). With slip,
        ``x0``'s q and v carry s and ṡ as a sixth entry and so do the recorded ``q``, ``v``;
        the run counts its mode switches (``switches``).

        Raises
        ------
        MujocoDivergenceError
            On a non-finite state or a MuJoCo warning, naming the time and the likely cause.
        ShaftLimitError
            When the car has left the shaft (checked at every sample), as the analytic model.
        """
        h = self.timestep_s
        dts = np.diff(t_samples)
        n_steps = np.rint(dts / h).astype(int)
        off = (np.abs(n_steps * h - dts) > 1e-9 * np.maximum(dts, 1.0)) | (n_steps < 1)
        if off.any():
            # Only the last interval off: the duration is not on the sample grid.
            field, value = (("duration_s", float(t_samples[-1])) if dts.size > 1
                            and not off[:-1].any() else ("sample_interval_s", float(dts[0])))
            raise ParameterError(f"{field} = {value:g}: expected a whole multiple of the MuJoCo "
                                 f"time step ({h:g} s), e.g. 0.005 s")
        q0, v0, M0 = x0
        n = t_samples.size
        ncol = 5 if self.slip is None else 6
        Q, V = np.empty((n, ncol)), np.empty((n, ncol))
        Ms, E = np.empty(n), np.empty((n, self.energy.size))
        Xi = np.zeros((n, 2))  # controller integrals ξ_ω, ξ_x
        S = np.zeros((n, 2))  # the moving tension sheave's y_ts, v_ts (zeros without it)
        Q[0], V[0], Ms[0] = q0, v0, M0
        E[0] = 0.0
        d, mdl = self.data, self.model
        self.start(x0, float(t_samples[0]))
        try:
            qadr, dadr, aa = self._qadr_all, self._dadr_all, self.act_adr
            its, jts = self.sheave_qadr, self.sheave_dadr
            if its is not None:
                S[0] = d.qpos[its], d.qvel[jts]
            limits = self._analytic.limits
            step_count = 0
            ks = [int(x) for x in n_steps]
            # Blocks of samples stepped without Python work between them (a sample costs
            # the mj_step call and four row copies, ~3 µs, against ~25 µs with the checks
            # of advance per sample); the checks, the health check, the signal flag and the
            # progress run per block: at most 200 samples (1 s at 5 ms) and ~8000 steps.
            block = max(1, min(200, 8000 // max(max(ks), 1)))
            qpos, qvel, act, R = d.qpos, d.qvel, d.act, d.userdata
            QP, QV = np.empty((block, mdl.nq)), np.empty((block, mdl.nv))
            A, U, T = np.empty((block, mdl.na)), np.empty((block, 8)), np.empty(block)
            warn = d.warning.number  # a live view of MuJoCo's warning counters
            W = np.empty((block, warn.size), dtype=warn.dtype)
            u0, u1 = rec.XI0, rec.W0 + rec.N_ENERGY  # ξ_ω, ξ_x, then the energies
            assert u1 - u0 == 2 + self.energy.size
            # record_changes: applied before the first interval that starts at or after t_s.
            pending = sorted((max(int(np.searchsorted(t_samples, float(tc))), 0) + 1,
                              getattr(rec, f), float(x)) for tc, f, x in record_changes)
            step = mujoco.mj_step
            # A signal while stepping only sets a flag (a ctypes callback cannot raise);
            # it is checked after each block.
            with interrupt.deferred():
                i = 1
                while i < n:
                    while pending and pending[0][0] <= i:
                        _, slot, value = pending.pop(0)
                        R[slot] = value
                    j = min(n, i + block)
                    if pending:
                        j = min(j, max(pending[0][0], i + 1))

                    def recorded(r: int) -> tuple:
                        return (t_samples[:r], Q[:r], V[:r], Ms[:r])

                    try:
                        for r in range(j - i):
                            step(mdl, d, nstep=ks[i - 1 + r])
                            QP[r] = qpos
                            QV[r] = qvel
                            A[r] = act
                            U[r] = R[u0:u1]
                            T[r] = d.time
                            W[r] = warn
                    except ArithmeticError as exc:
                        raise self._callback_divergence(exc, float(t_samples[i - 1 + r]),
                                                        recorded(i + r)) from None
                    m = j - i
                    Q[i:j] = QP[:m][:, qadr]
                    V[i:j] = QV[:m][:, dadr]
                    Ms[i:j] = A[:m, aa]
                    Xi[i:j] = U[:m, :2]
                    E[i:j] = U[:m, 2:]
                    if its is not None:
                        S[i:j, 0], S[i:j, 1] = QP[:m, its], QV[:m, jts]
                    interrupt.check()
                    self._check_samples(t_samples, T[:m], Q[i:j], W[:m], i, j,
                                        float(t_samples[i - 1]), recorded)
                    # finite but absurd: the run failed (health)
                    check_recorded(self.params, t_samples, Q, V, Ms, i - 1, j - 1,
                                   cause=self._cause, limits=limits)
                    step_count += sum(ks[i - 1:j - 1])
                    i = j
                    if progress is not None:
                        progress(float(t_samples[j - 1]))
        finally:
            self.stop()
        out = {"q": Q, "v": V, "M": Ms, "steps": step_count, "switches": self.switches,
               "xi_speed": Xi[:, 0], "xi_position": Xi[:, 1],
               "sheave": ({"y_ts": S[:, 0], "v_ts": S[:, 1]} if self.sheave_qadr is not None
                          else None)}
        for j, key in enumerate((*ENERGY_KEYS, "W_motor_gross")):
            out[key] = E[:, j] if self.track_energy else np.full(n, np.nan)
        return out

    def _divergence_message(self, t_last_ok: float, warned: list[str],
                            recorded: tuple | None = None, cause: str | None = None,
                            what: str | None = None) -> str:
        """One line: when, what MuJoCo said (or ``what`` went wrong), and the likely cause
        (plant.health): a time step too large for a subsystem, else the quantity nearest its
        bound before the blow-up."""
        log = getattr(self, "_mj_log", [])
        if what is None:
            what = f"MuJoCo warning {', '.join(warned)}" if warned else "non-finite state"
            if log:  # the first warning's text (the cause; a reset clears the counters)
                what = "MuJoCo warning"
        if log:
            what += f": {' '.join(log[0].split())}"
        if cause is None and recorded is not None and len(recorded[0]):
            t, Q, V, Ms = recorded
            q, v = np.asarray(Q), np.asarray(V)
            # The last recorded rows, with a NaN row appended: the health check then reads
            # the cause from the last finite state.
            nan = np.full((1, q.shape[1]), np.nan)
            msg = check_trajectory(self.params, np.append(t[-50:], t_last_ok), np.vstack(
                [q[-50:, :5], nan[:, :5]]), np.vstack([v[-50:, :5], nan[:, :5]]),
                np.append(Ms[-50:], np.nan))
            if msg is not None:
                cause = msg.split("most likely cause: ", 1)[-1]
        cause = cause or (f"the time step {self.timestep_s:g} s (speed loop stable below "
                          f"{speed_loop_step_limit(self.params, self.integrator):.3g} s with "
                          f"{self.integrator}) or parameters far outside the thesis machine")
        return (f"MuJoCo simulation diverged between t = {t_last_ok:.4f} s and the next sample "
                f"({what}); most likely cause: {cause}")


def simulate_mujoco(scenario: Scenario, *, progress: bool = False,
                    timestep_s: float = DEFAULT_TIMESTEP_S,
                    integrator: str = DEFAULT_INTEGRATOR, track_energy: bool = False,
                    check_timestep: bool = True, callback: str = "auto",
                    record_changes: Sequence[tuple[float, str, float]] = ()) -> RunResult:
    """Run a scenario on the MuJoCo twin and return the common RunResult.

    ``track_energy`` integrates the motor, gravity, dissipated and parametric work per step in
    the callback (for the energy balance in the summary); it costs ~50 % more wall time, so it
    is off by default and the summary's energy balance is then null. ``callback`` picks the
    per-step callback (:class:`MujocoTwin`); the solver JSON records which one ran.
    ``record_changes`` change the plant during the run (:meth:`MujocoTwin.run`).
    """
    twin = MujocoTwin(scenario, timestep_s=timestep_s, integrator=integrator,
                      check_timestep=check_timestep, callback=callback)
    with_events = bool(scenario.events) or scenario.buffers_active
    twin.track_energy = track_energy
    if twin.callback == "compiled":
        native.compile_kernel(twin.data)  # once per process, outside the run's wall time
    x0 = twin.initial_state()
    t = sample_times(scenario)
    cb = stderr_progress(scenario.duration_s, f"mujoco {scenario.label}") if progress else None
    wall0 = time.perf_counter()
    out = twin.run(t, x0, progress=cb, record_changes=record_changes)
    wall = time.perf_counter() - wall0
    energy = {k: out[k] for k in (*ENERGY_KEYS, "W_motor_gross")}
    used = native.BACKEND_NAME if twin.callback == "compiled" else "Python"
    solver = {"backend": f"MuJoCo {mujoco.__version__} (models/hoist.xml), {used} callback",
              "callback": used,
              "method": integrator, "timestep_s": timestep_s, "steps": out["steps"],
              "rope_update": "every step, in mjcb_control, at the predicted next car position",
              "energy_integration": "rectangle rule per step" if track_energy else "off"}
    if record_changes:
        solver["record_changes"] = [{"time_s": float(tc), "field": f, "value": float(x)}
                                    for tc, f, x in record_changes]
    if with_events:
        solver["events"] = ("brake: friction loss on tendon motor_gap set per step; buffers: "
                            "contact pairs (solref/solimp from [buffers]); stalled car: the "
                            "car joint's forces cancelled in mjcb_control")
    if twin.safety:
        solver["safety_chain"] = dict(twin.safety)
    if twin.hydraulic:
        solver["buffers"] = ("hydraulic: the orifice law applied in mjcb_control "
                             "(qfrc_applied on car_z and cw_z)")
    if twin.fallback_reason is not None and callback == "auto":
        solver["callback_fallback"] = twin.fallback_reason
    if twin.slip is not None:
        solver["switches"] = out["switches"]
        solver["stick_slip"] = ("per step in mjcb_control: stick cancels the slip joint's "
                                "force (ṡ = 0 exactly), slide applies the kinetic capstan force")
    drive = {"xi_speed": out["xi_speed"], "xi_position": out["xi_position"]}
    if twin.sheave_qadr is not None:
        solver["tension_sheave"] = ("a body on the slide joint tension_sheave_z; the "
                                    "compensation loop and the tie-down stop as forces "
                                    "(qfrc_applied on it, car_z and cw_z) in mjcb_control")
    return make_result(scenario, "mujoco", t, out["q"], out["v"], out["M"], energy, solver, wall,
                       drive_states=drive, sheave=out["sheave"])
