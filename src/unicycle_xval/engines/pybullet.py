"""PyBullet plants ``pybullet`` and ``pybullet-cylinder``: the URDF model rolling on a ground plane by contact.

The model (``models/unicycle.urdf``) is generated from the parameters in use by
:func:`unicycle_xval.engines.urdf.urdf_text`; the checked-in file is that text for Table 1 (a test parses both and
compares them). Bullet's generalised coordinates are the joints of :mod:`unicycle_xval.engines.planar`,
``q_b = (x, z - rw, phi, theta - phi)``. The wheel is not constrained to roll: it rests on a static plane and
rolls through Bullet's frictional contact, so ``slip_m = x - rw theta`` measures how well the contact solver
enforces the paper's no-slip assumption (Section 3).

Every hidden default of Bullet that the analytic model does not have is switched off here (each is listed, with
its test, in models/README.md): inertia from collision shapes (``URDF_USE_INERTIA_FROM_FILE``), link damping
(0.04 linear and angular), the default velocity motor on every joint, the 100 rad/s joint speed clamp, the 1e-5 m
contact slop, sleeping, restitution, rolling and spinning friction. Table 1's viscous friction is applied as
explicit joint torques on every engine step, from the rates sensed at the start of that step, and the control
torque is re-sent before every ``stepSimulation`` (``TORQUE_CONTROL`` lasts one step).

The option ``restore`` puts the ones the suite changes from PyBullet's out-of-the-box behaviour back
(:attr:`PybulletPlant.HIDDEN_DEFAULTS`, each alone or ``"all"``: ``--profile defaults`` and the ablation). A
restored default wins over the option it conflicts with: ``timestep`` (and ``restored_timestep``, below) for
``timestep``, ``contact_friction`` for ``lateral-friction``. Bullet's 1/240 s step cannot divide the suite's 1 ms
control interval, so ``timestep`` restored is one engine step per control interval (the largest that fits; the
option ``restored_timestep`` [s], default the interval, is for the error-estimate run, which halves it). Gravity
is not restored: Bullet's is 0 (the quickstart then sets -10), and the plant would not fall.

A user's URDF (the ``urdf_file`` option, ``--urdf``) replaces the generated text (:func:`unicycle_xval.engines.urdf.read_urdf`
checks it).

The hub's dry friction (:mod:`.hub`) is the ``<dynamics friction>`` of ``wheel_hinge`` (the generated URDF writes
``hub_coulomb_Nm`` there), which Bullet reads but never applies: the plant applies it as Bullet's own dry friction, a
``VELOCITY_CONTROL`` motor with target velocity 0 and the friction torque as its maximum force, which Bullet solves
with the contacts (it sticks exactly, and it coexists with the ``TORQUE_CONTROL`` torques: a test reads the motor's
torque back). On the clamped rig the motor is on ``pitch``: the wheel is held, so the hub's friction is between
the frame and the world. Static friction above the kinetic (the parameters only: a URDF holds one value) switches
the motor's force per step, and cogging (the parameters only) is an explicit torque per step; a user's URDF is
simulated with its own friction, static = kinetic, and no cogging. Dry friction on any other joint is applied
explicitly, ``-friction sign(rate)``.

Clamped rig (Section 7.1): the axle is pinned by turning ``slide_x`` and ``slide_z`` into fixed joints and the
wheel-ground contact is switched off. The clamp also holds the wheel from turning; since the wheel's centre of
mass is on the axle its absolute rotation is inertially decoupled from ``phi``, and every torque on the wheel
(the hub motor's reaction, the wheel friction) is taken by the clamp, so no torque reaches it and ``theta``
stays at 0 (a test checks this).
"""

from __future__ import annotations

import math
import os
import tempfile
from typing import Any, Sequence

import numpy as np

from ..core.dynamics import Actuation
from ..core.modelcard import ModelCard
from ..core.params import Params
from ..core.plant import (
    SMOOTH_FIRST_ORDER, DynamicsTerms, HiddenDefault, Observation, Option, Plant, boolean, one_of, optional, path,
    positive, torques, whole)
