"""The lumped-rope hoist's equations of motion, dx/dt = f(t, x): the analytic backend's RHS.

Thesis eq. (11) + the drive (eq. 13 or the controller block), with the rope–sheave slip,
brake, buffers and a held car (docs/model.md §1–3, docs/events_model.md), written with the
laws of :mod:`hoisttwin.plant.core.laws`. The state layout is
:data:`hoisttwin.plant.analytic.STATE_NAMES`; parameters come as the float64 record ``P``
(slots ``P_*`` below, filled by :func:`hoisttwin.plant.analytic.AnalyticModel`), the
discrete state that the hybrid integrator switches — stick/slip mode, brake mode, the event
phase — as the float64 array ``D`` (slots ``D_*``).

Energy integrals: the motor power (M+M_bal)(q̇3 − q̇2), the gravity power −m2 g q̇4 + m3 g q̇5,
the dissipated power c1 q̇1² + c2 q̇2² + c3 ė_c² + c4 ė_w² (+ buffers) and the parametric power
½ṁ2 q̇4² + ½ṁ3 q̇5² + ½k̇3 e_c² + ½k̇4 e_w², which exists because eq. (11) writes m2 q̈4 with
masses and stiffnesses that change with q4.
"""

from __future__ import annotations

from typing import Any

from hoisttwin.plant.core.laws import (
    brake_capacity,
    buffer_force,
    capstan_low,
    drive_block,
    hydraulic_buffer_force,
    hydraulic_buffer_spring,
    imbalance_force,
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
)

__all__ = ["lumped_rhs", "drive_torque", "rotor_accelerations", "buffer_forces", "rope_slip",
           "write_machine_rates", "tension_sheave_rates", "P_FIELDS", "D_FIELDS",
           "I_SHEAVE"]

#: Slots of the parameter record ``P``.
P_FIELDS = ("R", "G", "M1", "J1", "J2", "K1", "C1", "K2", "C2", "TAU", "ERR", "IMB", "L0",
            "LTOT", "EA", "DPS", "RHOA", "M2FIX", "M3FIX", "KP", "KI", "KX", "KXI", "TLIM",
            "RDOT", "THESIS", "SLIP", "MSLIP", "GAIN_K", "EVENTS", "BUFFERS", "KB", "CB", "ZC",
            "ZW", "BRAKE_KIN", "BRAKE_T", "BRAKE_RISE", "RR", "HC", "HW", "TD", "TDE0", "TDK",
            "TDC",
            # the safety chain (docs/safety_chain.md): buffer type (0 linear, 1 hydraulic),
            # orifice coefficients and strokes of the car's and the counterweight's buffer,
            # the safety gear's force, the governor's trip speeds down and up (0: none)
            "BTYPE", "CHC", "CHW", "SC", "SW", "GEAR_F", "GOV_DOWN", "GOV_UP",
            # the unintended-car-movement watch: detection distance, landing, end (s)
            "UCM_ZONE", "UCM_X0", "UCM_UNTIL",
            # the moving tension sheave (docs/hoistway.md §3a): on/off, its mass (kg), g·m;
            # the loop's e0 (m), k (N/m), c (N·s/m); the tie-down stop's position (m),
            # stiffness (N/m) and damping (N·s/m) of laws.tension_sheave_forces
            "TS", "TSM", "TSE0", "TSK", "TSC", "TSY0", "TSSK", "TSSC")
(P_R, P_G, P_M1, P_J1, P_J2, P_K1, P_C1, P_K2, P_C2, P_TAU, P_ERR, P_IMB, P_L0, P_LTOT, P_EA,
 P_DPS, P_RHOA, P_M2FIX, P_M3FIX, P_KP, P_KI, P_KX, P_KXI, P_TLIM, P_RDOT, P_THESIS, P_SLIP,
 P_MSLIP, P_GAIN_K, P_EVENTS, P_BUFFERS, P_KB, P_CB, P_ZC, P_ZW, P_BRAKE_KIN, P_BRAKE_T,
 P_BRAKE_RISE, P_RR, P_HC, P_HW, P_TD, P_TDE0, P_TDK, P_TDC, P_BTYPE, P_CHC, P_CHW, P_SC, P_SW,
 P_GEAR_F, P_GOV_DOWN, P_GOV_UP, P_UCM_ZONE, P_UCM_X0, P_UCM_UNTIL, P_TS, P_TSM, P_TSE0,
 P_TSK, P_TSC, P_TSY0, P_TSSK, P_TSSC) = range(len(P_FIELDS))
