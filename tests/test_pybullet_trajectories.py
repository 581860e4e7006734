"""PyBullet trajectories: on the ground on every ideal-plant scenario, first-order convergence in the step, the
parameters in use, and the cylinder ablation (flagged, with slip named in its diagnosis). Its errors against
``lagrange`` are held to its measured figures by tests/test_conformance.py (one source)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from conftest import run_cached
from unicycle_xval.core.dynamics import AnalyticModel
from unicycle_xval.core.loop import simulate
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.scenarios import SCENARIOS, get_scenario
from unicycle_xval.core.simulators import make_plant

#: the scenarios of the ideal plant (the others vary the parameters: hub friction, IMU, a slipping tyre)
IDEAL = {name: sc for name, sc in SCENARIOS.items() if not sc.variant}
FREE = [name for name, sc in IDEAL.items() if not sc.clamped]
CLAMPED = [name for name, sc in IDEAL.items() if sc.clamped]


def _errors(traj, ref) -> tuple[float, float]:
    """(max |dphi| [deg], max |dx| [m])."""
    return math.degrees(np.max(np.abs(traj.phi - ref.phi))), float(np.max(np.abs(traj.x - ref.x)))


@pytest.mark.parametrize("scenario", list(IDEAL))
def test_stays_on_the_ground(scenario):
    traj = run_cached("pybullet", scenario)
    # The wheel neither sinks into the ground nor leaves it (the ground carries it from the first step on).
    assert np.max(traj.diagnostics["penetration_m"]) < 1e-9
    if not SCENARIOS[scenario].clamped:
        assert np.min(traj.diagnostics["normal_force_N"][1:]) > 50.0


def _refined(scenario: str, timestep: float):
    """The run at engine step ``timestep``; 0.1 ms is the shared default run."""
    if timestep == 1e-4:
        return run_cached("pybullet", scenario)
    with make_plant("pybullet", DEFAULT, timestep=timestep) as plant:
        return simulate(plant, get_scenario(scenario), DEFAULT)


@pytest.mark.parametrize("scenario", ["fig7-open-loop", "fig8-closed-loop-motor"])
def test_error_shrinks_at_first_order_in_the_step(scenario):
    """Halving Bullet's step (0.2 -> 0.1 -> 0.05 ms) halves the error against lagrange: semi-implicit Euler is
    first order, so the residual is integration error, not a modelling difference."""
    ref = run_cached("lagrange", scenario)
    errs = np.array([_errors(_refined(scenario, h), ref) for h in (2e-4, 1e-4, 5e-5)])  # rows: step, cols: phi, x
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all((orders > 0.85) & (orders < 1.15)), f"measured orders (phi, x) per halving: {orders.tolist()}"


def test_energy_is_kept_with_friction_and_control_off():
    """Open-loop fall with mu = 0: the rigid-body energy is kept to first order in the step. Measured at 0.1 ms:
    a slow numerical dissipation of 0.35 % of mf g rf over 5 s (it halves with the step) and a transient gain of
    at most 0.04 % during the fastest swing."""
    params = DEFAULT.replace(plant={"mu_phi": 0.0, "mu_theta": 0.0})
    model = AnalyticModel(params.plant, "lagrange")
    traj = run_cached("pybullet", "fig7-open-loop", params)
    scale = params.plant.mf * params.plant.g * params.plant.rf
    change = (np.array([model.energy(s) for s in traj.state]) - model.energy(traj.state[0])) / scale
    assert np.max(np.abs(change)) < 1e-2, f"energy drift {np.max(np.abs(change)):.3g} of mf g rf"
    assert np.max(change) < 1e-3, f"energy gained {np.max(change):.3g} of mf g rf"
    assert np.max(np.abs(traj.phi)) > 2.5  # it really fell through the bottom and swung


@pytest.mark.parametrize("scenario", ["small-angle-5deg", "fig13-clamped-15deg"])
def test_parameters_in_use_rebuild_the_model(scenario):
    """A non-Table-1 parameter set (every plant value and the control rate changed) is simulated as given."""
    from test_pybullet import CUSTOM

    from unicycle_xval.judge.compare import compare

    (r,) = compare([scenario], ["pybullet"], params=CUSTOM).results  # judged under the bar derived in the run
    traj, ref = r.trajectory, run_cached("lagrange", scenario, CUSTOM)
    assert len(traj) == 2 * SCENARIOS[scenario].duration_s * 1000 + 1  # sampled at 2 kHz, 5 engine steps each
    assert r.verdict == "agree", r.diagnosis
    # ...and it is a different plant: Table 1's run (1 kHz) differs from it, at the common instants, by far more
    # than the bar.
    table1 = run_cached("pybullet", scenario)
    dphi_table1 = math.degrees(np.max(np.abs(table1.phi - ref.phi[::2])))
    assert dphi_table1 > 10 * r.bars["max_abs_phi_err_deg"].bound


# --- the cylinder ablation ---------------------------------------------------------------------------------
@pytest.mark.parametrize("scenario", FREE)
def test_cylinder_contact_slips_and_misses_the_bar(scenario):
    """A wheel with Bullet's default (faceted hull) cylinder contact slips by millimetres to centimetres and
    misses the bar by degrees-scale errors on every free-wheel scenario."""
    traj, ref = run_cached("pybullet-cylinder", scenario), run_cached("lagrange", scenario)
    sphere = run_cached("pybullet", scenario)
    dphi, dx = _errors(traj, ref)
    own_phi, own_x = _errors(sphere, ref)  # the same engine and step with the sphere tyre: its integration error
    slip = float(np.max(np.abs(traj.diagnostics["slip_m"])))
    assert slip > 1e-3, f"slip {slip:.3g} m"  # millimetres: 1e10 x the sphere's ~1e-14 m
    assert dphi > 10 * own_phi and dx > 10 * own_x


@pytest.mark.parametrize("scenario", CLAMPED)
def test_cylinder_is_irrelevant_when_the_wheel_is_clamped(scenario):
    """The clamp holds the wheel off the ground, so the cylinder run is the sphere run."""
    assert run_cached("pybullet-cylinder", scenario).equals(run_cached("pybullet", scenario))


def test_an_exact_cylinder_rolls_like_the_sphere():
    """URDF_USE_IMPLICIT_CYLINDER replaces the faceted hull by Bullet's exact cylinder, and the artefact goes:
    the ablation measures the hull, not the idea of a cylinder."""
    sc = replace(get_scenario("fig8-closed-loop-motor"), duration_s=1.0)
    with make_plant("pybullet-cylinder", DEFAULT, implicit_cylinder=True) as plant:
        traj = simulate(plant, sc, DEFAULT)
    with make_plant("pybullet", DEFAULT) as plant:
        sphere = simulate(plant, sc, DEFAULT)
    assert np.max(np.abs(traj.diagnostics["slip_m"])) < 1e-9
    assert np.max(np.abs(traj.phi - sphere.phi)) < 1e-9
