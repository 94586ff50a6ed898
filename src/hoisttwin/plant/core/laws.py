"""The physical laws of the hoist, each written once (docs/model.md §8, the core contract).

Plain functions of floats (and small float64 tables), no objects, no numpy calls: the
analytic backend, both MuJoCo callbacks, the result's derived columns and the tests call
them as Python; :mod:`hoisttwin.plant.core.compiled` registers every one with numba, so the
compiled kernels inline this same source. Change a law here and every path changes with it.

Sign conventions are the thesis' (docs/model.md §1): q4 car position up +, 0 at the top
landing; q5 counterweight position down +; elongations e > 0 stretch a rope.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["rope_state", "side_mass_slopes", "tie_down_tension", "tension", "capstan_low",
           "capstan_stick_slip", "capstan_switching",
           "capstan_mode_after", "drive_block", "ripple_torque", "imbalance_force",
           "buffer_force", "brake_capacity", "phase_index", "bisect_right", "profile_speed",
           "profile_position", "hydraulic_buffer_force", "hydraulic_buffer_spring",
           "governor_witness", "safety_gear_force", "ucm_witness",
           "tension_sheave_forces", "tension_sheave_energy"]


# -- ropes ----------------------------------------------------------------------------------
def rope_state(q4: float, L0: float, travel: float, EA: float, dps: float, rhoA: float,
               m2_fixed: float, m3_fixed: float, ratio: float = 1.0, hang_car: float = 0.0,
               hang_cw: float = 0.0) -> tuple[float, float, float, float, float, float]:
    """Rope stiffness, damping and the lumped side masses at car position ``q4`` (m).

    Per fall L_car = L0 − q4, L_cw = L0 + travel + q4; with roping ratio i each side's rope
    is i falls long, so k = E·A/(i·L), c = d·k (``dps`` = d in s), and the side masses

        m2 = car + load + ρA·i·L_car + hang_car·(travel + q4),
        m3 = counterweight + ρA·i·L_cw − hang_cw·q4     (kg).

    The rope weight is lumped as the thesis does (the tension per fall at the sheave is
    m·g/i); ``hang_car``/``hang_cw`` (kg/m) are what hangs below car and counterweight and
    grows as they rise: compensation rope (both) and half the travelling cable (car); their
    values with the car at the bottom / top landing are in ``m2_fixed``/``m3_fixed``.

    Returns
    -------
    tuple
        ``(k_car, k_cw, c_car, c_cw, m2, m3)`` in N/m, N·s/m, kg.
    """
    L_car = L0 - q4
    L_cw = L0 + travel + q4
    k_car = EA / (ratio * L_car)
    k_cw = EA / (ratio * L_cw)
    return (k_car, k_cw, dps * k_car, dps * k_cw,
            m2_fixed + rhoA * ratio * L_car + hang_car * (travel + q4),
            m3_fixed + rhoA * ratio * L_cw - hang_cw * q4)


def tie_down_tension(q4: float, q5: float, v4: float, v5: float, e0: float, k: float,
                     c: float) -> float:
    """Tension the tie-down adds to each fall of the compensation loop, N.

    The loop hangs from car (up +q4) and counterweight (down +q5) round the tension sheave;
    with both moving together the sheave stays, and it would rise by (q4 − q5)/2 when one
    jumps while the other is held. Beyond the tie-down's clearance the sheave is held and the
    loop stretches by e = (q4 − q5) − e0 (``e0``: its value at rest plus twice the
    clearance): a tension-only spring–damper k·e + c·ė (k = E·A/loop length), pulling car
    and counterweight down. 0 while e ≤ 0 (the sheave free: its weight alone, in the side
    masses).
    """
    e = q4 - q5 - e0
    if e <= 0.0:
        return 0.0
    f = k * e + c * (v4 - v5)
    return f if f > 0.0 else 0.0


def side_mass_slopes(rhoA: float, ratio: float, hang_car: float, hang_cw: float
                     ) -> tuple[float, float]:
    """dm2/dq4 and dm3/dq4 of :func:`rope_state`, kg/m: the parametric power
    ½·(ṁ2·q̇4² + ṁ3·q̇5²) of the energy balance uses ṁ = (dm/dq4)·q̇4."""
    return -rhoA * ratio + hang_car, rhoA * ratio - hang_cw


def tension(k: float, c: float, e: float, rate: float) -> float:
    """Tension-only rope: k·e + c·ė while taut (e > 0), else 0 (N)."""
    return k * e + c * rate if e > 0.0 else 0.0


# -- rope–sheave coupling: the capstan (Euler–Eytelwein) law with Coulomb stick/slip ---------
def capstan_low(t_car: float, t_cw: float) -> float:
    """The lower rope tension, not below 0 (N): the capstan limits scale with it."""
    low = t_car if t_car < t_cw else t_cw
    return low if low > 0.0 else 0.0


def capstan_stick_slip(mode: int, hold: float, low: float, gain_s: float, gain_k: float
                       ) -> tuple[int, float]:
    """One evaluation of the stick/slip law: the mode after it and the friction on the rope.

    Parameters
    ----------
    mode : int
        0 sticking, +1 sliding with ṡ > 0 (car side down), −1 with ṡ < 0.
    hold : float
        The friction that would hold the rope, N (T_cw − T_car).
    low : float
        :func:`capstan_low` of the tensions, N.
    gain_s, gain_k : float
        e^(f·α) − 1 (static) and e^(f_k·α) − 1 (kinetic).

    Returns
    -------
    tuple
        ``(mode, F)``: sticking, F = ``hold`` while |hold| ≤ F_s = low·gain_s; beyond it the
        rope slides towards the heavier side and F = −σ·low·gain_k.
    """
    if mode == 0:
        if hold > low * gain_s or -hold > low * gain_s:
            mode = 1 if hold < 0.0 else -1
            return mode, -mode * low * gain_k
        return 0, hold
    return mode, -mode * low * gain_k


def capstan_switching(mode: int, t_car: float, t_cw: float, slip_speed: float,
                      gain_s: float) -> float:
    """> 0 where the mode must end: sticking, |T_cw − T_car| beyond F_s; sliding with
    sign σ, σ·ṡ below zero (the witness function of the hybrid integrators)."""
    if mode == 0:
        d = t_cw - t_car
        return (d if d > 0.0 else -d) - capstan_low(t_car, t_cw) * gain_s
    return -mode * slip_speed


def capstan_mode_after(t_car: float, t_cw: float, gain_s: float) -> int:
    """The mode at a switching instant (ṡ = 0): stick if F_s holds the tension difference,
    else slide towards the heavier side."""
    return capstan_stick_slip(0, t_cw - t_car, capstan_low(t_car, t_cw), gain_s, 0.0)[0]


# -- the drive's controller block (docs/control.md) ------------------------------------------
def drive_block(thesis: bool, kp: float, ki: float, kx: float, kxi: float, T_max: float,
                Mdot_max: float, tau: float, r: float, x_ref: float, v_ref: float,
                x_car: float, omega: float, M: float, Mbal: float, xi_speed: float,
                xi_position: float) -> tuple[float, float, float, float, float, float, float,
                                             bool, bool, bool, bool]:
    """The controller block (thesis P loop, PI, cascade; limits; anti-windup)::

        e_x   = x_ref − x_car                                  (cascade only, else 0)
        ω_cmd = v_ref/r + (Kx·e_x + Kxi·ξ_x)/r
        e_ω   = ω_cmd − ω
        u     = Kp·e_ω + Ki·ξ_ω                                (thesis: Ki = 0, Kp = Km)
        u_sat = clip(u, −T_max − M_bal, T_max − M_bal)         (T_max = 0: no limit)
        Ṁ     = clip((u_sat − M)/τ, −Ṁ_max, Ṁ_max)             (Ṁ_max = 0: no limit)
        torque on the rotor = clip(M + M_bal, −T_max, T_max)
        ξ̇_ω = e_ω, ξ̇_x = e_x; 0 while u is clipped and the error drives it further into the
        limit (conditional integration), and always 0 for the thesis loop

    Returns the tuple named by :data:`hoisttwin.plant.controller.DRIVE_OUTPUT_FIELDS`
    (rad/s, N·m, N·m, N·m/s, N·m, rad/s, m, then four flags).
    """
    if kx != 0.0 or kxi != 0.0:
        e_x = x_ref - x_car
        w_cmd = v_ref / r + (kx * e_x + kxi * xi_position) / r
    else:
        e_x = 0.0
        w_cmd = v_ref / r
    e_w = w_cmd - omega
    u = kp * e_w + ki * xi_speed
    u_sat = u
    if T_max > 0.0:
        if u > T_max - Mbal:
            u_sat = T_max - Mbal
        elif u < -T_max - Mbal:
            u_sat = -T_max - Mbal
    cmd_sat = u_sat != u
    Mdot = (u_sat - M) / tau
    rate_lim = False
    if Mdot_max > 0.0:
        if Mdot > Mdot_max:
            Mdot, rate_lim = Mdot_max, True
        elif Mdot < -Mdot_max:
            Mdot, rate_lim = -Mdot_max, True
    Mt = M + Mbal
    out_lim = False
    if T_max > 0.0:
        if Mt > T_max:
            Mt, out_lim = T_max, True
        elif Mt < -T_max:
            Mt, out_lim = -T_max, True
    integrating = (not cmd_sat) or e_w * (u - u_sat) < 0.0
    if thesis or not integrating:
        dxw = 0.0
        dxx = 0.0
    else:
        dxw = e_w if ki != 0.0 else 0.0
        dxx = e_x if kxi != 0.0 else 0.0
    return w_cmd, u, u_sat, Mdot, Mt, dxw, dxx, cmd_sat, rate_lim, out_lim, integrating


# -- excitations (docs/control.md §6) -------------------------------------------------------
def ripple_torque(q3: float, ripple: Any) -> float:
    """Torque ripple Σ A·sin(n·q3), N·m; ``ripple`` rows (A in N·m, order n)."""
    s = 0.0
    for k in range(ripple.shape[0]):
        s += ripple[k, 0] * math.sin(ripple[k, 1] * q3)
    return s


def imbalance_force(m_e: float, v3: float, q3: float) -> float:
    """Vertical force of the rotor imbalance on the stator, m_u·e·ω²·sin(q3), N."""
    return m_e * v3 * v3 * math.sin(q3) if m_e != 0.0 else 0.0


# -- buffers, brake, events (docs/events_model.md) ------------------------------------------
def buffer_force(k: float, c: float, compression: float, rate: float) -> float:
    """Unilateral spring–damper buffer: k·x + c·ẋ while compressed (x > 0) and pushing,
    never pulling (N; ``rate`` = dx/dt, + while compressing)."""
    if compression <= 0.0:
        return 0.0
    f = k * compression + c * rate
    return f if f > 0.0 else 0.0


def brake_capacity(t: float, start: float, rise: float, torque: float) -> float:
    """Static brake torque available at ``t`` (N·m): 0 before the rise starts at ``start``
    (NaN: released), a linear rise over ``rise`` s, then ``torque``."""
    if not start <= t:  # also NaN
        return 0.0
    if rise <= 0.0 or t >= start + rise:
        return torque
    return torque * (t - start) / rise


def bisect_right(a: Any, t: float) -> int:
    """Index where ``t`` would go in the sorted ``a``, after any equal entries."""
    lo, hi = 0, a.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if t < a[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


def phase_index(times: Any, t: float) -> int:
    """The row of the phase table in force at ``t`` (a change at t is in force at t;
    ``times[0]`` is −inf)."""
    return bisect_right(times, t) - 1


# -- the reference (plant.trajectory.Profile's coefficient tables) --------------------------
def profile_speed(starts: Any, coef: Any, t: float) -> float:
    """Reference speed at ``t`` (m/s) from the segment table: rows (t0, v0, a0, j/2)."""
    k = bisect_right(starts, t)
    tau = t - coef[k, 0]
    return coef[k, 1] + tau * (coef[k, 2] + tau * coef[k, 3])


def profile_position(starts: Any, coef: Any, t: float) -> float:
    """Reference position at ``t`` (m): rows (t0, p0, v0, a0/2, j/6)."""
    k = bisect_right(starts, t)
    tau = t - coef[k, 0]
    return coef[k, 1] + tau * (coef[k, 2] + tau * (coef[k, 3] + tau * coef[k, 4]))


# -- the safety chain: hydraulic buffers, governor, safety gear (docs/safety_chain.md) ------
#: Smallest 1 − x/S the orifice profile divides by. Striking, the law itself stays finite
#: to the end of the stroke (ẋ² falls as 1 − x/S); the bound matters only for a body at
#: rest on the buffer, which then sinks through the last 1e-4 of the stroke onto the solid
#: stop at ~1 cm/s instead of being held by an infinite force, and it bounds the force's
#: rate 2·c_h·ẋ/(m·(1 − x/S)) below ~1e3 1/s for MuJoCo's explicit step (h·rate < 0.2).
HYDRAULIC_XI_MIN = 1e-4
#: Stiffness (N/m) and damping (N·s/m) of a hydraulic buffer's solid stop beyond its stroke:
#: stiff against the buffer forces (a 3 t car resting on it sinks 3 mm), soft enough for
#: MuJoCo's explicit step (ω = √(k/m) ≈ 58 rad/s for 3 t; h·ω ≈ 7e-3 at h = 1.25e-4 s).
HYDRAULIC_SOLID_K_N_M = 1e7
HYDRAULIC_SOLID_C_N_S_M = 2e5


def hydraulic_buffer_spring(k: float, stroke: float, x: float) -> tuple[float, float]:
    """The conservative part of a hydraulic buffer at compression ``x`` (m): the return
    spring k·x and, beyond the stroke S, the solid stop; returns (force N, energy J)."""
    if x <= 0.0:
        return 0.0, 0.0
    f = k * x
    e = 0.5 * k * x * x
    if x > stroke:
        d = x - stroke
        f += HYDRAULIC_SOLID_K_N_M * d
        e += 0.5 * HYDRAULIC_SOLID_K_N_M * d * d
    return f, e


def hydraulic_buffer_force(c_h: float, stroke: float, k: float, c: float, compression: float,
                           rate: float) -> float:
    """Energy-dissipation (hydraulic) buffer, N (``rate`` = dx/dt, + while compressing).

    The orifice law F_o = c_h·ẋ²/(1 − x/S) while compressing: the orifice area shrinks as
    √(1 − x/S) along the stroke S (the pressure drop goes as (ẋ/A)²), which makes a body of
    mass m striking at the design speed v, with c_h = m·(g + v²/(2S))/v², decelerate at the
    constant v²/(2S) to rest exactly at the end of the stroke. Plus the return spring k·x, a
    linear damping c·ẋ and the solid stop beyond S (:func:`hydraulic_buffer_spring`); the
    profile is held at :data:`HYDRAULIC_XI_MIN` at the very end. Pushes only, never pulls.
    """
    if compression <= 0.0:
        return 0.0
    f = hydraulic_buffer_spring(k, stroke, compression)[0] + c * rate
    if rate > 0.0:
        xi = 1.0 - compression / stroke
        f += c_h * rate * rate / (xi if xi > HYDRAULIC_XI_MIN else HYDRAULIC_XI_MIN)
    if compression > stroke:
        f += HYDRAULIC_SOLID_C_N_S_M * rate
    return f if f > 0.0 else 0.0


def governor_witness(v4: float, trip_down: float, trip_up: float) -> float:
    """> 0 where the overspeed governor trips: the car going down faster than
    ``trip_down`` (m/s, 0: no governor), or up faster than ``trip_up`` (0: no ascending-car
    overspeed protection). The witness function of the hybrid integrator."""
    w = -1.0
    if trip_down > 0.0:
        w = -v4 - trip_down
    if trip_up > 0.0:
        u = v4 - trip_up
        if u > w:
            w = u
    return w


def safety_gear_force(state: float, force: float) -> float:
    """Force of the progressive safety gear on the car, N (up +): gripping while the car
    slides down (``state`` −1: Coulomb, +force against the downward speed), else 0 (0: not
    engaged; 2: the car is held, :mod:`.lumped` locks it)."""
    return force if state == -1.0 else 0.0


def ucm_witness(t: float, q4: float, x0: float, zone: float, until: float) -> float:
    """> 0 where the unintended-car-movement detection trips: the car parked at the landing
    ``x0`` (m) with its doors open (before ``until``, s, the first trip's start) farther than
    ``zone`` (m) from it (``zone`` 0: no detection)."""
    if zone <= 0.0 or t >= until:
        return -1.0
    d = q4 - x0
    return (d if d > 0.0 else -d) - zone


# -- the compensation's tension sheave as a body of its own (docs/hoistway.md §3a) ----------
#: The tie-down as a stiff one-sided stop on the sheave's upward travel: its stiffness
#: k = m_ts·ω² and damping c = 2·ζ·m_ts·ω from these. ω = 300 rad/s (48 Hz) is 10x the
#: sheave's bounce on the compensation ropes of the 6 m/s machine (√(4k/m) = 29 rad/s,
#: k = 4.1e7 N/158 m, m = 1200 kg: 1.1e8 N/m against 1.0e6 N/m), so the stop yields 1.4 mm
#: under 150 kN, and keeps h·ω = 0.04 at MuJoCo's step h = 1.25e-4 s. ζ = 0.5: the device's
#: rubber or spring buffer is well damped (restitution e^(−πζ/√(1−ζ²)) = 0.16).
TIE_DOWN_STOP_OMEGA_RAD_S = 300.0
TIE_DOWN_STOP_ZETA = 0.5


def tension_sheave_forces(q4: float, q5: float, v4: float, v5: float, y: float, vy: float,
                          e0: float, k: float, c: float, y_stop: float, k_stop: float,
                          c_stop: float) -> tuple[float, float]:
    """The compensation loop's tension and the tie-down's force on a moving tension sheave.

    The compensation ropes run from the car's bottom (up +``q4``) down round the sheave
    (up +``y``, m) and up to the counterweight's bottom (down +``q5``): the car fall is
    h + L_tot + q4 − y long, the counterweight fall h − q5 − y. The sheave turns freely
    (its rotational inertia left out), so both falls carry one tension, that of the two
    falls in series: 1/k = L_car/(E·A) + L_cw/(E·A), whose sum of lengths is the loop's
    2h + L_tot whatever the car position (k constant, conservative). The loop stretches by

        e = (q4 − q5 − 2y) − e0,   T = k·e + c·ė  while e > 0 (tension only, :func:`tension`),

    (``e0``: q4 − q5 at the start, so that y = 0 is where the sheave would hang on unstretched
    ropes). The tie-down is a stiff one-sided stop at ``y_stop`` (its rest position plus the
    clearance): :func:`buffer_force` of the sheave's rise beyond it, pushing it down
    (``k_stop`` 0: none). Returns ``(T, F_stop)`` in N: T pulls the car and the counterweight
    down and the sheave up (2·T), F_stop pushes the sheave down.
    """
    T = tension(k, c, q4 - q5 - 2.0 * y - e0, v4 - v5 - 2.0 * vy)
    F = buffer_force(k_stop, c_stop, y - y_stop, vy) if k_stop > 0.0 else 0.0
    return T, F


def tension_sheave_energy(q4: float, q5: float, v4: float, v5: float, y: float, vy: float,
                          e0: float, k: float, c: float, y_stop: float, k_stop: float,
                          c_stop: float) -> tuple[float, float]:
    """The energy terms of :func:`tension_sheave_forces`: (elastic energy J, dissipated power W).

    Elastic ½·k·e² of the loop while taut and ½·k_stop·d² of the stop while pressed
    (d = y − y_stop > 0); dissipated c·ė² of the loop while taut and (F_stop − k_stop·d)·ẏ
    of the stop (its damping, as :func:`buffer_force` applies it: pushing only).
    """
    e = q4 - q5 - 2.0 * y - e0
    ed = v4 - v5 - 2.0 * vy
    energy = 0.0
    power = 0.0
    if e > 0.0:
        energy += 0.5 * k * e * e
        power += c * ed * ed
    d = y - y_stop
    if k_stop > 0.0 and d > 0.0:
        energy += 0.5 * k_stop * d * d
        power += (buffer_force(k_stop, c_stop, d, vy) - k_stop * d) * vy
    return energy, power
