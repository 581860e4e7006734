"""PyBullet's hidden defaults (``PybulletPlant.HIDDEN_DEFAULTS``): each restored alone changes what it says and
nothing else the test can see (read back where PyBullet allows it, otherwise its measured effect on a short run),
and with nothing restored every setting is the suite's."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pybullet as pb
import pytest

from unicycle_xval.engines.bullet import BULLET_LATERAL_FRICTION
from unicycle_xval.engines.pybullet import PybulletPlant
from unicycle_xval.engines.planar import JOINTS
from unicycle_xval.judge.pairs import run_simulator
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.scenarios import get_scenario
from unicycle_xval.core.simulators import make_plant

#: Friction and gravity off: nothing should change any velocity of a coasting plant.
COASTING = DEFAULT.replace(plant={"g": 0.0, "mu_phi": 0.0, "mu_theta": 0.0})
NAMES = [d.name for d in PybulletPlant.HIDDEN_DEFAULTS]


def _rates(p: PybulletPlant) -> dict[str, float]:
    return {n: pb.getJointState(p.body, p.joints[n], physicsClientId=p.client)[1] for n in JOINTS}


def _coast(p: PybulletPlant, seconds: float) -> None:
    for _ in range(round(seconds * p.params.controller.rate_hz)):
        p.advance(0.0)


def test_the_list_is_what_the_adapter_restores():
    assert NAMES == ["timestep", "link-damping", "joint-motors", "max-joint-velocity", "inertia-from-shapes",
                     "contact-slop", "lateral-friction", "joint-damping"]
    assert PybulletPlant.check_restore("all") == set(NAMES)
    with pytest.raises(ValueError, match="restore: 'gravity' is not a hidden default of the PyBullet simulator"):
        PybulletPlant(DEFAULT, restore="gravity")


def test_timestep_is_one_engine_step_per_control_interval_and_wins_over_the_option():
    with PybulletPlant(DEFAULT) as suite:
        assert suite.restored == frozenset()
        assert pb.getPhysicsEngineParameters(physicsClientId=suite.client)["fixedTimeStep"] == 1e-4
        assert suite.substeps == 10
    with PybulletPlant(DEFAULT, restore="timestep", timestep=2e-4) as plant:  # the restored default wins
        assert plant.timestep == DEFAULT.controller.dt and plant.substeps == 1
        plant.reset(np.zeros(4), clamped=False, actuation="paper")
        assert pb.getPhysicsEngineParameters(physicsClientId=plant.client)["fixedTimeStep"] == DEFAULT.controller.dt
        # The error-estimate run halves the restored step (the same defaults restored, pairs._Plants).
        options, ratio = plant.estimate_options()
        assert ratio == 0.5 and options["restored_timestep"] == DEFAULT.controller.dt / 2
        with PybulletPlant(DEFAULT, restore=sorted(plant.restored), **options) as twin:
            assert twin.timestep == DEFAULT.controller.dt / 2 and twin.substeps == 2
    with pytest.raises(ValueError, match="restored_timestep: only applies with the timestep default restored"):
        PybulletPlant(DEFAULT, restored_timestep=5e-4)
    with pytest.raises(ValueError, match="restored_timestep: 0.0003 s does not divide the control interval"):
        PybulletPlant(DEFAULT, restore="timestep", restored_timestep=3e-4)


def test_link_damping_restored_decays_a_coasting_plant():
    """Not readable (getDynamicsInfo has no damping): a coasting plant keeps its speeds to 1e-12 in the suite's
    setup, and loses them with Bullet's 0.04 drag, by about what its quadratic law predicts."""
    state = np.array([0.0, 0.0, 0.0, 5.0])  # clamped: the frame spins about the axle
    ends = {}
    for restore in ((), ("link-damping",)):
        with PybulletPlant(COASTING, restore=restore) as plant:
            plant.reset(state, clamped=True, actuation="paper")
            _coast(plant, 0.5)
            ends[restore] = plant.observe().state[3]
    assert ends[()] == pytest.approx(5.0, rel=1e-12)
    # About the frame's centre of mass (I = If) and through it (m = mf, v = rf w): a drag 0.04 (1 + |.|) on both.
    p = COASTING.plant
    k = 0.04 * (p.If * (1 + 5.0) + p.mf * p.rf**2 * (1 + p.rf * 5.0)) / (p.If + p.mf * p.rf**2)
    assert 5.0 * math.exp(-k * 0.5) == pytest.approx(ends[("link-damping",)], rel=0.05)
    assert ends[("link-damping",)] < 0.95 * 5.0


