"""The hub's dry friction (static and kinetic) and cogging in every engine, each by its own mechanism
(:mod:`unicycle_xval.engines.hub`): MuJoCo's frictionloss, PyBullet's velocity motor, Pymunk's SimpleMotor, Drake's
explicit stick-aware torque.

On the clamped rig with no control, from 5 deg, the hub holds the frame when its static friction exceeds the
gravity torque and lets it fall when it does not; a free swing loses what Coulomb friction takes per half-cycle;
and each engine's bar on how still a held hub stays is argued from its mechanism. Off (the default), no engine
installs anything for the hub: no friction, no motor, no per-step loop.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from conftest import require
from test_drake import DRAKE_DECLARED, require as require_declared
from unicycle_xval.core.loop import simulate
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.scenarios import get_scenario
from unicycle_xval.core.simulators import SIMULATORS, make_plant

ENGINES = [n for n, s in SIMULATORS.items() if "rigid-body" in s.tags and "plugin" not in s.tags]
#: the clamped rig, no control, from 5 deg
RIG = dataclasses.replace(get_scenario("fig10-open-loop-clamped"), phi0_rad=math.radians(5))
P = DEFAULT.plant
MGR = P.mf * P.g * P.rf
#: the gravity torque at 5 deg: what the hub must hold
LOAD = MGR * math.sin(RIG.phi0_rad)
#: the frame's inertia about the axle (the clamped rig's only one)
I_AXLE = P.If + P.mf * P.rf**2
#: a hard velocity constraint (PyBullet's motor, Pymunk's SimpleMotor) or a stick torque that ends every step at
#: w = 0 (Drake) leaves a held hub still to round-off: 5e4 steps of rates at ~1e-16 rad/s move it ~1e-16 rad
ROUND_OFF = 1e-12


def _plant(name: str, params=DEFAULT, **options):
    package = SIMULATORS[name].packages[0]
    if package == "drake":
        require_declared("pydrake", package="drake", declared=DRAKE_DECLARED)
    else:
        require(package, why=f"the {name} simulator")
    return make_plant(name, params, **options)


def _run(name: str, params, scenario=RIG):
    with _plant(name, params) as plant:
        return simulate(plant, scenario, params)


def _hub(static: float, kinetic: float):
    return DEFAULT.replace(plant={"hub_static_Nm": static * LOAD, "hub_coulomb_Nm": kinetic * LOAD})


@pytest.mark.parametrize("name", ENGINES)
def test_a_static_friction_above_the_load_holds_the_frame(name, record_property):
    """Static 1.1 x the gravity torque, kinetic 0.8 x: the frame stays at 5 deg. MuJoCo's frictionloss is a soft
    constraint and creeps at w = (1 - d) (timeconst / 2) invweight0 F (engines/mujoco.py, FRICTION_SOLIMP), read
    here from the compiled model; the others' holds are exact to round-off."""
    params = _hub(1.10, 0.80)
    with _plant(name, params) as plant:
        traj = simulate(plant, RIG, params)
        creep = float(np.max(np.abs(traj.state[:, 1] - RIG.phi0_rad)))
        if plant.engine == "MuJoCo":
            m, dof = plant.model, plant._hinge
            timeconst, d = float(m.dof_solref[dof][0]), float(m.dof_solimp[dof][0])
            rate = (1.0 - d) * timeconst / 2.0 * float(m.dof_invweight0[dof]) * LOAD
            bar = rate * RIG.duration_s
            assert creep == pytest.approx(bar, rel=1e-2), (creep, bar)  # the mechanism, measured
        else:
            bar = ROUND_OFF
            assert creep <= bar
    record_property("creep_rad", creep)
    print(f"{name}: held at 5 deg, creep {creep:.3g} rad over {RIG.duration_s:g} s (bar {bar:.3g})")


