"""The Pymunk build: names, axes, read-back of what Pymunk really uses, hidden defaults, options, accelerations.

Trajectories, convergence and the command line are in ``test_pymunk_trajectories.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

from unicycle_xval.core.dynamics import AnalyticModel
from unicycle_xval.engines.pymunk import PymunkPlant, from_pymunk, to_pymunk
from unicycle_xval.core.loop import simulate
from unicycle_xval.core.params import DEFAULT, Params, load_params
from unicycle_xval.core.scenarios import Scenario
from unicycle_xval.core.simulators import make_plant

#: a parameter file with every plant value and the control rate moved off Table 1 / Table 3
NON_DEFAULT_TOML = """\
[plant]
rw = 0.25
rf = 0.35
mw = 8.0
mf = 20.0
If = 0.5
Iw = 0.2
mu_phi = 2.0
mu_theta = 0.05
g = 9.7
[controller]
rate_hz = 500.0
"""


@pytest.fixture(scope="module")
def non_default(tmp_path_factory) -> Params:
    path = tmp_path_factory.mktemp("params") / "non_default.toml"
    path.write_text(NON_DEFAULT_TOML, encoding="utf-8")
    return load_params(path)


def _params(which: str, non_default: Params) -> Params:
    return DEFAULT if which == "defaults" else non_default


def _rest(phi: float) -> np.ndarray:
    return np.array([0.0, phi, 0.0, 0.0])


# --- names and registry ------------------------------------------------------------------------------------------
def test_registry_builds_the_plant_with_the_shared_names():
    plant = make_plant("pymunk", DEFAULT)
    assert isinstance(plant, PymunkPlant) and plant.name == "pymunk"
    assert set(plant.bodies) == {"frame", "wheel"}  # models/README.md "Names"
    assert set(plant.constraints) == {"wheel_hinge"}
    assert set(plant.shapes) == {"wheel", "ground"}
    hinge = plant.constraints["wheel_hinge"]
    assert (hinge.a, hinge.b) == (plant.bodies["frame"], plant.bodies["wheel"])
    obs = plant.observe()
    assert tuple(obs.diagnostics) == plant.diagnostic_names and "slip_m" in obs.diagnostics


# --- axes --------------------------------------------------------------------------------------------------------
def test_axis_mapping_flips_the_sense_of_rotation_and_round_trips():
    assert to_pymunk(0.25) == -0.25 and from_pymunk(-0.25) == 0.25
    for v in (0.0, 1.5, -3.0):
        assert from_pymunk(to_pymunk(v)) == v


def test_positive_phi_puts_the_frame_centre_of_mass_towards_plus_x():
    p = DEFAULT.plant
    plant = PymunkPlant(DEFAULT)
    plant.reset(_rest(0.4), clamped=False, actuation="paper")
    frame, wheel = plant.bodies["frame"], plant.bodies["wheel"]
    offset = frame.position - wheel.position  # Pymunk: x right, y up
    assert offset.x == pytest.approx(p.rf * math.sin(0.4), abs=1e-12) and offset.x > 0
    assert offset.y == pytest.approx(p.rf * math.cos(0.4), abs=1e-12)
    assert frame.angle == pytest.approx(-0.4)  # clockwise in Pymunk's view
    assert plant.observe().state[1] == pytest.approx(0.4)


def test_rolling_gives_x_equals_rw_theta():
    """The hub motor turns the wheel; the axle's Pymunk x follows rw theta, and x > 0 is a clockwise wheel."""
    p = DEFAULT.plant
    plant = PymunkPlant(DEFAULT)
    plant.reset(_rest(math.pi), clamped=False, actuation="motor")  # frame hanging: a stable pendulum
    for _ in range(300):
        plant.advance(-5.0)  # the wheel receives +5 N m: rolls towards +x
    obs = plant.observe()
    theta, x = obs.state[0], obs.x
    assert x > 0.02 and theta > 0 and plant.bodies["wheel"].angle < 0
    assert x == plant.bodies["wheel"].position.x
    assert abs(x - p.rw * theta) < 1e-9
    assert obs.state[2] * p.rw == pytest.approx(plant.bodies["wheel"].velocity.x, rel=1e-9)


