"""The MJCF as a reusable model, outside the adapter: Menagerie's 1 s smoke test with no MuJoCo warning, loading
on its own, and attaching into another model (MjSpec attach and, if installed, dm_control's PyMJCF)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from unicycle_xval.engines.mujoco_model import build_model, build_spec, model_path
from unicycle_xval.core.params import DEFAULT


def _step_randomly(m: mujoco.MjModel, d: mujoco.MjData, seconds: float, seed: int = 0) -> None:
    """Menagerie-style: random controls inside each actuator's range, a new draw every 10 ms."""
    rng = np.random.default_rng(seed)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    per_draw = max(1, round(0.01 / m.opt.timestep))
    for _ in range(round(seconds / m.opt.timestep / per_draw)):
        d.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(m, d, nstep=per_draw)


def _assert_no_warnings(d: mujoco.MjData) -> None:
    raised = {mujoco.mjtWarning(i).name: d.warning[i].number for i in range(len(d.warning)) if d.warning[i].number}
    assert not raised, f"MuJoCo warnings: {raised}"
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))


def test_scene_simulates_one_second_under_random_controls_without_warnings():
    m = mujoco.MjModel.from_xml_path(str(model_path("scene.xml")))  # the file's own options, as a user gets it
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("upright").id)
    d.joint("pitch").qpos[0] = 0.2
    _step_randomly(m, d, 1.0)
    assert d.time == pytest.approx(1.0)
    _assert_no_warnings(d)
    assert d.ncon >= 1  # still standing on the floor, not fallen through it
    assert abs(d.joint("slide_z").qpos[0]) < 1e-4


@pytest.mark.parametrize("contact", [False, True], ids=["rolling", "contact"])
def test_built_models_simulate_without_warnings(contact):
    m = build_model(DEFAULT, contact=contact)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("upright").id)
    _step_randomly(m, d, 1.0, seed=1)
    _assert_no_warnings(d)


def test_robot_file_loads_on_its_own():
    """unicycle.xml alone (no floor) compiles and simulates in plain MuJoCo: it falls freely under gravity."""
    m = mujoco.MjModel.from_xml_path(str(model_path("unicycle.xml")))
    assert (m.opt.timestep, m.opt.integrator) == (0.002, mujoco.mjtIntegrator.mjINT_EULER)  # states no option
    m.opt.timestep, m.opt.integrator = 2.5e-4, mujoco.mjtIntegrator.mjINT_RK4  # what the adapter sets
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    com0 = d.subtree_com[m.body("frame").id].copy()
    _step_randomly(m, d, 0.5)
    mujoco.mj_forward(m, d)
    _assert_no_warnings(d)
    fall = com0[2] - d.subtree_com[m.body("frame").id][2]
    assert fall == pytest.approx(0.5 * DEFAULT.plant.g * 0.5**2, rel=1e-9)  # gravity 9.81 (MuJoCo's default)


def test_writes_back_to_xml_that_reloads_identically():
    """A parameter set's model can be saved as MJCF (MjSpec.to_xml) and reloaded by anyone."""
    params = DEFAULT.replace(plant={"mf": 20.0, "rw": 0.22})
    spec = build_spec(params, contact=False)
    first = spec.compile()
    again = mujoco.MjModel.from_xml_string(spec.to_xml())
    for field in ("body_mass", "body_inertia", "body_ipos", "body_pos", "wrap_prm", "dof_damping",
                  "tendon_damping", "eq_active0"):
        np.testing.assert_allclose(getattr(again, field), getattr(first, field), rtol=1e-12, err_msg=field)


