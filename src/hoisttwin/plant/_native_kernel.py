"""The numba kernel of the compiled MuJoCo callback (imported only when it is used).

:mod:`hoisttwin.plant.native` writes the case record and installs the entry point; the
functions here are its body: module-level ``njit(cache=True)`` functions, so numba keeps
their machine code on disk and a new process loads rather than compiles them. Each mirrors
a part of :meth:`MujocoTwin.make_callback <hoisttwin.plant.mujoco_twin.MujocoTwin.make_callback>`
statement by statement (same operations in the same order, so the results are bit-identical).
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from hoisttwin.plant import _native_record as rec

__all__ = ["as_ptr", "as_int", "speed_at", "position_at", "slide_stopped", "step"]


@intrinsic
def as_ptr(typingctx: Any, address: Any) -> Any:  # int64 -> void*
    sig = types.voidptr(types.int64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.inttoptr(args[0], ir.IntType(8).as_pointer())
    return sig, codegen

@intrinsic
def as_int(typingctx: Any, pointer: Any) -> Any:  # void* -> int64
    sig = types.int64(types.voidptr)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.ptrtoint(args[0], ir.IntType(64))
    return sig, codegen

jit = numba.njit(cache=True, nogil=True, error_model="numpy")
carray = numba.carray
f8 = np.float64

@jit
def bisect_right(a: Any, n: int, t: float) -> int:
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if t < a[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo

@jit
def speed_at(R: Any, I: Any, t: float) -> float:
    n = I[rec.N_STARTS]
    k = bisect_right(carray(as_ptr(I[rec.A_STARTS]), (n,), f8), n, t)
    c = carray(as_ptr(I[rec.A_SPEEDC]), (n + 1, 4), f8)
    tau = t - c[k, 0]
    return c[k, 1] + tau * (c[k, 2] + tau * c[k, 3])

@jit
def position_at(R: Any, I: Any, t: float) -> float:
    n = I[rec.N_STARTS]
    k = bisect_right(carray(as_ptr(I[rec.A_STARTS]), (n,), f8), n, t)
    c = carray(as_ptr(I[rec.A_POSC]), (n + 1, 5), f8)
    tau = t - c[k, 0]
    return c[k, 1] + tau * (c[k, 2] + tau * (c[k, 3] + tau * c[k, 4]))

@jit
def slide_stopped(R: Any, I: Any) -> bool:
    """The slip prefix's first test: a slide that stopped within the last step."""
    if I[rec.SLIP] == 0:
        return False
    mode = I[rec.MODE]
    qvel = carray(as_ptr(I[rec.A_QVEL]), (I[rec.NV],), f8)
    if mode != 0 and mode * qvel[I[rec.JS]] <= 0.0:
        qvel[I[rec.JS]] = 0.0
        return True
    return False

