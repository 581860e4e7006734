"""PyBullet adapter: the URDF model, what PyBullet reads from it, every hidden default, and the equations.

Trajectory-level checks (agreement with ``lagrange``, convergence, the cylinder ablation) are in
``test_pybullet_trajectories.py``.
"""

from __future__ import annotations

import math
import os
import shutil
import site
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest

from unicycle_xval.core.dynamics import AnalyticModel
from unicycle_xval import model_file
from unicycle_xval.engines.planar import JOINTS, rolling_jacobian
from unicycle_xval.engines.pybullet import PybulletPlant
from unicycle_xval.engines.urdf import LINKS, urdf_text

URDF_PATH = model_file("unicycle.urdf")
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.simulators import make_plant

#: A parameter set far from Table 1 in every plant value, at another control rate (5 engine steps per interval).
CUSTOM = DEFAULT.replace(
    plant={"rw": 0.25, "rf": 0.35, "mw": 9.0, "mf": 20.0, "If": 0.6, "Iw": 0.25, "mu_phi": 2.0,
           "mu_theta": 0.3, "g": 9.0},
    controller={"rate_hz": 2000.0},
)
PARAM_SETS = {"table1": DEFAULT, "custom": CUSTOM}
#: Friction and gravity off: nothing should change any velocity of a coasting plant.
COASTING = DEFAULT.replace(plant={"g": 0.0, "mu_phi": 0.0, "mu_theta": 0.0})


@pytest.fixture
def plant():
    with PybulletPlant(DEFAULT, wheel_shape="sphere") as p:
        yield p


def _raw_body(text: str, *, flags: int = pb.URDF_USE_INERTIA_FROM_FILE) -> tuple[int, int]:
    """Load URDF ``text`` into a fresh server with every PyBullet default left as it is: (client, body)."""
    cid = pb.connect(pb.DIRECT)
    fd, path = tempfile.mkstemp(suffix=".urdf")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    try:
        body = pb.loadURDF(path, useFixedBase=True, flags=flags, physicsClientId=cid)
    finally:
        os.unlink(path)
    pb.setTimeStep(1e-4, physicsClientId=cid)
    return cid, body


def _joint_index(cid: int, body: int) -> dict[str, int]:
    return {pb.getJointInfo(body, j, physicsClientId=cid)[1].decode(): j
            for j in range(pb.getNumJoints(body, physicsClientId=cid))}


def _joint_rates(p: PybulletPlant) -> dict[str, float]:
    return {n: pb.getJointState(p.body, p.joints[n], physicsClientId=p.client)[1] for n in JOINTS}


def _coast(p: PybulletPlant, seconds: float) -> None:
    for _ in range(round(seconds * p.params.controller.rate_hz)):
        p.advance(0.0)


# --- the model file -------------------------------------------------------------------------------------------
def _numbers(elem: ET.Element) -> list[tuple[str, str, object]]:
    """Every element's tag and attributes in document order, numbers parsed (comments and layout ignored)."""
    out = []
    for e in elem.iter():
        if not isinstance(e.tag, str):
            continue
        for key, value in sorted(e.attrib.items()):
            try:
                parsed: object = tuple(float(v) for v in value.split())
            except ValueError:
                parsed = value
            out.append((e.tag, key, parsed))
        text = (e.text or "").strip()
        if text:
            out.append((e.tag, "#text", text))
    return out


def test_checked_in_urdf_is_the_generated_default():
    """models/unicycle.urdf is what the suite generates from Table 1: same elements, names and numbers."""
    checked_in = ET.parse(URDF_PATH).getroot()
    generated = ET.fromstring(urdf_text(DEFAULT.plant))
    assert _numbers(checked_in) == _numbers(generated), (
        "models/unicycle.urdf differs from urdf_text(DEFAULT.plant); regenerate it")


