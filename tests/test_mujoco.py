"""MuJoCo model and adapter, before anything is simulated: the checked-in MJCF against Table 1, the numbers
MuJoCo really uses against the parameters in use, every hidden default switched off, and the mass matrix and
bias forces against the analytic models term by term (Drake-style)."""

from __future__ import annotations

import dataclasses

import math

import mujoco
import numpy as np
import pytest

from unicycle_xval.core.dynamics import AnalyticModel
from unicycle_xval.engines.mujoco_model import DEFAULT_IMPRATIO, DEFAULT_TIMESTEP, build_model, build_spec, model_path
from unicycle_xval.engines.mujoco import MujocoPlant
from unicycle_xval.core.params import DEFAULT, Params, load_params
from unicycle_xval.core.simulators import make_plant

#: every plant key changed, plus the motor range and the control rate (tested through a TOML file below)
NONDEFAULT_TOML = """
[plant]
rw = 0.25
rf = 0.42
mw = 9.0
mf = 27.0
If = 0.8
Iw = 0.21
mu_phi = 2.2
mu_theta = 0.31
k_tau = 1.5
g = 9.7
mu_tyre = 1.3
hub_coulomb_Nm = 1.7
hub_static_Nm = 2.1
cogging_Nm = 0.2
cogging_periods = 40
[controller]
tau_full_scale = 45.0
rate_hz = 500.0
"""

VARIANTS = {"mujoco": False, "mujoco-contact": True}


@pytest.fixture(scope="module")
def nondefault(tmp_path_factory) -> Params:
    path = tmp_path_factory.mktemp("params") / "nondefault.toml"
    path.write_text(NONDEFAULT_TOML)
    return load_params(path)


