"""Shared fixtures: one cache of simulated trajectories for the whole test session; and how the tests are spread
over the cores.

Several test modules need the same (simulator, scenario) runs; ``run_cached`` makes each run once (per worker).

The suite runs on every core (pytest-xdist, ``--dist loadgroup``): the tests of one file stay on one worker, so
that its module fixtures and caches are computed once (:func:`pytest_collection_modifyitems` gives each test its
file's group), except where a file says otherwise: a module with ``SPREAD = True`` has independent tests, spread
one by one, and a test with its own ``xdist_group`` mark (the conformance matrix, grouped by scenario) goes with
its group.
"""

from __future__ import annotations

import compileall
import functools
from pathlib import Path

import pytest

import unicycle_xval

from unicycle_xval.core.loop import simulate
from unicycle_xval.core.params import DEFAULT, Params
from unicycle_xval.core.scenarios import get_scenario
from unicycle_xval.core.simulators import make_plant
from unicycle_xval.core.trajectory import Trajectory


@functools.cache
def _run(simulator: str, scenario: str, params: Params) -> Trajectory:
    sc = get_scenario(scenario)
    params = sc.params_for(params)  # the scenario's variant of the parameters, as a comparison runs it
    with make_plant(simulator, params) as plant:
        return simulate(plant, sc, params)


def run_cached(simulator: str, scenario: str, params: Params = DEFAULT) -> Trajectory:
    """The trajectory of ``simulator`` on ``scenario`` under ``params`` as the scenario varies them (computed once
    per session)."""
    return _run(simulator, scenario, params)


@pytest.fixture(scope="session")
def run():
    return run_cached


def pytest_sessionstart(session):
    """Compile the package to bytecode once, before any test (in the controller only). An editable install leaves
    it uncompiled (pip compiles what it copies), and where PYTHONDONTWRITEBYTECODE is set, as on this project's
    machines, every interpreter the suite starts (the workers of ``--jobs``, each command-line test's process)
    would compile the modules it imports again: about a tenth of the subprocess tests' time. A read-only checkout
    is left as it is."""
    if not hasattr(session.config, "workerinput"):
        compileall.compile_dir(Path(unicycle_xval.__file__).parent, quiet=2)


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.get_closest_marker("xdist_group") is None and not getattr(getattr(item, "module", None), "SPREAD", False):
            item.add_marker(pytest.mark.xdist_group(item.path.name))


def require(module: str, *, why: str):
    """``import module`` for a test. A dependency the ``[test]`` extra declares is required under CI (the
    environment variable ``CI`` set): missing, the test fails; elsewhere it is a skip that says what is missing."""
    import importlib
    import os

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        if os.environ.get("CI"):
            pytest.fail(f"{module} is a declared test dependency ({why}) but cannot be imported under CI: {exc}")
        pytest.skip(f"{module} is not installed ({why}): python -m pip install -e '.[test]'")


def require_that(found: object, *, what: str) -> None:
    """The same rule for a tool that is not a module (e.g. a command-line binary): ``found`` falsy is a failure
    under CI and a stated skip elsewhere."""
    import os

    if found:
        return
    if os.environ.get("CI"):
        pytest.fail(f"{what} is a declared test dependency but is missing under CI")
    pytest.skip(f"{what} is not installed: python -m pip install -e '.[test]'")