def test_joint_motors_restored_hold_every_joint_against_the_torques():
    """Read back: the default motor's torque (getJointState[3]) holds the frame against gravity, and the joint
    does not move; the suite's motors apply nothing."""
    p = DEFAULT.plant
    phi = 0.5
    for restore in ((), ("joint-motors",)):
        with PybulletPlant(DEFAULT.replace(plant={"mu_phi": 0.0}), restore=restore) as plant:
            plant.reset(np.array([0.0, phi, 0.0, 0.0]), clamped=True, actuation="paper")
            plant.advance(0.0)
            applied = pb.getJointState(plant.body, plant.joints["pitch"], physicsClientId=plant.client)[3]
            rate = plant.observe().state[3]
            if restore:
                assert applied == pytest.approx(-p.mf * p.g * p.rf * math.sin(phi), rel=1e-6)
                assert abs(rate) < 1e-9
            else:
                assert applied == 0.0
                assert rate > 0.01  # falling
    # Its limit is an impulse of 1 N s per step: 1/h = 1e4 N m at 0.1 ms, 1e3 N m with the step restored.
    for restore, limit in ((("joint-motors",), 1e4), (("joint-motors", "timestep"), 1e3)):
        with PybulletPlant(DEFAULT, restore=restore) as plant:
            plant.reset(np.zeros(4), clamped=True, actuation="paper")
            plant.advance(2 * limit)
            applied = pb.getJointState(plant.body, plant.joints["pitch"], physicsClientId=plant.client)[3]
            assert applied == pytest.approx(-limit, rel=1e-9)


def test_max_joint_velocity_restored_clamps_at_100():
    """Not readable: the wheel set spinning at 200 rad/s keeps it with the suite's 1e6, is clamped to 100 with
    Bullet's default."""
    for restore, expected in (((), 200.0), (("max-joint-velocity",), 100.0)):
        with PybulletPlant(COASTING, restore=restore) as plant:
            plant.reset(np.array([0.0, 0.0, 200.0, 0.0]), clamped=False, actuation="paper")
            plant.advance(0.0)
            assert _rates(plant)["wheel_hinge"] == pytest.approx(expected, rel=1e-12)


def test_inertia_from_shapes_restored_reads_back_the_shapes_inertia():
    p = DEFAULT.plant
    for restore in ((), ("inertia-from-shapes",)):
        with PybulletPlant(DEFAULT, restore=restore) as plant:
            wheel = pb.getDynamicsInfo(plant.body, plant.links["wheel"], physicsClientId=plant.client)
            frame = pb.getDynamicsInfo(plant.body, plant.links["frame"], physicsClientId=plant.client)
            assert (wheel[0], frame[0]) == (p.mw, p.mf)  # the masses are the file's either way
            if restore:
                assert wheel[2][1] == pytest.approx(0.4 * p.mw * p.rw**2, rel=1e-6)  # the sphere's
                assert frame[2][1] < 1e-4 * p.If  # no collision shape: next to nothing
                # The diagnosis sees it: Bullet's own mass matrix is no longer the reference's.
                m = plant.terms(np.zeros(4)).M
                ref = make_plant("lagrange", DEFAULT).terms(np.zeros(4)).M
                assert abs(m[1, 1] - ref[1, 1]) > 0.1 * ref[1, 1]
            else:
                assert (wheel[2][1], frame[2][1]) == (p.Iw, p.If)


def test_contact_slop_restored_sinks_and_slips_the_wheel_at_the_start():
    """Not readable: from a 30 deg start under the motor, the suite's wheel neither sinks nor slips; with Bullet's
    1e-5 m slop it sinks ~10 um (no normal force until then) and slips before the contact holds."""
    state = np.array([0.0, math.radians(30), 0.0, 0.0])
    for restore in ((), ("contact-slop",)):
        with PybulletPlant(DEFAULT, restore=restore) as plant:
            plant.reset(state, clamped=False, actuation="motor")
            for _ in range(20):
                plant.advance(-30.0)
            d = plant.observe().diagnostics
            if restore:
                assert 5e-6 < d["penetration_m"] < 2e-5 and abs(d["slip_m"]) > 5e-6
            else:
                assert d["penetration_m"] < 1e-12 and abs(d["slip_m"]) < 1e-12


