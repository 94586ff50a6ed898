"""The MuJoCo twin's per-step callback body: one source for the Python and compiled callbacks.

MuJoCo calls ``mjcb_control`` once per Euler step, after the position and velocity stages
(tendon lengths and velocities, passive forces) and before the accelerations. The callback
applies the laws of :mod:`hoisttwin.plant.core.laws` to MuJoCo's arrays:

1. :func:`before_step` — state changes that need MuJoCo's velocity stage again: a rope slide
   that stopped within the last step (ṡ := 0) and a car hold that begins (q̇4 := 0, its
   kinetic energy booked as dissipated). It returns True when the caller must run
   ``mj_fwdVelocity`` before :func:`control_step`.
2. :func:`control_step` — rope stick/slip, brake and held car (events), the drive's
   controller block with the balance torque, imbalance and ripple, the energy integrals,
   and the rope stiffness, damping and masses for the next evaluation.

The Python callback (``MujocoTwin`` with ``callback="python"``) calls these functions with
memoryviews of MuJoCo's arrays; the compiled one (:mod:`hoisttwin.plant.native`) compiles
this file with numba and calls them from a ``cfunc`` with arrays over the same memory. Both
read the parameters and keep their states in the case record (:mod:`.record`) in
``mjData.userdata``.

The motor actuator is ``filterexact`` with ``actearly``: this step's force uses
M' = M + (ctrl − M)·(1 − e^(−h/τ)), so the torque-rate limit clips that increment to
±Ṁ_max·h and ctrl is chosen to produce it; the torque limit clips M' + M_bal through the
balance actuator (ctrl = clip(M' + M_bal) − M'). Semi-implicit Euler updates q with the new
velocity, so velocities live half a step behind positions: the speed reference is read at
t − h/2 (``TSHIFT``), which makes the position update the midpoint rule.
"""

from __future__ import annotations

from typing import Any

from hoisttwin.plant.core import record as rec
from hoisttwin.plant.core.laws import (
    brake_capacity,
    buffer_force,
    capstan_low,
    capstan_stick_slip,
    drive_block,
    governor_witness,
    hydraulic_buffer_force,
    hydraulic_buffer_spring,
    imbalance_force,
    phase_index,
    profile_position,
    profile_speed,
    ripple_torque,
    rope_state,
    safety_gear_force,
    side_mass_slopes,
    tension,
    tension_sheave_energy,
    tension_sheave_forces,
    tie_down_tension,
    ucm_witness,
)

__all__ = ["before_step", "control_step", "safety_forces", "tension_sheave_step",
           "segment_energy", "segment_ropes"]


def before_step(R: Any, I: Any, time: float, qvel: Any, bmass: Any, pht: Any, phf: Any
                ) -> bool:
    """Velocity resets due at this step; True if the velocity stage must be evaluated again.

    ``R``, ``I``: the case record as float64 and int64; ``qvel``, ``bmass``: MuJoCo's arrays;
    ``pht``, ``phf``: the phase table (times, rows of :data:`record.PHASE_COLUMNS`).
    """
    again = False
    if I[rec.SLIP] != 0:
        mode = I[rec.MODE]
        js = I[rec.JS]
        if mode != 0 and mode * qvel[js] <= 0.0:  # the slide stopped within the last step
            qvel[js] = 0.0
            I[rec.STOPPED] = 1
            again = True
    if I[rec.EVENTS] != 0:
        held = phf[phase_index(pht, time), 4] != 0.0 or I[rec.GEAR] == 2
        if held and I[rec.HELD] == 0:  # the car stops at once (as the analytic model)
            I[rec.HELD] = 1
            j4 = I[rec.J4]
            if I[rec.TRACK] != 0:  # its kinetic energy: dissipated in the impact
                R[rec.W0 + 2] += 0.5 * bmass[I[rec.BC]] * qvel[j4] * qvel[j4]
            if I[rec.SEG] != 0 and I[rec.NSEG] > 1:
                # The rope nodes hang from the car (nested): the bottom link's rate takes up
                # q̇4, so that every node keeps its speed (only the car stops).
                qvel[I[rec.DNC]] += qvel[j4]
            qvel[j4] = 0.0
            again = True
        elif held and I[rec.HELD] == 1 and I[rec.SEG_HEAVY] != 0:
            again = _heavy_car_reset(R, I, qvel)
    return again


