"""The Gymnasium environment (:mod:`unicycle_xval.integrations.gym`): Gymnasium's own checker, the suite's trajectories
reproduced through it by the Table 3 PD baseline, rendering where OpenGL works and construction where it does
not."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest

from unicycle_xval.judge.compare import run_simulator
from unicycle_xval.engines.mujoco_model import DEFAULT_TIMESTEP
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.integrations.pytest_plugin import require
from unicycle_xval.core.scenarios import SCENARIOS

# test dependencies (the extra "gym"): a skip that says so where missing, a failure under CI
gymnasium = require("gymnasium", "gymnasium is not installed (pip install -e '.[gym]')")
require("gymnasium.envs.mujoco", "Gymnasium's MuJoCo environments need imageio (pip install 'gymnasium[mujoco]')")
check_env = require("gymnasium.utils.env_checker").check_env
ug = require("unicycle_xval.integrations.gym")

#: The bar on the PD baseline through the environment against the ``mujoco`` simulator (max |dphi| [deg]). Measured:
#: 0.0 on every scenario run here (the same compiled model, the same calls to MuJoCo); float32 actions would give
#: 1.1e-8 deg. 1e-12 deg is round-off, far below the simulator's own 2.4e-9 deg from lagrange.
REPRODUCTION_BAR_DEG = 1e-12


def run_pd(env, scenario):
    """The Table 3 PD loop through ``env`` for the scenario's length: states (N+1, 4), axle x (N+1,), torques."""
    policy = ug.PDBaseline(DEFAULT)
    obs, info = env.reset(seed=0)
    policy.reset(obs)
    states, xs, taus = [obs], [info["x"]], []
    for _ in range(scenario.samples(DEFAULT.controller.rate_hz)):
        action = policy(obs) if scenario.control else np.zeros(1)
        obs, reward, terminated, _, info = env.step(action)
        assert np.isfinite(reward) and not terminated
        states.append(obs), xs.append(info["x"]), taus.append(info["tau"])
    return np.array(states), np.array(xs), np.array(taus)


def test_it_is_registered_and_registering_again_is_harmless():
    assert ug.ENV_ID == "unicycle_xval/MicycleBalance-v0"
    spec = gymnasium.spec(ug.ENV_ID)
    assert spec.entry_point == "unicycle_xval.integrations.gym:MicycleBalanceEnv" and spec.max_episode_steps == 5000
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # Gymnasium warns when an id is overridden
        ug.register()
    assert gymnasium.spec(ug.ENV_ID) is spec


# The checker's advice, declined on purpose: the action is the torque in N m (the suite's unit, so a policy's
# numbers mean what the paper's do), and angles and rates are unbounded.
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space:UserWarning")
@pytest.mark.filterwarnings("ignore:.*observation space m..imum value is:UserWarning")
def test_passes_gymnasiums_env_checker():
    env = gymnasium.make(ug.ENV_ID)
    check_env(env.unwrapped, skip_render_check=True)  # rendering: test_renders_rgb_array_where_egl_works
    env.close()


def test_spaces_timing_and_coordinates():
    env = ug.MicycleBalanceEnv()
    assert env.frame_skip == 4 and env.model.opt.timestep == DEFAULT_TIMESTEP
    assert env.model.opt.integrator == ug.mujoco.mjtIntegrator.mjINT_RK4
    assert env.dt == pytest.approx(DEFAULT.controller.dt) and env.metadata["render_fps"] == 1000
    assert env.action_space.shape == (1,) and env.action_space.dtype == np.float64
    tau = DEFAULT.controller.tau_full_scale
    assert env.action_space.low[0] == -tau and env.action_space.high[0] == tau
    assert env.observation_space.shape == (4,) and env.observation_space.dtype == np.float64
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(obs, [0.0, math.radians(30.0), 0.0, 0.0])
    assert info["x"] == 0.0 and env.terminate_pitch == pytest.approx(math.radians(42.81), abs=1e-4)
    obs, *_ = env.step([0.0])
    # theta is the wheel's absolute angle (pitch + wheel_hinge); rolling: x = rw theta
    d, m = env.data, env.model
    assert obs[0] == d.qpos[m.joint("pitch").qposadr[0]] + d.qpos[m.joint("wheel_hinge").qposadr[0]]
    assert env.unwrapped._info()["x"] == pytest.approx(DEFAULT.plant.rw * obs[0], abs=1e-9)
    obs, _ = env.reset(options={"phi0": -0.1})
    assert obs[1] == -0.1
    with pytest.raises(ValueError, match="actuation: unknown 'wheel'"):
        ug.MicycleBalanceEnv(actuation="wheel")
    with pytest.raises(ValueError, match="timestep: 0.0003 s does not divide the control interval"):
        ug.MicycleBalanceEnv(timestep=3e-4)


