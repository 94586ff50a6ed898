"""The MuJoCo twin: ``models/hoist.xml`` filled from HoistParams, stepped with a Python speed loop.

Structure (see ``models/README.md``):

* :func:`build_spec` loads the MJCF, sets every physical number from the parameters and lets the
  rope–sheave coupling (:class:`~hoisttwin.plant.ropes.NoSlipCoupling`) install its tendons.
* :class:`MujocoTwin` holds the compiled model, reads and writes the state *by name* in the
  thesis coordinates q1..q5, and provides the per-step callback: the speed-loop command
  ``ctrl = Km·(ω_ref − ω)`` (the actuator's filter state is the torque M of eq. 13), the balance
  torque from the current masses, and the rope update (stiffness E·A/L, damping 1e-4·E·A/L,
  lumped rope masses ρ·A·L on the car and counterweight bodies).
* :func:`simulate_mujoco` runs a scenario and returns the common RunResult.

Why the rope update happens inside the control callback: MuJoCo evaluates spring forces and
gravity (``mj_fwdVelocity``) *before* it calls ``mjcb_control``, so values written there take
effect at the next evaluation. The callback therefore evaluates the rope properties at the
position the car will have at the next evaluation, ``q4 + h·v4`` — exact for the first-order
integrators up to O(h²·a) (≈ 1e-8 m of rope length at h = 1e-4 s). Doing it there lets
``mj_step(nstep=…)`` run whole output intervals natively with one Python call per step.
"""

from __future__ import annotations

import math
import time
from typing import Any

import mujoco
import numpy as np

from hoisttwin.assets import MECHANISM_FILE, SCENE_FILE, model_file
from hoisttwin.constants import JOINTS
from hoisttwin.params import HoistParams, ParameterError
from hoisttwin.plant.analytic import STATE_INDEX, AnalyticModel
from hoisttwin.plant.controller import SpeedLoop
from hoisttwin.plant.result import ENERGY_KEYS, RunResult, make_result
from hoisttwin.plant.ropes import NoSlipCoupling, RopeModel
from hoisttwin.plant.sampling import sample_times, stderr_progress
from hoisttwin.plant.scenario import Scenario

__all__ = ["JOINTS", "build_spec", "MujocoTwin", "simulate_mujoco",
           "speed_loop_step_limit",
           "DEFAULT_TIMESTEP_S", "DEFAULT_INTEGRATOR", "MujocoDivergenceError"]

#: Chosen by the convergence study (docs/convergence.md): with Euler the error against a tight
#: analytic solution is ~2e-8 m at any step up to the stability limit of the speed loop
#: (≈ 1.55e-4 s for the thesis drive); 1.25e-4 s keeps 20 % margin and divides 5 ms.
DEFAULT_TIMESTEP_S = 1.25e-4
DEFAULT_INTEGRATOR = "Euler"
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


class MujocoDivergenceError(RuntimeError):
    """The MuJoCo simulation became non-finite or raised a warning."""


