"""The analytic plants integrate each control interval to better than 1e-8 rad."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from unicycle_xval.core.dynamics import AnalyticModel
from unicycle_xval.engines.analytic import AnalyticPlant
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.scenarios import SCENARIOS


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
    with pytest.raises(ValueError, match="timestep"):
        AnalyticPlant(DEFAULT, timestep=0.0)
    with pytest.raises(ValueError, match="timestep: 0.0003 s does not divide the control interval"):
        AnalyticPlant(DEFAULT, timestep=3e-4)
    plant = AnalyticPlant(DEFAULT)
    with pytest.raises(ValueError, match="actuation"):
        plant.reset(np.zeros(4), clamped=False, actuation="pedal")


def test_the_sub_step_follows_the_plants_time_scale():
    from unicycle_xval.engines.analytic import auto_substeps
    from unicycle_xval.core.loop import simulate

    assert auto_substeps(DEFAULT, "paper") == auto_substeps(DEFAULT, "lagrange") == 2
    # A point-like frame on a long arm, frictionless: the paper model's M22 falls to If near 90 deg and the frame
    # whips round ~100x faster than Table 1's. Two sub-steps are then 7e-7 rad off; the automatic choice is not.
    fast = DEFAULT.replace(plant={"If": 4e-3, "mf": 1.0, "rf": 1.0, "g": 1.0, "rw": 0.5, "mw": 1.0, "Iw": 0.25,
                                  "mu_phi": 0.0, "mu_theta": 0.0})
    n = auto_substeps(fast, "paper")
    assert n > 50
    sc = dataclasses.replace(SCENARIOS["fig7-open-loop"], phi0_rad=1.0, duration_s=1.0)
    tight = simulate(AnalyticPlant(fast, kind="paper", timestep=DEFAULT.controller.dt / (8 * n)), sc, fast)
    two = AnalyticPlant(fast, kind="paper", timestep=DEFAULT.controller.dt / 2)
    for plant, bound in ((AnalyticPlant(fast, kind="paper"), 1e-8), (two, None)):
        err = np.max(np.abs(simulate(plant, sc, fast).state[:, :2] - tight.state[:, :2]))
        assert err < 1e-8 if bound else err > 1e-7


def test_a_plant_too_fast_for_the_reference_is_refused_up_front():
    from unicycle_xval.engines.analytic import MAX_SUBSTEPS

    whip = DEFAULT.replace(plant={"If": 1e-3, "mf": 150.0, "rf": 1.5, "g": 20.0})
    with pytest.raises(ValueError, match=rf"fastest time scale, .* more than the {MAX_SUBSTEPS}"):
        AnalyticPlant(whip, kind="paper")