def test_reward_and_termination():
    env = ug.MicycleBalanceEnv(phi0=0.1)
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step([5.0])
    assert reward == pytest.approx(1.0 - obs[1] ** 2 - 0.01 * obs[3] ** 2 - 0.01 * (5.0 / 30.0) ** 2)
    assert reward == pytest.approx(sum(v for k, v in info.items() if k.startswith("reward_")))
    assert not terminated and not truncated and info["tau"] == 5.0
    _, _, _, _, info = env.step([1e3])
    assert info["tau"] == 30.0  # clipped to the motor's range
    env = ug.MicycleBalanceEnv(phi0=math.radians(50.0))  # beyond what the saturated motor can hold
    env.reset(seed=0)
    assert env.step([30.0])[2]
    limited = gymnasium.make(ug.ENV_ID, phi0=0.0)
    limited.reset(seed=0)
    steps = sum(1 for _ in iter(lambda: limited.step([0.0])[3], True))
    assert steps + 1 == 5000  # truncated after the scenarios' 5 s


def test_reset_noise_is_seeded():
    env = ug.MicycleBalanceEnv(reset_noise_scale=0.05)
    a, _ = env.reset(seed=3)
    b, _ = env.reset(seed=3)
    c, _ = env.reset(seed=4)
    assert a[1] == b[1] != c[1] and abs(a[1] - math.radians(30.0)) <= 0.05


@pytest.mark.parametrize("name, contact", [("fig8-closed-loop", False), ("fig8-closed-loop-motor", False),
                                           ("fig14-clamped-30deg", False), ("fig8-closed-loop", True)])
def test_the_pd_baseline_reproduces_the_mujoco_simulator(name, contact):
    """The Table 3 PD through the environment follows the suite's ``mujoco`` simulator (``mujoco-contact`` with
    ``contact=True``) on the scenario to round-off: measured max |dphi| = 0.0 deg, max |dx| = 0.0 m."""
    scenario = SCENARIOS[name]
    simulator = "mujoco-contact" if contact else "mujoco"
    ref = run_simulator(simulator, scenario, DEFAULT)
    env = ug.MicycleBalanceEnv.from_scenario(scenario, contact=contact, terminate_pitch=math.inf)
    states, xs, taus = run_pd(env, scenario)
    dphi_deg = math.degrees(float(np.max(np.abs(states[:, 1] - ref.phi))))
    assert dphi_deg <= REPRODUCTION_BAR_DEG, f"max |dphi| = {dphi_deg:.3g} deg"
    assert np.max(np.abs(states - ref.state)) <= 1e-12 and np.max(np.abs(xs - ref.x)) <= 1e-12
    np.testing.assert_allclose(taus, ref.tau[:-1], rtol=0, atol=1e-12)


def _probe(code: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=300, env={**os.environ, **env}, check=False)


_RENDER = """
    import gymnasium, numpy as np, unicycle_xval.integrations.gym as ug
    from gymnasium.utils.env_checker import check_env
    env = gymnasium.make(ug.ENV_ID, render_mode="rgb_array", width=160, height=120)
    check_env(env.unwrapped)  # with its render checks: every declared render mode, through the spec
    env.reset(seed=0)
    env.step([0.0])
    image = env.render()
    assert image.shape == (120, 160, 3) and image.dtype == np.uint8, (image.shape, image.dtype)
    assert image.std() > 5, "a blank image"
    env.close()
    print("rendered")
"""


def test_renders_rgb_array_where_egl_works():
    """Offscreen through EGL, no display (MUJOCO_GL=egl, Mesa here), including the env checker's render checks;
    skipped where no EGL context can be made."""
    probe = _probe("from mujoco.egl import GLContext; GLContext(8, 8).make_current()", MUJOCO_GL="egl")
    from conftest import require_that

    require_that(probe.returncode == 0, what="an EGL OpenGL context (MUJOCO_GL=egl needs libEGL, e.g. Mesa's): "
                 + (probe.stderr.strip().splitlines() or ["?"])[-1])
    out = _probe(_RENDER, MUJOCO_GL="egl")
    assert out.returncode == 0 and "rendered" in out.stdout, out.stderr


def test_renders_headless_with_no_variable_set():
    """The package's one rendering policy (as the report's video): with MUJOCO_GL unset the environment finds an
    offscreen context by itself (EGL, else OSMesa), check_env's render checks included, and leaves MUJOCO_GL unset."""
    from conftest import require_that

    from unicycle_xval.report import animate

    require_that(animate.available() is None, what=f"an offscreen OpenGL context ({animate.available()})")
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    code = textwrap.dedent(_RENDER) + "import os; print(os.environ.get('MUJOCO_GL'))\n"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env,
                         check=False)
    assert out.returncode == 0 and out.stdout.split()[-2:] == ["rendered", "None"], out.stderr


def test_without_an_opengl_context_only_render_fails():
    """MUJOCO_GL=disable: MuJoCo loads no GL at all. The environment builds, resets and steps; render() raises a
    RuntimeError that says what to set."""
    out = _probe("""
        import gymnasium, unicycle_xval.integrations.gym as ug
        env = gymnasium.make(ug.ENV_ID, render_mode="rgb_array")
        env.reset(seed=0)
        env.step([1.0])
        try:
            env.render()
        except RuntimeError as exc:
            print("RuntimeError:", exc)
    """, MUJOCO_GL="disable")
    assert out.returncode == 0, out.stderr
    assert "RuntimeError: unicycle_xval/MicycleBalance-v0: cannot render 'rgb_array': no OpenGL context" in out.stdout
    assert "MUJOCO_GL=egl" in out.stdout
