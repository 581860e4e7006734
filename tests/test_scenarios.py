"""The paper's qualitative results, and the size of the paper-vs-lagrange discrepancy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicycle_xval.core.scenarios import SCENARIOS, get_scenario

ANALYTIC = ["paper", "lagrange"]


def test_the_scenarios_are_registered_by_name():
    assert list(SCENARIOS) == ["fig7-open-loop", "fig8-closed-loop", "fig8-closed-loop-motor",
                               "fig10-open-loop-clamped", "fig13-clamped-15deg", "fig14-clamped-30deg",
                               "small-angle-5deg",
                               "fig9-unpowered-hold", "fig9-unpowered-topple", "fig13-imu-300hz", "fig14-imu-delay",
                               "fig14-coulomb-cogging", "fig8-traction-limit"]
    assert get_scenario("fig13-clamped-15deg").phi0_rad == pytest.approx(math.radians(-15))
    with pytest.raises(KeyError, match="unknown scenario 'fig99'"):
        get_scenario("fig99")


def test_every_run_samples_both_ends(run):
    traj = run("lagrange", "small-angle-5deg")
    assert len(traj) == 5001 and traj.t[0] == 0.0 and traj.t[-1] == pytest.approx(5.0)


@pytest.mark.parametrize("kind", ANALYTIC)
@pytest.mark.parametrize("scenario", ["fig7-open-loop", "fig10-open-loop-clamped"])
def test_open_loop_falls_and_settles_hanging_down(run, kind, scenario):
    traj = run(kind, scenario)
    assert np.all(traj.u == 0.0)
    assert abs(math.degrees(traj.phi[-1]) - 180.0) < 3.0
    assert np.max(np.abs(traj.phi_dot[-500:])) < 0.2  # the swing has died down by 5 s


@pytest.mark.parametrize("kind", ANALYTIC)
@pytest.mark.parametrize("scenario", ["fig8-closed-loop", "fig8-closed-loop-motor", "small-angle-5deg",
                                      "fig13-clamped-15deg", "fig14-clamped-30deg"])
def test_closed_loop_returns_upright_with_little_overshoot(run, kind, scenario):
    traj = run(kind, scenario)
    phi0 = SCENARIOS[scenario].phi0_rad
    assert np.max(np.abs(np.degrees(traj.phi[traj.t >= 1.5]))) < 0.5
    overshoot = np.max(-np.sign(phi0) * traj.phi)  # excursion past upright, to the other side
    assert overshoot < 0.1 * abs(phi0)


@pytest.mark.parametrize("kind", ANALYTIC)
@pytest.mark.parametrize("scenario", ["fig8-closed-loop", "fig8-closed-loop-motor"])
def test_closed_loop_from_30_deg_starts_saturated(run, kind, scenario):
    traj = run(kind, scenario)
    assert traj.u[0] == -100.0 and traj.tau[0] == -30.0


# paper vs lagrange, max |dphi| over the run [deg], as measured with the engines directly (README).
PAPER_VS_LAGRANGE_DEG = {"fig7-open-loop": 57, "fig8-closed-loop": 3, "fig14-clamped-30deg": 2, "fig13-clamped-15deg": 0.2}


@pytest.mark.parametrize("scenario", list(PAPER_VS_LAGRANGE_DEG))
def test_paper_and_lagrange_differ_by_degrees_at_large_angles(run, scenario):
    diff = math.degrees(np.max(np.abs(run("paper", scenario).phi - run("lagrange", scenario).phi)))
    assert diff == pytest.approx(PAPER_VS_LAGRANGE_DEG[scenario], rel=0.15)


def test_paper_and_lagrange_agree_at_small_angles(run):
    diff = math.degrees(np.max(np.abs(run("paper", "small-angle-5deg").phi - run("lagrange", "small-angle-5deg").phi)))
    assert 1e-3 < diff < 0.01  # ~0.006 deg: the sin^2(phi) term is small, but not zero


def test_the_coulomb_cogging_variant_applies_to_a_hub_with_less_static_friction():
    """The variant sets the hub's kinetic friction to 10 % of full scale; on a unicycle whose own hub holds less
    statically (refused up front before: static below kinetic), its static friction is raised to match."""
    from unicycle_xval.core.params import DEFAULT
    from unicycle_xval.core.scenarios import SCENARIOS, inapplicable

    sc = SCENARIOS["fig14-coulomb-cogging"]
    weak = DEFAULT.replace(plant={"hub_coulomb_Nm": 1.0, "hub_static_Nm": 1.5})
    assert inapplicable(sc, weak) is None
    p = sc.params_for(weak).plant
    assert p.hub_coulomb_Nm == p.hub_static == 0.1 * DEFAULT.controller.tau_full_scale
    strong = DEFAULT.replace(plant={"hub_coulomb_Nm": 1.0, "hub_static_Nm": 8.0})
    assert sc.params_for(strong).plant.hub_static == 8.0  # a stronger hub keeps its own
