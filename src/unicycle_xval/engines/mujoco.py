"""MuJoCo plants ``mujoco`` (ideal rolling constraint) and ``mujoco-contact`` (frictional contact on a floor).

Both are built from ``models/unicycle.xml`` (``models/scene.xml`` adds the floor), or from a user's MJCF with the
same names (the ``model_file`` option, ``--mjcf``; :func:`read_model_file`), through :class:`mujoco.MjSpec`, with
every plant number replaced by the parameters in use (:func:`build_spec`); the options an attaching model would
drop (timestep, integrator, contact cone) are set in code (:func:`build_model`).

Generalised coordinates, by joint name: ``slide_x`` = x, ``slide_z`` = axle height - rw (contact only),
``pitch`` = phi, ``wheel_hinge`` = theta - phi. Ideal rolling: the tendon equality ``rolling`` holds the fixed
tendon ``slip`` = x - rw theta at zero. Clamped rig (Section 7.1): the equalities ``clamp_x`` and ``clamp_wheel``
hold x = 0 and theta = 0. Friction (Table 1) on the absolute rates: damping mu_phi on the joint ``pitch`` and
mu_theta on the fixed tendon ``wheel_absolute`` = theta; RK4 applies both explicitly. Actuation ``paper``: a
torque on the frame reacted by the world (``xfrc_applied`` on body ``frame``); ``motor``: the actuator
``hub_motor`` (frame +tau, wheel -tau).

The hub (:mod:`.hub`; off by default): its kinetic dry friction is MuJoCo's ``frictionloss`` on ``wheel_hinge``
(the suite's model: ``hub_coulomb_Nm``; a user's file: its own, with no static friction or cogging added), a soft
constraint made as hard as the equalities (:data:`FRICTION_SOLIMP`, which also gives its creep). MuJoCo's
frictionloss is one value, static = kinetic; a static friction above the kinetic sets ``dof_frictionloss`` per
step to the static value below the stick speed and the kinetic one above, and cogging is ``qfrc_applied``
-F_cog on ``wheel_hinge`` per step. Either makes the plant step one ``mj_step`` at a time; otherwise it steps the
interval in one call.
"""

from __future__ import annotations

import math
import os
from typing import Any

import mujoco
import numpy as np

from ..core.dynamics import Actuation
from ..core.modelcard import ModelCard, Part, planar_parameters
from ..core.params import Params
from ..core.plant import (
    DynamicsTerms, Observation, Option, Plant, at_least, boolean, one_of, optional, path, positive,
    steps_per_interval, torques)
from . import planar
from .hub import Hub, StickSlip
from .mujoco_model import (
    CONES, DEFAULT_TIMESTEP, HIDDEN_DEFAULTS, INTEGRATORS, build_model, read_model_file, restored_timestep,
    rolling_radius)


