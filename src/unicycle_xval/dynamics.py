"""The two analytic models of the planar unicycle: ``paper`` and ``lagrange``.

Both are ``M(q) q_ddot + C(q, q_dot) + G(q) + D(q_dot) = Q`` with ``q = (theta, phi)``, ``theta`` the wheel's
absolute angle and ``phi`` the frame pitch from the upward vertical (see the package README for the signs).

``paper``
    Section 3.2 of Caldecott et al. exactly as published. Its frame kinetic energy keeps only the horizontal
    velocity of the frame centre of mass, ``K_f = mf/2 (rw theta_dot + rf cos(phi) phi_dot)^2 + If/2 phi_dot^2``,
    so ``M22 = If + mf rf^2 cos^2(phi)`` and ``C2 = -mf rf^2 phi_dot^2 sin(phi) cos(phi)``.
``lagrange``
    The same assumptions derived consistently: the frame centre of mass also moves vertically with
    ``-rf sin(phi) phi_dot``, which adds ``mf rf^2 sin^2(phi)`` to ``M22`` and cancels ``C2``:
    ``M22 = If + mf rf^2``, ``C2 = 0``. This is what a rigid-body engine simulates.

Generalised forces: ``paper`` actuation ``Q = (0, tau)`` (torque on the frame reacted by the ground, as the paper
writes it); ``motor`` actuation ``Q = (-tau, tau)`` (the hub motor pushes frame and wheel apart). Clamped wheel
(Section 7.1 rig): ``theta = theta_dot = 0`` and only ``phi`` moves, driven by ``tau`` on the frame.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from .params import PlantParams

ModelKind = Literal["paper", "lagrange"]
Actuation = Literal["paper", "motor"]
MODEL_KINDS: tuple[str, ...] = ("paper", "lagrange")
ACTUATIONS: tuple[str, ...] = ("paper", "motor")


class AnalyticModel:
    """Mass matrix, bias, gravity, friction, generalised force, accelerations and energy of one model.

    Each term is available on its own so engines can be compared with it term by term. Arrays are
    ``q = (theta, phi)`` [rad], ``qd = (theta_dot, phi_dot)`` [rad/s], ``state = (theta, phi, theta_dot,
    phi_dot)``; torques in N m.
    """

    def __init__(self, plant: PlantParams, kind: ModelKind = "lagrange") -> None:
        if kind not in MODEL_KINDS:
            raise ValueError(f"model kind: unknown {kind!r} (expected one of: {', '.join(MODEL_KINDS)})")
        self.plant = plant
        self.kind = kind
        p = plant
        self._m11 = p.Iw + p.rw**2 * (p.mf + p.mw)
        self._a = p.mf * p.rw * p.rf  # coupling amplitude, M12 = a cos(phi)
        self._b = p.mf * p.rf**2  # frame point-mass inertia about the axle
        self._grav = p.mf * p.rf * p.g

    # --- terms of M q_ddot + C + G + D = Q -------------------------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), 2x2 [kg m^2]."""
        c = math.cos(q[1])
        m12 = self._a * c
        return np.array([[self._m11, m12], [m12, self._m22(c)]])

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, q_dot): centrifugal terms [N m]."""
        s, c = math.sin(q[1]), math.cos(q[1])
        pd2 = qd[1] ** 2
        c2 = -self._b * pd2 * s * c if self.kind == "paper" else 0.0
        return np.array([-self._a * pd2 * s, c2])

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q) [N m]."""
        return np.array([0.0, -self._grav * math.sin(q[1])])

    def friction(self, qd: np.ndarray) -> np.ndarray:
        """D(q_dot): viscous friction on the absolute rates [N m]."""
        return np.array([self.plant.mu_theta * qd[0], self.plant.mu_phi * qd[1]])

    @staticmethod
    def generalized_force(tau: float, actuation: Actuation) -> np.ndarray:
        """Q for a motor torque ``tau`` [N m] on the frame under the given actuation semantics."""
        if actuation == "paper":
            return np.array([0.0, tau])
        if actuation == "motor":
            return np.array([-tau, tau])
        raise ValueError(f"actuation: unknown {actuation!r} (expected one of: {', '.join(ACTUATIONS)})")

    # --- motion ----------------------------------------------------------------------------------------
    def accelerations(
        self, q: np.ndarray, qd: np.ndarray, tau: float = 0.0, *, actuation: Actuation = "paper",
        clamped: bool = False,
    ) -> np.ndarray:
        """q_ddot [rad/s^2]; for the clamped wheel theta_ddot = 0 and the wheel's equation is the clamp's."""
        th_dd, ph_dd = self._acc(q[1], qd[0], qd[1], tau, actuation == "motor", clamped)
        return np.array([th_dd, ph_dd])

    def derivative(
        self, state: np.ndarray, tau: float = 0.0, *, actuation: Actuation = "paper", clamped: bool = False
    ) -> np.ndarray:
        """d/dt (theta, phi, theta_dot, phi_dot)."""
        th_dd, ph_dd = self._acc(state[1], state[2], state[3], tau, actuation == "motor", clamped)
        return np.array([state[2], state[3], th_dd, ph_dd])

    def _m22(self, c: float) -> float:
        if self.kind == "paper":
            return self.plant.If + self._b * c * c
        return self.plant.If + self._b

    def _acc(
        self, phi: float, td: float, pd: float, tau: float, motor: bool, clamped: bool
    ) -> tuple[float, float]:
        """Scalar core of :meth:`accelerations` (the integrators call this in their inner loop)."""
        s, c = math.sin(phi), math.cos(phi)
        p = self.plant
        m22 = self._m22(c)
        pd2 = pd * pd
        c2 = -self._b * pd2 * s * c if self.kind == "paper" else 0.0
        r2 = tau - c2 + self._grav * s - p.mu_phi * pd
        if clamped:
            return 0.0, r2 / m22
        m12 = self._a * c
        r1 = (-tau if motor else 0.0) + self._a * pd2 * s - p.mu_theta * td
        det = self._m11 * m22 - m12 * m12
        return (m22 * r1 - m12 * r2) / det, (self._m11 * r2 - m12 * r1) / det

    # --- energy ----------------------------------------------------------------------------------------
    def kinetic_energy(self, state: np.ndarray) -> float:
        """The model's own kinetic energy 1/2 q_dot^T M q_dot [J]."""
        qd = np.asarray(state[2:4], dtype=float)
        return 0.5 * float(qd @ self.mass_matrix(state[:2]) @ qd)

    def potential_energy(self, state: np.ndarray) -> float:
        """Gravity potential of the frame relative to the axle height, mf g rf cos(phi) [J]."""
        return self._grav * math.cos(state[1])

    def energy(self, state: np.ndarray) -> float:
        """Total energy [J]: conserved by the model when friction and torque are off."""
        return self.kinetic_energy(state) + self.potential_energy(state)