def test_attaches_into_another_model_with_mjspec():
    """Attach the robot file into a parent world with a prefix: it keeps its names and bodies and rolls on the
    parent's floor, and imposes none of its own options on the parent (it has none, Menagerie style)."""
    parent = mujoco.MjSpec()
    parent.modelname = "park"
    parent.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05])
    site = parent.worldbody.add_frame(pos=[1.0, 2.0, 0.0])
    child = mujoco.MjSpec.from_file(str(model_path("unicycle.xml")))
    parent.attach(child, prefix="uni_", frame=site)
    import warnings

    parent.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST  # a parent with options of its own
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "keeping parent value" warning: nothing conflicts
        m = parent.compile()
    assert m.opt.timestep == 0.002 and m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.body("uni_frame").mass[0] == DEFAULT.plant.mf and m.body("uni_wheel").mass[0] == DEFAULT.plant.mw
    assert m.actuator("uni_hub_motor").id >= 0 and m.equality("uni_rolling").id >= 0
    m.opt.timestep, m.opt.integrator = 2.5e-4, mujoco.mjtIntegrator.mjINT_RK4  # what the adapter does
    d = mujoco.MjData(m)
    d.joint("uni_pitch").qpos[0] = 0.1
    _step_randomly(m, d, 0.5, seed=2)
    _assert_no_warnings(d)
    assert d.body("uni_frame").xpos[1] == pytest.approx(2.0)  # placed by the parent's frame
    assert d.ncon >= 1 and abs(d.joint("uni_slide_z").qpos[0]) < 1e-4  # standing on the parent's ground


def _dm_control_mjcf():
    """dm_control's PyMJCF: a declared test dependency, so required under CI (a skip there would hide a broken
    model); elsewhere a missing one is a skip that says so."""
    from conftest import require

    return require("dm_control.mjcf", why="attaching the MJCF into a dm_control arena")


def test_attaches_with_dm_control_pymjcf_into_an_arena_with_other_options():
    """dm_control attaches the robot into an arena whose own <option> differs (implicitfast): the robot states no
    option, so nothing conflicts (a robot file with <option integrator="RK4"> raises "Conflicting values")."""
    mjcf = _dm_control_mjcf()
    robot = mjcf.from_path(str(model_path("unicycle.xml")))
    arena = mjcf.RootElement(model="arena")
    arena.option.integrator = "implicitfast"
    arena.option.timestep = 0.001
    arena.worldbody.add("geom", name="ground", type="plane", size=[0, 0, 0.05])
    arena.attach(robot)
    physics = mjcf.Physics.from_mjcf_model(arena)
    assert physics.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST  # the arena's, undisturbed
    assert physics.named.model.body_mass["unicycle/frame"] == DEFAULT.plant.mf
    physics.named.data.qpos["unicycle/pitch"] = 0.1
    rng = np.random.default_rng(3)
    for _ in range(500):
        physics.named.data.ctrl["unicycle/hub_motor"] = rng.uniform(-30.0, 30.0)
        physics.step()
    _assert_no_warnings(physics.data.ptr)
    assert abs(physics.named.data.qpos["unicycle/slide_z"][0]) < 1e-4


@pytest.mark.parametrize("name", ["unicycle.xml", "scene.xml"])
def test_the_model_files_are_valid_xml_to_every_parser(name):
    """expat (ElementTree), libxml2 (lxml) and dm_control's mjcf.from_path all read the files (a "--" inside a
    comment once made lxml and dm_control refuse scene.xml)."""
    import xml.etree.ElementTree as ET

    from conftest import require

    lxml = require("lxml.etree", why="libxml2 as a second XML parser")
    path = model_path(name)
    ET.parse(path)
    lxml.parse(str(path))
    _dm_control_mjcf().from_path(str(path))


def test_a_thin_disk_wheel_of_any_mass_compiles():
    """The fuzzer's case: Table 1's disk ratio on a 4.069 kg wheel rounded the scaled out-of-plane inertias an ulp
    below the triangle inequality and MuJoCo refused the model; every scaled inertia now satisfies it."""
    import numpy as np

    from unicycle_xval.core.params import DEFAULT
    from unicycle_xval.core.simulators import make_plant
    from unicycle_xval.engines.mujoco_model import _scaled_inertia

    for mw, iw in ((4.069, 0.084), (37.25, 0.6187), (10.82, 0.1117)):
        x, y, z = _scaled_inertia(np.array([0.5, 1.0, 0.5]), iw)
        assert x + z >= y == iw and abs(x - z) < 1e-15 * max(1.0, y)
        with make_plant("mujoco", DEFAULT.replace(plant={"mw": mw, "Iw": iw})) as plant:
            assert plant.observe().state.shape == (4,)
