"""The planar coordinates shared by the MJCF and URDF models (MuJoCo, PyBullet, Drake): joint names, the map
between the suite's state and the engines' joint coordinates, and the projection of an engine's joint-space
terms onto (theta, phi) through the rolling constraint.

The models' joints are ``slide_x`` = x, ``slide_z`` = axle height - rw (only where the wheel rests on the ground by
contact), ``pitch`` = phi (absolute) and ``wheel_hinge`` = theta - phi (the wheel relative to the frame, where the
hub motor acts). Rolling without slip, x = rw theta, makes the joint coordinates a linear function of
(theta, phi): ``q_joint = J (theta, phi)`` with the constant Jacobian of :func:`rolling_jacobian`, so an engine's
``M_j qdd_j + bias_j = Q_j`` projects to ``M = J^T M_j J``, ``C + G = J^T bias_j``, ``Q = J^T Q_j``.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..core.plant import DynamicsTerms

#: Joint names in the models' order of generalised coordinates (models/README.md, "Names").
JOINTS: tuple[str, ...] = ("slide_x", "slide_z", "pitch", "wheel_hinge")

#: d(joint coordinate) / d(theta, phi) for rolling without slip, per joint; slide_x's row is scaled by rw.
_ROWS = {"slide_x": (1.0, 0.0), "slide_z": (0.0, 0.0), "pitch": (0.0, 1.0), "wheel_hinge": (1.0, -1.0)}


def rolling_jacobian(rw: float, joints: Sequence[str] = JOINTS) -> np.ndarray:
    """J (len(joints) x 2) with ``q_joint = J (theta, phi)`` for rolling without slip."""
    return np.array([[_ROWS[j][0] * (rw if j == "slide_x" else 1.0), _ROWS[j][1]] for j in joints])


def to_joints(rw: float, theta: float, phi: float, theta_dot: float, phi_dot: float
              ) -> dict[str, tuple[float, float]]:
    """(position, rate) of each joint for the suite's state, rolling: x = rw theta, axle at height rw."""
    return {"slide_x": (rw * theta, rw * theta_dot), "slide_z": (0.0, 0.0), "pitch": (phi, phi_dot),
            "wheel_hinge": (theta - phi, theta_dot - phi_dot)}


def from_joints(pitch: float, hinge: float, pitch_rate: float, hinge_rate: float) -> np.ndarray:
    """The suite's (theta, phi, theta_dot, phi_dot) from the frame's and the hinge's coordinates."""
    return np.array([pitch + hinge, pitch, pitch_rate + hinge_rate, pitch_rate])


def joint_forces(q_theta: float, q_phi: float) -> tuple[float, float]:
    """Generalised forces (on ``pitch``, on ``wheel_hinge``) whose projection J^T onto (theta, phi) is
    (q_theta, q_phi): q_theta = q_hinge and q_phi = q_pitch - q_hinge."""
    return q_phi + q_theta, q_theta


def project(jac: np.ndarray, mass: np.ndarray, bias: np.ndarray, gravity: np.ndarray,
            passive: np.ndarray | None = None, per_unit_torque: np.ndarray | None = None) -> DynamicsTerms:
    """The engine's joint-space terms projected onto (theta, phi).

    ``mass`` is the joint-space mass matrix, ``bias`` the velocity-dependent bias C_j(q, v) v (no gravity),
    ``gravity`` the gravity force on the left-hand side (``M qdd + C + G = Q``), ``passive`` the friction and
    other passive forces on the left-hand side, ``per_unit_torque`` the generalised force of a unit motor torque.
    """
    return DynamicsTerms(M=jac.T @ mass @ jac, C=jac.T @ bias, G=jac.T @ gravity,
                         D=None if passive is None else jac.T @ passive,
                         B=None if per_unit_torque is None else jac.T @ per_unit_torque)


def constraint_residual(x: float, theta: float, rw: float, *, clamped: bool) -> float:
    """How far an ideal-rolling engine is off its constraint [m]: the axle's distance from ``rw theta`` (rolling),
    or on the clamped rig from x = 0 and theta = 0 (as an arc length)."""
    return max(abs(x), rw * abs(theta)) if clamped else abs(x - rw * theta)
