"""``pymunk`` on whole runs: on the ground and hinged on every ideal-plant scenario, other parameters, convergence,
the CLI. Its errors against ``lagrange`` are held to its measured figures by tests/test_conformance.py (one source)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from unicycle_xval.engines.pymunk import PymunkPlant
from unicycle_xval.core.loop import simulate
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.scenarios import SCENARIOS, Scenario
from unicycle_xval.core.simulators import make_plant

REPO = Path(__file__).resolve().parents[1]
#: the scenarios of the ideal plant (the others vary the parameters: hub friction, IMU, a slipping tyre)
IDEAL = [n for n, s in SCENARIOS.items() if not s.variant]


@pytest.mark.parametrize("scenario", IDEAL)
def test_stays_on_the_ground_with_the_hinge_closed(run, scenario):
    sim = run("pymunk", scenario)
    # The wheel stays on the ground (never sunk beyond the slop, never lifted) and the hinge stays closed.
    assert np.all(np.abs(sim.diagnostics["penetration_m"] - (0.0 if SCENARIOS[scenario].clamped else 1e-5)) < 1e-7)
    assert float(np.max(sim.diagnostics["hinge_gap_m"])) < 2e-5


@pytest.mark.parametrize("scenario", [n for n, s in SCENARIOS.items() if s.clamped])
def test_clamped_runs_keep_the_wheel_still(run, scenario):
    sim = run("pymunk", scenario)
    assert np.all(sim.theta == 0.0) and np.all(sim.theta_dot == 0.0) and np.all(sim.x == 0.0)


def test_agrees_with_lagrange_not_with_the_published_model(run):
    """The rigid bodies carry the frame's full kinetic energy: the published M22 is off by ~57 deg in fig7."""
    sim, paper = run("pymunk", "fig7-open-loop"), run("paper", "fig7-open-loop")
    assert math.degrees(float(np.max(np.abs(sim.phi - paper.phi)))) > 10.0


def test_agrees_with_lagrange_under_other_parameters():
    """Every plant value and the control rate moved off the defaults; motor actuation, 2 s; judged as a comparison
    judges it, under the bar derived in the run from both sides' own step-refinement estimates."""
    from unicycle_xval.judge.compare import compare

    params = DEFAULT.replace(plant={"rw": 0.25, "rf": 0.35, "mw": 8.0, "mf": 20.0, "If": 0.5, "Iw": 0.2,
                                    "mu_phi": 2.0, "mu_theta": 0.05, "g": 9.7},
                             controller={"rate_hz": 500.0, "Kp": 1000.0})
    scenario = Scenario("other-params", "", math.radians(20), control=True, clamped=False, actuation="motor",
                        duration_s=2.0)
    (r,) = compare([scenario], ["pymunk"], params=params).results
    assert r.verdict == "agree", r.diagnosis
    assert float(np.max(np.abs(r.trajectory.x))) > 0.05  # it did roll


@pytest.mark.parametrize("scenario", ["fig7-open-loop", "fig10-open-loop-clamped", "fig8-closed-loop-motor"])
def test_error_shrinks_at_first_order_with_the_substep(scenario):
    """Semi-implicit Euler: halving the substep halves the error against ``lagrange`` (first 1.5 s of the run)."""
    short = dataclasses.replace(SCENARIOS[scenario], duration_s=1.5)
    ref = simulate(make_plant("lagrange", DEFAULT), short, DEFAULT)
    errors = []
    for substep in (2e-4, 1e-4, 5e-5):
        sim = simulate(PymunkPlant(DEFAULT, timestep=substep), short, DEFAULT)
        errors.append(float(np.max(np.abs(sim.phi - ref.phi))))
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert all(0.85 <= q <= 1.15 for q in orders), f"errors {errors} rad, orders {orders}"