def test_checked_in_urdf_holds_table1():
    """Read the checked-in file directly (not through the generator) and compare with Table 1."""
    p = DEFAULT.plant
    root = ET.parse(URDF_PATH).getroot()
    links = {e.get("name"): e for e in root.findall("link")}
    joints = {e.get("name"): e for e in root.findall("joint")}
    assert set(links) == {"world", *LINKS}
    assert set(joints) == set(JOINTS)
    assert [joints[n].get("type") for n in JOINTS] == ["prismatic", "prismatic", "continuous", "continuous"]
    assert [(joints[n].find("parent").get("link"), joints[n].find("child").get("link")) for n in JOINTS] == [
        ("world", "carriage_x"), ("carriage_x", "carriage_z"), ("carriage_z", "frame"), ("frame", "wheel")]
    axes = {n: [float(v) for v in joints[n].find("axis").get("xyz").split()] for n in JOINTS}
    assert axes == {"slide_x": [1, 0, 0], "slide_z": [0, 0, 1], "pitch": [0, 1, 0], "wheel_hinge": [0, 1, 0]}
    assert [float(v) for v in joints["slide_z"].find("origin").get("xyz").split()] == [0, 0, p.rw]
    for name, j in joints.items():  # Table 1's mu_phi on the absolute frame angle; nothing else, no dry friction
        dyn = j.find("dynamics")
        assert float(dyn.get("damping")) == (p.mu_phi if name == "pitch" else 0.0)
        assert float(dyn.get("friction")) == 0.0

    def inertial(name):
        e = links[name].find("inertial")
        i = e.find("inertia").attrib
        return (float(e.find("mass").get("value")), [float(v) for v in e.find("origin").get("xyz").split()],
                {k: float(v) for k, v in i.items()})

    m, com, i = inertial("frame")
    assert (m, com, i["iyy"]) == (p.mf, [0, 0, p.rf], p.If)
    m, com, i = inertial("wheel")
    assert (m, com, i["iyy"], i["ixx"], i["izz"]) == (p.mw, [0, 0, 0], p.Iw, p.Iw / 2, p.Iw / 2)
    for name in ("carriage_x", "carriage_z"):
        assert inertial(name)[0] <= 1e-9 * (p.mw + p.mf)  # near-massless
    # The wheel is the only link that collides, and its contact shape is a sphere of radius rw.
    assert [name for name, e in links.items() if e.find("collision") is not None] == ["wheel"]
    assert float(links["wheel"].find("collision/geometry/sphere").get("radius")) == p.rw


def _check_urdf_binary() -> str | None:
    candidates = [shutil.which("check_urdf"), str(Path(sys.executable).parent / "check_urdf")]
    candidates += [str(Path(d) / "cmeel.prefix" / "bin" / "check_urdf") for d in site.getsitepackages()]
    return next((c for c in candidates if c and os.access(c, os.X_OK)), None)


