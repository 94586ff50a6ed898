"""The compiled per-step callback of the MuJoCo twin: the Python callback's source, compiled.

:mod:`hoisttwin.plant.core.mujoco_step` is the callback body, written once;
:mod:`hoisttwin.plant.core.compiled` compiles it (with the laws it calls) by numba, and this
module installs it as MuJoCo's ``mjcb_control`` through a numba ``cfunc`` and a ctypes
function pointer, so MuJoCo calls it without the Python interpreter (no GIL, no boxing of
floats). Nothing here restates a law: the entry point only finds this (m, d)'s arrays and
calls the compiled ``before_step`` (then ``mj_fwdVelocity`` in libmujoco when it asks for
it) and ``control_step``.

How (m, d) find their case: every twin's model reserves :data:`RECORD_SIZE` doubles of
``mjData.userdata`` (``MujocoTwin`` sets ``nuserdata``) for the case record
(:mod:`hoisttwin.plant.core.record`), written by ``MujocoTwin.write_record`` for both
callbacks. :func:`install` adds the addresses of *this* (m, d)'s arrays and of the run's
tables. The entry point reads ``d->userdata`` (its offset in ``mjData`` is found once per
process by scanning the struct for the known array address) and checks that the record
names this ``d`` and this ``m``. Nothing is global, so several twins can step in one process
and in several threads at once (:func:`step_many`).

Fallback: :func:`native_unsupported` says why a twin cannot use the compiled path (numba
missing, a reference that is not a ``Profile``, libmujoco not found); ``callback="auto"``
then runs the Python callback, ``callback="compiled"`` raises.

Compilation: the kernels are compiled once per process, on first use, and cached on disk by
numba for later processes (:data:`hoisttwin.plant.core.compiled.CACHE_DIR`); only the small
entry point is compiled in each process. ``simulate_mujoco`` compiles before it starts the
run's clock; a twin that is only built (modes, rendering) imports no numba.
"""

from __future__ import annotations

import ctypes
import importlib.util
import threading
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from hoisttwin.plant.core import record as rec
from hoisttwin.plant.core.tables import profile_tables

#: A :class:`~hoisttwin.plant.mujoco_twin.MujocoTwin` (not imported: the twin imports this).
Twin = Any

__all__ = ["RECORD_SIZE", "native_unsupported", "install", "compile_kernel", "first_call_s",
           "step_many", "acquire", "release", "read_back", "BACKEND_NAME"]

#: What the solver JSON of a run says about the callback.
BACKEND_NAME = "compiled (numba)"

#: Doubles of ``mjData.userdata`` the case record needs.
RECORD_SIZE = rec.RECORD_SIZE

_lock = threading.Lock()
_state: dict[str, Any] = {}


