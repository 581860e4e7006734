"""dm_control: the packaged MJCF as a Composer entity, and a balance task in an arena with other options.

The point is reuse: :class:`Unicycle` is ``models/unicycle.xml`` exactly as shipped, read by PyMJCF
(``mjcf.from_path``), not the suite's rebuilt model. The robot file has no ``<option>`` (Menagerie style), so it
attaches into any arena without a conflict and runs under the arena's options; :class:`BalanceArena` deliberately
differs from the suite's (``implicitfast`` instead of RK4, a 0.5 ms step instead of 0.25 ms, Composer's default
elliptic cones with 5 noslip iterations, MuJoCo's default solver tolerance), and the wheel rolls on its floor by
frictional contact (the file's tyre), as ``mujoco-contact`` does. The suite's equalities (``rolling``,
``clamp_x``, ``clamp_wheel``) stay inactive as in the file.

::

    from dm_control import composer
    from unicycle_xval.integrations.dm import balance_environment
    env = balance_environment()            # composer.Environment: BalanceTask(Unicycle()) in BalanceArena()
    timestep = env.reset()
    timestep.observation["unicycle/pitch"]

**Observables** (each enabled, named ``unicycle/<name>`` in an environment's observation): ``pitch`` (phi [rad]),
``pitch_rate`` (phi_dot [rad/s]), ``wheel_angle`` (theta, the wheel's *absolute* angle [rad]) and ``wheel_rate``
(theta_dot [rad/s]) in the suite's coordinates (SPEC section 1), read from the file's own sensors
``frame_pitch``, ``frame_pitch_rate``, ``wheel_angle``, ``wheel_rate``; plus ``axle_x`` [m].

**Action**: the ``hub_motor`` control, the hub torque [N m] within its ``ctrlrange`` (+-30 N m, ``tau_full_scale``),
motor actuation (frame +tau, wheel -tau): what a real hub motor does, and what an attached robot offers.

**Task** (:class:`BalanceTask`): the control step is Table 3's 1 ms (``1 / rate_hz``) unless given, and must be a
whole multiple of the physics step (Composer raises otherwise). Each episode starts at rest with the tyre on the
floor, theta = 0 and phi = ``phi0`` (default 10 deg) plus a uniform draw in +-``pitch_noise`` [rad] (default 2 deg).
**Reward** in [0, 1], in the style of dm_control's cart-pole::

    upright = (1 + cos(phi)) / 2
    small_control = (4 + tolerance(tau / tau_max, margin=1, value_at_margin=0, sigmoid="quadratic")) / 5
    small_rate = (1 + tolerance(phi_dot, margin=5 rad/s)) / 2
    reward = upright * small_control * small_rate

The episode ends (discount 0) once ``|phi|`` passes asin(tau_full_scale / (mf g rf)) (42.8 deg for Table 1):
past it the saturated motor cannot hold the frame.

**How close to the suite** (the Table 3 PD run through the task from 30 deg, no noise, 5 s, against the
``lagrange`` reference's ``fig8-closed-loop-motor``; ``tests/test_dm.py`` holds the first to 0.1 deg): in this
arena (``implicitfast``, 0.5 ms) max |dphi| = 0.032 deg and max |dx| = 0.81 mm; 0.016 deg / 0.40 mm at 0.25 ms
(first order in the step, the semi-implicit integrator's error); Euler at 0.5 ms 0.033 deg; the suite's own
options in this arena (RK4, 0.25 ms) 1.9e-4 deg / 0.012 mm, next to ``mujoco-contact``'s 1.2e-4 deg (what remains
is the arena's noslip iterations and default solver tolerance, and a start with the tyre touching the floor rather
than at its static sink). So the shipped file carries the physics; the options decide the accuracy.
"""

from __future__ import annotations

import math
import os
import sys

import mujoco  # noqa: F401 - first, so that importing report.animate leaves MUJOCO_GL as the user set it
import numpy as np

from ..report import animate