# --- read-back: what Pymunk uses equals the parameters ------------------------------------------------------------
@pytest.mark.parametrize("which", ["defaults", "non-default file"])
def test_masses_moments_radii_and_gravity_read_back(which, non_default):
    params = _params(which, non_default)
    p = params.plant
    plant = PymunkPlant(params)
    plant.reset(_rest(0.3), clamped=False, actuation="paper")
    frame, wheel = plant.bodies["frame"], plant.bodies["wheel"]
    assert (frame.mass, frame.moment) == (p.mf, p.If)
    assert (wheel.mass, wheel.moment) == (p.mw, p.Iw)
    assert plant.shapes["wheel"].radius == p.rw
    assert tuple(plant.space.gravity) == (0.0, -p.g)
    # Each body sits at its own centre of mass; the frame's hinge point is rf below it, on the wheel's centre.
    assert tuple(frame.center_of_gravity) == (0.0, 0.0) and tuple(wheel.center_of_gravity) == (0.0, 0.0)
    hinge = plant.constraints["wheel_hinge"]
    assert tuple(hinge.anchor_a) == (0.0, -p.rf) and tuple(hinge.anchor_b) == (0.0, 0.0)
    assert (frame.position - wheel.position).length == pytest.approx(p.rf, rel=1e-14)
    # The tyre adds no mass of its own (else Pymunk would recompute the wheel's mass and moment from it).
    assert plant.shapes["wheel"].mass == 0.0 and plant.shapes["wheel"].density == 0.0
    assert plant.substeps * plant.timestep == pytest.approx(params.controller.dt, rel=1e-12)


def test_clamped_rig_pins_the_wheel():
    plant = PymunkPlant(DEFAULT)
    plant.reset(np.array([1.0, 0.5, 3.0, 1.0]), clamped=True, actuation="motor")
    wheel = plant.bodies["wheel"]
    assert wheel.body_type == pymunk.Body.KINEMATIC
    for _ in range(50):
        plant.advance(10.0)
    obs = plant.observe()
    assert obs.state[0] == 0.0 and obs.state[2] == 0.0 and obs.x == 0.0
    assert tuple(wheel.position) == (0.0, DEFAULT.plant.rw)
    assert obs.state[1] != 0.5  # the frame moves


# --- hidden defaults: each read back and shown to be off ----------------------------------------------------------
def test_no_velocity_damping_and_no_sleeping():
    plant = PymunkPlant(DEFAULT)
    assert plant.space.damping == 1.0
    assert plant.space.sleep_time_threshold == math.inf


def test_no_hidden_damping_energy_is_kept_with_friction_off(run_free_fall_without_friction):
    """Friction off, control off: a 0.1 %/s velocity damping would lose 0.3 J here; the step's own error is 0.04 J."""
    params, traj = run_free_fall_without_friction
    model = AnalyticModel(params.plant)
    energy = np.array([model.energy(s) for s in traj.state])
    scale = params.plant.mf * params.plant.g * params.plant.rf  # 44 J: the frame's fall from upright to level
    assert np.max(np.abs(energy - energy[0])) < 2e-3 * scale


@pytest.fixture(scope="module")
def run_free_fall_without_friction():
    params = DEFAULT.replace(plant={"mu_phi": 0.0, "mu_theta": 0.0})
    scenario = Scenario("fall-no-friction", "", math.radians(30), control=False, clamped=False)
    with PymunkPlant(params) as plant:
        return params, simulate(plant, scenario, params)


def test_viscous_friction_is_applied_on_the_absolute_rates():
    """Clamped, frame hanging at rest but spinning: phi_dot decays as exp(-mu_phi t / (If + mf rf^2))."""
    p = DEFAULT.plant
    plant = PymunkPlant(DEFAULT)
    plant.reset(np.array([0.0, math.pi, 0.0, 2.0]), clamped=True, actuation="paper")
    frame = plant.bodies["frame"]
    w0 = frame.angular_velocity
    plant.space.gravity = (0.0, 0.0)  # isolate friction: no pendulum swing
    for _ in range(100):
        plant.advance(0.0)
    decay = math.exp(-p.mu_phi * 0.1 / (p.If + p.mf * p.rf**2))
    assert frame.angular_velocity / w0 == pytest.approx(decay, rel=1e-4)


def test_collision_slop_is_scaled_to_metres():
    """Pymunk leaves an overlap within the slop alone: 0.1 (its default) would let the wheel sink 10 cm."""
    assert pymunk.Space().collision_slop == pytest.approx(0.1)  # the pixel-sized default we replace

    def penetration_after_1s(plant: PymunkPlant, depth: float) -> float:
        plant.reset(_rest(math.pi), clamped=False, actuation="paper")
        lift = plant.observe().diagnostics["penetration_m"] - depth
        for body in plant.bodies.values():
            body.position += (0.0, lift)
        assert plant.observe().diagnostics["penetration_m"] == pytest.approx(depth, abs=1e-12)
        for _ in range(1000):
            plant.advance(0.0)
        return plant.observe().diagnostics["penetration_m"]

    ours = PymunkPlant(DEFAULT)
    assert ours.space.collision_slop == 1e-5
    assert ours.observe().diagnostics["penetration_m"] == pytest.approx(1e-5, rel=1e-9)
    # 1 mm of overlap: pushed out to (nearly) the slop with ours, left in place with the default.
    assert penetration_after_1s(ours, 1e-3) < 2e-5
    assert penetration_after_1s(PymunkPlant(DEFAULT, collision_slop=0.1), 1e-3) == pytest.approx(1e-3, rel=1e-6)