def _axis_inertia(m: mujoco.MjModel, body: str, axis: np.ndarray) -> float:
    """Inertia of ``body`` about ``axis`` through its centre of mass, from MuJoCo's principal frame."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, m.body(body).iquat)
    rot = rot.reshape(3, 3)
    full = rot @ np.diag(m.body(body).inertia) @ rot.T
    return float(axis @ full @ axis)


def _fixed_tendon_coefs(m: mujoco.MjModel, tendon: str) -> dict[str, float]:
    t = m.tendon(tendon).id
    adr, num = int(m.tendon_adr[t]), int(m.tendon_num[t])
    return {m.joint(int(m.wrap_objid[i])).name: float(m.wrap_prm[i]) for i in range(adr, adr + num)}


def _dof(m: mujoco.MjModel, joint: str) -> int:
    return int(m.joint(joint).dofadr[0])


def assert_model_uses(m: mujoco.MjModel, params: Params) -> None:
    """Every plant number MuJoCo uses equals ``params``: read back from the compiled model by name."""
    p = params.plant
    y = np.array([0.0, 1.0, 0.0])
    assert m.body("frame").mass[0] == pytest.approx(p.mf, rel=1e-12)
    assert m.body("wheel").mass[0] == pytest.approx(p.mw, rel=1e-12)
    assert _axis_inertia(m, "frame", y) == pytest.approx(p.If, rel=1e-12)
    assert _axis_inertia(m, "wheel", y) == pytest.approx(p.Iw, rel=1e-12)
    np.testing.assert_allclose(m.body("frame").ipos, [0.0, 0.0, p.rf], rtol=0, atol=1e-15)  # centre of mass
    np.testing.assert_allclose(m.body("wheel").ipos, [0.0, 0.0, 0.0], rtol=0, atol=1e-15)  # on the axle
    np.testing.assert_allclose(m.body("frame").pos, [0.0, 0.0, p.rw], rtol=0, atol=1e-15)  # axle height
    assert m.geom("tyre").size[0] == pytest.approx(p.rw, rel=1e-12)
    assert _fixed_tendon_coefs(m, "slip") == pytest.approx({"slide_x": 1.0, "pitch": -p.rw, "wheel_hinge": -p.rw})
    assert _fixed_tendon_coefs(m, "wheel_absolute") == pytest.approx({"pitch": 1.0, "wheel_hinge": 1.0})
    damping = {m.joint(j).name: float(m.dof_damping[m.jnt_dofadr[j]]) for j in range(m.njnt)}
    assert damping.pop("pitch") == pytest.approx(p.mu_phi, rel=1e-12)
    assert all(v == 0.0 for v in damping.values()), damping
    assert m.tendon_damping[m.tendon("wheel_absolute").id] == pytest.approx(p.mu_theta, rel=1e-12)
    # the hub's dry friction is frictionloss on the hinge it acts on, and nowhere else (cogging and the static
    # value are the adapter's, per step: tests/test_hub_friction.py)
    friction = {m.joint(j).name: float(m.dof_frictionloss[m.jnt_dofadr[j]]) for j in range(m.njnt)}
    assert friction.pop("wheel_hinge") == pytest.approx(p.hub_coulomb_Nm, rel=1e-12)
    assert all(v == 0.0 for v in friction.values()), friction
    assert m.tendon_damping[m.tendon("slip").id] == 0.0
    np.testing.assert_allclose(m.opt.gravity, [0.0, 0.0, -p.g], rtol=1e-12)
    tau = params.controller.tau_full_scale
    np.testing.assert_allclose(m.actuator("hub_motor").ctrlrange, [-tau, tau], rtol=1e-12)


# --- the checked-in files ----------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["unicycle.xml", "scene.xml"])
def test_checked_in_model_holds_table1(name):
    """The MJCF as a user loads it (plain MuJoCo, no adapter) holds the Table 1 defaults."""
    assert_model_uses(mujoco.MjModel.from_xml_path(str(model_path(name))), DEFAULT)


def test_defaults_rebuild_the_checked_in_model_exactly():
    """apply_params with the defaults changes nothing: the file and the parameter defaults are one model."""
    raw = mujoco.MjModel.from_xml_path(str(model_path("scene.xml")))
    built = build_spec(DEFAULT, contact=True).compile()
    for field in ("body_mass", "body_inertia", "body_ipos", "body_pos", "geom_size", "wrap_prm", "dof_damping",
                  "tendon_damping", "actuator_ctrlrange", "actuator_gear"):
        np.testing.assert_array_equal(getattr(built, field), getattr(raw, field), err_msg=field)
    np.testing.assert_array_equal(built.opt.gravity, raw.opt.gravity)


def test_model_has_the_shared_names():
    m = mujoco.MjModel.from_xml_path(str(model_path("unicycle.xml")))
    names = lambda objtype, n: {mujoco.mj_id2name(m, objtype, i) for i in range(n)}  # noqa: E731
    assert {"frame", "wheel"} <= names(mujoco.mjtObj.mjOBJ_BODY, m.nbody)
    assert names(mujoco.mjtObj.mjOBJ_JOINT, m.njnt) == {"slide_x", "slide_z", "pitch", "wheel_hinge"}
    assert names(mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu) == {"hub_motor"}
    assert {"frame_pitch", "frame_pitch_rate", "wheel_angle", "wheel_rate"} <= names(mujoco.mjtObj.mjOBJ_SENSOR,
                                                                                    m.nsensor)
    assert m.key("upright").qpos.tolist() == [0.0, 0.0, 0.0, 0.0]
    # the pitch joint is absolute (a child of the world), the wheel hinge relative (a child of the frame)
    assert m.body(int(m.joint("pitch").bodyid[0])).name == "frame"
    assert m.body(int(m.joint("wheel_hinge").bodyid[0])).name == "wheel"
    assert m.body("wheel").parentid[0] == m.body("frame").id


# --- read-back: the numbers MuJoCo uses are the parameters in use ------------------------------------------
@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("which", ["defaults", "nondefault-file"])
def test_model_reads_back_the_parameters_in_use(variant, which, nondefault):
    params = DEFAULT if which == "defaults" else nondefault
    plant = make_plant(variant, params)
    assert_model_uses(plant.model, params)
    assert plant.substeps * plant.model.opt.timestep == pytest.approx(params.controller.dt, rel=1e-12)


def test_nondefault_file_really_differs(nondefault):
    """Guard for the read-back test: the file changes every plant key (so no default can hide)."""
    assert all(getattr(nondefault.plant, k) != v for k, v in DEFAULT.plant.as_dict().items())


# --- hidden defaults, each read back and shown off ---------------------------------------------------------
@pytest.mark.parametrize("variant", VARIANTS)
def test_no_hidden_joint_or_body_physics(variant):
    m = make_plant(variant, DEFAULT).model
    np.testing.assert_array_equal(m.dof_armature, 0.0)  # no rotor inertia added to any joint
    np.testing.assert_array_equal(m.dof_frictionloss, 0.0)  # no dry friction
    np.testing.assert_array_equal(m.jnt_stiffness, 0.0)  # no joint springs
    np.testing.assert_array_equal(m.tendon_stiffness, 0.0)
    np.testing.assert_array_equal(m.dof_dampingpoly, 0.0)  # MuJoCo 4 polynomial damping: linear only
    np.testing.assert_array_equal(m.tendon_dampingpoly, 0.0)
    np.testing.assert_array_equal(m.jnt_limited, False)  # no joint limits (the frame swings through 180 deg)
    np.testing.assert_array_equal(m.tendon_limited, False)
    np.testing.assert_array_equal(m.body_gravcomp, 0.0)  # no gravity compensation
    assert m.opt.density == 0.0 and m.opt.viscosity == 0.0  # no fluid forces
    np.testing.assert_array_equal(m.opt.wind, 0.0)
    assert m.opt.disableflags == 0  # nothing switched off (gravity, damping, equality, ... all in force)
    assert not m.opt.enableflags & mujoco.mjtEnableBit.mjENBL_SLEEP  # bodies never put to sleep
    assert not m.opt.enableflags & mujoco.mjtEnableBit.mjENBL_OVERRIDE  # no global contact override
    # the hub motor is a bare torque source: unit gain, no bias, no activation dynamics, gear -1 on the hinge
    act = m.actuator("hub_motor")
    assert act.gainprm[0] == 1.0 and not np.any(act.gainprm[1:]) and not np.any(act.biasprm)
    assert act.dyntype[0] == mujoco.mjtDyn.mjDYN_NONE and act.gear[0] == -1.0
    assert not act.forcelimited[0]


@pytest.mark.parametrize("variant", VARIANTS)
def test_solver_options_set_in_code(variant):
    m = make_plant(variant, DEFAULT).model
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4  # the default Euler damps implicitly
    assert m.opt.timestep == DEFAULT_TIMESTEP
    assert m.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON and m.opt.tolerance == 1e-12
    # Equalities (rolling, clamp): time constant 2 timesteps (MuJoCo's default is 0.02 s), impedance 0.9999
    np.testing.assert_array_equal(m.eq_solref, np.tile([2 * DEFAULT_TIMESTEP, 1.0], (m.neq, 1)))
    np.testing.assert_array_equal(m.eq_solimp[:, :2], 0.9999)
    # frame-ground collision off: no frame geom collides with anything
    frame = m.body("frame").id
    for g in range(m.ngeom):
        if m.geom_bodyid[g] == frame:
            assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0, m.geom(g).name
    if variant == "mujoco":
        assert m.geom("tyre").contype[0] == 0 and m.geom("tyre").conaffinity[0] == 0  # nothing to roll on
        assert "slide_z" not in {m.joint(j).name for j in range(m.njnt)}


def test_contact_settings_in_force():
    """The contact MuJoCo builds uses the tyre's settings, not a mix with the floor's (priority), and the
    elliptic cone; the frame passes through the floor (collision off), touching nothing."""
    plant = make_plant("mujoco-contact", DEFAULT)
    m, d = plant.model, plant.data
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and m.opt.impratio == DEFAULT_IMPRATIO
    tyre, floor = m.geom("tyre").id, m.geom("floor").id
    assert m.geom_solref[floor][0] == 0.02 and m.geom_priority[tyre] > m.geom_priority[floor]  # a default floor
    plant.reset(np.array([0.0, math.pi, 0.0, 0.0]), clamped=False, actuation="paper")  # frame hangs down
    assert d.body("frame").xipos[2] < 0.0  # the frame's centre of mass is under the floor
    assert d.ncon >= 1
    for i in range(d.ncon):
        con = d.contact[i]
        assert set(con.geom) == {tyre, floor}
        assert con.dim == 3  # sliding friction only: no torsional or rolling friction
        assert con.friction[0] == m.geom_friction[tyre][0] == 1.0  # tyre's friction, not max with the floor's
        np.testing.assert_array_equal(con.solref, m.geom_solref[tyre])  # not averaged with the floor's
        np.testing.assert_array_equal(con.solimp, m.geom_solimp[tyre])
        assert m.geom_solref[tyre][0] == 0.002
        assert con.includemargin == 0.0


# --- term-level conformance ---------------------------------------------------------------------------------
def _projection(m: mujoco.MjModel, rw: float) -> np.ndarray:
    """J with q_mj = J (theta, phi): slide_x = rw theta, pitch = phi, wheel_hinge = theta - phi, slide_z const."""
    J = np.zeros((m.nv, 2))
    J[_dof(m, "slide_x")] = [rw, 0.0]
    J[_dof(m, "pitch")] = [0.0, 1.0]
    J[_dof(m, "wheel_hinge")] = [1.0, -1.0]
    return J


def _set_state(m, d, rw, th, ph, thd, phd):
    d.qpos[:] = 0.0
    d.qvel[:] = 0.0
    d.qpos[m.joint("slide_x").qposadr[0]] = rw * th
    d.qpos[m.joint("pitch").qposadr[0]] = ph
    d.qpos[m.joint("wheel_hinge").qposadr[0]] = th - ph
    d.qvel[_dof(m, "slide_x")] = rw * thd
    d.qvel[_dof(m, "pitch")] = phd
    d.qvel[_dof(m, "wheel_hinge")] = thd - phd


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("which", ["defaults", "nondefault-file"])
def test_mass_matrix_and_bias_match_lagrange(variant, which, nondefault):
    """At 100 random states J^T M_mj J and J^T qfrc_bias equal lagrange's M and C + G to ~1e-9 relative, and
    M22 exceeds the paper's by exactly mf rf^2 sin^2(phi), the vertical kinetic energy the paper dropped."""
    params = DEFAULT if which == "defaults" else nondefault
    p = params.plant
    m = build_model(params, contact=VARIANTS[variant])
    d = mujoco.MjData(m)
    J = _projection(m, p.rw)
    # The hub's dry friction and cogging are not in qfrc_bias / qfrc_passive (MuJoCo solves frictionloss as a
    # constraint; the adapter applies cogging per step): the rigid body's terms are those of the plant without them.
    rigid = dataclasses.replace(p, hub_coulomb_Nm=0.0, hub_static_Nm=None, cogging_Nm=0.0)
    lagrange, paper = AnalyticModel(rigid, "lagrange"), AnalyticModel(rigid, "paper")
    rng = np.random.default_rng(20240501)
    full = np.zeros((m.nv, m.nv))
    worst_m = worst_b = 0.0
    for _ in range(100):
        th, ph = rng.uniform(-math.pi, math.pi, 2)
        thd, phd = rng.uniform(-15.0, 15.0, 2)
        _set_state(m, d, p.rw, th, ph, thd, phd)
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, full)
        q, qd = np.array([th, ph]), np.array([thd, phd])
        m_ours = J.T @ full @ J
        b_ours = J.T @ d.qfrc_bias
        m_ref = lagrange.mass_matrix(q)
        b_ref = lagrange.bias(q, qd) + lagrange.gravity(q)
        b_scale = p.mf * p.rf * (p.g + p.rw * phd**2)  # amplitude of C + G at this rate
        worst_m = max(worst_m, np.max(np.abs(m_ours - m_ref)) / np.max(np.abs(m_ref)))
        worst_b = max(worst_b, np.max(np.abs(b_ours - b_ref)) / b_scale)
        assert m_ours[1, 1] - paper.mass_matrix(q)[1, 1] == pytest.approx(
            p.mf * p.rf**2 * math.sin(ph) ** 2, abs=1e-9 * m_ref[1, 1])
        # friction on the absolute rates (Table 1) and nothing else among the passive forces
        np.testing.assert_allclose(J.T @ d.qfrc_passive, -lagrange.friction(qd), rtol=1e-9,
                                   atol=1e-9 * (p.mu_phi + p.mu_theta) * 15.0)
    assert worst_m < 1e-9, worst_m
    assert worst_b < 1e-9, worst_b


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("actuation", ["paper", "motor"])
def test_generalised_force_of_each_actuation(variant, actuation):
    """The torque reaches (theta, phi) as Q = (0, tau) (paper) or (-tau, tau) (motor)."""
    plant = make_plant(variant, DEFAULT)
    m, d = plant.model, plant.data
    J = _projection(m, DEFAULT.plant.rw)
    tau = 7.5
    plant.reset(np.array([0.3, 0.2, 0.0, 0.0]), clamped=False, actuation=actuation)
    plant.advance(tau)  # sets the torque; its generalised force at the state after the step:
    applied = d.qfrc_smooth - d.qfrc_passive + d.qfrc_bias  # qfrc_smooth = passive - bias + applied forces
    np.testing.assert_allclose(J.T @ applied, AnalyticModel.generalized_force(tau, actuation), atol=1e-12)


