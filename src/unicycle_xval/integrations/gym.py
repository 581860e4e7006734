"""A Gymnasium environment on the packaged MJCF: balance the MICYCLE unicycle's frame upright.

Importing this module registers :data:`ENV_ID` (``unicycle_xval/MicycleBalance-v0``)::

    import gymnasium, unicycle_xval.integrations.gym
    env = gymnasium.make("unicycle_xval/MicycleBalance-v0", render_mode="rgb_array")
    # or, without the import: gymnasium.make("unicycle_xval.integrations.gym:unicycle_xval/MicycleBalance-v0")

**The model** is the suite's own ``mujoco`` simulator (``contact=True``: ``mujoco-contact``), built by the same
code, :func:`unicycle_xval.engines.mujoco_model.build_model`: ``models/unicycle.xml`` (``scene.xml`` with the floor) with
the parameters in use written in by name, a 0.25 ms RK4 step, the Newton solver converged to 1e-12, every equality
constraint's time constant 2 x the step, ideal rolling through the tendon equality ``rolling``. Gymnasium's
:class:`~gymnasium.envs.mujoco.MujocoEnv` loads a model from a path; this class overrides its loading
(``_initialize_simulation``) to take that compiled model instead, so the options the raw XML cannot carry (the
robot file has no ``<option>``; an attaching model drops them) are the suite's. ``model_file`` simulates a user's
MJCF as written, as ``--mjcf`` does.

**Time**: one :meth:`~MicycleBalanceEnv.step` is one control interval of Table 3 (1 ms at ``rate_hz`` = 1000),
``frame_skip`` = 4 engine steps of 0.25 ms; the torque is held over the interval (zero-order hold), as in the
suite's loop. ``metadata["render_fps"]`` is 1 / (timestep x frame_skip) = ``rate_hz``, which ``MujocoEnv``
asserts. Registered with ``max_episode_steps`` = 5000: the scenarios' 5 s.

**Observation** ``(theta, phi, theta_dot, phi_dot)`` [rad, rad/s], float64, in the suite's coordinates (SPEC
section 1): ``phi`` the frame pitch from the upward vertical, positive anticlockwise (the frame's centre of mass
towards +x); ``theta`` the wheel's *absolute* angle, ``pitch + wheel_hinge`` (rolling gives x = rw theta).
``info`` carries ``x`` (axle position [m]), ``tau`` (the torque applied [N m]), ``t`` [s] and the reward terms.

**Action** ``(tau,)``: the hub-motor torque [N m], float64, in ``[-tau_full_scale, +tau_full_scale]`` (30 N m for
Table 3, the ``hub_motor``'s ``ctrlrange``); a value outside is clipped to it. ``actuation="paper"`` (default, the
paper's model and the scenarios ``fig8-closed-loop``, ``fig13``, ``fig14``): the torque acts on the frame only,
reacted by the world (``xfrc_applied`` on body ``frame``), Q = (0, tau). ``actuation="motor"``: the actuator
``hub_motor``, frame +tau and wheel -tau, Q = (-tau, tau), what a real hub motor does (``fig8-closed-loop-motor``).

**Start**: at rest, theta = 0, x = 0, phi = ``phi0`` (default 30 deg, the paper's Figs. 7 and 8) plus a uniform
draw in +-``reset_noise_scale`` [rad] (default 0: every episode is the scenario). ``reset(options={"phi0": ...})``
sets one episode's pitch. ``contact=True`` rolls the tyre on the floor of ``scene.xml`` by MuJoCo's frictional
contact, starting at the tyre's static sink (as ``mujoco-contact``); ``clamped=True`` is the Section 7.1 rig
(x = 0, theta = 0: only the frame pitches).

**Reward** per step (each term in ``info``)::

    reward = healthy_reward - pitch_cost_weight * phi^2 - rate_cost_weight * phi_dot^2
             - ctrl_cost_weight * (tau / tau_full_scale)^2

with defaults 1, 1 [1/rad^2], 0.01 [s^2/rad^2] and 0.01: staying up earns 1 per millisecond, less the squared tilt
and rate, less a little for the effort. **Termination**: ``|phi|`` beyond ``terminate_pitch`` [rad], by default
asin(tau_full_scale / (mf g rf)) (42.8 deg for Table 1), past which the saturated motor cannot hold the frame
against gravity even at rest; or a non-finite state. **Truncation**: the registered 5000 steps.

**Rendering**: ``render_mode="rgb_array"`` (or ``"depth_array"``) renders offscreen with MuJoCo's OpenGL, found by
the package's one policy (:func:`unicycle_xval.report.animate.backend`, as for the report's video): the user's
``MUJOCO_GL``, else EGL, else OSMesa, so no variable is needed without a display. The context is made at the first
:meth:`render`, so construction, reset and step never need one; without one :meth:`render` raises a ``RuntimeError`` saying what to set. The ideal
rolling model has no floor (the robot file holds none and the suite adds none); a floor is drawn at z = 0 as a
decoration, which does not touch the physics.

**Reproducing the suite**: :class:`PDBaseline`, the Table 3 controller (:class:`unicycle_xval.core.controller.PDController`)
as a policy, run through this environment reproduces the ``mujoco`` simulator's trajectories
(:func:`unicycle_xval.judge.compare.run_simulator`) *exactly*: max |dphi| = 0.0 (and every state and torque bit for bit)
over the 5 s of ``fig8-closed-loop``, ``fig8-closed-loop-motor`` (``actuation="motor"``) and
``fig14-clamped-30deg`` (``clamped=True``), and with ``contact=True`` against ``mujoco-contact`` on
``fig8-closed-loop`` (``tests/test_gym.py``). There is no difference to explain because nothing differs: the model
is the same compiled model; the reset writes the same joint coordinates (and, on the floor, the same static sink,
found by the same 0.1 s settle) and ``mj_forward``s them as ``MujocoPlant._reset`` does (``mj_resetData`` where it
calls ``mj_resetDataKeyframe``: the ``upright`` key is all zeros); each step writes the same torque into the same
field (``xfrc_applied`` or ``ctrl``) and calls ``mj_step`` with ``nstep`` = 4; and the one extra call,
``MujocoEnv``'s ``mj_rnePostConstraint``, computes accelerations and forces without touching the state. What would
differ: a policy that casts its torque to float32 (Gymnasium's MuJoCo convention, hence the float64 action space
here) moves it by up to 9.5e-7 N m, and the pitch by 1.1e-8 deg on ``fig8-closed-loop``: five times the
``mujoco`` simulator's own 2.4e-9 deg from ``lagrange``.
"""