def _import_dm_control() -> None:
    """dm_control picks its GL backend once, when first imported, from ``MUJOCO_GL`` (unset: GLFW, which needs a
    display). The package's one rendering policy (:func:`unicycle_xval.report.animate.backend`: the user's
    ``MUJOCO_GL``, else EGL, else OSMesa) decides it here, and the process's environment is left as it was."""
    if os.environ.get("MUJOCO_GL") is not None or "dm_control" in sys.modules:
        return
    try:
        os.environ["MUJOCO_GL"] = animate.backend()
    except animate.RenderUnavailable:
        return  # no offscreen context at all: dm_control says so when asked to render
    try:
        import dm_control._render  # noqa: F401 - reads MUJOCO_GL now
    finally:
        os.environ.pop("MUJOCO_GL", None)


_import_dm_control()

from dm_control import composer, mjcf  # noqa: E402
from dm_control.composer.observation import observable  # noqa: E402
from dm_control.utils import rewards  # noqa: E402

from .. import model_file as installed_model  # noqa: E402
from ..core.params import DEFAULT, Params  # noqa: E402


class Unicycle(composer.Entity):
    """The MICYCLE unicycle of ``models/unicycle.xml`` (or ``model_file``, a copy with the same names) as a
    Composer entity. Its joints ``slide_x``, ``slide_z``, ``pitch``, ``wheel_hinge`` (qpos = x, axle height - rw,
    phi, theta - phi) and the actuator ``hub_motor`` are reached through :attr:`joints` and :attr:`actuators`."""

    def _build(self, model_file: str | os.PathLike | None = None, name: str | None = None) -> None:
        path = installed_model("unicycle.xml") if model_file is None else model_file
        self._mjcf_root = mjcf.from_path(os.fspath(path))
        if name:
            self._mjcf_root.model = name

    def _build_observables(self) -> UnicycleObservables:
        return UnicycleObservables(self)

    @property
    def mjcf_model(self) -> mjcf.RootElement:
        return self._mjcf_root

    @property
    def actuators(self) -> tuple:
        return (self._mjcf_root.find("actuator", "hub_motor"),)

    @property
    def joints(self) -> dict:
        return {n: self._mjcf_root.find("joint", n) for n in ("slide_x", "slide_z", "pitch", "wheel_hinge")}

    def sensor(self, name: str):
        return self._mjcf_root.find("sensor", name)

    def set_state(self, physics: mjcf.Physics, *, theta: float = 0.0, phi: float = 0.0, theta_dot: float = 0.0,
                  phi_dot: float = 0.0, height: float = 0.0) -> None:
        """Place the unicycle at a state in the suite's coordinates, rolling: x = rw theta, ``height`` the axle's
        above rw (0: the tyre just touches a floor at z = 0)."""
        rw = float(physics.bind(self._mjcf_root.find("geom", "tyre")).size[0])
        j = self.joints
        for name, pos, vel in (("slide_x", rw * theta, rw * theta_dot), ("slide_z", height, 0.0),
                               ("pitch", phi, phi_dot), ("wheel_hinge", theta - phi, theta_dot - phi_dot)):
            b = physics.bind(j[name])
            b.qpos, b.qvel = pos, vel


class UnicycleObservables(composer.Observables):
    """pitch, pitch_rate, wheel_angle, wheel_rate (suite coordinates) and axle_x, from the model's sensors."""

    def _sensor(self, name: str) -> observable.MJCFFeature:
        return observable.MJCFFeature("sensordata", self._entity.sensor(name))

    @composer.observable
    def pitch(self):
        return self._sensor("frame_pitch")

    @composer.observable
    def pitch_rate(self):
        return self._sensor("frame_pitch_rate")

    @composer.observable
    def wheel_angle(self):
        return self._sensor("wheel_angle")

    @composer.observable
    def wheel_rate(self):
        return self._sensor("wheel_rate")

    @composer.observable
    def axle_x(self):
        return self._sensor("axle_x")


#: The observables a balancing policy reads, in this order.
OBSERVABLES = ("pitch", "pitch_rate", "wheel_angle", "wheel_rate")


class BalanceArena(composer.Arena):
    """A floor at z = 0 and a light, with global options other than the suite's: ``integrator`` (default
    ``implicitfast``) and ``timestep`` (default 0.5 ms); Composer's own elliptic cones with 5 noslip iterations."""

    def _build(self, name: str = "balance_arena", integrator: str = "implicitfast",
               timestep: float = 5e-4) -> None:
        super()._build(name=name)
        root = self._mjcf_root
        root.option.integrator = integrator
        root.option.timestep = timestep
        root.asset.add("texture", name="grid", type="2d", builtin="checker", rgb1=[0.2, 0.3, 0.4],
                       rgb2=[0.1, 0.2, 0.3], width=300, height=300, mark="edge", markrgb=[0.8, 0.8, 0.8])
        root.asset.add("material", name="grid", texture="grid", texrepeat=[5, 5], texuniform=True)
        self.floor = root.worldbody.add("geom", name="floor", type="plane", size=[0, 0, 0.05], material="grid")
        root.worldbody.add("light", pos=[0, -1, 2], dir=[0, 0.5, -1], directional=True)