def _heavy_car_reset(R: Any, I: Any, qvel: Any) -> bool:
    """N-link ropes: the held car's second stop, at the first step its heavy mass is in force.

    MuJoCo builds the mass matrix before the callback, so the step that stopped the car ran
    with its own mass: the tree's mass coupling gave it h·q̈4 of speed (measured 0.0105 m/s
    after a stop from 2.98 m/s in case 1), which the heavy car then kept: it crept 11 mm in
    1 s. Stopped again here the same way (the bottom link's rate takes it up), it stays.
    """
    I[rec.HELD] = 2
    j4 = I[rec.J4]
    if I[rec.TRACK] != 0:  # its kinetic energy, dissipated as at the first stop; the car's
        # fixed mass, its half-node (ρA·L/2N, < 1 % of it) left out
        R[rec.W0 + 2] += 0.5 * R[rec.M2FIX] * qvel[j4] * qvel[j4]
    if I[rec.NSEG] > 1:
        qvel[I[rec.DNC]] += qvel[j4]
    qvel[j4] = 0.0
    return True


def _brake_start(R: Any, I: Any, start: float) -> float:
    """The brake's rise start in force: the phase's, or the governor trip's (the safety
    chain applies the brake ``BRAKE_DELAY`` after the trip), whichever is earlier (NaN:
    released)."""
    if I[rec.TRIPPED] != 0:
        ts = R[rec.T_TRIP] + R[rec.BRAKE_DELAY]
        if not start <= ts:  # also NaN
            return ts
    return start


def safety_forces(R: Any, I: Any, time: float, qpos: Any, qvel: Any) -> tuple[float, float]:
    """The safety chain per step: the governor's check (state-triggered: it trips on the
    first step with the car beyond a trip speed) and the unintended-car-movement watch (the
    parked car beyond its detection distance from the landing), the gear's engagement
    after its delay and its stop (the car's speed reaching 0: held from the next step), and
    the forces on the car (hydraulic buffer + gear, up +) and on the counterweight
    (hydraulic buffer, up +).
    """
    j4 = I[rec.J4]
    v4 = qvel[j4]
    if I[rec.EVENTS] != 0 and (R[rec.GOV_DOWN] > 0.0 or R[rec.GOV_UP] > 0.0
                               or R[rec.UCM_ZONE] > 0.0):
        if I[rec.TRIPPED] == 0:
            if governor_witness(v4, R[rec.GOV_DOWN], R[rec.GOV_UP]) > 0.0:
                I[rec.TRIPPED] = -1 if v4 < 0.0 else 1
                R[rec.T_TRIP] = time
                R[rec.V_TRIP] = v4
            elif ucm_witness(time, qpos[I[rec.I4]], R[rec.UCM_X0], R[rec.UCM_ZONE],
                             R[rec.UCM_UNTIL]) > 0.0:
                I[rec.TRIPPED] = 2  # unintended car movement: the brake stops the car
                R[rec.T_TRIP] = time
                R[rec.V_TRIP] = v4
        elif I[rec.TRIPPED] == -1:
            gear = I[rec.GEAR]
            if gear == 0 and time >= R[rec.T_TRIP] + R[rec.GEAR_DELAY] - 1e-12:
                if v4 < 0.0:
                    I[rec.GEAR] = -1
                else:
                    I[rec.GEAR] = 2
                    R[rec.T_GEAR_STOP] = time
            elif gear == -1 and v4 >= 0.0:
                I[rec.GEAR] = 2
                R[rec.T_GEAR_STOP] = time
    f_car = safety_gear_force(I[rec.GEAR], R[rec.GEAR_F]) if I[rec.EVENTS] != 0 else 0.0
    f_cw = 0.0
    if I[rec.BUFFERS] != 0 and I[rec.BTYPE] != 0:
        kb, cb = R[rec.KB], R[rec.CB]
        xb = R[rec.ZC] - qpos[I[rec.I4]]
        if xb > 0.0:
            f_car += hydraulic_buffer_force(R[rec.CHC], R[rec.SC], kb, cb, xb, -v4)
        xb = qpos[I[rec.I5]] - R[rec.ZW]
        if xb > 0.0:
            f_cw = hydraulic_buffer_force(R[rec.CHW], R[rec.SW], kb, cb, xb, qvel[I[rec.J5]])
    return f_car, f_cw


def tension_sheave_step(R: Any, I: Any, qpos: Any, qvel: Any, applied: Any
                        ) -> tuple[float, float, float]:
    """The moving tension sheave per step (docs/hoistway.md §3a): the loop's tension T and
    the tie-down stop's force by :func:`~.laws.tension_sheave_forces`, 2·T − F_stop applied
    on the sheave's slide joint (MuJoCo adds its weight). Returns ``(T, gravity power,
    dissipated power)`` (N, W); T is for the caller to apply on car and counterweight."""
    its, jts = I[rec.ITS], I[rec.JTS]
    vy = qvel[jts]
    args = (qpos[I[rec.I4]], qpos[I[rec.I5]], qvel[I[rec.J4]], qvel[I[rec.J5]], qpos[its], vy,
            R[rec.TSE0], R[rec.TSK], R[rec.TSC], R[rec.TSY0], R[rec.TSSK], R[rec.TSSC])
    T, Fs = tension_sheave_forces(*args)
    applied[jts] = 2.0 * T - Fs
    return T, -R[rec.TSM] * R[rec.G] * vy, tension_sheave_energy(*args)[1]