from __future__ import annotations

import math
import os
from typing import Any

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

from ..core.controller import PDController
from ..engines import planar
from ..engines.mujoco_model import DEFAULT_TIMESTEP, build_model, model_path, rolling_radius
from ..report import animate
from ..core.params import DEFAULT, Params, load_params
from ..core.plant import steps_per_interval
from ..core.scenarios import Scenario

#: The registered id.
ENV_ID = "unicycle_xval/MicycleBalance-v0"
#: Steps of an episode before truncation: the scenarios' 5 s at Table 3's 1 kHz.
MAX_EPISODE_STEPS = 5000
ACTUATIONS = ("paper", "motor")


def holdable_pitch(params: Params) -> float:
    """The largest pitch [rad] at which the saturated motor still holds the frame at rest: tau_full_scale =
    mf g rf sin(phi); pi/2 when the motor can hold it anywhere."""
    p = params.plant
    return math.asin(min(1.0, params.controller.tau_full_scale / (p.mf * p.g * p.rf)))


class MicycleBalanceEnv(MujocoEnv):
    """Balance the frame of the MICYCLE unicycle upright with the hub-motor torque (see the module docstring).

    Keyword arguments: ``phi0`` initial pitch [rad] (30 deg); ``actuation`` ``"paper"`` or ``"motor"``;
    ``contact`` roll on the floor by contact instead of the ideal constraint; ``clamped`` the Section 7.1 rig;
    ``params`` a :class:`~unicycle_xval.core.params.Params` or a parameter file (TOML) path (default Table 1 / Table 3);
    ``model_file`` a user's MJCF simulated as written; ``timestep`` the engine step [s] (0.25 ms; must divide the
    control interval); ``reset_noise_scale`` [rad]; ``terminate_pitch`` [rad] (default :func:`holdable_pitch`);
    the reward weights ``healthy_reward``, ``pitch_cost_weight``, ``rate_cost_weight``, ``ctrl_cost_weight``;
    ``render_mode``, ``width``, ``height``, ``default_camera_config`` as for ``MujocoEnv``.
    """

    metadata = {"render_modes": ["rgb_array", "depth_array"], "render_fps": 1000}  # noqa: RUF012 (Gymnasium's API)

    def __init__(
        self,
        *,
        phi0: float = math.radians(30.0),
        actuation: str = "paper",
        contact: bool = False,
        clamped: bool = False,
        params: Params | str | os.PathLike | None = None,
        model_file: str | os.PathLike | None = None,
        timestep: float = DEFAULT_TIMESTEP,
        reset_noise_scale: float = 0.0,
        terminate_pitch: float | None = None,
        healthy_reward: float = 1.0,
        pitch_cost_weight: float = 1.0,
        rate_cost_weight: float = 0.01,
        ctrl_cost_weight: float = 0.01,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        default_camera_config: dict[str, Any] | None = None,
    ) -> None:
        if actuation not in ACTUATIONS:
            raise ValueError(f"actuation: unknown {actuation!r} (expected one of: {', '.join(ACTUATIONS)})")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: unknown {render_mode!r} (expected one of: "
                             f"{', '.join(self.metadata['render_modes'])})")
        for name, value in (("phi0", phi0), ("reset_noise_scale", reset_noise_scale)):
            if not math.isfinite(value):
                raise ValueError(f"{name}: must be a finite number of radians, got {value!r}")
        self.params = params if isinstance(params, Params) else (DEFAULT if params is None else load_params(params))
        self.phi0, self.actuation, self.contact, self.clamped = float(phi0), actuation, bool(contact), bool(clamped)
        self.model_file = model_file
        self.timestep = float(timestep)
        self.reset_noise_scale = float(reset_noise_scale)
        self.terminate_pitch = holdable_pitch(self.params) if terminate_pitch is None else float(terminate_pitch)
        self.healthy_reward, self.pitch_cost_weight = float(healthy_reward), float(pitch_cost_weight)
        self.rate_cost_weight, self.ctrl_cost_weight = float(rate_cost_weight), float(ctrl_cost_weight)
        self.tau_max = float(self.params.controller.tau_full_scale)
        frame_skip = steps_per_interval(self.timestep, self.params)  # 4: a ValueError if it does not divide
        # An instance's metadata: MujocoEnv asserts render_fps == round(1 / (timestep * frame_skip)).
        self.metadata = {**type(self).metadata, "render_fps": round(1.0 / (self.timestep * frame_skip))}
        path = model_file if model_file is not None else model_path("scene.xml" if contact else "unicycle.xml")
        camera = {"distance": 2.5, "azimuth": 90.0, "elevation": -10.0, "lookat": np.array([0.0, 0.0, 0.45])}
        super().__init__(
            os.path.abspath(path), frame_skip,
            observation_space=spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float64),
            render_mode=render_mode, width=width, height=height,
            default_camera_config=default_camera_config if default_camera_config is not None else camera,
        )
        m = self.model
        self._frame = int(m.body("frame").id)
        self._motor = int(m.actuator("hub_motor").id)
        self._qadr = {j: int(m.joint(j).qposadr[0]) for j in planar.JOINTS if self._has_joint(j)}
        self._vadr = {j: int(m.joint(j).dofadr[0]) for j in planar.JOINTS if self._has_joint(j)}
        # the radius the wheel rolls on: the rolling constraint's (the parameter rw), or the tyre's on the floor
        self.rw = float(m.geom("tyre").size[0]) if self.contact else rolling_radius(m)
        self._configure_constraints()
        self._sink = self._static_sink() if self.contact and not self.clamped else 0.0
        self._episode_phi0 = self.phi0
        self._tau = 0.0

    # --- the model: the suite's own, not the raw XML -------------------------------------------------------------
    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """The suite's compiled model (:func:`build_model`) in place of ``MjModel.from_xml_path``."""
        model = build_model(self.params, contact=self.contact, timestep=self.timestep, model_file=self.model_file)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)  # as MujocoEnv does
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        if not self.contact:  # the robot file has no <visual>: scene.xml's headlight (visual only)
            model.vis.headlight.diffuse[:], model.vis.headlight.ambient[:] = 0.6, 0.3
        return model, mujoco.MjData(model)

    def _set_action_space(self) -> spaces.Box:
        """The hub torque [N m] in the motor's range, float64 (MujocoEnv's default is float32)."""
        low, high = self.model.actuator_ctrlrange[self.model.actuator("hub_motor").id]
        self.action_space = spaces.Box(low=np.array([low]), high=np.array([high]), dtype=np.float64)
        return self.action_space

    def _has_joint(self, name: str) -> bool:
        return mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name) >= 0

    def _configure_constraints(self) -> None:
        """The constraints each reset starts with (``eq_active0``, which ``mj_resetData`` copies), as
        ``MujocoPlant`` sets them: ideal rolling on unless on the floor or clamped; the clamp on the rig (on the
        floor also the axle height, with the tyre's contact off, as the plant does)."""
        m = self.model
        eq = {e: int(m.equality(e).id) for e in ("rolling", "clamp_x", "clamp_wheel")}
        m.eq_active0[eq["rolling"]] = not (self.contact or self.clamped)
        m.eq_active0[eq["clamp_x"]] = m.eq_active0[eq["clamp_wheel"]] = self.clamped
        if self.contact:
            m.eq_active0[int(m.equality("clamp_z").id)] = self.clamped
            if self.clamped:
                tyre = m.geom("tyre").id
                m.geom_contype[tyre] = m.geom_conaffinity[tyre] = 0

    def _static_sink(self) -> float:
        """slide_z [m] at which the tyre carries the weight at rest: stand upright for 0.1 s (50 contact time
        constants), as ``MujocoPlant`` does, so that a reset does not bounce."""
        m, d = self.model, mujoco.MjData(self.model)
        mujoco.mj_resetData(m, d)
        mujoco.mj_step(m, d, nstep=max(1, round(0.1 / m.opt.timestep)))
        return float(d.qpos[self._qadr["slide_z"]])

    # --- Gymnasium -----------------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """A new episode at rest; ``options={"phi0": rad}`` sets this episode's initial pitch."""
        phi0 = (options or {}).get("phi0", self.phi0)
        if not isinstance(phi0, (int, float)) or isinstance(phi0, bool) or not math.isfinite(phi0):
            raise ValueError(f"reset options: phi0 must be a finite number of radians, got {phi0!r}")
        self._episode_phi0 = float(phi0)
        return super().reset(seed=seed, options=options)

    def reset_model(self) -> np.ndarray:
        noise = self.reset_noise_scale
        phi = self._episode_phi0 + (self.np_random.uniform(-noise, noise) if noise else 0.0)
        qpos, qvel = np.zeros(self.model.nq), np.zeros(self.model.nv)
        for joint, (pos, vel) in planar.to_joints(self.rw, 0.0, phi, 0.0, 0.0).items():
            if joint in self._qadr:
                qpos[self._qadr[joint]], qvel[self._vadr[joint]] = pos, vel
        if "slide_z" in self._qadr:
            qpos[self._qadr["slide_z"]] = self._sink
        self._tau = 0.0
        self.set_state(qpos, qvel)
        return self._get_obs()

    def step(self, action):
        tau = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -self.tau_max, self.tau_max))
        self._tau = tau
        ctrl = np.zeros(self.model.nu)
        if self.actuation == "motor":
            ctrl[self._motor] = tau
        else:
            self.data.xfrc_applied[self._frame, 4] = tau  # a torque about +y on the frame, reacted by the world
        self.do_simulation(ctrl, self.frame_skip)
        obs = self._get_obs()
        phi, phi_dot = obs[1], obs[3]
        terms = {"reward_healthy": self.healthy_reward, "reward_pitch": -self.pitch_cost_weight * phi**2,
                 "reward_rate": -self.rate_cost_weight * phi_dot**2,
                 "reward_ctrl": -self.ctrl_cost_weight * (tau / self.tau_max) ** 2}
        finite = bool(np.all(np.isfinite(obs)))
        terminated = not finite or abs(phi) > self.terminate_pitch
        reward = float(sum(terms.values())) if finite else 0.0
        if not finite:  # keep the observation inside its space's contract (finite floats)
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        return obs, reward, terminated, False, {**self._info(), **terms}

    def _get_obs(self) -> np.ndarray:
        d, q, v = self.data, self._qadr, self._vadr
        return planar.from_joints(float(d.qpos[q["pitch"]]), float(d.qpos[q["wheel_hinge"]]),
                                  float(d.qvel[v["pitch"]]), float(d.qvel[v["wheel_hinge"]]))

    def _info(self) -> dict[str, float]:
        return {"x": float(self.data.qpos[self._qadr["slide_x"]]), "tau": self._tau, "t": float(self.data.time)}

    def _get_reset_info(self) -> dict[str, float]:
        return self._info()

    def render(self):
        """An image of the current state (``render_mode`` ``rgb_array``: (height, width, 3) uint8). Makes the
        OpenGL context at the first call; a ``RuntimeError`` saying what to set when there is none."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode: make the env with "
                                  "render_mode='rgb_array'")
            return None
        renderer = self.mujoco_renderer
        given = os.environ.get("MUJOCO_GL")
        try:
            if given is None:  # the package's policy (report.animate.backend): EGL, else OSMesa, as for the video
                os.environ["MUJOCO_GL"] = animate.backend()
            viewer = renderer._get_viewer(render_mode=self.render_mode)
        except Exception as exc:  # no OpenGL backend or context: only rendering needs one
            raise RuntimeError(
                f"{ENV_ID}: cannot render {self.render_mode!r}: no OpenGL context "
                f"(MUJOCO_GL={given or '<unset>'}; {type(exc).__name__}: {' '.join(str(exc).split())}). "
                "Offscreen rendering without a display needs MUJOCO_GL=egl (libEGL, e.g. Mesa's) or "
                "MUJOCO_GL=osmesa (libOSMesa); unset, the first of them that works is used") from exc
        finally:
            if given is None:
                os.environ.pop("MUJOCO_GL", None)  # the process's environment as the user left it
        viewer.make_context_current()  # another env's viewer may have taken (or freed) the current context
        viewer.vopt.geomgroup[3] = 1  # the tyre (group 3, as MuJoCo Menagerie puts collision geoms)
        viewer.cam.lookat[0] = self.data.qpos[self._qadr["slide_x"]]  # follow the axle along the floor
        if not self.contact:  # the ideal-rolling model has no floor: draw one (decoration only)
            viewer.add_marker(type=mujoco.mjtGeom.mjGEOM_PLANE, size=np.array([3.0, 3.0, 0.05]),
                              pos=np.zeros(3), rgba=np.array([0.25, 0.35, 0.45, 1.0]))
        return renderer.render(self.render_mode)

    @classmethod
    def from_scenario(cls, scenario: Scenario, **kwargs: Any) -> MicycleBalanceEnv:
        """The environment of one of the suite's scenarios (:data:`unicycle_xval.core.scenarios.SCENARIOS`): its initial
        pitch, actuation and rig; ``kwargs`` for the rest (``contact``, ``params``, ``render_mode``...)."""
        return cls(phi0=scenario.phi0_rad, actuation=scenario.actuation, clamped=scenario.clamped, **kwargs)


class PDBaseline:
    """The Table 3 PD loop (:class:`~unicycle_xval.core.controller.PDController`) as a policy: observation in, the
    action ``(tau,)`` out. Call :meth:`reset` with the episode's first observation (e_{-1} = e_0: no derivative
    kick), then the policy once per step, as the suite's loop does."""

    def __init__(self, params: Params = DEFAULT) -> None:
        self.controller = PDController(params.controller)

    def reset(self, observation: np.ndarray) -> None:
        self.controller.reset(float(observation[1]))

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        _, tau = self.controller.update(float(observation[1]))
        return np.array([tau])


def register() -> None:
    """Register :data:`ENV_ID` with Gymnasium (done on import; again is harmless)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point=f"{__name__}:MicycleBalanceEnv",
                           max_episode_steps=MAX_EPISODE_STEPS)


register()