#: Index of the sheave's position y_ts in the state (its rate follows) when ``P_TS`` is on:
#: after the 21 states of every lumped run (hoisttwin.plant.analytic.SHEAVE_STATES).
I_SHEAVE = 21
# RR: roping ratio i; HC, HW: the mass per metre hanging below car and counterweight
# (compensation, travelling cable) of rope_state; TD: a tie-down holds the compensation's
# tension sheave, TDE0, TDK, TDC: its laws.tie_down_tension (e0 in m, k in N/m, c in N·s/m).

#: Slots of the discrete state ``D``: the slip mode (0 stick, ±1 sliding), the brake mode
#: (NaN: no brake torque available; 0: rotor held against the stator; ±1 sliding with that
#: sign of q̇3 − q̇2), the phase (:data:`hoisttwin.plant.core.record.PHASE_COLUMNS`) and
#: the safety gear (0 not engaged, −1 gripping the car sliding down, 2 holding it).
D_FIELDS = ("MODE", "BRAKE_MODE", "DRIVE_ON", "CTRL_ON", "OFFSET", "BRAKE_START", "HELD",
            "GEAR")
D_MODE, D_BRAKE_MODE, D_DRIVE_ON, D_CTRL_ON, D_OFFSET, D_BRAKE_START, D_HELD, D_GEAR = range(8)


def drive_torque(t: float, q3: float, q4: float, v3: float, M: float, xi_speed: float,
                 xi_position: float, m2: float, m3: float, P: Any, D: Any, starts: Any,
                 speedc: Any, posc: Any, ripple: Any) -> tuple[float, float, float, float]:
    """The drive's torque on the rotor and the drive states' rates, events applied.

    The controller block with the balance torque (r/i)·g·(m2 − m3) + error from the side
    masses (the tension per fall is m·g/i; the car moves r/i per radian of the sheave),
    plus the torque ripple; then the event phase: the drive off (no torque), a fault's
    offset, the controller stopped (a power loss). Returns ``(torque, Ṁ, ξ̇_ω, ξ̇_x)``.
    """
    r = P[P_R] / P[P_RR]  # the car's travel per radian of the sheave
    Mbal = r * P[P_G] * (m2 - m3) + P[P_ERR]
    x_ref = profile_position(starts, posc, t) if (P[P_KX] != 0.0 or P[P_KXI] != 0.0) else 0.0
    dr = drive_block(P[P_THESIS] != 0.0, P[P_KP], P[P_KI], P[P_KX], P[P_KXI], P[P_TLIM],
                     P[P_RDOT], P[P_TAU], r, x_ref, profile_speed(starts, speedc, t), q4, v3,
                     M, Mbal, xi_speed, xi_position)
    Mdot, Mt, dxw, dxx = dr[3], dr[4], dr[5], dr[6]
    Mt += ripple_torque(q3, ripple)
    if P[P_EVENTS] != 0.0:
        if D[D_DRIVE_ON] == 0.0:
            Mt = 0.0  # the drive is off: no motor torque (M was set to 0)
            Mdot = 0.0
        else:
            Mt += D[D_OFFSET]
        if D[D_CTRL_ON] == 0.0:
            Mdot = 0.0
            dxw = 0.0
            dxx = 0.0
    return Mt, Mdot, dxw, dxx


def rotor_accelerations(t: float, q2: float, v2: float, v3: float, Mt: float, F3: float,
                        J2: float, P: Any, D: Any) -> tuple[float, float, float]:
    """Stator tilt and rotor accelerations, with the brake between them.

    ``F3`` is every torque on the rotor but the drive's (the ropes, the rope weight at the
    rim), ``Mt`` the drive's torque (on the rotor, reacted by the stator), ``J2`` the rotor's
    inertia (with any rope mass riding on it). The brake (``D``'s brake mode): held, rotor
    and stator move as one body; sliding, the kinetic torque against q̇3 − q̇2. Returns
    ``(q̈2, q̈3, brake power)``.
    """
    J1 = P[P_J1]
    F2 = -P[P_K2] * q2 - P[P_C2] * v2 - Mt
    F3 = F3 + Mt
    if P[P_EVENTS] == 0.0:
        return F2 / J1, F3 / J2, 0.0
    bm = D[D_BRAKE_MODE]
    if bm == 0.0:  # rotor held against the stator: one body J1 + J2
        a = (F2 + F3) / (J1 + J2)
        return a, a, 0.0
    Tb = 0.0
    if bm == bm:  # sliding (not NaN): the kinetic torque against the relative speed
        Tb = -bm * P[P_BRAKE_KIN] * brake_capacity(t, D[D_BRAKE_START], P[P_BRAKE_RISE],
                                                   P[P_BRAKE_T])
    return (F2 - Tb) / J1, (F3 + Tb) / J2, -Tb * (v3 - v2)


