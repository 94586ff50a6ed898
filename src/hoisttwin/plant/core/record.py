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
)
for _i, _name in enumerate(FIELDS):
    globals()[_name] = _i
del _i, _name

#: Doubles of ``mjData.userdata`` the record needs (the twin's models reserve them).
RECORD_SIZE = 160
assert len(FIELDS) <= RECORD_SIZE
#: Energy slots, in the order of ``ENERGY_KEYS`` + gross motor work.
N_ENERGY = 6
#: Columns of the phase table (``A_PHF``): drive torque on, controller on, torque offset
#: (N·m), brake rise start (s, NaN while released), car held — as
#: :class:`~hoisttwin.plant.events.Phase`.
PHASE_COLUMNS = ("drive_torque_on", "controller_on", "torque_offset_N_m", "brake_start_s",
                 "car_held")
