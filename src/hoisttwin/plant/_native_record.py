"""The case record of the compiled MuJoCo callback: one float64/int64 slot per name.

:func:`hoisttwin.plant.native.install` writes it into ``mjData.userdata``; the kernel
(:mod:`hoisttwin.plant._native_kernel`) reads it by these slot numbers. Plain integers, no
imports, so both sides share one layout.
"""

# -- the case record in d->userdata: one slot per name (float64, or int64 through a view) ----
FIELDS = (
    # addresses of this (m, d)'s arrays, and of the profile tables
    "D_SELF", "M_SELF", "A_TIME", "A_QPOS", "A_QVEL", "A_CTRL", "A_ACT", "A_TLEN", "A_TVEL",
    "A_PASSIVE", "A_APPLIED", "A_TSTIFF", "A_TDAMP", "A_BMASS", "A_STARTS", "A_SPEEDC",
    "A_POSC", "N_STARTS",
    # array sizes (carray shapes)
    "NQ", "NV", "NU", "NA", "NTEN", "NBODY",
    # indices
    "I3", "I4", "J1", "J2", "J3", "J4", "J5", "TC", "TW", "BC", "BW", "AM", "AB", "AA", "JS",
    # switches (0/1)
    "PLAIN", "SLIP", "TRACK", "EXCITE", "THESIS", "POSLOOP",
    # state the callback integrates
    "MODE", "SWITCHES", "STOPPED", "CALLS", "XI0", "XI1", "W0", "W1", "W2", "W3", "W4", "W5",
    # numbers (float64)
    "KM", "RADIUS", "G", "RG", "ERR", "H", "C1", "C2", "RHOA", "EA", "DPS", "LBEYOND", "LTOT",
    "M2FIX", "M3FIX", "FILT", "IMB", "RIPA_UNUSED", "RIPN_UNUSED", "GAIN_S", "GAIN_K",
    "TSHIFT", "KP", "KI", "KX", "KXI", "TLIM", "RH",
    # torque ripple: the number of terms, then (A in N·m, order n) pairs
    "NRIP", *(f"RIP{k}" for k in range(2 * 8)),
)
# The slot numbers as module-level ints (numba freezes them as constants).
D_SELF, M_SELF, A_TIME, A_QPOS, A_QVEL, A_CTRL, A_ACT, A_TLEN = range(0, 8)
A_TVEL, A_PASSIVE, A_APPLIED, A_TSTIFF, A_TDAMP, A_BMASS, A_STARTS, A_SPEEDC = range(8, 16)
A_POSC, N_STARTS, NQ, NV, NU, NA, NTEN, NBODY = range(16, 24)
I3, I4, J1, J2, J3, J4, J5, TC = range(24, 32)
TW, BC, BW, AM, AB, AA, JS, PLAIN = range(32, 40)
SLIP, TRACK, EXCITE, THESIS, POSLOOP, MODE, SWITCHES, STOPPED = range(40, 48)
CALLS, XI0, XI1, W0, W1, W2, W3, W4 = range(48, 56)
W5, KM, RADIUS, G, RG, ERR, H, C1 = range(56, 64)
C2, RHOA, EA, DPS, LBEYOND, LTOT, M2FIX, M3FIX = range(64, 72)
# (slots 74, 75 held the single-order ripple before the ripple table NRIP/RIP0…; unused)
FILT, IMB, RIPA_UNUSED, RIPN_UNUSED, GAIN_S, GAIN_K, TSHIFT, KP = range(72, 80)
KI, KX, KXI, TLIM, RH, NRIP, RIP0 = range(80, 87)
#: Most torque-ripple terms the record holds (more: the Python callback runs).
MAX_RIPPLE_TERMS = 8
#: Doubles of ``mjData.userdata`` the record needs (the twin's models reserve them).
RECORD_SIZE = 128
assert len(FIELDS) <= RECORD_SIZE
#: Energy slots, in the order of ``ENERGY_KEYS`` + gross motor work (as ``MujocoTwin.energy``).
N_ENERGY = 6
