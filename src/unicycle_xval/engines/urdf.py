"""The URDF model of the unicycle: generated from the parameters (:func:`urdf_text`), and a user's URDF read and
checked (:func:`read_urdf`), with urdfdom's ``check_urdf`` where it is installed. No engine is imported here: the
PyBullet and Drake adapters load what this module writes.

The tree is a fixed base with explicit planar joints::

    world --slide_x (prismatic, x)--> carriage_x --slide_z (prismatic, z)--> carriage_z
          --pitch (revolute about +y, phi)--> frame --wheel_hinge (revolute about +y, theta - phi)--> wheel

so the generalised coordinates are ``(x, z - rw, phi, theta - phi)`` (:mod:`unicycle_xval.engines.planar`).
"""

from __future__ import annotations

import copy
import functools
import math
import os
import re
import shutil
import site
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Literal, Sequence

import numpy as np

from .planar import JOINTS
from ..core.params import PlantParams

WheelShape = Literal["sphere", "cylinder"]
WHEEL_SHAPES: tuple[str, ...] = ("sphere", "cylinder")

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


#: Each movable joint's axis in the world (the suite's motion is in the x-z plane, hinges about +y).
AXES = {"slide_x": (1.0, 0.0, 0.0), "slide_z": (0.0, 0.0, 1.0), "pitch": (0.0, 1.0, 0.0),
        "wheel_hinge": (0.0, 1.0, 0.0)}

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
  unicycle_xval.engines.urdf.urdf_text(); the suite regenerates it from the parameters in use.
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

  <!-- Frame pitch phi (absolute), about the axle. damping = Table 1 mu_phi on the absolute frame rate (the suite
       applies every joint's damping as an explicit torque, Bullet's own joint damping switched off). -->
  <joint name="pitch" type="continuous">
    <parent link="carriage_z"/>
    <child link="frame"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="{_f(p.mu_phi)}" friction="0"/>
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
       absolute rate, which no URDF joint measures: the suite applies it from the parameters in use. friction =
       the hub's dry (Coulomb) friction hub_coulomb_Nm, which Bullet never applies: the suite does. -->
  <joint name="wheel_hinge" type="continuous">
    <parent link="frame"/>
    <child link="wheel"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0" friction="{_f(p.hub_coulomb_Nm)}"/>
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
    <!-- Bullet's contact extension: Coulomb friction mu_tyre (Bullet multiplies it with the ground's, 1; the
         default 1 is twice the 0.47 the saturated motor asks for); no rolling or spinning friction, no
         restitution. -->
    <contact>
      <lateral_friction value="{_f(p.mu_tyre)}"/>
      <rolling_friction value="0"/>
      <spinning_friction value="0"/>
      <restitution value="0"/>
    </contact>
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
def urdf_error(path: str | os.PathLike, reason: str) -> ValueError:
    """The error for a user's URDF file: ``ValueError("urdf_file: PATH: reason")``."""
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
        raise urdf_error(path, "URDF file not found") from None
    except OSError as exc:
        raise urdf_error(path, f"cannot read URDF file ({exc.__class__.__name__})") from None
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise urdf_error(path, f"malformed XML ({exc})") from None
    if root.tag != "robot":
        raise urdf_error(path, f"not a URDF: the root element is <{root.tag}>, not <robot>")
    for name in REQUIRED_LINKS:
        if _named(root, "link", name) is None:
            raise urdf_error(path, f"no link named {name!r} (the PyBullet simulators need the links "
                                         f"{', '.join(REQUIRED_LINKS)} and the joints {', '.join(JOINTS)})")
    joints = {e.get("name"): e for e in root.findall("joint")}
    for name in JOINTS:
        if name not in joints:
            raise urdf_error(path, f"no joint named {name!r} (the PyBullet simulators need the links "
                                         f"{', '.join(REQUIRED_LINKS)} and the joints {', '.join(JOINTS)})")
    wheel = _named(root, "link", "wheel")
    if next((c for c in wheel.findall("collision") if c.get("name") == WHEEL_COLLISION), None) is None:
        raise urdf_error(path, f"link 'wheel' has no collision named {WHEEL_COLLISION!r} (its contact shape)")
    movable = [n for n, e in joints.items() if e.get("type") != "fixed"]
    if sorted(movable) != sorted(JOINTS):
        raise urdf_error(path, f"the movable joints must be {', '.join(JOINTS)}, found {', '.join(movable)}")
    for above, below in zip(JOINTS, JOINTS[1:]):
        if _link_of(joints[below], "parent") != _link_of(joints[above], "child"):
            raise urdf_error(path, f"joint {below!r} must have as parent link the child of {above!r} "
                                         f"({_link_of(joints[above], 'child')!r}), found "
                                         f"{_link_of(joints[below], 'parent')!r}")
    for joint, link in (("pitch", "frame"), ("wheel_hinge", "wheel")):
        if _link_of(joints[joint], "child") != link:
            raise urdf_error(path, f"joint {joint!r} must have child link {link!r}, found "
                                         f"{_link_of(joints[joint], 'child')!r}")
    for name, axis in joint_world_axes(root).items():
        want = AXES.get(name)
        if want is not None and not np.allclose(axis, want, atol=1e-9):
            raise urdf_error(path, f"joint {name!r}: its axis is ({', '.join(f'{a:g}' for a in axis)}) in the "
                                   f"world, not ({', '.join(f'{a:g}' for a in want)}): the suite's motion is in the "
                                   "x-z plane, hinges about +y")
    tyre = next(c for c in wheel.findall("collision") if c.get("name") == WHEEL_COLLISION)
    shape = tyre.find("geometry")
    if shape is None or len(shape) != 1 or shape[0].tag not in ("sphere", "cylinder"):
        raise urdf_error(path, "collision 'tyre': its geometry must be a sphere or a cylinder")
    for link in root.findall("link"):
        for collision in link.findall("collision"):
            if not (link.get("name") == "wheel" and collision.get("name") == WHEEL_COLLISION):
                raise urdf_error(path, f"link {link.get('name')!r} has a collision ({collision.get('name')!r}): "
                                       f"only the wheel's {WHEEL_COLLISION!r} may collide (frame-ground collision "
                                       "is off in every model; a second wheel is not the unicycle)")
    file = Path(path).resolve()
    stat = file.stat()
    rejected = _urdfdom_errors(str(file), stat.st_mtime_ns, stat.st_size)
    if rejected:
        raise urdf_error(path, f"urdfdom's check_urdf rejects it: {rejected}")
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