@pytest.mark.parametrize("wheel_shape, clamped", [("sphere", False), ("cylinder", False), ("sphere", True)])
def test_urdf_passes_urdfdom_check_urdf(tmp_path, wheel_shape, clamped):
    from conftest import require_that

    binary = _check_urdf_binary()
    require_that(binary, what="urdfdom's check_urdf (cmeel-urdfdom)")
    path = URDF_PATH
    if (wheel_shape, clamped) != ("sphere", False):
        path = tmp_path / "variant.urdf"
        path.write_text(urdf_text(DEFAULT.plant, wheel_shape=wheel_shape, clamped=clamped))
    out = subprocess.run([binary, str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Successfully Parsed XML" in out.stdout
    assert "root Link: world" in out.stdout


def test_urdf_loads_in_mujoco_with_the_same_bodies_and_numbers():
    import mujoco

    p = DEFAULT.plant
    m = mujoco.MjModel.from_xml_path(str(URDF_PATH))
    assert {m.body(i).name for i in range(1, m.nbody)} == set(LINKS)
    assert [m.joint(i).name for i in range(m.njnt)] == list(JOINTS)
    assert m.body("frame").mass[0] == p.mf and m.body("wheel").mass[0] == p.mw
    np.testing.assert_array_equal(m.body("frame").ipos, [0, 0, p.rf])
    assert sorted(m.body("wheel").inertia) == sorted([p.Iw / 2, p.Iw, p.Iw / 2])
    assert m.geom_size[0][0] == p.rw and m.geom_type[0] == mujoco.mjtGeom.mjGEOM_SPHERE
    np.testing.assert_array_equal(m.dof_damping, [0.0, 0.0, p.mu_phi, 0.0])
    np.testing.assert_array_equal(m.dof_frictionloss, 0.0)
    # MuJoCo's own mass matrix of the file, projected through rolling, is the lagrange M: the file is right
    # independently of how PyBullet reads it.
    d = mujoco.MjData(m)
    jac, model = rolling_jacobian(p.rw), AnalyticModel(p, "lagrange")
    full = np.zeros((m.nv, m.nv))
    for phi in np.linspace(-3, 3, 7):
        d.qpos[:] = jac @ np.array([0.4, phi])
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, full)
        np.testing.assert_allclose(jac.T @ full @ jac, model.mass_matrix(np.array([0.4, phi])),
                                   rtol=1e-9, atol=1e-9)


# --- what PyBullet reads: masses, inertias, centre of mass, radii, gravity, step -------------------------------
@pytest.mark.parametrize("name", list(PARAM_SETS))
def test_model_read_back_equals_the_parameters(name):
    params = PARAM_SETS[name]
    p = params.plant
    with PybulletPlant(params, wheel_shape="sphere") as plant:
        plant.reset(np.array([0.0, 0.1, 0.0, 0.0]), clamped=False, actuation="paper")
        plant.advance(0.0)
        cid, body = plant.client, plant.body

        def dyn(link):
            return pb.getDynamicsInfo(body, plant.links[link], physicsClientId=cid)

        assert dyn("frame")[0] == p.mf and dyn("wheel")[0] == p.mw
        assert dyn("frame")[2][1] == p.If  # local inertia diagonal, about the pitch axis y
        assert dyn("wheel")[2] == pytest.approx((p.Iw / 2, p.Iw, p.Iw / 2), rel=1e-15)
        assert dyn("frame")[3] == pytest.approx((0.0, 0.0, p.rf), abs=1e-15)  # centre-of-mass offset
        assert dyn("wheel")[3] == pytest.approx((0.0, 0.0, 0.0), abs=1e-15)
        assert dyn("carriage_x")[0] + dyn("carriage_z")[0] <= 2e-9 * (p.mf + p.mw)
        (shape,) = pb.getCollisionShapeData(body, plant.links["wheel"], physicsClientId=cid)
        assert shape[2] == pb.GEOM_SPHERE and shape[3][0] == p.rw
        # The contact point really is rw below the axle, on the ground.
        (contact,) = pb.getContactPoints(body, plant.ground, plant.links["wheel"], -1, physicsClientId=cid)
        axle = pb.getLinkState(body, plant.links["wheel"], physicsClientId=cid)[0]
        assert axle[2] - contact[5][2] == pytest.approx(p.rw, abs=1e-9)
        assert contact[6][2] == pytest.approx(0.0, abs=1e-9)
        info = {pb.getJointInfo(body, j, physicsClientId=cid)[1].decode(): pb.getJointInfo(body, j,
                                                                                           physicsClientId=cid)
                for j in range(pb.getNumJoints(body, physicsClientId=cid))}
        assert [info[n][2] for n in JOINTS] == [pb.JOINT_PRISMATIC, pb.JOINT_PRISMATIC, pb.JOINT_REVOLUTE,
                                                pb.JOINT_REVOLUTE]
        assert info["slide_z"][14] == pytest.approx((0.0, 0.0, p.rw), abs=1e-15)  # axle height at slide_z = 0
        engine = pb.getPhysicsEngineParameters(physicsClientId=cid)
        assert (engine["gravityAccelerationX"], engine["gravityAccelerationY"],
                engine["gravityAccelerationZ"]) == (0.0, 0.0, -p.g)
        assert engine["fixedTimeStep"] == plant.timestep and engine["numSubSteps"] == 0
        assert plant.substeps * plant.timestep == pytest.approx(params.controller.dt, rel=1e-12)


def test_inertia_comes_from_the_file_not_the_collision_shapes(plant):
    """URDF_USE_INERTIA_FROM_FILE is in force; without it Bullet would give the wheel a solid sphere's inertia."""
    p = DEFAULT.plant
    used = pb.getDynamicsInfo(plant.body, plant.links["wheel"], physicsClientId=plant.client)[2]
    assert used[1] == p.Iw
    cid, body = _raw_body(urdf_text(p), flags=0)
    try:
        recomputed = pb.getDynamicsInfo(body, _joint_index(cid, body)["wheel_hinge"], physicsClientId=cid)[2]
    finally:
        pb.disconnect(cid)
    assert abs(recomputed[1] - p.Iw) > 0.1 * p.Iw  # what the flag prevents


# --- hidden defaults, each shown off -------------------------------------------------------------------------
def test_link_damping_is_off():
    """Bullet's default drag (0.04, linear and angular) is 0: a coasting plant keeps its speeds exactly."""
    with PybulletPlant(COASTING, wheel_shape="sphere") as plant:
        plant.reset(np.array([0.0, 0.0, 20.0, 0.0]), clamped=False, actuation="paper")
        before = _joint_rates(plant)
        _coast(plant, 0.5)
        after = _joint_rates(plant)
        assert after == pytest.approx(before, rel=1e-12, abs=1e-12)
        # The same check sees the default when it is there: restore 0.04 and the speeds decay.
        pb.changeDynamics(plant.body, -1, linearDamping=0.04, angularDamping=0.04, physicsClientId=plant.client)
        _coast(plant, 0.5)
        assert _joint_rates(plant)["wheel_hinge"] < 0.99 * before["wheel_hinge"]


def test_default_velocity_motors_are_off():
    """No joint is held by PyBullet's default velocity motor: no motor torque is applied, speeds are kept."""
    with PybulletPlant(COASTING, wheel_shape="sphere") as plant:
        # Rolling (x and the wheel move), then clamped with the frame spinning (pitch and wheel_hinge move).
        for state, clamped in (([0.0, 0.0, 5.0, 0.0], False), ([0.0, 0.0, 0.0, 3.0], True)):
            plant.reset(np.array(state), clamped=clamped, actuation="paper")
            before = _joint_rates(plant)
            plant.advance(0.0)
            for n in JOINTS:
                assert pb.getJointState(plant.body, plant.joints[n], physicsClientId=plant.client)[3] == 0.0
            assert _joint_rates(plant) == pytest.approx(before, rel=1e-12, abs=1e-12)
            assert max(abs(v) for v in before.values()) >= 3.0
    # With PyBullet's defaults the same model's joints are braked to a stop within a millisecond.
    cid, body = _raw_body(urdf_text(DEFAULT.plant))
    try:
        hinge = _joint_index(cid, body)["wheel_hinge"]
        pb.resetJointState(body, hinge, 0.0, 5.0, physicsClientId=cid)
        for _ in range(10):
            pb.stepSimulation(physicsClientId=cid)
        assert abs(pb.getJointState(body, hinge, physicsClientId=cid)[1]) < 0.5
    finally:
        pb.disconnect(cid)


def test_joint_speed_clamp_is_off():
    """Bullet clamps joint speeds at 100 rad/s by default; the plant's wheel keeps 200 rad/s."""
    with PybulletPlant(COASTING, wheel_shape="sphere") as plant:
        plant.reset(np.array([0.0, 0.0, 200.0, 0.0]), clamped=False, actuation="paper")
        _coast(plant, 0.01)
        assert _joint_rates(plant)["wheel_hinge"] == pytest.approx(200.0, rel=1e-12)
        pb.changeDynamics(plant.body, -1, maxJointVelocity=100.0, physicsClientId=plant.client)  # the default
        _coast(plant, 0.001)
        assert _joint_rates(plant)["wheel_hinge"] == pytest.approx(100.0, rel=1e-12)


def test_the_urdfs_damping_is_applied_once_by_the_suite_and_not_by_bullet():
    """Bullet applies a URDF's joint damping itself unless it is switched off, and PyBullet 3.2.7 ignores
    ``changeDynamics(jointDamping=0)`` when it shares the call with ``maxJointVelocity`` or ``activationState``
    (found here). The frame swinging freely on the clamped rig decays as the lagrange model with mu_phi = the
    file's damping: once, not twice, and not zero."""
    ref, plant = make_plant("lagrange", DEFAULT), PybulletPlant(DEFAULT)
    ends = []
    for p in (ref, plant):
        p.reset([0.0, math.pi, 0.0, 2.0], clamped=True, actuation="paper")
        for _ in range(100):
            p.advance(0.0)
        ends.append(p.observe().state[3])
    assert plant.joint_damping == {"slide_x": 0.0, "slide_z": 0.0, "pitch": DEFAULT.plant.mu_phi, "wheel_hinge": 0.0}
    assert ends[1] == pytest.approx(ends[0], rel=1e-3)  # doubled damping: 20 % lower; none: 40 % higher


def test_sleeping_is_disabled(plant):
    """A plant at rest for longer than Bullet's 2 s deactivation time still answers a torque."""
    plant.reset(np.array([0.0, math.pi, 0.0, 0.0]), clamped=True, actuation="paper")
    _coast(plant, 2.5)
    for _ in range(20):
        plant.advance(1.0)
    assert plant.observe().state[3] > 0.005
    # The check sees sleeping when it is on: the same plant put to sleep does not move.
    plant.reset(np.array([0.0, math.pi, 0.0, 0.0]), clamped=True, actuation="paper")
    pb.changeDynamics(plant.body, -1, activationState=pb.ACTIVATION_STATE_ENABLE_SLEEPING,
                      physicsClientId=plant.client)
    _coast(plant, 2.5)
    for _ in range(20):
        plant.advance(1.0)
    assert plant.observe().state[3] == 0.0


def test_torque_control_lasts_one_step_so_the_plant_resends_it():
    """PyBullet forgets a TORQUE_CONTROL torque after one step; the plant holds tau over the whole interval."""
    cid, body = _raw_body(urdf_text(DEFAULT.replace(plant={"mu_phi": 0.0}).plant))  # Bullet would damp it itself
    try:
        idx = _joint_index(cid, body)
        pb.setJointMotorControlArray(body, list(idx.values()), pb.VELOCITY_CONTROL, forces=[0.0] * 4,
                                     physicsClientId=cid)
        pb.changeDynamics(body, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=cid)
        pb.setJointMotorControl2(body, idx["wheel_hinge"], pb.TORQUE_CONTROL, force=1.0, physicsClientId=cid)
        pb.stepSimulation(physicsClientId=cid)
        v1 = pb.getJointState(body, idx["wheel_hinge"], physicsClientId=cid)[1]
        pb.stepSimulation(physicsClientId=cid)
        v2 = pb.getJointState(body, idx["wheel_hinge"], physicsClientId=cid)[1]
        assert v1 > 0 and v2 == v1  # the second step had no torque
    finally:
        pb.disconnect(cid)
    # The plant: from rest, upright and clamped, tau over one interval gives phi_dot = tau h / (If + mf rf^2).
    p, h, tau = DEFAULT.plant, DEFAULT.controller.dt, 10.0
    with PybulletPlant(DEFAULT.replace(plant={"mu_phi": 0.0}), wheel_shape="sphere") as plant:
        plant.reset(np.zeros(4), clamped=True, actuation="paper")
        plant.advance(tau)
        assert plant.observe().state[3] == pytest.approx(tau * h / (p.If + p.mf * p.rf**2), rel=1e-4)


def test_contact_slop_is_off():
    """Bullet lets contacts sink by a slop (1e-5 m) before pushing back; set to 0, the wheel neither sinks nor
    slips when it lands on the ground at the start of a run."""
    state = np.array([0.0, math.radians(30), 0.0, 0.0])
    with PybulletPlant(DEFAULT, wheel_shape="sphere") as plant:
        plant.reset(state, clamped=False, actuation="motor")
        for _ in range(20):
            plant.advance(-30.0)
        d = plant.observe().diagnostics
        assert d["penetration_m"] < 1e-12 and abs(d["slip_m"]) < 1e-12 and d["normal_force_N"] > 100
        # With Bullet's default slop the same start sinks 10 um and slips 25 um before the contact holds.
        plant.reset(state, clamped=False, actuation="motor")
        pb.setPhysicsEngineParameter(contactSlop=1e-5, physicsClientId=plant.client)
        for _ in range(20):
            plant.advance(-30.0)
        d = plant.observe().diagnostics
        assert d["penetration_m"] > 5e-6 and abs(d["slip_m"]) > 5e-6


def test_contact_friction_restitution_rolling_and_spinning(plant):
    """Coulomb friction only, high enough for every scenario; no bounce, no rolling or spinning friction."""
    wheel = pb.getDynamicsInfo(plant.body, plant.links["wheel"], physicsClientId=plant.client)
    ground = pb.getDynamicsInfo(plant.ground, -1, physicsClientId=plant.client)
    for info in (wheel, ground):
        assert (info[5], info[6], info[7]) == (0.0, 0.0, 0.0)  # restitution, rolling, spinning friction
        assert (info[8], info[9]) == (-1.0, -1.0)  # no compliant contact (stiffness, damping): rigid
    combined = wheel[1] * ground[1]  # Bullet multiplies the two coefficients
    assert combined == DEFAULT.plant.mu_tyre == 1.0 and plant.contact_friction is None  # the URDF's own
    # The traction the reference needs, |F_x| / F_z at the contact along each free-wheel scenario (from the
    # analytic model's accelerations): the Coulomb bound must exceed it with a factor 2 margin.
    from conftest import run_cached
    from unicycle_xval.core.scenarios import SCENARIOS
    worst = 0.0
    for sc in (s for s in SCENARIOS.values() if not s.clamped):
        ref = run_cached("lagrange", sc.name)
        for k in range(0, len(ref), 10):
            worst = max(worst, abs(_traction(DEFAULT.plant, ref.state[k], ref.tau[k], sc.actuation)))
    assert 0.3 < worst < combined / 2


def _traction(p, state: np.ndarray, tau: float, actuation: str) -> float:
    """F_x / F_z at the contact that rolling without slip needs at ``state`` (lagrange accelerations)."""
    th_dd, ph_dd = AnalyticModel(p, "lagrange").accelerations(state[:2], state[2:], tau, actuation=actuation)
    ph, pd = state[1], state[3]
    fx = (p.mw + p.mf) * p.rw * th_dd + p.mf * p.rf * (math.cos(ph) * ph_dd - math.sin(ph) * pd**2)
    fz = (p.mw + p.mf) * p.g - p.mf * p.rf * (math.sin(ph) * ph_dd + math.cos(ph) * pd**2)
    return fx / fz


# --- semantics: signs, actuation, friction, ordering, the clamp --------------------------------------------
def test_clamped_rig_pins_the_wheel():
    from conftest import run_cached
    for sc in ("fig10-open-loop-clamped", "fig13-clamped-15deg", "fig14-clamped-30deg"):
        traj = run_cached("pybullet", sc)
        assert np.max(np.abs(traj.theta)) < 1e-12 and np.max(np.abs(traj.theta_dot)) < 1e-12
        assert np.all(traj.x == 0.0)
        assert np.all(traj.diagnostics["normal_force_N"] == 0.0)  # the wheel is held by the clamp, not the ground


# --- term-level conformance --------------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(PARAM_SETS))
def test_mass_matrix_and_bias_match_lagrange(name):
    """calculateMassMatrix and calculateInverseDynamics of the simulated body, projected onto (theta, phi)
    through q_b = J q, equal lagrange's M and C + G at 100 random states."""
    params = PARAM_SETS[name]
    model = AnalyticModel(params.plant, "lagrange")
    jac = np.array([[params.plant.rw, 0], [0, 0], [0, 1], [1, -1]])  # x = rw theta, z, pitch = phi, theta - phi
    rng = np.random.default_rng(11)
    with PybulletPlant(params, wheel_shape="sphere") as plant:
        cid, body = plant.client, plant.body
        assert [pb.getJointInfo(body, j, physicsClientId=cid)[1].decode() for j in range(4)] == list(JOINTS)
        for _ in range(100):
            q = rng.uniform(-1, 1, 2) * [20.0, math.pi]
            qd = rng.uniform(-10, 10, 2)
            qb, qdb = list(jac @ q + [0, rng.uniform(-1e-3, 1e-3), 0, 0]), list(jac @ qd)
            m_b = np.array(pb.calculateMassMatrix(body, qb, physicsClientId=cid))
            bias_b = np.array(pb.calculateInverseDynamics(body, qb, qdb, [0.0] * 4, physicsClientId=cid))
            m_ref = model.mass_matrix(q)
            bias_ref = model.bias(q, qd) + model.gravity(q)
            np.testing.assert_allclose(jac.T @ m_b @ jac, m_ref, rtol=1e-9, atol=1e-9 * np.abs(m_ref).max())
            np.testing.assert_allclose(jac.T @ bias_b, bias_ref, rtol=1e-9, atol=1e-9 * np.abs(bias_ref).max())
            # The adapter's own terms() (used to diagnose a discrepancy) says the same.
            terms = plant.terms(np.concatenate([q, qd]))
            np.testing.assert_allclose(terms.M, m_ref, rtol=1e-9, atol=1e-9 * np.abs(m_ref).max())
            np.testing.assert_allclose(terms.C + terms.G, bias_ref, rtol=1e-9,
                                       atol=1e-9 * np.abs(bias_ref).max())
            np.testing.assert_allclose(terms.G, model.gravity(q), rtol=1e-9, atol=1e-9 * np.abs(bias_ref).max())


def test_the_published_mass_matrix_is_not_what_bullet_simulates(plant):
    """The same projection tells the paper's M22 apart (19 % low at 30 deg): the check has teeth."""
    q = np.array([0.0, math.radians(30)])
    got = plant.terms(np.concatenate([q, [0.0, 0.0]])).M
    paper = AnalyticModel(DEFAULT.plant, "paper").mass_matrix(q)
    assert abs(got[1, 1] - paper[1, 1]) > 0.1 * got[1, 1]


# --- options -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("options, option", [
    ({"wheel_shape": "box"}, "wheel_shape"),
    ({"wheel_shape": "sphere", "timestep": 0.0}, "timestep"),
    ({"wheel_shape": "sphere", "timestep": "1e-4"}, "timestep"),
    ({"wheel_shape": "sphere", "solver_iterations": 0}, "solver_iterations"),
    ({"wheel_shape": "sphere", "solver_iterations": 10.0}, "solver_iterations"),
    ({"wheel_shape": "sphere", "contact_friction": -1.0}, "contact_friction"),
    ({"wheel_shape": "sphere", "implicit_cylinder": True}, "implicit_cylinder"),
    ({"wheel_shape": "cylinder", "implicit_cylinder": 1}, "implicit_cylinder"),
    ({"wheel_shape": "cylinder", "wheel_width": float("nan")}, "wheel_width"),
])
def test_bad_options_raise_value_error_naming_the_option(options, option):
    with pytest.raises(ValueError, match=f"^{option}: "):
        PybulletPlant(DEFAULT, **options)