from . import bullet, planar
from .bullet import BULLET_LATERAL_FRICTION, _load_quietly, pybullet
from .hub import Hub, StickSlip
from .planar import JOINTS
from .urdf import (
    MAX_JOINT_VELOCITY, WHEEL_SHAPES, WHEEL_WIDTH, link_poses, read_urdf, rig_urdf, tyre_radius, urdf_error,
    urdf_text)


class PybulletPlant(Plant):
    """The URDF unicycle in a DIRECT PyBullet server, wheel rolling on a plane by frictional contact.

    Options: see :attr:`OPTIONS`. Diagnostics: ``slip_m`` = x - rw theta [m], ``penetration_m`` (deepest
    wheel-ground overlap) [m], ``normal_force_N`` (ground reaction on the wheel in the last step) [N].
    """

    engine = "PyBullet"
    diagnostic_names = ("slip_m", "penetration_m", "normal_force_N")
    ESTIMATE_RATIOS = SMOOTH_FIRST_ORDER
    OPTIONS = {
        "wheel_shape": Option("sphere", one_of(*WHEEL_SHAPES), "the wheel's collision geometry"),
        "timestep": Option(1e-4, positive, "engine step [s]; must divide the control interval"),
        "solver_iterations": Option(50, whole(1), "Bullet's constraint solver iterations per step"),
        "contact_friction": Option(None, optional(positive), "Coulomb coefficient of the wheel (Bullet multiplies "
                                                             "it with the ground's, 1); default: the URDF's"),
        "implicit_cylinder": Option(False, boolean, "Bullet's exact cylinder instead of its faceted hull (only "
                                                    "with wheel_shape='cylinder')"),
        "wheel_width": Option(WHEEL_WIDTH, positive, "width of the wheel's disk and cylinder shape [m]"),
        "urdf_file": Option(None, optional(path), "a user's URDF, simulated as written, in place of the one "
                                                  "generated from the parameters"),
        "restored_timestep": Option(None, optional(positive), "the engine step [s] with the timestep default "
                                                              "restored (restore='timestep'); default: the control "
                                                              "interval (the error-estimate run halves it)"),
    }

    #: PyBullet's out-of-the-box settings that the suite changes (``restore`` puts them back; models/README.md).
    HIDDEN_DEFAULTS = (
        HiddenDefault(
            "timestep", "1/240 s (here 1 ms: one step per control interval, the largest that fits)",
            "0.1 ms, 10 steps per control interval (the timestep option)",
            "https://github.com/bulletphysics/bullet3/pull/1651 (erwincoumans): \"For robotics, our default is 240Hz "
            "and 50 iterations\"; read back: getPhysicsEngineParameters()['fixedTimeStep']"),
        HiddenDefault(
            "link-damping", "0.04 linear and 0.04 angular drag on the base and every link, with the quadratic term "
            "(torque I w (0.04 + 0.04 |w|), force m v (0.04 + 0.04 |v|))",
            "0 (changeDynamics linearDamping=0, angularDamping=0)",
            "bulletphysics/bullet3 src/BulletDynamics/Featherstone/btMultiBody.cpp, btMultiBody(): "
            "\"m_linearDamping(0.04f), m_angularDamping(0.04f)\"; computeAccelerationsArticulatedBodyAlgorithmMultiDof: "
            "\"(DAMPING_K1_ANGULAR + DAMPING_K2_ANGULAR * spatVel[i + 1].getAngular().safeNorm())\""),
        HiddenDefault(
            "joint-motors", "a velocity motor on every joint, target 0 rad/s, max impulse 1 N s per step (max torque "
            "1/h: 1e4 N m at 0.1 ms), holding the joints against TORQUE_CONTROL",
            "off (VELOCITY_CONTROL with force 0 on every joint)",
            "bulletphysics/bullet3 examples/SharedMemory/PhysicsServerCommandProcessor.cpp, createJointMotors(): "
            "\"float maxMotorImpulse = 1.f;\"; PyBullet quickstart guide: \"most joints (slider, revolute, continuous) "
            "have motors enabled by default that prevent free motion\""),
        HiddenDefault(
            "max-joint-velocity", "every joint speed clamped to 100 rad/s (m/s for the slides)",
            "1e6 (changeDynamics maxJointVelocity=1e6)",
            "bulletphysics/bullet3 src/BulletDynamics/Featherstone/btMultiBody.cpp, btMultiBody(): "
            "\"m_maxCoordinateVelocity(100.f)\"; https://github.com/bulletphysics/bullet3/issues/1890: \"By default, "
            "PyBullet / btMultiBody has a limit/clamp on the velocity in the range of [-100, 100]\""),
        HiddenDefault(
            "inertia-from-shapes", "inertias recomputed from the collision shapes (no URDF_USE_INERTIA_FROM_FILE): "
            "the wheel's sphere gives 2/5 mw rw^2 (Table 1: 0.115 for Iw 0.1445 kg m^2), the frame, with no "
            "shape, 1e-5 kg m^2 about its centre of mass (for If 0.45)",
            "the URDF's inertials (URDF_USE_INERTIA_FROM_FILE)",
            "PyBullet quickstart guide (bulletphysics/bullet3 docs/pybullet_quickstart_guide), loadURDF flags: "
            "\"URDF_USE_INERTIA_FROM_FILE: by default, Bullet recomputed the inertia tensor based on mass and volume "
            "of the collision shape\"; read back: getDynamicsInfo()[2]"),
        HiddenDefault(
            "contact-slop", "1e-5 m: a contact sinks this far before Bullet pushes back",
            "0 (setPhysicsEngineParameter contactSlop=0)",
            "bulletphysics/bullet3 examples/SharedMemory/PhysicsServerCommandProcessor.cpp, "
            "createEmptyDynamicsWorld(): \"getSolverInfo().m_linearSlop = 0.00001;\" (not readable: its effect is "
            "measured)"),
        HiddenDefault(
            "lateral-friction", "0.5 for a link whose URDF gives none, times the ground's (pybullet_data plane.urdf, "
            "the first example's: 1.0): mu 0.5",
            "the URDF's lateral_friction (mu_tyre, Table 1: 1) times the ground's 1.0",
            "bulletphysics/bullet3 examples/Importers/ImportURDFDemo/URDFJointTypes.h: \"URDFLinkContactInfo() : "
            "m_lateralFriction(0.5)\"; src/BulletCollision/CollisionDispatch/btManifoldResult.cpp: \"btScalar friction "
            "= body0->getFriction() * body1->getFriction();\"; read back: getDynamicsInfo()[1]"),
        HiddenDefault(
            "joint-damping", "the URDF's <dynamics damping> applied by Bullet itself (explicit, -c q_dot from the "
            "step's start)",
            "Bullet's off (changeDynamics jointDamping=0, one setting per call); the same torque applied by the "
            "adapter, where the diagnosis sees it",
            "bulletphysics/bullet3 examples/SharedMemory/PhysicsServerCommandProcessor.cpp @0022d0da: "
            "\"///todo(erwincoumans) move this damping inside Bullet ... applyJointDamping(i);\""),
    )

    def _build(self) -> None:
        o = self.options
        restored = self.restored
        self._restore_step(o["restored_timestep"])
        if o["implicit_cylinder"] and o["wheel_shape"] != "cylinder":
            raise ValueError("implicit_cylinder: only applies with wheel_shape='cylinder'")
        self.wheel_shape = o["wheel_shape"]
        self.solver_iterations = o["solver_iterations"]
        self.contact_friction = o["contact_friction"]
        self.implicit_cylinder = o["implicit_cylinder"]
        self.wheel_width = o["wheel_width"]
        self.urdf_file = o["urdf_file"]
        self._urdf_root = None if self.urdf_file is None else read_urdf(self.urdf_file)
        # The model's own tyre radius and axle height (the generated model: the parameter rw, exactly).
        if self._urdf_root is None:
            self.rw = self._axle_height = self.params.plant.rw
        else:
            self.rw = tyre_radius(self._urdf_root)
            self._axle_height = float(link_poses(self._urdf_root)["frame"][1][2])
        self.client = pybullet.connect(pybullet.DIRECT)
        self.body = self.ground = -1
        self.joints: dict[str, int] = {}
        self.links: dict[str, int] = {}
        self._kin_client = -1  # a second server holding the free model, for terms() only
        self._kin_body = -1
        try:
            if self.urdf_file is not None:  # a user's URDF: both variants load, or it is refused here
                self._world(clamped=True)
            self._world(clamped=False)
        except ValueError:  # no server left behind
            self.close()
            raise
        # The hub: the URDF's friction on wheel_hinge as Bullet read it (the generated URDF: hub_coulomb_Nm), and
        # for the generated model the parameters' static friction and cogging.
        fk, p = self.joint_friction["wheel_hinge"], self.params.plant
        self.hub = (Hub(fk, fk) if self.urdf_file is not None
                    else Hub(fk, p.hub_static, p.cogging_Nm, p.cogging_periods))
        # The joint damping the adapter applies: the URDF's, or none when Bullet applies it (joint-damping restored).
        self._damping = ({n: 0.0 for n in self.joint_damping} if "joint-damping" in restored
                         else self.joint_damping)
        # Dry friction applied as explicit torques: every joint's but the hub's, which is the velocity motor's.
        self._explicit_friction = {n: 0.0 if n == "wheel_hinge" else f for n, f in self.joint_friction.items()}
        self._hub_joint = -1  # the joint carrying the hub's friction motor in the world now (set by _reset)
        self._stick = StickSlip(self.hub)
        self._hub_rate: float | None = None  # the hub's rate at the last step's start (switching friction only)

    # --- model ---------------------------------------------------------------------------------------------
    def _world(self, *, clamped: bool) -> None:
        """(Re)create the world: ground plane, unicycle, and every engine setting the suite relies on."""
        pb, cid, p, restored = pybullet, self.client, self.params.plant, self.restored
        pb.resetSimulation(physicsClientId=cid)
        pb.setGravity(0.0, 0.0, -p.g, physicsClientId=cid)
        # Bullet lets a contact penetrate by this slop (default 1e-5 m) before it pushes back: the wheel would
        # first sink 1e-5 m with no normal force, and so no friction, and slip 25 um at the start. (Restored: not
        # set at all, Bullet's own; each plant has its own server, which never had it changed.)
        slop = {} if "contact-slop" in restored else {"contactSlop": 0.0}
        pb.setPhysicsEngineParameter(
            fixedTimeStep=self.timestep, numSubSteps=0, numSolverIterations=self.solver_iterations,
            deterministicOverlappingPairs=1, physicsClientId=cid, **slop)

        plane = pb.createCollisionShape(pb.GEOM_PLANE, planeNormal=[0, 0, 1], physicsClientId=cid)
        self.ground = pb.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=plane, physicsClientId=cid)

        self.body = self._load(cid, clamped=clamped)

        self.joints, self.links = {}, {}
        for j in range(pb.getNumJoints(self.body, physicsClientId=cid)):
            info = pb.getJointInfo(self.body, j, physicsClientId=cid)
            self.joints[info[1].decode()] = j
            self.links[info[12].decode()] = j  # a link's index is its parent joint's index
        movable = [self.joints[n] for n in (("pitch", "wheel_hinge") if clamped else JOINTS)]

        # The URDF's joint damping and friction, as Bullet read them: the suite applies them as explicit torques.
        # (Read from the free model, where the slides are joints; the clamped rig fixes them.)
        if not clamped:
            info = {n: pb.getJointInfo(self.body, self.joints[n], physicsClientId=cid) for n in JOINTS}
            self.joint_damping = {n: float(info[n][6]) for n in JOINTS}
            self.joint_friction = {n: float(info[n][7]) for n in JOINTS}
        for link in (-1, *self.links.values()):
            # Bullet's drag (0.04) is per multibody, its speed clamp too; set them on every link regardless. Its
            # own joint damping is off: the damping is applied in _advance, where the diagnosis sees it too.
            # One setting per call: PyBullet 3.2.7 silently drops jointDamping when maxJointVelocity or
            # activationState is in the same call (tests/test_pybullet.py shows the damping is applied once).
            # A restored default is left as Bullet has it (its setting not sent).
            for default, setting in (("link-damping", {"linearDamping": 0.0, "angularDamping": 0.0}),
                                     ("joint-damping", {"jointDamping": 0.0}),
                                     ("max-joint-velocity", {"maxJointVelocity": MAX_JOINT_VELOCITY}),
                                     ("", {"activationState": pb.ACTIVATION_STATE_DISABLE_SLEEPING})):
                if default not in restored:
                    pb.changeDynamics(self.body, link, physicsClientId=cid, **setting)
        if "lateral-friction" in restored:  # Bullet's 0.5 for a link whose URDF gives none (wins over the option)
            pb.changeDynamics(self.body, self.links["wheel"], lateralFriction=BULLET_LATERAL_FRICTION,
                              physicsClientId=cid)
        elif self.contact_friction is not None:  # imposed over the URDF's lateral_friction
            pb.changeDynamics(self.body, self.links["wheel"], lateralFriction=self.contact_friction,
                              physicsClientId=cid)
        # The suite's ground: Coulomb friction 1 (Bullet multiplies it with the tyre's), nothing else.
        pb.changeDynamics(self.ground, -1, lateralFriction=1.0, rollingFriction=0.0, spinningFriction=0.0,
                          restitution=0.0, physicsClientId=cid)
        # Every joint carries a velocity motor holding it still by default: a zero maximum force removes it.
        if "joint-motors" not in restored:
            pb.setJointMotorControlArray(self.body, movable, pb.VELOCITY_CONTROL, forces=[0.0] * len(movable),
                                         physicsClientId=cid)
        if clamped:
            pb.setCollisionFilterPair(self.body, self.ground, self.links["wheel"], -1, 0, physicsClientId=cid)
        self._world_clamped = clamped
        # The world as built, before any step: a reset on the same rig restores it (_restore_built), which starts
        # the engine exactly as a rebuild does (the same bits, tests/test_pybullet.py) at a fiftieth of its cost
        # (0.06 ms against 2.9 ms; the per-step parity resets 200 times per pair).
        self._built = pb.saveState(physicsClientId=cid)

    def _restore_built(self) -> None:
        """The world as :meth:`_world` built it. Bullet's restoreState puts back every body's state but keeps the
        contact manifolds the last run left (their points and impulses would warm-start the next step: 2e-4 rad
        apart from a fresh plant within 25 intervals); each link's pair with the ground is switched off (Bullet drops
        the pair's manifold; a collision pass makes sure) and back on as the rig has it (the clamped rig's wheel
        stays off)."""
        pb, cid = pybullet, self.client
        pb.restoreState(self._built, physicsClientId=cid)
        links = (-1, *self.links.values())
        for link in links:
            pb.setCollisionFilterPair(self.body, self.ground, link, -1, 0, physicsClientId=cid)
        pb.performCollisionDetection(physicsClientId=cid)
        for link in links:
            if not (self.clamped and link == self.links["wheel"]):
                pb.setCollisionFilterPair(self.body, self.ground, link, -1, 1, physicsClientId=cid)

    def _load(self, cid: int, *, clamped: bool) -> int:
        """Load the URDF for the parameters in use (generated, or the user's ``urdf_file``) into server ``cid``;
        returns the body id."""
        pb = pybullet
        options = dict(wheel_shape=self.wheel_shape, clamped=clamped, wheel_width=self.wheel_width)
        if self._urdf_root is None:
            text = urdf_text(self.params.plant, **options)
        else:  # as written, but for the clamp and the cylinder ablation
            text = rig_urdf(self._urdf_root, clamped=clamped, wheel_width=self.wheel_width,
                            wheel_shape="cylinder" if self.wheel_shape == "cylinder" else None)
        # Without URDF_USE_INERTIA_FROM_FILE Bullet recomputes every inertia from the collision shapes.
        flags = 0 if "inertia-from-shapes" in self.restored else pb.URDF_USE_INERTIA_FROM_FILE
        if self.implicit_cylinder:
            flags |= pb.URDF_USE_IMPLICIT_CYLINDER
        fd, file = tempfile.mkstemp(prefix="unicycle-", suffix=".urdf")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            body, messages = _load_quietly(file, useFixedBase=True, flags=flags, physicsClientId=cid)
        finally:
            os.unlink(file)
        if body is None:
            reason = f"PyBullet cannot load it: {messages or 'Cannot load URDF file.'}"
            if self.urdf_file is None:
                raise RuntimeError(f"the generated URDF: {reason}")
            raise urdf_error(self.urdf_file, reason)
        return body

    # --- the Plant contract --------------------------------------------------------------------------------
    def _reset(self, theta: float, phi: float, theta_dot: float, phi_dot: float) -> None:
        """Start the world afresh (so every run starts from the same engine state: rebuilt for the other rig,
        restored to its state as built on the same one) and place the plant at the state, rolling: x = rw theta,
        the wheel touching the ground."""
        if self._world_clamped == self.clamped:
            self._restore_built()
        else:
            self._world(clamped=self.clamped)
        joints = planar.to_joints(self.rw, theta, phi, theta_dot, phi_dot)
        names = ("pitch", "wheel_hinge") if self.clamped else ("pitch", "wheel_hinge", "slide_x", "slide_z")
        for name in names:
            pos, vel = joints[name]
            pybullet.resetJointState(self.body, self.joints[name], pos, vel, physicsClientId=self.client)
        if self.hub.dry:  # the hub's friction motor: on wheel_hinge, or on pitch when the wheel is clamped
            self._hub_joint = self.joints["pitch" if self.clamped else "wheel_hinge"]
            self._stick.reset(-phi_dot if self.clamped else theta_dot - phi_dot)
            self._hub_rate = None
            self._set_hub_motor(self._stick.limit)

    def _set_hub_motor(self, force: float) -> None:
        """The hub's dry friction: a velocity motor holding the hub joint at rate 0 with at most ``force``."""
        pybullet.setJointMotorControl2(self.body, self._hub_joint, pybullet.VELOCITY_CONTROL, targetVelocity=0.0,
                                       force=force, physicsClientId=self.client)

    def _advance(self, tau: float) -> None:
        """``substeps`` engine steps with the motor torque ``tau`` [N m] held and the Table 1 friction torques
        recomputed from the rates at the start of each step."""
        pb, cid, body = pybullet, self.client, self.body
        pitch, hinge = self.joints["pitch"], self.joints["wheel_hinge"]
        idx = [pitch, hinge]
        motor = self.actuation == "motor"
        clamped = self.clamped
        mu_theta = self.params.plant.mu_theta  # imposed: no URDF joint measures the absolute wheel angle
        d_pitch, d_hinge = self._damping["pitch"], self._damping["wheel_hinge"]
        slides = [] if clamped else [n for n in ("slide_x", "slide_z")
                                     if self._damping[n] or self.joint_friction[n]]
        dry = {n: f for n, f in self._explicit_friction.items() if f}
        if slides or dry or self.hub.switching or self.hub.cogging:
            self._advance_general(tau, slides)
            return
        for _ in range(self.substeps):
            # Sense (rates at the start of the step), act, step.
            (_, phd, _, _), (_, hd, _, _) = pb.getJointStates(body, idx, physicsClientId=cid)
            if clamped:
                # The clamp takes every torque on the wheel; the frame gets tau, its own damping and the
                # reaction of the hinge's (Section 7.1).
                q_pitch, q_hinge = tau - d_pitch * phd, 0.0
                if d_hinge:
                    q_pitch += d_hinge * hd
            else:
                thd = phd + hd  # absolute wheel rate
                # Generalised forces on (pitch, hinge) whose projection onto (theta, phi) is Q_act - mu_theta
                # theta_dot (planar.joint_forces, written out here: this is the inner loop), plus each joint's own
                # damping in joint space.
                q_hinge = -mu_theta * thd + (-tau if motor else 0.0)
                q_pitch = q_hinge + tau - d_pitch * phd
                if d_hinge:
                    q_hinge -= d_hinge * hd
            pb.setJointMotorControlArray(body, idx, pb.TORQUE_CONTROL, forces=[q_pitch, q_hinge],
                                         physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)

    def _advance_general(self, tau: float, slides: list[str]) -> None:
        """The same as :meth:`_advance` for a URDF with damping or dry friction on its slides, or dry friction on
        any joint but the hub (the URDF's ``<dynamics friction>``: a torque ``-friction sign(rate)``, applied
        explicitly because Bullet ignores it), or a hub whose friction motor's force switches between static and
        kinetic per step (:class:`.hub.StickSlip`: the motor held in the last step if its torque, which Bullet
        reports, was below its force) or that cogs (the torque F_cog on the frame, -F_cog on wheel_hinge, from the
        hub angle at the step's start)."""
        pb, cid, body = pybullet, self.client, self.body
        names = ["pitch", "wheel_hinge", *slides]
        idx = [self.joints[n] for n in names]
        motor, clamped = self.actuation == "motor", self.clamped
        mu_theta = self.params.plant.mu_theta
        hub, stick, dry = self.hub, self._stick, self._explicit_friction
        for _ in range(self.substeps):
            states = pb.getJointStates(body, idx, physicsClientId=cid)
            rates = {n: s[1] for n, s in zip(names, states)}
            passive = {n: -self._damping[n] * v - dry[n] * math.copysign(1.0, v) * (v != 0.0)
                       for n, v in rates.items()}
            if hub.switching:  # the hub's rate: the hinge's, or -phi_dot with the wheel clamped
                w = -rates["pitch"] if clamped else rates["wheel_hinge"]
                if self._hub_rate is not None:  # the last step: the motor's torque against its force
                    applied = abs(states[0 if clamped else 1][3])
                    stick.update(self._hub_rate, w, applied < stick.limit * (1.0 - 1e-9))
                self._hub_rate = w
                self._set_hub_motor(stick.limit)
            cog = hub.cog(states[1][0])  # at the hub angle theta - phi = wheel_hinge
            if clamped:  # the wheel's share of the hinge's torque is the clamp's; the frame takes its reaction
                forces = {"pitch": tau + passive["pitch"] - passive["wheel_hinge"] + cog, "wheel_hinge": 0.0}
            else:
                q_theta = -mu_theta * (rates["pitch"] + rates["wheel_hinge"]) + (-tau if motor else 0.0)
                q_pitch, q_hinge = planar.joint_forces(q_theta, tau)
                forces = {"pitch": q_pitch + passive["pitch"], "wheel_hinge": q_hinge + passive["wheel_hinge"] - cog}
                forces.update({n: passive[n] for n in slides})
            pb.setJointMotorControlArray(body, idx, pb.TORQUE_CONTROL, forces=[forces[n] for n in names],
                                         physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)

    def estimate_options(self) -> tuple[dict[str, Any], float] | None:
        """The base class's (``r`` times the step, :meth:`estimate_ratio`); with the timestep default restored (one
        step per control interval) half that step, through ``restored_timestep``."""
        if "timestep" not in self.restored:
            return super().estimate_options()
        return {**self.options, "restored_timestep": self.timestep * 0.5}, 0.5

    def inert_defaults(self, *, clamped: bool) -> dict[str, str]:
        """On the clamped rig (the wheel held off the ground) the contact's settings; none for a user's URDF."""
        if not clamped or self.options["urdf_file"] is not None:
            return {}
        return dict.fromkeys(("contact-slop", "lateral-friction"), "no wheel-ground contact on the clamped rig")

    def estimate_ratio(self, ratios: Sequence[int] | None = None) -> float:
        """The base class's, but at most twice the step for a cylinder wheel or a user's URDF: a faceted hull's
        error is not smooth in the step (the cylinder ablation's: a finer step makes it worse)."""
        smooth = self.options["wheel_shape"] == "sphere" and self.options["urdf_file"] is None
        return super().estimate_ratio(ratios if smooth else (2,))

    def bare_run(self, n: int, tau) -> None:
        pb, cid, body = pybullet, self.client, self.body
        idx = [self.joints["pitch"], self.joints["wheel_hinge"]]
        mu_phi, mu_theta = self.params.plant.mu_phi, self.params.plant.mu_theta
        for t in torques(n, tau):
            for _ in range(self.substeps):  # friction on the absolute rates needs the rates every step
                (_, phd, _, _), (_, hd, _, _) = pb.getJointStates(body, idx, physicsClientId=cid)
                q_hinge = -mu_theta * (phd + hd) - t
                pb.setJointMotorControlArray(body, idx, pb.TORQUE_CONTROL,
                                             forces=[q_hinge + t - mu_phi * phd, q_hinge], physicsClientId=cid)
                pb.stepSimulation(physicsClientId=cid)

    def _observe(self) -> Observation:
        pb, cid = pybullet, self.client
        states = pb.getJointStates(self.body, [self.joints[n] for n in JOINTS], physicsClientId=cid)
        (x, *_), (z, *_), (ph, phd, *_), (h, hd, *_) = states  # a fixed (clamped) slide reads 0
        state = planar.from_joints(ph, h, phd, hd)
        rw = self.rw
        contacts = pb.getContactPoints(self.body, self.ground, self.links["wheel"], -1, physicsClientId=cid)
        normal = sum(c[9] for c in contacts)
        return Observation(state=state, x=float(x), diagnostics={
            "slip_m": x - rw * state[0], "penetration_m": rw - (self._axle_height + z), "normal_force_N": normal})

    def terms(self, state: np.ndarray, *, actuation: Actuation = "paper") -> DynamicsTerms:
        """Bullet's own M, C, G (``calculateMassMatrix``, ``calculateInverseDynamics``) at ``state``, projected
        onto (theta, phi) through the rolling constraint (:mod:`~unicycle_xval.engines.planar`); D and B as the
        adapter applies them (Table 1 friction and the actuation, as explicit joint torques; each joint's URDF
        friction, the hub's as its kinetic friction), the hub's cogging in G. Evaluated on a separate server
        holding the free-wheel model, so a run is not disturbed."""
        pb = pybullet
        if self._kin_client < 0:
            self._kin_client = pb.connect(pb.DIRECT)
            pb.setGravity(0.0, 0.0, -self.params.plant.g, physicsClientId=self._kin_client)
            self._kin_body = self._load(self._kin_client, clamped=False)
        cid, body = self._kin_client, self._kin_body
        p = self.params.plant
        jac = planar.rolling_jacobian(self.rw)
        q = (jac @ np.asarray(state[:2], dtype=float)).tolist()
        qd = (jac @ np.asarray(state[2:4], dtype=float)).tolist()
        zero = [0.0] * len(JOINTS)
        m_b = np.array(pb.calculateMassMatrix(body, q, physicsClientId=cid))
        g_b = np.array(pb.calculateInverseDynamics(body, q, zero, zero, physicsClientId=cid))
        cg_b = np.array(pb.calculateInverseDynamics(body, q, qd, zero, physicsClientId=cid))
        c_b = cg_b - g_b
        g_b[JOINTS.index("wheel_hinge")] += self.hub.cog(state[0] - state[1])  # -F_cog on the right-hand side
        # The friction the adapter applies (on the left-hand side): each joint's URDF damping in joint space and
        # mu_theta on the absolute wheel rate; and the actuation's joint torques for tau = 1.
        passive = np.array([self.joint_damping[n] * v + self.joint_friction[n] * np.sign(v) for n, v in zip(JOINTS, qd)])
        f_pitch, f_hinge = planar.joint_forces(p.mu_theta * state[2], 0.0)
        passive[2:] += (f_pitch, f_hinge)
        u_pitch, u_hinge = planar.joint_forces(-1.0 if actuation == "motor" else 0.0, 1.0)
        return planar.project(jac, m_b, c_b, g_b, passive, np.array([0.0, 0.0, u_pitch, u_hinge]))

    def close(self) -> None:
        for attr in ("client", "_kin_client"):
            cid = getattr(self, attr, -1)
            if cid >= 0:
                try:
                    pybullet.disconnect(physicsClientId=cid)
                except pybullet.error:
                    pass
                setattr(self, attr, -1)

    @classmethod
    def model_card(cls, path: str | os.PathLike, params: Params) -> ModelCard:
        """What the URDF file ``path`` holds, read back from PyBullet as it loads the file (every joint at 0,
        ``URDF_USE_INERTIA_FROM_FILE``), next to ``params`` (the reference's); see :func:`.bullet.model_card`."""
        return bullet.model_card(path, params, timestep=cls.OPTIONS["timestep"].default)
