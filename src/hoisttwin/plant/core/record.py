"""The case record of the MuJoCo per-step callback: one float64/int64 slot per name.

:meth:`MujocoTwin.write_record <hoisttwin.plant.mujoco_twin.MujocoTwin.write_record>` fills
it in ``mjData.userdata`` before a run; the callback (:mod:`hoisttwin.plant.core.mujoco_step`,
Python or compiled) reads its parameters and integrates its states (stick/slip mode, ξ,
energies) there, so both callbacks share one layout and one state. Plain integers, no
imports, so that numba freezes them as constants.
"""

FIELDS = (
    # addresses of this (m, d)'s arrays and of the tables (the compiled entry point only)
    "D_SELF", "M_SELF", "A_TIME", "A_QPOS", "A_QVEL", "A_CTRL", "A_ACT", "A_TLEN", "A_TVEL",
    "A_PASSIVE", "A_APPLIED", "A_BIAS", "A_TSTIFF", "A_TDAMP", "A_TFRIC", "A_BMASS",
    "A_STARTS", "A_SPEEDC", "A_POSC", "A_RIPPLE", "A_PHT", "A_PHF",
    # array sizes
    "N_STARTS", "NQ", "NV", "NU", "NA", "NTEN", "NBODY", "NRIP", "NPH",
    # indices into MuJoCo's arrays
    "I3", "I4", "I5", "J1", "J2", "J3", "J4", "J5", "TC", "TW", "TG", "BC", "BW", "AM", "AB",
    "AA", "JS",
    # switches (0/1)
    "SLIP", "TRACK", "EXCITE", "THESIS", "POSLOOP", "EVENTS", "BUFFERS",
    # state the callback integrates
    "MODE", "SWITCHES", "STOPPED", "HELD", "CALLS", "XI0", "XI1", "W0", "W1", "W2", "W3",
    "W4", "W5",
    # numbers (float64)
    "RADIUS", "G", "RG", "ERR", "H", "C1", "C2", "RHOA", "EA", "DPS", "LBEYOND", "LTOT",
    "M2FIX", "M3FIX", "FILT", "IMB", "GAIN_S", "GAIN_K", "TSHIFT", "KP", "KI", "KX", "KXI",
    "TLIM", "RH", "TAU",
    # brake and buffers
    "BRAKE_T", "BRAKE_RISE", "BRAKE_KIN", "W_STICK", "KB", "CB", "ZC", "ZW",
    # an external speed reference (the FMU's input): 1 = use VREF (m/s) instead of the profile
    "VREF_ON", "VREF",
    # the hoistway: roping ratio i, mass per metre hanging below car / counterweight; the
    # tie-down of the compensation's tension sheave (on/off, e0, k, c of tie_down_tension)
    "RR", "HC", "HW", "TD", "TDE0", "TDK", "TDC",
    # the safety chain (docs/safety_chain.md): buffer type (int, 1 hydraulic), orifice
    # coefficients and strokes; governor trip speeds, gear force and response delay, the
    # brake's delay; the state: tripped (int: 0, −1 down, +1 up), trip time and speed, the
    # gear (int: 0, −1 gripping, 2 holding) and the time it stopped the car
    "BTYPE", "CHC", "CHW", "SC", "SW", "GOV_DOWN", "GOV_UP", "GEAR_F", "GEAR_DELAY",
    "BRAKE_DELAY", "TRIPPED", "T_TRIP", "V_TRIP", "GEAR", "T_GEAR_STOP",
    # the unintended-car-movement watch (TRIPPED = 2 when it tripped)
    "UCM_ZONE", "UCM_X0", "UCM_UNTIL",
    # the moving tension sheave (docs/hoistway.md §3a): on/off (int), its joint's qpos and
    # dof addresses (int); its mass (kg), the loop's e0 (m), k (N/m), c (N·s/m), the tie-down
    # stop's position (m), stiffness (N/m) and damping (N·s/m) (laws.tension_sheave_forces)
    "TS", "ITS", "JTS", "TSM", "TSE0", "TSK", "TSC", "TSY0", "TSSK", "TSSC",
    # -- N-link ropes (the segmented twin, hoisttwin.plant.segmented; SEG = 0 elsewhere) --
    # switch, links per rope N; TC/TW above are then the top links (ids TC … TC + N − 1,
    # TW … TW + N − 1); node bodies of each rope (ids NBC … NBC + N − 2, NBW …) and their
    # slide dofs, listed from the bottom node up (DNC … DNC + N − 2, DNW …); the sheave
    # body; the rotor's own mass and inertia (kg, kg·m²); the address of body_inertia
    "SEG", "NSEG", "NBC", "NBW", "DNC", "DNW", "BSH", "M_ROTOR", "J_ROTOR", "A_BINERTIA",
    # state: the lumped side masses m2, m3 (kg) and the rim half-nodes' forces on q1, q3
    # (N, N·m) in force; the top links' implicit-damping work (J) and what it needs from
    # the previous step (set flag, a·v and b·v per side, the top links' damping)
    "SEG_M2", "SEG_M3", "SEG_F1", "SEG_F3", "SEG_WINT", "SEG_PREV", "SEG_AC", "SEG_BC",
    "SEG_AW", "SEG_BW", "SEG_CC", "SEG_CW",
    # the held car: its mass while held (kg), held at the next step (0/1, set by
    # control_step), the heavy car in force this step (0/1, set by segment_ropes)
    "SEG_MHOLD", "SEG_HOLD", "SEG_HEAVY",
    # the top links' coupling restored (SEG_FIX 1: on): the top nodes' bodies (the end
    # bodies with one link) and the address of xfrc_applied
    "SEG_FIX", "TOPC", "TOPW", "A_XFRC",
    # the slip speed ṡ at the previous step (the top links' third part, with slip)
    "SEG_VS",
)
for _i, _name in enumerate(FIELDS):
    globals()[_name] = _i
del _i, _name

#: Doubles of ``mjData.userdata`` the record needs (the twin's models reserve them).
RECORD_SIZE = 192
assert len(FIELDS) <= RECORD_SIZE
#: Energy slots, in the order of ``ENERGY_KEYS`` + gross motor work.
N_ENERGY = 6
#: Columns of the phase table (``A_PHF``): drive torque on, controller on, torque offset
#: (N·m), brake rise start (s, NaN while released), car held — as
#: :class:`~hoisttwin.plant.events.Phase`.
PHASE_COLUMNS = ("drive_torque_on", "controller_on", "torque_offset_N_m", "brake_start_s",
                 "car_held")