def buffer_forces(q4: float, v4: float, q5: float, v5: float, P: Any, D: Any
                  ) -> tuple[float, float, float]:
    """(force on the car: its buffer and the safety gear, the counterweight buffer's force,
    their dissipated power), N and W. Linear or hydraulic buffers (``P_BTYPE``); the gear
    while it grips (``D_GEAR`` −1) dissipates its force times the car's speed."""
    Fc = 0.0
    Fw = 0.0
    p = 0.0
    if P[P_EVENTS] != 0.0 and P[P_BUFFERS] != 0.0:  # unilateral: pushes only, never pulls
        kb, cb = P[P_KB], P[P_CB]
        hyd = P[P_BTYPE] != 0.0
        xc = P[P_ZC] - q4
        if xc > 0.0:
            if hyd:
                Fc = hydraulic_buffer_force(P[P_CHC], P[P_SC], kb, cb, xc, -v4)
                p += (Fc - hydraulic_buffer_spring(kb, P[P_SC], xc)[0]) * -v4
            else:
                Fc = buffer_force(kb, cb, xc, -v4)
                p += (Fc - kb * xc) * -v4
        xw = q5 - P[P_ZW]
        if xw > 0.0:
            if hyd:
                Fw = hydraulic_buffer_force(P[P_CHW], P[P_SW], kb, cb, xw, v5)
                p += (Fw - hydraulic_buffer_spring(kb, P[P_SW], xw)[0]) * v5
            else:
                Fw = buffer_force(kb, cb, xw, v5)
                p += (Fw - kb * xw) * v5
    if P[P_EVENTS] != 0.0 and D[D_GEAR] == -1.0:
        Fg = safety_gear_force(D[D_GEAR], P[P_GEAR_F])
        Fc += Fg
        p -= Fg * v4
    return Fc, Fw, p


def rope_slip(P: Any, D: Any, t_car: float, t_cw: float, slip_speed: float
              ) -> tuple[float, float, float]:
    """The slip coordinate's law: sliding, the kinetic capstan friction against the slip and
    m_arc·s̈ = T_car − T_cw + F; sticking (or no slip coupling), s and ṡ stay as they are and
    the friction is whatever holds the rope (no work). Returns ``(F, s̈, ṡ)`` (N, m/s², m/s)."""
    if P[P_SLIP] != 0.0 and D[D_MODE] != 0.0:
        F = -D[D_MODE] * capstan_low(t_car, t_cw) * P[P_GAIN_K]
        return F, (t_car - t_cw + F) / P[P_MSLIP], slip_speed
    return 0.0, 0.0, 0.0


def write_machine_rates(out: Any, x: Any, a: Any, Mdot: float, vs: float, acc_s: float,
                        held: bool, Mt: float, F: float, p_brake: float, dxw: float,
                        dxx: float) -> None:
    """The rates every rope model shares: q̇1…q̇5 (q̇4 = 0 while the car is held), the
    accelerations ``a`` (q̈1…q̈5), Ṁ, ṡ, s̈, the motor work (net and gross), the friction
    work (rope and brake) and the controller integrals."""
    for k in range(5):
        out[k] = x[5 + k]
        out[5 + k] = a[k]
    if held:
        out[3] = 0.0
    out[10] = Mdot
    out[11] = vs
    out[12] = acc_s
    w = x[7] - x[6]
    out[13] = Mt * w
    out[17] = abs(Mt * w)
    out[18] = -F * vs + p_brake
    out[19] = dxw
    out[20] = dxx


def tension_sheave_rates(x: Any, P: Any, out: Any) -> tuple[float, float, float]:
    """The moving tension sheave (``P_TS`` on): writes ẏ and ÿ = (2·T − F_stop)/m_ts − g
    into ``out`` and returns ``(T, gravity power, dissipated power)`` — T the compensation
    loop's tension on car and counterweight (:func:`~.laws.tension_sheave_forces`), N; W."""
    j = I_SHEAVE
    q4, q5, v4, v5, y, vy = x[3], x[4], x[8], x[9], x[j], x[j + 1]
    args = (q4, q5, v4, v5, y, vy, P[P_TSE0], P[P_TSK], P[P_TSC], P[P_TSY0], P[P_TSSK],
            P[P_TSSC])
    T, Fs = tension_sheave_forces(*args)
    m, g = P[P_TSM], P[P_G]
    out[j] = vy
    out[j + 1] = (2.0 * T - Fs) / m - g
    return T, -m * g * vy, tension_sheave_energy(*args)[1]


