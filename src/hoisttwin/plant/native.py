"""The compiled per-step callback of the MuJoCo twin (numba), a mirror of the Python one.

:meth:`MujocoTwin.make_callback <hoisttwin.plant.mujoco_twin.MujocoTwin.make_callback>` is the
specification; this module compiles the same arithmetic, in the same order, with numba's
``cfunc`` and installs it as MuJoCo's ``mjcb_control`` through a ctypes function pointer, so
MuJoCo calls it without the Python interpreter (no GIL, no boxing of floats).

What is compiled (everything the Python callback does, per call):

* the plain thesis speed loop ``ctrl = Km·(v_ref(t − h/2)/r − ω)`` and the balance torque, or
  the controller block (:class:`~hoisttwin.plant.controller.DriveController`: thesis, pi,
  cascade, torque and rate limits, the integrals ξ_ω, ξ_x with conditional integration);
* the imbalance force and the torque ripple (up to 8 orders);
* the rope stiffness, damping and masses at the predicted car position, with the
  tension-only dead band of the damping;
* the slip coupling's stick/slide law, including the re-evaluation of the velocity stage
  (``mj_fwdVelocity``, called in libmujoco through ctypes) when a slide stops;
* the energy integrals (``track_energy``);
* the reference :class:`~hoisttwin.plant.trajectory.Profile`: its coefficient tables (read
  through :func:`profile_tables`) are evaluated with the same ``bisect_right`` choice of segment
  and the same Horner forms as ``Profile.speed_at``/``position_at``, so the values are
  bit-identical.

How (m, d) find their case: every twin's model reserves :data:`RECORD_SIZE` doubles of
``mjData.userdata`` (``MujocoTwin`` sets ``nuserdata``). Before a run, :func:`install` writes
the case record there: the parameters of the step, the addresses of the MuJoCo arrays the
callback reads and writes (``qpos``, ``ctrl``, ``tendon_stiffness``, …, of *this* (m, d)),
the addresses of the profile tables, and the state the callback integrates (mode, switches,
ξ, energies). The callback reads ``d->userdata`` (its offset in ``mjData`` is found once per
process by scanning the struct for the known array address) and checks that the record names
this ``d`` and this ``m``. Nothing is global, so several twins can step in one process and
in several threads at once (:func:`step_many`).

Fallback: :func:`native_unsupported` says why a twin cannot use the compiled path (numba
missing, a reference that is not a ``Profile``, or a Python callback that has changed since
this kernel was checked against it, see :data:`MIRRORED_SOURCE_SHA256`); the twin's
``callback="auto"`` then runs the Python callback, ``callback="compiled"`` raises.

Compilation: the kernel is compiled once per process, on first use, and cached on disk by
numba (``cache=True``) for later processes; only the small entry point that knows the
``userdata`` offset and the address of ``mj_fwdVelocity`` is compiled in each process.
``simulate_mujoco`` compiles before it starts the run's clock; a twin that is only built
(modes, rendering) with the default ``callback="auto"`` imports no numba.
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib.util
import inspect
import math
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from hoisttwin.plant import _native_record as rec

if TYPE_CHECKING:
    from hoisttwin.plant.trajectory import Profile

#: A :class:`~hoisttwin.plant.mujoco_twin.MujocoTwin` (not imported: the twin imports this).
Twin = Any

__all__ = ["RECORD_SIZE", "native_unsupported", "install", "profile_tables", "compile_kernel",
           "first_call_s", "step_many", "acquire", "release", "read_back", "BACKEND_NAME",
           "MIRRORED_SOURCE_SHA256"]

#: What the solver JSON of a run says about the callback.
BACKEND_NAME = "compiled (numba)"

# The case record's layout (slot numbers) lives in its own small module, shared with the
# kernel; the number of userdata doubles it needs:
RECORD_SIZE = rec.RECORD_SIZE
_FIELDS = rec.FIELDS

#: SHA-256 of the source of the Python callback (``make_callback``, ``_drive_step`` and
#: ``_excitations`` of :class:`~hoisttwin.plant.mujoco_twin.MujocoTwin`) that this kernel mirrors
#: and that ``tests/test_native.py`` compared it with. When that source changes (a new feature
#: in the callback), ``callback="auto"`` falls back to Python until the kernel is updated to
#: match, the equality tests pass again, and this value is renewed (the tests print it).
MIRRORED_SOURCE_SHA256 = "735eef32983a1790c93a62a112ebc7b1dafb7c5bdd7b12fe0c310e1a1464cb26"

_lock = threading.Lock()
_state: dict[str, Any] = {}


def callback_source_sha256(twin_class: type) -> str:
    """SHA-256 of the Python callback's source in ``twin_class`` (``MujocoTwin``; see
    :data:`MIRRORED_SOURCE_SHA256`).

    Computed once per class and process: ``inspect`` reads the source file from disk, which
    may be edited while a long process runs with the code it imported before.
    """
    cache = _state.setdefault("sha", {})
    if twin_class not in cache:
        text = "".join(inspect.getsource(f) for f in (twin_class.make_callback,
                                                      twin_class._drive_step,
                                                      twin_class._excitations))
        cache[twin_class] = hashlib.sha256(text.encode()).hexdigest()
    return cache[twin_class]


def profile_tables(profile: Profile) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The coefficient tables of a reference profile, as contiguous float64 arrays.

    Returns ``(starts_s, speed_coef, position_coef)``: the segment starts that
    ``Profile.speed_at`` bisects (``bisect_right``), and per segment ``(t0, v0, a0, j/2)`` and
    ``(t0, p0, v0, a0/2, j/6)`` — the very numbers of its scalar path, so the compiled
    evaluation is bit-identical. Read-only access to the profile's private tables (the
    trajectory module owns them).

    Raises
    ------
    TypeError
        If ``profile`` does not carry these tables (not a ``Profile``, or a changed layout).
    """
    try:
        starts = np.array(profile._starts_list, dtype=np.float64)
        speed = np.array(profile._speed_coef, dtype=np.float64).reshape(-1, 4)
        position = np.array(profile._position_coef, dtype=np.float64).reshape(-1, 5)
    except (AttributeError, ValueError) as exc:
        raise TypeError(f"reference {type(profile).__name__}: no coefficient tables "
                        f"({exc})") from None
    if not (speed.shape[0] == position.shape[0] == starts.size + 1):
        raise TypeError(f"reference {type(profile).__name__}: coefficient tables of "
                        f"{speed.shape[0]} segments for {starts.size} starts")
    return starts, np.ascontiguousarray(speed), np.ascontiguousarray(position)


