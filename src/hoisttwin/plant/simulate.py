"""The runner: picks a backend from the registry and returns the common RunResult.

A backend is a function ``run(scenario, *, progress=False, **options) -> RunResult`` that
integrates the plant for ``scenario`` and builds its result with
:func:`hoisttwin.plant.result.make_result` at :func:`hoisttwin.plant.sampling.sample_times`
(so every backend gives the same columns and summary keys). Backends are registered by module
path and imported on first use: MuJoCo costs ~0.3 s to import.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from hoisttwin.plant.result import RunResult
from hoisttwin.plant.scenario import Scenario

__all__ = ["simulate", "BACKENDS", "MODELS"]

#: Backend name -> ``(module, function)`` of its run function.
BACKENDS: dict[str, tuple[str, str]] = {
    "analytic": ("hoisttwin.plant.analytic", "simulate_analytic"),
    "mujoco": ("hoisttwin.plant.mujoco_twin", "simulate_mujoco"),
}
#: Backend names (the CLI's ``--model`` choices).
MODELS = tuple(BACKENDS)


def simulate(scenario: Scenario, model: str = "analytic", *, progress: bool = False,
             **options: Any) -> RunResult:
    """Run a scenario on a backend and return the common :class:`~hoisttwin.plant.result.RunResult`.

    Parameters
    ----------
    scenario : Scenario
        From :func:`hoisttwin.build_case`.
    model : {"analytic", "mujoco"}
        Backend (a key of :data:`BACKENDS`).
    progress : bool
        Print periodic progress lines on stderr.
    **options
        Backend options: for ``analytic`` a ``settings=SolverSettings(...)``; for ``mujoco``
        ``timestep_s``, ``integrator``, ``track_energy``, ``callback``.
    """
    if model not in BACKENDS:
        raise ValueError(f"model = {model!r}: expected one of {', '.join(BACKENDS)}")
    module, function = BACKENDS[model]
    run = getattr(import_module(module), function)
    return run(scenario, progress=progress, **options)
