"""Build the FMI 2.0 co-simulation FMU of the MuJoCo twin (``hoisttwin fmu``, docs/fmu.md).

pythonfmu packs an entry script, the files it needs and its own binaries (linux64, win64)
into the FMU; the slave class itself is hoisttwin's
(:class:`hoisttwin.plant.fmu_slave.HoistTwin`), imported by the entry script on the target —
so the target needs Python with hoisttwin and pythonfmu installed (``pip install
'hoisttwin[fmu]'``). The FMU carries the machine parameters it was built with (as the
validated values, JSON: any file given at build time is not needed on the target) and the
default load, in ``resources/hoisttwin_fmu.json``.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from hoisttwin.params import HoistParams, ParameterError
from hoisttwin.version import __version__

__all__ = ["build_fmu", "ENTRY_MODULE", "FMU_SUFFIX", "fmu_unavailable"]

#: The entry script's module name inside the FMU (``resources/slavemodule.txt`` names it).
ENTRY_MODULE = "hoisttwin_fmu_entry"
#: The FMU's file name ending.
FMU_SUFFIX = ".fmu"

_ENTRY = f'''"""Entry of the hoisttwin FMU (hoisttwin {__version__}): the slave is hoisttwin's.

Needs Python with hoisttwin and pythonfmu installed (pip install 'hoisttwin[fmu]').
"""
from hoisttwin.plant.fmu_slave import HoistTwin, pin_entry_namespace  # noqa: F401

# pythonfmu's loader runs this script again per instance and then drops a reference to
# this namespace it never took: take one each time (hoisttwin.plant.fmu_slave).
pin_entry_namespace(globals())
'''


def fmu_unavailable() -> str | None:
    """Why an FMU cannot be built here (pythonfmu missing), or None."""
    import importlib.util

    if importlib.util.find_spec("pythonfmu") is None:
        return "pythonfmu is not installed (pip install 'hoisttwin[fmu]')"
    return None


def build_fmu(path: str | Path, params: HoistParams, load_kg: float) -> Path:
    """Write the FMU to ``path`` (a file name ending in ``.fmu``) and return it.

    Parameters
    ----------
    path : str or Path
        The FMU to write; its folder must exist. Written in place: callers that promise
        atomic outputs build into a staging folder (``hoisttwin fmu`` does).
    params : HoistParams
        The machine packed into the FMU (the default of its ``machine_file`` parameter).
    load_kg : float
        The default of its ``load_kg`` parameter, kg (checked against the machine).

    Raises
    ------
    ParameterError
        For a load outside the machine's range, a name not ending in ``.fmu``, or when
        pythonfmu is not installed.
    """
    path = Path(path)
    if path.suffix.lower() != FMU_SUFFIX:
        raise ParameterError(f"FMU file {str(path)!r}: expected a name ending in .fmu")
    why = fmu_unavailable()
    if why is not None:
        raise ParameterError(f"FMU export: {why}")
    load = params.check_load(load_kg)
    from pythonfmu.builder import FmuBuilder

    from hoisttwin.plant.fmu_slave import CONFIG_FILE

    config = {"hoisttwin_version": __version__, "load_kg": load,
              "machine": params.to_dict(), "machine_source": params.source}
    with tempfile.TemporaryDirectory(prefix="hoisttwin_fmu_") as tmp:
        folder = Path(tmp)
        script = folder / f"{ENTRY_MODULE}.py"
        script.write_text(_ENTRY, encoding="utf-8")
        (folder / CONFIG_FILE).write_text(json.dumps(config, indent=1), encoding="utf-8")
        saved_path = list(sys.path)
        try:
            out = FmuBuilder.build_FMU(script, dest=path, project_files=[folder / CONFIG_FILE])
        finally:
            # pythonfmu imports the entry script from its folder and leaves both behind.
            sys.path[:] = saved_path
            sys.modules.pop(ENTRY_MODULE, None)
    return Path(out)