def native_unsupported(twin: Twin) -> str | None:
    """Why ``twin`` cannot run the compiled callback, or None if it can.

    The compiled kernel implements exactly the Python callback it was checked against
    (:data:`MIRRORED_SOURCE_SHA256`); anything else falls back to Python under
    ``callback="auto"``.
    """
    if importlib.util.find_spec("numba") is None:  # (importing it costs ~0.3 s)
        return "numba is not installed (pip install numba)"
    if int(twin.model.nuserdata) < RECORD_SIZE:
        return f"the model reserves {twin.model.nuserdata} userdata slots, {RECORD_SIZE} needed"
    try:
        profile_tables(twin.scenario.reference)
    except TypeError as exc:
        return str(exc)
    try:
        sha = callback_source_sha256(type(twin))
    except (OSError, TypeError):
        return "the Python callback's source is not readable (cannot check the mirror)"
    if sha != MIRRORED_SOURCE_SHA256:
        return ("the Python callback (MujocoTwin.make_callback) has changed since the compiled "
                "kernel was checked against it")
    if getattr(twin, "plan", None) is not None or twin.scenario.buffers_active:
        return ("events, brake and buffers are not in the compiled kernel (the Python "
                "callback runs them)")
    if len(twin._excitations()[1]) > rec.MAX_RIPPLE_TERMS:
        return f"more than {rec.MAX_RIPPLE_TERMS} torque-ripple terms"
    if _libmujoco() is None:
        return "libmujoco was not found next to the mujoco package (for mj_fwdVelocity)"
    return None