def test_lateral_friction_restored_is_bullets_half_and_wins_over_the_option():
    for restore, options, tyre in (((), {}, 1.0), ((), {"contact_friction": 2.0}, 2.0),
                                   (("lateral-friction",), {}, BULLET_LATERAL_FRICTION),
                                   (("lateral-friction",), {"contact_friction": 2.0}, BULLET_LATERAL_FRICTION)):
        with PybulletPlant(DEFAULT, restore=restore, **options) as plant:
            plant.reset(np.zeros(4), clamped=False, actuation="paper")
            wheel = pb.getDynamicsInfo(plant.body, plant.links["wheel"], physicsClientId=plant.client)[1]
            ground = pb.getDynamicsInfo(plant.ground, -1, physicsClientId=plant.client)[1]
            assert (wheel, ground) == (tyre, 1.0)
    assert BULLET_LATERAL_FRICTION == 0.5


def test_lateral_friction_restored_lets_a_hard_push_slide():
    """Its effect: a torque whose traction needs more than 0.5 (but less than the suite's 1) slides the wheel."""
    slips = {}
    for restore in ((), ("lateral-friction",)):
        with PybulletPlant(DEFAULT, restore=restore) as plant:
            plant.reset(np.zeros(4), clamped=False, actuation="motor")
            for _ in range(5):
                plant.advance(40.0)
            slips[restore] = abs(plant.observe().diagnostics["slip_m"])
    assert slips[()] < 1e-9 and slips[("lateral-friction",)] > 1e-5


def test_joint_damping_restored_is_bullets_and_applied_once():
    """Bullet applies the URDF's damping itself; the adapter then applies none (it would be twice). The frame
    swinging freely on the clamped rig decays as lagrange's with mu_phi: once, not twice, not zero. Bullet's torque
    is the adapter's, explicit from the step's start: the run is the suite's bit for bit."""
    ref = make_plant("lagrange", DEFAULT)
    ends = {}
    for restore in ((), ("joint-damping",)):
        with PybulletPlant(DEFAULT, restore=restore) as plant:
            assert plant.joint_damping["pitch"] == DEFAULT.plant.mu_phi  # the URDF's, as Bullet read it
            assert plant._damping["pitch"] == (0.0 if restore else DEFAULT.plant.mu_phi)  # what the adapter applies
            plant.reset([0.0, math.pi, 0.0, 2.0], clamped=True, actuation="paper")
            for _ in range(100):
                plant.advance(0.0)
            ends[restore] = plant.observe().state
    ref.reset([0.0, math.pi, 0.0, 2.0], clamped=True, actuation="paper")
    for _ in range(100):
        ref.advance(0.0)
    assert ends[("joint-damping",)][3] == pytest.approx(ref.observe().state[3], rel=1e-3)
    assert np.array_equal(ends[("joint-damping",)], ends[()])


def test_nothing_restored_is_the_suites_setup():
    """``restore`` absent, empty or a list with nothing: the same plant, every setting the suite's."""
    sc = dataclasses.replace(get_scenario("fig8-closed-loop"), duration_s=0.3)
    runs = [run_simulator("pybullet", sc, DEFAULT, options) for options in ({}, {"restore": ()}, {"restore": []})]
    assert all(np.array_equal(r.state, runs[0].state) and np.array_equal(r.x, runs[0].x) for r in runs)
    with PybulletPlant(DEFAULT) as plant:
        assert plant.restored == frozenset() and plant.timestep == 1e-4
        assert plant._damping is plant.joint_damping


def test_restore_all_builds_and_runs_fig8_for_one_second():
    """The defaults profile: every default at once. The run completes; the default joint motors hold the plant
    where it started (the finding: out of the box, TORQUE_CONTROL does not move a PyBullet joint)."""
    sc = dataclasses.replace(get_scenario("fig8-closed-loop"), duration_s=1.0)
    traj = run_simulator("pybullet", sc, DEFAULT, {"restore": "all"})
    assert len(traj.t) == 1001 and np.all(np.isfinite(traj.state))
    assert np.max(np.abs(traj.state[:, 1] - traj.state[0, 1])) < 1e-3  # held by the motors
    with PybulletPlant(DEFAULT, restore="all") as plant:
        assert plant.restored == set(NAMES) and plant.substeps == 1
