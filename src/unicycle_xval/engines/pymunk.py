"""The ``pymunk`` simulator: the planar unicycle built in Pymunk (Chipmunk2D), the wheel rolling on a ground segment.

There is no model file: the plant is built here from the parameters in use (``models/README.md`` describes it).

- ``wheel``: a dynamic body of mass ``mw`` and moment ``Iw`` with one circle shape (``wheel``) of radius ``rw``,
  resting on a static ground segment (``ground``) and rolling on it by Coulomb friction, elasticity 0.
- ``frame``: a dynamic body of mass ``mf`` and moment ``If``, placed at its centre of mass (``center_of_gravity``
  zero). It has no shape, so it collides with nothing: it swings through the ground, as in the paper's simulations.
- ``wheel_hinge``: a pivot joint holding the frame's point ``rf`` below its centre of mass on the wheel's centre.
- Clamped rig (paper Section 7.1): the wheel body is kinematic and at rest, so only the frame moves.
- ``hub_friction`` (only with the hub's dry friction on, :mod:`.hub`): a ``SimpleMotor`` between wheel and frame
  at rate 0 whose ``max_force`` is the friction torque, Chipmunk's own velocity-level dry friction: it holds the
  relative rate at zero up to that torque, and slips beyond. On the clamped rig it holds the frame against the
  kinematic wheel, which no impulse moves. Static friction above the kinetic sets ``max_force`` per step
  (:class:`.hub.StickSlip`: the motor held in the last step if its impulse was below ``max_force`` x step); cogging is an explicit torque per step, +F_cog on the frame and -F_cog on the wheel.

Pymunk works in maximal coordinates: each body moves freely in the plane (the ``slide_x``, ``slide_z`` and
``pitch`` joints of the MJCF and URDF models are implicit) and the hinge and the contact are impulse constraints.
One step moves the positions with the old velocities, then solves the new velocities (first order in the step).

Hidden defaults (:attr:`PymunkPlant.HIDDEN_DEFAULTS`): the option ``restore`` puts Pymunk's own settings back,
each alone or ``"all"`` (``--profile defaults``, the ablation): ``timestep`` (the first example's 0.02 s cannot
divide the 1 ms control interval: one step per interval, the largest that fits; the option ``restored_timestep``
[s], default the interval, is for the error-estimate run, which halves it), ``iterations`` (10),
``collision-slop`` (0.1), ``hinge-error-bias`` (10 % per 1/60 s) and ``shape-friction`` (0 on both shapes: the
wheel slides). A restored default wins over the option it conflicts with (``timestep``, ``iterations``,
``collision_slop``, ``hinge_drift_time``, ``friction``). The wheel is placed sunk by the option's
``collision_slop`` (1e-5 m) whatever the slop in force, so that restoring the slop changes only what the contact
leaves alone. Gravity is SI (the first example's -981 is in pixels) and is not restored.

Axes: Pymunk is x right, y up, angles positive anticlockwise as seen with x right and y up. The suite's ``phi`` and
``theta`` are positive for the rotation that carries the frame top, or rolls the wheel, towards +x: clockwise in
Pymunk's view. So every angle, angular rate and torque changes sign (:func:`to_pymunk`, :func:`from_pymunk`),
while the suite's ``x`` is Pymunk's x and "up" is Pymunk's +y.
"""

from __future__ import annotations

import atexit
import dataclasses
import gc
import math
from typing import Any, Sequence, TypeVar

import numpy as np
import pymunk

from ..core.dynamics import Actuation, AnalyticModel
from ..core.plant import (
    SMOOTH_FIRST_ORDER, DynamicsTerms, HiddenDefault, Observation, Option, Plant, optional, positive, torques, whole)
from .hub import Hub, StickSlip

# A body's cffi handle refers back to the body (a reference cycle): the bodies, shapes and joints of closed plants
# are freed by the cycle collector, at the latest here, at exit while Pymunk is still loaded (once per process: a
# full collection at every close cost ~0.1 s in a large process, a tenth of the test suite's time).
atexit.register(gc.collect)

