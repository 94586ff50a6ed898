"""The hoist with distributed ropes: each rope as N links and N − 1 point masses (the ODE).

The same discretisation as the segmented MuJoCo twin (:mod:`hoisttwin.plant.segmented`,
docs/ropes.md §2), written as equations of motion in absolute node coordinates so that
distributed ropes have an analytic reference exactly as lumped ones do:

* each free rope (L_car = L0 − q4, L_cw = L0 + L_tot + q4) is N links of length ℓ = L/N that
  follow the car position (a moving mesh; the convective terms are left out, as in the
  thesis' m·q̈ form); link stiffness N·E·A/L, damping d·N·E·A/L, tension-only;
* node masses ρ·A·ℓ on the N − 1 interior nodes, ρ·A·ℓ/2 on the car (counterweight), and the
  two rim half-nodes ρ·A·ℓ/2 ride with the sheave: their mass adds to q1's inertia and r²
  times it to J2, their weight acts on q1 and on q3;
* node j (1 … N − 1, from the sheave down) has displacement y_j along its rope's positive
  direction (car side up +, counterweight side down +); links i = 1 … N from the sheave:
  car side e_1 = q1 + r·q3 − s − y_1, e_i = y_{i−1} − y_i, e_N = y_{N−1} − i·q4;
  counterweight side e_1 = q1 − r·q3 + s + y_1, e_i = y_i − y_{i−1}, e_N = i·q5 − y_{N−1}
  (i the roping ratio). They sum to the lumped elongations of docs/model.md §1.

The hoistway (docs/hoistway.md §6). With i:1 roping each side's chain is the bundle of its i
falls in rope coordinates: a point of every fall at one depth moves vertically by w, the
chain's node there by u = i·w (the rope's speed, i·v, and its end at i·q4, i·q5, as the
lumped elongations). The chain is i·L long, its links N·E·A/(i·L) (N times
:func:`~.laws.rope_state`'s k); a node holds i falls of length L/N: inertia ρA·L/(i·N) and
weight ρA·g·L/N in u (i·ρA·L/N of rope seen through u = i·w). The end body feels i·T_N, its
half-node adds i·ρA·L/(2N) to its inertia and weight. This keeps everything the lumped law
holds — the tension per fall at the sheave M·g/i + ρA·g·L, the rope's kinetic energy
½·i·ρA·L·v² — and spreads it along the rope; the symmetric 2:1 suspension's modes are those
of the continuous falls (β·tan β = i·ρA·L/M). The end bodies carry what hangs below them
(compensation ropes, the travelling cable: rope_state's HC, HW) and the tie-down's pull
(:func:`~.laws.tie_down_tension`), as the lumped m2, m3 do; the deflector's inertia is in J2.

The machine (frame, stator, rotor), the drive, the slip on the sheave, the brake, the
buffers and the events are those of :mod:`.lumped`, through the same functions.

State layout: the 21 states of :data:`hoisttwin.plant.analytic.STATE_NAMES`, then y of the
car-side nodes (N − 1), y of the counterweight-side nodes, and their rates in the same
order: 21 + 4·(N − 1) in all.
"""

from __future__ import annotations

from typing import Any

from hoisttwin.plant.core.laws import (
    imbalance_force,
    rope_state,
    side_mass_slopes,
    tension,
    tie_down_tension,
)
from hoisttwin.plant.core.lumped import (
    D_HELD,
    P_C1,
    P_C2,
    P_DPS,
    P_EA,
    P_EVENTS,
    P_G,
    P_HC,
    P_HW,
    P_IMB,
    P_J2,
    P_K1,
    P_L0,
    P_LTOT,
    P_M1,
    P_M2FIX,
    P_M3FIX,
    P_R,
    P_RHOA,
    P_RR,
    P_SLIP,
    P_TD,
    P_TDC,
    P_TDE0,
    P_TDK,
    buffer_forces,
    drive_torque,
    rope_slip,
    rotor_accelerations,
    write_machine_rates,
)

__all__ = ["chain_rhs", "chain_links"]