def test_contact_friction_and_elasticity_read_back_from_the_arbiter():
    plant = PymunkPlant(DEFAULT)
    plant.advance(0.0)
    arbiters = []
    plant.bodies["wheel"].each_arbiter(arbiters.append)
    assert len(arbiters) == 1
    # Pymunk multiplies the shapes' coefficients: the tyre's is mu_tyre, the ground's 1
    assert arbiters[0].friction == plant.friction == DEFAULT.plant.mu_tyre
    assert arbiters[0].restitution == 0.0
    assert set(arbiters[0].shapes) == {plant.shapes["wheel"], plant.shapes["ground"]}


def test_the_frame_collides_with_nothing():
    """The frame has no shape: hanging down, its centre of mass stays below the ground with no contact."""
    plant = PymunkPlant(DEFAULT)
    plant.reset(_rest(math.pi - 0.2), clamped=False, actuation="paper")
    frame = plant.bodies["frame"]
    assert not frame.shapes
    assert set(plant.space.shapes) == {plant.shapes["wheel"], plant.shapes["ground"]}
    lowest = math.inf
    for _ in range(500):
        plant.advance(0.0)
        arbiters = []
        frame.each_arbiter(arbiters.append)
        assert not arbiters
        lowest = min(lowest, frame.position.y)
    assert frame.position.y < 0.0 and lowest < DEFAULT.plant.rw - DEFAULT.plant.rf + 1e-3


def test_hinge_drift_correction_is_tightened():
    plant = PymunkPlant(DEFAULT)
    default_bias = pymunk.PivotJoint(pymunk.Body(1, 1), pymunk.Body(1, 1), (0, 0)).error_bias
    assert default_bias == pytest.approx(0.9**60, rel=1e-5)  # 10 % per 1/60 s: a 0.16 s time constant
    assert plant.constraints["wheel_hinge"].error_bias == pytest.approx(math.exp(-1 / 0.01), rel=1e-12)
    assert plant.constraints["wheel_hinge"].max_force == math.inf  # a rigid hinge, not a soft one


def test_iterations_are_raised_for_a_cold_start(conformance_states):
    """A state set afresh starts the solver cold: Pymunk's default 10 passes miss the accelerations by ~0.4."""
    assert pymunk.Space().iterations == 10
    ours = PymunkPlant(DEFAULT)
    assert ours.space.iterations == 50
    errors = {}
    for iterations in (10, 50):
        plant = PymunkPlant(DEFAULT, iterations=iterations)
        errors[iterations] = max(float(np.max(np.abs(plant.accelerations(s, tau, actuation=a, clamped=c) - ref)))
                                 for s, tau, a, c, ref in conformance_states[DEFAULT])
    assert errors[10] > 0.1 and errors[50] < 1e-2


# --- options -----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("options", "names"), [
    ({"timestep": 0.0}, ["timestep"]),
    ({"timestep": 3e-4}, ["timestep", "rate_hz"]),
    ({"timestep": float("nan")}, ["timestep"]),
    ({"iterations": 0}, ["iterations"]),
    ({"iterations": 2.5}, ["iterations"]),
    ({"iterations": True}, ["iterations"]),
    ({"collision_slop": -1e-5}, ["collision_slop"]),
    ({"friction": 0.0}, ["friction"]),
    ({"friction": "high"}, ["friction"]),
    ({"hinge_drift_time": 1e-4}, ["hinge_drift_time"]),
    ({"wheel_shape": "sphere"}, ["wheel_shape"]),
], ids=lambda v: str(v))
def test_bad_options_raise_value_error_naming_them(options, names):
    with pytest.raises(ValueError) as info:
        PymunkPlant(DEFAULT, **options)
    for name in names:
        assert name in str(info.value)


def test_a_control_rate_the_timestep_does_not_divide_is_rejected():
    params = DEFAULT.replace(controller={"rate_hz": 3000.0})
    with pytest.raises(ValueError, match=r"timestep.*rate_hz"):
        PymunkPlant(params)
    assert PymunkPlant(params, timestep=1 / 30000).substeps == 10


