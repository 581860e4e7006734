"""The Drake adapter (``drake``: coupler rolling; ``drake-contact``: point contact on a half-space): the tree Drake
holds, built from the parameters; every hidden default read back, and shown off where it is cheap; Drake's own
M, C, G, D against ``lagrange``; the closed loop's error, first order in the step; the contact's slip and sink
against physical bounds; the clamped rig; the signs of both actuations.

The generic contract (``tests/test_contract.py``) and the conformance matrix check both once they are registered.
Without pydrake these tests skip, except under CI on a platform where ``pyproject.toml`` declares drake: there a
missing engine is a failure (a skip would hide a broken install).
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import os
import platform
import sys

import numpy as np
import pytest

from unicycle_xval.core.dynamics import AnalyticModel
from unicycle_xval.core.loop import simulate
from unicycle_xval.core.params import DEFAULT, Params
from unicycle_xval.core.plant import DynamicsTerms
from unicycle_xval.core.scenarios import SCENARIOS
from unicycle_xval.core.simulators import SIMULATORS, SimulatorSpec, SimulatorUnavailable, make_plant

#: Where pyproject.toml declares drake, i.e. where Drake 1.51 publishes wheels: Linux x86_64; macOS arm64 from
#: Python 3.13.
DRAKE_DECLARED = ((sys.platform == "linux" and platform.machine() in ("x86_64", "AMD64"))
                  or (sys.platform == "darwin" and platform.machine() == "arm64" and sys.version_info >= (3, 13)))


def require(module: str, *, package: str, declared: bool):
    """``module`` imported; if it is missing, a skip that says why, except under CI (the environment variable CI
    set) where the package is a declared dependency of this platform: there, a failure."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if os.environ.get("CI") and declared:
            pytest.fail(f"{package} is a declared dependency on this platform but `import {module}` fails under CI "
                        f"({exc})", pytrace=False)
        where = "" if declared else " (and has no wheel for this platform)"
        pytest.skip(f"`import {module}` fails: {package} is not installed{where}; pip install {package}")


@pytest.fixture(scope="module")
def dk():
    """The adapter module, unicycle_xval.engines.drake (pydrake required)."""
    require("pydrake", package="drake", declared=DRAKE_DECLARED)
    return importlib.import_module("unicycle_xval.engines.drake")


#: A parameter set far from Table 1 in every plant value (mu_tyre too), at another control rate (2 SAP steps per
#: 0.5 ms interval).
CUSTOM = DEFAULT.replace(
    plant={"rw": 0.25, "rf": 0.35, "mw": 9.0, "mf": 20.0, "If": 0.6, "Iw": 0.25, "mu_phi": 2.0,
           "mu_theta": 0.3, "g": 9.0, "mu_tyre": 0.8},
    controller={"rate_hz": 2000.0},
)
PARAMS = {"table1": DEFAULT, "custom": CUSTOM}
VARIANTS = {"drake": False, "drake-contact": True}
#: SAP's friction regularisation, sigma (Castro et al. 2021; Drake's SapFrictionConeConstraint::Parameters): at
#: the edge of the friction cone the creep rate is about sigma x timestep x g.
SAP_SIGMA = 1e-3


@pytest.fixture(scope="module")
def plants(dk):
    built: dict = {}

    def get(variant: str, params: Params = DEFAULT, **options):
        key = (variant, params, tuple(sorted(options.items())))
        if key not in built:
            built[key] = dk.DrakePlant(params, contact=VARIANTS[variant], **options)
        return built[key]

    yield get
    for plant in built.values():
        plant.close()


@pytest.fixture(scope="module")
def reference():
    """The lagrange trajectory of a scenario (RK4, 4e-14 deg here), computed once."""
    cache: dict = {}

    def get(scenario, params: Params = DEFAULT):
        key = (scenario, params)
        if key not in cache:
            with make_plant("lagrange", params) as plant:
                cache[key] = simulate(plant, scenario, params)
        return cache[key]

    return get


def _short(name: str, seconds: float):
    return dataclasses.replace(SCENARIOS[name], duration_s=seconds)


