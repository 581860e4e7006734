"""The MJCF in MuJoCo: reading a model file and checking its names, applying the parameters in use, building
the spec and the model (ideal rolling or soft contact), MuJoCo's hidden defaults and how to restore them.
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import mujoco
import numpy as np

from ..core.modelfiles import model_file as installed_model
from ..core.params import DEFAULT, Params
from ..core.plant import HiddenDefault, at_least, one_of, optional, positive

MODEL_FILE = "unicycle.xml"
SCENE_FILE = "scene.xml"

INTEGRATORS = {"RK4": mujoco.mjtIntegrator.mjINT_RK4, "Euler": mujoco.mjtIntegrator.mjINT_EULER,
               "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}
CONES = {"elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC, "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL}

#: engine step [s]: 4 RK4 steps per 1 ms control interval (max |dphi| vs lagrange ~1e-7 deg, see models/README)
DEFAULT_TIMESTEP = 2.5e-4
#: ratio of the contact's tangential to normal impedance (elliptic cones): 10 halves the creep of 1
DEFAULT_IMPRATIO = 10.0

#: Impedance of every joint's dry friction (solimpfriction): 0.9999, MuJoCo's hardest, as the equalities'. MuJoCo's
#: friction is a soft constraint: a hub held below its friction limit slides at the rate where the constraint's
#: reference acceleration -b w, b = 2 / (d timeconst), balances the share of the load it lets through, which its
#: regulariser R = (1 - d) / d invweight0 sets: w = (1 - d) (timeconst / 2) invweight0 F, with invweight0 MuJoCo's
#: inverse inertia of wheel_hinge at qpos0 (8.06 / (kg m^2) for Table 1) and F the torque that holds the hub. Under
#: Table 1's 5 deg load (3.8 N m), with timeconst 0.5 ms: 7.8e-7 rad/s, 3.9e-6 rad in 5 s (tests/test_hub_friction.py
#: measures it to 1e-4); MuJoCo's defaults (solimp 0.9, 0.95; solref 0.02 s) creep 4e4 times faster, 9 deg in 5 s.
FRICTION_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)

_XMLREF = "https://mujoco.readthedocs.io/en/latest/XMLreference.html (google-deepmind/mujoco doc/XMLreference.rst)"

#: MuJoCo's hidden defaults that the suite changes (``restore`` puts them back; ``"all"`` is ``--profile
#: defaults``). The values restored are read from a fresh :class:`mujoco.MjSpec` (its option and main default
#: class), so they are the installed MuJoCo's own (4.0.1: the ones below).
HIDDEN_DEFAULTS: tuple[HiddenDefault, ...] = (
    HiddenDefault("timestep", "2 ms (here 1 ms: one step per 1 ms control interval, the largest step <= 2 ms "
                              "that divides it)",
                  "0.25 ms (4 steps per control interval)",
                  f"{_XMLREF}, option/timestep: 'real, \"0.002\"'"),
    HiddenDefault("integrator-euler", "Euler (semi-implicit; joint damping implicit)", "RK4",
                  f"{_XMLREF}, option/integrator: '[Euler, RK4, implicit, implicitfast], \"Euler\"'"),
    HiddenDefault("solver-tolerance", "Newton tolerance 1e-8", "Newton tolerance 1e-12",
                  f"{_XMLREF}, option/tolerance: 'real, \"1e-8\"'"),
    HiddenDefault("equality-solref", "equality solref 0.02 s, damping ratio 1 (rolling and clamp)",
                  "time constant 2 x timestep (0.5 ms), damping ratio 1",
                  f"{_XMLREF}, equality/solref: 'real(2), \"0.02 1\"'"),
    HiddenDefault("equality-solimp", "equality solimp (0.9, 0.95, 0.001, 0.5, 2)",
                  "(0.9999, 0.9999, 0.001, 0.5, 2) (models/unicycle.xml)",
                  f"{_XMLREF}, equality/solimp: 'real(5), \"0.9 0.95 0.001 0.5 2\"'"),
    HiddenDefault("frictionloss-solref", "joint solreffriction 0.02 s, 1 (the hub's dry friction; none unless "
                                         "the hub is on)",
                  "time constant 2 x timestep (0.5 ms), 1",
                  f"{_XMLREF}, joint/solreffriction: 'real(2), \"0.02 1\"'"),
    HiddenDefault("frictionloss-solimp", "joint solimpfriction (0.9, 0.95, 0.001, 0.5, 2) (the hub's dry friction)",
                  "(0.9999, 0.9999, 0.001, 0.5, 2)",
                  f"{_XMLREF}, joint/solimpfriction: 'real(5), \"0.9 0.95 0.001 0.5 2\"'"),
    HiddenDefault("pyramidal-cone", "pyramidal friction cone (contact)", "elliptic (models/scene.xml)",
                  f"{_XMLREF}, option/cone: '[pyramidal, elliptic], \"pyramidal\"'"),
    HiddenDefault("impratio", "impratio 1 (contact)", "10 (models/scene.xml)",
                  f"{_XMLREF}, option/impratio: 'real, \"1\"'"),
    HiddenDefault("contact-solref", "tyre solref 0.02 s, 1 (contact)", "0.002 s, 1 (models/unicycle.xml)",
                  f"{_XMLREF}, geom/solref: 'real(2), \"0.02 1\"'"),
    HiddenDefault("contact-solimp", "tyre solimp (0.9, 0.95, 0.001, 0.5, 2) (contact)",
                  "(0.99, 0.999, 0.0001, 0.5, 2) (models/unicycle.xml)",
                  f"{_XMLREF}, geom/solimp: 'real(5), \"0.9 0.95 0.001 0.5 2\"'"),
    HiddenDefault("contact-priority", "tyre priority 0: its solref and solimp mixed with the floor's (solmix), "
                                      "friction the larger (contact)",
                  "priority 1: the tyre's own settings are the contact's",
                  f"{_XMLREF}, geom/priority: 'int, \"0\"'; Computation, Contact parameters (CContact)"),
)

_ENGINE = mujoco.MjSpec()  # a fresh spec: MuJoCo's own option and main default class, what restore puts back


def restored_timestep(params: Params, scale: float = 1.0) -> float:
    """The step of ``restore="timestep"`` [s]: MuJoCo's default (2 ms) where it divides the control interval,
    otherwise the largest step below it that does (1 ms at the suite's 1 kHz: one step per interval), times
    ``scale`` (the error-estimate run's)."""
    dt = params.controller.dt
    return dt / math.ceil(dt / _ENGINE.option.timestep - 1e-9) * scale

#: What the suite reaches into the model by, kind -> names (models/README.md): a user's model file (the
#: ``model_file`` option, ``--mjcf``) must have them all. The visual geoms ``spoke`` and ``frame_rod`` are
#: resized with the parameters when present.
REQUIRED_NAMES: dict[str, tuple[str, ...]] = {
    "body": ("frame", "wheel"),
    "joint": ("slide_x", "slide_z", "pitch", "wheel_hinge"),
    "tendon": ("wheel_absolute", "slip"),
    "equality": ("rolling", "clamp_x", "clamp_wheel"),
    "actuator": ("hub_motor",),
    "geom": ("tyre",),
    "key": ("upright",),
}


def model_path(name: str = MODEL_FILE) -> Path:
    """Path of an installed model file (``unicycle.xml`` or ``scene.xml``)."""
    return installed_model(name)


def _one_line(text: str) -> str:
    """An engine message folded onto one line."""
    return "; ".join(line.strip() for line in str(text).splitlines() if line.strip())


def _model_file_error(path: str | os.PathLike, reason: str) -> ValueError:
    return ValueError(f"model_file: {os.fspath(path)}: {reason}")


def read_model_file(path: str | os.PathLike) -> mujoco.MjSpec:
    """Parse the MJCF file ``path`` into an :class:`mujoco.MjSpec` and check that it compiles and maps onto the
    suite's planar unicycle (:func:`check_mapping`).

    A file that cannot be read, is not well-formed XML, is rejected by MuJoCo or cannot be mapped raises
    ``ValueError("model_file: PATH: reason")``, on one line, naming the element and, where MuJoCo or the XML
    parser gives one, the line.
    """
    file = Path(path)
    try:
        data = file.read_bytes()
    except FileNotFoundError:
        raise _model_file_error(path, "model file not found") from None
    except OSError as exc:
        raise _model_file_error(path, f"cannot read model file ({exc.__class__.__name__})") from None
    try:
        ET.fromstring(data)
    except ET.ParseError as xml_exc:
        raise _model_file_error(path, f"malformed XML ({xml_exc})") from None
    try:
        spec = mujoco.MjSpec.from_file(str(file))
    except ValueError as exc:
        raise _model_file_error(path, f"MuJoCo rejects the model: {_one_line(exc)}") from None
    for kind, names in REQUIRED_NAMES.items():
        for name in names:
            if getattr(spec, kind)(name) is None:
                raise _model_file_error(path, f"no {kind} named {name!r} (the MuJoCo simulators need: "
                                              + "; ".join(f"{k} {', '.join(v)}" for k, v in REQUIRED_NAMES.items())
                                              + ")")
    try:
        model = spec.compile()  # here, not in the scene that includes the file, MuJoCo's messages give its lines
    except ValueError as exc:
        raise _model_file_error(path, f"MuJoCo rejects the model: {_one_line(exc)}") from None
    check_mapping(model, path)
    return spec


#: The suite's joints: name -> (MuJoCo joint type, axis in the world at qpos = 0, body that carries it).
_JOINTS = {"slide_x": (mujoco.mjtJoint.mjJNT_SLIDE, (1.0, 0.0, 0.0), "frame"),
           "slide_z": (mujoco.mjtJoint.mjJNT_SLIDE, (0.0, 0.0, 1.0), "frame"),
           "pitch": (mujoco.mjtJoint.mjJNT_HINGE, (0.0, 1.0, 0.0), "frame"),
           "wheel_hinge": (mujoco.mjtJoint.mjJNT_HINGE, (0.0, 1.0, 0.0), "wheel")}


def check_mapping(model: mujoco.MjModel, path: str | os.PathLike) -> None:
    """That the compiled model is the suite's planar unicycle: the four joints and no other, each of its type,
    about its axis and on its body; the wheel a child of the frame, the frame of the world; the tyre the only
    geom that collides (no floor: the suite adds its own). Otherwise the ``model_file`` error naming the
    element."""
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    names = {model.joint(j).name for j in range(model.njnt)}
    for extra in sorted(names - set(_JOINTS)):
        raise _model_file_error(path, f"joint {extra!r}: the suite maps only the joints {', '.join(_JOINTS)} "
                                      "(a body that moves on its own, e.g. a second wheel, is not the unicycle)")
    kinds = {mujoco.mjtJoint.mjJNT_SLIDE: "slide", mujoco.mjtJoint.mjJNT_HINGE: "hinge"}
    for name, (kind, axis, body) in _JOINTS.items():
        j = model.joint(name).id
        if int(model.jnt_type[j]) != int(kind):
            raise _model_file_error(path, f"joint {name!r}: must be a {kinds[kind]} joint")
        if not np.allclose(d.xaxis[j], axis, atol=1e-9):
            raise _model_file_error(path, f"joint {name!r}: its axis is ({', '.join(f'{a:g}' for a in d.xaxis[j])})"
                                          f", not ({', '.join(f'{a:g}' for a in axis)}): the suite's motion is in "
                                          "the x-z plane, hinges about +y")
        if model.body(int(model.jnt_bodyid[j])).name != body:
            raise _model_file_error(path, f"joint {name!r}: must be on body {body!r}")
        if model.qpos0[model.jnt_qposadr[j]] != 0.0:
            raise _model_file_error(path, f"joint {name!r}: its reference position (ref) must be 0")
    if model.body("frame").parentid[0] != 0 or model.body(int(model.body("wheel").parentid[0])).name != "frame":
        raise _model_file_error(path, "body 'frame' must be a child of the world and body 'wheel' a child of "
                                      "'frame'")
    tyre = model.geom("tyre").id
    if int(model.geom_type[tyre]) not in (int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(mujoco.mjtGeom.mjGEOM_SPHERE)):
        raise _model_file_error(path, "geom 'tyre': must be a cylinder (axis y) or a sphere")
    for g in range(model.ngeom):
        if g == tyre or not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        name = model.geom(g).name or f"#{g}"
        if int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_PLANE):
            raise _model_file_error(path, f"geom {name!r} is a floor: give the robot file (the one a scene "
                                          "includes); the suite adds its own floor (models/scene.xml)")
        raise _model_file_error(path, f"geom {name!r} collides: only the geom 'tyre' may (frame-ground "
                                      "collision is off in every model, so the frame can swing through the ground)")


def apply_params(spec: mujoco.MjSpec, params: Params) -> None:
    """Write the plant numbers of ``params`` into ``spec`` in place: masses, inertias, centre-of-mass offset,
    wheel radius and friction, damping, the hub's kinetic dry friction (``frictionloss`` on ``wheel_hinge``),
    gravity, and the motor's torque range. Everything is reached by name.

    Inertias off the y axis (which no planar joint sees) are scaled with the one about y, so every valid
    parameter set gives a valid rigid body.
    """
    p = params.plant
    frame, wheel = spec.body("frame"), spec.body("wheel")
    frame.pos = [0.0, 0.0, p.rw]  # the body origin is the axle: the wheel touches z = 0 at slide_z = 0
    frame.mass = p.mf
    frame.ipos = [0.0, 0.0, p.rf]
    frame.inertia = _scaled_inertia(frame.inertia, p.If)
    wheel.mass = p.mw
    wheel.inertia = _scaled_inertia(wheel.inertia, p.Iw)

    tyre, spoke, rod = spec.geom("tyre"), spec.geom("spoke"), spec.geom("frame_rod")
    if spoke is not None:  # visual
        spoke.size = [spoke.size[0] * p.rw / tyre.size[0], spoke.size[1], spoke.size[2]]
    tyre.size = [p.rw, tyre.size[1], 0.0]
    tyre.friction = [p.mu_tyre, 0.0, 0.0]  # sliding only: rolling resistance is mu_theta
    if rod is not None:  # visual: axle to 2 rf
        rod.pos, rod.size = [0.0, 0.0, p.rf], [rod.size[0], p.rf, 0.0]

    # MuJoCo 4 damping is (linear, polynomial terms...): Table 1 friction is linear only.
    spec.joint("pitch").damping = [p.mu_phi, 0.0, 0.0]
    spec.tendon("wheel_absolute").damping = [p.mu_theta, 0.0, 0.0]
    # The hub's kinetic dry friction (the static one and the cogging are applied per step by the plant).
    spec.joint("wheel_hinge").frictionloss = p.hub_coulomb_Nm
    _replace_fixed_tendon(spec, "slip", {"slide_x": 1.0, "pitch": -p.rw, "wheel_hinge": -p.rw})
    spec.option.gravity = [0.0, 0.0, -p.g]
    tau_max = params.controller.tau_full_scale
    spec.actuator("hub_motor").ctrlrange = [-tau_max, tau_max]


def _scaled_inertia(inertia: np.ndarray, about_y: float) -> list[float]:
    """Principal inertias (x, y, z) [kg m^2] with the y one set to ``about_y`` and x, z scaled alike.

    A thin disk sits exactly on the triangle inequality (x + z = y), which MuJoCo enforces: scaled, the sum can
    round an ulp below y and the model is refused (the fuzzer found 8 such wheels in 200 drawn unicycles). Then x
    is raised by those ulps, which no planar joint sees."""
    scale = about_y / inertia[1]
    x, z = float(inertia[0] * scale), float(inertia[2] * scale)
    while x + z < about_y and inertia[0] + inertia[2] >= inertia[1]:
        x = float(np.nextafter(x, np.inf))
    return [x, about_y, z]


def _replace_fixed_tendon(spec: mujoco.MjSpec, name: str, coefs: dict[str, float]) -> None:
    """Give fixed tendon ``name`` new joint coefficients (an MjsWrap's coefficient is read-only in MjSpec)."""
    spec.delete(spec.tendon(name))
    tendon = spec.add_tendon(name=name)
    for joint, coef in coefs.items():
        tendon.wrap_joint(joint, coef)


def build_spec(params: Params = DEFAULT, *, contact: bool = False,
               model_file: str | os.PathLike | None = None) -> mujoco.MjSpec:
    """The unicycle as an editable :class:`mujoco.MjSpec`.

    Without ``model_file``: the suite's own model, ``models/unicycle.xml`` with every plant number replaced by the
    parameters in use (:func:`apply_params`). With ``model_file`` (a user's MJCF, ``--mjcf``): that file as
    written, its physics untouched. ``contact=False``: rolling ideally (equality ``rolling`` active), without
    ``slide_z`` (the axle height is held) and with the tyre's collisions off. ``contact=True``: ``models/scene.xml``
    with its ``<include>`` pointed at the model, the wheel on the floor by frictional contact. The solver options
    are set by :func:`build_model`.
    """
    model = model_path(MODEL_FILE) if model_file is None else model_file
    spec = read_model_file(model)
    if contact:
        spec = mujoco.MjSpec.from_string(_scene_text(model))
    if model_file is None:
        apply_params(spec, params)
    if contact:  # the clamped rig pins the axle's height too (the suite's equality, inactive unless clamped)
        clamp = spec.add_equality(name="clamp_z", type=mujoco.mjtEq.mjEQ_JOINT, objtype=mujoco.mjtObj.mjOBJ_JOINT,
                                  name1="slide_z", active=False)
        clamp.solimp = spec.equality("clamp_x").solimp  # as hard as the file's own clamp
    else:
        spec.delete(spec.joint("slide_z"))
        key = spec.key("upright")
        key.qpos, key.qvel = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        spec.equality("rolling").active = True
        tyre = spec.geom("tyre")
        tyre.contype, tyre.conaffinity = 0, 0
    return spec


def _scene_text(model_file: str | os.PathLike) -> str:
    """``models/scene.xml`` with its one ``<include file="unicycle.xml"/>`` pointed at ``model_file``: the floor's
    settings stay in the scene file."""
    text = model_path(SCENE_FILE).read_text(encoding="utf-8")
    include = re.compile(rf'<include\s+file="{re.escape(MODEL_FILE)}"\s*/>')
    text, count = include.subn(lambda _: f'<include file={quoteattr(os.path.abspath(model_file))}/>', text)
    if count != 1:
        raise RuntimeError(f"{SCENE_FILE}: expected one <include file=\"{MODEL_FILE}\"/>, found {count}")
    return text


def build_model(params: Params = DEFAULT, *, contact: bool = False, timestep: float = DEFAULT_TIMESTEP,
                integrator: str = "RK4", cone: str | None = None, impratio: float | None = None,
                constraint_timeconst: float | None = None,
                model_file: str | os.PathLike | None = None,
                contact_timeconst_scale: float = 1.0, restore: frozenset[str] = frozenset()) -> mujoco.MjModel:
    """Compile :func:`build_spec` with the numerical options the simulator imposes: ``timestep`` [s],
    ``integrator``, the Newton solver converged to 1e-12, energy computed; the contact ``cone`` and ``impratio``
    only when given (otherwise the model's: ``models/scene.xml`` sets elliptic cones and impratio 10, a user's
    file may set its own).

    Every equality (ideal rolling, the clamp) and every joint's dry friction (``frictionloss``, the hub's) gets
    the time constant ``constraint_timeconst`` [s], by default 2 x timestep, the tightest MuJoCo accepts without
    silently clamping it, and the impedance of :data:`FRICTION_SOLIMP` for the friction. The error against ``lagrange`` is set
    by this time constant (it grows as its square), so refining the step refines the constraint too: the
    ``mujoco`` error falls as timestep^2, not at RK4's fourth order (``scripts/convergence.py``).

    ``restore``: names of :data:`HIDDEN_DEFAULTS` put back to MuJoCo's own values (those of a fresh
    :class:`mujoco.MjSpec`), each overriding the argument or the model setting it conflicts with (``integrator``,
    ``cone``, ``constraint_timeconst``, the tyre's settings in the suite's model or a user's file). The step is the
    caller's (``timestep``: :func:`restored_timestep` for a restored one). Nothing restored: the suite's settings.
    """
    unknown = set(restore) - {d.name for d in HIDDEN_DEFAULTS}
    if unknown:
        raise ValueError(f"restore: {min(unknown)!r} is not a hidden default of the MuJoCo simulator")
    if "integrator-euler" in restore:
        integrator = "Euler"
    _check_options(timestep=timestep, integrator=integrator, cone=cone, impratio=impratio)
    if constraint_timeconst is None:
        constraint_timeconst = 2.0 * timestep
    elif isinstance(constraint_timeconst, bool) or not isinstance(constraint_timeconst, (int, float)) or not (
            math.isfinite(constraint_timeconst) and constraint_timeconst >= 2.0 * timestep):
        raise ValueError(f"constraint_timeconst: must be a number of seconds >= 2 x timestep = {2 * timestep!r}, "
                         f"got {constraint_timeconst!r}")
    spec = build_spec(params, contact=contact, model_file=model_file)
    opt = spec.option
    opt.timestep = float(timestep)
    opt.integrator = INTEGRATORS[integrator]
    if cone is not None:
        opt.cone = CONES[cone]
    if impratio is not None:
        opt.impratio = float(impratio)
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.tolerance = 1e-12
    opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    for eq in spec.equalities:
        eq.solref = [float(constraint_timeconst), 1.0]
    for joint in spec.joints:  # dry friction (frictionloss) as hard as the equalities: see FRICTION_SOLIMP
        joint.solref_friction = [float(constraint_timeconst), 1.0]
        joint.solimp_friction = list(FRICTION_SOLIMP)
    if restore:
        _restore_defaults(spec, restore)
    if contact_timeconst_scale != 1.0:  # the error-estimate run's coarser contact: a time constant scaled by
        for geom in spec.geoms:         # the factor, or a direct stiffness / damping (negative solref) to match
            if geom.contype or geom.conaffinity:
                a, b = geom.solref
                geom.solref = ([a * contact_timeconst_scale, b] if a > 0 else
                               [a / contact_timeconst_scale**2, b / contact_timeconst_scale])
    where = model_path(MODEL_FILE) if model_file is None else model_file
    try:
        model = spec.compile()
    except ValueError as exc:
        raise _model_file_error(where, f"MuJoCo rejects the model: {_one_line(exc)}") from None
    if model_file is None:
        _check_params_reached(model, params, where)
    return model


def _restore_defaults(spec: mujoco.MjSpec, restore: frozenset[str]) -> None:
    """Put the named hidden defaults back into ``spec``: MuJoCo's own values, from a fresh spec."""
    opt, base, default = spec.option, _ENGINE.option, _ENGINE.default
    if "solver-tolerance" in restore:
        opt.tolerance = base.tolerance
    if "pyramidal-cone" in restore:
        opt.cone = base.cone
    if "impratio" in restore:
        opt.impratio = base.impratio
    for eq in spec.equalities:
        if "equality-solref" in restore:
            eq.solref = list(default.equality.solref)
        if "equality-solimp" in restore:
            eq.solimp = list(default.equality.solimp)
    for joint in spec.joints:
        if "frictionloss-solref" in restore:
            joint.solref_friction = list(default.joint.solref_friction)
        if "frictionloss-solimp" in restore:
            joint.solimp_friction = list(default.joint.solimp_friction)
    tyre = spec.geom("tyre")
    if "contact-solref" in restore:
        tyre.solref = list(default.geom.solref)
    if "contact-solimp" in restore:
        tyre.solimp = list(default.geom.solimp)
    if "contact-priority" in restore:
        tyre.priority = default.geom.priority


def _check_params_reached(model: mujoco.MjModel, params: Params, where: str | os.PathLike) -> None:
    """Read back the plant numbers the compiled suite model really uses (a guard on :func:`apply_params`)."""
    p = params.plant
    frame, wheel = model.body("frame"), model.body("wheel")
    found = {"frame mass mf": (frame.mass[0], p.mf), "frame inertia If": (frame.inertia[1], p.If),
             "frame centre of mass rf": (frame.ipos[2], p.rf), "wheel mass mw": (wheel.mass[0], p.mw),
             "wheel inertia Iw": (wheel.inertia[1], p.Iw), "tyre radius rw": (model.geom("tyre").size[0], p.rw),
             "gravity g": (-model.opt.gravity[2], p.g)}
    for what, (used, wanted) in found.items():
        if not math.isclose(used, wanted, rel_tol=1e-9):
            raise _model_file_error(where, f"the compiled model uses {what} = {float(used):.6g}, not the parameter "
                                           f"{wanted:.6g} written into it (check its <compiler> settings)")


def _check_options(*, timestep: Any, integrator: Any, cone: Any, impratio: Any) -> None:
    positive("timestep", timestep)
    one_of(*INTEGRATORS)("integrator", integrator)
    optional(one_of(*CONES))("cone", cone)
    optional(at_least(1.0))("impratio", impratio)


def fixed_tendon(model: mujoco.MjModel, name: str) -> dict[str, float]:
    """Joint name -> coefficient of the fixed tendon ``name``."""
    t = model.tendon(name).id
    adr, num = int(model.tendon_adr[t]), int(model.tendon_num[t])
    return {model.joint(int(model.wrap_objid[i])).name: float(model.wrap_prm[i]) for i in range(adr, adr + num)}


def rolling_radius(model: mujoco.MjModel) -> float:
    """The radius the ideal rolling constraint rolls on: the tendon ``slip`` is x - r (pitch + wheel_hinge)."""
    c = fixed_tendon(model, "slip")
    return -c.get("pitch", 0.0) / c["slide_x"] if c.get("slide_x") else math.nan