def test_a_control_interval_that_is_not_a_whole_number_of_steps_is_refused():
    with pytest.raises(ValueError, match=r"timestep: 0\.0003 s does not divide the control interval 1/rate_hz = 0\.001 s"):
        PybulletPlant(DEFAULT, wheel_shape="sphere", timestep=3e-4)
    odd_rate = DEFAULT.replace(controller={"rate_hz": 3000.0})
    with pytest.raises(ValueError, match=r"timestep: 0\.0001 s does not divide.*rate_hz = 3000\.0"):
        PybulletPlant(odd_rate, wheel_shape="sphere")
    assert PybulletPlant(odd_rate, wheel_shape="sphere", timestep=1 / 6000).substeps == 2


def test_unknown_actuation_is_refused(plant):
    with pytest.raises(ValueError, match="^actuation: "):
        plant.reset(np.zeros(4), clamped=False, actuation="magic")


def test_close_is_idempotent_and_releases_the_server():
    plant = PybulletPlant(DEFAULT, wheel_shape="sphere")
    cid = plant.client
    plant.terms(np.zeros(4))
    plant.close()
    plant.close()
    assert not pb.isConnected(cid)



@pytest.mark.parametrize("name", ["pybullet", "pybullet-cylinder"])
def test_a_reset_starts_the_world_as_a_fresh_plant_does(name):
    """A reset on the same rig restores the world as built (Bullet's saveState) instead of rebuilding it: after a
    slipping run and a clamped one, the same plant's intervals from a mid-run state are the bits of a fresh
    plant's (contact manifolds, warm starts and the clamp's collision filter all started afresh)."""
    slipping = DEFAULT.replace(controller={"Kp": 800.0})  # the saturated motor spins the tyre on the ground
    state, steps = np.array([0.3, 0.2, -4.0, 1.5]), 25

    def intervals(plant):
        plant.reset(state, clamped=False, actuation="motor")
        out = []
        for k in range(steps):
            plant.advance(3.0 * (-1) ** k)
            out.append(plant.observe().state)
        return np.array(out)

    with make_plant(name, slipping) as fresh:
        expected = intervals(fresh)
    with make_plant(name, slipping) as used:
        for clamped in (False, True, False, False, True, True, False):  # rebuilt, restored, both rigs
            used.reset(state, clamped=clamped, actuation="motor")
            for _ in range(20):
                used.advance(6.0)
            for _ in range(2):  # a restore after the run, and right after the intervals
                assert np.array_equal(intervals(used), expected), clamped