def test_bad_actuation_is_rejected():
    plant = PymunkPlant(DEFAULT)
    with pytest.raises(ValueError, match="actuation"):
        plant.reset(np.zeros(4), clamped=False, actuation="pedal")


# --- acceleration-level conformance -----------------------------------------------------------------------------
def _random_states(params: Params, n: int, seed: int) -> list[tuple[np.ndarray, float, str, bool, np.ndarray]]:
    """n random (state, tau, actuation, clamped, lagrange q_ddot), every fifth clamped.

    A free-wheel state is kept only if the reference's rolling contact can hold it: a positive normal force
    and a friction force within the contact's Coulomb cone. (Pymunk's contact can only push, the analytic
    model's rolling constraint can also pull: at a state that needs pull the wheel rightly lifts off.)
    """
    p = params.plant
    model = AnalyticModel(p, "lagrange")
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        state = np.array([rng.uniform(-3, 3), rng.uniform(-math.pi, math.pi), rng.uniform(-10, 10),
                          rng.uniform(-5, 5)])
        tau = rng.uniform(-30, 30)
        actuation = str(rng.choice(["paper", "motor"]))
        clamped = len(out) % 5 == 0
        acc = model.accelerations(state[:2], state[2:], tau, actuation=actuation, clamped=clamped)
        if clamped:
            state[[0, 2]] = 0.0
        else:
            s, c, pd = math.sin(state[1]), math.cos(state[1]), state[3]
            # Ground force on the plant from the momentum balance, frame centre of mass at axle + rf (s, c).
            normal = (p.mw + p.mf) * p.g - p.mf * p.rf * (s * acc[1] + c * pd**2)
            traction = (p.mw + p.mf) * p.rw * acc[0] + p.mf * p.rf * (c * acc[1] - s * pd**2)
            if normal <= 0.0 or abs(traction) >= 0.9 * p.mu_tyre * normal:  # inside the tyre's friction cone
                continue
        out.append((state, tau, actuation, clamped, acc))
    return out


@pytest.fixture(scope="module")
def conformance_states(non_default) -> dict[Params, list]:
    return {params: _random_states(params, 100, seed) for seed, params in enumerate((DEFAULT, non_default))}


@pytest.mark.parametrize("which", ["defaults", "non-default file"])
def test_one_tiny_step_gives_the_lagrange_accelerations(which, non_default, conformance_states):
    """From 100 random states, one 1e-6 s Pymunk step gives the accelerations of the ``lagrange`` model.

    One semi-implicit Euler step is first-order accurate: its error is about the step times the rate at which
    the accelerations change (the reference's jerk reaches ~5e2 rad/s^3 over these states) plus the hinge's
    drift correction, ~1e-3 rad/s^2 at 1e-6 s, i.e. ~2e-5 of the largest acceleration. The bar, 1e-4 of the
    largest acceleration, is the one the suite's diagnosis uses; a wrong mass, moment, lever arm, sign or
    missing term is off by percent. A ten times smaller step must shrink the error about ten times (it is
    truncation, not a model difference).
    """
    params = _params(which, non_default)
    plant = PymunkPlant(params)
    states = conformance_states[params]
    ref = np.array([acc for *_, acc in states])
    scale = float(np.max(np.abs(ref)))
    errors = {}
    for step in (1e-6, 1e-7):
        sim = np.array([plant.accelerations(s, tau, actuation=a, clamped=c, step=step) for s, tau, a, c, _ in states])
        errors[step] = np.abs(sim - ref)
    worst = float(np.max(errors[1e-6]))
    assert worst <= 1e-4 * scale, f"max |d q_ddot| = {worst:.3g} rad/s^2 (largest |q_ddot| {scale:.3g})"
    assert float(np.max(errors[1e-7])) <= 0.2 * worst
    clamped_theta = [errors[1e-6][i, 0] for i, (_, _, _, c, _) in enumerate(states) if c]
    assert clamped_theta and max(clamped_theta) == 0.0


def test_accelerations_leave_the_run_alone():
    plant = PymunkPlant(DEFAULT)
    plant.reset(_rest(0.3), clamped=False, actuation="paper")
    plant.advance(1.0)
    before = plant.observe()
    plant.accelerations(np.array([0.0, -1.0, 2.0, 3.0]), 5.0, actuation="motor")
    after = plant.observe()
    np.testing.assert_array_equal(before.state, after.state)
    assert before.x == after.x
