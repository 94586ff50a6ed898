"""The compiled laws and kernels: this package's source, compiled by numba.

Importing this module registers every law of :mod:`hoisttwin.plant.core.laws` with numba
(``register_jitable``: a plain Python function that compiled code inlines) and compiles the
kernels from the very functions the Python paths call — nothing is mirrored. Only the
compiled paths import it (numba costs ~0.4 s to import), so a run with the Python callback,
modes or rendering never loads numba.

numba's disk cache (``cache=True``) is keyed on the file of each compiled function alone,
not on the laws it inlines from other files; the cache folder is therefore named by a hash
of this package's sources, so that an edited law is never served from stale machine code.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import numba
from llvmlite import ir
from numba import types
from numba.extending import intrinsic, register_jitable

from hoisttwin.plant.core import chain, jacobian, laws, lumped, mujoco_step

__all__ = ["before_step", "control_step", "segment_ropes", "lumped_rhs", "chain_rhs",
           "fd_jacobian", "CACHE_DIR",
           "as_ptr", "as_int"]


@intrinsic
def as_ptr(typingctx: Any, address: Any) -> Any:
    """int64 → void* in compiled code (the case record holds array addresses)."""
    sig = types.voidptr(types.int64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.inttoptr(args[0], ir.IntType(8).as_pointer())
    return sig, codegen


@intrinsic
def as_int(typingctx: Any, pointer: Any) -> Any:
    """void* → int64 in compiled code (to check that a record names this (m, d))."""
    sig = types.int64(types.voidptr)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.ptrtoint(args[0], ir.IntType(64))
    return sig, codegen


def _source_hash() -> str:
    h = hashlib.sha256()
    for f in sorted(Path(__file__).parent.glob("*.py")):
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


#: Where numba keeps this package's machine code (one folder per version of the sources).
CACHE_DIR = os.path.join(os.environ.get("HOISTTWIN_NUMBA_CACHE")
                         or os.path.join(os.path.expanduser("~"), ".cache", "hoisttwin",
                                         "numba"), _source_hash())

for _fn in (*(getattr(laws, n) for n in laws.__all__), lumped.drive_torque,
            lumped.tension_sheave_rates,
            lumped.rotor_accelerations, lumped.buffer_forces, lumped.rope_slip,
            lumped.write_machine_rates, chain.chain_links, lumped.lumped_rhs, chain.chain_rhs,
            mujoco_step._brake_start, mujoco_step.safety_forces,
            mujoco_step.tension_sheave_step, mujoco_step.segment_energy,
            mujoco_step._top_coupling, mujoco_step._heavy_car_reset):
    register_jitable(_fn)

_saved = numba.config.CACHE_DIR
numba.config.CACHE_DIR = CACHE_DIR
try:
    _jit = numba.njit(cache=True, nogil=True, error_model="numpy")
    before_step = _jit(mujoco_step.before_step)
    control_step = _jit(mujoco_step.control_step)
    segment_ropes = _jit(mujoco_step.segment_ropes)
    lumped_rhs = _jit(lumped.lumped_rhs)
    chain_rhs = _jit(chain.chain_rhs)
    fd_jacobian = _jit(jacobian.fd_jacobian)
finally:
    numba.config.CACHE_DIR = _saved