def control_step(R: Any, I: Any, time: float, qpos: Any, qvel: Any, ctrl: Any, act: Any,
                 tlen: Any, tvel: Any, tstiff: Any, tdamp: Any, tfric: Any, passive: Any,
                 applied: Any, bias: Any, bmass: Any, starts: Any, speedc: Any, posc: Any,
                 ripple: Any, pht: Any, phf: Any) -> None:
    """One evaluation of the callback (module docstring); arrays are MuJoCo's, by index."""
    tc, tw, bc, bw = I[rec.TC], I[rec.TW], I[rec.BC], I[rec.BW]
    am, ab, aa = I[rec.AM], I[rec.AB], I[rec.AA]
    j1, j2, j3, j4 = I[rec.J1], I[rec.J2], I[rec.J3], I[rec.J4]
    h = R[rec.H]
    I[rec.CALLS] += 1
    F = 0.0
    vs = 0.0
    # The tendon lengths are the rope elongations (slip included), from MuJoCo's position
    # stage; the stiffness and damping in force were set by the previous call.
    ec, ew = tlen[tc], tlen[tw]
    if I[rec.SLIP] != 0:  # -- rope slip: the capstan stick/slip law on the slip joint ------
        js = I[rec.JS]
        before = I[rec.MODE]
        mode = before
        vs = qvel[js]
        if I[rec.STOPPED] != 0:  # before_step set ṡ = 0: the law as from a stick
            I[rec.STOPPED] = 0
            mode = 0
            vs = 0.0
        Tc = tension(tstiff[tc], tdamp[tc], ec, tvel[tc])
        Tw = tension(tstiff[tw], tdamp[tw], ew, tvel[tw])
        # Sticking, −(passive force) on the slip joint (T_cw − T_car) holds it: s̈ = 0.
        mode, F = capstan_stick_slip(mode, -passive[js], capstan_low(Tc, Tw), R[rec.GAIN_S],
                                     R[rec.GAIN_K])
        applied[js] = F
        if mode != before:
            I[rec.MODE] = mode
            I[rec.SWITCHES] += 1
    drive_on = True
    ctrl_on = True
    offset = 0.0
    brake_now = 0.0
    f_car, f_cw = safety_forces(R, I, time, qpos, qvel)
    held_now = False
    if I[rec.EVENTS] != 0:  # -- events: brake, held car, drive off (docs/events_model.md) --
        k = phase_index(pht, time)
        drive_on = phf[k, 0] != 0.0 and I[rec.TRIPPED] == 0  # a trip: the drive is off
        ctrl_on = phf[k, 1] != 0.0
        offset = phf[k, 2]
        brake_now = brake_capacity(time, _brake_start(R, I, phf[k, 3]), R[rec.BRAKE_RISE],
                                   R[rec.BRAKE_T])
        # MuJoCo makes the friction constraint in the position stage, before this call, so
        # the friction loss written here acts at the next step: the torque at t + h.
        tn = time + h
        cap = brake_capacity(tn, _brake_start(R, I, phf[phase_index(pht, tn), 3]),
                             R[rec.BRAKE_RISE], R[rec.BRAKE_T])
        w = qvel[j3] - qvel[j2]
        ws = R[rec.W_STICK]
        tfric[I[rec.TG]] = cap if -ws < w < ws else R[rec.BRAKE_KIN] * cap
        held_phase = phf[k, 4] != 0.0 or I[rec.GEAR] == 2
        if I[rec.SEG] != 0:  # N-link ropes: held through the heavy car (segment_ropes)
            I[rec.SEG_HOLD] = 1 if held_phase else 0
            held_phase = held_phase or I[rec.SEG_HEAVY] != 0
        if held_phase:
            held_now = True
            applied[j4] = bias[j4] - passive[j4]  # q̈4 = 0 exactly (lumped ropes)
        else:
            if I[rec.HELD] != 0:
                I[rec.HELD] = 0
            applied[j4] = f_car
    elif I[rec.BUFFERS] != 0 and I[rec.BTYPE] != 0:
        applied[j4] = f_car
    if I[rec.BUFFERS] != 0 and I[rec.BTYPE] != 0:
        applied[I[rec.J5]] = -f_cw  # q5 is down +: the buffer pushes up
    # -- the controller block, balance torque, excitations -----------------------------------
    v3 = qvel[j3]
    q4 = qpos[I[rec.I4]]
    v4 = qvel[j4]
    m2, m3 = bmass[bc], bmass[bw]  # in force during this evaluation (set at the previous)
    if I[rec.SEG] != 0:  # N-link ropes: the end bodies carry half a node; the lumped totals
        m2, m3 = R[rec.SEG_M2], R[rec.SEG_M3]
    r = R[rec.RADIUS]
    filt = R[rec.FILT]
    M = act[aa]
    Mt = 0.0
    if ctrl_on:
        Mbal = R[rec.RG] * (m2 - m3) + R[rec.ERR]
        if I[rec.VREF_ON] != 0:  # an external reference (FMU input), held over the step
            v_ref = R[rec.VREF]
        else:
            v_ref = profile_speed(starts, speedc, time - R[rec.TSHIFT])
        x_ref = profile_position(starts, posc, time) if I[rec.POSLOOP] != 0 else 0.0
        out = drive_block(I[rec.THESIS] != 0, R[rec.KP], R[rec.KI], R[rec.KX], R[rec.KXI],
                          R[rec.TLIM], 0.0, R[rec.TAU], r, x_ref, v_ref, q4, v3, M, Mbal,
                          R[rec.XI0], R[rec.XI1])
        u_sat = out[2]
        dM = (u_sat - M) * filt
        Rh = R[rec.RH]
        if Rh > 0.0:  # the rate limit on the discrete filter increment
            if dM > Rh:
                dM = Rh
            elif dM < -Rh:
                dM = -Rh
            ctrl[am] = M + dM / filt
        else:
            ctrl[am] = u_sat
        Mn = M + dM
        Mt = Mn + Mbal
        T = R[rec.TLIM]
        if T > 0.0:
            if Mt > T:
                Mt = T
            elif Mt < -T:
                Mt = -T
            ctrl[ab] = Mt - Mn
        else:
            ctrl[ab] = Mbal
        R[rec.XI0] += h * out[5]
        R[rec.XI1] += h * out[6]
    rip = 0.0
    if I[rec.EXCITE] != 0:
        q3 = qpos[I[rec.I3]]
        if I[rec.NRIP] > 0:
            rip = ripple_torque(q3, ripple)
            ctrl[ab] += rip
        applied[j1] = imbalance_force(R[rec.IMB], v3, q3)
    if I[rec.EVENTS] != 0:  # the drive off: no torque (M = 0), or a fault's offset added
        if not drive_on:
            act[aa] = 0.0
            ctrl[am] = 0.0
            ctrl[ab] = 0.0
        else:
            ctrl[ab] += offset
    Ttd = 0.0
    p_sheave = 0.0
    d_sheave = 0.0
    if I[rec.TS] != 0:  # the moving tension sheave: the loop's tension pulls both down
        Ttd, p_sheave, d_sheave = tension_sheave_step(R, I, qpos, qvel, applied)
        applied[I[rec.J5]] = Ttd - f_cw
        if not held_now:
            applied[j4] = f_car - Ttd
    elif I[rec.TD] != 0:  # the tie-down holds the compensation loop: it pulls both down
        j5 = I[rec.J5]
        Ttd = tie_down_tension(q4, qpos[I[rec.I5]], v4, qvel[j5], R[rec.TDE0], R[rec.TDK],
                               R[rec.TDC])
        # the counterweight's joint points down; with the hydraulic buffers' and the safety
        # gear's forces of safety_forces (written above, 0 without them)
        applied[j5] = Ttd - f_cw
        if not held_now:
            applied[j4] = f_car - Ttd
    L0, Ltot, ea, rhoA = R[rec.LBEYOND], R[rec.LTOT], R[rec.EA], R[rec.RHOA]
    if I[rec.TRACK] != 0:  # -- energy integrals (rectangle rule per step) ------------------
        v1, v2, v5 = qvel[j1], qvel[j2], qvel[I[rec.J5]]
        ecd, ewd = tvel[tc], tvel[tw]
        L_car, L_cw = L0 - q4, L0 + Ltot + q4
        ecp = ec if ec > 0.0 else 0.0
        ewp = ew if ew > 0.0 else 0.0
        s2, s3 = side_mass_slopes(rhoA, R[rec.RR], R[rec.HC], R[rec.HW])
        eai = ea / R[rec.RR]  # k·L of each side's i falls
        w32 = v3 - v2
        p_motor = (Mt + rip) * w32
        if I[rec.EVENTS] != 0:  # the drive's torque as applied: 0 while off
            p_motor = (p_motor + offset * w32) if drive_on else 0.0
        W = rec.W0
        R[W] += h * p_motor
        if I[rec.SEG] != 0:  # gravity, damping and parametric power of the links and nodes
            segment_energy(R, I, qvel, tlen, tvel, tdamp, bmass, q4, v4)
        else:
            R[W + 1] += h * (R[rec.G] * (m3 * v5 - m2 * v4) + p_sheave)
            R[W + 2] += h * d_sheave
            R[W + 2] += h * (R[rec.C1] * v1 * v1 + R[rec.C2] * v2 * v2 + tdamp[tc] * ecd * ecd
                             + tdamp[tw] * ewd * ewd)
            R[W + 3] += h * 0.5 * v4 * (s2 * v4 * v4 + s3 * v5 * v5
                                        + eai / L_car**2.0 * ecp * ecp
                                        - eai / L_cw**2.0 * ewp * ewp)
        if Ttd > 0.0:  # the tie-down's damping, c·ė² while it holds
            R[W + 2] += h * R[rec.TDC] * (v4 - v5) * (v4 - v5)
        R[W + 4] -= h * F * vs  # rope friction work: 0 without slip and while sticking
        R[W + 5] += h * abs(p_motor)
        if I[rec.EVENTS] != 0 and not -R[rec.W_STICK] < w32 < R[rec.W_STICK]:
            # Brake dissipation by its law: sliding, kinetic torque × |q̇3 − q̇2|.
            R[W + 4] += h * R[rec.BRAKE_KIN] * brake_now * abs(w32)
        if I[rec.BUFFERS] != 0 and I[rec.BTYPE] != 0:  # hydraulic: (F − spring)·ẋ
            kb = R[rec.KB]
            xb = R[rec.ZC] - q4
            if xb > 0.0:
                R[W + 2] += h * (f_car - safety_gear_force(I[rec.GEAR], R[rec.GEAR_F])
                                 - hydraulic_buffer_spring(kb, R[rec.SC], xb)[0]) * -v4
            xb = qpos[I[rec.I5]] - R[rec.ZW]
            if xb > 0.0:
                R[W + 2] += h * (f_cw - hydraulic_buffer_spring(kb, R[rec.SW], xb)[0]) * v5
        elif I[rec.BUFFERS] != 0:  # the buffers' damping work, (F − k·x)·ẋ while compressed
            kb, cb = R[rec.KB], R[rec.CB]
            xb = R[rec.ZC] - q4
            if xb > 0.0:
                R[W + 2] += h * (buffer_force(kb, cb, xb, -v4) - kb * xb) * -v4
            xb = qpos[I[rec.I5]] - R[rec.ZW]
            if xb > 0.0:
                R[W + 2] += h * (buffer_force(kb, cb, xb, v5) - kb * xb) * v5
        if I[rec.GEAR] == -1:  # the gear's friction work, F·|q̇4|
            R[W + 2] -= h * safety_gear_force(I[rec.GEAR], R[rec.GEAR_F]) * v4
    # -- rope properties for the next evaluation, at the predicted car position --------------
    if I[rec.SEG] != 0:  # N links per rope: segment_ropes (the callbacks call it next)
        return
    kc, kw, cc, cw, m2n, m3n = rope_state(q4 + h * v4, L0, Ltot, ea, R[rec.DPS], rhoA,
                                          R[rec.M2FIX], R[rec.M3FIX], R[rec.RR], R[rec.HC],
                                          R[rec.HW])
    tstiff[tc] = kc
    tstiff[tw] = kw
    # Tension-only ropes: the spring has a dead band below zero elongation
    # (NoSlipCoupling.install); the damping acts only while the rope is taut.
    tdamp[tc] = cc if ec > 0.0 else 0.0
    tdamp[tw] = cw if ew > 0.0 else 0.0
    bmass[bc] = m2n
    bmass[bw] = m3n