def _libmujoco() -> ctypes.CDLL | None:
    """The libmujoco the bindings loaded (same file: ``dlopen`` returns the same handle)."""
    if "lib" not in _state:
        folder = Path(mujoco.__file__).parent
        names = [*sorted(folder.glob("libmujoco.so*")), *sorted(folder.glob("libmujoco*.dylib")),
                 *sorted(folder.glob("mujoco.dll"))]
        lib = None
        for name in names:
            try:
                lib = ctypes.CDLL(str(name))
                break
            except OSError:
                continue
        if lib is not None:
            lib.mj_fwdVelocity.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
            lib.mj_fwdVelocity.restype = None
        _state["lib"] = lib
    return _state["lib"]


def _word_offset(struct_address: int, target: int, max_words: int = 1 << 17) -> int:
    """Index of the first 8-byte word equal to ``target`` in the struct at the address.

    Scans in chunks of 512 words and stops at the first hit, so it reads no further than the
    chunk holding the field (well inside ``mjData``, whose pointer block is ~1.5 KB long).
    """
    chunk = 512
    for start in range(0, max_words, chunk):
        words = np.ctypeslib.as_array((ctypes.c_uint64 * chunk).from_address(
            struct_address + 8 * start))
        hit = np.flatnonzero(words == np.uint64(target))
        if hit.size:
            return start + int(hit[0])
    raise RuntimeError("mjData layout: field not found")


def _layout(data: mujoco.MjData) -> dict[str, int]:
    """Word offsets of ``userdata`` and ``time`` in ``mjData`` (once per process)."""
    if "layout" not in _state:
        ud = _word_offset(data._address, int(data.userdata.ctypes.data))
        qpos = _word_offset(data._address, int(data.qpos.ctypes.data))
        saved = data.time
        data.time = 0.123456789012345678  # a unique bit pattern just before the pointer block
        words = np.ctypeslib.as_array((ctypes.c_double * qpos).from_address(data._address))
        hits = np.flatnonzero(words == data.time)
        data.time = saved
        if hits.size != 1:
            raise RuntimeError("mjData layout: time not found")
        _state["layout"] = {"userdata": ud, "time": int(hits[0])}
    return _state["layout"]


def compile_kernel(data: mujoco.MjData) -> Any:
    """The ``mjcb_control`` entry point (a numba ``cfunc``), compiled once per process.

    ``data`` is any twin's ``MjData``: it locates ``userdata`` in the struct (the same
    offset for every ``MjData`` of this MuJoCo build).
    """
    with _lock:
        if "cfunc" in _state:
            return _state["cfunc"]
        import time as _time

        import numba
        from numba import types

        t0 = _time.perf_counter()
        from hoisttwin.plant import _native_kernel as kernel

        if tuple(kernel.layout_probe()) != tuple(range(len(_FIELDS))):
            # Cached code built against another record layout (native.py changed, the
            # kernel file did not): compile afresh.
            for f in (kernel.layout_probe, kernel.speed_at, kernel.position_at,
                      kernel.slide_stopped, kernel.step, kernel.bisect_right):
                f.recompile()
            if tuple(kernel.layout_probe()) != tuple(range(len(_FIELDS))):
                raise RuntimeError("compiled callback: _native_kernel.layout_probe does not "
                                   "list the record fields of _native_record.FIELDS")
        as_ptr, as_int = kernel.as_ptr, kernel.as_int
        slide_stopped, step = kernel.slide_stopped, kernel.step
        ud_word = _layout(data)["userdata"]
        fwd_velocity = _libmujoco().mj_fwdVelocity
        n_words = ud_word + 1
        carray = numba.carray

        @numba.cfunc(types.void(types.voidptr, types.voidptr), nopython=True,
                     error_model="numpy")
        def entry(m: Any, d: Any) -> None:
            address = carray(d, (n_words,), np.int64)[ud_word]
            if address == 0:
                return
            R = carray(as_ptr(address), (RECORD_SIZE,), np.float64)
            I = carray(as_ptr(address), (RECORD_SIZE,), np.int64)
            if I[rec.D_SELF] != as_int(d) or I[rec.M_SELF] != as_int(m):
                return  # not a record written by install() for this (m, d)
            stopped = slide_stopped(R, I)
            if stopped:
                fwd_velocity(m, d)
            step(R, I, stopped)

        _state["cfunc"] = entry
        _state["first_call_s"] = _time.perf_counter() - t0
        return entry