def lumped_rhs(t: float, x: Any, P: Any, D: Any, starts: Any, speedc: Any, posc: Any,
               ripple: Any, out: Any) -> None:
    """Write dx/dt at time ``t`` (s) for state ``x`` into ``out`` (both of length 21; 23
    with the moving tension sheave, ``P_TS``)."""
    q1, q2, q3, q4, q5 = x[0], x[1], x[2], x[3], x[4]
    v1, v2, v3, v4, v5 = x[5], x[6], x[7], x[8], x[9]
    M = x[10]
    slip = P[P_SLIP] != 0.0
    s = x[11] if slip else 0.0
    vs = x[12] if slip else 0.0
    r, g = P[P_R], P[P_G]
    i = P[P_RR]
    kc, kw, cc, cw, m2, m3 = rope_state(q4, P[P_L0], P[P_LTOT], P[P_EA], P[P_DPS], P[P_RHOA],
                                        P[P_M2FIX], P[P_M3FIX], i, P[P_HC], P[P_HW])
    # Rope elongations; the slip s moves the rope relative to the sheave rim (+: car side
    # down), so it enters both sides with opposite signs (s ≡ 0 without slip). With i:1
    # roping the car's and counterweight's travel shortens or lengthens i falls.
    ec = q1 + r * q3 - i * q4 - s
    ew = q1 - r * q3 + i * q5 + s
    ecd = v1 + r * v3 - i * v4 - vs
    ewd = v1 - r * v3 + i * v5 + vs
    Tc = tension(kc, cc, ec, ecd)
    Tw = tension(kw, cw, ew, ewd)
    Mt, Mdot, dxw, dxx = drive_torque(t, q3, q4, v3, M, x[19], x[20], m2, m3, P, D, starts,
                                      speedc, posc, ripple)
    Fi = imbalance_force(P[P_IMB], v3, q3)
    a2, a3, p_brake = rotor_accelerations(t, q2, v2, v3, Mt, r * (Tw - Tc), P[P_J2], P, D)
    Fc, Fw, p_buffer = buffer_forces(q4, v4, q5, v5, P, D)
    held = P[P_EVENTS] != 0.0 and D[D_HELD] != 0.0
    Ttd = 0.0
    p_sheave = 0.0
    if P[P_TD] != 0.0:  # the tie-down holds the compensation loop: it pulls both down
        Ttd = tie_down_tension(q4, q5, v4, v5, P[P_TDE0], P[P_TDK], P[P_TDC])
        if Ttd > 0.0:
            p_buffer += P[P_TDC] * (v4 - v5) * (v4 - v5)
    elif P[P_TS] != 0.0:  # the moving tension sheave: the loop's tension pulls both down
        Ttd, p_sheave, p_ts = tension_sheave_rates(x, P, out)
        p_buffer += p_ts
    a4 = 0.0 if held else (i * Tc + Fc - Ttd) / m2 - g
    a5 = g - (i * Tw + Fw - Ttd) / m3
    L_car = P[P_L0] - q4
    L_cw = P[P_L0] + P[P_LTOT] + q4
    s2, s3 = side_mass_slopes(P[P_RHOA], i, P[P_HC], P[P_HW])
    ecp = ec if ec > 0.0 else 0.0
    ewp = ew if ew > 0.0 else 0.0
    F, acc_s, vs = rope_slip(P, D, Tc, Tw, vs)
    a = ((-P[P_K1] * q1 - P[P_C1] * v1 - Tc - Tw + Fi) / P[P_M1], a2, a3, a4, a5)
    write_machine_rates(out, x, a, Mdot, vs, acc_s, held, Mt, F, p_brake, dxw, dxx)
    out[14] = g * (m3 * v5 - m2 * v4) + p_sheave
    # Rope dissipation (T − k·e⁺)·ė = c·ė² while taut, 0 while slack.
    out[15] = (P[P_C1] * v1 * v1 + P[P_C2] * v2 * v2 + (cc * ecd * ecd if ec > 0.0 else 0.0)
               + (cw * ewd * ewd if ew > 0.0 else 0.0) + p_buffer)
    out[16] = 0.5 * v4 * (s2 * v4 * v4 + s3 * v5 * v5 + kc / L_car * ecp * ecp
                          - kw / L_cw * ewp * ewp)