#: half the length of the static ground segment [m]; the loop stops a run long before |x| gets there
GROUND_HALF_LENGTH_M = 1000.0
#: the Pymunk step [s] over which :meth:`PymunkPlant.accelerations` measures the change of the rates
PROBE_STEP_S = 1e-6

Bodies = dict[str, pymunk.Body]
_Value = TypeVar("_Value", float, np.ndarray)


def to_pymunk(value: _Value) -> _Value:
    """An angle [rad], angular rate [rad/s] or torque [N m] in the suite's sense, in Pymunk's (anticlockwise)."""
    return -value


def from_pymunk(value: _Value) -> _Value:
    """A Pymunk angle [rad], angular rate [rad/s] or torque [N m], in the suite's sense (positive towards +x)."""
    return -value


def _drift_time(name: str, value: object) -> float:
    value = positive(name, value)
    if math.exp(-1.0 / value) == 0.0:
        raise ValueError(f"{name}: {value!r} s is too short for Pymunk's error_bias "
                         "(exp(-1/hinge_drift_time) underflows); use at least 1.4e-3 s")
    return value


class PymunkPlant(Plant):
    """The unicycle in a Pymunk space, built from ``params`` (see the module docstring).

    Options (keyword-only), each set for SI units rather than Pymunk's pixel-sized defaults:

    ``timestep`` [s], default 1e-4
        Pymunk step; must divide the control interval ``1/controller.rate_hz``. The error is first order in it.
    ``iterations``, default 50
        Impulse-solver passes per step (Pymunk's default is 10). Warm-started runs need few, but a state set
        afresh (``reset``, :meth:`accelerations`) starts the solver cold: in the first step's accelerations
        10 passes leave ~0.4 rad/s^2 of error, 20 ~7e-3; from 30 on the step's own truncation (~1e-3 at 1e-6 s)
        is all that is left. 50 keeps a margin for other parameters.
    ``collision_slop`` [m], default 1e-5
        The wheel-ground overlap the contact leaves alone (Pymunk's default 0.1 is sized for pixels: 10 cm
        here). The wheel starts sunk by exactly this much, so the axle sits ``collision_slop`` below ``rw``;
        it stays well above the g h^2 = 1e-7 m a step of free fall would open, so the contact never chatters.
    ``friction``, default: the parameter ``mu_tyre`` (1)
        Coulomb coefficient of the wheel-ground contact (Pymunk multiplies it with the ground's, 1); the seven
        scenarios need at most 0.47, in ``fig8-closed-loop-motor``, so the wheel rolls without slip.
    ``hinge_drift_time`` [s], default 0.01
        Time constant with which the hinge's positional drift is pulled back (Pymunk's ``error_bias`` is the
        fraction left after 1 s). Pymunk's default, 10 % per 1/60 s (a game's frame), is 0.16 s and lets the
        drift reach 0.1 mm in the fig7 fall; 10 ms keeps it near 0.01 mm, yet is 100 steps long, so the
        correction adds nothing measurable to the accelerations of a state set afresh.
    """

    engine = "Pymunk"
    diagnostic_names = ("slip_m", "penetration_m", "hinge_gap_m")
    ESTIMATE_RATIOS = SMOOTH_FIRST_ORDER
    OPTIONS = {
        "timestep": Option(1e-4, positive, "Pymunk step [s]; must divide the control interval"),
        "iterations": Option(50, whole(1), "impulse-solver passes per step"),
        "collision_slop": Option(1e-5, positive, "wheel-ground overlap the contact leaves alone [m]"),
        "friction": Option(None, optional(positive), "Coulomb coefficient of the wheel-ground contact; default: "
                                                     "the parameter mu_tyre"),
        "hinge_drift_time": Option(0.01, _drift_time, "time constant of the hinge's drift correction [s]"),
        "restored_timestep": Option(None, optional(positive), "the Pymunk step [s] with the timestep default "
                                                              "restored (restore='timestep'); default: the control "
                                                              "interval (the error-estimate run halves it)"),
    }

    #: Pymunk's out-of-the-box settings that the suite changes (``restore`` puts them back; models/README.md).
    HIDDEN_DEFAULTS = (
        HiddenDefault(
            "timestep", "the first example's space.step(0.02) (here 1 ms: one step per control interval, the "
            "largest that fits)",
            "0.1 ms, 10 steps per control interval (the timestep option)",
            "https://pypi.org/project/pymunk/7.4.0/ \"Quick code example\": \"space.step(0.02)\""),
        HiddenDefault(
            "iterations", "10 impulse-solver passes per step", "50 (the iterations option)",
            "pymunk space.py, Space.iterations: \"Defaults to 10.\"; slembcke/Chipmunk2D src/cpSpace.c, "
            "cpSpaceInit(): \"space->iterations = 10;\"; read back: space.iterations"),
        HiddenDefault(
            "collision-slop", "0.1 (sized for pixels: 10 cm of overlap the contact leaves alone)",
            "1e-5 m (the collision_slop option)",
            "pymunk space.py, Space.collision_slop: \"Amount of overlap between shapes that is allowed. ... It "
            "defaults to 0.1.\"; read back: space.collision_slop"),
        HiddenDefault(
            "hinge-error-bias", "error_bias pow(1 - 0.1, 60): 10 % of the hinge's drift corrected per 1/60 s "
            "(time constant 0.16 s)",
            "exp(-1/0.01): time constant 10 ms (the hinge_drift_time option)",
            "pymunk constraints.py, Constraint.error_bias: \"Defaults to pow(1.0 - 0.1, 60.0) meaning that it will "
            "correct 10% of the error every 1/60th of a second.\"; read back: joint.error_bias"),
        HiddenDefault(
            "shape-friction", "0 on the tyre and the ground (the product, the contact's, 0): the wheel slides",
            "the tyre mu_tyre (Table 1: 1; the friction option) times the ground's 1.0",
            "pymunk shapes.py, Shape.friction: \"Pymunk uses the Coulomb friction model, a value of 0.0 is "
            "frictionless.\" (a new shape reads 0.0); slembcke/Chipmunk2D src/cpArbiter.c: \"arb->u = a->u * "
            "b->u;\"; read back: shape.friction"),
    )

    def _build(self) -> None:
        o = self.options
        restored = self.restored
        self._restore_step(o["restored_timestep"])
        # Each setting the space gets; None: left as Pymunk has it (the default restored).
        self.iterations = None if "iterations" in restored else o["iterations"]
        self.collision_slop = None if "collision-slop" in restored else o["collision_slop"]
        self._sink = o["collision_slop"]  # the wheel's initial overlap with the ground [m]
        self.friction = (None if "shape-friction" in restored
                         else self.params.plant.mu_tyre if o["friction"] is None else o["friction"])
        self.hinge_drift_time = None if "hinge-error-bias" in restored else o["hinge_drift_time"]
        self._h = self.params.controller.dt / self.substeps  # [s]
        self._motor = False
        self.space: pymunk.Space
        self.bodies: Bodies = {}
        self.shapes: dict[str, pymunk.Shape] = {}
        self.constraints: dict[str, pymunk.Constraint] = {}
        self._read_back: AnalyticModel | None = None
        self.hub = Hub.from_params(self.params.plant)
        self.reset(np.zeros(4), clamped=False, actuation="paper")

    # --- build -------------------------------------------------------------------------------------------
    def _reset(self, theta: float, phi: float, theta_dot: float, phi_dot: float) -> None:
        """Build a fresh space with the plant at the state (no contact or joint impulses carried over)."""
        self._motor = self.actuation == "motor"
        self.space, self.bodies, self.shapes, self.constraints = self._space(
            (theta, phi, theta_dot, phi_dot), self.clamped)
        hinge = self.constraints["wheel_hinge"]
        self._hinge_anchors = (tuple(hinge.anchor_a), tuple(hinge.anchor_b))
        self._stick = self._stick_slip(-phi_dot if self.clamped else theta_dot - phi_dot)
        self._frame, self._wheel = self.bodies["frame"], self.bodies["wheel"]  # this space's, for the hot path

    def _stick_slip(self, w: float) -> StickSlip:
        """The hub friction motor's limit from step to step, for a space set at hub rate ``w`` [rad/s]."""
        stick = StickSlip(self.hub)
        stick.reset(w)
        return stick

    def _space(self, state: Sequence[float], clamped: bool) -> tuple[pymunk.Space, Bodies, dict[str, pymunk.Shape],
                                                                dict[str, pymunk.Constraint]]:
        """A new space holding the plant at ``state``: (space, bodies, shapes, constraints), each keyed by name."""
        p = self.params.plant
        th, ph, thd, phd = (float(v) for v in state)
        if clamped:
            th = thd = 0.0

        space = pymunk.Space()
        space.gravity = (0.0, -p.g)
        if self.iterations is not None:
            space.iterations = self.iterations
        if self.collision_slop is not None:
            space.collision_slop = self.collision_slop
        # Pymunk's defaults already, set so that no future default can change the physics:
        space.damping = 1.0  # no velocity damping
        space.sleep_time_threshold = math.inf  # bodies never fall asleep

        wheel = pymunk.Body(p.mw, p.Iw, body_type=pymunk.Body.KINEMATIC if clamped else pymunk.Body.DYNAMIC)
        frame = pymunk.Body(p.mf, p.If)
        # The wheel starts overlapping the ground by the slop: in contact from the first step, with no push-out.
        # The contact's lever arm is still exactly rw (Chipmunk puts the contact point on the circle).
        x_axle, y_axle = p.rw * th, (p.rw if clamped else p.rw - self._sink)
        wheel.position = (x_axle, y_axle)
        wheel.angle = to_pymunk(th)
        wheel.velocity = (p.rw * thd, 0.0)  # rolling: x_dot = rw theta_dot
        wheel.angular_velocity = to_pymunk(thd)
        # The frame's centre of mass is at the axle + rf (sin phi, cos phi), moving with the axle's velocity
        # + rf phi_dot (cos phi, -sin phi) (the suite's coordinates, README).
        frame.position = (x_axle + p.rf * math.sin(ph), y_axle + p.rf * math.cos(ph))
        frame.angle = to_pymunk(ph)
        frame.velocity = (p.rw * thd + p.rf * math.cos(ph) * phd, -p.rf * math.sin(ph) * phd)
        frame.angular_velocity = to_pymunk(phd)

        tyre = pymunk.Circle(wheel, p.rw)
        ground = pymunk.Segment(space.static_body, (-GROUND_HALF_LENGTH_M, 0.0), (GROUND_HALF_LENGTH_M, 0.0), 0.0)
        # Pymunk multiplies the two coefficients; elasticity 0 makes the contact perfectly inelastic.
        if self.friction is not None:
            tyre.friction, ground.friction = self.friction, 1.0
        tyre.elasticity = ground.elasticity = 0.0

        hinge = pymunk.PivotJoint(frame, wheel, (0.0, -p.rf), (0.0, 0.0))
        # Chipmunk pulls a joint's drift back with a bias velocity; error_bias is the fraction left after 1 s.
        if self.hinge_drift_time is not None:
            hinge.error_bias = math.exp(-1.0 / self.hinge_drift_time)

        space.add(wheel, frame, tyre, ground, hinge)
        constraints = {"wheel_hinge": hinge}
        if self.hub.dry:  # the hub's dry friction: the relative rate held at 0 with at most the friction torque
            friction = pymunk.SimpleMotor(wheel, frame, 0.0)
            friction.max_force = self.hub.fs if thd == phd else self.hub.fk  # held at rest, else slipping
            space.add(friction)
            constraints["hub_friction"] = friction
        return space, {"frame": frame, "wheel": wheel}, {"wheel": tyre, "ground": ground}, constraints

    # --- step --------------------------------------------------------------------------------------------
    def _advance(self, tau: float) -> None:
        """Hold ``tau`` [N m] for one control interval, re-applying motor and friction torques every step."""
        self._run(self.space, self.bodies, self.constraints, self._stick, tau, self._motor, self.clamped, self._h,
                  self.substeps)

    def inert_defaults(self, *, clamped: bool) -> dict[str, str]:
        """On the clamped rig (the wheel a kinematic body, which Chipmunk does not collide with the static
        ground) the contact's settings."""
        if not clamped:
            return {}
        return dict.fromkeys(("collision-slop", "shape-friction"), "no wheel-ground contact on the clamped rig")

    def estimate_options(self) -> tuple[dict[str, Any], float] | None:
        """The base class's (``r`` times the step, :meth:`estimate_ratio`); with the timestep default restored (one
        step per control interval) half that step, through ``restored_timestep``."""
        if "timestep" not in self.restored:
            return super().estimate_options()
        return {**self.options, "restored_timestep": self.timestep * 0.5}, 0.5

    def close(self) -> None:
        """Free the space now, while Pymunk is still loaded: left to the interpreter's exit, Chipmunk's free
        callback runs after Pymunk's globals are gone and prints an ignored exception per space. (Emptied, the space
        is freed at once; its former bodies are cycles, see the ``atexit`` above.)"""
        space = self.__dict__.pop("space", None)
        if space is not None:
            space.remove(*space.bodies, *space.shapes, *space.constraints)
        self.__dict__.pop("bodies", None)
        self.__dict__.pop("constraints", None)

    def bare_run(self, n: int, tau) -> None:
        frame, wheel = self.bodies["frame"], self.bodies["wheel"]
        space, h = self.space, self._h
        mu_phi, mu_theta = self.params.plant.mu_phi, self.params.plant.mu_theta
        for t in torques(n, tau):
            for _ in range(self.substeps):  # Pymunk zeroes body torques after every step
                frame.torque = -(t + mu_phi * frame.angular_velocity)
                wheel.torque = -(-t + mu_theta * wheel.angular_velocity)
                space.step(h)

    def _run(self, space: pymunk.Space, bodies: Bodies, constraints: dict[str, pymunk.Constraint],
             stick: StickSlip, tau: float, motor: bool, clamped: bool, h: float, steps: int) -> None:
        """``steps`` Pymunk steps of ``h`` [s] under the hub torque ``tau`` [N m], Table 1 friction and the hub's
        (its friction motor's limit and its cogging set per step when they need to be)."""
        p = self.params.plant
        mu_phi, mu_theta = p.mu_phi, p.mu_theta
        frame, wheel = bodies["frame"], bodies["wheel"]
        frame_tau = to_pymunk(tau)
        wheel_tau = to_pymunk(-tau if motor else 0.0)  # "paper": the torque on the frame is reacted by the world
        hub = self.hub
        if hub.switching or hub.cogging:
            friction = constraints.get("hub_friction")
            for _ in range(steps):
                w = wheel.angular_velocity - frame.angular_velocity  # Pymunk's sense: StickSlip needs only signs
                if friction is not None:
                    friction.max_force = stick.limit
                cog = to_pymunk(hub.cog(from_pymunk(wheel.angle - frame.angle)))  # on the frame, at theta - phi
                frame.torque = frame_tau - mu_phi * frame.angular_velocity + cog
                if not clamped:
                    wheel.torque = wheel_tau - mu_theta * wheel.angular_velocity - cog
                space.step(h)
                if friction is not None:
                    stick.update(w, wheel.angular_velocity - frame.angular_velocity,
                                 abs(friction.impulse) < friction.max_force * h * (1.0 - 1e-9))
            return
        for _ in range(steps):
            # Viscous friction on the absolute rates, -mu omega: the same in either sense of rotation, so it is
            # written in Pymunk's. Pymunk zeroes body.torque after every step.
            frame.torque = frame_tau - mu_phi * frame.angular_velocity
            if not clamped:
                wheel.torque = wheel_tau - mu_theta * wheel.angular_velocity
            space.step(h)

    def terms(self, state: np.ndarray, *, actuation: Actuation = "paper") -> DynamicsTerms:
        """M, C, G from what the Pymunk space holds (the bodies' masses and moments, the hinge's anchor, the
        tyre's radius, the gravity), through the rolling kinematics of the suite's coordinates; D and B as the
        adapter applies them (Table 1 friction, the actuation), the hub's kinetic friction in D and its cogging in
        G (from the parameters, which the friction motor and the cogging torque apply). Pymunk has no mass-matrix API: these are its
        numbers, and :meth:`accelerations` (one tiny step) checks that its dynamics are these terms."""
        if self._read_back is None:
            space, bodies, shapes, constraints = self._space((0.0, 0.0, 0.0, 0.0), False)
            frame, wheel = bodies["frame"], bodies["wheel"]
            p = self.params.plant
            held = dataclasses.replace(p, rw=shapes["wheel"].radius, rf=abs(constraints["wheel_hinge"].anchor_a.y),
                                       mw=wheel.mass, mf=frame.mass, If=frame.moment, Iw=wheel.moment,
                                       g=-space.gravity.y)
            self._read_back = AnalyticModel(held, "lagrange")
        m, q, qd = self._read_back, state[:2], state[2:4]
        return DynamicsTerms(m.mass_matrix(q), m.bias(q, qd), m.gravity(q), m.friction(qd),
                             m.generalized_force(1.0, actuation))

    def accelerations(self, state: np.ndarray, tau: float, *, actuation: Actuation, clamped: bool = False,
                      step: float = PROBE_STEP_S) -> np.ndarray:
        """(theta_ddot, phi_ddot) [rad/s^2] at ``state`` under ``tau`` [N m], friction included.

        Pymunk has no mass-matrix API: this is the change of the rates over one Pymunk step of ``step`` [s] in a
        space of its own (the plant's run is left as it was); first order in ``step``.
        """
        AnalyticModel.generalized_force(0.0, actuation)  # validates the name
        step = positive("step", step)
        space, bodies, _, constraints = self._space(state, clamped)
        before = np.array([bodies["wheel"].angular_velocity, bodies["frame"].angular_velocity])
        stick = self._stick_slip(-state[3] if clamped else state[2] - state[3])
        self._run(space, bodies, constraints, stick, tau, actuation == "motor", clamped, step, 1)
        after = np.array([bodies["wheel"].angular_velocity, bodies["frame"].angular_velocity])
        return from_pymunk((after - before) / step)

    # --- sense -------------------------------------------------------------------------------------------
    def _observe(self) -> Observation:
        """The state in the suite's coordinates; ``x`` is the wheel centre's Pymunk x [m].

        Diagnostics [m]: ``slip_m`` = x - rw theta, ``penetration_m`` how far the wheel is sunk into the ground,
        ``hinge_gap_m`` how far the hinge's two anchor points have drifted apart.
        """
        rw = self.params.plant.rw
        frame, wheel = self._frame, self._wheel
        (ax, ay), (bx, by) = self._hinge_anchors
        fx, fy = frame.position
        wx, wy = wheel.position
        fa, wa = frame.angle, wheel.angle
        theta = -wa  # from_pymunk, written out: once per sample
        state = np.array([theta, -fa, -wheel.angular_velocity, -frame.angular_velocity])
        # The hinge's anchors in world coordinates (what local_to_world gives, written out: once per sample).
        c, s, cw, sw = math.cos(fa), math.sin(fa), math.cos(wa), math.sin(wa)
        gap = math.hypot(fx + ax * c - ay * s - (wx + bx * cw - by * sw),
                         fy + ax * s + ay * c - (wy + bx * sw + by * cw))
        diagnostics = {
            "slip_m": wx - rw * theta,
            "penetration_m": 0.0 if self.clamped else rw - wy,
            "hinge_gap_m": gap,
        }
        x = wx
        return Observation(state=state, x=x, diagnostics=diagnostics)
