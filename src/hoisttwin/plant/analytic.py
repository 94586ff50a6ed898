"""Analytic 5-DOF reference model: thesis eq. (11) + speed loop eq. (13), docs/model.md §1–3.

State vector (read it by name through :data:`STATE_INDEX`, never by position):

=====  ==========================================  =========
name   meaning                                      unit
=====  ==========================================  =========
q1     stator/frame vertical displacement (up +)    m
q2     stator/frame rotation                        rad
q3     rotor/sheave rotation (+ lifts the car)      rad
q4     car position (up +, 0 at the top landing)    m
q5     counterweight position (**down** +)          m
v1-v5  time derivatives of q1..q5                   m/s, rad/s
M      dynamic motor torque (eq. 13)                N·m
W_*    energy integrals (see below)                 J
xi_*   controller integrals (pi, cascade)           rad, m·s
=====  ==========================================  =========

Equations (docs/model.md §1), with T_c = k3·e_c + c3·ė_c, T_w = k4·e_w + c4·ė_w::

    m1 q̈1 = −k1 q1 − c1 q̇1 − T_c − T_w
    J1 q̈2 = −k2 q2 − c2 q̇2 − (M + M_bal)
    J2 q̈3 = r (T_w − T_c) + (M + M_bal)
    m2 q̈4 = T_c − m2 g
    m3 q̈5 = −T_w + m3 g
    τ  Ṁ  = Km (ω_ref − q̇3) − M

k3, k4, c3, c4, m2 and m3 follow the car position continuously
(:class:`~hoisttwin.plant.ropes.RopeModel`).

Energy integrals. Four quadrature states integrate, exactly alongside the motion, the motor
power (M+M_bal)(q̇3 − q̇2), the gravity power −m2 g q̇4 + m3 g q̇5, the dissipated power
c1 q̇1² + c2 q̇2² + c3 ė_c² + c4 ė_w² and the *parametric* power ½ṁ2 q̇4² + ½ṁ3 q̇5² +
½k̇3 e_c² + ½k̇4 e_w². The last exists because eq. (11) writes m2 q̈4 (not d(m2 q̇4)/dt) with
masses and stiffnesses that change with q4; with it, d/dt(kinetic + elastic) =
P_motor + P_gravity − P_dissipated + P_parametric holds exactly.

Solver choice (see ``docs/solvers.md``): the system is stiff and lightly damped (speed-loop
mode ≈ 1970 Hz, real pole ≈ −5.6e3 1/s, rope modes 7.5–34 Hz with ζ ≈ 0.003–0.011). The default
is LSODA (``scipy.integrate.odeint``, Fortran ODEPACK) with the Jacobian of :meth:`jac`: it runs
non-stiff Adams steps where it can and BDF steps where the stiff modes bind, its per-step
overhead is low, and it is restarted exactly at every jerk breakpoint of the reference so the
discontinuities of jerk never sit inside a step.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import odeint, solve_ivp

from hoisttwin import interrupt
from hoisttwin.plant.controller import CONTROLLER_STATES, DriveController, SpeedLoop
from hoisttwin.plant.core import lumped
from hoisttwin.plant.core.laws import governor_witness, tension, ucm_witness
from hoisttwin.plant.core.tables import profile_tables, ripple_table
from hoisttwin.plant.events import EventPlan, Phase
from hoisttwin.plant.health import (
    SimulationError,
    check_states,
    limits_for,
    solver_failed,
    too_much_work,
    work_budget,
)
from hoisttwin.plant.result import ENERGY_KEYS, RunResult, make_result
from hoisttwin.plant.ropes import (
    RopeModel,
    SlipCoupling,
    make_coupling,
    tension_sheave_law,
    tie_down_reference_m,
    tie_down_stiffness,
)
from hoisttwin.plant.safety import safety_record, trip_plan
from hoisttwin.plant.sampling import ProgressFn, sample_times, stderr_progress
from hoisttwin.plant.scenario import Scenario

__all__ = ["ShaftLimitError", "STATE_NAMES", "STATE_INDEX", "SHEAVE_STATES", "AnalyticModel",
           "SolverSettings", "equilibrium_state", "SOLVER_METHODS"]

class ShaftLimitError(SimulationError):
    """The car left the shaft (ran into the machine or into the pit): the run failed.

    ``t_s``: when, s (None if not known).
    """

    def __init__(self, message: str, t_s: float | None = None) -> None:
        super().__init__(message)
        self.t_s = t_s


STATE_NAMES: tuple[str, ...] = (
    "q1", "q2", "q3", "q4", "q5", "v1", "v2", "v3", "v4", "v5", "M", "s", "vs",
    "W_motor", "W_gravity", "W_dissipated", "W_parametric", "W_motor_gross", "W_friction",
    *CONTROLLER_STATES,
)
STATE_INDEX: dict[str, int] = {n: i for i, n in enumerate(STATE_NAMES)}
N_MECH = 13  # mechanical + drive states; then energy quadratures, then controller integrals
_N = len(STATE_NAMES)
#: The moving tension sheave's states after :data:`STATE_NAMES` (``[compensation]
#: sheave_model = "moving"``, docs/hoistway.md §3a): its position y_ts (m, up +, 0 where it
#: would hang on unstretched compensation ropes) and speed (m/s).
SHEAVE_STATES: tuple[str, ...] = ("y_ts", "v_ts")
assert lumped.I_SHEAVE == _N

#: Integration methods offered. "lsoda" (default) uses :meth:`AnalyticModel.jac`; the others exist
#: for the benchmark and for cross-checks ("rk45" is the thesis' ode45).
SOLVER_METHODS = ("lsoda", "radau", "bdf", "rk45", "lsoda-nojac")


@dataclass(frozen=True)
class SolverSettings:
    """Integrator settings.

    Attributes
    ----------
    method : str
        One of :data:`SOLVER_METHODS`.
    rtol : float
        Relative tolerance.
    atol_scale : float
        Multiplies the per-state absolute tolerances of :data:`BASE_ATOL`.
    """

    method: str = "lsoda"
    rtol: float = 1e-8
    atol_scale: float = 1.0

    def describe(self) -> dict:
        """JSON-ready description for summaries."""
        return {"method": self.method, "rtol": self.rtol, "atol_scale": self.atol_scale,
                "atol": dict(zip(STATE_NAMES, (BASE_ATOL * self.atol_scale).tolist(),
                                 strict=True)),
                "jacobian": ("central differences of the compiled right-hand side"
                             if self.method in ("lsoda", "radau", "bdf") else "none"),
                "restart_at_jerk_breakpoints": True}


#: Absolute tolerance per state, set from the resolution each output needs rather than from
#: round-off: q1 ~ 4e-7 m is resolved to 1e-10 m, q2 ~ 3e-5 rad to 1e-9 rad, positions to
#: 10 nm, M to 0.1 N·m, energies to 1 J. Tighter values on the stiff stator/drive states only
#: force the solver to resolve the 1–2 kHz modes to no purpose (measured: 10x more steps).
#: The rope slip s is resolved to 10 nm like the positions, its speed to 1e-7 m/s (a tenth of
#: the default regularisation speed, so the stick phases are resolved).
BASE_ATOL = np.array([1e-10, 1e-9, 1e-8, 1e-8, 1e-8,
                      1e-7, 1e-6, 1e-6, 1e-7, 1e-7, 1e-1, 1e-8, 1e-7,
                      1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-9, 1e-8])
# (controller integrals: ξ_ω to 1e-9 rad = 0.2 N·m through Ki = 2e8, ξ_x to 1e-8 m·s)
#: The moving tension sheave's position and speed, resolved as the car's.
SHEAVE_ATOL = np.array([1e-8, 1e-7])


def compiled_rhs() -> Callable[..., None]:
    """:func:`hoisttwin.plant.core.lumped.lumped_rhs` compiled (numba, cached on disk)."""
    from hoisttwin.plant.core import compiled

    return compiled.lumped_rhs


class AnalyticModel:
    """Right-hand side, Jacobian and initial state of eq. (11) + (13) for one scenario.

    Parameters
    ----------
    scenario : Scenario
        The validated run definition.
    """

    def __init__(self, scenario: Scenario) -> None:
        p = scenario.params
        self.scenario = scenario
        self.ropes = RopeModel(p, scenario.load_kg)
        self.loop = SpeedLoop.from_params(p, scenario.balance_torque_error_N_m)
        self.reference = scenario.reference
        m = p.machine
        self.m1 = m.frame_mass_kg
        self.J1 = m.stator_inertia_kg_m2
        # The rotor with a deflector sheave turning at the rope's speed (params.RopingParams).
        self.J2 = m.rotor_inertia_kg_m2 + p.deflector_inertia_at_rotor_kg_m2
        self.r = m.sheave_radius_m
        #: Roping ratio i (1:1 or 2:1).
        self.i = p.roping.ratio
        self.k1 = m.support_stiffness_N_per_m
        self.c1 = m.support_damping_N_s_per_m
        self.k2 = m.support_rotational_stiffness_N_m_per_rad
        self.c2 = m.support_rotational_damping_N_m_s_per_rad
        self.g = p.environment.gravity_m_s2
        self.Km = p.drive.speed_gain_N_m_s
        self.tau = p.drive.time_constant_s
        self.err = scenario.balance_torque_error_N_m
        #: The controller block (docs/control.md); ``plain`` = eq. (13) exactly.
        self.drive = DriveController.from_params(p, scenario.controller, scenario.load_kg)
        self.plain = self.drive.plain
        # Excitations (docs/control.md §6): imbalance m_u·e (kg·m), ripple Σ A·sin(n·q3).
        self.imb = m.imbalance_mass_kg * m.imbalance_eccentricity_m
        self.ripple = p.drive.ripple_terms()  # ((A in N·m, n), ...), A ≠ 0
        # The rope–sheave coupling: None without slip; with slip the friction law and the
        # inertia of the slip coordinate (the rope on the sheave arc, SlipCoupling).
        coupling = make_coupling(scenario.coupling, p)
        self.slip: SlipCoupling | None = coupling if coupling.has_slip else None
        self.m_slip = coupling.slip_inertia_kg if self.slip is not None else 0.0
        # Where the car has left the shaft (plant.health: overtravel min(1 m, L0/2) beyond
        # either landing — into the machine or into the pit — or, in runs with buffers,
        # beyond each buffer's runby and stroke).
        self.limits = limits_for(p, scenario.buffers_active)
        self.q4_max, self.q4_min = self.limits.car_max_m, self.limits.car_min_m
        # -- events, brake, buffers, stalled car (plant.events; docs/events_model.md) ------
        #: The events as a schedule (None without events), the phase in force (set by the
        #: hybrid integrator per interval) and the brake's mode: None while no brake torque
        #: is available, 0 while the rotor is held against the stator, ±1 while sliding with
        #: that sign of q̇3 − q̇2.
        self.plan: EventPlan | None = EventPlan(scenario.events, p.brake) \
            if scenario.events else None
        self.J12 = self.J1 + self.J2
        buf = p.buffers if scenario.buffers_active else None
        self.buffers = buf
        if buf is not None:
            # Buffer tops: the car's at q4 = −L_tot − runby, the counterweight's at
            # q5 = runby (q5 down positive, 0 with the car at the top landing).
            self.z_car_buffer = -p.rope.travel_m - buf.car_runby_m
            self.z_cw_buffer = buf.counterweight_runby_m
            self.k_buf, self.c_buf = buf.stiffness_N_m, buf.damping_N_s_m
        #: True when any event or buffer term can act (the thesis equations otherwise).
        self.events_on = self.plan is not None or buf is not None
        #: The overspeed governor and safety gear (docs/safety_chain.md), watching in runs
        #: with events; None without ``[safety_gear]``.
        self.safety_gear = p.safety_gear if self.plan is not None else None
        #: What the safety chain did in the run (trip time, speed, gear engagement and stop;
        #: :func:`_integrate_hybrid` fills it, :func:`make_result` reads it).
        self.safety: dict[str, Any] = {}
        self._gear_state = 0.0
        #: The moving tension sheave's law (None: its weight in the side masses).
        self.sheave = tension_sheave_law(p)
        #: Names of the states, :data:`STATE_NAMES` (+ :data:`SHEAVE_STATES`).
        self.state_names = STATE_NAMES + (SHEAVE_STATES if self.sheave is not None else ())
        n_states = len(self.state_names)
        self.P = self._parameter_record()
        self.D = np.zeros(len(lumped.D_FIELDS))
        ref_tables = profile_tables(self.reference)
        self._tables = (*ref_tables, ripple_table(self.ripple))
        self._rhs = compiled_rhs()
        self.fast_rhs = self._make_fast_rhs()
        from hoisttwin.plant.core import compiled, jacobian

        self._jac = compiled.fd_jacobian
        self._jac_kind, self._links = jacobian.LUMPED, 1
        self._chain_work = np.zeros((4, 1))
        self._jac_work = np.zeros((3, n_states))
        #: Typical scale of each state for the Jacobian's steps (1; the torque M 1e3 N·m).
        self._jac_scale = np.ones(n_states)
        self._jac_scale[STATE_INDEX["M"]] = 1e3
        #: Raise ShaftLimitError from :meth:`rhs` when the car leaves the shaft. Set by
        #: :func:`integrate` (our implicit solvers evaluate near the solution, so the first
        #: such state is the car really leaving; past it the rope stiffness EA/L diverges and
        #: the solver would crawl); off for other callers, e.g. explicit solvers whose trial
        #: stages may leave the shaft before the step is rejected.
        self.guard_shaft = False
        self.mode = 0
        self.brake_mode = None
        self.phase = Phase()

    def _parameter_record(self) -> np.ndarray:
        """The float64 record ``P`` of :mod:`hoisttwin.plant.core.lumped` for this scenario."""
        ro, dr, plan, buf = self.ropes, self.drive, self.plan, self.buffers
        values = {
            "R": self.r, "G": self.g, "M1": self.m1, "J1": self.J1, "J2": self.J2,
            "K1": self.k1, "C1": self.c1, "K2": self.k2, "C2": self.c2,
            "TAU": dr.time_constant_s, "ERR": self.err, "IMB": self.imb, "L0": ro.L0_m,
            "LTOT": ro.travel_m, "EA": ro.EA_N, "DPS": ro.damping_per_stiffness_s,
            "RHOA": ro.rho_A_kg_m, "M2FIX": ro.car_side_fixed_kg - self._sheave_share_kg(),
            "M3FIX": ro.cw_side_fixed_kg - self._sheave_share_kg(),
            "KP": dr.kp, "KI": dr.ki, "KX": dr.kx, "KXI": dr.kxi,
            "TLIM": dr.torque_limit_N_m, "RDOT": dr.torque_rate_limit_N_m_s,
            "THESIS": dr.kind == "thesis", "SLIP": self.slip is not None,
            "MSLIP": self.m_slip or 1.0,
            "GAIN_K": self.slip.kinetic_gain if self.slip is not None else 0.0,
            "EVENTS": self.events_on, "BUFFERS": buf is not None,
            "KB": self.k_buf if buf is not None else 0.0,
            "CB": self.c_buf if buf is not None else 0.0,
            "ZC": self.z_car_buffer if buf is not None else 0.0,
            "ZW": self.z_cw_buffer if buf is not None else 0.0,
            "BRAKE_KIN": plan.kinetic_ratio if plan is not None else 1.0,
            "BRAKE_T": plan.brake_torque_N_m if plan is not None else 0.0,
            "BRAKE_RISE": plan.rise_s if plan is not None else 0.0,
            "RR": self.i, "HC": ro.hang_car_kg_m, "HW": ro.hang_cw_kg_m,
            **self._tie_down_values(),
            "BTYPE": buf is not None and buf.type == "hydraulic",
            "CHC": buf.car_orifice_N_s2_m2 if buf is not None else 0.0,
            "CHW": buf.counterweight_orifice_N_s2_m2 if buf is not None else 0.0,
            "SC": buf.car_stroke_m if buf is not None else 1.0,
            "SW": buf.counterweight_stroke_m if buf is not None else 1.0,
            **safety_record(self.safety_gear, self.scenario),
            **self._sheave_values(),
        }
        return np.array([float(values[k]) for k in lumped.P_FIELDS])

    def _sheave_share_kg(self) -> float:
        """Half the tension sheave's mass, kg: in the static side masses of
        :class:`~hoisttwin.plant.ropes.RopeModel`, taken out of the dynamics' when the sheave
        moves (the compensation loop's tension carries it instead)."""
        return 0.5 * self.sheave.mass_kg if self.sheave is not None else 0.0

    def _sheave_values(self) -> dict[str, float]:
        """TS … TSSC of the record: the moving tension sheave (docs/hoistway.md §3a), the
        loop's e0 = q4 − q5 at the start and the tie-down's stop at the rest position plus
        the clearance."""
        ts = self.sheave
        if ts is None:
            return {"TS": 0.0, "TSM": 1.0, "TSE0": 0.0, "TSK": 0.0, "TSC": 0.0, "TSY0": 0.0,
                    "TSSK": 0.0, "TSSC": 0.0}
        x0 = self.initial_state()
        return {"TS": 1.0, "TSM": ts.mass_kg, "TSE0": self.sheave_e0(x0),
                "TSK": ts.stiffness_N_m, "TSC": ts.damping_N_s_m,
                "TSY0": float(x0[lumped.I_SHEAVE]) + ts.clearance_m,
                "TSSK": ts.stop_stiffness_N_m, "TSSC": ts.stop_damping_N_s_m}

    def sheave_e0(self, x0: np.ndarray) -> float:
        """e0 of the compensation loop (:func:`~hoisttwin.plant.core.laws.
        tension_sheave_forces`): q4 − q5 of the start state ``x0``, m."""
        return float(x0[STATE_INDEX["q4"]] - x0[STATE_INDEX["q5"]])

    def _tie_down_values(self) -> dict[str, float]:
        """TD, TDK, TDC and TDE0 of the record: the tie-down of the compensation's tension
        sheave (docs/hoistway.md §3), the sheave free at rest and held once it would rise
        beyond its clearance (:func:`~hoisttwin.plant.ropes.tie_down_reference_m`)."""
        p = self.scenario.params
        law = tie_down_stiffness(p)
        if law is None:
            return {"TD": 0.0, "TDK": 0.0, "TDC": 0.0, "TDE0": 0.0}
        x0 = self.initial_state()
        e0 = tie_down_reference_m(p, float(x0[STATE_INDEX["q4"]]), float(x0[STATE_INDEX["q5"]]))
        return {"TD": 1.0, "TDK": law[0], "TDC": law[1], "TDE0": e0}

    #: :meth:`jac` is given to the integrators (else LSODA differences on its own).
    has_jacobian = True

    def atol(self, scale: float = 1.0) -> np.ndarray:
        """Absolute tolerance per state (:data:`BASE_ATOL`, :data:`SHEAVE_ATOL`, times
        ``scale``)."""
        if self.sheave is not None:
            return np.concatenate([BASE_ATOL, SHEAVE_ATOL]) * scale
        return BASE_ATOL * scale

    def car_mass(self, x: np.ndarray) -> float:
        """Mass of the car body in the equations at state ``x``, kg (m2 with lumped ropes,
        less half a moving tension sheave: :meth:`_sheave_share_kg`)."""
        return self.ropes.at(float(x[3]))[4] - self._sheave_share_kg()

    def rotor_inertia(self, x: np.ndarray) -> float:
        """Rotor inertia in the equations at state ``x``, kg·m² (J2 with lumped ropes)."""
        return self.J2

    def shaft_error(self, t: float, q4: float) -> ShaftLimitError:
        """The :class:`ShaftLimitError` of the car at ``q4`` (m) leaving the shaft at ``t``."""
        return ShaftLimitError(self.shaft_message(t, q4), t_s=float(t))

    def shaft_message(self, t: float, q4: float) -> str:
        """Why a run stops when the car leaves the shaft (for :class:`ShaftLimitError`)."""
        where = "above the top landing (into the machine)" if q4 > 0 else \
            "below the bottom landing (into the pit)"
        cause = (" — the ropes slipped on the sheave (see rope_slip_m)"
                 if self.slip is not None else "")
        return (f"the car left the shaft at t = {t:.3f} s: car position {q4:+.2f} m, "
                f"{abs(q4) if q4 > 0 else abs(q4) - self.ropes.travel_m:.2f} m {where}"
                f"{cause}")

    # -- discrete state (written into D, which the compiled right-hand side reads) --------
    @property
    def mode(self) -> int:
        """Stick/slip mode of the slip coupling (SlipCoupling.STICK / SLIDE_POS / SLIDE_NEG);
        set by :func:`integrate` at each switching event."""
        return self._mode

    @mode.setter
    def mode(self, value: int) -> None:
        self._mode = int(value)
        self.D[lumped.D_MODE] = float(value)

    @property
    def brake_mode(self) -> int | None:
        """None while no brake torque is available, 0 while the rotor is held against the
        stator, ±1 while sliding with that sign of q̇3 − q̇2."""
        return self._brake_mode

    @brake_mode.setter
    def brake_mode(self, value: int | None) -> None:
        self._brake_mode = value
        self.D[lumped.D_BRAKE_MODE] = math.nan if value is None else float(value)

    @property
    def phase(self) -> Phase:
        """The event phase in force (set by the hybrid integrator per interval)."""
        return self._phase

    @phase.setter
    def phase(self, ph: Phase) -> None:
        self._phase = ph
        D = self.D
        D[lumped.D_DRIVE_ON] = float(ph.drive_torque_on)
        D[lumped.D_CTRL_ON] = float(ph.controller_on)
        D[lumped.D_OFFSET] = ph.torque_offset_N_m
        D[lumped.D_BRAKE_START] = math.nan if ph.brake_start_s is None else ph.brake_start_s
        D[lumped.D_HELD] = float(ph.car_held or self._gear_state == 2.0)

    @property
    def gear_state(self) -> float:
        """The safety gear: 0 not engaged, −1 gripping the car sliding down, 2 holding it."""
        return self._gear_state

    @gear_state.setter
    def gear_state(self, value: float) -> None:
        self._gear_state = float(value)
        self.D[lumped.D_GEAR] = self._gear_state
        self.D[lumped.D_HELD] = float(self._phase.car_held or self._gear_state == 2.0)

    # -- equations -------------------------------------------------------------------------
    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        """dx/dt at time ``t`` (s) for state ``x`` (layout :data:`STATE_NAMES`):
        :func:`hoisttwin.plant.core.lumped.lumped_rhs`, compiled."""
        return self.fast_rhs(float(t), x)

    def _make_fast_rhs(self) -> Callable[[float, np.ndarray], np.ndarray]:
        """:meth:`rhs` as a closure over the record and the tables: the integrators call it
        ~5e4 times per run, and attribute look-ups and argument unpacking were half of its
        cost (3.7 → 2.3 µs per call measured)."""
        f, P, D = self._rhs, self.P, self.D
        starts, speedc, posc, ripple = self._tables
        empty, n, model = np.empty, len(self.state_names), self

        def fast_rhs(t: float, x: np.ndarray) -> np.ndarray:
            if model.guard_shaft:
                q4 = float(x[3])
                if not model.q4_min < q4 < model.q4_max:
                    raise model.shaft_error(t, q4)
            out = empty(n)
            f(t, x, P, D, starts, speedc, posc, ripple, out)
            return out

        return fast_rhs

    def jac(self, t: float, x: np.ndarray) -> np.ndarray:
        """d(rhs)/dx at (``t``, ``x``): central differences of the compiled right-hand side
        (:func:`hoisttwin.plant.core.jacobian.fd_jacobian`; within a few 1e-6 relative of
        the equations differentiated by hand)."""
        J = np.empty((x.size, x.size))
        self._jac(self._jac_kind, float(t), x, self.P, self.D, self._links, *self._tables,
                  self._chain_work, self._jac_scale, self._jac_work, J)
        return J

    def rope_tensions(self, x: np.ndarray) -> tuple[float, float]:
        """(T_car, T_cw) in N at state ``x`` (tension-only, the slip included)."""
        q1, _q2, q3, q4, q5, v1, _v2, v3, v4, v5 = x[:10].tolist()
        s, vs = (float(x[STATE_INDEX["s"]]), float(x[STATE_INDEX["vs"]])) \
            if self.slip is not None else (0.0, 0.0)
        r, i = self.r, self.i
        kc, kw, cc, cw, _m2, _m3 = self.ropes.at(q4)
        return (tension(kc, cc, q1 + r * q3 - i * q4 - s, v1 + r * v3 - i * v4 - vs),
                tension(kw, cw, q1 - r * q3 + i * q5 + s, v1 - r * v3 + i * v5 + vs))

    # -- brake (docs/events_model.md) ----------------------------------------------------
    def brake_need(self, t: float, x: np.ndarray) -> float:
        """Brake torque on the rotor (N·m) that would hold it against the stator at ``x``.

        From the accelerations without brake torque, a2 and a3: the torque T_b (on the rotor,
        −T_b on the stator) giving a3 + T_b/J2 = a2 − T_b/J1.
        """
        mode, self.brake_mode = self.brake_mode, None
        try:
            d = self.rhs(t, x)
        finally:
            self.brake_mode = mode
        i = STATE_INDEX
        return float(d[i["v2"]] - d[i["v3"]]) / (1.0 / self.J1 + 1.0 / self.rotor_inertia(x))

    def brake_mode_after(self, t: float, x: np.ndarray) -> int:
        """The brake's mode at relative rest (q̇3 = q̇2): held (0) if the static torque
        available holds the need, else sliding (±1) the way the need pushes the rotor."""
        assert self.plan is not None
        need = self.brake_need(t, x)
        if abs(need) <= self.plan.brake_capacity(self.phase, t):
            return 0
        return -1 if need > 0.0 else 1

    def brake_switching(self, t: float, x: np.ndarray) -> float:
        """> 0 where the brake's current mode must end: held, the need beyond the static
        torque; sliding with sign σ, σ·(q̇3 − q̇2) below zero."""
        bm = self.brake_mode
        if bm is None:
            return -1.0
        if bm == 0:
            assert self.plan is not None
            return abs(self.brake_need(t, x)) - self.plan.brake_capacity(self.phase, t)
        i = STATE_INDEX
        return -bm * float(x[i["v3"]] - x[i["v2"]])

    # -- initial state ---------------------------------------------------------------------
    def initial_state(self) -> np.ndarray:
        """Initial state for the scenario's ``start`` (energy integrals start at 0)."""
        if self.scenario.start == "zero":
            # Everything at rest and unstretched, the car at the start position p: the rotor
            # turned by i·p/r and the counterweight moved by p keep both ropes unstretched.
            x = np.zeros(len(self.state_names))
            p = self.scenario.start_position_m
            x[STATE_INDEX["q3"]] = self.i * p / self.r
            x[STATE_INDEX["q4"]] = x[STATE_INDEX["q5"]] = p
            return x
        return equilibrium_state(self)


def equilibrium_state(model: AnalyticModel) -> np.ndarray:
    """Static equilibrium with q3 = p/r and M = 0 (docs/model.md §5; p the start position).

    q1 = −(m2+m3)g/(i·k1), q2 = −M_bal/k2, q4 = p + (q1 − m2 g/(i·k3))/i,
    q5 = p + (m3 g/(i·k4) − q1)/i (i the roping ratio: each fall carries m·g/i), where m2, m3,
    k3 and k4 are evaluated at the equilibrium car position itself (a fixed point reached in
    a few iterations since the static stretch changes the rope length by only ~0.2 mm).
    With a nonzero balance-torque error no static equilibrium exists (the rotor creeps); the
    stator angle then balances the controller's torque M_bal including the error.
    """
    g = model.g
    # The car at the start position p (0: the top landing): the rotor turned by i·p/r, so
    # the rope elongations q1 + r·q3 − i·q4 and q1 − r·q3 + i·q5 are those of the static
    # loads m·g/i per fall.
    p = model.scenario.start_position_m
    i = model.i
    q4 = p
    for _ in range(50):
        kc, kw, _cc, _cw, m2, m3 = model.ropes.at(q4)
        q1 = -(m2 + m3) * g / (i * model.k1)
        q4_new = p + (q1 - m2 * g / (i * kc)) / i
        if q4_new == q4:
            break
        q4 = q4_new
    kc, kw, _cc, _cw, m2, m3 = model.ropes.at(q4)
    q1 = -(m2 + m3) * g / (i * model.k1)
    Mbal = model.loop.balance_torque(m2, m3)
    x = np.zeros(len(model.state_names))
    x[STATE_INDEX["q1"]] = q1
    x[STATE_INDEX["q2"]] = -Mbal / model.k2
    x[STATE_INDEX["q3"]] = i * p / model.r
    x[STATE_INDEX["q4"]] = q4
    x[STATE_INDEX["q5"]] = p + (m3 * g / (i * kw) - q1) / i
    if model.sheave is not None:
        # At rest on the loop (e0 = q4 − q5 here): each fall carries m_ts·g/2, so the loop
        # stretches by m_ts·g/(2k) = −2·y_ts. Car and counterweight carry the same as with
        # the sheave's weight in their side masses, so q1 … q5 are unchanged.
        x[lumped.I_SHEAVE] = model.sheave.rest_m
    return x




def _chunks(t_end: float, breakpoints: np.ndarray, max_chunk_s: float,
            t_samples: np.ndarray | None = None) -> list[float]:
    """Chunk boundaries: every jerk breakpoint inside (0, t_end), and at most max_chunk_s apart.

    A breakpoint within a few ulps of an output sample (1.75 + 0.8 = 2.55 against the
    sample 510·0.005 = 2.5500000000000003) is moved onto that sample: the solvers refuse an
    output time that close to the start of their interval.
    """
    bps = sorted({float(b) for b in breakpoints if 0.0 < b < t_end} | {t_end})
    if t_samples is not None and t_samples.size:
        for k, b in enumerate(bps):
            j = min(int(np.searchsorted(t_samples, b)), t_samples.size - 1)
            for i in (j - 1, j):
                if i >= 0 and abs(t_samples[i] - b) <= 1e-9 * max(1.0, abs(b)):
                    bps[k] = float(t_samples[i])
        bps = sorted(set(bps))
    out, t = [], 0.0
    for b in bps:
        n = max(1, math.ceil((b - t) / max_chunk_s - 1e-9))
        out.extend(t + (b - t) * (i + 1) / n for i in range(n))
        t = b
    out[-1] = t_end
    return out


def integrate(model: AnalyticModel, t_samples: np.ndarray,
              settings: SolverSettings = SolverSettings(),
              progress: ProgressFn | None = None) -> tuple[np.ndarray, dict]:
    """Integrate from the scenario's initial state, returning states at ``t_samples``.

    The integration restarts exactly at every jerk breakpoint of the reference.

    Returns
    -------
    states : ndarray, shape (len(t_samples), len(STATE_NAMES))
    info : dict
        Solver statistics: right-hand-side and Jacobian evaluations, chunks, wall time (s).
    """
    if settings.method not in SOLVER_METHODS:
        raise ValueError(f"method = {settings.method!r}: expected one of {SOLVER_METHODS}")
    t_samples = np.asarray(t_samples, dtype=float)
    t_end = float(t_samples[-1])
    model.guard_shaft = settings.method in ("lsoda", "lsoda-nojac", "radau", "bdf")
    x = model.initial_state()
    atol = model.atol(settings.atol_scale)
    out = np.empty((t_samples.size, x.size))
    out[0] = x
    counts = {"nfev": 0, "njev": 0}

    budget = work_budget(float(t_samples[-1]))  # stiff beyond the tolerances: stop, not hang

    fast_rhs = model.fast_rhs

    def f_odeint(y: np.ndarray, t: float) -> np.ndarray:
        counts["nfev"] += 1
        if counts["nfev"] > budget:
            raise too_much_work(model.scenario.params, t, counts["nfev"])
        return fast_rhs(t, y)

    def j_odeint(y: np.ndarray, t: float) -> np.ndarray:
        counts["njev"] += 1
        return model.jac(t, y)

    if model.events_on or model.slip is not None:
        # Switching laws (rope stick/slip, the brake) or a changing phase: the hybrid loop.
        bps = np.concatenate((model.reference.breakpoints_s,
                              model.plan.breakpoints_s if model.plan is not None else []))
        return _integrate_hybrid(model, t_samples, x,
                                 _chunks(t_end, bps, max_chunk_s=2.5, t_samples=t_samples),
                                 settings, atol, out, progress)
    bounds = _chunks(t_end, model.reference.breakpoints_s, max_chunk_s=2.5,
                     t_samples=t_samples)
    t0 = float(t_samples[0])
    i0 = 1
    wall0 = time.perf_counter()
    for t1 in bounds:
        i1 = int(np.searchsorted(t_samples, t1, side="right"))
        inner = t_samples[i0:i1]
        tt = np.concatenate(([t0], inner, [t1] if (inner.size == 0 or inner[-1] < t1) else []))
        if settings.method in ("lsoda", "lsoda-nojac"):
            use_jac = settings.method == "lsoda" and model.has_jacobian
            sol, info = odeint(f_odeint, x, tt, Dfun=j_odeint if use_jac else None,
                               rtol=settings.rtol, atol=atol, tcrit=[t1], mxstep=10**7,
                               full_output=True)
            if info["message"] != "Integration successful.":
                raise solver_failed(model.scenario.params, t0, info["message"], x, STATE_INDEX)
            ys = sol
        else:
            meth = {"radau": "Radau", "bdf": "BDF", "rk45": "RK45"}[settings.method]
            kw = {"jac": model.jac} if meth in ("Radau", "BDF") else {}
            res = solve_ivp(model.rhs, (t0, t1), x, method=meth, t_eval=tt, rtol=settings.rtol,
                            atol=atol, **kw)
            if not res.success:
                raise solver_failed(model.scenario.params, t0, res.message, x, STATE_INDEX)
            counts["nfev"] += res.nfev
            counts["njev"] += res.njev
            ys = res.y.T
        check_states(model.scenario.params, tt, ys, STATE_INDEX)  # diverged: SimulationError
        n_in = inner.size
        out[i0:i1] = ys[1:1 + n_in]
        x = ys[-1].copy()
        t0, i0 = t1, i1
        interrupt.check()  # a signal during the chunk (the handler only set a flag)
        if progress is not None:
            progress(t1)
    info = {"nfev": counts["nfev"], "njev": counts["njev"], "chunks": len(bounds),
            "integration_wall_s": time.perf_counter() - wall0}
    return out, info


#: A run that switches between sticking and sliding more often than this per chunk (≤ 2.5 s)
#: is chattering (e.g. a slack rope on the sheave), not simulating: it stops with an error.
MAX_SWITCHES_PER_CHUNK = 10_000


#: Grid (s) on which the stick/slip switching function is checked between events, while
#: sticking and while sliding; a switch found there is then located exactly. An episode
#: shorter than the grid could be missed: sliding episodes can be as short as ~1 ms (about
#: half a period of the rope-on-arc mode, m_arc on the two rope springs: ~2 ms) when the
#: kinetic friction is below the static one, so the grid is finer while sliding.
SWITCH_CHECK_INTERVAL_S = 1e-3
SWITCH_CHECK_INTERVAL_SLIDING_S = 1e-4


def _switch_slip_mode(model: AnalyticModel, slip: SlipCoupling, x: np.ndarray,
                      i_vs: int) -> int:
    """The stick/slip mode after a switching event at state ``x`` (ṡ set to 0 in ``x`` where
    the new mode or the end of a slide needs it): :meth:`SlipCoupling.mode_after`, and at
    the boundary — where both branches agree to round-off and the law asks to stay — the
    other branch, so that the integration makes progress."""
    if model.mode != slip.STICK:
        x[i_vs] = 0.0
    new = slip.mode_after(*model.rope_tensions(x))
    if new == model.mode:
        Tc, Tw = model.rope_tensions(x)
        new = (slip.SLIDE_POS if Tc > Tw else slip.SLIDE_NEG) \
            if model.mode == slip.STICK else slip.STICK
    if new == slip.STICK:
        x[i_vs] = 0.0
    return new


def _hybrid_odeint_functions(model: AnalyticModel, t_end_s: float
                             ) -> tuple[Callable[..., np.ndarray],
                                        Callable[..., np.ndarray] | None]:
    """odeint's (f(y, t), Dfun(y, t)) for the hybrid integrations (stick/slip, events).

    Stop, not hang, if the equations are stiff beyond the tolerances. Sliding is costlier
    than the smooth no-slip run (the rope-on-arc mode, ~500 Hz, and a restart per switch:
    measured ~0.4 million evaluations per simulated second for a car sliding with kinetic
    friction 0.7·static), hence 20 times the no-slip budget.
    """
    budget = 20 * work_budget(t_end_s)
    evals = [0]

    fast_rhs = model.fast_rhs

    def f_odeint(y: np.ndarray, t: float) -> np.ndarray:
        evals[0] += 1
        if evals[0] > budget:
            raise too_much_work(model.scenario.params, t, evals[0])
        return fast_rhs(t, y)

    def j_odeint(y: np.ndarray, t: float) -> np.ndarray:
        return model.jac(t, y)

    return f_odeint, (j_odeint if model.has_jacobian else None)


#: Longest interval integrated in one call between switch checks in the hybrid loop, s
#: (a mode that should have ended is then found before it carries the state far).
EVENT_WINDOW_S = 0.1


def _enter_phase(model: AnalyticModel, t: float, x: np.ndarray, old: Phase, new: Phase) -> None:
    """Apply the state changes of a phase change at ``t`` (in place on ``x``) and set the
    brake's mode: the drive going off drops its torque M to 0; a car held from now on stops
    (its kinetic energy is booked as dissipated, the impact); the brake's mode follows the
    brake being applied (sliding the way the rotor turns, or at rest as the need says) or
    released."""
    i = STATE_INDEX
    if old.drive_torque_on and not new.drive_torque_on:
        x[i["M"]] = 0.0
    if new.car_held and not old.car_held:
        m2 = model.car_mass(x)
        x[i["W_dissipated"]] += 0.5 * m2 * float(x[i["v4"]]) ** 2
        x[i["v4"]] = 0.0
    model.phase = new
    if new.brake_start_s is None:
        model.brake_mode = None
    elif old.brake_start_s is None or model.brake_mode is None:
        w = float(x[i["v3"]] - x[i["v2"]])
        model.brake_mode = (1 if w > 0.0 else -1) if w != 0.0 else \
            model.brake_mode_after(t, x)
        if model.brake_mode == 0:
            x[i["v3"]] = x[i["v2"]]


def _trip(model: AnalyticModel, t: float, x: np.ndarray) -> list[float]:
    """The governor (or the unintended-car-movement detection) trips at ``t`` (state ``x``):
    the safety chain opens — an emergency stop from ``t`` (drive off, brake after its
    delay) — and, on a downward overspeed, the gear grips ``response_delay_s`` later.
    Returns the new breakpoints of the integration."""
    sg = model.safety_gear
    assert sg is not None
    v4 = float(x[STATE_INDEX["v4"]])
    overspeed = governor_witness(v4, sg.governor_trip_speed_m_s,
                                 sg.ascending_trip_speed_m_s) >= -1e-9
    down = v4 < 0.0 and overspeed  # the gear grips on a downward overspeed only
    model.safety = {"kind": "overspeed" if overspeed else "ucm", "trip_s": t,
                    "trip_speed_m_s": v4, "direction": "down" if v4 < 0.0 else "up",
                    "gear_engage_s": t + sg.response_delay_s if down else None}
    model.plan = trip_plan(model.scenario, t)
    model.P[lumped.P_EVENTS] = 1.0
    model.events_on = True
    bps = [b for b in model.plan.breakpoints_s if b >= t]
    if down:
        bps.append(t + sg.response_delay_s)
    return bps


def _engage_gear(model: AnalyticModel, t: float, x: np.ndarray) -> None:
    """At a chunk start at or after the gear's engagement: it grips the car sliding down
    (−1), or holds a car already at rest (2)."""
    t_g = model.safety.get("gear_engage_s")
    if t_g is None or model.gear_state != 0.0 or t < t_g - 1e-12:
        return
    if float(x[STATE_INDEX["v4"]]) < 0.0:
        model.gear_state = -1.0
    else:
        x[STATE_INDEX["v4"]] = 0.0
        model.safety["gear_stop_s"] = t
        model.gear_state = 2.0


def _integrate_hybrid(model: AnalyticModel, t_samples: np.ndarray, x: np.ndarray,
                      bounds: list[float], settings: SolverSettings, atol: np.ndarray,
                      out: np.ndarray, progress: ProgressFn | None
                      ) -> tuple[np.ndarray, dict]:
    """:func:`integrate` for runs with rope slip, events or buffers: the one hybrid loop.

    The chunk bounds include every breakpoint of the event plan (an event, the start and the
    end of the brake's torque rise), so each chunk has one :class:`~hoisttwin.plant.events.
    Phase`; its state changes are applied at the chunk's start (:func:`_enter_phase`).
    Within a chunk two Coulomb laws may switch: the rope slip (sticking: the needed friction
    |T_cw − T_car| reaching the static capstan limit; sliding: ṡ reaching zero; the new mode
    is :meth:`SlipCoupling.mode_after`, ṡ = 0 exactly on sticking) and the brake (held: the
    rotor locked to the stator,
    while the need stays within the static torque; sliding: the kinetic torque against the
    relative speed, until it reaches zero). Their switching functions are checked on a grid
    and each switch is located with ``solve_ivp`` events, then the run restarts in the new
    mode (q̇3 = q̇2 exactly on holding, ṡ = 0 on sticking).
    """
    slip = model.slip
    i_vs, i_v2, i_v3 = STATE_INDEX["vs"], STATE_INDEX["v2"], STATE_INDEX["v3"]
    counts = {"nfev": 0, "njev": 0, "switches": 0, "brake_switches": 0}

    def slip_switching(y: np.ndarray) -> float:
        if slip is None:
            return -1.0
        return slip.switching(model.mode, *model.rope_tensions(y), float(y[i_vs]))

    def ev_slip(t: float, y: np.ndarray) -> float:
        return slip_switching(y)

    def ev_brake(t: float, y: np.ndarray) -> float:
        return model.brake_switching(t, y)

    # The safety chain (docs/safety_chain.md): the governor's trip (the car's speed beyond a
    # trip speed, once) and the end of the gear's slide (the car's speed reaching 0).
    sg = model.safety_gear
    i_v4 = STATE_INDEX["v4"]

    P = model.P

    def gov_switching(t: float, y: np.ndarray) -> float:
        if sg is None or model.safety:
            return -1.0
        w = governor_witness(float(y[i_v4]), sg.governor_trip_speed_m_s,
                             sg.ascending_trip_speed_m_s)
        u = ucm_witness(t, float(y[STATE_INDEX["q4"]]), P[lumped.P_UCM_X0],
                        P[lumped.P_UCM_ZONE], P[lumped.P_UCM_UNTIL])
        return w if w > u else u

    def gear_switching(y: np.ndarray) -> float:
        return float(y[i_v4]) if model.gear_state == -1.0 else -1.0

    def ev_gov(t: float, y: np.ndarray) -> float:
        return gov_switching(t, y)

    def ev_gear(t: float, y: np.ndarray) -> float:
        return gear_switching(y)

    def switching(t: float, y: np.ndarray) -> list[float]:
        return [slip_switching(y), model.brake_switching(t, y), gov_switching(t, y),
                gear_switching(y)]

    for fn in (ev_slip, ev_brake, ev_gov, ev_gear):
        fn.terminal = True  # type: ignore[attr-defined]
        fn.direction = 1.0  # type: ignore[attr-defined]

    f_odeint, j_odeint = _hybrid_odeint_functions(model, float(t_samples[-1]))

    params = model.scenario.params
    plan = model.plan
    phase = Phase()
    model.phase, model.brake_mode = phase, None
    if slip is not None:
        model.mode = slip.mode_after(*model.rope_tensions(x))
    t0, k = float(t_samples[0]), 1
    n_samples = t_samples.size
    wall0 = time.perf_counter()
    bounds = list(bounds)
    bi = 0
    while bi < len(bounds):
        t1 = bounds[bi]
        bi += 1
        plan = model.plan
        if plan is not None:
            new = plan.phase_at(0.5 * (t0 + t1))
            if new != phase:
                _enter_phase(model, t0, x, phase, new)
                phase = new
        _engage_gear(model, t0, x)
        switches = 0
        tripped = False
        while t0 < t1:
            # (and after a governor trip: the gear's grip rings the ropes, which can carry
            # the car's speed through 0 and back, or the brake's need through its limit,
            # within a coarse check interval — measured: 2 of 5 brake switches missed and
            # the gear's stop 3 ms off with the coarse grid)
            sliding = (slip is not None and model.mode != slip.STICK) or bool(model.safety)
            dt_check = SWITCH_CHECK_INTERVAL_SLIDING_S if sliding else SWITCH_CHECK_INTERVAL_S
            # A window, not the whole chunk: integrated on in a mode that should have ended
            # (e.g. the ropes held while the counterweight sits on its buffer), the state can
            # leave the shaft before the grid check sees the switch.
            # (Only with events or buffers: without them no mode can carry the state out of
            # the shaft, and fewer restarts keep LSODA's error lower.)
            window = EVENT_WINDOW_S if model.events_on else math.inf
            tw_end = t1 if t1 - t0 <= window * 1.5 else t0 + window
            n_grid = max(1, math.ceil((tw_end - t0) / dt_check - 1e-9))
            k1 = int(np.searchsorted(t_samples, tw_end, side="right"))
            lin = np.linspace(t0, tw_end, n_grid + 1)
            samples = t_samples[k:k1]
            if samples.size:  # a check point within round-off of a sample stops LSODA
                near = np.abs(lin[:, None] - samples[None, :]).min(axis=1) < 1e-9
                if near[0]:  # the start itself: start at the sample (1e-16 s later)
                    lin[0] = samples[0]
                near[0] = False
                lin = lin[~near]
            grid = np.union1d(lin, samples)
            grid = grid[grid >= t0]
            if grid.size < 2:  # a window of round-off width (a bound a few ulps on): no step
                while k < n_samples and t_samples[k] <= tw_end:
                    out[k] = x
                    k += 1
                t0 = tw_end
                continue
            try:
                ys, info = odeint(f_odeint, x, grid, Dfun=j_odeint, rtol=settings.rtol,
                                  atol=atol, tcrit=[t1], mxstep=10**7, full_output=True)
            except ShaftLimitError:
                # Left the shaft within the window: again without the guard, then the
                # switches decide whether that was a mode that should have ended first.
                model.guard_shaft = False
                try:
                    ys, info = odeint(f_odeint, x, grid, Dfun=j_odeint, rtol=settings.rtol,
                                      atol=atol, tcrit=[t1], mxstep=10**7, full_output=True)
                finally:
                    model.guard_shaft = True
            counts["nfev"] += int(info["nfe"][-1])
            counts["njev"] += int(info["nje"][-1])
            if info["message"] != "Integration successful.":
                raise solver_failed(params, t0, info["message"], x, STATE_INDEX)
            hit = next((j for j in range(1, len(grid))
                        if max(switching(float(grid[j]), ys[j])) > 0.0), None)
            kept = slice(0, len(grid) if hit is None else hit)
            out_of_shaft = np.flatnonzero(~((model.q4_min < ys[kept, STATE_INDEX["q4"]])
                                            & (ys[kept, STATE_INDEX["q4"]] < model.q4_max)))
            if out_of_shaft.size:
                j = int(out_of_shaft[0])
                raise model.shaft_error(float(grid[j]), float(ys[j, STATE_INDEX["q4"]]))
            check_states(params, grid[kept], ys[kept], STATE_INDEX, limits=model.limits)
            t_keep = tw_end if hit is None else grid[hit - 1]
            while k < n_samples and t_samples[k] <= t_keep:
                out[k] = ys[int(np.searchsorted(grid, t_samples[k]))]
                k += 1
            if hit is None:
                x, t0 = ys[-1].copy(), tw_end
                continue
            ta, tb = float(grid[hit - 1]), float(grid[hit])
            inner = t_samples[k:int(np.searchsorted(t_samples, tb, side="right"))]
            try:
                res = solve_ivp(model.rhs, (ta, tb), ys[hit - 1], method="LSODA",
                                jac=model.jac if model.has_jacobian else None,
                                rtol=settings.rtol, atol=atol, t_eval=inner,
                                events=[ev_slip, ev_brake, ev_gov, ev_gear])
            except ValueError:
                # scipy's root bracketing found no sign change between two of its own steps
                # (a switching function that jumps, e.g. brake capacity and rope tension at
                # the same instant): take the switch at the grid point tb (≤ one check
                # interval late) and integrate the samples inside without events.
                res = solve_ivp(model.rhs, (ta, tb), ys[hit - 1], method="LSODA",
                                jac=model.jac if model.has_jacobian else None,
                                rtol=settings.rtol, atol=atol, t_eval=inner)
                counts["switches_on_grid"] = counts.get("switches_on_grid", 0) + 1
            if not res.success:
                raise solver_failed(params, ta, res.message, ys[hit - 1], STATE_INDEX)
            counts["nfev"] += res.nfev
            counts["njev"] += res.njev
            n = len(res.t)
            if n:
                out[k:k + n] = np.asarray(res.y).T
            k += n
            if res.status == 1:
                which = min((j for j in range(4) if len(res.t_events[j])),
                            key=lambda j: res.t_events[j][0])
                t_sw, x = float(res.t_events[which][0]), res.y_events[which][0].copy()
            else:  # crossed at the grid point itself
                t_sw, x = tb, ys[hit].copy()
                which = int(np.argmax(switching(tb, x)))
                while k < n_samples and t_samples[k] <= tb:
                    out[k] = x
                    k += 1
            if which == 2:  # the governor trips: the safety chain from t_sw on
                bounds[bi - 1:] = sorted({*bounds[bi - 1:], *(
                    b for b in _trip(model, t_sw, x) if t_sw < b < bounds[-1])})
                bi -= 1
                t0 = t_sw
                tripped = True
                break
            if which == 3:  # the gear's slide ends: the car is held from now on
                x[i_v4] = 0.0
                model.safety["gear_stop_s"] = t_sw
                model.gear_state = 2.0
            elif which == 0:
                assert slip is not None
                model.mode = _switch_slip_mode(model, slip, x, i_vs)
                counts["switches"] += 1
            else:
                old_b = model.brake_mode
                if old_b != 0:
                    x[i_v3] = x[i_v2]  # the slide ended at relative rest
                new_b = model.brake_mode_after(t_sw, x)
                if new_b == old_b:  # at the boundary to round-off: take the other branch
                    need = model.brake_need(t_sw, x)
                    new_b = (-1 if need > 0.0 else 1) if old_b == 0 else 0
                if new_b == 0:
                    x[i_v3] = x[i_v2]
                model.brake_mode = new_b
                counts["brake_switches"] += 1
            t0 = t_sw
            switches += 1
            if switches > MAX_SWITCHES_PER_CHUNK:
                raise SimulationError(
                    f"analytic solver: stick/slip chattering (rope or brake) near t = "
                    f"{t0:.4f} s ({switches} switches in one interval)")
        if tripped:
            continue
        interrupt.check()  # a signal during the chunk (the handler only set a flag)
        if progress is not None:
            progress(t1)
    if model.safety:
        counts["safety_chain"] = dict(model.safety)
    info = {**counts, "chunks": len(bounds), "integration_wall_s": time.perf_counter() - wall0,
            "hybrid": "events, brake (held/sliding) and rope stick/slip; switches located by "
                      "solve_ivp events"}
    return out, info


def run_model(model: AnalyticModel, settings: SolverSettings, label: str,
              progress: bool, solver: dict[str, Any]) -> tuple[RunResult, np.ndarray]:
    """Integrate ``model`` at the scenario's sample times and build the common RunResult
    (the part every analytic runner shares). ``solver``: what the runner adds to the
    solver JSON. Returns the result and the full states at the samples."""
    scenario = model.scenario
    t = sample_times(scenario)
    cb = stderr_progress(scenario.duration_s, f"{label} {scenario.label}") if progress else None
    # The compiled right-hand side is loaded from numba's cache (or compiled) at its first
    # call: a cost per process, kept outside the run's clock as the MuJoCo twin does.
    t_load = time.perf_counter()
    model.rhs(0.0, model.initial_state())
    load_s = time.perf_counter() - t_load
    wall0 = time.perf_counter()
    x, info = integrate(model, t, settings, progress=cb)
    wall = time.perf_counter() - wall0
    qi = [STATE_INDEX[n] for n in ("q1", "q2", "q3", "q4", "q5", "s")]
    vi = [STATE_INDEX[n] for n in ("v1", "v2", "v3", "v4", "v5", "vs")]
    energy = {k: x[:, STATE_INDEX[k]] for k in (*ENERGY_KEYS, "W_motor_gross")}
    info = {**settings.describe(), **info, **solver, "rhs_load_s": load_s}
    drive = {n: x[:, STATE_INDEX[n]] for n in CONTROLLER_STATES}
    sheave = ({n: x[:, model.state_names.index(n)] for n in SHEAVE_STATES}
              if model.sheave is not None else None)
    return make_result(scenario, "analytic", t, x[:, qi], x[:, vi], x[:, STATE_INDEX["M"]],
                       energy, info, wall, drive_states=drive, sheave=sheave), x


def simulate_analytic(scenario: Scenario, *, progress: bool = False,
                      settings: SolverSettings | None = None) -> RunResult:
    """Run a scenario on the analytic model and return the common RunResult.

    Parameters
    ----------
    scenario : Scenario
        From :func:`hoisttwin.build_case`.
    progress : bool
        Print periodic progress lines on stderr.
    settings : SolverSettings, optional
        Integrator and tolerances (default :class:`SolverSettings`).
    """
    return run_model(AnalyticModel(scenario), settings or SolverSettings(), "analytic",
                     progress, {"backend": "analytic (thesis eq. 11 + 13, scipy)",
                                "rhs": "plant.core.lumped, compiled (numba)"})[0]