def _max_dphi(a, b) -> float:
    return float(np.max(np.abs(a.phi - b.phi)))


def _states(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-math.pi, math.pi, (n, 2)), rng.uniform(-10, 10, (n, 2))])


# --- pydrake missing ----------------------------------------------------------------------------------------
def test_without_pydrake_the_module_raises_module_not_found_and_the_simulator_is_unavailable(monkeypatch):
    """The registry turns the adapter's ModuleNotFoundError into SimulatorUnavailable (runs without drake need
    not import it). Needs no drake: pydrake is hidden from the import system."""
    for name in [m for m in sys.modules if m == "pydrake" or m.startswith("pydrake.")] or ["pydrake"]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.delitem(sys.modules, "unicycle_xval.engines.drake", raising=False)
    with pytest.raises(ModuleNotFoundError, match=r"pip install drake"):
        importlib.import_module("unicycle_xval.engines.drake")
    spec = SimulatorSpec("drake", ".engines.drake:DrakePlant", "Drake")
    with pytest.raises(SimulatorUnavailable, match=r"simulator 'drake' is not available .*drake"):
        spec.load()


# --- hidden defaults ------------------------------------------------------------------------------------------
def test_drakes_own_defaults_are_the_ones_the_adapter_overrides(dk):
    """What Drake 1.51 does when nothing is said (the class docstring's table): a newer Drake that changes one of
    these fails here, and the adapter's explicit setting keeps the physics."""
    from pydrake.geometry import SceneGraphConfig
    from pydrake.multibody.plant import MultibodyPlantConfig

    c = MultibodyPlantConfig()
    assert (c.time_step, c.discrete_contact_approximation, c.contact_model, c.sap_near_rigid_threshold,
            c.use_sampled_output_ports, c.penetration_allowance, c.stiction_tolerance) == (
        1e-3, "lagged", "hydroelastic_with_fallback", 1.0, True, 1e-3, 1e-4)
    d = SceneGraphConfig().default_proximity_properties
    assert (d.point_stiffness, d.static_friction, d.dynamic_friction, d.relaxation_time) == (1e6, 0.5, 0.5, 0.1)
    # every field of MultibodyPlantConfig is stated by the adapter (the timestep is its option's)
    assert set(dk.PLANT_CONFIG) | {"time_step"} == {f.name for f in MultibodyPlantConfig.__fields__}


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_plant_runs_with_what_it_is_configured_with(plants, variant, dk):
    from pydrake.multibody.plant import ContactModel, DiscreteContactApproximation, DiscreteContactSolver

    plant = plants(variant)
    mbp = plant.plant
    assert mbp.time_step() == plant.timestep == dk.DEFAULT_TIMESTEP == 2.5e-4 and plant.substeps == 4
    assert mbp.get_discrete_contact_approximation() == DiscreteContactApproximation.kSap
    assert mbp.get_discrete_contact_solver() == DiscreteContactSolver.kSap
    assert mbp.get_contact_model() == ContactModel.kPoint
    assert mbp.get_sap_near_rigid_threshold() == 0.0
    assert not mbp.has_sampled_output_ports()  # the step is a plain periodic discrete update on [q; v]
    assert mbp.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == plant.timestep
    assert mbp.is_gravity_enabled(mbp.world_body().model_instance())
    np.testing.assert_array_equal(mbp.gravity_field().gravity_vector(), [0.0, 0.0, -DEFAULT.plant.g])
    assert mbp.get_adjacent_bodies_collision_filters()
    for key, value in dk.PLANT_CONFIG.items():
        assert getattr(plant.config, key) == value
    assert mbp.num_actuators() == 0  # no rotor (reflected) inertia anywhere
    assert mbp.num_constraints() == (0 if plant.contact else 1)
    assert mbp.num_collision_geometries() == (2 if plant.contact else 0)