def build_spec(params: HoistParams, load_kg: float, *, scene: bool = False,
               coupling: NoSlipCoupling | None = None,
               timestep_s: float = DEFAULT_TIMESTEP_S,
               integrator: str = DEFAULT_INTEGRATOR) -> mujoco.MjSpec:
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
    _inertial(spec.body("sheave"), m.rotor_mass_kg, m.rotor_inertia_kg_m2)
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

    (coupling or NoSlipCoupling(r)).install(spec)
    return spec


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
    """

    def __init__(self, scenario: Scenario, *, timestep_s: float = DEFAULT_TIMESTEP_S,
                 integrator: str = DEFAULT_INTEGRATOR, scene: bool = False,
                 check_timestep: bool = True) -> None:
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
        self.coupling = NoSlipCoupling(p.machine.sheave_radius_m)
        self.spec = build_spec(p, scenario.load_kg, scene=scene, coupling=self.coupling,
                               timestep_s=timestep_s, integrator=integrator)
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        self.timestep_s = timestep_s
        self.integrator = integrator
        self.ropes = RopeModel(p, scenario.load_kg)
        self.loop = SpeedLoop.from_params(p, scenario.balance_torque_error_N_m)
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

    # -- state by name (thesis coordinates) -------------------------------------------------
    def get_state(self) -> tuple[np.ndarray, np.ndarray, float]:
        """(q1..q5, their rates, M) from the MuJoCo state."""
        d = self.data
        return d.qpos[self.qadr].copy(), d.qvel[self.dadr].copy(), float(d.act[self.act_adr])

    def set_state(self, q: np.ndarray, v: np.ndarray, M: float, time_s: float = 0.0) -> None:
        """Write thesis coordinates into MuJoCo and set rope properties for this state."""
        d = self.data
        d.qpos[self.qadr] = q
        d.qvel[self.dadr] = v
        d.act[self.act_adr] = M
        d.time = time_s
        self.set_ropes(float(q[3]), self.coupling.elongations(np.asarray(q, dtype=float)))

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
        mdl.body_mass[self.body_car] = m2
        mdl.body_mass[self.body_cw] = m3
        return m2, m3

    def accelerations(self, q: np.ndarray, v: np.ndarray, M: float,
                      time_s: float = 0.0) -> tuple[np.ndarray, float]:
        """MuJoCo's q̈ (thesis coordinates) and dM/dt at a state — the derivative-level check."""
        self.set_state(q, v, M, time_s)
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
            mujoco.mj_forward(self.model, d)
        finally:
            self.model.actuator_actearly[self.act_motor] = early
        return d.qacc[self.dadr].copy(), float(d.act_dot[self.act_adr])

    # -- the per-step callback ------------------------------------------------------------
    def make_callback(self) -> Any:
        """The ``mjcb_control`` function: speed loop, balance torque, rope update, energy.

        It runs once per step (four times under RK4), so it works on memoryviews of MuJoCo's
        arrays (indexing one yields a Python float, ~3x cheaper than a numpy scalar) and
        inlines :meth:`RopeModel.at <hoisttwin.plant.ropes.RopeModel.at>`; ``tests`` check both
        against the reference implementations.
        """
        d, mdl = self.data, self.model
        qpos, qvel = memoryview(d.qpos), memoryview(d.qvel)
        ctrl, act = memoryview(d.ctrl), memoryview(d.act)
        tstiff, tdamp = memoryview(mdl.tendon_stiffness), memoryview(mdl.tendon_damping)
        bmass = memoryview(mdl.body_mass)
        i1, i2, i3, i4, i5 = self.qadr
        j1, j2, j3, j4, j5 = self.dadr
        tc, tw, bc, bw = self.tendon_car, self.tendon_cw, self.body_car, self.body_cw
        am, ab, aa = self.act_motor, self.act_balance, self.act_adr
        speed_at = self.scenario.reference.speed_at
        loop = self.loop
        Km, r, g = loop.gain_N_m_s, loop.sheave_radius_m, loop.gravity_m_s2
        rg = r * g
        err = loop.balance_torque_error_N_m
        h = self.timestep_s
        c1 = self.params.machine.support_damping_N_s_per_m
        c2 = self.params.machine.support_rotational_damping_N_m_s_per_rad
        ro = self.ropes
        rhoA, EA, dps = ro.rho_A_kg_m, ro.EA_N, ro.damping_per_stiffness_s
        L0, Ltot = ro.L0_m, ro.travel_m
        m2_fix, m3_fix = ro.car_side_fixed_kg, ro.cw_side_fixed_kg
        filt = 1.0 - math.exp(-h / loop.time_constant_s)  # filterexact gain per step
        W = self.energy
        track = self.track_energy
        # Semi-implicit Euler updates q with the *new* velocity (q_{n+1} = q_n + h·v_{n+1}),
        # so its velocities live half a step behind the positions (as in leapfrog). Comparing
        # them with the reference half a step earlier turns the position update into the
        # midpoint rule instead of a right Riemann sum, removing an O(h) lag of h/2·ω
        # (1.5e-3 rad at 30 rad/s, h = 1e-4 s). RK4 has no such staggering.
        t_shift = 0.0 if self.integrator == "RK4" else 0.5 * h

        def callback(_m: Any, _d: Any) -> None:
            v3 = qvel[j3]
            q4 = qpos[i4]
            v4 = qvel[j4]
            # Masses in force during this evaluation (set at the previous one).
            m2, m3 = bmass[bc], bmass[bw]
            u = Km * (speed_at(d.time - t_shift) / r - v3)
            ctrl[am] = u
            Mbal = rg * (m2 - m3) + err
            ctrl[ab] = Mbal
            if track:
                v1, v2, v5 = qvel[j1], qvel[j2], qvel[j5]
                ecd = v1 + r * v3 - v4
                ewd = v1 - r * v3 + v5
                q1, q3 = qpos[i1], qpos[i3]
                ec = q1 + r * q3 - q4
                ew = q1 - r * q3 + qpos[i5]
                L_car, L_cw = L0 - q4, L0 + Ltot + q4
                M = act[aa]
                # actearly: the force this step uses is the updated filter state.
                p_motor = (M + (u - M) * filt + Mbal) * (v3 - v2)
                W[0] += h * p_motor
                W[1] += h * g * (m3 * v5 - m2 * v4)
                W[2] += h * (c1 * v1 * v1 + c2 * v2 * v2 + tdamp[tc] * ecd * ecd
                             + tdamp[tw] * ewd * ewd)
                W[3] += h * 0.5 * v4 * (rhoA * (v5 * v5 - v4 * v4) + EA / L_car**2 * ec * ec
                                        - EA / L_cw**2 * ew * ew)
                W[5] += h * abs(p_motor)  # W[4] is W_friction: 0 without slip
            # Rope properties for the next evaluation, at the predicted car position
            # (RopeModel.at inlined: k = EA/L, c = d·k, rope mass ρA·L).
            qn = q4 + h * v4
            L_car = L0 - qn
            L_cw = L0 + Ltot + qn
            kc = EA / L_car
            kw = EA / L_cw
            tstiff[tc] = kc
            tstiff[tw] = kw
            # Tension-only ropes: the spring has a dead band below zero elongation
            # (NoSlipCoupling.install); the damping acts only while the rope is taut.
            q1, q3 = qpos[i1], qpos[i3]
            tdamp[tc] = dps * kc if q1 + r * q3 - q4 > 0.0 else 0.0
            tdamp[tw] = dps * kw if q1 - r * q3 + qpos[i5] > 0.0 else 0.0
            bmass[bc] = m2_fix + rhoA * L_car
            bmass[bw] = m3_fix + rhoA * L_cw

        return callback

    def run(self, t_samples: np.ndarray, x0: tuple[np.ndarray, np.ndarray, float],
            progress: Any = None) -> dict[str, np.ndarray]:
        """Step from ``x0`` and record the thesis coordinates at ``t_samples`` (s).

        Raises
        ------
        MujocoDivergenceError
            On a non-finite state or a MuJoCo warning, naming the time and the likely cause.
        """
        h = self.timestep_s
        dts = np.diff(t_samples)
        n_steps = np.rint(dts / h).astype(int)
        if np.any(np.abs(n_steps * h - dts) > 1e-9 * np.maximum(dts, 1.0)) or np.any(n_steps < 1):
            raise ParameterError(f"sample_interval_s = {float(dts[0]):g}: expected a whole "
                                 f"multiple of the MuJoCo time step ({h:g} s), e.g. 0.005 s")
        q0, v0, M0 = x0
        mujoco.mj_resetData(self.model, self.data)
        self.set_state(q0, v0, M0, float(t_samples[0]))
        self.energy[:] = 0.0
        n = t_samples.size
        Q, V = np.empty((n, 5)), np.empty((n, 5))
        Ms, E = np.empty(n), np.empty((n, self.energy.size))
        d, mdl = self.data, self.model
        Q[0], V[0], Ms[0] = q0, v0, M0
        E[0] = 0.0
        cb = self.make_callback()
        mujoco.set_mjcb_control(cb)
        try:
            qadr, dadr, aa = self.qadr, self.dadr, self.act_adr
            step_count = 0
            for i in range(1, n):
                k = int(n_steps[i - 1])
                mujoco.mj_step(mdl, d, nstep=k)
                step_count += k
                qp = d.qpos[qadr]
                # On divergence MuJoCo warns, resets the state and restarts time at 0; any of
                # the three ends the run here instead of looping on.
                # (d.warning.number is one array read, ~3 µs; building the per-warning
                # wrappers each sample cost ~135 µs, 1.4 s per 50 s run.)
                warned = []
                if d.warning.number.any():
                    warned = [mujoco.mjtWarning(j).name for j, w in enumerate(d.warning)
                              if w.number]
                if warned or not np.isfinite(qp).all() or abs(d.time - t_samples[i]) > 0.5 * h:
                    raise MujocoDivergenceError(self._divergence_message(t_samples[i - 1],
                                                                         warned))
                Q[i] = qp
                V[i] = d.qvel[dadr]
                Ms[i] = d.act[aa]
                E[i] = self.energy
                if progress is not None and i % 200 == 0:
                    progress(float(t_samples[i]))
            if progress is not None:
                progress(float(t_samples[-1]))
        finally:
            mujoco.set_mjcb_control(None)
        out = {"q": Q, "v": V, "M": Ms, "steps": step_count}
        for j, key in enumerate((*ENERGY_KEYS, "W_motor_gross")):
            out[key] = E[:, j] if self.track_energy else np.full(n, np.nan)
        return out

    def _divergence_message(self, t_last_ok: float, warned: list[str]) -> str:
        what = f"MuJoCo warning {', '.join(warned)}" if warned else "non-finite state"
        return (f"MuJoCo simulation diverged between t = {t_last_ok:.4f} s and the next sample "
                f"({what}). Likely cause: the time step {self.timestep_s:g} s is too large for "
                f"the speed loop (stable below "
                f"{speed_loop_step_limit(self.params, self.integrator):.3g} s with "
                f"{self.integrator}), or parameters far outside the thesis machine.")