# -- N-link ropes (the segmented twin, hoisttwin.plant.segmented) ---------------------------
def segment_energy(R: Any, I: Any, qvel: Any, tlen: Any, tvel: Any, tdamp: Any, bmass: Any,
                   q4: float, v4: float) -> None:
    """The energy flows of N-link ropes over one step (rectangle rule), into the record.

    Gravity on the end bodies, every node and the rim half-nodes (their forces in force,
    ``SEG_F1``/``SEG_F3``); damping of the machine and every link; the parametric power
    ½·ṁ·v² + ½·k̇·e² of every node and link (L̇_car = −q̇4, L̇_cw = +q̇4; node masses ρA·L/N,
    the end bodies and the rim half of that; link stiffness N·E·A/L). Node speeds are the
    end body's ± the link rates below each node (nested chain). The work of the top links'
    coupling terms is booked by :func:`segment_ropes` (``SEG_WINT``).

    With roping ratio i (docs/hoistway_chain.md §5) the node joints are vertical
    displacements, so the node bodies' masses i·ρA·L/N are inertia and weight alike; the rim
    half-nodes' inertia in rope coordinates is ρA·L/(2·i·N) per side; the end bodies carry
    what hangs below them (ṁ = HC·q̇4, −HW·q̇4) and the link stiffness is N·E·A/(i·L).
    """
    n = I[rec.NSEG]
    h, g = R[rec.H], R[rec.G]
    ri = R[rec.RR]  # the roping ratio i
    r = R[rec.RADIUS] * ri  # the sheave's radius (RADIUS is r/i: the car's travel per radian)
    v1, v2, v3, v5 = qvel[I[rec.J1]], qvel[I[rec.J2]], qvel[I[rec.J3]], qvel[I[rec.J5]]
    mc = bmass[I[rec.NBC]] if n > 1 else 0.0
    mw = bmass[I[rec.NBW]] if n > 1 else 0.0
    wc, ww = v4, v5  # node speeds from the bottom node up (car up +, counterweight down +)
    sum_c = sum_w = sq_c = sq_w = 0.0
    dnc, dnw = I[rec.DNC], I[rec.DNW]
    for k in range(n - 1):
        wc += qvel[dnc + k]
        ww -= qvel[dnw + k]
        sum_c += wc
        sum_w += ww
        sq_c += wc * wc
        sq_w += ww * ww
    tc, tw = I[rec.TC], I[rec.TW]
    m_car = bmass[I[rec.BC]]
    if I[rec.SEG_HEAVY] != 0:  # the held car's mass is a device: its own (it stands still)
        m_car = (R[rec.M2FIX] + R[rec.HC] * (R[rec.LTOT] + q4)
                 + 0.5 * ri * R[rec.RHOA] * (R[rec.LBEYOND] - q4) / n)
    p_grav = (-g * (m_car * v4 + mc * sum_c) + g * (bmass[I[rec.BW]] * v5 + mw * sum_w)
              + R[rec.SEG_F1] * v1 + R[rec.SEG_F3] * v3)
    p_diss = R[rec.C1] * v1 * v1 + R[rec.C2] * v2 * v2
    ela_c = ela_w = 0.0
    for i in range(n):
        p_diss += tdamp[tc + i] * tvel[tc + i] * tvel[tc + i]
        p_diss += tdamp[tw + i] * tvel[tw + i] * tvel[tw + i]
        ec, ew = tlen[tc + i], tlen[tw + i]
        if ec > 0.0:
            ela_c += ec * ec
        if ew > 0.0:
            ela_w += ew * ew
    L0, Ltot, rhoA = R[rec.LBEYOND], R[rec.LTOT], R[rec.RHOA]
    L_c, L_w = L0 - q4, L0 + Ltot + q4
    dm_c, dm_w = -ri * rhoA * v4 / n, ri * rhoA * v4 / n  # the node bodies' ṁ
    # The end bodies' ṁ: their half-node's and what hangs below them (HC, HW; 0 at 1:1
    # without a hoistway, where this sum is the former one exactly).
    hang = R[rec.HC] * v4 * v4 * v4 - R[rec.HW] * v4 * v5 * v5
    kin = (dm_c * (sq_c + 0.5 * v4 * v4) + dm_w * (sq_w + 0.5 * v5 * v5)
           + 0.5 * (dm_c + dm_w) / (ri * ri) * (v1 * v1 + r * r * v3 * v3) + hang)
    ela = n * R[rec.EA] / ri * v4 * (ela_c / L_c**2.0 - ela_w / L_w**2.0)
    W = rec.W0
    R[W + 1] += h * p_grav
    R[W + 2] += h * p_diss
    R[W + 3] += h * 0.5 * (kin + ela)