def _fall_time(kinetic: float, to: float) -> float:
    """When the frame, slipping from rest at 5 deg against a kinetic friction ``kinetic`` [N m] and Table 1's
    viscous mu_phi, passes ``to`` [rad] (the clamped rig's pendulum, integrated to 1e-12)."""
    def past(t, y):
        return y[0] - to
    past.terminal = True
    sol = solve_ivp(lambda t, y: [y[1], (MGR * math.sin(y[0]) - kinetic - P.mu_phi * y[1]) / I_AXLE],
                    (0.0, RIG.duration_s), [RIG.phi0_rad, 0.0], events=past, rtol=1e-12, atol=1e-12)
    return float(sol.t_events[0][0])


@pytest.mark.parametrize("name", ENGINES)
def test_a_static_friction_below_the_load_lets_it_topple(name, record_property):
    """Static 0.9 x the gravity torque, kinetic 0.8 x: the frame breaks away and passes 30 deg (interpolated
    between the samples) when the pendulum slipping against the kinetic friction does, to within two engine steps.
    The engines with a friction limit per step see the breakaway one step late, so they slip at most two steps
    against the static friction, with half the acceleration: at most one step late; and the first-order engines'
    own error is of the order of their step. Drake's stick test slips at once."""
    params = _hub(0.90, 0.80)
    with _plant(name, params) as plant:
        traj = simulate(plant, RIG, params)
        step = plant.timestep
    phi, target = traj.state[:, 1], math.radians(30)
    assert np.any(phi > target), f"{name}: the frame did not fall past 30 deg"
    k = int(np.argmax(phi > target))
    crossing = float(traj.t[k - 1] + (target - phi[k - 1]) / (phi[k] - phi[k - 1]) * (traj.t[k] - traj.t[k - 1]))
    expected = _fall_time(0.80 * LOAD, target)
    assert abs(crossing - expected) <= 2 * step, (crossing, expected, step)
    record_property("t30_s", crossing)
    print(f"{name}: past 30 deg at {crossing:.5f} s, the slipping pendulum at {expected:.5f} s "
          f"({(crossing - expected) / step:+.2f} engine steps)")


def _turning_points(traj) -> np.ndarray:
    """|psi| at each stop of the swing (psi = phi - pi from hanging), from the samples, the start included."""
    psi, rate = traj.state[:, 1] - math.pi, traj.state[:, 3]
    out = [abs(psi[0])]
    for k in np.nonzero(rate[1:] * rate[:-1] < 0)[0]:
        out.append(max(abs(psi[k]), abs(psi[k + 1])))
    return np.array(out)


@pytest.mark.parametrize("name", ENGINES)
def test_kinetic_friction_takes_what_coulomb_takes_per_half_cycle(name, record_property):
    """Kinetic friction only (f_k = 0.05 m g rf, no viscous friction): from 5 deg the frame falls and swings about
    hanging, and from each stop A1 to the next A2 the friction takes f_k (A1 + A2) of the potential energy:
    m g rf (cos A2 - cos A1) = f_k (A1 + A2), any amplitude (small-angle: A1 - A2 = 2 f_k / (m g rf)). The
    reference (lagrange, which integrates the stick-slip exactly) meets it to its sampling, the 1 kHz samples'
    ~(m g rf / I) (dt/2)^2 / 2 = 3e-6 rad at a stop; the engines to 1e-3 of the smallest loss here (0.18 rad),
    their first-order steps' energy error."""
    fk = 0.05 * MGR
    params = DEFAULT.replace(plant={"hub_coulomb_Nm": fk, "mu_phi": 0.0})
    stops = _turning_points(_run(name, params))
    assert len(stops) >= 5

    def coulomb(stops: np.ndarray) -> np.ndarray:
        """The stop after each stop but the last, from the energy balance."""
        return np.array([brentq(lambda a2: MGR * (math.cos(a2) - math.cos(a1)) - fk * (a1 + a2), 0.0, a1)
                         for a1 in stops[:-1]])

    loss = stops[:-1] - stops[1:]
    err = float(np.max(np.abs(stops[1:] - coulomb(stops))))
    assert err <= 1e-3 * float(loss.min()), (stops, coulomb(stops))
    with make_plant("lagrange", params) as ref:
        ref_stops = _turning_points(simulate(ref, RIG, params))
    assert np.max(np.abs(ref_stops[1:] - coulomb(ref_stops))) <= 3e-6
    record_property("max_half_cycle_error_rad", err)
    print(f"{name}: losses per half-cycle {np.round(loss, 4)} rad, worst against Coulomb {err:.2g} rad")