# --- the adapter --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("variant", VARIANTS)
def test_sensors_report_the_suites_coordinates(variant):
    """The named sensors a controller would read agree with the observation after every control interval
    (the adapter reads qpos and qvel; sensors are evaluated by mj_forward, as a user of the model would)."""
    plant = make_plant(variant, DEFAULT)
    plant.reset(np.array([0.0, 0.5, 0.0, 0.0]), clamped=False, actuation="motor")
    d = plant.data
    for _ in range(50):
        plant.advance(3.0)
        mujoco.mj_forward(plant.model, d)
        obs = plant.observe()
        sensed = [d.sensor(n).data[0] for n in ("wheel_angle", "frame_pitch", "wheel_rate", "frame_pitch_rate")]
        np.testing.assert_allclose(sensed, obs.state, rtol=0, atol=1e-12)
        assert d.sensor("axle_x").data[0] == pytest.approx(obs.x, abs=1e-12)


def test_identical_runs_are_identical():
    a, b = make_plant("mujoco-contact", DEFAULT), make_plant("mujoco-contact", DEFAULT)
    for plant in (a, b):
        plant.reset(np.array([0.0, 0.5, 0.0, 0.0]), clamped=False, actuation="motor")
        for k in range(200):
            plant.advance(math.sin(0.05 * k))
    np.testing.assert_array_equal(a.observe().state, b.observe().state)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"contact": "yes"}, "contact"),
        ({"contact": False, "timestep": -1e-4}, "timestep"),
        ({"contact": False, "timestep": "fast"}, "timestep"),
        ({"contact": False, "integrator": "leapfrog"}, "integrator"),
        ({"contact": True, "cone": "square"}, "cone"),
        ({"contact": True, "impratio": 0.5}, "impratio"),
        ({"contact": True, "wheel_shape": "sphere"}, "wheel_shape"),
    ],
)
def test_bad_options_name_the_option(options, message):
    with pytest.raises(ValueError, match=message):
        MujocoPlant(DEFAULT, **options)


def test_timestep_must_divide_the_control_interval():
    with pytest.raises(ValueError, match=r"timestep.*rate_hz"):
        MujocoPlant(DEFAULT, contact=False, timestep=3e-4)
    with pytest.raises(ValueError, match=r"timestep.*rate_hz = 300"):
        MujocoPlant(DEFAULT.replace(controller={"rate_hz": 300.0}), contact=False)
    assert MujocoPlant(DEFAULT, contact=False, timestep=1e-3).substeps == 1


def test_bad_actuation_is_rejected():
    plant = make_plant("mujoco", DEFAULT)
    with pytest.raises(ValueError, match="actuation"):
        plant.reset(np.zeros(4), clamped=False, actuation="thrusters")


def test_an_unknown_model_file_name_is_a_clear_error():
    from unicycle_xval import model_file

    with pytest.raises(ValueError, match=r"model file 'unicycle\.mjcf': unknown \(expected one of: unicycle\.xml"):
        model_file("unicycle.mjcf")