def _top_coupling(R: Any, I: Any, qvel: Any, tdamp: Any, applied: Any, xfrc: Any) -> None:
    """The top links' damping coupling that MuJoCo's implicit step drops, restored.

    ``implicitfast`` keeps the damping derivative only within a kinematic tree; each top
    link couples the machine's tree (rim velocity a·v: q̇1 ± r·q̇3) with its rope's (b·v: the
    top node's speed, − for the car side). Its implicit step solves
    (M − h·D_tree)·Δv = h·f, and the dropped part D_x = −c·(a·bᵀ + b·aᵀ) acts as a spurious
    force −c·(a·(a·Δv) + b·(b·Δv)): in a steady acceleration (a·Δv = −b·Δv) an extra mass
    c·h at both ends of the link, 0.6 % of the machine's inertia for N = 20 at h = 1.25e-4 s
    (docs/ropes.md §2). The force h·D_x·Δv/h = −c·(a·(b·Δv) + b·(a·Δv)) with the last
    step's Δv is applied here (on q1, q3 and the top node's body), which cancels it to
    O(h·Δ(Δv)). With ``SEG_FIX`` = 0 only its work is booked (``SEG_WINT``), as before.
    With rope slip the top links have a third part, the slip joint (its own tree; ∓ṡ):
    the coupling to it is restored on q1, q3 and the top nodes, and on the slip joint only
    while the rope slides (sticking, control_step's cancellation holds ṡ = 0 exactly).
    """
    n = I[rec.NSEG]
    ri = R[rec.RR]  # the roping ratio i
    h, r = R[rec.H], R[rec.RADIUS] * ri  # the sheave's radius (RADIUS is r/i)
    v1, v3 = qvel[I[rec.J1]], qvel[I[rec.J3]]
    wc, ww = qvel[I[rec.J4]], qvel[I[rec.J5]]
    dnc, dnw = I[rec.DNC], I[rec.DNW]
    for k in range(n - 1):  # the top nodes' speeds (car up +, counterweight down +)
        wc += qvel[dnc + k]
        ww -= qvel[dnw + k]
    # With roping ratio i the top link's end is at i × the top node's vertical displacement.
    a_c, b_c, a_w, b_w = v1 + r * v3, -ri * wc, v1 - r * v3, ri * ww
    slip = I[rec.SLIP] != 0
    vs = qvel[I[rec.JS]] if slip else 0.0  # the slip parts: −ṡ (car), +ṡ (counterweight)
    c_c, c_w = tdamp[I[rec.TC]], tdamp[I[rec.TW]]
    fix = I[rec.SEG_FIX] != 0
    if I[rec.SEG_PREV] != 0:
        ac0, bc0, aw0, bw0 = R[rec.SEG_AC], R[rec.SEG_BC], R[rec.SEG_AW], R[rec.SEG_BW]
        vs0 = R[rec.SEG_VS]
        dac, dbc, daw, dbw, dvs = a_c - ac0, b_c - bc0, a_w - aw0, b_w - bw0, vs - vs0
        if I[rec.TRACK] != 0:  # the dropped coupling's work over the last step
            R[rec.SEG_WINT] += h * (
                R[rec.SEG_CC] * (ac0 * dbc + bc0 * dac - (ac0 + bc0) * dvs - vs0 * (dac + dbc))
                + R[rec.SEG_CW] * (aw0 * dbw + bw0 * daw + (aw0 + bw0) * dvs
                                   + vs0 * (daw + dbw)))
        if fix:
            fa_c, fb_c = -c_c * (dbc - dvs), -c_c * (dac - dvs)  # along a_c and along b_c
            fa_w, fb_w = -c_w * (dbw + dvs), -c_w * (daw + dvs)
            applied[I[rec.J1]] += fa_c + fa_w
            applied[I[rec.J3]] += r * (fa_c - fa_w)
            # b = −i·(the top node's z Jacobian) on both sides (car up +; counterweight
            # nodes: z = −(down + speed)): a force φ along b is −i·φ in z on its body.
            xfrc[6 * I[rec.TOPC] + 2] = -ri * fb_c
            xfrc[6 * I[rec.TOPW] + 2] = -ri * fb_w
            fs = 0.0
            if slip and I[rec.MODE] != 0:  # along the slip parts (−1 car, +1 counterweight)
                fs = c_c * (dac + dbc) - c_w * (daw + dbw)
                applied[I[rec.JS]] += fs
            if I[rec.TRACK] != 0:  # its work over this step, at this step's velocities
                R[rec.SEG_WINT] += h * (fa_c * a_c + fb_c * b_c + fa_w * a_w + fb_w * b_w
                                        + fs * vs)
    I[rec.SEG_PREV] = 1
    R[rec.SEG_AC], R[rec.SEG_BC], R[rec.SEG_AW], R[rec.SEG_BW] = a_c, b_c, a_w, b_w
    R[rec.SEG_VS] = vs
    R[rec.SEG_CC], R[rec.SEG_CW] = c_c, c_w


