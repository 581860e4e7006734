"""The paper's open questions (Section 7.2) in the reference and the loop: exact stick-slip in the hub against its
smooth limit, the IMU's sampling, delay, noise and quantisation, and the scenarios that vary the parameters.

Every expectation is derived here from the physics (a hold threshold, a sample schedule worked out by hand, a
convergence rate), never from a run of the code under test."""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from unicycle_xval.core.loop import simulate
from unicycle_xval.core.params import DEFAULT, ParameterError, Params, load_params
from unicycle_xval.core.scenarios import SCENARIOS, hold_threshold, start_traction
from unicycle_xval.core.sensor import Sensor
from unicycle_xval.core.simulators import make_plant

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
P = DEFAULT.plant
PHI0 = math.radians(5.0)
THRESHOLD = P.mf * P.g * P.rf * math.sin(PHI0)  # gravity's torque about the axle at 5 deg
UNPOWERED = dataclasses.replace(SCENARIOS["fig10-open-loop-clamped"], phi0_rad=PHI0, duration_s=2.0)


def run(params: Params, scenario=UNPOWERED, **options):
    with make_plant("lagrange", params, **options) as plant:
        return simulate(plant, scenario, params), plant


def hub(static: float, kinetic: float, **more: float) -> Params:
    return DEFAULT.replace(plant={"hub_static_Nm": static, "hub_coulomb_Nm": kinetic, **more})


# --- exact stick-slip ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("margin", [1.10, 1.0 + 1e-9])
def test_the_unpowered_frame_holds_exactly_while_static_friction_exceeds_gravity(margin):
    traj, plant = run(hub(margin * THRESHOLD, 0.8 * THRESHOLD))
    assert np.all(traj.phi == PHI0) and np.all(traj.phi_dot == 0.0)  # stuck: not a micro-radian of creep
    assert plant.hub.events == 0


@pytest.mark.parametrize("margin", [0.90, 1.0 - 1e-9])
def test_the_unpowered_frame_falls_once_gravity_exceeds_static_friction(margin):
    traj, plant = run(hub(margin * THRESHOLD, 0.8 * THRESHOLD))
    assert traj.phi[1] > PHI0  # it breaks away at once
    assert math.degrees(np.max(traj.phi)) > 90.0
    assert plant.hub.events >= 1


def test_kinetic_friction_takes_the_energy_the_work_of_coulomb_friction_says():
    """A Coulomb-damped swing with no viscous friction: between two turning points the energy lost is f_k times the
    angle swept, exactly (the reference holds it to its integration error)."""
    params = DEFAULT.replace(plant={"hub_coulomb_Nm": 0.5, "mu_phi": 0.0, "mu_theta": 0.0})
    sc = dataclasses.replace(UNPOWERED, phi0_rad=math.radians(170.0), duration_s=1.5)
    traj, plant = run(params, sc)
    turning = [k for k in range(1, len(traj) - 1) if traj.phi_dot[k - 1] * traj.phi_dot[k + 1] < 0
               and abs(traj.phi_dot[k]) < 0.05]
    assert turning, "the swing has a turning point"
    k = turning[0]
    potential = P.mf * P.g * P.rf
    e0, e1 = potential * math.cos(sc.phi0_rad), potential * math.cos(traj.phi[k])
    m22 = P.If + P.mf * P.rf**2
    e1 += 0.5 * m22 * traj.phi_dot[k] ** 2
    assert e0 - e1 == pytest.approx(0.5 * abs(traj.phi[k] - sc.phi0_rad), rel=1e-3)


def test_the_free_wheel_sticks_to_the_frame_and_rolls_as_one_body():
    """Unpowered on the ground from 30 deg with a strong hub: the hub sticks at once, so wheel and frame turn
    together (w = 0 exactly), and the unicycle falls as one rigid body rolling on its wheel."""
    params = hub(200.0, 150.0)
    traj, _ = run(params, dataclasses.replace(SCENARIOS["fig7-open-loop"], duration_s=0.3))
    w = traj.theta_dot - traj.phi_dot
    assert np.all(np.abs(w) < 1e-12)
    assert math.degrees(traj.phi[-1]) > 40.0  # it still falls, wheel and all