@jit
def step(R: Any, I: Any, stopped: bool) -> None:
    qpos = carray(as_ptr(I[rec.A_QPOS]), (I[rec.NQ],), f8)
    qvel = carray(as_ptr(I[rec.A_QVEL]), (I[rec.NV],), f8)
    ctrl = carray(as_ptr(I[rec.A_CTRL]), (I[rec.NU],), f8)
    act = carray(as_ptr(I[rec.A_ACT]), (I[rec.NA],), f8)
    tlen = carray(as_ptr(I[rec.A_TLEN]), (I[rec.NTEN],), f8)
    tvel = carray(as_ptr(I[rec.A_TVEL]), (I[rec.NTEN],), f8)
    tstiff = carray(as_ptr(I[rec.A_TSTIFF]), (I[rec.NTEN],), f8)
    tdamp = carray(as_ptr(I[rec.A_TDAMP]), (I[rec.NTEN],), f8)
    passive = carray(as_ptr(I[rec.A_PASSIVE]), (I[rec.NV],), f8)
    applied = carray(as_ptr(I[rec.A_APPLIED]), (I[rec.NV],), f8)
    bmass = carray(as_ptr(I[rec.A_BMASS]), (I[rec.NBODY],), f8)
    time = carray(as_ptr(I[rec.A_TIME]), (1,), f8)[0]
    tc, tw, bc, bw = I[rec.TC], I[rec.TW], I[rec.BC], I[rec.BW]
    am, ab, aa = I[rec.AM], I[rec.AB], I[rec.AA]
    h = R[rec.H]
    I[rec.CALLS] += 1
    F = 0.0
    vs = 0.0
    if I[rec.SLIP] != 0:  # -- rope slip (SlipCoupling's hybrid law) ------------------------
        js = I[rec.JS]
        before = I[rec.MODE]
        mode = before
        vs = qvel[js]
        if stopped:  # slide_stopped set ṡ = 0, the entry point re-ran mj_fwdVelocity
            vs = 0.0
            mode = 0
        ec, ew = tlen[tc], tlen[tw]
        Tc = (tstiff[tc] * ec if ec > 0.0 else 0.0) + tdamp[tc] * tvel[tc]
        Tw = (tstiff[tw] * ew if ew > 0.0 else 0.0) + tdamp[tw] * tvel[tw]
        low = Tc if Tc < Tw else Tw
        if low < 0.0:
            low = 0.0
        if mode == 0:
            F = -passive[js]
            if F > low * R[rec.GAIN_S] or -F > low * R[rec.GAIN_S]:
                mode = 1 if F < 0.0 else -1
                F = -mode * low * R[rec.GAIN_K]
        else:
            F = -mode * low * R[rec.GAIN_K]
        applied[js] = F
        if mode != before:
            I[rec.MODE] = mode
            I[rec.SWITCHES] += 1
    # -- speed loop (or controller block), balance torque, excitations -----------------
    v3 = qvel[I[rec.J3]]
    q4 = qpos[I[rec.I4]]
    v4 = qvel[I[rec.J4]]
    m2, m3 = bmass[bc], bmass[bw]
    u = 0.0
    Mt = 0.0
    if I[rec.PLAIN] != 0:
        u = R[rec.KM] * (speed_at(R, I, time - R[rec.TSHIFT]) / R[rec.RADIUS] - v3)
        ctrl[am] = u
        Mbal = R[rec.RG] * (m2 - m3) + R[rec.ERR]
        ctrl[ab] = Mbal
    else:  # DriveController.evaluate inside MujocoTwin._drive_step
        M = act[aa]
        Mbal = R[rec.RG] * (m2 - m3) + R[rec.ERR]
        v_ref = speed_at(R, I, time - R[rec.TSHIFT])
        r = R[rec.RADIUS]
        if I[rec.POSLOOP] != 0:
            e_x = position_at(R, I, time) - q4
            w_cmd = v_ref / r + (R[rec.KX] * e_x + R[rec.KXI] * R[rec.XI1]) / r
        else:
            e_x = 0.0
            w_cmd = v_ref / r
        e_w = w_cmd - v3
        uc = R[rec.KP] * e_w + R[rec.KI] * R[rec.XI0]
        u_sat = uc
        T = R[rec.TLIM]
        if T > 0.0:
            if uc > T - Mbal:
                u_sat = T - Mbal
            elif uc < -T - Mbal:
                u_sat = -T - Mbal
        cmd_sat = u_sat != uc
        integrating = (not cmd_sat) or e_w * (uc - u_sat) < 0.0
        if I[rec.THESIS] != 0 or not integrating:
            dxw = 0.0
            dxx = 0.0
        else:
            dxw = e_w if R[rec.KI] != 0.0 else 0.0
            dxx = e_x if R[rec.KXI] != 0.0 else 0.0
        filt = R[rec.FILT]
        dM = (u_sat - M) * filt
        Rh = R[rec.RH]
        if Rh > 0.0:
            if dM > Rh:
                dM = Rh
            elif dM < -Rh:
                dM = -Rh
        Mn = M + dM
        ctrl[am] = M + dM / filt
        Mt = Mn + Mbal
        if T > 0.0:
            if Mt > T:
                Mt = T
            elif Mt < -T:
                Mt = -T
        ctrl[ab] = Mt - Mn
        R[rec.XI0] += h * dxw
        R[rec.XI1] += h * dxx
    rip = 0.0
    if I[rec.EXCITE] != 0:
        q3e = qpos[I[rec.I3]]
        nrip = I[rec.NRIP]
        if nrip > 0:  # Σ A·sin(n·q3), the terms in the Python callback's order
            for k in range(nrip):
                rip += R[rec.RIP0 + 2 * k] * math.sin(R[rec.RIP0 + 2 * k + 1] * q3e)
            ctrl[ab] += rip
        applied[I[rec.J1]] = R[rec.IMB] * v3 * v3 * math.sin(q3e)
    ec, ew = tlen[tc], tlen[tw]
    L0, Ltot, ea, rhoA = R[rec.LBEYOND], R[rec.LTOT], R[rec.EA], R[rec.RHOA]
    if I[rec.TRACK] != 0:
        v1, v2, v5 = qvel[I[rec.J1]], qvel[I[rec.J2]], qvel[I[rec.J5]]
        ecd, ewd = tvel[tc], tvel[tw]
        L_car, L_cw = L0 - q4, L0 + Ltot + q4
        ecp = ec if ec > 0.0 else 0.0
        ewp = ew if ew > 0.0 else 0.0
        M = act[aa]
        if I[rec.PLAIN] != 0:
            p_motor = ((M + (u - M) * R[rec.FILT] + Mbal) + rip) * (v3 - v2)
        else:
            p_motor = (Mt + rip) * (v3 - v2)
        R[rec.W0] += h * p_motor
        R[rec.W1] += h * R[rec.G] * (m3 * v5 - m2 * v4)
        R[rec.W2] += h * (R[rec.C1] * v1 * v1 + R[rec.C2] * v2 * v2 + tdamp[tc] * ecd * ecd
                      + tdamp[tw] * ewd * ewd)
        R[rec.W3] += h * 0.5 * v4 * (rhoA * (v5 * v5 - v4 * v4) + ea / L_car**2.0 * ecp * ecp
                                 - ea / L_cw**2.0 * ewp * ewp)
        R[rec.W4] -= h * F * vs
        R[rec.W5] += h * abs(p_motor)
    # Rope properties for the next evaluation, at the predicted car position.
    qn = q4 + h * v4
    L_car = L0 - qn
    L_cw = L0 + Ltot + qn
    kc = ea / L_car
    kw = ea / L_cw
    tstiff[tc] = kc
    tstiff[tw] = kw
    tdamp[tc] = R[rec.DPS] * kc if ec > 0.0 else 0.0
    tdamp[tw] = R[rec.DPS] * kw if ew > 0.0 else 0.0
    bmass[bc] = R[rec.M2FIX] + rhoA * L_car
    bmass[bw] = R[rec.M3FIX] + rhoA * L_cw



