"""Drake's hidden defaults (``DrakePlant.HIDDEN_DEFAULTS``, the option ``restore``): restoring one changes that
setting, and only it, to the installed pydrake's own value, read back from the plant or the SceneGraph context
(the proximity properties in force), and shown where it costs little; nothing restored is the suite's setup
exactly; ``"all"`` (``--profile defaults``) builds and runs. Without pydrake these tests skip (a failure under CI
where pyproject.toml declares drake), as tests/test_drake.py."""

from __future__ import annotations

import dataclasses
import importlib

import numpy as np
import pytest

from test_drake import DRAKE_DECLARED, require
from unicycle_xval.core.loop import simulate
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.scenarios import SCENARIOS


@pytest.fixture(scope="module")
def dk():
    require("pydrake", package="drake", declared=DRAKE_DECLARED)
    return importlib.import_module("unicycle_xval.engines.drake")


def _short(name: str, seconds: float):
    return dataclasses.replace(SCENARIOS[name], duration_s=seconds)


def settings(plant) -> dict[str, object]:
    """Each hidden default's setting as the plant (and, on the floor, the SceneGraph context) holds it."""
    mbp = plant.plant
    out = {"timestep": mbp.time_step(),
           "discrete-contact-approximation": mbp.get_discrete_contact_approximation().name,
           "contact-model": mbp.get_contact_model().name,
           "sap-near-rigid-threshold": mbp.get_sap_near_rigid_threshold(),
           "sampled-output-ports": mbp.has_sampled_output_ports()}
    if plant.contact:
        props = [plant.proximity_properties(n, in_force=True) for n in ("tyre", "ground")]
        out["point-contact-stiffness"] = tuple(p["material/point_contact_stiffness"] for p in props)
        out["default-friction"] = tuple(p["material/coulomb_friction"] for p in props)
    return out


ENGINE = {"timestep": 1e-3, "discrete-contact-approximation": "kLagged",
          "contact-model": "kHydroelasticWithFallback", "sap-near-rigid-threshold": 1.0,
          "sampled-output-ports": True, "point-contact-stiffness": (1e6, 1e6),
          "default-friction": ((0.5, 0.5), (0.5, 0.5))}
SUITE = {"timestep": 2.5e-4, "discrete-contact-approximation": "kSap", "contact-model": "kPoint",
         "sap-near-rigid-threshold": 0.0, "sampled-output-ports": False, "point-contact-stiffness": (1e10, 1e10),
         "default-friction": ((1.0, 1.0), (1.0, 1.0))}


def test_the_list_is_the_readbacks(dk):
    assert [d.name for d in dk.DrakePlant.HIDDEN_DEFAULTS] == list(ENGINE) == list(SUITE)


def test_the_engine_values_are_drakes_own(dk):
    from pydrake.geometry import SceneGraphConfig
    from pydrake.multibody.plant import MultibodyPlantConfig

    c, d = MultibodyPlantConfig(), SceneGraphConfig().default_proximity_properties
    assert (c.time_step, c.discrete_contact_approximation, c.contact_model, c.sap_near_rigid_threshold,
            c.use_sampled_output_ports) == (1e-3, "lagged", "hydroelastic_with_fallback", 1.0, True)
    assert (d.point_stiffness, d.static_friction, d.dynamic_friction) == (1e6, 0.5, 0.5)


@pytest.mark.parametrize("contact", [False, True], ids=["drake", "drake-contact"])
def test_nothing_restored_is_the_suites_setup(dk, contact):
    plant, empty = dk.DrakePlant(DEFAULT, contact=contact), dk.DrakePlant(DEFAULT, contact=contact, restore=())
    got = settings(plant)
    assert got == {k: v for k, v in SUITE.items() if k in got} == settings(empty)
    assert plant.timestep == 2.5e-4 and plant.substeps == 4 and not plant._sampled
    if contact:  # the registered properties: the suite's own, nothing left to SceneGraph's defaults
        assert plant.proximity_properties("tyre")["material/point_contact_stiffness"] == 1e10
        assert plant.k_series == 5e9


@pytest.mark.parametrize("name", list(ENGINE))
def test_restoring_one_default_changes_that_setting_alone(dk, name):
    suite = settings(dk.DrakePlant(DEFAULT, contact=True))
    plant = dk.DrakePlant(DEFAULT, contact=True, restore=(name,))
    assert plant.restored == {name}
    got = settings(plant)
    assert got[name] == ENGINE[name] != suite[name]
    assert got == {**suite, name: ENGINE[name]}


@pytest.mark.parametrize("name, option", [("timestep", {"timestep": 1e-4}),
                                          ("point-contact-stiffness", {"contact_stiffness": 1e8}),
                                          ("default-friction", {"friction": 0.9})])
def test_a_restored_default_wins_over_the_option(dk, name, option):
    plant = dk.DrakePlant(DEFAULT, contact=True, restore=(name,), **option)
    assert settings(plant)[name] == ENGINE[name]


def test_the_restored_step_is_the_largest_that_fits_the_control_interval(dk):
    plant = dk.DrakePlant(DEFAULT, restore="timestep")
    assert plant.timestep == 1e-3 and plant.substeps == 1
    slow = DEFAULT.replace(controller={"rate_hz": 250.0})  # 4 ms: Drake's 1 ms fits four times
    assert dk.DrakePlant(slow, restore="timestep").substeps == 4
    fast = DEFAULT.replace(controller={"rate_hz": 2000.0})  # 0.5 ms
    assert dk.DrakePlant(fast, restore="timestep").timestep == 5e-4