@pytest.mark.parametrize("scenario, variant, widths", [
    # Static above kinetic: the Stribeck bump of width 20 eps converges only once it is narrow (eps <= 1e-3).
    ("fig10-open-loop-clamped", {"hub_static_Nm": 0.9 * THRESHOLD, "hub_coulomb_Nm": 0.8 * THRESHOLD}, (1e-3, 1e-4)),
    ("fig7-open-loop", {"hub_static_Nm": 3.0, "hub_coulomb_Nm": 2.0}, (1e-2, 1e-3)),
    ("fig14-clamped-30deg", {"hub_coulomb_Nm": 3.0, "cogging_Nm": 0.5}, (1e-2, 1e-3)),
])
def test_the_smooth_approximation_converges_to_exact_stick_slip(scenario, variant, widths):
    """tanh-regularised friction of width eps creeps where the exact model sticks; its error must fall as eps
    tightens, about in proportion (first order), toward the event-located solution."""
    sc = dataclasses.replace(SCENARIOS[scenario], phi0_rad=PHI0 if scenario.startswith("fig10") else
                             SCENARIOS[scenario].phi0_rad, duration_s=1.0)
    params = DEFAULT.replace(plant=variant)
    exact, _ = run(params, sc)
    errors = []
    for eps in widths:
        # RK4 resolves the friction's slope f_s / (eps J) (~2e4 1/s at 1e-4 on the clamped rig) at h rate = 0.1.
        step = {1e-4: 5e-6}.get(eps)
        smooth, _ = run(params, sc, hub_smoothing=eps, **({"timestep": step} if step else {}))
        errors.append(float(np.max(np.abs(smooth.phi - exact.phi))))
    assert errors[1] < errors[0] / 3.0, errors  # first order: /10 per decade; /3 leaves room for pre-asymptotics
    assert errors[1] < math.radians(1.0)


def test_hub_terms_read_back_as_the_semantics_say():
    plant = make_plant("lagrange", hub(2.0, 1.5, cogging_Nm=0.4))
    state = np.array([0.3, 0.1, 2.0, 0.5])  # w = 1.5 > 0
    t = plant.terms(state)
    alpha = state[0] - state[1]
    cog = 0.4 * math.sin(56.0 * alpha)
    np.testing.assert_allclose(t.G, [cog, -P.mf * P.g * P.rf * math.sin(0.1) - cog], rtol=1e-12)
    np.testing.assert_allclose(t.D, [P.mu_theta * 2.0 + 1.5, P.mu_phi * 0.5 - 1.5], rtol=1e-12)
    plant.close()


def test_cogging_detents_are_stable_at_zero_hub_angle():
    """tau_cog = c sin(n (theta - phi)) on the frame: on the clamped rig (alpha = -phi) a small tilt from a detent
    is pushed back, with the detent's stiffness n c (small-angle period 2 pi sqrt(J / (n c - mf g rf)))."""
    c, n = 5.0, 56.0
    params = DEFAULT.replace(plant={"cogging_Nm": c, "mu_phi": 0.0})
    sc = dataclasses.replace(UNPOWERED, phi0_rad=1e-3, duration_s=2.0)
    traj, _ = run(params, sc)
    j = P.If + P.mf * P.rf**2
    period = 2 * math.pi * math.sqrt(j / (n * c - P.mf * P.g * P.rf))
    crossings = np.nonzero(np.diff(np.sign(traj.phi)))[0]
    assert len(crossings) >= 4
    measured = 2 * float(np.mean(np.diff(traj.t[crossings])))
    assert measured == pytest.approx(period, rel=2e-3)  # one 1 ms sample of a ~0.3 s period, averaged


# --- the IMU ------------------------------------------------------------------------------------------------
def _states(n: int) -> list[list[float]]:
    """A pitch that is a cubic in time (phi = t^3, phi_dot = 3 t^2), which the Hermite interpolant holds exactly."""
    return [[0.0, (k / 1000) ** 3, 0.0, 3 * (k / 1000) ** 2] for k in range(n)]