class MujocoPlant(Plant):
    """The unicycle in MuJoCo, rolling ideally (``contact=False``) or by frictional contact (``contact=True``).

    Options: see :attr:`OPTIONS` (and :func:`build_model`). Diagnostics: ``constraint_residual_m``, the largest
    violation of the active kinematic constraint at the wheel rim [m] (``mujoco``); ``slip_m`` = x - rw theta,
    ``penetration_m`` = the tyre's depth in the floor (negative: lifted off) and ``traction_ratio`` = |F_t| / F_n,
    the friction coefficient the contact needs (``mujoco-contact``). ``rw`` is the model's own: the rolling
    constraint's radius (``mujoco``) or the tyre's (``mujoco-contact``).

    Hidden defaults (:data:`HIDDEN_DEFAULTS`; the option ``restore``, ``"all"`` for ``--profile defaults``): each
    restored one is MuJoCo's own value read from a fresh ``MjSpec``, and it wins over the option or model setting
    it conflicts with: a restored ``timestep`` ignores the option ``timestep`` (MuJoCo's 2 ms does not divide the
    1 ms control interval: the largest step that does, 1 ms, one step per interval; the error-estimate twin scales
    it by ``restored_timestep_scale``), ``integrator-euler`` the option ``integrator``, ``pyramidal-cone`` and
    ``impratio`` the options ``cone`` and ``impratio``, ``equality-solref`` and ``frictionloss-solref`` the option
    ``constraint_timeconst`` (with a restored ``timestep`` alone the suite's 2 x timestep is 2 ms), and the tyre's
    (``contact-*``) what the model file says. On ``mujoco`` the contact defaults change the model (read back) but
    not the run: nothing collides. Not hidden, so not listed: the Newton solver, ``noslip_iterations`` 0,
    ``condim`` 3 (MuJoCo's defaults, kept), the tyre's torsional and rolling friction (unused with condim 3), the
    energy flag (a diagnostic; it changes no force).
    """

    engine = "MuJoCo"
    OPTIONS = {
        "contact": Option(False, boolean, "roll on a floor by frictional contact instead of the ideal constraint"),
        "timestep": Option(DEFAULT_TIMESTEP, positive, "engine step [s]; must divide the control interval"),
        "integrator": Option("RK4", one_of(*INTEGRATORS), "MuJoCo integrator"),
        "cone": Option(None, optional(one_of(*CONES)), "friction cone (contact); default: the model's"),
        "impratio": Option(None, optional(at_least(1.0)),
                           "tangential to normal impedance ratio (contact); default: the model's"),
        "constraint_timeconst": Option(None, optional(positive),
                                       "time constant of the equality constraints [s]; default 2 x timestep"),
        "model_file": Option(None, optional(path), "a user's MJCF, simulated as written, in place of the suite's "
                                                   "model built from the parameters"),
        "contact_timeconst_scale": Option(1.0, positive, "scale on the time constant (solref) of every colliding "
                                                         "geom: the error-estimate run's coarser contact"),
        "restored_timestep_scale": Option(1.0, positive, "scale on the step of a restored `timestep` default: the "
                                                         "error-estimate run's finer step"),
    }
    HIDDEN_DEFAULTS = HIDDEN_DEFAULTS

    def estimate_options(self) -> tuple[dict[str, Any], float] | None:
        """Twice the step (or half), and with it every soft constraint's time constant: the equalities' (2 x the
        step unless set) and, for contact, the tyre's. The error is the constraints' softness, which grows as
        their time constant squared (the registry's order 2)."""
        ratio = 2.0 if self.substeps % 2 == 0 else 0.5
        o = dict(self.options, timestep=self.timestep * ratio)
        if "timestep" in self.restored:  # the twin restores it too: its step is scaled through the option
            o["timestep"] = self.options["timestep"]
            o["restored_timestep_scale"] *= ratio
        if o["constraint_timeconst"] is not None:
            o["constraint_timeconst"] *= ratio
        o["contact_timeconst_scale"] *= ratio
        return o, ratio

    def inert_defaults(self, *, clamped: bool) -> dict[str, str]:
        """Without a tyre contact (the ideal-rolling model, or the clamped rig, which takes the tyre out of
        collision) the contact settings; with the tyre rolling on its contact, the equalities' (none is active);
        without dry friction at the hub, the friction constraint's. None for a user's model file."""
        if self.model_file is not None:
            return {}
        inert: dict[str, str] = {}
        if not self.contact or clamped:
            inert.update(dict.fromkeys(("pyramidal-cone", "impratio", "contact-solref", "contact-solimp",
                                        "contact-priority"),
                                       "no tyre contact here (" + ("the clamped rig takes the tyre out of collision"
                                                                   if self.contact else "it rolls by an equality")
                                       + ")"))
        else:
            inert.update(dict.fromkeys(("equality-solref", "equality-solimp"),
                                       "no equality is active (the tyre rolls on its contact)"))
        if not self.hub.dry:
            inert.update(dict.fromkeys(("frictionloss-solref", "frictionloss-solimp"),
                                       "no dry friction at the hub in these parameters (no friction constraint)"))
        return inert

    def _build(self) -> None:
        o = self.options
        if "timestep" in self.restored:  # the restored default wins over the option
            self.timestep = restored_timestep(self.params, o["restored_timestep_scale"])
            self.substeps = steps_per_interval(self.timestep, self.params)
        contact = o["contact"]
        self.contact = contact
        self.name = "mujoco-contact" if contact else "mujoco"
        self.diagnostic_names = (("slip_m", "penetration_m", "traction_ratio") if contact
                                 else ("constraint_residual_m",))
        self.model_file = o["model_file"]
        self.model = build_model(self.params, contact=contact, timestep=self.timestep, integrator=o["integrator"],
                                 cone=o["cone"], impratio=o["impratio"],
                                 constraint_timeconst=o["constraint_timeconst"], model_file=self.model_file,
                                 contact_timeconst_scale=o["contact_timeconst_scale"], restore=self.restored)
        self.data = mujoco.MjData(self.model)
        m = self.model
        joints = planar.JOINTS if contact else ("slide_x", "pitch", "wheel_hinge")
        self._qadr = {j: int(m.joint(j).qposadr[0]) for j in joints}
        self._vadr = {j: int(m.joint(j).dofadr[0]) for j in joints}
        self._eq = {e: int(m.equality(e).id) for e in ("rolling", "clamp_x", "clamp_wheel")}
        if contact:
            self._eq["clamp_z"] = int(m.equality("clamp_z").id)
            tyre = m.geom("tyre").id
            self._tyre, self._tyre_collides = tyre, (int(m.geom_contype[tyre]), int(m.geom_conaffinity[tyre]))
        self._frame = int(m.body("frame").id)
        self._motor = int(m.actuator("hub_motor").id)
        # The hub: its kinetic dry friction is the model's frictionloss on wheel_hinge (a user's file: as written,
        # static = kinetic, no cogging); the suite's model adds the parameters' static friction and cogging.
        self._hinge = int(m.joint("wheel_hinge").dofadr[0])
        self._hinge_q = int(m.joint("wheel_hinge").qposadr[0])
        fk = float(m.dof_frictionloss[self._hinge])
        p = self.params.plant
        self.hub = (Hub(fk, fk) if self.model_file is not None
                    else Hub(fk, p.hub_static, p.cogging_Nm, p.cogging_periods))
        # Static friction above the kinetic, or cogging: set per engine step (_advance_hub), one mj_step at a time.
        self._per_step = self.hub.switching or self.hub.cogging > 0.0
        self._stick = StickSlip(self.hub)
        self._key = int(m.key("upright").id)
        self._force = np.zeros(6)
        self._probe: mujoco.MjData | None = None  # for terms(), apart from the running data
        self._motor_actuation = False
        # The model's own radius (the suite's model: the parameter rw, exactly) and the axle height at slide_z = 0.
        self.rw = float(m.geom("tyre").size[0]) if contact else rolling_radius(m)
        probe = mujoco.MjData(m)
        mujoco.mj_kinematics(m, probe)
        self._axle_height = float(probe.xanchor[m.joint("pitch").id][2])
        self._sink = self._static_sink() if contact else 0.0

    def _static_sink(self) -> float:
        """slide_z [m] at which the tyre carries the unicycle's weight at rest (a negative sink into the floor).

        A state set afresh with the tyre just touching the floor (slide_z = 0) has no contact force yet: the soft
        contact then settles over a few of its 2 ms time constants, a bounce that puts the first interval's
        accelerations ~10 % off. Starting every reset at the static sink (0.2 um for Table 1) leaves ~1e-4. The
        sink is found by letting the unicycle stand upright at rest (an equilibrium) until the contact settles.
        """
        m, d = self.model, mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        mujoco.mj_step(m, d, nstep=max(1, round(0.1 / m.opt.timestep)))  # 50 contact time constants
        return float(d.qpos[self._qadr["slide_z"]])

    def _reset(self, theta: float, phi: float, theta_dot: float, phi_dot: float) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        q, v = self._qadr, self._vadr
        for joint, (pos, vel) in planar.to_joints(self.rw, theta, phi, theta_dot, phi_dot).items():
            if joint in q:
                d.qpos[q[joint]], d.qvel[v[joint]] = pos, vel
        clamped = self.clamped
        if self.contact:  # the clamped rig holds the axle in place, off the floor (as PyBullet's fixed slides)
            d.qpos[q["slide_z"]] = 0.0 if clamped else self._sink
            d.eq_active[self._eq["clamp_z"]] = clamped
            m.geom_contype[self._tyre], m.geom_conaffinity[self._tyre] = (0, 0) if clamped else self._tyre_collides
        d.eq_active[self._eq["rolling"]] = not (self.contact or clamped)
        d.eq_active[self._eq["clamp_x"]] = clamped
        d.eq_active[self._eq["clamp_wheel"]] = clamped
        self._motor_actuation = self.actuation == "motor"
        self._stick.reset(float(d.qvel[self._hinge]))
        mujoco.mj_forward(m, d)

    def _advance(self, tau: float) -> None:
        d = self.data
        if self._motor_actuation:
            d.ctrl[self._motor] = tau
        else:
            d.xfrc_applied[self._frame, 4] = tau  # torque about +y on the frame, reacted by the world
        # qpos and qvel are the new state; contacts, sensors and energy stay those of the last step's start
        # (0.25 ms old), which is all the traction diagnostic needs: no extra mj_forward in the hot loop.
        if self._per_step:
            self._advance_hub()
        else:
            mujoco.mj_step(self.model, d, nstep=self.substeps)

    def _advance_hub(self) -> None:
        """The interval's engine steps one at a time, each with the hub's friction limit (``dof_frictionloss``:
        static while stuck, kinetic while slipping, :class:`.hub.StickSlip`) and its cogging torque (``qfrc_applied``
        -F_cog on wheel_hinge) held over the step, F_cog at the hub angle of mid-step predicted from the rate at its
        start (the midpoint rule: a held torque's error is then second order in the step, as the rolling
        constraint's). A step from stuck in which the hub breaks away (the static limit reached) is retaken with the
        kinetic limit, so the slip starts with the step. The model is left with its kinetic frictionloss, which is
        what it was built with."""
        m, d, hub, stick, dof, qa = self.model, self.data, self.hub, self._stick, self._hinge, self._hinge_q
        h = m.opt.timestep
        for _ in range(self.substeps):
            w = float(d.qvel[dof])
            if hub.cogging:
                d.qfrc_applied[dof] = -hub.cog(d.qpos[qa] + 0.5 * h * w)
            if not hub.switching:
                mujoco.mj_step(m, d)
                continue
            m.dof_frictionloss[dof] = stick.limit
            was_stuck = stick.stuck
            if was_stuck:
                saved = (d.time, d.qpos.copy(), d.qvel.copy(), d.qacc_warmstart.copy())
            mujoco.mj_step(m, d)
            held = self._friction_held()
            if was_stuck and not held and float(d.qvel[dof]) != 0.0:  # broke away: retake the step slipping
                d.time, d.qpos[:], d.qvel[:], d.qacc_warmstart[:] = saved
                m.dof_frictionloss[dof] = hub.fk
                mujoco.mj_step(m, d)
                stick.stuck = False
            else:
                stick.update(w, float(d.qvel[dof]), held)
        m.dof_frictionloss[dof] = hub.fk

    def _friction_held(self) -> bool:
        """Whether the hub's friction constraint was within its limit in the step just taken: its force (of the
        step's last RK4 stage) below ``dof_frictionloss``; a slipping one is at it. No constraint when the limit
        is 0."""
        m, d, dof = self.model, self.data, self._hinge
        for row in range(d.ne, d.ne + d.nf):  # the dry-friction rows follow the equalities'
            if d.efc_id[row] == dof and d.efc_type[row] == mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF:
                return abs(d.efc_force[row]) < m.dof_frictionloss[dof] * (1.0 - 1e-9)
        return False

    def bare_run(self, n: int, tau) -> None:
        m, d, motor = self.model, self.data, self._motor
        for t in torques(n, tau):
            d.ctrl[motor] = t
            mujoco.mj_step(m, d, nstep=self.substeps)

    def _observe(self) -> Observation:
        # qpos and qvel read once each (every attribute access makes a new view): 0.5 us instead of 1.2 per sample
        d, q, v = self.data, self._qadr, self._vadr
        qpos, qvel = d.qpos.tolist(), d.qvel.tolist()
        x = qpos[q["slide_x"]]
        state = planar.from_joints(qpos[q["pitch"]], qpos[q["wheel_hinge"]], qvel[v["pitch"]], qvel[v["wheel_hinge"]])
        theta = state[0]
        rw = self.rw
        if self.contact:
            depth = rw - (self._axle_height + qpos[q["slide_z"]])
            diags = {"slip_m": x - rw * theta, "penetration_m": depth, "traction_ratio": self._traction_ratio()}
        else:
            diags = {"constraint_residual_m": planar.constraint_residual(x, theta, rw, clamped=self.clamped)}
        return Observation(state=state, x=x, diagnostics=diags)

    def terms(self, state: np.ndarray, *, actuation: Actuation = "paper") -> DynamicsTerms:
        """MuJoCo's own M (``mj_fullM``), C and G (``qfrc_bias`` with and without velocity), D (``qfrc_passive``)
        and B (``qfrc_actuator`` of a unit ``hub_motor`` control, or a unit torque on body ``frame`` through
        ``mj_applyFT``) at ``state``, projected onto (theta, phi) through the rolling constraint
        (:mod:`~unicycle_xval.engines.planar`). The hub's cogging, which the plant applies as ``qfrc_applied``,
        is in G. Uses its own MjData, so a run in progress is not disturbed."""
        m = self.model
        if self._probe is None:
            self._probe = mujoco.MjData(m)
            self._jac = np.zeros((m.nv, 2))
            rows = planar.rolling_jacobian(self.rw, ("slide_x", "pitch", "wheel_hinge"))
            for joint, row in zip(("slide_x", "pitch", "wheel_hinge"), rows):
                self._jac[self._vadr[joint]] = row
        d, jac = self._probe, self._jac
        d.qpos[:] = 0.0
        for joint, (pos, _) in planar.to_joints(self.rw, state[0], state[1], 0.0, 0.0).items():
            if joint in self._qadr:
                d.qpos[self._qadr[joint]] = pos
        d.qvel[:] = 0.0
        d.ctrl[:] = 0.0
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        gravity = d.qfrc_bias.copy()
        d.qvel[:] = jac @ np.asarray(state[2:4], dtype=float)
        if actuation == "motor":
            d.ctrl[self._motor] = 1.0
        mujoco.mj_forward(m, d)
        unit = np.zeros(m.nv)
        if actuation == "motor":
            unit[:] = d.qfrc_actuator
        else:
            mujoco.mj_applyFT(m, d, np.zeros(3), np.array([0.0, 1.0, 0.0]), d.xipos[self._frame], self._frame,
                              unit)
        # D: MuJoCo's passive forces (damping, springs) and the dry friction of frictionloss, which MuJoCo solves
        # as a constraint: -frictionloss sign(rate), on each joint and fixed tendon that has one.
        passive = -d.qfrc_passive
        if np.any(m.dof_frictionloss) or np.any(m.tendon_frictionloss):
            passive = passive + m.dof_frictionloss * np.sign(d.qvel)
            for t in np.nonzero(m.tendon_frictionloss)[0]:
                c = np.zeros(m.nv)
                for i in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t]):
                    c[m.jnt_dofadr[m.wrap_objid[i]]] += m.wrap_prm[i]
                passive = passive + m.tendon_frictionloss[t] * np.sign(c @ d.qvel) * c
        bias = d.qfrc_bias - gravity
        if self.hub.cogging:  # -F_cog on wheel_hinge on the right-hand side
            gravity[self._hinge] += self.hub.cog(state[0] - state[1])
        return planar.project(jac, full, bias, gravity, passive, unit)

    def _traction_ratio(self) -> float:
        """|tangential| / normal force summed over the tyre-floor contacts (0 when airborne)."""
        m, d, f = self.model, self.data, self._force
        fn = ft = 0.0
        # The tyre is the only geom that collides (unicycle.xml), so every contact is the tyre's with the floor;
        # not checking the pair keeps this per-sample diagnostic at ~1.5 us instead of ~9 us.
        for i in range(d.ncon):
            mujoco.mj_contactForce(m, d, i, f)  # contact frame: normal first
            fn += f[0]
            ft += math.hypot(f[1], f[2])
        return ft / fn if fn > 0.0 else 0.0

    @classmethod
    def model_card(cls, path: str | os.PathLike, params: Params) -> ModelCard:
        """What the MJCF file ``path`` holds, read back from the compiled model as written (every joint at 0),
        next to ``params`` (the reference's); see :mod:`unicycle_xval.core.modelcard`."""
        m = read_model_file(path).compile()
        d = mujoco.MjData(m)
        d.qpos[:] = 0.0
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)

        def parts(body: str) -> list[Part]:
            weld = m.body_weldid[m.body(body).id]
            out = []
            for b in range(1, m.nbody):
                if m.body_weldid[b] == weld:
                    rot = d.ximat[b].reshape(3, 3)
                    out.append(Part(m.body(b).name, float(m.body_mass[b]), d.xipos[b].copy(),
                                    rot @ np.diag(m.body_inertia[b]) @ rot.T))
            return out

        frame, wheel = parts("frame"), parts("wheel")
        joint = {n: m.joint(n) for n in planar.JOINTS}
        tyre = m.geom("tyre").id
        rw = float(m.geom_size[tyre][0])
        # viscous damping in (theta, phi): dof damping and the fixed tendons' damping, through the rolling Jacobian
        jac = np.zeros((m.nv, 2))
        for name, row in zip(planar.JOINTS, planar.rolling_jacobian(rw)):
            jac[joint[name].dofadr[0]] = row
        damp = np.diag(m.dof_damping.astype(float))
        for t in range(m.ntendon):
            c = np.zeros(m.nv)
            for i in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t]):
                if int(m.wrap_type[i]) == int(mujoco.mjtWrap.mjWRAP_JOINT):
                    c[m.jnt_dofadr[m.wrap_objid[i]]] += m.wrap_prm[i]
            damp += m.tendon_damping[t] * np.outer(c, c)
        extracted, notes = planar_parameters(
            frame, wheel, axle=d.xanchor[joint["pitch"].id].copy(), hinge=d.xanchor[joint["wheel_hinge"].id].copy(),
            rw=rw, damping=jac.T @ damp @ jac, gravity=m.opt.gravity.copy(), rolling_radius=rolling_radius(m))
        lumped = [f"{p.name} ({p.mass:g} kg)" for p in frame + wheel if p.name not in ("frame", "wheel")]
        if lumped:
            extracted["lumped_bodies"] = ", ".join(lumped)
        extracted["mu_tyre"] = float(m.geom_friction[tyre][0])
        axle_height = float(d.xanchor[joint["pitch"].id][2])
        extracted["axle_height_m"] = axle_height
        if abs(axle_height - rw) > 1e-9 * rw:
            notes.append(f"at slide_z = 0 the axle is {axle_height:.6g} m high, the tyre's radius {rw:.6g} m: the "
                         "contact simulator starts from where the tyre settles on the floor")
        motor = m.actuator("hub_motor")
        extracted["motor_gear"] = float(motor.gear[0])
        limit = float(min(-motor.ctrlrange[0], motor.ctrlrange[1])) if motor.ctrllimited[0] else math.inf
        extracted["motor_range_Nm"] = limit
        if (m.actuator_trnid[motor.id][0] != joint["wheel_hinge"].id or motor.gear[0] != -1.0
                or motor.gainprm[0] != 1.0 or np.any(motor.biasprm)):
            notes.append("the actuator 'hub_motor' is not a unit torque -tau on 'wheel_hinge' (gear -1, gain 1, no "
                         "bias): motor actuation does not give Q = (-tau, tau)")
        if limit < params.controller.tau_full_scale:
            notes.append(f"the motor saturates at {limit:g} N m, below the controller's full scale "
                         f"{params.controller.tau_full_scale:g} N m (motor actuation only)")
        # The hub's dry friction: frictionloss on wheel_hinge (one value: static = kinetic); elsewhere not the
        # analytic model's.
        extracted["hub_coulomb_Nm"] = float(m.dof_frictionloss[joint["wheel_hinge"].dofadr[0]])
        for name in planar.JOINTS:
            j = joint[name]
            dof = j.dofadr[0]
            dry = 0.0 if name == "wheel_hinge" else m.dof_frictionloss[dof]
            for what, value in (("armature (rotor inertia) [kg m^2]", m.dof_armature[dof]),
                                ("dry friction (frictionloss) [N m]", dry),
                                ("stiffness [N m/rad]", m.jnt_stiffness[j.id]),
                                ("polynomial damping", float(np.max(np.abs(m.dof_dampingpoly[dof]))))):
                if value:
                    notes.append(f"joint {name!r} has {what} {float(value):g}")
            if m.jnt_limited[j.id]:
                notes.append(f"joint {name!r} has limits {m.jnt_range[j.id].tolist()}")
        for t in range(m.ntendon):
            for what, value in (("armature", m.tendon_armature[t]), ("frictionloss", m.tendon_frictionloss[t]),
                                ("stiffness", m.tendon_stiffness[t])):
                if value:
                    notes.append(f"tendon {m.tendon(t).name!r} has {what} {float(value):g}")
        if np.any(m.body_gravcomp):
            notes.append("a body has gravity compensation (gravcomp)")
        if m.opt.density or m.opt.viscosity or np.any(m.opt.wind):
            notes.append("the model has fluid forces (density, viscosity or wind)")
        imposed = [f"the step and integrator: timestep {DEFAULT_TIMESTEP:g} s (or the simulator's `timestep` "
                   "option), RK4, Newton solver to 1e-12",
                   "every equality constraint's solref: time constant 2 x timestep (ideal rolling, the clamp)",
                   "every joint's dry friction (frictionloss, the hub's on wheel_hinge): solreffriction time "
                   "constant 2 x timestep, solimpfriction 0.9999",
                   "mujoco: slide_z removed and the tyre's collisions off; the equality 'rolling' holds x = r theta",
                   "mujoco-contact: the floor of models/scene.xml (elliptic cones, impratio 10, unless the file sets "
                   "its own); every run starts with the tyre at its static sink",
                   "the clamped rig: the equalities 'clamp_x' and 'clamp_wheel' (and, on the floor, the suite's "
                   "'clamp_z' on slide_z with the tyre's contact off)",
                   "the initial state (slide_x, pitch, wheel_hinge from the scenario) and the controller's torque "
                   "(paper actuation: xfrc_applied on 'frame'; motor: ctrl of 'hub_motor')"]
        return ModelCard.build(path, "MuJoCo", extracted, notes, imposed, params.plant)
