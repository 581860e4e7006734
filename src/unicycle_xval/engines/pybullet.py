"""PyBullet plants ``pybullet`` and ``pybullet-cylinder``: the URDF model rolling on a ground plane by contact.

The model (``models/unicycle.urdf``) is generated from the parameters in use by :func:`urdf_text`; the checked-in
file is that text for Table 1 (a test parses both and compares them). The tree is a fixed base with explicit
planar joints::

    world --slide_x (prismatic, x)--> carriage_x --slide_z (prismatic, z)--> carriage_z
          --pitch (revolute about +y, phi)--> frame --wheel_hinge (revolute about +y, theta - phi)--> wheel

so Bullet's generalised coordinates are ``q_b = (x, z - rw, phi, theta - phi)``. The wheel is not constrained
to roll: it rests on a static plane and rolls through Bullet's frictional contact, so ``slip_m = x - rw theta``
measures how well the contact solver enforces the paper's no-slip assumption (Section 3).

Every hidden default of Bullet that the analytic model does not have is switched off here (each is listed, with
its test, in models/README.md): inertia from collision shapes (``URDF_USE_INERTIA_FROM_FILE``), link damping
(0.04 linear and angular), the default velocity motor on every joint, the 100 rad/s joint speed clamp, the 1e-5 m
contact slop, sleeping, restitution, rolling and spinning friction. Table 1's viscous friction is applied as
explicit joint torques on every engine step, from the rates sensed at the start of that step, and the control
torque is re-sent before every ``stepSimulation`` (``TORQUE_CONTROL`` lasts one step).

A user's URDF (the ``urdf_file`` option, ``--urdf``) replaces the generated text: :func:`read_urdf` checks it
(readable, well-formed, the names and the joint chain above, urdfdom's ``check_urdf`` where installed) and
:func:`urdf_from_file` writes the parameters in use into it by name, taking every number that :func:`urdf_text`
derives from them (inertials, the wheel's contact shape, the axle height, the clamp) from the generated model.

Clamped rig (Section 7.1): the axle is pinned by turning ``slide_x`` and ``slide_z`` into fixed joints and the
wheel-ground contact is switched off. The clamp also holds the wheel from turning; since the wheel's centre of
mass is on the axle its absolute rotation is inertially decoupled from ``phi``, and every torque on the wheel
(the hub motor's reaction, the wheel friction) is taken by the clamp, so no torque reaches it and ``theta``
stays at 0 (a test checks this).
"""

from __future__ import annotations

import copy
import ctypes
import functools
import math
import os
import re
import shutil
import site
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Literal

import numpy as np