@jit
def layout_probe() -> Any:
    """The record slots as this (possibly cached) machine code knows them: numba's cache is
    keyed on this file only, so :func:`hoisttwin.plant.native.compile_kernel` compares them with
    the record layout of ``native`` and recompiles when they differ."""
    return (rec.D_SELF, rec.M_SELF, rec.A_TIME, rec.A_QPOS, rec.A_QVEL, rec.A_CTRL,
            rec.A_ACT, rec.A_TLEN, rec.A_TVEL, rec.A_PASSIVE, rec.A_APPLIED,
            rec.A_TSTIFF, rec.A_TDAMP, rec.A_BMASS, rec.A_STARTS, rec.A_SPEEDC,
            rec.A_POSC, rec.N_STARTS, rec.NQ, rec.NV, rec.NU, rec.NA, rec.NTEN,
            rec.NBODY, rec.I3, rec.I4, rec.J1, rec.J2, rec.J3, rec.J4, rec.J5, rec.TC,
            rec.TW, rec.BC, rec.BW, rec.AM, rec.AB, rec.AA, rec.JS, rec.PLAIN, rec.SLIP,
            rec.TRACK, rec.EXCITE, rec.THESIS, rec.POSLOOP, rec.MODE, rec.SWITCHES,
            rec.STOPPED, rec.CALLS, rec.XI0, rec.XI1, rec.W0, rec.W1, rec.W2, rec.W3,
            rec.W4, rec.W5, rec.KM, rec.RADIUS, rec.G, rec.RG, rec.ERR, rec.H, rec.C1,
            rec.C2, rec.RHOA, rec.EA, rec.DPS, rec.LBEYOND, rec.LTOT, rec.M2FIX,
            rec.M3FIX, rec.FILT, rec.IMB, rec.RIPA_UNUSED, rec.RIPN_UNUSED, rec.GAIN_S, rec.GAIN_K,
            rec.TSHIFT, rec.KP, rec.KI, rec.KX, rec.KXI, rec.TLIM, rec.RH, rec.NRIP,
            rec.RIP0, rec.RIP0 + 1, rec.RIP0 + 2, rec.RIP0 + 3, rec.RIP0 + 4, rec.RIP0 + 5,
            rec.RIP0 + 6, rec.RIP0 + 7, rec.RIP0 + 8, rec.RIP0 + 9, rec.RIP0 + 10,
            rec.RIP0 + 11, rec.RIP0 + 12, rec.RIP0 + 13, rec.RIP0 + 14, rec.RIP0 + 15)