def test_sample_schedule_is_exact_at_300_hz():
    """At 1 kHz and 300 Hz, sample j is taken at j/300 s: tick k reads sample floor(300 k / 1000). Ticks 0, 10,
    20 ... coincide with samples 0, 3, 6 ...; a float comparison would lose some of them to round-off."""
    sensor = Sensor(DEFAULT.replace(sensor={"rate_hz": 300.0}), phi0=0.1)
    for k in range(3000):
        assert sensor.newest(k) == (300 * k) // 1000


def test_delay_shifts_the_schedule_and_phi0_is_held_before_the_first_sample():
    sensor = Sensor(DEFAULT.replace(sensor={"rate_hz": 300.0, "delay_s": 0.005}), phi0=0.25)
    states = _states(40)
    assert [sensor.newest(k) for k in (0, 4)] == [None, None]  # sample 0 (t = 0) arrives at 5 ms
    assert sensor.read(4, states) == 0.25
    assert sensor.newest(5) == 0 and sensor.newest(8) == 0 and sensor.newest(9) == 1  # 1/300 + 5 ms = 8.33 ms
    # Sample 1 is the pitch at 1/300 s, between ticks 3 and 4, from the Hermite interpolant (exact for a cubic).
    assert sensor.read(9, states) == pytest.approx((1 / 300) ** 3, rel=1e-12)


def test_a_delay_of_whole_ticks_is_exact():
    sensor = Sensor(DEFAULT.replace(sensor={"delay_s": 0.003}), phi0=0.0)
    assert [sensor.newest(k) for k in range(6)] == [None, None, None, 0, 1, 2]


def test_noise_is_seeded_and_quantisation_follows_it():
    params = DEFAULT.replace(sensor={"noise_phi_rad": 1e-3, "quantization_rad": 1e-4, "seed": 7})
    states = [[0.0, 0.0, 0.0, 0.0]] * 2000
    a = [Sensor(params, 0.0).read(k, states) for k in range(2000)]
    b = Sensor(params, 0.0)
    assert [b.read(k, states) for k in range(2000)] == a  # the same seed, the same stream
    assert all(abs(v / 1e-4 - round(v / 1e-4)) < 1e-9 for v in a)  # on the quantisation grid
    assert np.std(a) == pytest.approx(1e-3, rel=0.1)  # 2000 draws: the sample std is within ~3 %
    other = Sensor(params.replace(sensor={"seed": 8}), 0.0)
    assert [other.read(k, states) for k in range(2000)] != a


def test_an_ideal_sensor_leaves_the_loop_as_it_was():
    sc = dataclasses.replace(SCENARIOS["fig14-clamped-30deg"], duration_s=0.5)
    plain, _ = run(DEFAULT, sc)
    same, _ = run(DEFAULT.replace(sensor={"rate_hz": 1000.0}), sc)  # a sample at every tick, no delay
    np.testing.assert_array_equal(plain.state, same.state)


def test_delay_makes_the_clamped_loop_overshoot_more():
    """The paper's hypothesis, in the reference: a delay adds phase lag at the loop's crossover, so the -30 deg
    release overshoots more, and more with a longer delay (40 ms is 2/3 of the clamped loop's ~65 ms margin)."""
    sc = SCENARIOS["fig14-clamped-30deg"]
    overshoot = []
    for delay in (0.0, 0.02, 0.04):
        traj, _ = run(DEFAULT.replace(sensor={"rate_hz": 300.0, "delay_s": delay}), sc)
        overshoot.append(float(np.max(traj.phi)))
    assert 0.0 < overshoot[0] < overshoot[1] < overshoot[2]
    assert overshoot[2] > 2.0 * overshoot[0]


