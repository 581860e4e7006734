"""The analytic plants integrate each control interval to better than 1e-8 rad."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from unicycle_xval.dynamics import AnalyticModel
from unicycle_xval.engines.analytic import AnalyticPlant
from unicycle_xval.params import DEFAULT
from unicycle_xval.scenarios import SCENARIOS


@pytest.mark.parametrize("kind", ["paper", "lagrange"])
@pytest.mark.parametrize("scenario", ["fig7-open-loop", "fig8-closed-loop-motor", "fig14-clamped-30deg"])
def test_rk4_matches_a_much_tighter_solution(run, kind, scenario):
    """Replay the run's own piecewise-constant torques through DOP853 at rtol 1e-12 over the first second."""
    traj = run(kind, scenario)
    sc = SCENARIOS[scenario]
    model = AnalyticModel(DEFAULT.plant, kind)
    h = DEFAULT.controller.dt
    y = sc.initial_state.copy()
    worst = 0.0
    for k in range(1000):
        sol = solve_ivp(lambda t, s: model.derivative(s, traj.tau[k], actuation=sc.actuation, clamped=sc.clamped),
                        (0.0, h), y, method="DOP853", rtol=1e-12, atol=1e-14)
        y = sol.y[:, -1]
        worst = max(worst, float(np.max(np.abs(y[:2] - traj.state[k + 1, :2]))))
    assert worst < 1e-8, f"max angle error {worst:.2e} rad"


def test_clamped_plant_keeps_the_wheel_still(run):
    traj = run("lagrange", "fig10-open-loop-clamped")
    assert np.all(traj.theta == 0.0) and np.all(traj.theta_dot == 0.0) and np.all(traj.x == 0.0)


def test_x_is_rw_theta_for_ideal_rolling(run):
    traj = run("lagrange", "fig8-closed-loop")
    np.testing.assert_array_equal(traj.x, DEFAULT.plant.rw * traj.theta)


def test_bad_options_are_rejected():
    with pytest.raises(ValueError, match="substeps"):
        AnalyticPlant(DEFAULT, substeps=0)
    plant = AnalyticPlant(DEFAULT)
    with pytest.raises(ValueError, match="actuation"):
        plant.reset(np.zeros(4), clamped=False, actuation="pedal")
