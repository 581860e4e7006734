"""Pymunk's hidden defaults (``PymunkPlant.HIDDEN_DEFAULTS``): each restored alone changes what it says, read back
from the space, its shapes and its hinge (and its effect where it has one), and with nothing restored every
setting is the suite's."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pymunk
import pytest

from unicycle_xval.engines.pymunk import PymunkPlant
from unicycle_xval.judge.pairs import run_simulator
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.scenarios import get_scenario

NAMES = [d.name for d in PymunkPlant.HIDDEN_DEFAULTS]
#: what a new Pymunk space, joint and shape hold (the installed version's own defaults)
FRESH_SPACE = pymunk.Space()
FRESH_HINGE = pymunk.PivotJoint(pymunk.Body(1, 1), pymunk.Body(1, 1), (0, 0))
FRESH_SHAPE = pymunk.Circle(pymunk.Body(1, 1), 1.0)


def _settings(plant: PymunkPlant) -> dict[str, float]:
    s = plant.space
    return {"iterations": s.iterations, "collision_slop": s.collision_slop,
            "error_bias": plant.constraints["wheel_hinge"].error_bias,
            "tyre_friction": plant.shapes["wheel"].friction, "ground_friction": plant.shapes["ground"].friction,
            "step": plant._h, "substeps": plant.substeps}


SUITE = {"iterations": 50, "collision_slop": 1e-5, "error_bias": math.exp(-1 / 0.01),
         "tyre_friction": DEFAULT.plant.mu_tyre, "ground_friction": 1.0, "step": 1e-4, "substeps": 10}
RESTORED = {"timestep": {"step": DEFAULT.controller.dt, "substeps": 1},
            "iterations": {"iterations": 10},
            "collision-slop": {"collision_slop": pytest.approx(0.1, rel=1e-7)},  # a float32 in Chipmunk
            "hinge-error-bias": {"error_bias": pytest.approx((1 - 0.1) ** 60, rel=1e-5)},  # cpfpow in float32
            "shape-friction": {"tyre_friction": 0.0, "ground_friction": 0.0}}


def test_the_list_is_what_the_adapter_restores():
    assert NAMES == list(RESTORED)
    assert PymunkPlant.check_restore("all") == set(NAMES)
    # The engine values are the installed Pymunk's own.
    assert (FRESH_SPACE.iterations, FRESH_HINGE.error_bias, FRESH_SHAPE.friction) == (
        10, pytest.approx((1 - 0.1) ** 60, rel=1e-5), 0.0)
    assert FRESH_SPACE.collision_slop == pytest.approx(0.1, rel=1e-7)


def test_nothing_restored_is_the_suites_setup():
    with PymunkPlant(DEFAULT) as plant:
        assert plant.restored == frozenset()
        assert _settings(plant) == SUITE
    sc = dataclasses.replace(get_scenario("fig8-closed-loop"), duration_s=0.3)
    runs = [run_simulator("pymunk", sc, DEFAULT, options) for options in ({}, {"restore": ()}, {"restore": []})]
    assert all(np.array_equal(r.state, runs[0].state) and np.array_equal(r.x, runs[0].x) for r in runs)


@pytest.mark.parametrize("name", list(RESTORED))
def test_each_default_restored_alone_changes_what_it_says(name):
    with PymunkPlant(DEFAULT, restore=name) as plant:
        plant.reset(np.array([0.0, 0.1, 0.0, 0.0]), clamped=False, actuation="paper")  # a fresh space too
        assert _settings(plant) == {**SUITE, **RESTORED[name]}
        assert plant.observe().diagnostics["penetration_m"] == pytest.approx(1e-5, rel=1e-9)  # placed as ever


@pytest.mark.parametrize("name, options", [("timestep", {"timestep": 2e-4}), ("iterations", {"iterations": 30}),
                                           ("collision-slop", {"collision_slop": 1e-4}),
                                           ("hinge-error-bias", {"hinge_drift_time": 0.05}),
                                           ("shape-friction", {"friction": 2.0})])
def test_a_restored_default_wins_over_its_option(name, options):
    with PymunkPlant(DEFAULT, restore=name, **options) as plant:
        assert _settings(plant) == {**SUITE, **RESTORED[name]}


def test_the_restored_timestep_is_halved_for_the_error_estimate():
    with PymunkPlant(DEFAULT, restore="timestep") as plant:
        options, ratio = plant.estimate_options()
        assert ratio == 0.5 and options["restored_timestep"] == DEFAULT.controller.dt / 2
        with PymunkPlant(DEFAULT, restore=sorted(plant.restored), **options) as twin:
            assert twin._h == DEFAULT.controller.dt / 2 and twin.substeps == 2
    with pytest.raises(ValueError, match="restored_timestep: only applies with the timestep default restored"):
        PymunkPlant(DEFAULT, restored_timestep=5e-4)


def test_shape_friction_restored_the_wheel_slides():
    """Its effect: frictionless, the contact gives the wheel no traction, and it slides from the first torque."""
    slips = {}
    for restore in ((), ("shape-friction",)):
        with PymunkPlant(DEFAULT, restore=restore) as plant:
            plant.reset(np.zeros(4), clamped=False, actuation="motor")
            for _ in range(50):
                plant.advance(10.0)
            slips[restore] = abs(plant.observe().diagnostics["slip_m"])
    assert slips[()] < 1e-9 and slips[("shape-friction",)] > 1e-3


def test_hinge_error_bias_restored_lets_the_hinge_drift_further():
    """Its effect: the fig7 fall drifts the hinge about 0.01 mm with the suite's 10 ms, ~10 times more with
    Pymunk's 0.16 s."""
    sc = dataclasses.replace(get_scenario("fig7-open-loop"), duration_s=1.5)
    gaps = {r: np.max(run_simulator("pymunk", sc, DEFAULT, {"restore": r}).diagnostics["hinge_gap_m"])
            for r in ((), ("hinge-error-bias",))}
    assert gaps[("hinge-error-bias",)] > 3 * gaps[()]


def test_iterations_restored_miss_a_cold_start():
    """Its effect: the first step from a state set afresh (the solver cold) is further from lagrange's with 10
    passes than with 50."""
    from unicycle_xval.core.simulators import make_plant
    ref = make_plant("lagrange", DEFAULT)
    state = np.array([0.0, 0.4, 1.0, -2.0])
    errs = {}
    for restore in ((), ("iterations",)):
        with PymunkPlant(DEFAULT, restore=restore) as plant:
            acc = plant.accelerations(state, 5.0, actuation="paper")
            errs[restore] = np.max(np.abs(acc - ref.accelerations(state, 5.0, actuation="paper")))
    assert errs[("iterations",)] > 10 * errs[()]


def test_restore_all_builds_and_runs_fig8_for_one_second():
    sc = dataclasses.replace(get_scenario("fig8-closed-loop"), duration_s=1.0)
    traj = run_simulator("pymunk", sc, DEFAULT, {"restore": "all"})
    assert len(traj.t) == 1001 and np.all(np.isfinite(traj.state))
    assert np.max(np.abs(traj.diagnostics["slip_m"])) > 1e-3  # frictionless: the wheel slides
    with PymunkPlant(DEFAULT, restore="all") as plant:
        assert plant.restored == set(NAMES)
        assert _settings(plant) == {k: v for d in RESTORED.values() for k, v in d.items()} | {
            k: v for k, v in SUITE.items() if not any(k in d for d in RESTORED.values())}