def segment_ropes(R: Any, I: Any, qpos: Any, qvel: Any, tlen: Any, tvel: Any, tstiff: Any,
                  tdamp: Any, applied: Any, bmass: Any, binertia: Any, xfrc: Any) -> None:
    """N-link ropes: the rope numbers for the next evaluation, after :func:`control_step`.

    At the predicted car position q4 + h·q̇4 (as the lumped ropes): link stiffness N·E·A/L
    and damping d·N·E·A/L (off while a link is slack: tension-only), node masses ρA·L/N, the
    end bodies + ½ node, the rim half-nodes on the sheave (mass, r²·m inertia, their weight
    on q1 and q3 through ``qfrc_applied``, with the rotor imbalance when it is on), and the
    lumped side masses for the balance torque. ``binertia`` is ``body_inertia`` flat;
    ``xfrc`` is ``xfrc_applied`` flat (:func:`_top_coupling`, which runs last: MuJoCo's implicit
    step of this step takes the damping derivative from the damping written here).
    """
    n = I[rec.NSEG]
    h, g = R[rec.H], R[rec.G]
    ri = R[rec.RR]  # the roping ratio i
    r = R[rec.RADIUS] * ri  # the sheave's radius (RADIUS is r/i: the car's travel per radian)
    j1 = I[rec.J1]
    q4 = qpos[I[rec.I4]]
    qn = q4 + h * qvel[I[rec.J4]]
    L0, Ltot, ea, rhoA, dps = R[rec.LBEYOND], R[rec.LTOT], R[rec.EA], R[rec.RHOA], R[rec.DPS]
    m2fix, m3fix = R[rec.M2FIX], R[rec.M3FIX]
    kc, kw, _cc, _cw, m2n, m3n = rope_state(qn, L0, Ltot, ea, dps, rhoA, m2fix, m3fix,
                                            R[rec.RR], R[rec.HC], R[rec.HW])
    k_c, k_w = n * kc, n * kw  # N links in series, each 1/N of the rope's i falls
    # The weight (over g) of a node in rope coordinates, ρA·L/N (docs/hoistway_chain.md §1).
    # The node joints are vertical displacements w (u = i·w along the chain; the tendons'
    # coefficients are i), where the i falls' i·ρA·L/N of rope is inertia and weight alike:
    # MuJoCo's body mass is both, no force to correct.
    mc, mw = rhoA * (L0 - qn) / n, rhoA * (L0 + Ltot + qn) / n
    tc, tw = I[rec.TC], I[rec.TW]
    # Tension-only links: the damping acts while the link is taut (the dead-band spring is
    # MuJoCo's). A link's spring is explicit: alone it is stable only below h·ω = 2 (2.6 for
    # 0.25 m links at 1.25e-4 s); taut, its implicit damping keeps it stable (module
    # docstring of plant.segmented). A rope going slack in a wave (a moving car stopped at
    # once, the zero start) turns links taut with their damping one step late: such runs
    # take a step below that limit (plant.segmented.slack_step_limit).
    for i in range(n):
        tstiff[tc + i] = k_c
        tstiff[tw + i] = k_w
        tdamp[tc + i] = dps * k_c if tlen[tc + i] > 0.0 else 0.0
        tdamp[tw + i] = dps * k_w if tlen[tw + i] > 0.0 else 0.0
    nbc, nbw = I[rec.NBC], I[rec.NBW]
    for j in range(n - 1):
        bmass[nbc + j] = ri * mc
        bmass[nbw + j] = ri * mw
    # The end bodies: what hangs below them (compensation, travelling cable: rope_state's HC,
    # HW) and the half-node i·ρA·L/(2N).
    bmass[I[rec.BC]] = m2fix + R[rec.HC] * (Ltot + qn) + 0.5 * (ri * mc)
    bmass[I[rec.BW]] = m3fix - R[rec.HW] * qn + 0.5 * (ri * mw)
    # The rim half-nodes move with the rim in rope coordinates: inertia ρA·L/(2·i·N) per side
    # on the sheave body, their weight ρA·g·L/(2N) applied (the sheave is gravity-
    # compensated in hoist.xml): here inertia and weight differ by the factor i.
    m_top = 0.5 * (mc + mw) / ri
    w_top = 0.5 * (mc + mw)
    bsh = I[rec.BSH]
    bmass[bsh] = R[rec.M_ROTOR] + m_top
    J = R[rec.J_ROTOR] + r * r * m_top
    binertia[3 * bsh] = J
    binertia[3 * bsh + 1] = J
    binertia[3 * bsh + 2] = J
    f1 = -g * w_top
    f3 = -R[rec.RG] * ri * 0.5 * (mc - mw)  # RG·i = r·g
    R[rec.SEG_F1] = f1
    R[rec.SEG_F3] = f3
    if I[rec.EXCITE] != 0:  # control_step wrote the imbalance alone: add the rim's weight
        f1 += imbalance_force(R[rec.IMB], qvel[I[rec.J3]], qpos[I[rec.I3]])
    applied[j1] = f1
    applied[I[rec.J3]] = f3
    _top_coupling(R, I, qvel, tdamp, applied, xfrc)
    R[rec.SEG_M2] = m2n
    R[rec.SEG_M3] = m3n
    # The held car: the nodes hang from it (one tree), where a force cancelling the car
    # joint's own forces leaves q̈4 ≠ 0 through the tree's mass coupling, and an equality
    # constraint fights the implicit link damping (measured: unstable in 30 steps). A car of
    # SEG_MHOLD kg (1e6 × its own) with its joint's forces cancelled (control_step) is held
    # to ~1e-6 of an acceleration while every node moves as before; it is released one step
    # after the hold ends, when its own mass is in force again.
    heavy = I[rec.SEG_HOLD] != 0
    if heavy:
        bmass[I[rec.BC]] = R[rec.SEG_MHOLD]
    I[rec.SEG_HEAVY] = 1 if heavy else 0