# --- the scenarios ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("example", [None, "heavy.toml", "light.toml"])
def test_variants_are_derived_from_the_parameters_in_use(example):
    base = load_params(EXAMPLES / example) if example else DEFAULT
    threshold = hold_threshold(base, PHI0)
    assert threshold == pytest.approx(base.plant.mf * base.plant.g * base.plant.rf * math.sin(PHI0))
    hold = SCENARIOS["fig9-unpowered-hold"].params_for(base).plant
    topple = SCENARIOS["fig9-unpowered-topple"].params_for(base).plant
    assert (hold.hub_static_Nm, hold.hub_coulomb_Nm) == pytest.approx((1.1 * threshold, 0.8 * threshold))
    assert (topple.hub_static_Nm, topple.hub_coulomb_Nm) == pytest.approx((0.9 * threshold, 0.8 * threshold))
    traction = SCENARIOS["fig8-traction-limit"].params_for(base).plant.mu_tyre
    assert traction == pytest.approx(0.5 * start_traction(base, SCENARIOS["fig8-traction-limit"]))
    assert SCENARIOS["fig14-imu-delay"].params_for(base).sensor.delay_s == 0.005
    assert SCENARIOS["fig8-closed-loop"].params_for(base) is base


@pytest.mark.parametrize("name, falls", [("fig9-unpowered-hold", False), ("fig9-unpowered-topple", True)])
def test_the_fig9_scenarios_hold_and_fall_on_another_unicycle(name, falls):
    base = load_params(EXAMPLES / "heavy.toml")
    sc = dataclasses.replace(SCENARIOS[name], duration_s=1.0)
    params = sc.params_for(base)
    traj, _ = run(params, sc)
    assert (math.degrees(np.max(np.abs(traj.phi - PHI0))) > 10.0) is falls
    if not falls:
        assert np.all(traj.phi == PHI0)


def test_start_traction_is_what_newtons_law_gives_at_the_first_tick():
    """At rest, the ground's tangential force is the whole unicycle's momentum rate: checked against the
    consistent model's own accelerations through validity.ground_forces on the reference's first sample."""
    from unicycle_xval.judge.validity import ground_forces

    sc = dataclasses.replace(SCENARIOS["fig8-closed-loop-motor"], duration_s=0.01)
    traj, _ = run(DEFAULT, sc)
    tangential, normal = ground_forces(traj, sc, DEFAULT)
    assert start_traction(DEFAULT, sc) == pytest.approx(abs(tangential[0]) / normal[0], rel=1e-12)


# --- bad input ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("text, message", [
    ("[plant]\nhub_coulomb_Nm = -1.0\n", "plant.hub_coulomb_Nm: must be >= 0"),
    ("[plant]\nhub_coulomb_Nm = 2.0\nhub_static_Nm = 1.0\n", "plant.hub_static_Nm: 1.0 N m is below the kinetic"),
    ("[plant]\ncogging_Nm = -0.1\n", "plant.cogging_Nm: must be >= 0"),
    ("[plant]\ncogging_periods = 0\n", "plant.cogging_periods: must be > 0"),
    ("[sensor]\nrate_hz = 2000.0\n", "sensor.rate_hz: 2000.0 Hz is above the controller's rate"),
    ("[sensor]\nrate_hz = 0.0\n", "sensor.rate_hz: must be > 0"),
    ("[sensor]\ndelay_s = -0.001\n", "sensor.delay_s: must be >= 0"),
    ("[sensor]\nseed = 1.5\n", "sensor.seed: must be a whole number"),
    ("[sensor]\nrate = 300.0\n", "sensor.rate: unknown key"),
])
def test_bad_open_question_parameters_are_refused_naming_the_key(tmp_path, text, message):
    f = tmp_path / "p.toml"
    f.write_text(text)
    with pytest.raises(ParameterError, match=message):
        load_params(f)


def test_sample_times_are_the_decimals_written():
    """0.005 s is 1/200 s exactly in the schedule (a float 0.005 is a little more), so sample 0 arrives at tick 5
    and not one tick later."""
    from unicycle_xval.core.sensor import _exact

    assert _exact(0.005) == Fraction(1, 200) and _exact(300.0) == 300