@pytest.mark.parametrize("name", ENGINES)
def test_cogging_is_in_g_and_moves_the_run(name):
    """terms() G gains cogging_Nm sin(n alpha) (1, -1) at the hub angle alpha = theta - phi; a run with cogging
    differs from one without."""
    cog = DEFAULT.replace(plant={"cogging_Nm": 1.5})
    with _plant(name, cog) as on, _plant(name, DEFAULT) as off:
        for alpha, phi in ((0.0, 0.0), (0.01, 0.2), (0.3, -0.1), (2.0, 0.5)):
            state = np.array([alpha + phi, phi, 0.0, 0.0])
            want = 1.5 * math.sin(P.cogging_periods * alpha) * np.array([1.0, -1.0])
            np.testing.assert_allclose(on.terms(state).G, off.terms(state).G + want, atol=1e-9)
    assert np.max(np.abs(_run(name, cog).state[:, 1] - _run(name, DEFAULT).state[:, 1])) > 1e-3


@pytest.mark.parametrize("name", ENGINES)
def test_kinetic_friction_is_in_d(name):
    """terms() D gains hub_coulomb_Nm sign(w) (1, -1), zero at w = 0 exactly."""
    fric = DEFAULT.replace(plant={"hub_coulomb_Nm": 0.7, "hub_static_Nm": 1.0})
    with _plant(name, fric) as on, _plant(name, DEFAULT) as off:
        for rates in ((1.0, 0.5), (0.2, 0.9), (0.4, 0.4)):
            state = np.array([0.1, 0.2, *rates])
            want = 0.7 * np.sign(rates[0] - rates[1]) * np.array([1.0, -1.0])
            np.testing.assert_allclose(on.terms(state).D, off.terms(state).D + want, atol=1e-9)


@pytest.mark.parametrize("name", ENGINES)
def test_free_rolling_with_the_hub_agrees_with_the_reference(name):
    """Motor actuation, the hub sticking and slipping under the controller with cogging: each engine's error
    against the reference grows by at most 1 % of what the hub changes in the run (its own error without the hub
    is the engine's, measured alongside). Its first 2 s: the recovery and the hub sticking about upright; every
    engine's error and the hub's effect peak within 1.5 s (the full 5 s gives the same maxima)."""
    scenario = dataclasses.replace(get_scenario("fig8-closed-loop-motor"), duration_s=2.0)
    hub = DEFAULT.replace(plant={"hub_coulomb_Nm": 1.0, "hub_static_Nm": 1.5, "cogging_Nm": 0.3})
    with make_plant("lagrange", hub) as ref_on, make_plant("lagrange", DEFAULT) as ref_off:
        on, off = simulate(ref_on, scenario, hub), simulate(ref_off, scenario, DEFAULT)
    effect = np.max(np.abs(on.state[:, 1] - off.state[:, 1]))
    err_on = np.max(np.abs(_run(name, hub, scenario).state[:, 1] - on.state[:, 1]))
    err_off = np.max(np.abs(_run(name, DEFAULT, scenario).state[:, 1] - off.state[:, 1]))
    assert err_on <= err_off + 0.01 * effect, (err_on, err_off, effect)