def test_the_default_stiffness_sinks_the_tyre_as_1e6_does(dk):
    """Left to SceneGraph's default, 1e6 N/m on each (5e5 in series): the static sink is W / 5e5 = 0.43 mm, and
    standing at rest the tyre stays there (a measured effect: the stiffness in force is the default's)."""
    plant = dk.DrakePlant(DEFAULT, contact=True, restore=("point-contact-stiffness",))
    assert "material/point_contact_stiffness" not in plant.proximity_properties("tyre")
    p = DEFAULT.plant
    assert plant.k_series == 5e5 and plant._sink == pytest.approx(-(p.mf + p.mw) * p.g / 5e5, rel=1e-15)
    plant.reset(np.zeros(4), clamped=False, actuation="paper")
    for _ in range(100):
        plant.advance(0.0)
    assert plant.observe().diagnostics["penetration_m"] == pytest.approx(-plant._sink, rel=1e-6)


def test_the_default_friction_caps_the_traction_at_one_half(dk):
    """SceneGraph's 0.5 in force: driven by the motor with 35 N m (traction 0.50 needed) for 3 ms, the wheel slips
    with |F_t| / F_n at 0.5, where the suite's mu_tyre = 1 holds it."""
    ratios = {}
    for restore in ((), ("default-friction",)):
        plant = dk.DrakePlant(DEFAULT, contact=True, restore=restore)
        plant.reset(np.zeros(4), clamped=False, actuation="motor")
        for _ in range(3):
            plant.advance(-35.0)
        ratios[restore] = plant.observe().diagnostics
    slipping, held = ratios[("default-friction",)], ratios[()]
    assert slipping["traction_ratio"] == pytest.approx(0.5, abs=1e-6) and held["traction_ratio"] > 0.5
    assert abs(slipping["slip_m"]) > 100 * abs(held["slip_m"])


@pytest.mark.parametrize("name", ["contact-model", "sampled-output-ports"])
def test_defaults_that_change_nothing_here_leave_the_run_bit_for_bit(dk, name):
    """The geometry has no hydroelastic compliance, so hydroelastic_with_fallback falls back to point contact;
    sampled output ports change when the outputs are computed, not the step (stepped here by Drake's forced
    unrestricted update): the same run, diagnostics included, after a reset too."""
    sc = _short("fig8-closed-loop-motor", 0.2)
    ours = simulate(dk.DrakePlant(DEFAULT, contact=True), sc, DEFAULT)
    plant = dk.DrakePlant(DEFAULT, contact=True, restore=(name,))
    assert simulate(plant, sc, DEFAULT).equals(ours)
    assert simulate(plant, sc, DEFAULT).equals(ours)


def test_the_lagged_approximation_and_the_near_rigid_threshold_change_the_contact(dk):
    """Measured on a short run: each moves the contact run (not the coupler's, which has no contact)."""
    sc = _short("fig8-closed-loop-motor", 0.2)
    for contact in (False, True):
        ours = simulate(dk.DrakePlant(DEFAULT, contact=contact), sc, DEFAULT)
        for name in ("discrete-contact-approximation", "sap-near-rigid-threshold"):
            other = simulate(dk.DrakePlant(DEFAULT, contact=contact, restore=(name,)), sc, DEFAULT)
            assert other.equals(ours) != contact, (contact, name)


@pytest.mark.parametrize("contact", [False, True], ids=["drake", "drake-contact"])
def test_all_restored_builds_and_runs_fig8_for_a_second(dk, contact):
    plant = dk.DrakePlant(DEFAULT, contact=contact, restore="all")
    got = settings(plant)
    assert got == {k: v for k, v in ENGINE.items() if k in got}
    traj = simulate(plant, _short("fig8-closed-loop", 1.0), DEFAULT)
    assert len(traj.t) == 1001 and np.all(np.isfinite(traj.state))
    assert abs(traj.phi[-1]) < 0.1 * abs(traj.phi[0])


def test_the_error_estimate_twin_keeps_the_defaults_and_halves_a_restored_step(dk):
    plant = dk.DrakePlant(DEFAULT, contact=True, restore="all")
    options, ratio = plant.estimate_options()
    assert ratio == 0.5 and options["restored_timestep_scale"] == 0.5
    twin = dk.DrakePlant(DEFAULT, restore=tuple(sorted(plant.restored)), **options)
    assert twin.timestep == 5e-4 and twin.substeps == 2
    assert {k: v for k, v in settings(twin).items() if k != "timestep"} == {
        k: v for k, v in ENGINE.items() if k in settings(twin) and k != "timestep"}


def test_the_hub_runs_with_sampled_output_ports(dk):
    """The hub's stick test evaluates trial steps: with sampled ports in a scratch context, the same run."""
    sc = _short("fig14-coulomb-cogging", 0.3)
    params = sc.params_for(DEFAULT)
    ours = simulate(dk.DrakePlant(params, contact=True), sc, params)
    assert simulate(dk.DrakePlant(params, contact=True, restore="sampled-output-ports"), sc, params).equals(ours)