def _import_pybullet():
    """Import pybullet without the "pybullet build time" line its C code prints to stderr on import, which
    would otherwise stand among the progress and error lines of the command-line tools (import errors still
    surface: they are Python exceptions, not stderr output)."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            import pybullet as module
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    return module


pybullet = _import_pybullet()

from ..dynamics import ACTUATIONS, Actuation
from ..params import Params, PlantParams
from ..plant import DynamicsTerms, Observation, Plant, steps_per_interval

WheelShape = Literal["sphere", "cylinder"]
WHEEL_SHAPES: tuple[str, ...] = ("sphere", "cylinder")

#: The checked-in model (Table 1). The engine never reads it: it generates the same text from the parameters.
URDF_PATH = Path(__file__).resolve().parents[3] / "models" / "unicycle.urdf"

#: Joint names in Bullet's order of generalised coordinates (models/README.md, "Names").
JOINTS: tuple[str, ...] = ("slide_x", "slide_z", "pitch", "wheel_hinge")
#: Link names; ``world`` is the fixed base.
LINKS: tuple[str, ...] = ("carriage_x", "carriage_z", "frame", "wheel")

#: Mass of each carriage link [kg] and its inertia [kg m^2]: MuJoCo refuses massless moving bodies, and this is
#: below 1e-10 of the plant's mass, far below every tolerance of the suite.
CARRIAGE_MASS = 1e-9
CARRIAGE_INERTIA = 1e-12
#: Travel of the prismatic joints [m]: beyond any motion of the suite (SANE_LIMITS x is 1e3 m), never engaged.
SLIDE_LIMIT = 1e4
#: Joint speed clamp [rad/s, m/s], raised from Bullet's 100 rad/s so that it never engages.
MAX_JOINT_VELOCITY = 1e6
#: Width of the wheel's visual disk and of the cylinder contact shape [m], as the MJCF's tyre. Not in Table 1; it
#: does not enter the planar dynamics (only the contact geometry of the cylinder ablation).
WHEEL_WIDTH = 0.04
#: Radius of the frame rod [m], as in the MJCF: Table 1's If = mf (2 rf)^2 / 12 is a slender rod from the axle to
#: 2 rf, so the inertia about the rod's own axis is mf r^2 / 2. It never enters planar motion.
FRAME_ROD_RADIUS = 0.02


#: Names a user's URDF must have (models/README.md, "Names"): links, joints, and the wheel's collision.
REQUIRED_LINKS: tuple[str, ...] = ("frame", "wheel")
WHEEL_COLLISION = "tyre"


def _f(value: float) -> str:
    """A float written so that it reads back exactly."""
    return repr(float(value))


def urdf_text(
    plant: PlantParams, *, wheel_shape: WheelShape = "sphere", clamped: bool = False,
    wheel_width: float = WHEEL_WIDTH,
) -> str:
    """The URDF of the unicycle for ``plant`` (Table 1 by default, or a ``--params`` file).

    ``wheel_shape`` is the wheel's collision geometry (``sphere`` of radius rw for a point contact in the plane
    of motion, or ``cylinder`` of radius rw and width ``wheel_width`` [m]); ``clamped`` turns ``slide_x`` and
    ``slide_z`` into fixed joints (the Section 7.1 rig). The defaults give ``models/unicycle.urdf``.
    """
    if wheel_shape not in WHEEL_SHAPES:
        raise ValueError(f"wheel_shape: unknown {wheel_shape!r} (expected one of: {', '.join(WHEEL_SHAPES)})")
    p = plant
    half_pi = _f(math.pi / 2)
    if wheel_shape == "sphere":
        collision = (f'<origin xyz="0 0 0" rpy="0 0 0"/>\n'
                     f'      <geometry><sphere radius="{_f(p.rw)}"/></geometry>')
        collision_note = ("Its collision shape is a sphere of radius rw: a single contact point straight below\n"
                          "       the axle, in the plane of motion (a cylinder rolls badly in Bullet; see "
                          "models/README.md).")
    else:
        collision = (f'<origin xyz="0 0 0" rpy="{half_pi} 0 0"/>\n'
                     f'      <geometry><cylinder radius="{_f(p.rw)}" length="{_f(wheel_width)}"/></geometry>')
        collision_note = ("Its collision shape is a cylinder of radius rw about y (the pybullet-cylinder\n"
                          "       ablation).")
    slide = "fixed" if clamped else "prismatic"
    clamp_note = "\n       Section 7.1 rig: the clamp pins the axle, so both slides are fixed." if clamped else ""
    limit = "" if clamped else (
        f'\n    <limit lower="{_f(-SLIDE_LIMIT)}" upper="{_f(SLIDE_LIMIT)}" effort="0" '
        f'velocity="{_f(MAX_JOINT_VELOCITY)}"/>')
    slide_axis = {"slide_x": "" if clamped else '\n    <axis xyz="1 0 0"/>',
                  "slide_z": "" if clamped else '\n    <axis xyz="0 0 1"/>'}
    slide_dyn = "" if clamped else '\n    <dynamics damping="0" friction="0"/>'
    carriage = (f'<inertial>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n      <mass value="{_f(CARRIAGE_MASS)}"/>\n'
                f'      <inertia ixx="{_f(CARRIAGE_INERTIA)}" ixy="0" ixz="0" iyy="{_f(CARRIAGE_INERTIA)}" '
                f'iyz="0" izz="{_f(CARRIAGE_INERTIA)}"/>\n    </inertial>')
    # A thin solid disk (Table 1): Iw about the axle, Iw/2 about a diameter. Only iyy enters planar motion.
    iw_d = _f(p.Iw / 2)
    # The frame: If about the pitch axis (and the other diameter), a slender rod's mf r^2/2 about its own axis.
    if_rod = _f(p.mf * FRAME_ROD_RADIUS**2 / 2)
    return f"""<?xml version="1.0"?>
<!--
  The MICYCLE planar unicycle: Caldecott et al., "Modelling, simulation and control of an electric unicycle"
  (University of Adelaide), Table 1 values, SI units, radians. Generated by
  unicycle_xval.engines.pybullet.urdf_text(); the suite regenerates it from the parameters in use.
  z is up, motion is in the x-z plane, every hinge turns about +y (positive phi tilts the frame towards +x).
  Bullet's coordinates: (slide_x, slide_z, pitch, wheel_hinge) = (x, z - rw, phi, theta - phi), theta the
  wheel's absolute angle. No actuators: the hub motor (hub_motor) is a torque on wheel_hinge, applied in code.
