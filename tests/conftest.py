"""Shared fixtures: simulations are cached per session because several tests read the same run."""

from __future__ import annotations

import functools

import pytest

import hoisttwin as ht
from hoisttwin.plant.analytic import SolverSettings
from hoisttwin.plant.controller import thesis_balance_torque_error_N_m

#: The thesis' balance-torque error (docs/model.md §6, docs/replication.md).
P = ht.thesis_params()
THESIS_BALANCE_ERROR_N_M = thesis_balance_torque_error_N_m(P)


@functools.cache
def run(case: str, model: str = "analytic", start: str = "equilibrium",
        profile: str = "thesis", err: float = 0.0, tight: bool = False,
        duration: float = 50.0):
    """Cached simulation of one configuration."""
    sc = ht.build_case(case=case, start=start, profile=profile, balance_torque_error_N_m=err,
                       duration_s=duration)
    if tight:
        return ht.simulate(sc, settings=SolverSettings("radau", 1e-10, 0.01))
    return ht.simulate(sc, model)


@pytest.fixture(scope="session")
def thesis():
    return P


def interpreter_start_s() -> float:
    """Seconds this machine takes, now, to start a bare Python interpreter (median of 3).

    Signal tests aimed at hoisttwin's own start-up add it to their delay: a signal that
    arrives while the interpreter itself initialises (before any hoisttwin code runs) meets
    Python's default handling, which no program can change, and on a loaded machine that
    phase alone can take over 0.1 s.
    """
    import statistics
    import subprocess
    import sys
    import time

    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-S", "-c", "pass"], check=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)