# --- off is nothing: no engine installs anything for the hub by default --------------------------------------------
def test_mujoco_off_has_no_frictionloss_and_steps_in_one_call():
    require("mujoco", why="the MuJoCo simulators")
    with _plant("mujoco", DEFAULT) as plant:
        assert plant.model.dof_frictionloss[plant._hinge] == 0.0 and not plant._per_step
    with _plant("mujoco", _hub(1.1, 0.8)) as plant:
        assert plant.model.dof_frictionloss[plant._hinge] == pytest.approx(0.8 * LOAD) and plant._per_step
    with _plant("mujoco", DEFAULT.replace(plant={"hub_coulomb_Nm": 0.5})) as plant:
        assert not plant._per_step  # static = kinetic: MuJoCo's frictionloss as built, mj_step(nstep) as ever


def test_pybullet_off_has_no_hub_motor_and_on_reads_back_its_force():
    """Off: no motor on the hub joint (it applies nothing). On, holding: the motor on pitch (the clamped rig)
    applies the gravity torque, and with a static friction below the load it saturates at exactly that force: the
    setting Bullet really uses, read back."""
    pb = require("pybullet", why="the PyBullet simulators")
    for params, expected in ((DEFAULT, 0.0), (_hub(1.1, 0.8), -LOAD), (_hub(0.9, 0.9), -0.9 * LOAD)):
        with _plant("pybullet", params) as plant:
            plant.reset(RIG.initial_state, clamped=True, actuation="paper")
            plant.advance(0.0)
            for joint in ("pitch", "wheel_hinge"):
                applied = pb.getJointState(plant.body, plant.joints[joint], physicsClientId=plant.client)[3]
                want = expected if joint == "pitch" else 0.0
                assert applied == pytest.approx(want, rel=1e-9, abs=1e-12), (joint, applied, want)
            assert (plant._hub_joint >= 0) == params.plant.hub_friction


def test_the_generated_urdf_carries_the_hub_friction_and_bullet_reads_it():
    require("pybullet", why="the PyBullet simulators")
    with _plant("pybullet", DEFAULT.replace(plant={"hub_coulomb_Nm": 0.35})) as plant:
        assert plant.joint_friction["wheel_hinge"] == 0.35 and plant.hub.fk == 0.35


def test_pymunk_off_has_no_friction_motor():
    require("pymunk", why="the Pymunk simulator")
    with _plant("pymunk", DEFAULT) as plant:
        assert "hub_friction" not in plant.constraints and len(plant.space.constraints) == 1
    with _plant("pymunk", _hub(1.1, 0.8)) as plant:
        plant.reset(RIG.initial_state, clamped=True, actuation="paper")
        assert plant.constraints["hub_friction"].max_force == pytest.approx(1.1 * LOAD)


def test_drake_off_applies_only_the_motor_torque():
    require_declared("pydrake", package="drake", declared=DRAKE_DECLARED)
    with _plant("drake", DEFAULT) as plant:
        assert not plant.hub.on
        plant.reset(np.array([0.0, 0.1, 0.0, 0.0]), clamped=False, actuation="motor")
        plant.advance(2.0)
        np.testing.assert_array_equal(plant._Q, 2.0 * plant._unit)


def test_a_users_mjcf_is_simulated_as_written(tmp_path):
    """A user's file keeps its own frictionloss (static = kinetic) and gets no cogging from the parameters."""
    require("mujoco", why="the MuJoCo simulators")
    from unicycle_xval import model_file
    path = tmp_path / "hub.xml"
    path.write_text(model_file("unicycle.xml").read_text().replace(
        '<joint name="wheel_hinge" type="hinge" axis="0 1 0" frictionloss="0"/>',
        '<joint name="wheel_hinge" type="hinge" axis="0 1 0" frictionloss="0.25"/>'))
    params = DEFAULT.replace(plant={"hub_coulomb_Nm": 1.0, "hub_static_Nm": 2.0, "cogging_Nm": 1.0})
    with _plant("mujoco", params, model_file=str(path)) as plant:
        assert (plant.hub.fk, plant.hub.fs, plant.hub.cogging) == (0.25, 0.25, 0.0) and not plant._per_step