def _rpy(rpy: Sequence[float]) -> np.ndarray:
    """The rotation matrix of URDF roll-pitch-yaw angles (fixed axes x, y, z)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _numbers(text: str | None, n: int, default: float = 0.0) -> list[float]:
    return [float(v) for v in text.split()] if text else [default] * n


def joint_world_axes(root: ET.Element) -> dict[str, np.ndarray]:
    """Each movable joint's axis in world coordinates at the zero configuration (origins' rotations composed
    down the chain from the root link)."""
    joints = {e.get("name"): e for e in root.findall("joint")}
    by_child = {_link_of(e, "child"): e for e in joints.values()}
    axes = {}
    for name, joint in joints.items():
        rot, elem = np.eye(3), joint
        chain = []
        while elem is not None:
            chain.append(elem)
            elem = by_child.get(_link_of(elem, "parent"))
        for e in reversed(chain):
            origin = e.find("origin")
            rot = rot @ _rpy(_numbers(None if origin is None else origin.get("rpy"), 3))
        axis = joint.find("axis")
        axes[name] = rot @ np.array(_numbers(None if axis is None else axis.get("xyz"), 3) if axis is not None
                                    else [1.0, 0.0, 0.0])
    return axes


def link_poses(root: ET.Element) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each link's frame in the world at the zero configuration, (rotation, origin), composed from the joints'
    ``<origin>`` elements down from the root link (double precision; Bullet's own link states are float32)."""
    joints = root.findall("joint")
    by_child = {_link_of(j, "child"): j for j in joints}
    poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def pose(link: str) -> tuple[np.ndarray, np.ndarray]:
        if link not in poses:
            joint = by_child.get(link)
            if joint is None:
                poses[link] = (np.eye(3), np.zeros(3))
            else:
                rot, pos = pose(_link_of(joint, "parent"))
                origin = joint.find("origin")
                xyz = np.array(_numbers(None if origin is None else origin.get("xyz"), 3))
                rpy = _numbers(None if origin is None else origin.get("rpy"), 3)
                poses[link] = (rot @ _rpy(rpy), pos + rot @ xyz)
        return poses[link]

    for link in root.findall("link"):
        pose(link.get("name"))
    return poses


def tyre_radius(root: ET.Element) -> float:
    """The radius of the wheel's collision ``tyre`` (a sphere or a cylinder) [m]."""
    wheel = _named(root, "link", "wheel")
    tyre = next(c for c in wheel.findall("collision") if c.get("name") == WHEEL_COLLISION)
    shape = tyre.find("geometry")[0]
    return float(shape.get("radius"))


def rig_urdf(root: ET.Element, *, clamped: bool, wheel_shape: WheelShape | None = None,
             wheel_width: float = WHEEL_WIDTH) -> str:
    """A user's URDF ``root`` (from :func:`read_urdf`) as the suite runs it, as text: nothing of its physics is
    changed. ``clamped`` makes ``slide_x`` and ``slide_z`` fixed joints (the Section 7.1 rig pins the axle);
    ``wheel_shape="cylinder"`` replaces the tyre's collision geometry by a cylinder of its own radius, about y
    (the ``pybullet-cylinder`` ablation); None leaves it as written."""
    edited = copy.deepcopy(root)
    if clamped:
        for name in ("slide_x", "slide_z"):
            joint = _named(edited, "joint", name)
            joint.set("type", "fixed")
            for tag in ("axis", "limit", "dynamics"):
                for elem in joint.findall(tag):
                    joint.remove(elem)
    if wheel_shape == "cylinder":
        radius = tyre_radius(root)
        wheel = _named(edited, "link", "wheel")
        tyre = next(c for c in wheel.findall("collision") if c.get("name") == WHEEL_COLLISION)
        for tag in ("origin", "geometry"):
            for elem in tyre.findall(tag):
                tyre.remove(elem)
        origin = ET.Element("origin", xyz="0 0 0", rpy=f"{_f(math.pi / 2)} 0 0")
        geometry = ET.Element("geometry")
        ET.SubElement(geometry, "cylinder", radius=_f(radius), length=_f(wheel_width))
        tyre.insert(0, origin)
        tyre.insert(1, geometry)
    return ET.tostring(edited, encoding="unicode")