def simulate_mujoco(scenario: Scenario, *, progress: bool = False,
                    timestep_s: float = DEFAULT_TIMESTEP_S,
                    integrator: str = DEFAULT_INTEGRATOR, track_energy: bool = False,
                    check_timestep: bool = True) -> RunResult:
    """Run a scenario on the MuJoCo twin and return the common RunResult.

    ``track_energy`` integrates the motor, gravity, dissipated and parametric work per step in
    the callback (for the energy balance in the summary); it costs ~50 % more wall time, so it
    is off by default and the summary's energy balance is then null.
    """
    twin = MujocoTwin(scenario, timestep_s=timestep_s, integrator=integrator,
                      check_timestep=check_timestep)
    twin.track_energy = track_energy
    x = AnalyticModel(scenario).initial_state()  # same initial state as the analytic model
    q0 = x[[STATE_INDEX[f"q{i}"] for i in range(1, 6)]]
    v0 = x[[STATE_INDEX[f"v{i}"] for i in range(1, 6)]]
    t = sample_times(scenario)
    cb = stderr_progress(scenario.duration_s, f"mujoco {scenario.label}") if progress else None
    wall0 = time.perf_counter()
    out = twin.run(t, (q0, v0, float(x[STATE_INDEX["M"]])), progress=cb)
    wall = time.perf_counter() - wall0
    energy = {k: out[k] for k in (*ENERGY_KEYS, "W_motor_gross")}
    solver = {"backend": f"MuJoCo {mujoco.__version__} (models/hoist.xml), Python callback",
              "method": integrator, "timestep_s": timestep_s, "steps": out["steps"],
              "rope_update": "every step, in mjcb_control, at the predicted next car position",
              "energy_integration": "rectangle rule per step" if track_energy else "off"}
    return make_result(scenario, "mujoco", t, out["q"], out["v"], out["M"], energy, solver, wall)