def native_unsupported(twin: Twin) -> str | None:
    """Why ``twin`` cannot run the compiled callback, or None if it can."""
    if importlib.util.find_spec("numba") is None:  # (importing it costs ~0.4 s)
        return "numba is not installed (pip install numba)"
    if int(twin.model.nuserdata) < RECORD_SIZE:
        return f"the model reserves {twin.model.nuserdata} userdata slots, {RECORD_SIZE} needed"
    try:
        profile_tables(twin.scenario.reference)
    except TypeError as exc:
        return str(exc)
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
        from hoisttwin.plant.core import compiled

        before_step, control_step = compiled.before_step, compiled.control_step
        segment_ropes = compiled.segment_ropes
        as_ptr, as_int = compiled.as_ptr, compiled.as_int
        ud_word = _layout(data)["userdata"]
        fwd_velocity = _libmujoco().mj_fwdVelocity
        n_words = ud_word + 1
        carray = numba.carray
        f8 = np.float64

        @numba.cfunc(types.void(types.voidptr, types.voidptr), nopython=True,
                     error_model="numpy")
        def entry(m: Any, d: Any) -> None:
            address = carray(d, (n_words,), np.int64)[ud_word]
            if address == 0:
                return
            R = carray(as_ptr(address), (RECORD_SIZE,), f8)
            I = carray(as_ptr(address), (RECORD_SIZE,), np.int64)
            if I[rec.D_SELF] != as_int(d) or I[rec.M_SELF] != as_int(m):
                return  # not a record written by install() for this (m, d)
            nv, nten, nb = I[rec.NV], I[rec.NTEN], I[rec.NBODY]
            time = carray(as_ptr(I[rec.A_TIME]), (1,), f8)[0]
            qvel = carray(as_ptr(I[rec.A_QVEL]), (nv,), f8)
            bmass = carray(as_ptr(I[rec.A_BMASS]), (nb,), f8)
            nph = I[rec.NPH]
            pht = carray(as_ptr(I[rec.A_PHT]), (nph,), f8)
            phf = carray(as_ptr(I[rec.A_PHF]), (nph, 5), f8)
            if before_step(R, I, time, qvel, bmass, pht, phf):
                fwd_velocity(m, d)
            ns = I[rec.N_STARTS]
            qpos = carray(as_ptr(I[rec.A_QPOS]), (I[rec.NQ],), f8)
            tlen = carray(as_ptr(I[rec.A_TLEN]), (nten,), f8)
            tstiff = carray(as_ptr(I[rec.A_TSTIFF]), (nten,), f8)
            tdamp = carray(as_ptr(I[rec.A_TDAMP]), (nten,), f8)
            applied = carray(as_ptr(I[rec.A_APPLIED]), (nv,), f8)
            tvel = carray(as_ptr(I[rec.A_TVEL]), (nten,), f8)
            control_step(
                R, I, time, qpos, qvel,
                carray(as_ptr(I[rec.A_CTRL]), (I[rec.NU],), f8),
                carray(as_ptr(I[rec.A_ACT]), (I[rec.NA],), f8),
                tlen, tvel, tstiff, tdamp,
                carray(as_ptr(I[rec.A_TFRIC]), (nten,), f8),
                carray(as_ptr(I[rec.A_PASSIVE]), (nv,), f8), applied,
                carray(as_ptr(I[rec.A_BIAS]), (nv,), f8), bmass,
                carray(as_ptr(I[rec.A_STARTS]), (ns,), f8),
                carray(as_ptr(I[rec.A_SPEEDC]), (ns + 1, 4), f8),
                carray(as_ptr(I[rec.A_POSC]), (ns + 1, 5), f8),
                carray(as_ptr(I[rec.A_RIPPLE]), (I[rec.NRIP], 2), f8), pht, phf)
            if I[rec.SEG] != 0:  # N-link ropes (core.mujoco_step.segment_ropes)
                segment_ropes(R, I, qpos, qvel, tlen, tvel, tstiff, tdamp, applied, bmass,
                              carray(as_ptr(I[rec.A_BINERTIA]), (3 * nb,), f8),
                              carray(as_ptr(I[rec.A_XFRC]), (6 * nb,), f8))

        _state["cfunc"] = entry
        _state["first_call_s"] = _time.perf_counter() - t0
        return entry


def first_call_s() -> float | None:
    """Seconds the first :func:`compile_kernel` of this process took (None before it)."""
    return _state.get("first_call_s")


def install(twin: Twin, tables: tuple[np.ndarray, ...]) -> Any:
    """Add this (m, d)'s array addresses to ``twin``'s case record and return the callback.

    Call after ``MujocoTwin.write_record`` (which returned ``tables``; they must stay alive
    while the twin steps). Returns the ctypes function pointer of the compiled entry point,
    for ``mujoco.set_mjcb_control``.
    """
    why = native_unsupported(twin)
    if why is not None:
        raise RuntimeError(f"compiled callback: {why}")
    d, mdl = twin.data, twin.model
    entry = compile_kernel(d)
    lay = _layout(d)
    I = d.userdata.view(np.int64)
    starts, speed, position, ripple, pht, phf = tables
    addresses = {
        "D_SELF": d._address, "M_SELF": mdl._address, "A_TIME": d._address + 8 * lay["time"],
        "A_QPOS": d.qpos, "A_QVEL": d.qvel, "A_CTRL": d.ctrl, "A_ACT": d.act,
        "A_TLEN": d.ten_length, "A_TVEL": d.ten_velocity, "A_PASSIVE": d.qfrc_passive,
        "A_APPLIED": d.qfrc_applied, "A_BIAS": d.qfrc_bias,
        "A_TSTIFF": mdl.tendon_stiffness, "A_TDAMP": mdl.tendon_damping,
        "A_TFRIC": mdl.tendon_frictionloss, "A_BMASS": mdl.body_mass,
        "A_STARTS": starts, "A_SPEEDC": speed, "A_POSC": position, "A_RIPPLE": ripple,
        "A_PHT": pht, "A_PHF": phf, "A_BINERTIA": mdl.body_inertia,
        "A_XFRC": d.xfrc_applied,
    }
    for name, value in addresses.items():
        if isinstance(value, np.ndarray):
            if not (value.flags.c_contiguous and value.dtype == np.float64):
                raise RuntimeError(f"compiled callback: {name} is not contiguous float64")
            value = value.ctypes.data
        I[getattr(rec, name)] = int(value)
    return entry.ctypes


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
