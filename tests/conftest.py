"""Shared fixtures: one cache of simulated trajectories for the whole test session.

Several test modules need the same (simulator, scenario) runs; ``run_cached`` makes each run once.
"""

from __future__ import annotations

import functools

import pytest

from unicycle_xval.loop import simulate
from unicycle_xval.params import DEFAULT, Params
from unicycle_xval.scenarios import get_scenario
from unicycle_xval.simulators import make_plant
from unicycle_xval.trajectory import Trajectory


@functools.cache
def _run(simulator: str, scenario: str, params: Params) -> Trajectory:
    with make_plant(simulator, params) as plant:
        return simulate(plant, get_scenario(scenario), params)


def run_cached(simulator: str, scenario: str, params: Params = DEFAULT) -> Trajectory:
    """The trajectory of ``simulator`` on ``scenario`` under ``params`` (computed once per session)."""
    return _run(simulator, scenario, params)


@pytest.fixture(scope="session")
def run():
    return run_cached
