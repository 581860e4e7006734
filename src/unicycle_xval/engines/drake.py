"""Drake plants ``drake`` (ideal rolling through a coupler constraint) and ``drake-contact`` (the wheel rolling on
a half-space through point contact): pydrake's ``MultibodyPlant``, discrete, on its SAP solver.

There is no model file: the tree is built here from the parameters in use. (Drake's parser reads
``models/unicycle.urdf``, but there the wheel's joint is relative to the frame, so rolling is the three-joint
constraint x = rw (pitch + wheel_hinge), which Drake's two-joint coupler cannot express.)

z is up, the motion is in the x-z plane and every hinge turns about +y; a rotation about +y takes +z towards +x,
so positive phi tilts the frame's centre of mass towards +x and positive theta rolls the wheel towards +x::

    drake:          world --slide_x (prismatic x, at height rw)--> carriage (massless: the axle)
    drake-contact:  world --slide_x (prismatic x)--> carriage_x (massless)
                          --slide_z (prismatic z, at height rw)--> carriage (massless: the axle)
    both:           carriage --pitch (revolute y, damping mu_phi)--> frame (mf; centre of mass rf above the axle;
                                                                            If about it)
                    carriage --wheel_absolute (revolute y, damping mu_theta)--> wheel (mw; Iw about the axle)

``pitch`` = phi and ``wheel_absolute`` = theta are the suite's own absolute angles (the wheel's joint hangs off the
carriage, not off the frame), so Table 1's viscous friction on the absolute rates is each joint's own damping,
which SAP applies implicitly ((M + h D) v+ = M v + h (Q - C v - G), q+ = q + h v+: semi-implicit Euler, first
order), and the actuation is a generalised force on the applied-generalized-force input port, held over the
control interval: ``paper`` +tau on ``pitch`` (reacted by the world through the carriage), ``motor`` +tau on
``pitch`` and -tau on ``wheel_absolute``.

Rolling, ``drake``: ``AddCouplerConstraint(slide_x, wheel_absolute, gear_ratio=rw, offset=0)``, x = rw theta, a
SAP holonomic constraint. Its compliance is Drake's own near-rigid one (not settable from Python; the
near-rigid threshold option does not reach it): the residual |x - rw theta| is ~1e-9 m.

Rolling, ``drake-contact``: a ``Sphere(rw)`` named ``tyre`` on the wheel on a ``HalfSpace`` named ``ground`` on
the world (z = 0), point contact, both with the point stiffness ``contact_stiffness``, the relaxation time
``contact_relaxation_time`` and the Coulomb coefficient ``friction`` (Drake combines stiffness in series, k/2,
relaxation times as a sum and friction as 2 mu1 mu2 / (mu1 + mu2) = mu). Every run starts with the tyre at its
static sink, ``slide_z`` = -(mf + mw) g / (k/2): the contact's vertical motion is overdamped (relaxation time
2 x 0.1 s), so a tyre set down at zero depth would take a second to settle.

The hub (:mod:`.hub`; off by default): Drake's joints have damping but no dry friction, and the hub's rate
theta_dot - phi_dot is no joint's here, so its torque F on the frame (reacted on the wheel: +F on ``pitch``, -F on
``wheel_absolute``) is an explicit generalised force, recomputed before every SAP step from the state then, and
stick-aware: a slipping hub gets the kinetic ``f_k sign(w)``, unless that would reverse w within the step; then,
and while stuck, the step is evaluated without the hub's friction and with a unit hub torque, which gives (the step
being linear in the applied force: exactly without contact, nearly with it, the next step's test taking up the
rest) the torque F_s that ends the step at w = 0: within the static ``f_s`` the hub
sticks with F_s, beyond it slips with ``f_k sign(F_s)``. A stuck step costs three SAP evaluations, a slipping one
one, the step in which it stops four. Cogging is F_cog at the hub angle at the step's start, held over the step.

Clamped rig (Section 7.1): ``slide_x`` and ``wheel_absolute`` (and ``slide_z``) are locked in the context
(``Joint.Lock``: SAP takes the locked velocities out of its problem, so they stay exactly 0), and the coupler is
deactivated (between two locked joints its Jacobian is empty and SAP's line search gives NaN). On the floor the
axle is held at its height rw, the tyre just touching the ground, and a collision filter in the context takes the
tyre-ground pair out of the contact problem (solved, a contact between locked bodies changes nothing but costs
ten times the step). Either way only the pitch moves, and the two variants give the same run bit for bit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

try:
    from pydrake.geometry import (
        AddContactMaterial, CollisionFilterDeclaration, GeometrySet, HalfSpace, ProximityProperties, SceneGraphConfig,
        Sphere)
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import (
        AddMultibodyPlant, ApplyMultibodyPlantConfig, CoulombFriction, MultibodyPlant, MultibodyPlantConfig)
    from pydrake.multibody.tree import (
        FixedOffsetFrame, MultibodyForces, PrismaticJoint, RevoluteJoint, RotationalInertia, SpatialInertia)
    from pydrake.systems.framework import DiagramBuilder
except ModuleNotFoundError as exc:  # the registry turns this into SimulatorUnavailable
    raise ModuleNotFoundError(f"{exc} (the Drake simulators need the package `drake`: pip install drake; wheels "
                              "exist for Linux and macOS only)", name=exc.name) from None

from ..core.dynamics import Actuation
from ..core.plant import (
    SMOOTH_FIRST_ORDER, DynamicsTerms, Observation, Option, Plant, boolean, optional, positive, steps_per_interval,
    torques)
from . import planar
from .drake_config import (
    DEFAULT_CONTACT_STIFFNESS, DEFAULT_RELAXATION_TIME, DEFAULT_TIMESTEP, HIDDEN_DEFAULTS, PLANT_CONFIG, Y_AXIS,
    _without_harmless_warning, read_proximity, restored_timestep, rolling_jacobian)
from .hub import Hub


class DrakePlant(Plant):
    """The unicycle as a Drake ``MultibodyPlant`` on the discrete SAP solver, rolling ideally through a coupler
    constraint (``contact=False``, ``drake``) or on a half-space by point contact (``contact=True``,
    ``drake-contact``); see the module docstring for the tree.

    Options (keyword-only):

    ``contact``, default False
        Roll on the ground by point contact instead of the coupler constraint.
    ``timestep`` [s], default 2.5e-4
        SAP step; must divide the control interval. The error against ``lagrange`` is first order in it.
    ``contact_stiffness`` [N/m], default 1e10
        Point-contact stiffness of the tyre and of the ground, each (in series k/2); contact only.
    ``contact_relaxation_time`` [s], default 0.1
        SAP's dissipation time scale of the tyre and of the ground, each (summed); contact only.
    ``friction``, default: the parameter ``mu_tyre`` (1)
        Coulomb coefficient (static = dynamic) of the tyre and the ground, each (combined: the same); contact only.

    Drake's hidden defaults, what the suite sets each to and how ``restore`` puts them back: see
    :mod:`.drake_config`.

    Diagnostics: ``constraint_residual_m`` = |x - rw theta| (``drake``; on the clamped rig max(|x|, rw |theta|));
    ``slip_m`` = x - rw theta, ``penetration_m`` = rw - axle height (negative: lifted off), ``normal_force_N`` and
    ``traction_ratio`` = |F_t| / F_n of the tyre-ground contact over the interval's last step (``drake-contact``).
    """

    engine = "Drake"
    ESTIMATE_RATIOS = SMOOTH_FIRST_ORDER
    OPTIONS = {
        "contact": Option(False, boolean, "roll on a half-space by point contact instead of the coupler"),
        "timestep": Option(DEFAULT_TIMESTEP, positive, "SAP step [s]; must divide the control interval"),
        "contact_stiffness": Option(DEFAULT_CONTACT_STIFFNESS, positive,
                                    "point stiffness of the tyre and of the ground, each [N/m] (contact)"),
        "contact_relaxation_time": Option(DEFAULT_RELAXATION_TIME, positive,
                                          "SAP relaxation time of the tyre and of the ground, each [s] (contact)"),
        "friction": Option(None, optional(positive), "Coulomb coefficient of the tyre and the ground (contact); "
                                                     "default: the parameter mu_tyre"),
        "restored_timestep_scale": Option(1.0, positive, "scale on the step of a restored `timestep` default: the "
                                                         "error-estimate run's finer step"),
    }
    HIDDEN_DEFAULTS = HIDDEN_DEFAULTS

    def estimate_options(self) -> tuple[dict[str, Any], float] | None:
        """The base class's (``r`` times the step, or half); with ``timestep`` restored, the twin restores it too,
        so its step is scaled through ``restored_timestep_scale``."""
        options, ratio = super().estimate_options()
        if "timestep" in self.restored:
            options["timestep"] = self.options["timestep"]
            options["restored_timestep_scale"] *= ratio
        return options, ratio

    def inert_defaults(self, *, clamped: bool) -> dict[str, str]:
        """Without a tyre contact (the coupler, or the clamped rig) the contact settings (SAP's near-rigid
        threshold is its regularisation of stiff contacts). Everywhere, the sampled output ports: the adapter
        takes the unrestricted update in a scratch state and copies it back, reading the contact force sampled
        with it, so the run is the same step for step. With a tyre contact, the contact model too, while no
        geometry has a hydroelastic compliance (SceneGraph's default, 'undefined'): hydroelastic-with-fallback
        then falls back to the same point contact on the one pair there is."""
        inert = {"sampled-output-ports": "the same steps: the unrestricted update is taken in a scratch state and "
                                         "copied back, its contact force read with it"}
        if self.contact and not clamped:
            if SceneGraphConfig().default_proximity_properties.compliance_type == "undefined":
                inert["contact-model"] = ("no geometry is hydroelastic (SceneGraph's default compliance "
                                          "'undefined'): the fallback is the same point contact")
            return inert
        why = "no tyre contact here (" + ("the clamped rig holds the tyre off the ground" if self.contact
                                          else "it rolls by a coupler constraint") + ")"
        return {**inert, **dict.fromkeys(("discrete-contact-approximation", "contact-model",
                                          "sap-near-rigid-threshold", "point-contact-stiffness",
                                          "default-friction"), why)}

    # --- build ----------------------------------------------------------------------------------------------
    def _build(self) -> None:
        o, p = self.options, self.params.plant
        self.contact = contact = o["contact"]
        self.name = "drake-contact" if contact else "drake"
        self.diagnostic_names = (("slip_m", "penetration_m", "normal_force_N", "traction_ratio") if contact
                                 else ("constraint_residual_m",))
        self.rw = p.rw
        restored = self.restored
        if "timestep" in restored:  # the restored default wins over the option
            self.timestep = restored_timestep(self.params, o["restored_timestep_scale"])
            self.substeps = steps_per_interval(self.timestep, self.params)
        drake_default = SceneGraphConfig().default_proximity_properties
        self.friction = (drake_default.dynamic_friction if "default-friction" in restored
                         else p.mu_tyre if o["friction"] is None else o["friction"])
        self.config = MultibodyPlantConfig(time_step=self.timestep, **PLANT_CONFIG)
        if restored:
            engine = MultibodyPlantConfig()
            for name, field in (("discrete-contact-approximation", "discrete_contact_approximation"),
                                ("contact-model", "contact_model"),
                                ("sap-near-rigid-threshold", "sap_near_rigid_threshold"),
                                ("sampled-output-ports", "use_sampled_output_ports")):
                if name in restored:
                    setattr(self.config, field, getattr(engine, field))
        self._sampled = self.config.use_sampled_output_ports
        self.diagram = None
        if contact:  # contact needs a SceneGraph: a diagram of the two
            builder = DiagramBuilder()
            plant, self.scene_graph = AddMultibodyPlant(self.config, builder)
        else:
            plant = MultibodyPlant(time_step=self.timestep)
            ApplyMultibodyPlantConfig(self.config, plant)
            self.scene_graph = None
        self.plant = plant
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -p.g])

        inf = math.inf
        world = plant.world_body()
        carriage = plant.AddRigidBody("carriage", SpatialInertia.Zero())
        joints = {}
        if contact:
            carriage_x = plant.AddRigidBody("carriage_x", SpatialInertia.Zero())
            joints["slide_x"] = plant.AddJoint(PrismaticJoint(
                "slide_x", world.body_frame(), carriage_x.body_frame(), [1.0, 0.0, 0.0], -inf, inf, 0.0))
            axle0 = plant.AddFrame(FixedOffsetFrame("axle_rest", carriage_x.body_frame(),
                                                    RigidTransform([0.0, 0.0, p.rw])))
            joints["slide_z"] = plant.AddJoint(PrismaticJoint(
                "slide_z", axle0, carriage.body_frame(), [0.0, 0.0, 1.0], -inf, inf, 0.0))
        else:
            axle0 = plant.AddFrame(FixedOffsetFrame("axle_rest", world.body_frame(),
                                                    RigidTransform([0.0, 0.0, p.rw])))
            joints["slide_x"] = plant.AddJoint(PrismaticJoint(
                "slide_x", axle0, carriage.body_frame(), [1.0, 0.0, 0.0], -inf, inf, 0.0))
        # Only the inertia about y enters planar motion: the frame's is If about each axis (always a valid body),
        # the wheel's that of a thin disk (Iw/2 about its diameters).
        frame = plant.AddRigidBody("frame", SpatialInertia.MakeFromCentralInertia(
            p.mf, np.array([0.0, 0.0, p.rf]), RotationalInertia(p.If, p.If, p.If)))
        wheel = plant.AddRigidBody("wheel", SpatialInertia.MakeFromCentralInertia(
            p.mw, np.zeros(3), RotationalInertia(p.Iw / 2, p.Iw, p.Iw / 2)))
        joints["pitch"] = plant.AddJoint(RevoluteJoint(
            "pitch", carriage.body_frame(), frame.body_frame(), Y_AXIS, -inf, inf, p.mu_phi))
        joints["wheel_absolute"] = plant.AddJoint(RevoluteJoint(
            "wheel_absolute", carriage.body_frame(), wheel.body_frame(), Y_AXIS, -inf, inf, p.mu_theta))
        for joint in joints.values():
            joint.set_velocity_limits([-inf], [inf])
            joint.set_acceleration_limits([-inf], [inf])
        self.joints = joints
        self.coupler = None if contact else plant.AddCouplerConstraint(
            joints["slide_x"], joints["wheel_absolute"], p.rw, 0.0)  # slide_x = rw wheel_absolute + 0
        self.geometry: dict[str, Any] = {}
        if contact:
            for name, body, shape in (("tyre", wheel, Sphere(p.rw)), ("ground", world, HalfSpace())):
                props = ProximityProperties()
                AddContactMaterial(point_stiffness=(None if "point-contact-stiffness" in restored
                                                    else o["contact_stiffness"]),
                                   friction=(None if "default-friction" in restored
                                             else CoulombFriction(self.friction, self.friction)),
                                   properties=props)  # a property left out: SceneGraph's default is in force
                props.AddProperty("material", "relaxation_time", o["contact_relaxation_time"])
                self.geometry[name] = plant.RegisterCollisionGeometry(body, RigidTransform(), shape, name, props)
        plant.Finalize()

        if contact:
            self.diagram = builder.Build()
            with _without_harmless_warning():
                self.root_context = self.diagram.CreateDefaultContext()
            self.context = plant.GetMyMutableContextFromRoot(self.root_context)
            self._scene_graph_context = self.scene_graph.GetMyMutableContextFromRoot(self.root_context)
            # The clamped rig's "tyre off the ground": a collision filter in the context, applied while clamped.
            self._no_tyre_contact = CollisionFilterDeclaration().ExcludeBetween(
                GeometrySet(self.geometry["tyre"]), GeometrySet(self.geometry["ground"]))
            self._filter_id = None
        else:
            self.root_context = self.context = plant.CreateDefaultContext()
        ctx = self.context
        self.joint_names = tuple(sorted(joints, key=lambda n: joints[n].velocity_start()))
        # every joint has one position and one velocity, at the same index: q and v share the rolling Jacobian
        assert all(j.position_start() == j.velocity_start() and j.num_positions() == 1 for j in joints.values())
        self._iq = {n: j.position_start() for n, j in joints.items()}
        self._iv = {n: j.velocity_start() for n, j in joints.items()}
        self.nv = plant.num_velocities()
        plant.get_actuation_input_port().FixValue(ctx, np.zeros(plant.num_actuated_dofs()))
        self._force_port_value = plant.get_applied_generalized_force_input_port().FixValue(ctx, np.zeros(self.nv))
        self._Q = np.zeros(self.nv)
        self._unit = np.zeros(self.nv)  # the generalised force per unit tau of the actuation in force
        self.hub = Hub.from_params(p)
        self._hub_dir = np.zeros(self.nv)  # the generalised force of a unit hub torque on the frame
        self._hub_dir[self._iv["pitch"]], self._hub_dir[self._iv["wheel_absolute"]] = 1.0, -1.0
        self._contact_port = plant.get_contact_results_output_port() if contact else None
        # Sampled output ports (restored): the step is an unrestricted update of the whole state, taken into a
        # scratch state of the same layout (the step's results sampled with it).
        self._scratch = plant.CreateDefaultContext() if self._sampled else None
        self._blank = plant.CreateDefaultContext() if self._sampled else None  # its step memory empty
        self._probe = None  # a context of its own for terms()
        self._jac = rolling_jacobian(p.rw, self.joint_names)
        # The static sink: where the weight of the whole unicycle rests on the series stiffness of tyre and ground.
        self.k_series = self._combined_stiffness() if contact else math.inf
        self._sink = -(p.mf + p.mw) * p.g / self.k_series if contact else 0.0
        self._fn = self._ratio = 0.0
        self.reset(np.zeros(4), clamped=False, actuation="paper")

    def _combined_stiffness(self) -> float:
        """The tyre-ground point stiffness Drake uses [N/m], from the two geometries' own properties (series); a
        geometry given none has SceneGraph's default (``point-contact-stiffness`` restored)."""
        default = SceneGraphConfig().default_proximity_properties.point_stiffness
        k = [self.proximity_properties(name).get("material/point_contact_stiffness", default)
             for name in ("tyre", "ground")]
        return k[0] * k[1] / (k[0] + k[1])

    def proximity_properties(self, name: str, *, in_force: bool = False) -> dict[str, Any]:
        """The proximity properties the SceneGraph holds for geometry ``name`` (``tyre``, ``ground``), as
        ``"group/property" -> value`` (a friction as its (static, dynamic) pair): as registered, or with
        ``in_force`` those of the running context, SceneGraph's defaults filled in where the geometry gave none
        (a value pydrake cannot read, e.g. the hydroelastic compliance type, is left out)."""
        if in_force:
            inspector = self.scene_graph.get_query_output_port().Eval(self._scene_graph_context).inspector()
        else:
            inspector = self.scene_graph.model_inspector()
        return read_proximity(inspector, self.geometry[name])

    # --- the contract ---------------------------------------------------------------------------------------
    def _reset(self, theta: float, phi: float, theta_dot: float, phi_dot: float) -> None:
        plant, ctx, joints = self.plant, self.context, self.joints
        clamped = self.clamped
        locked = ("slide_x", "slide_z", "wheel_absolute") if clamped else ()
        for name, joint in joints.items():
            if name in locked:
                joint.Lock(ctx)
            elif joint.is_locked(ctx):
                joint.Unlock(ctx)
        if self.coupler is not None:
            plant.SetConstraintActiveStatus(ctx, self.coupler, not clamped)
        if self.contact and clamped != (self._filter_id is not None):
            # A contact between locked bodies at zero depth is a SAP constraint with an empty Jacobian: exact but
            # ten times the cost of the step. The clamped rig holds the tyre just clear of contact instead.
            manager = self.scene_graph.collision_filter_manager(self._scene_graph_context)
            if clamped:
                self._filter_id = manager.ApplyTransient(self._no_tyre_contact)
            else:
                manager.RemoveDeclaration(self._filter_id)
                self._filter_id = None
        q, v = np.zeros(self.nv), np.zeros(self.nv)
        iq, iv, rw = self._iq, self._iv, self.rw
        q[iq["slide_x"]], v[iv["slide_x"]] = rw * theta, rw * theta_dot
        q[iq["pitch"]], v[iv["pitch"]] = phi, phi_dot
        q[iq["wheel_absolute"]], v[iv["wheel_absolute"]] = theta, theta_dot
        if self.contact:
            q[iq["slide_z"]] = 0.0 if clamped else self._sink
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        unit = self._unit
        unit[:] = 0.0
        unit[iv["pitch"]] = 1.0
        if self.actuation == "motor" and not clamped:
            unit[iv["wheel_absolute"]] = -1.0
        self._set_force(0.0)
        self._stuck = False  # decided by the first step's stick test (at w = 0) or its sign of w
        self._fn = self._ratio = 0.0
        if self._sampled:  # forget the last run's sampled step: a reset starts afresh, as a new plant
            for i in range(ctx.num_abstract_states()):
                ctx.get_mutable_abstract_state(i).SetFrom(self._blank.get_abstract_state(i))
        self._fresh = True
        if self.contact and not clamped:
            self._read_contact()

    def _set_force(self, tau: float, hub: float = 0.0) -> None:
        """The applied generalised force of the motor torque ``tau`` and a hub torque ``hub`` on the frame [N m]."""
        np.multiply(self._unit, tau, out=self._Q)
        if hub:
            self._Q += hub * self._hub_dir
        # GetMutableData() tells the context the input changed (a pydrake FixedInputPortValue has no
        # GetMutableVectorData); the vector is then overwritten in place.
        self._force_port_value.GetMutableData().get_mutable_value().SetFromVector(self._Q)

    def _update(self) -> np.ndarray:
        """The next step's [q; v] from the context, not yet committed (:meth:`_commit`)."""
        if self._sampled:
            scratch = self._scratch
            scratch.SetTimeStateAndParametersFrom(self.context)
            self.plant.CalcForcedUnrestrictedUpdate(self.context, scratch.get_mutable_state())
            return scratch.get_discrete_state_vector().value()
        return self.plant.EvalUniquePeriodicDiscreteUpdate(self.context).value()

    def _commit(self, update: np.ndarray) -> None:
        """Take the step :meth:`_update` last computed (``update``)."""
        if self._sampled:  # the plant's state: [q; v] and the step's sampled results (abstract)
            ctx, scratch = self.context, self._scratch
            ctx.SetDiscreteState(update)
            for i in range(scratch.num_abstract_states()):
                ctx.get_mutable_abstract_state(i).SetFrom(scratch.get_abstract_state(i))
            self._fresh = False
        else:
            self.context.SetDiscreteState(update)

    def _advance(self, tau: float) -> None:
        if self.hub.on:
            self._advance_hub(tau)
            return
        self._set_force(tau)
        if self._sampled:
            for _ in range(self.substeps):
                self._commit(self._update())
            if self.contact and not self.clamped:
                self._read_contact()  # the last step's contact force, sampled with it
            return
        plant, ctx = self.plant, self.context
        for _ in range(self.substeps - 1):
            ctx.SetDiscreteState(plant.EvalUniquePeriodicDiscreteUpdate(ctx).value())
        update = plant.EvalUniquePeriodicDiscreteUpdate(ctx).value()
        if self.contact and not self.clamped:
            self._read_contact()  # the last step's contact force: cached with the update just computed
        ctx.SetDiscreteState(update)

    def _advance_hub(self, tau: float) -> None:
        """One interval of SAP steps with the hub's torque recomputed before each (see the module docstring)."""
        plant, ctx, hub = self.plant, self.context, self.hub
        nq = plant.num_positions()
        wheel, pitch = self._iv["wheel_absolute"], self._iv["pitch"]
        qw, qp, vw, vp = self._iq["wheel_absolute"], self._iq["pitch"], nq + wheel, nq + pitch

        def step(hub_torque: float) -> np.ndarray:
            self._set_force(tau, hub_torque)
            return self._update()

        for _ in range(self.substeps):
            x = ctx.get_discrete_state_vector().value()
            cog = hub.cog(x[qw] - x[qp])
            w = x[vw] - x[vp]  # the hub's rate (-phi_dot on the clamped rig: the wheel is locked)
            update = None
            if hub.dry and not self._stuck and w != 0.0:  # slipping: the kinetic friction, unless it reverses w
                update = step(cog + hub.fk * math.copysign(1.0, w))
                if (update[vw] - update[vp]) * w <= 0.0:
                    update = None
            if update is None and hub.dry:  # the stick test: the step is linear in the hub torque
                free = step(cog)
                w_free = free[vw] - free[vp]
                unit = step(cog + 1.0)
                stick = w_free / (w_free - (unit[vw] - unit[vp]))  # the friction torque that ends at w = 0
                self._stuck = abs(stick) <= hub.fs
                update = step(cog + (stick if self._stuck else math.copysign(hub.fk, stick)))
            elif update is None:  # cogging alone
                update = step(cog)
            else:
                self._stuck = False
            if self._sampled:  # the update last computed is the one taken; its contact force sampled with it
                self._commit(update)
                if self.contact and not self.clamped:
                    self._read_contact()
                continue
            if self.contact and not self.clamped:
                self._read_contact()  # this step's contact force: cached with the update just computed
            ctx.SetDiscreteState(update)

    def _read_contact(self) -> None:
        """The contact force of the step from the state in the context (sampled output ports: of the step just
        taken, or after a reset of the next one, computed aside)."""
        if self._sampled and self._fresh:
            self._update()  # the step from here, into the scratch context, whose sampled results are read
            results = self._contact_port.Eval(self._scratch)
        else:
            results = self._contact_port.Eval(self.context)
        fn = ft = 0.0
        for i in range(results.num_point_pair_contacts()):
            f = results.point_pair_contact_info(i).contact_force()  # on body B, in the world frame
            fn += abs(f[2])
            ft += math.hypot(f[0], f[1])
        self._fn, self._ratio = fn, (ft / fn if fn > 0.0 else 0.0)

    def bare_run(self, n: int, tau) -> None:
        plant, ctx = self.plant, self.context
        for t in torques(n, tau):
            self._set_force(t)
            if self._sampled:
                for _ in range(self.substeps):
                    self._commit(self._update())
                continue
            for _ in range(self.substeps):
                ctx.SetDiscreteState(plant.EvalUniquePeriodicDiscreteUpdate(ctx).value())

    def _observe(self) -> Observation:
        plant, ctx, iq, iv, rw = self.plant, self.context, self._iq, self._iv, self.rw
        q, v = plant.GetPositions(ctx), plant.GetVelocities(ctx)
        x = float(q[iq["slide_x"]])
        theta = float(q[iq["wheel_absolute"]])
        state = np.array([theta, q[iq["pitch"]], v[iv["wheel_absolute"]], v[iv["pitch"]]])
        if self.contact:
            diags = {"slip_m": x - rw * theta, "penetration_m": 0.0 - float(q[iq["slide_z"]]),
                     "normal_force_N": self._fn, "traction_ratio": self._ratio}
        else:
            diags = {"constraint_residual_m": planar.constraint_residual(x, theta, rw, clamped=self.clamped)}
        return Observation(state=state, x=x, diagnostics=diags)

    def terms(self, state: np.ndarray, *, actuation: Actuation = "paper") -> DynamicsTerms:
        """Drake's own M (``CalcMassMatrix``), C (``CalcBiasTerm``: C(q, v) v), G (minus
        ``CalcGravityGeneralizedForces``, which is on the right-hand side) and D (minus the generalised part of
        ``CalcForceElementsContribution``: the joint damping) at ``state``, free-rolling wheel, projected onto
        (theta, phi) through the rolling Jacobian; B the generalised force the adapter applies per unit tau. The
        hub's kinetic friction (in D) and cogging (in G) are the torques the adapter applies (Drake has neither).
        Evaluated in a context of its own, so a run in progress is not disturbed."""
        plant = self.plant
        if self._probe is None:
            self._probe = plant.CreateDefaultContext()
            self._forces = MultibodyForces(plant)
        ctx, jac = self._probe, self._jac
        plant.SetPositions(ctx, jac @ np.asarray(state[:2], dtype=float))
        plant.SetVelocities(ctx, jac @ np.asarray(state[2:4], dtype=float))
        mass = plant.CalcMassMatrix(ctx)
        bias = plant.CalcBiasTerm(ctx)
        gravity = -plant.CalcGravityGeneralizedForces(ctx)
        forces = self._forces
        forces.SetZero()
        plant.CalcForceElementsContribution(ctx, forces)
        passive = -forces.generalized_forces()
        if self.hub.on:  # on the left-hand side: minus the hub torque's generalised force
            w = float(state[2] - state[3])
            passive = passive - self.hub.fk * float(np.sign(w)) * self._hub_dir
            gravity = gravity - self.hub.cog(float(state[0] - state[1])) * self._hub_dir
        unit = np.zeros(self.nv)
        unit[self._iv["pitch"]] = 1.0
        if actuation == "motor":
            unit[self._iv["wheel_absolute"]] = -1.0
        return planar.project(jac, mass, bias, gravity, passive, unit)