class BalanceTask(composer.Task):
    """Keep the frame upright (see the module docstring for the reward, start and termination)."""

    def __init__(self, unicycle: Unicycle | None = None, arena: composer.Arena | None = None, *,
                 params: Params = DEFAULT, control_timestep: float | None = None,
                 physics_timestep: float | None = None, phi0: float = math.radians(10.0),
                 pitch_noise: float = math.radians(2.0)) -> None:
        self._unicycle = unicycle if unicycle is not None else Unicycle()
        self._arena = arena if arena is not None else BalanceArena()
        self._arena.attach(self._unicycle)
        self._params = params
        self._phi0, self._noise = float(phi0), float(pitch_noise)
        p = params.plant
        self.tau_max = float(params.controller.tau_full_scale)
        self.terminate_pitch = math.asin(min(1.0, self.tau_max / (p.mf * p.g * p.rf)))
        for name in OBSERVABLES + ("axle_x",):
            getattr(self._unicycle.observables, name).enabled = True
        physics_timestep = self.physics_timestep if physics_timestep is None else physics_timestep
        control_timestep = params.controller.dt if control_timestep is None else control_timestep
        self.set_timesteps(control_timestep=control_timestep, physics_timestep=physics_timestep)

    @property
    def root_entity(self) -> composer.Arena:
        return self._arena

    @property
    def unicycle(self) -> Unicycle:
        return self._unicycle

    def initialize_episode(self, physics: mjcf.Physics, random_state: np.random.RandomState) -> None:
        phi = self._phi0 + (random_state.uniform(-self._noise, self._noise) if self._noise else 0.0)
        self._unicycle.set_state(physics, phi=phi)

    def _state(self, physics: mjcf.Physics) -> tuple[float, float]:
        u = self._unicycle
        return tuple(float(np.asarray(physics.bind(u.sensor(n)).sensordata).reshape(-1)[0])
                     for n in ("frame_pitch", "frame_pitch_rate"))

    def get_reward(self, physics: mjcf.Physics) -> float:
        phi, phi_dot = self._state(physics)
        tau = float(np.asarray(physics.bind(self._unicycle.actuators[0]).ctrl).reshape(-1)[0])
        upright = (1.0 + math.cos(phi)) / 2.0
        small_control = (4.0 + float(rewards.tolerance(tau / self.tau_max, margin=1.0, value_at_margin=0.0,
                                                       sigmoid="quadratic"))) / 5.0
        small_rate = (1.0 + float(rewards.tolerance(phi_dot, margin=5.0))) / 2.0
        return upright * small_control * small_rate

    def should_terminate_episode(self, physics: mjcf.Physics) -> bool:
        phi, _ = self._state(physics)
        return not math.isfinite(phi) or abs(phi) > self.terminate_pitch

    def get_discount(self, physics: mjcf.Physics) -> float:
        return 0.0 if self.should_terminate_episode(physics) else 1.0


def balance_environment(*, time_limit: float = 5.0, random_state: int | None = 0, integrator: str = "implicitfast",
                        physics_timestep: float = 5e-4, control_timestep: float | None = None,
                        model_file: str | os.PathLike | None = None, **task_kwargs) -> composer.Environment:
    """A :class:`composer.Environment` of :class:`BalanceTask` with :class:`Unicycle` (``model_file``: a copy
    of the MJCF) in a :class:`BalanceArena` (``integrator``, ``physics_timestep``), ``time_limit`` [s] long."""
    arena = BalanceArena(integrator=integrator, timestep=physics_timestep)
    task = BalanceTask(Unicycle(model_file=model_file), arena, physics_timestep=physics_timestep,
                       control_timestep=control_timestep, **task_kwargs)
    return composer.Environment(task, time_limit=time_limit, random_state=random_state,
                                strip_singleton_obs_buffer_dim=True)