def chain_links(x: Any, n: int, side: int, r: float, s: float, vs: float, e: Any, ed: Any,
                i: float = 1.0) -> None:
    """Write the N link elongations and their rates of rope ``side`` (0 car, 1 counterweight)
    at state ``x`` with rope slip ``s``, ``vs`` into ``e`` and ``ed`` (length N each); the
    rope's end is at ``i``·q4 (i·q5), i the roping ratio."""
    m = n - 1
    b = 21 + side * m  # first node coordinate of this side
    bv = 21 + 2 * m + side * m
    q1, q3 = x[0], x[2]
    v1, v3 = x[5], x[7]
    if side == 0:
        top, topd = q1 + r * q3 - s, v1 + r * v3 - vs
        end, endd = i * x[3], i * x[8]
    else:
        top, topd = q1 - r * q3 + s, v1 - r * v3 + vs
        end, endd = i * x[4], i * x[9]
    # σ: + for the car side (elongation = above − below, up +), − for the counterweight
    # side (down +: elongation = below − above); the rim point enters as its own sign.
    sg = 1.0 if side == 0 else -1.0
    if m == 0:
        e[0] = top - sg * end
        ed[0] = topd - sg * endd
        return
    e[0] = top - sg * x[b]
    ed[0] = topd - sg * x[bv]
    for i in range(1, m):
        e[i] = sg * (x[b + i - 1] - x[b + i])
        ed[i] = sg * (x[bv + i - 1] - x[bv + i])
    e[m] = sg * (x[b + m - 1] - end)
    ed[m] = sg * (x[bv + m - 1] - endd)


