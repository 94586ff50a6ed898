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

__all__ = ["simulate", "BACKENDS", "MODELS", "RUNNERS", "ROPE_MODELS"]

#: (backend, rope model) -> ``(module, function)`` of its run function. Runs with
#: distributed ropes take ``segments=N`` (links per rope, docs/ropes.md).
RUNNERS: dict[tuple[str, str], tuple[str, str]] = {
    ("analytic", "lumped"): ("hoisttwin.plant.analytic", "simulate_analytic"),
    ("analytic", "segments"): ("hoisttwin.plant.analytic_chain", "simulate_analytic_chain"),
    ("mujoco", "lumped"): ("hoisttwin.plant.mujoco_twin", "simulate_mujoco"),
    ("mujoco", "segments"): ("hoisttwin.plant.segmented", "simulate_segmented"),
}
#: Backend name -> ``(module, function)`` of its lumped-rope run function.
BACKENDS: dict[str, tuple[str, str]] = {m: v for (m, r), v in RUNNERS.items() if r == "lumped"}
#: Backend names (the CLI's ``--model`` choices).
MODELS = tuple(BACKENDS)
#: Rope models (the CLI's ``--rope`` choices): masses lumped at the rope ends (the thesis),
#: or each rope as N links and point masses.
ROPE_MODELS = ("lumped", "segments")


def simulate(scenario: Scenario, model: str = "analytic", *, rope: str = "lumped",
             rope_segments: int | None = None, progress: bool = False,
             **options: Any) -> RunResult:
    """Run a scenario on a backend and return the common :class:`~hoisttwin.plant.result.RunResult`.

    Parameters
    ----------
    scenario : Scenario
        From :func:`hoisttwin.build_case`.
    model : {"analytic", "mujoco"}
        Backend (a key of :data:`BACKENDS`).
    rope : {"lumped", "segments"}
        Rope model (:data:`ROPE_MODELS`).
    rope_segments : int, optional
        Links per rope with ``rope="segments"`` (default 20).
    progress : bool
        Print periodic progress lines on stderr.
    **options
        Backend options: for ``analytic`` a ``settings=SolverSettings(...)``; for ``mujoco``
        ``timestep_s``, ``integrator``, ``track_energy``, ``callback``.
    """
    if model not in BACKENDS:
        raise ValueError(f"model = {model!r}: expected one of {', '.join(BACKENDS)}")
    if rope not in ROPE_MODELS:
        raise ValueError(f"rope = {rope!r}: expected one of {', '.join(ROPE_MODELS)}")
    if rope_segments is not None:
        if rope != "segments":
            raise ValueError(f"rope_segments = {rope_segments!r}: applies to rope = "
                             "'segments' only")
        options["segments"] = rope_segments
    module, function = RUNNERS[(model, rope)]
    run = getattr(import_module(module), function)
    return run(scenario, progress=progress, **options)