@pytest.mark.parametrize("which", PARAMS)
@pytest.mark.parametrize("variant", VARIANTS)
def test_bodies_joints_and_damping_are_the_parameters(plants, variant, which):
    params = PARAMS[which]
    p = params.plant
    plant = plants(variant, params)
    mbp, ctx = plant.plant, plant.context
    assert plant.substeps == round(params.controller.dt / plant.timestep)
    frame, wheel = mbp.GetBodyByName("frame"), mbp.GetBodyByName("wheel")
    assert frame.default_mass() == p.mf and wheel.default_mass() == p.mw
    np.testing.assert_array_equal(frame.default_com(), [0.0, 0.0, p.rf])
    np.testing.assert_array_equal(wheel.default_com(), [0.0, 0.0, 0.0])
    # inertia about y at the body's own centre of mass (the frame's body frame is at the axle: shift back)
    i_frame = frame.default_rotational_inertia().CopyToFullMatrix3()[1, 1] - p.mf * p.rf**2
    assert i_frame == pytest.approx(p.If, rel=1e-14)
    assert wheel.default_rotational_inertia().CopyToFullMatrix3()[1, 1] == p.Iw
    for carriage in ("carriage", "carriage_x") if plant.contact else ("carriage",):
        assert mbp.GetBodyByName(carriage).default_mass() == 0.0
    np.testing.assert_array_equal(mbp.GetFrameByName("axle_rest").GetFixedPoseInBodyFrame().translation(),
                                  [0.0, 0.0, p.rw])
    damping = {"slide_x": 0.0, "slide_z": 0.0, "pitch": p.mu_phi, "wheel_absolute": p.mu_theta}
    for name, joint in plant.joints.items():
        assert joint.default_damping_vector()[0] == joint.GetDampingVector(ctx)[0] == damping[name]
        for limits in (joint.position_lower_limits(), joint.velocity_lower_limits(),
                       joint.acceleration_lower_limits()):
            assert limits[0] == -math.inf
        for limits in (joint.position_upper_limits(), joint.velocity_upper_limits(),
                       joint.acceleration_upper_limits()):
            assert limits[0] == math.inf
    np.testing.assert_array_equal(mbp.GetJointByName("pitch").revolute_axis(), [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(mbp.GetJointByName("wheel_absolute").revolute_axis(), [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(mbp.GetJointByName("slide_x").translation_axis(), [1.0, 0.0, 0.0])
    # the wheel's joint hangs off the carriage (absolute theta), not off the frame
    assert mbp.GetJointByName("wheel_absolute").parent_body().name() == "carriage"


@pytest.mark.parametrize("which", PARAMS)
def test_the_contact_geometry_and_its_properties_are_read_back(plants, which, dk):
    from pydrake.geometry import Sphere

    params = PARAMS[which]
    p = params.plant
    plant = plants("drake-contact", params)
    inspector = plant.scene_graph.model_inspector()
    shape = inspector.GetShape(plant.geometry["tyre"])
    assert isinstance(shape, Sphere) and shape.radius() == p.rw
    for name in ("tyre", "ground"):
        props = plant.proximity_properties(name)
        assert props["material/point_contact_stiffness"] == dk.DEFAULT_CONTACT_STIFFNESS == 1e10
        assert props["material/relaxation_time"] == dk.DEFAULT_RELAXATION_TIME == 0.1
        assert props["material/coulomb_friction"] == (p.mu_tyre, p.mu_tyre)  # from the parameters
    assert plant.k_series == 5e9
    assert plant.friction == p.mu_tyre
    other = plants("drake-contact", params, friction=0.6, contact_stiffness=2e9)
    assert other.proximity_properties("tyre")["material/coulomb_friction"] == (0.6, 0.6)
    assert other.proximity_properties("ground")["material/point_contact_stiffness"] == 2e9
    assert other.k_series == 1e9


def test_the_near_rigid_threshold_left_at_1_would_replace_the_stiffness(plants, dk, monkeypatch):
    """Drake's default threshold 1 swaps the stiff contact for SAP's near-rigid regularisation: standing at rest
    the tyre sinks on from the 4.3e-8 m of 1e10 N/m (12 um after 0.1 s; on fig8-closed-loop-motor up to 30 um, with
    0.21 mm of slip); with 0 it stays exactly at its static sink."""
    monkeypatch.setitem(dk.PLANT_CONFIG, "sap_near_rigid_threshold", 1.0)
    capped = dk.DrakePlant(DEFAULT, contact=True)
    assert capped.plant.get_sap_near_rigid_threshold() == 1.0
    ours = plants("drake-contact")
    sink = -ours._sink  # W / (k/2) = 4.3e-8 m
    for plant in (capped, ours):
        plant.reset(np.zeros(4), clamped=False, actuation="paper")
        for _ in range(100):
            plant.advance(0.0)
    assert capped.observe().diagnostics["penetration_m"] > 100 * sink
    assert ours.observe().diagnostics["penetration_m"] == pytest.approx(sink, rel=1e-12)


@pytest.mark.parametrize("variant, key, value", [("drake-contact", "penetration_allowance", 1e-5),
                                                ("drake-contact", "stiction_tolerance", 1e-2),
                                                ("drake", "sap_near_rigid_threshold", 1.0)])
def test_settings_that_do_not_reach_this_plant_change_nothing(plants, dk, monkeypatch, variant, key, value):
    """Stated, not used: the penetration allowance only sizes geometry given no stiffness (both have one), SAP
    ignores the stiction tolerance (TAMSI's), and the near-rigid threshold does not reach the coupler. Changing one
    leaves a run the same bit for bit."""
    sc = _short("fig8-closed-loop-motor", 0.2)
    ours = simulate(plants(variant), sc, DEFAULT)
    monkeypatch.setitem(dk.PLANT_CONFIG, key, value)
    other = dk.DrakePlant(DEFAULT, contact=VARIANTS[variant])
    assert getattr(other.config, key) == value
    assert simulate(other, sc, DEFAULT).equals(ours)


def test_bad_options_are_value_errors_naming_the_option(dk):
    for name, bad in (("contact", "yes"), ("contact_stiffness", -1.0), ("contact_stiffness", math.inf),
                      ("contact_relaxation_time", 0.0), ("friction", "1"), ("friction", 0.0)):
        with pytest.raises(ValueError, match=rf"^{name}: "):
            dk.DrakePlant(DEFAULT, **{name: bad})
    with pytest.raises(ValueError, match=r"^rolling: unknown option for the Drake simulator \(expected one of: "
                                         r"contact, timestep"):
        dk.DrakePlant(DEFAULT, rolling="coupler")


# --- Drake's equations --------------------------------------------------------------------------------------
@pytest.mark.parametrize("which", PARAMS)
@pytest.mark.parametrize("variant", VARIANTS)
def test_drakes_own_terms_are_lagrange_to_round_off(plants, variant, which):
    """CalcMassMatrix, CalcBiasTerm, -CalcGravityGeneralizedForces and the joint damping of
    CalcForceElementsContribution, projected onto (theta, phi), at random states: the consistent model to ~1e-15
    of each term's size (1e-12 asserted)."""
    params = PARAMS[which]
    plant = plants(variant, params)
    model = AnalyticModel(params.plant, "lagrange")
    for actuation in ("paper", "motor"):
        for state in _states(40, 11):
            got = plant.terms(state, actuation=actuation)
            q, qd = state[:2], state[2:]
            want = DynamicsTerms(model.mass_matrix(q), model.bias(q, qd), model.gravity(q), model.friction(qd),
                                 model.generalized_force(1.0, actuation))
            for name in DynamicsTerms._fields:
                a, b = getattr(got, name), getattr(want, name)
                scale = max(1.0, float(np.max(np.abs(b))))
                assert np.max(np.abs(a - b)) <= 1e-12 * scale, (name, state, a, b)


def test_terms_leave_a_run_in_progress_alone(plants):
    sc = _short("fig8-closed-loop", 0.05)
    plant = plants("drake-contact")
    plain = simulate(plant, sc, DEFAULT)
    plant.reset(sc.initial_state, clamped=False, actuation="paper")
    plant.advance(3.0)
    mid = plant.observe()
    plant.terms(np.array([1.0, 2.0, 3.0, 4.0]), actuation="motor")
    plant.advance(3.0)
    plant.reset(sc.initial_state, clamped=False, actuation="paper")
    plant.advance(3.0)
    assert np.array_equal(plant.observe().state, mid.state)
    assert simulate(plant, sc, DEFAULT).equals(plain)


def test_one_clamped_step_is_semi_implicit_euler_with_implicit_damping(plants):
    """On the clamped rig only the pitch moves, with no constraint: each SAP step is exactly
    (M + h mu_phi) v+ = M v + h (tau - G), q+ = q + h v+ (M = If + mf rf^2, G = -mf g rf sin(phi)), the scheme
    whose first-order error the closed-loop tests measure. Explicit damping would differ by ~h^2 mu_phi^2 / M^2."""
    p = DEFAULT.plant
    plant = plants("drake")
    m = p.If + p.mf * p.rf**2
    h = plant.timestep
    rng = np.random.default_rng(3)
    for _ in range(20):
        phi, rate, tau = rng.uniform(-3, 3), rng.uniform(-10, 10), rng.uniform(-30, 30)
        plant.reset([0.0, phi, 0.0, rate], clamped=True, actuation="paper")
        plant.advance(tau)
        for _ in range(plant.substeps):
            rate = (m * rate + h * (tau + p.mf * p.g * p.rf * math.sin(phi))) / (m + h * p.mu_phi)
            phi = phi + h * rate
        theta, got_phi, theta_dot, got_rate = plant.observe().state
        assert got_phi == pytest.approx(phi, rel=1e-13, abs=1e-14)
        assert got_rate == pytest.approx(rate, rel=1e-13, abs=1e-13)
        assert theta == theta_dot == 0.0


# --- the closed loop, against lagrange --------------------------------------------------------------------
@pytest.mark.parametrize("variant, scenario", [("drake", "fig8-closed-loop"), ("drake-contact",
                                                                              "fig8-closed-loop-motor")])
def test_the_error_is_first_order_integration_error(plants, reference, variant, scenario):
    """Against lagrange the error halves with the step (SAP is semi-implicit Euler), so it is the integrator's
    and not a model difference; at the default step it is within 3 x its own Richardson estimate (the tolerance
    file's rule, factor 3): 0.008 deg on fig8-closed-loop, 0.016 deg on the saturated motor."""
    sc = _short(scenario, 1.5)
    ref = reference(sc)
    h = plants(variant).timestep
    runs = {k: simulate(plants(variant, timestep=h * k) if k > 1 else plants(variant), sc, DEFAULT) for k in (1, 2, 4)}
    err = {k: _max_dphi(run, ref) for k, run in runs.items()}
    assert 1.9 < err[2] / err[1] < 2.1 and 1.9 < err[4] / err[2] < 2.1, err
    estimate = _max_dphi(runs[1], runs[2])  # Richardson, order 1: e_h ~ |y_h - y_2h| / (2^1 - 1)
    assert err[1] <= 3.0 * estimate
    assert err[1] == pytest.approx(estimate, rel=0.05)


def test_contact_rolling_is_the_ideal_rolling_to_a_small_part_of_the_error(plants, reference):
    """With a 1e10 N/m tyre and ground and no cap on the stiffness, the contact plant follows the coupler plant
    to ~5e-4 of their common (integration) error on the saturated motor, the most traction asked."""
    sc = _short("fig8-closed-loop-motor", 2.0)
    ideal, contact = simulate(plants("drake"), sc, DEFAULT), simulate(plants("drake-contact"), sc, DEFAULT)
    assert _max_dphi(contact, ideal) < 2e-3 * _max_dphi(ideal, reference(sc))


def test_the_coupler_holds_rolling_to_a_nanometre(plants):
    """The coupler is SAP's near-rigid holonomic constraint (its compliance is Drake's, not settable): the residual
    |x - rw theta| is reported, ~1e-10 m here (1.2e-9 m on the 5 s fig8-motor), and it is what x = rw theta is
    held to."""
    traj = simulate(plants("drake"), _short("fig8-closed-loop-motor", 1.0), DEFAULT)
    residual = traj.diagnostics["constraint_residual_m"]
    assert 0.0 < residual.max() < 1e-8
    np.testing.assert_allclose(traj.x, DEFAULT.plant.rw * traj.theta, rtol=0, atol=1e-8)


# --- contact: slip and sink ---------------------------------------------------------------------------------
def test_the_static_sink_is_where_the_tyre_carries_the_weight(plants):
    """Every free run starts with the tyre sunk W / (k/2) (series stiffness of tyre and ground): standing upright
    at rest that is an equilibrium to the last bit, where a tyre set down at zero depth would settle over the
    contact's 0.2 s relaxation time."""
    for params in PARAMS.values():
        p = params.plant
        plant = plants("drake-contact", params)
        plant.reset(np.zeros(4), clamped=False, actuation="paper")
        depth = (p.mf + p.mw) * p.g / plant.k_series
        assert plant.observe().diagnostics["penetration_m"] == pytest.approx(depth, rel=1e-15)
        assert plant.observe().diagnostics["normal_force_N"] == pytest.approx((p.mf + p.mw) * p.g, rel=1e-6)
        for _ in range(100):
            plant.advance(0.0)
        obs = plant.observe()
        assert obs.diagnostics["penetration_m"] == pytest.approx(depth, rel=1e-12)
        assert np.array_equal(obs.state, np.zeros(4)) and obs.x == 0.0


def _ground_load(state: np.ndarray, tau: float, actuation: str, p) -> tuple[float, float]:
    """(horizontal, vertical) force the ground must supply for the lagrange model to roll at ``state``."""
    th_dd, ph_dd = AnalyticModel(p).accelerations(state[:2], state[2:], tau, actuation=actuation)
    ph, pd = state[1], state[3]
    fx = (p.mw + p.mf) * p.rw * th_dd + p.mf * p.rf * (math.cos(ph) * ph_dd - math.sin(ph) * pd**2)
    fz = (p.mw + p.mf) * p.g - p.mf * p.rf * (math.sin(ph) * ph_dd + math.cos(ph) * pd**2)
    return fx, fz


def test_contact_slip_and_penetration_are_within_their_physical_bounds(plants, reference):
    """fig8-closed-loop-motor (the saturated motor asks the most traction, 0.47), 2 s:

    - the normal force and the traction ratio are the ones the rigid lagrange model needs along its own run;
    - the tyre never lifts, and its sink stays between the least and the largest load divided by the stiffness
      (point contact: a spring, with the relaxation time's damper smoothing the load);
    - the slip |x - rw theta| is bounded by its two physical sources: the contact point Drake places halfway into
      the overlap (rolling radius rw - depth/2: depth/2 x theta) and SAP's regularised stiction, which creeps at
      most sigma x h x g at the edge of the friction cone (sigma = 1e-3): 0.5 um measured, bound 5 um.
    """
    p = DEFAULT.plant
    sc = _short("fig8-closed-loop-motor", 2.0)
    plant = plants("drake-contact")
    traj, ref = simulate(plant, sc, DEFAULT), reference(sc)
    d = traj.diagnostics
    loads = np.array([_ground_load(s, tau, "motor", p) for s, tau in zip(ref.state, ref.tau)])
    fn_ref, ratio_ref = loads[:, 1], np.abs(loads[:, 0] / loads[:, 1])
    assert np.max(d["traction_ratio"]) == pytest.approx(np.max(ratio_ref), rel=0.01)
    assert np.max(d["traction_ratio"]) < plant.friction  # rolls: inside the friction cone
    assert d["normal_force_N"][1:].min() == pytest.approx(fn_ref.min(), rel=0.01)
    assert d["normal_force_N"].max() == pytest.approx(fn_ref.max(), rel=0.01)
    pen = d["penetration_m"]
    assert pen.min() > 0.0
    assert fn_ref.min() / plant.k_series * 0.99 < pen.min() and pen.max() < fn_ref.max() / plant.k_series * 1.01
    slip = np.abs(d["slip_m"])
    bound = pen.max() / 2 * np.max(np.abs(traj.theta)) + SAP_SIGMA * plant.timestep * p.g * sc.duration_s
    assert 0.0 < slip.max() < bound
    assert slip.max() < 2.5e-5 * p.rw  # 5 um: the tolerance file's slip bar is 6e-5 rw


# --- the clamped rig -----------------------------------------------------------------------------------------
def test_the_clamped_rig_is_exact_and_the_same_with_or_without_the_floor(plants, reference):
    """Locked joints (and the coupler off) leave the wheel and the axle exactly still under the motor's reaction,
    and only the pitch moves: the two variants give the same run bit for bit (the tyre is kept off the floor by a
    collision filter in the context, so no contact is solved); unclamped, the contact is back."""
    sc = _short("fig14-clamped-30deg", 1.0)
    runs = {v: simulate(plants(v), dataclasses.replace(sc, actuation="motor"), DEFAULT) for v in VARIANTS}
    for traj in runs.values():
        assert np.all(traj.theta == 0.0) and np.all(traj.theta_dot == 0.0) and np.all(traj.x == 0.0)
        assert np.ptp(traj.phi) > 0.3
    assert np.array_equal(runs["drake"].state, runs["drake-contact"].state)
    d = runs["drake-contact"].diagnostics
    assert all(np.all(d[k] == 0.0) for k in ("slip_m", "penetration_m", "normal_force_N", "traction_ratio"))
    assert _max_dphi(runs["drake"], reference(sc)) < math.radians(0.01)
    contact = plants("drake-contact")
    contact.reset([0.0, 0.3, 0.0, 0.0], clamped=False, actuation="paper")
    contact.advance(0.0)
    assert contact.observe().diagnostics["normal_force_N"] > 100.0


# --- actuation -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("actuation", ["paper", "motor"])
def test_both_actuations_push_as_lagrange_says(plants, variant, actuation):
    """From rest upright, +5 N m for one interval: the frame tilts forwards and the wheel turns backwards under
    either actuation, at lagrange's accelerations (to the step's first-order error); ``paper`` puts nothing on the
    wheel, ``motor`` -tau; on the clamped rig nothing reaches the wheel."""
    p = DEFAULT.plant
    plant = plants(variant)
    plant.reset(np.zeros(4), clamped=False, actuation=actuation)
    plant.advance(5.0)
    wheel, pitch = plant._iv["wheel_absolute"], plant._iv["pitch"]
    assert plant._Q[pitch] == 5.0 and plant._Q[wheel] == (-5.0 if actuation == "motor" else 0.0)
    _, phi, theta_dot, phi_dot = plant.observe().state
    want = AnalyticModel(p).accelerations(np.zeros(2), np.zeros(2), 5.0, actuation=actuation)
    assert phi > 0.0 and phi_dot > 0.0 and theta_dot < 0.0 and want[0] < 0.0
    np.testing.assert_allclose(np.array([theta_dot, phi_dot]) / DEFAULT.controller.dt, want, rtol=1e-2)
    plant.reset(np.zeros(4), clamped=True, actuation=actuation)
    plant.advance(5.0)
    assert plant._Q[wheel] == 0.0


# --- the registry ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name, contact", [("drake", False), ("drake-contact", True)])
def test_the_registry_rows_build_the_plant(dk, name, contact):
    assert name in SIMULATORS, f"{name} is not registered in unicycle_xval.core.simulators"
    spec = SIMULATORS[name]
    assert spec.order == 1 and "rigid-body" in spec.tags and "consistent" in spec.tags
    assert ("contact" in spec.tags) == contact and ("ideal-rolling" in spec.tags) == (not contact)
    with make_plant(name, DEFAULT) as plant:
        assert isinstance(plant, dk.DrakePlant) and plant.contact == contact and plant.name == name
        assert plant.diagnostic_names == (("slip_m", "penetration_m", "normal_force_N", "traction_ratio")
                                          if contact else ("constraint_residual_m",))
