"""dm_control (:mod:`unicycle_xval.integrations.dm`): the shipped MJCF as a Composer entity, balanced in an arena whose options
are not the suite's."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from unicycle_xval.judge.compare import run_simulator
from unicycle_xval.core.controller import PDController
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.integrations.pytest_plugin import require
from unicycle_xval.core.scenarios import SCENARIOS

# a test dependency (the extra "dm"): a skip that says so where missing, a failure under CI
require("dm_control.composer", "dm_control is not installed (pip install -e '.[dm]')")
dm = require("unicycle_xval.integrations.dm")

NAMES = {f"unicycle/{n}" for n in (*dm.OBSERVABLES, "axle_x")}
#: the bar on the PD run through the task (implicitfast, 0.5 ms) against lagrange's fig8-closed-loop-motor
#: (max |dphi| [deg]). Measured 0.032 deg (0.016 at 0.25 ms: first order in the step), about 3x under this.
LAGRANGE_BAR_DEG = 0.1


def observe(ts, name):
    return float(ts.observation[f"unicycle/{name}"][0])


def test_the_entity_is_the_shipped_file_as_written():
    entity = dm.Unicycle()
    root = entity.mjcf_model
    assert root.model == "unicycle" and root.option.integrator is None and root.option.timestep is None
    assert [a.name for a in entity.actuators] == ["hub_motor"]
    assert set(entity.joints) == {"slide_x", "slide_z", "pitch", "wheel_hinge"}


def test_the_task_runs_in_an_arena_with_other_options():
    env = dm.balance_environment(time_limit=0.2)
    physics, task = env.physics, env.task
    # the arena's options, not the suite's (RK4, 0.25 ms): attaching the robot changed none of them
    assert physics.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert physics.model.opt.timestep == 5e-4 and physics.model.opt.noslip_iterations == 5
    assert physics.named.model.body_mass["unicycle/frame"] == DEFAULT.plant.mf
    # the physics step divides the control step: Table 3's 1 ms is 2 steps of 0.5 ms
    assert task.control_timestep == DEFAULT.controller.dt and task.physics_timestep == 5e-4
    assert task.physics_steps_per_control_step == 2
    assert task.control_timestep / task.physics_timestep == pytest.approx(2.0, abs=1e-12)
    spec = env.action_spec()
    assert spec.name == "unicycle/hub_motor" and spec.shape == (1,)
    assert spec.minimum[0] == -DEFAULT.controller.tau_full_scale and spec.maximum[0] == DEFAULT.controller.tau_full_scale
    ts = env.reset()
    assert set(ts.observation) == NAMES
    assert abs(observe(ts, "pitch") - math.radians(10.0)) <= math.radians(2.0) and observe(ts, "wheel_angle") == 0
    steps = 0
    while not ts.last():
        ts = env.step([-2.0])
        steps += 1
        assert set(ts.observation) == NAMES
        assert all(np.all(np.isfinite(v)) for v in ts.observation.values())
        assert 0.0 <= ts.reward <= 1.0
    assert steps in (200, 201)  # 0.2 s of 1 ms steps (Composer's time limit compares float times)
    # theta is the wheel's absolute angle: pitch + wheel_hinge; x rolls on the floor with it, x = rw theta
    q = env.physics.named.data.qpos  # reset() recompiled the physics
    assert observe(ts, "wheel_angle") == pytest.approx(q["unicycle/pitch"][0] + q["unicycle/wheel_hinge"][0])
    assert observe(ts, "axle_x") == pytest.approx(DEFAULT.plant.rw * observe(ts, "wheel_angle"), abs=1e-5)


def test_a_control_step_that_is_no_multiple_of_the_physics_step_is_refused():
    with pytest.raises(ValueError, match="Control timestep should be an integer multiple of physics timestep"):
        dm.balance_environment(control_timestep=1.2e-3)


def test_the_pd_loop_balances_it_close_to_the_reference():
    """Table 3's PD through the task from 30 deg (no noise) follows lagrange's fig8-closed-loop-motor to within
    LAGRANGE_BAR_DEG, in this arena's implicitfast at 0.5 ms; it ends upright, with the reward near 1."""
    env = dm.balance_environment(phi0=math.radians(30.0), pitch_noise=0.0)
    ref = run_simulator("lagrange", SCENARIOS["fig8-closed-loop-motor"], DEFAULT)
    ts = env.reset()
    controller = PDController(DEFAULT.controller)
    controller.reset(observe(ts, "pitch"))
    phi, x = [observe(ts, "pitch")], [observe(ts, "axle_x")]
    for _ in range(len(ref.t) - 1):
        _, tau = controller.update(phi[-1])
        ts = env.step([tau])
        phi.append(observe(ts, "pitch"))
        x.append(observe(ts, "axle_x"))
    dphi = math.degrees(float(np.max(np.abs(np.array(phi) - ref.phi))))
    assert dphi < LAGRANGE_BAR_DEG, f"max |dphi| = {dphi:.3g} deg"
    assert float(np.max(np.abs(np.array(x) - ref.x))) < 5e-3  # measured 0.81 mm
    assert abs(phi[-1]) < math.radians(0.1) and ts.reward > 0.99


def test_falling_past_the_holdable_pitch_ends_the_episode():
    env = dm.balance_environment(phi0=math.radians(40.0), pitch_noise=0.0, time_limit=2.0)
    ts = env.reset()
    while not ts.last():
        ts = env.step([0.0])
    assert ts.discount == 0.0 and abs(observe(ts, "pitch")) > env.task.terminate_pitch


def test_the_task_renders_headless_with_no_variable_set():
    """The package's one rendering policy (as the Gymnasium environment and the report's video): with MUJOCO_GL
    unset, dm_control is given the first offscreen backend that works (EGL, else OSMesa) instead of its GLFW
    default, which needs a display; MUJOCO_GL is left unset."""
    import os
    import subprocess
    import sys

    from conftest import require_that

    from unicycle_xval.report import animate

    require_that(animate.available() is None, what=f"an offscreen OpenGL context ({animate.available()})")
    code = ("import os\nfrom unicycle_xval.integrations.dm import balance_environment\n"
            "env = balance_environment(time_limit=0.1)\nenv.reset()\nimage = env.physics.render(48, 64)\n"
            "assert image.shape == (48, 64, 3) and image.std() > 5\nprint('rendered', os.environ.get('MUJOCO_GL'))\n")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env,
                         check=False)
    assert out.returncode == 0 and out.stdout.split()[-2:] == ["rendered", "None"], out.stderr