def chain_rhs(t: float, x: Any, P: Any, D: Any, n: int, starts: Any, speedc: Any,
              posc: Any, ripple: Any, work: Any, out: Any) -> None:
    """Write dx/dt at time ``t`` for state ``x`` (layout in the module docstring) into
    ``out``; ``work`` is scratch space of shape (4, N)."""
    m = n - 1
    q1, q2, q3, q4, q5 = x[0], x[1], x[2], x[3], x[4]
    v1, v2, v3, v4, v5 = x[5], x[6], x[7], x[8], x[9]
    M = x[10]
    slip = P[P_SLIP] != 0.0
    s = x[11] if slip else 0.0
    vs = x[12] if slip else 0.0
    r, g = P[P_R], P[P_G]
    i = P[P_RR]
    kc, kw, _cc, _cw, m2, m3 = rope_state(q4, P[P_L0], P[P_LTOT], P[P_EA], P[P_DPS],
                                          P[P_RHOA], P[P_M2FIX], P[P_M3FIX], i, P[P_HC],
                                          P[P_HW])
    L_car = P[P_L0] - q4
    L_cw = P[P_L0] + P[P_LTOT] + q4
    rhoA = P[P_RHOA]
    k_link = (n * kc, n * kw)  # N links in series, each 1/N of the rope's i falls
    mg = (rhoA * L_car / n, rhoA * L_cw / n)  # weight of a node by side (over g), kg
    mn = (mg[0] / i, mg[1] / i)  # inertia of a node in rope coordinates, kg
    # The end bodies: rope_state's m2, m3 less the hoist rope, i·ρA·L, plus the half-node,
    # inertia and weight alike.
    m_end = (m2 - i * rhoA * L_car + 0.5 * i * mg[0], m3 - i * rhoA * L_cw + 0.5 * i * mg[1])
    m_top = 0.5 * (mn[0] + mn[1])  # the rim half-nodes' inertia
    w_top = 0.5 * (mg[0] + mg[1])  # and their weight (over g)
    ec, edc, ew, edw = work[0], work[1], work[2], work[3]
    chain_links(x, n, 0, r, s, vs, ec, edc, i)
    chain_links(x, n, 1, r, s, vs, ew, edw, i)
    dps = P[P_DPS]
    p_diss = P[P_C1] * v1 * v1 + P[P_C2] * v2 * v2
    ela = 0.0
    for k in range(n):  # link tensions into ec/ew (their elongations kept for the energy)
        kcl, kwl = k_link[0], k_link[1]
        Tci = tension(kcl, dps * kcl, ec[k], edc[k])
        Twi = tension(kwl, dps * kwl, ew[k], edw[k])
        if ec[k] > 0.0:
            p_diss += dps * kcl * edc[k] * edc[k]
            ela += ec[k] * ec[k] / (L_car * L_car)
        if ew[k] > 0.0:
            p_diss += dps * kwl * edw[k] * edw[k]
            ela -= ew[k] * ew[k] / (L_cw * L_cw)
        edc[k] = Tci
        edw[k] = Twi
    Tc1, Tw1 = edc[0], edw[0]
    Mt, Mdot, dxw, dxx = drive_torque(t, q3, q4, v3, M, x[19], x[20], m2, m3, P, D, starts,
                                      speedc, posc, ripple)
    Fi = imbalance_force(P[P_IMB], v3, q3)
    # The rim half-nodes: their weight on the frame and, by the side difference, on the rotor.
    F3 = r * (Tw1 - Tc1) - r * g * 0.5 * (mg[0] - mg[1])
    a2, a3, p_brake = rotor_accelerations(t, q2, v2, v3, Mt, F3, P[P_J2] + r * r * m_top,
                                          P, D)
    Fc, Fw, p_buffer = buffer_forces(q4, v4, q5, v5, P, D)
    held = P[P_EVENTS] != 0.0 and D[D_HELD] != 0.0
    Ttd = 0.0
    if P[P_TD] != 0.0:  # the tie-down holds the compensation loop: it pulls both down
        Ttd = tie_down_tension(q4, q5, v4, v5, P[P_TDE0], P[P_TDK], P[P_TDC])
        if Ttd > 0.0:
            p_buffer += P[P_TDC] * (v4 - v5) * (v4 - v5)
    a4 = 0.0 if held else (i * edc[m] + Fc - Ttd) / m_end[0] - g
    a5 = g - (i * edw[m] + Fw - Ttd) / m_end[1]
    F, acc_s, vs = rope_slip(P, D, Tc1, Tw1, vs)
    a = ((-P[P_K1] * q1 - P[P_C1] * v1 - Tc1 - Tw1 - g * w_top + Fi) / (P[P_M1] + m_top),
         a2, a3, a4, a5)
    write_machine_rates(out, x, a, Mdot, vs, acc_s, held, Mt, F, p_brake, dxw, dxx)
    # Nodes: car side m·ÿ = T_j − T_{j+1} − m_g·g (up +), counterweight side
    # m·ÿ = m_g·g − (T_j − T_{j+1}) (down +); m_g = i·m, so the weight's term is i·g.
    p_grav = (-g * (m_end[0] * v4 + w_top * v1) + g * m_end[1] * v5
              - r * g * 0.5 * (mg[0] - mg[1]) * v3)
    kin_c = 0.0
    kin_w = 0.0
    for j in range(m):
        ic, iw = 21 + j, 21 + m + j
        vc, vw = x[21 + 2 * m + j], x[21 + 3 * m + j]
        out[ic] = vc
        out[iw] = vw
        out[ic + 2 * m] = (edc[j] - edc[j + 1]) / mn[0] - i * g
        out[iw + 2 * m] = i * g - (edw[j] - edw[j + 1]) / mn[1]
        p_grav += -g * mg[0] * vc + g * mg[1] * vw
        kin_c += vc * vc
        kin_w += vw * vw
    out[14] = p_grav
    out[15] = p_diss + p_buffer
    # Parametric power ½·ṁ·v² of every node, end body and rim half-node, and ½·k̇·e² of every
    # link: ṁ_node = ∓ρA·q̇4/(i·N), the end bodies' ṁ = (dm/dq4 of what hangs below them)·q̇4
    # + i²·ṁ_node/2, k̇ = ±N·E·A·q̇4/(i·L²).
    dm_c, dm_w = -rhoA * v4 / (i * n), rhoA * v4 / (i * n)
    s2, s3 = side_mass_slopes(rhoA, i, P[P_HC], P[P_HW])
    dm_end_c = (s2 + rhoA * i) * v4 + 0.5 * i * i * dm_c
    dm_end_w = (s3 - rhoA * i) * v4 + 0.5 * i * i * dm_w
    kin = (dm_c * kin_c + dm_w * kin_w + dm_end_c * v4 * v4 + dm_end_w * v5 * v5
           + 0.5 * (dm_c + dm_w) * (v1 * v1 + r * r * v3 * v3))
    out[16] = 0.5 * (kin + n * P[P_EA] / i * v4 * ela)
