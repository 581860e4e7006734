"""PyBullet itself, imported quietly, and the URDF as Bullet loads it: its messages captured, and the model card
read back from Bullet.
"""

from __future__ import annotations

import ctypes
import functools
import os
import re
import sys
import tempfile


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

import numpy as np  # noqa: E402

from ..core.modelcard import ModelCard, Part, planar_parameters  # noqa: E402
from ..core.params import Params  # noqa: E402
from . import planar  # noqa: E402
from .planar import JOINTS  # noqa: E402
from .urdf import link_poses, read_urdf, rig_urdf, tyre_radius, urdf_error  # noqa: E402


#: Bullet's lateral friction of a link whose URDF gives none (URDFJointTypes.h, URDFLinkContactInfo)
BULLET_LATERAL_FRICTION = 0.5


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


def model_card(path: str | os.PathLike, params: Params, *, timestep: float) -> ModelCard:
    """What the URDF file ``path`` holds, read back from PyBullet as it loads the file (every joint at 0,
    ``URDF_USE_INERTIA_FROM_FILE``), next to ``params`` (the reference's), the adapter's step ``timestep``
    [s] among what it imposes; see :mod:`unicycle_xval.core.modelcard`.
    """
    pb = pybullet
    root = read_urdf(path)
    cid = pb.connect(pb.DIRECT)
    try:
        fd, file = tempfile.mkstemp(prefix="unicycle-", suffix=".urdf")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(rig_urdf(root, clamped=False))
        try:
            body, messages = _load_quietly(file, useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE,
                                           physicsClientId=cid)
        finally:
            os.unlink(file)
        if body is None:
            raise urdf_error(path, f"PyBullet cannot load it: {messages or 'Cannot load URDF file.'}")
        joints, links, parent, fixed = {}, {}, {}, {}
        for j in range(pb.getNumJoints(body, physicsClientId=cid)):
            info = pb.getJointInfo(body, j, physicsClientId=cid)
            joints[info[1].decode()] = info
            links[info[12].decode()] = j
            parent[j] = info[16]
            fixed[j] = info[2] == pb.JOINT_FIXED

        def welded_to(link: int) -> int:  # the first link up the tree reached through a movable joint
            while fixed.get(link) and parent[link] >= 0:
                link = parent[link]
            return link

        poses = link_poses(root)

        def parts(name: str) -> list[Part]:
            out = []
            for link_name, j in links.items():
                if welded_to(j) != links[name]:
                    continue
                dyn = pb.getDynamicsInfo(body, j, physicsClientId=cid)  # mass, inertia and its local frame
                rot, pos = poses[link_name]
                axes = rot @ np.array(pb.getMatrixFromQuaternion(dyn[4])).reshape(3, 3)
                out.append(Part(link_name, float(dyn[0]), pos + rot @ np.array(dyn[3]),
                                axes @ np.diag(dyn[2]) @ axes.T))
            return out

        def origin(name: str) -> np.ndarray:  # the link frame: where its parent joint's axis runs
            return poses[name][1]

        rw = tyre_radius(root)
        damp = np.diag([float(joints[n][6]) for n in JOINTS])
        jac = planar.rolling_jacobian(rw)
        damping = jac.T @ damp @ jac + np.diag([params.plant.mu_theta, 0.0])  # mu_theta: imposed, see below
        extracted, notes = planar_parameters(parts("frame"), parts("wheel"), axle=origin("frame"),
                                             hinge=origin("wheel"), rw=rw, damping=damping,
                                             gravity=np.array([0.0, 0.0, -params.plant.g]))
        lumped = [f"{p.name} ({p.mass:g} kg)" for p in parts("frame") + parts("wheel")
                  if p.name not in ("frame", "wheel")]
        if lumped:
            extracted["lumped_bodies"] = ", ".join(lumped)
        extracted["mu_tyre"] = float(pb.getDynamicsInfo(body, links["wheel"], physicsClientId=cid)[1])
        axle_height = float(origin("frame")[2])
        extracted["axle_height_m"] = axle_height
        if abs(axle_height - rw) > 1e-9 * rw:
            notes.append(f"at slide_z = 0 the axle is {axle_height:.6g} m high, the tyre's radius {rw:.6g} m")
        extracted["hub_coulomb_Nm"] = float(joints["wheel_hinge"][7])  # the hub's dry friction
        for name in ("slide_x", "slide_z", "pitch"):
            if joints[name][7]:
                notes.append(f"joint {name!r} has dry friction {joints[name][7]:g} (URDF dynamics friction; the "
                             "suite applies it as -friction sign(rate))")
        wheel = next(e for e in root.findall("link") if e.get("name") == "wheel")
        shape = next(c for c in wheel.findall("collision") if c.get("name") == "tyre").find("geometry")[0].tag
        if shape == "cylinder":
            notes.append("the tyre's collision is a cylinder, which Bullet turns into a faceted hull (the "
                         "pybullet-cylinder ablation): it rolls over edges")
    finally:
        pb.disconnect(physicsClientId=cid)
    imposed = [f"the step: timestep {timestep:g} s (or the simulator's `timestep` "
               "option), Bullet's semi-implicit Euler, 50 solver iterations, contact slop 0",
               f"gravity g = {params.plant.g:g} m/s^2 from the parameters (a URDF has none)",
               f"mu_theta = {params.plant.mu_theta:g} N m s/rad on the absolute wheel rate, from the parameters "
               "(no URDF joint measures the wheel's absolute angle)",
               "every joint's URDF damping and friction applied as explicit torques, but wheel_hinge's friction "
               "(the hub's), which is a velocity motor (target 0, force = the friction) on wheel_hinge, on pitch "
               "on the clamped rig (Bullet's own joint damping, link drag, default velocity motors, sleeping "
               "and the joint speed clamp off)",
               "the suite's ground plane (Coulomb friction 1, multiplied with the tyre's)",
               "the clamped rig: slide_x and slide_z fixed joints, the wheel-ground contact off",
               "pybullet-cylinder: the tyre's collision replaced by a cylinder of its radius",
               "the initial state and the controller's torque (joint torques on pitch and wheel_hinge)"]
    return ModelCard.build(path, "PyBullet", extracted, notes, imposed, params.plant)