-->
<robot name="unicycle">
  <!-- Fixed base: the world. Zero mass, it never moves (loaded with useFixedBase). -->
  <link name="world">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>

  <!-- Axle position x. The carriages only carry the prismatic joints (URDF gives each link one parent joint);
       they are near-massless (1e-9 kg) because MuJoCo refuses massless moving bodies.{clamp_note} -->
  <joint name="slide_x" type="{slide}">
    <parent link="world"/>
    <child link="carriage_x"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>{slide_axis["slide_x"]}{limit}{slide_dyn}
  </joint>
  <link name="carriage_x">
    {carriage}
  </link>

  <!-- Axle height z = rw + slide_z: the wheel rests on the ground by contact, so slide_z = 0 at rest. -->
  <joint name="slide_z" type="{slide}">
    <parent link="carriage_x"/>
    <child link="carriage_z"/>
    <origin xyz="0 0 {_f(p.rw)}" rpy="0 0 0"/>{slide_axis["slide_z"]}{limit}{slide_dyn}
  </joint>
  <link name="carriage_z">
    {carriage}
  </link>

  <!-- Frame pitch phi (absolute), about the axle. No damping here: Table 1's mu_phi is applied in code. -->
  <joint name="pitch" type="continuous">
    <parent link="carriage_z"/>
    <child link="frame"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <!-- The frame (Table 1: mf, If about its centre of mass, which is rf above the axle): If = mf (2 rf)^2 / 12 is a
       slender rod from the axle to 2 rf, as in the MJCF. Only iyy enters planar motion; izz is the rod's
       mf r^2 / 2 for a 2 cm radius. No collision shape: frame-ground collision is off (the frame swings through
       the ground, as in the paper). -->
  <link name="frame">
    <inertial>
      <origin xyz="0 0 {_f(p.rf)}" rpy="0 0 0"/>
      <mass value="{_f(p.mf)}"/>
      <inertia ixx="{_f(p.If)}" ixy="0" ixz="0" iyy="{_f(p.If)}" iyz="0" izz="{if_rod}"/>
    </inertial>
    <visual name="frame_rod">
      <origin xyz="0 0 {_f(p.rf)}" rpy="0 0 0"/>
      <geometry><cylinder radius="{_f(FRAME_ROD_RADIUS)}" length="{_f(2 * p.rf)}"/></geometry>
    </visual>
  </link>

  <!-- Wheel relative to the frame, theta - phi: the hub motor acts here. Table 1's mu_theta acts on the wheel's
       absolute rate and is applied in code. -->
  <joint name="wheel_hinge" type="continuous">
    <parent link="frame"/>
    <child link="wheel"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <!-- The wheel (Table 1: mw, Iw about the axle, radius rw), a thin solid disk: Iw/2 about a diameter.
       {collision_note} -->
  <link name="wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="{_f(p.mw)}"/>
      <inertia ixx="{iw_d}" ixy="0" ixz="0" iyy="{_f(p.Iw)}" iyz="0" izz="{iw_d}"/>
    </inertial>
    <visual name="wheel_disk">
      <origin xyz="0 0 0" rpy="{half_pi} 0 0"/>
      <geometry><cylinder radius="{_f(p.rw)}" length="{_f(wheel_width)}"/></geometry>
    </visual>
    <collision name="tyre">
      {collision}
    </collision>
  </link>

  <!-- The hub motor between frame and wheel: frame +tau, wheel -tau, a joint torque -tau on wheel_hinge (the
       MJCF's gear -1). Documentation only: PyBullet and MuJoCo ignore transmissions; the suite applies it. -->
  <transmission name="hub_motor">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wheel_hinge">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="hub_motor">
      <mechanicalReduction>-1</mechanicalReduction>
    </actuator>
  </transmission>
</robot>
"""


# --- a user's URDF file -----------------------------------------------------------------------------------------
def _urdf_file_error(path: str | os.PathLike, reason: str) -> ValueError:
    return ValueError(f"urdf_file: {os.fspath(path)}: {reason}")


def _named(root: ET.Element, tag: str, name: str) -> ET.Element | None:
    """The top-level ``<tag name="name">`` (not, e.g., a transmission's ``<joint>``), or None."""
    return next((e for e in root.findall(tag) if e.get("name") == name), None)


def _link_of(joint: ET.Element, end: str) -> str | None:
    elem = joint.find(end)
    return None if elem is None else elem.get("link")


def read_urdf(path: str | os.PathLike) -> ET.Element:
    """Read and check a user's URDF file; returns its root element.

    The file must be well-formed XML with a ``<robot>`` root, the links ``frame`` and ``wheel`` (with the
    collision ``tyre``), and the movable joints ``slide_x``, ``slide_z``, ``pitch``, ``wheel_hinge`` and no
    other, chained in that order with ``pitch`` carrying ``frame`` and ``wheel_hinge`` carrying ``wheel``
    (Bullet's generalised coordinates follow the chain). Where urdfdom's ``check_urdf`` is installed it must
    accept the file too. Otherwise ``ValueError("urdf_file: PATH: reason")``, on one line.
    """
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise _urdf_file_error(path, "URDF file not found") from None
    except OSError as exc:
        raise _urdf_file_error(path, f"cannot read URDF file ({exc.__class__.__name__})") from None
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise _urdf_file_error(path, f"malformed XML ({exc})") from None
    if root.tag != "robot":
        raise _urdf_file_error(path, f"not a URDF: the root element is <{root.tag}>, not <robot>")
    for name in REQUIRED_LINKS:
        if _named(root, "link", name) is None:
            raise _urdf_file_error(path, f"no link named {name!r} (the PyBullet simulators need the links "
                                         f"{', '.join(REQUIRED_LINKS)} and the joints {', '.join(JOINTS)})")
    joints = {e.get("name"): e for e in root.findall("joint")}
    for name in JOINTS:
        if name not in joints:
            raise _urdf_file_error(path, f"no joint named {name!r} (the PyBullet simulators need the links "
                                         f"{', '.join(REQUIRED_LINKS)} and the joints {', '.join(JOINTS)})")
    wheel = _named(root, "link", "wheel")
    if next((c for c in wheel.findall("collision") if c.get("name") == WHEEL_COLLISION), None) is None:
        raise _urdf_file_error(path, f"link 'wheel' has no collision named {WHEEL_COLLISION!r} (its contact shape)")
    movable = [n for n, e in joints.items() if e.get("type") != "fixed"]
    if sorted(movable) != sorted(JOINTS):
        raise _urdf_file_error(path, f"the movable joints must be {', '.join(JOINTS)}, found {', '.join(movable)}")
    for above, below in zip(JOINTS, JOINTS[1:]):
        if _link_of(joints[below], "parent") != _link_of(joints[above], "child"):
            raise _urdf_file_error(path, f"joint {below!r} must have as parent link the child of {above!r} "
                                         f"({_link_of(joints[above], 'child')!r}), found "
                                         f"{_link_of(joints[below], 'parent')!r}")
    for joint, link in (("pitch", "frame"), ("wheel_hinge", "wheel")):
        if _link_of(joints[joint], "child") != link:
            raise _urdf_file_error(path, f"joint {joint!r} must have child link {link!r}, found "
                                         f"{_link_of(joints[joint], 'child')!r}")
    file = Path(path).resolve()
    stat = file.stat()
    rejected = _urdfdom_errors(str(file), stat.st_mtime_ns, stat.st_size)
    if rejected:
        raise _urdf_file_error(path, f"urdfdom's check_urdf rejects it: {rejected}")
    return root


def check_urdf_binary() -> str | None:
    """urdfdom's ``check_urdf`` (``pip install cmeel-urdfdom``), or None when it is not installed."""
    candidates = [shutil.which("check_urdf"), str(Path(sys.executable).parent / "check_urdf")]
    candidates += [str(Path(d) / "cmeel.prefix" / "bin" / "check_urdf") for d in site.getsitepackages()]
    return next((c for c in candidates if c and os.access(c, os.X_OK)), None)


@functools.lru_cache(maxsize=32)
def _urdfdom_errors(path: str, mtime_ns: int, size: int) -> str | None:
    """check_urdf's complaint about ``path`` on one line, or None if it accepts the file or is not installed.
    Cached on the file's modification time and size: a plant reads its model file once per run."""
    binary = check_urdf_binary()
    if binary is None:
        return None
    try:
        out = subprocess.run([binary, path], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if out.returncode == 0:
        return None
    lines = [line.strip() for line in (out.stderr + out.stdout).splitlines() if line.strip()]
    # Drop urdfdom's own source locations ("at line 262 in .../model.cpp") and its closing line.
    kept = [re.sub(r"^Error:\s*", "", line) for line in lines
            if not re.match(r"at line \d+ in \S+\.cpp$", line) and line != "ERROR: Model Parsing the xml failed"]
    return "; ".join(kept or lines) or f"exit code {out.returncode}"


def _replace_children(target: ET.Element, source: ET.Element, tags: tuple[str, ...]) -> None:
    """Replace ``target``'s children with these tags by copies of ``source``'s (at the first one's place)."""
    for tag in tags:
        old = target.findall(tag)
        at = list(target).index(old[0]) if old else len(target)
        for elem in old:
            target.remove(elem)
        for i, elem in enumerate(source.findall(tag)):
            target.insert(at + i, copy.deepcopy(elem))


def urdf_from_file(root: ET.Element, plant: PlantParams, *, wheel_shape: WheelShape = "sphere",
                   clamped: bool = False, wheel_width: float = WHEEL_WIDTH) -> str:
    """The user's URDF ``root`` (from :func:`read_urdf`) with the parameters written in, as text.

    Everything :func:`urdf_text` derives from the parameters and options is copied by name from the generated
    model: the inertials of ``frame`` and ``wheel``, the origin and geometry of the collision ``tyre`` (the
    sphere / cylinder swap) and of the visuals ``frame_rod`` and ``wheel_disk`` where present, the origin of
    ``slide_z`` (the axle height rw), and the type of the slides (fixed on the clamped rig, which drops their
    axis, limit and dynamics). Everything else stays as the user wrote it.
    """
    generated = ET.fromstring(urdf_text(plant, wheel_shape=wheel_shape, clamped=clamped, wheel_width=wheel_width))
    edited = copy.deepcopy(root)
    for link in REQUIRED_LINKS:
        mine, theirs = _named(edited, "link", link), _named(generated, "link", link)
        _replace_children(mine, theirs, ("inertial",))
        for part in ("visual", "collision"):
            for elem in theirs.findall(part):
                target = next((e for e in mine.findall(part) if e.get("name") == elem.get("name")), None)
                if target is not None:
                    _replace_children(target, elem, ("origin", "geometry"))
    for name in ("slide_x", "slide_z"):
        mine, theirs = _named(edited, "joint", name), _named(generated, "joint", name)
        mine.set("type", theirs.get("type"))
        _replace_children(mine, theirs, tuple(t for t in ("axis", "limit", "dynamics") if theirs.find(t) is None))
    _replace_children(_named(edited, "joint", "slide_z"), _named(generated, "joint", "slide_z"), ("origin",))
    return ET.tostring(edited, encoding="unicode")


@functools.cache
def _libc() -> ctypes.CDLL:
    return ctypes.CDLL(None)


def _load_quietly(path: str, **kwargs: object) -> tuple[int | None, str]:
    """``pybullet.loadURDF(path, **kwargs)`` with Bullet's messages (printed on the C stdout) captured:
    (body id or None if Bullet refused the file, the messages on one line)."""
    libc = _libc()
    sys.stdout.flush()
    libc.fflush(None)
    saved = os.dup(1)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 1)
        try:
            body = pybullet.loadURDF(path, **kwargs)
        except pybullet.error:
            body = None
        finally:
            libc.fflush(None)
            os.dup2(saved, 1)
            os.close(saved)
        sink.seek(0)
        text = sink.read().decode(errors="replace")
    # Bullet prints "b3Error[file,line]:\n<message>", a message in pieces (e.g. "... for joint ", "tip").
    pieces = re.split(r"b3(?:Error|Warning|Printf)\[[^\]]*\]:", text)
    return body, ": ".join(" ".join(p.split()) for p in pieces if p.strip())


class PybulletPlant(Plant):
    """The URDF unicycle in a DIRECT PyBullet server, wheel rolling on a plane by frictional contact.

    Options (keyword-only): ``wheel_shape`` (``sphere`` or ``cylinder``, the wheel's collision geometry),
    ``timestep`` [s] (the engine step; must divide the control interval), ``solver_iterations`` (Bullet's
    constraint solver iterations per step), ``contact_friction`` (the combined Coulomb coefficient of
    wheel and ground, Bullet multiplies the two), ``implicit_cylinder`` (use Bullet's exact cylinder rather
    than the faceted hull it builds by default; only with ``wheel_shape="cylinder"``), ``wheel_width`` [m],
    ``urdf_file`` (a user's URDF in place of the generated one, see :func:`read_urdf`; the parameters in use
    are written into it).
    """

    diagnostic_names = ("slip_m", "penetration_m", "normal_force_N")

    def __init__(
        self, params: Params, *, wheel_shape: WheelShape = "sphere", timestep: float = 1e-4,
        solver_iterations: int = 50, contact_friction: float = 1.0, implicit_cylinder: bool = False,
        wheel_width: float = WHEEL_WIDTH, urdf_file: str | os.PathLike | None = None, **unknown: object,
    ) -> None:
        super().__init__(params)
        if unknown:
            raise ValueError(f"{', '.join(sorted(unknown))}: unknown option for the PyBullet plant (expected: "
                             "wheel_shape, timestep, solver_iterations, contact_friction, implicit_cylinder, "
                             "wheel_width, urdf_file)")
        if wheel_shape not in WHEEL_SHAPES:
            raise ValueError(f"wheel_shape: unknown {wheel_shape!r} (expected one of: {', '.join(WHEEL_SHAPES)})")
        if not _positive_number(timestep):
            raise ValueError(f"timestep: must be a positive number of seconds, got {timestep!r}")
        if isinstance(solver_iterations, bool) or not isinstance(solver_iterations, int) or solver_iterations < 1:
            raise ValueError(f"solver_iterations: must be a whole number >= 1, got {solver_iterations!r}")
        if not _positive_number(contact_friction):
            raise ValueError(f"contact_friction: must be a positive number, got {contact_friction!r}")
        if not isinstance(implicit_cylinder, bool):
            raise ValueError(f"implicit_cylinder: must be True or False, got {implicit_cylinder!r}")
        if implicit_cylinder and wheel_shape != "cylinder":
            raise ValueError("implicit_cylinder: only applies with wheel_shape='cylinder'")
        if not _positive_number(wheel_width):
            raise ValueError(f"wheel_width: must be a positive number of metres, got {wheel_width!r}")
        if urdf_file is not None and not isinstance(urdf_file, (str, os.PathLike)):
            raise ValueError(f"urdf_file: must be a path or None, got {urdf_file!r}")
        substeps = steps_per_interval(timestep, params, option="timestep")
        self.wheel_shape = wheel_shape
        self.timestep = float(timestep)
        self.substeps = substeps
        self.solver_iterations = solver_iterations
        self.contact_friction = float(contact_friction)
        self.implicit_cylinder = implicit_cylinder
        self.wheel_width = float(wheel_width)
        self.urdf_file = urdf_file
        self._urdf_root = None if urdf_file is None else read_urdf(urdf_file)
        self.client = pybullet.connect(pybullet.DIRECT)
        self.body = self.ground = -1
        self.joints: dict[str, int] = {}
        self.links: dict[str, int] = {}
        self.clamped = False
        self.actuation: Actuation = "paper"
        self._kin_client = -1  # a second server holding the free model, for terms() only
        self._kin_body = -1
        try:
            if urdf_file is not None:  # a user's URDF: both variants load, or it is refused here
                self._build(clamped=True)
            self._build(clamped=False)
        except ValueError:  # no server left behind
            self.close()
            raise

    # --- model ---------------------------------------------------------------------------------------------
    def _build(self, *, clamped: bool) -> None:
        """(Re)create the world: ground plane, unicycle, and every engine setting the suite relies on."""
        pb, cid, p = pybullet, self.client, self.params.plant
        pb.resetSimulation(physicsClientId=cid)
        pb.setGravity(0.0, 0.0, -p.g, physicsClientId=cid)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=self.timestep, numSubSteps=0, numSolverIterations=self.solver_iterations,
            deterministicOverlappingPairs=1,
            # Bullet lets a contact penetrate by this slop (default 1e-5 m) before it pushes back: the wheel
            # would first sink 1e-5 m with no normal force, and so no friction, and slip 25 um at the start.
            contactSlop=0.0, physicsClientId=cid)

        plane = pb.createCollisionShape(pb.GEOM_PLANE, planeNormal=[0, 0, 1], physicsClientId=cid)
        self.ground = pb.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=plane, physicsClientId=cid)

        self.body = self._load(cid, clamped=clamped)

        self.joints, self.links = {}, {}
        for j in range(pb.getNumJoints(self.body, physicsClientId=cid)):
            info = pb.getJointInfo(self.body, j, physicsClientId=cid)
            self.joints[info[1].decode()] = j
            self.links[info[12].decode()] = j  # a link's index is its parent joint's index
        movable = [self.joints[n] for n in (("pitch", "wheel_hinge") if clamped else JOINTS)]

        for link in (-1, *self.links.values()):
            # Bullet's drag (0.04) is per multibody, its speed clamp too; set them on every link regardless.
            pb.changeDynamics(self.body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                              maxJointVelocity=MAX_JOINT_VELOCITY,
                              activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=cid)
        # Coulomb contact friction high enough that the wheel never slides (the model rolls without slip);
        # Bullet combines the two surfaces' coefficients as a product.
        pb.changeDynamics(self.body, self.links["wheel"], lateralFriction=self.contact_friction,
                          rollingFriction=0.0, spinningFriction=0.0, restitution=0.0, physicsClientId=cid)
        pb.changeDynamics(self.ground, -1, lateralFriction=1.0, rollingFriction=0.0, spinningFriction=0.0,
                          restitution=0.0, physicsClientId=cid)
        # Every joint carries a velocity motor holding it still by default: a zero maximum force removes it.
        pb.setJointMotorControlArray(self.body, movable, pb.VELOCITY_CONTROL, forces=[0.0] * len(movable),
                                     physicsClientId=cid)
        if clamped:
            pb.setCollisionFilterPair(self.body, self.ground, self.links["wheel"], -1, 0, physicsClientId=cid)
        self.clamped = clamped

    def _load(self, cid: int, *, clamped: bool) -> int:
        """Load the URDF for the parameters in use (generated, or the user's ``urdf_file`` with them written in)
        into server ``cid``; returns the body id."""
        pb = pybullet
        options = dict(wheel_shape=self.wheel_shape, clamped=clamped, wheel_width=self.wheel_width)
        if self._urdf_root is None:
            text = urdf_text(self.params.plant, **options)
        else:
            text = urdf_from_file(self._urdf_root, self.params.plant, **options)
        # Without URDF_USE_INERTIA_FROM_FILE Bullet recomputes every inertia from the collision shapes.
        flags = pb.URDF_USE_INERTIA_FROM_FILE
        if self.implicit_cylinder:
            flags |= pb.URDF_USE_IMPLICIT_CYLINDER
        fd, path = tempfile.mkstemp(prefix="unicycle-", suffix=".urdf")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            body, messages = _load_quietly(path, useFixedBase=True, flags=flags, physicsClientId=cid)
        finally:
            os.unlink(path)
        if body is None:
            reason = f"PyBullet cannot load it: {messages or 'Cannot load URDF file.'}"
            if self.urdf_file is None:
                raise RuntimeError(f"the generated URDF: {reason}")
            raise _urdf_file_error(self.urdf_file, reason)
        return body

    # --- the Plant contract --------------------------------------------------------------------------------
    def reset(self, state: np.ndarray, *, clamped: bool, actuation: Actuation) -> None:
        """Rebuild the world (so every run starts from the same engine state) and place the plant at ``state``
        = (theta, phi, theta_dot, phi_dot) [rad, rad/s], rolling: x = rw theta, the wheel touching the ground."""
        if actuation not in ACTUATIONS:
            raise ValueError(f"actuation: unknown {actuation!r} (expected one of: {', '.join(ACTUATIONS)})")
        th, ph, thd, phd = (float(v) for v in state)
        if clamped:
            th = thd = 0.0
        self._build(clamped=clamped)
        self.actuation = actuation
        rw = self.params.plant.rw
        q = {"pitch": (ph, phd), "wheel_hinge": (th - ph, thd - phd)}
        if not clamped:
            q.update(slide_x=(rw * th, rw * thd), slide_z=(0.0, 0.0))
        for name, (pos, vel) in q.items():
            pybullet.resetJointState(self.body, self.joints[name], pos, vel, physicsClientId=self.client)

    def advance(self, tau: float) -> None:
        """One control interval: ``substeps`` engine steps with the motor torque ``tau`` [N m] held and the
        Table 1 friction torques recomputed from the rates at the start of each step."""
        pb, cid, body = pybullet, self.client, self.body
        p = self.params.plant
        pitch, hinge = self.joints["pitch"], self.joints["wheel_hinge"]
        idx = [pitch, hinge]
        motor = self.actuation == "motor"
        clamped = self.clamped
        mu_phi, mu_theta = p.mu_phi, p.mu_theta
        for _ in range(self.substeps):
            # Sense (rates at the start of the step), act, step.
            (_, phd, _, _), (_, hd, _, _) = pb.getJointStates(body, idx, physicsClientId=cid)
            if clamped:
                # The clamp takes every torque on the wheel; the frame gets tau (Section 7.1).
                q_pitch, q_hinge = tau - mu_phi * phd, 0.0
            else:
                thd = phd + hd  # absolute wheel rate
                # Generalised forces on (pitch, hinge) whose projection J^T Q onto (theta, phi) is
                # Q_act - D: q_theta = q_hinge, q_phi = q_pitch - q_hinge.
                q_hinge = -mu_theta * thd + (-tau if motor else 0.0)
                q_pitch = q_hinge + tau - mu_phi * phd
            pb.setJointMotorControlArray(body, idx, pb.TORQUE_CONTROL, forces=[q_pitch, q_hinge],
                                         physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)

    def observe(self) -> Observation:
        """The state in the suite's coordinates, the axle position x = slide_x [m], and the contact diagnostics:
        ``slip_m`` = x - rw theta [m], ``penetration_m`` (deepest wheel-ground overlap) [m], ``normal_force_N``
        (ground reaction on the wheel in the last step) [N]."""
        pb, cid = pybullet, self.client
        states = pb.getJointStates(self.body, [self.joints[n] for n in JOINTS], physicsClientId=cid)
        (x, *_), _, (ph, phd, *_), (h, hd, *_) = states  # a fixed (clamped) slide reads 0
        theta, theta_dot = ph + h, phd + hd
        rw = self.params.plant.rw
        contacts = pb.getContactPoints(self.body, self.ground, self.links["wheel"], -1, physicsClientId=cid)
        depth = max((-c[8] for c in contacts), default=0.0)
        normal = sum(c[9] for c in contacts)
        return Observation(
            state=np.array([theta, ph, theta_dot, phd]), x=float(x),
            diagnostics={"slip_m": x - rw * theta, "penetration_m": max(depth, 0.0), "normal_force_N": normal})

    def terms(self, state: np.ndarray) -> DynamicsTerms:
        """Bullet's own M, C, G (``calculateMassMatrix``, ``calculateInverseDynamics``) at ``state``, projected
        onto (theta, phi) through the rolling constraint: ``q_b = J q`` with ``x = rw theta``, ``slide_z = 0``,
        ``pitch = phi``, ``wheel_hinge = theta - phi``, so ``M = J^T M_b J``, ``C + G = J^T (C_b + G_b)`` (J is
        constant). Evaluated on a separate server holding the free-wheel model, so a run is not disturbed.
        """
        pb = pybullet
        if self._kin_client < 0:
            self._kin_client = pb.connect(pb.DIRECT)
            pb.setGravity(0.0, 0.0, -self.params.plant.g, physicsClientId=self._kin_client)
            self._kin_body = self._load(self._kin_client, clamped=False)
        cid, body = self._kin_client, self._kin_body
        jac = rolling_jacobian(self.params.plant.rw)
        q = (jac @ np.asarray(state[:2], dtype=float)).tolist()
        qd = (jac @ np.asarray(state[2:4], dtype=float)).tolist()
        zero = [0.0] * len(JOINTS)
        m_b = np.array(pb.calculateMassMatrix(body, q, physicsClientId=cid))
        g_b = np.array(pb.calculateInverseDynamics(body, q, zero, zero, physicsClientId=cid))
        cg_b = np.array(pb.calculateInverseDynamics(body, q, qd, zero, physicsClientId=cid))
        return DynamicsTerms(M=jac.T @ m_b @ jac, C=jac.T @ (cg_b - g_b), G=jac.T @ g_b)

    def close(self) -> None:
        for attr in ("client", "_kin_client"):
            cid = getattr(self, attr)
            if cid >= 0:
                try:
                    pybullet.disconnect(physicsClientId=cid)
                except pybullet.error:
                    pass
                setattr(self, attr, -1)


def rolling_jacobian(rw: float) -> np.ndarray:
    """J (4x2) with ``(slide_x, slide_z, pitch, wheel_hinge) = J (theta, phi)`` for rolling without slip."""
    return np.array([[rw, 0.0], [0.0, 0.0], [0.0, 1.0], [1.0, -1.0]])


def _positive_number(value: object) -> bool:
    return (not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
            and value > 0)