def first_call_s() -> float | None:
    """Seconds the first :func:`compile_kernel` of this process took (None before it)."""
    return _state.get("first_call_s")


def install(twin: Twin) -> tuple[Any, np.ndarray, np.ndarray]:
    """Write ``twin``'s case record into its ``d->userdata`` and return the callback.

    Call after ``mj_resetData`` (which clears ``userdata``) and after the twin's state, mode
    and switch count are set for the run. Returns ``(cfunc, record, tables)``: the record
    (float64 view of ``userdata``) holds the integrated state (:func:`read_back`), ``tables``
    must stay alive while the twin steps. The callback is the ctypes function pointer of the
    compiled entry point, for ``mujoco.set_mjcb_control``.
    """
    why = native_unsupported(twin)
    if why is not None:
        raise RuntimeError(f"compiled callback: {why}")
    d, mdl = twin.data, twin.model
    entry = compile_kernel(d)
    lay = _layout(d)
    R = d.userdata  # a view of MuJoCo's memory
    I = R.view(np.int64)
    R[:] = 0.0
    starts, speed, position = tables = profile_tables(twin.scenario.reference)
    p, loop, ro, drive = twin.params, twin.loop, twin.ropes, twin.drive
    h = twin.timestep_s
    imb, ripple = twin._excitations()
    ints = {
        "D_SELF": d._address, "M_SELF": mdl._address, "A_TIME": d._address + 8 * lay["time"],
        "A_QPOS": d.qpos.ctypes.data, "A_QVEL": d.qvel.ctypes.data,
        "A_CTRL": d.ctrl.ctypes.data, "A_ACT": d.act.ctypes.data,
        "A_TLEN": d.ten_length.ctypes.data, "A_TVEL": d.ten_velocity.ctypes.data,
        "A_PASSIVE": d.qfrc_passive.ctypes.data, "A_APPLIED": d.qfrc_applied.ctypes.data,
        "A_TSTIFF": mdl.tendon_stiffness.ctypes.data, "A_TDAMP": mdl.tendon_damping.ctypes.data,
        "A_BMASS": mdl.body_mass.ctypes.data, "A_STARTS": starts.ctypes.data,
        "A_SPEEDC": speed.ctypes.data, "A_POSC": position.ctypes.data, "N_STARTS": starts.size,
        "NQ": mdl.nq, "NV": mdl.nv, "NU": mdl.nu, "NA": mdl.na, "NTEN": mdl.ntendon,
        "NBODY": mdl.nbody,
        "I3": twin.qadr[2], "I4": twin.qadr[3], "TC": twin.tendon_car, "TW": twin.tendon_cw,
        "BC": twin.body_car, "BW": twin.body_cw, "AM": twin.act_motor, "AB": twin.act_balance,
        "AA": twin.act_adr, "JS": twin.slip_dadr if twin.slip is not None else 0,
        "PLAIN": drive.plain, "SLIP": twin.slip is not None, "TRACK": twin.track_energy,
        "EXCITE": imb != 0.0 or bool(ripple), "THESIS": drive.kind == "thesis",
        "NRIP": len(ripple),
        "POSLOOP": drive.kx != 0.0 or drive.kxi != 0.0,
        "MODE": twin.mode, "SWITCHES": twin.switches,
    }
    for name, j in zip(("J1", "J2", "J3", "J4", "J5"), twin.dadr, strict=True):
        ints[name] = j
    for name, value in ints.items():
        I[_FIELDS.index(name)] = int(value)
    gain_s, gain_k = ((twin.slip.static_gain, twin.slip.kinetic_gain) if twin.slip is not None
                      else (0.0, 0.0))
    # The same Python expressions as make_callback/_drive_step, so every number is identical.
    floats = {
        "KM": loop.gain_N_m_s, "RADIUS": loop.sheave_radius_m, "G": loop.gravity_m_s2,
        "RG": loop.sheave_radius_m * loop.gravity_m_s2, "ERR": loop.balance_torque_error_N_m,
        "H": h, "C1": p.machine.support_damping_N_s_per_m,
        "C2": p.machine.support_rotational_damping_N_m_s_per_rad,
        "RHOA": ro.rho_A_kg_m, "EA": ro.EA_N, "DPS": ro.damping_per_stiffness_s,
        "LBEYOND": ro.L0_m, "LTOT": ro.travel_m, "M2FIX": ro.car_side_fixed_kg,
        "M3FIX": ro.cw_side_fixed_kg, "FILT": 1.0 - math.exp(-h / loop.time_constant_s),
        "IMB": imb, "GAIN_S": gain_s, "GAIN_K": gain_k,
        "TSHIFT": 0.0 if twin.integrator == "RK4" else 0.5 * h,
        "KP": drive.kp, "KI": drive.ki, "KX": drive.kx, "KXI": drive.kxi,
        "TLIM": drive.torque_limit_N_m, "RH": drive.torque_rate_limit_N_m_s * h,
        "XI0": twin.xi[0], "XI1": twin.xi[1],
    }
    if drive.sheave_radius_m != loop.sheave_radius_m:  # one r for both, as in the params
        raise RuntimeError("compiled callback: controller and speed loop radii differ")
    for k, (amp, order) in enumerate(ripple):
        R[rec.RIP0 + 2 * k] = float(amp)
        R[rec.RIP0 + 2 * k + 1] = float(order)
    for name, value in floats.items():
        R[_FIELDS.index(name)] = float(value)
    return entry.ctypes, R, tables


