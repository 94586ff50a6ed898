"""hoisttwin — a digital twin of an elevator hoisting machine (Sokka 2018, KONE MX series).

Python API::

    import hoisttwin as ht
    case = ht.build_case(case="case1")                  # or load_kg=320, params="my.toml"
    result = ht.simulate(case, model="analytic")        # or model="mujoco"
    result["car_position_error_m"]                      # named arrays, units in the names
    result.save("outputs/case1")                        # timeseries.csv + summary.json
    again = ht.load_run("outputs/case1")                # the same RunResult, read back
    result.to_pandas()                                  # DataFrame, index time_s (pandas extra)
    result.plot()                                       # matplotlib Figure (ht.plot_run)

The names below are imported on first use, so ``import hoisttwin`` (and the command line's
``--help``) does not pay for numpy, scipy or MuJoCo.

Layers (arrows point one way; nothing imports from a layer above it):
``cli`` → ``viz`` → ``analysis`` → ``io`` → ``plant`` → ``params``/``constants``/``files``.
"""

from __future__ import annotations

# First of all, in the hoisttwin process only: a signal while the command line is importing
# ends it with one line (hoisttwin.interrupt), never Python's traceback. (The interpreter's
# own start-up, before this line, stays Python's.)
from hoisttwin import interrupt as _interrupt

if _interrupt.is_cli_process():
    _interrupt.begin_startup()
    _interrupt.defer_heavy_imports()

from importlib import import_module  # noqa: E402 - after the start-up handlers

from hoisttwin.version import __version__  # noqa: E402

#: Public name -> module that defines it.
_API = {
    "HoistParams": "hoisttwin.params",
    "ParameterError": "hoisttwin.params",
    "load_params": "hoisttwin.params",
    "thesis_params": "hoisttwin.params",
    "Scenario": "hoisttwin.plant.scenario",
    "build_case": "hoisttwin.plant.scenario",
    "simulate": "hoisttwin.plant.simulate",
    "MODELS": "hoisttwin.plant.simulate",
    "BACKENDS": "hoisttwin.plant.simulate",
    "RunResult": "hoisttwin.plant.result",
    "load_run": "hoisttwin.io.runs",
    "plot_run": "hoisttwin.viz.run_plot",
}
#: Names that give RunResults: resolving one also imports the viz module that registers
#: ``RunResult.plot``'s function (the plant layer may not import viz; this facade, the top,
#: wires it). That module imports matplotlib only when it draws.
_NEEDS_PLOTTER = {"simulate", "load_run", "RunResult"}

__all__ = ["__version__", *_API]


def __getattr__(name: str) -> object:  # object, not typing.Any: typing costs 3 ms here
    if name in _API:
        if name in _NEEDS_PLOTTER:
            import_module(_API["plot_run"])
        value = getattr(import_module(_API[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'hoisttwin' has no attribute {name!r}")
