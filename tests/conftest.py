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