def acquire(callback: Any) -> None:
    """Install the compiled callback for one more run (``mujoco.set_mjcb_control`` is global).

    Concurrent compiled runs on threads share the one entry point (each is served through
    its own (m, d)); it stays installed until the last of them calls :func:`release`.
    """
    with _lock:
        if _state.get("holders", 0) == 0:
            mujoco.set_mjcb_control(callback)
        _state["holders"] = _state.get("holders", 0) + 1


def release() -> None:
    """End one run's hold on the compiled callback; the last one uninstalls it."""
    with _lock:
        _state["holders"] = max(_state.get("holders", 0) - 1, 0)
        if _state["holders"] == 0:
            mujoco.set_mjcb_control(None)


def read_back(record: np.ndarray) -> dict[str, Any]:
    """The state the compiled callback integrated: mode, switches, ξ, energies, calls."""
    ints = record.view(np.int64)
    return {"mode": int(ints[rec.MODE]), "switches": int(ints[rec.SWITCHES]),
            "xi": record[rec.XI0:rec.XI1 + 1].copy(),
            "energy": record[rec.W0:rec.W0 + rec.N_ENERGY].copy(),
            "calls": int(ints[rec.CALLS])}


def energy_view(record: np.ndarray) -> np.ndarray:
    """The energy slots of the record (a live view, read after each ``mj_step``)."""
    return record[rec.W0:rec.W0 + rec.N_ENERGY]


def xi_view(record: np.ndarray) -> np.ndarray:
    """The controller integrals ξ_ω, ξ_x of the record (a live view)."""
    return record[rec.XI0:rec.XI1 + 1]


def step_many(pairs: list[tuple[mujoco.MjModel, mujoco.MjData]], nstep: int,
              threads: int = 1) -> None:
    """Step several installed twins ``nstep`` steps each, on ``threads`` threads.

    ``mj_step`` releases the GIL and the compiled callback needs none, so the threads run in
    parallel. The compiled callback must be installed (``mujoco.set_mjcb_control``) and every
    pair's record written by :func:`install`.
    """
    if threads <= 1 or len(pairs) <= 1:
        for m, d in pairs:
            mujoco.mj_step(m, d, nstep=nstep)
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=threads) as pool:
        list(pool.map(lambda md: mujoco.mj_step(md[0], md[1], nstep=nstep), pairs))
