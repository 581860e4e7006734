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

Hub (the paper's Section 7.2, off by default): a torque F on the frame, reacted on the wheel like the motor's, so
``Q_hub = (-F, F)``, from the hub's dry friction on the relative rate ``w = theta_dot - phi_dot`` (kinetic
``hub_coulomb_Nm sign(w)``; stuck at w = 0 within ``hub_static``, see :mod:`unicycle_xval.core.stickslip`) and its
cogging ``cogging_Nm sin(cogging_periods (theta - phi))``. On the left-hand side the kinetic friction is part of D
and the cogging part of G, both along ``(1, -1)``.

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


def fastest_rate(plant: PlantParams, kind: ModelKind = "lagrange", smoothing: float | None = None) -> float:
    """A bound on the plant's fastest rate [1/s] over all pitches: what a fixed step must resolve.

    With J the smallest eigenvalue of M(phi) at phi = 0 and 90 deg (where the paper model's M22 is smallest): the
    gravity rate sqrt(mf rf g / J), the friction rate (mu_phi + mu_theta) / J, and the rate at which M changes
    along the motion, (mf rf^2 / J) times the largest pitch rate a fall can reach, sqrt(4 mf g rf / J); with the
    hub's cogging its detent rate sqrt(cogging_periods cogging_Nm / J), and with the smooth hub friction of width
    ``smoothing`` [rad/s] its slope hub_static / (smoothing J). Table 1's is ~61 1/s (the velocity term).
    """
    model = AnalyticModel(plant, kind)
    j = min(float(np.linalg.eigvalsh(model.mass_matrix(np.array([0.0, phi]))).min()) for phi in (0.0, np.pi / 2))
    p = plant
    return float(max(np.sqrt(p.mf * p.rf * p.g / j), (p.mu_phi + p.mu_theta) / j,
                     p.mf * p.rf**2 / j * np.sqrt(4 * p.mf * p.g * p.rf / j),
                     np.sqrt(p.cogging_periods * p.cogging_Nm / j),
                     0.0 if smoothing is None else max(p.hub_static, p.hub_coulomb_Nm) / (smoothing * j)))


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
        self._acc = self._scalar_acc()  # the inner loop's: shadows the method of the same name

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "_acc"}  # a closure does not pickle: remade

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._acc = self._scalar_acc()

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
        """G(q) [N m]: gravity on the frame, and the hub's cogging (zero unless ``cogging_Nm`` is set)."""
        cog = self.cogging(q[0] - q[1])
        return np.array([cog, -self._grav * math.sin(q[1]) - cog])

    def friction(self, qd: np.ndarray) -> np.ndarray:
        """D(q_dot): viscous friction on the absolute rates, and the hub's kinetic dry friction on the relative
        rate (zero at w = 0, where the hub's torque is whatever keeps it stuck) [N m]."""
        hub = self.plant.hub_coulomb_Nm * float(np.sign(qd[0] - qd[1]))
        return np.array([self.plant.mu_theta * qd[0] + hub, self.plant.mu_phi * qd[1] - hub])

    def cogging(self, alpha: float) -> float:
        """The cogging torque on the frame [N m] at hub angle ``alpha = theta - phi`` [rad]."""
        p = self.plant
        return p.cogging_Nm * math.sin(p.cogging_periods * alpha) if p.cogging_Nm else 0.0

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
        """q_ddot [rad/s^2]; for the clamped wheel theta_ddot = 0 and the wheel's equation is the clamp's. The hub's
        kinetic friction and cogging are included (at w = 0 the kinetic friction is zero: the stuck hub's torque
        depends on the mode, which only :mod:`unicycle_xval.core.stickslip` tracks)."""
        if self.plant.hub_friction:
            w = qd[0] - qd[1]
            hub = self.plant.hub_coulomb_Nm * float(np.sign(w)) + self.cogging(q[0] - q[1])
            th_dd, ph_dd = self.hub_acc(q[0], q[1], qd[0], qd[1], tau, actuation == "motor", clamped, hub)
        else:
            th_dd, ph_dd = self._acc(q[1], qd[0], qd[1], tau, actuation == "motor", clamped)
        return np.array([th_dd, ph_dd])

    def derivative(
        self, state: np.ndarray, tau: float = 0.0, *, actuation: Actuation = "paper", clamped: bool = False
    ) -> np.ndarray:
        """d/dt (theta, phi, theta_dot, phi_dot), with the hub as in :meth:`accelerations`."""
        th_dd, ph_dd = self.accelerations(state[:2], state[2:4], tau, actuation=actuation, clamped=clamped)
        return np.array([state[2], state[3], th_dd, ph_dd])

    def _m22(self, c: float) -> float:
        if self.kind == "paper":
            return self.plant.If + self._b * c * c
        return self.plant.If + self._b

    def _acc(
        self, phi: float, td: float, pd: float, tau: float, motor: bool, clamped: bool, sin=math.sin, cos=math.cos
    ) -> tuple[float, float]:
        """Scalar core of :meth:`accelerations` (the integrators call this in their inner loop). ``sin``, ``cos``:
        ``cmath``'s make it complex-safe (the exact derivatives of :mod:`unicycle_xval.analysis.along` take a
        complex step through it). Each instance calls the closure :meth:`_scalar_acc` made for it instead."""
        return self._scalar_acc()(phi, td, pd, tau, motor, clamped, sin, cos)

    def _scalar_acc(self):
        """:meth:`_acc` with the model's constants bound as locals (the same operations in the same order, so the
        same bits; the attribute look-ups and the kind test were a third of its cost)."""
        p = self.plant
        a, b, m11, grav, If, mu_phi, mu_theta = self._a, self._b, self._m11, self._grav, p.If, p.mu_phi, p.mu_theta
        m22_lagrange, paper = If + b, self.kind == "paper"

        def acc(phi, td, pd, tau, motor, clamped, sin=math.sin, cos=math.cos):
            s, c = sin(phi), cos(phi)
            pd2 = pd * pd
            if paper:
                m22, c2 = If + b * c * c, -b * pd2 * s * c
            else:
                m22, c2 = m22_lagrange, 0.0
            r2 = tau - c2 + grav * s - mu_phi * pd
            if clamped:
                return 0.0, r2 / m22
            m12 = a * c
            r1 = (-tau if motor else 0.0) + a * pd2 * s - mu_theta * td
            det = m11 * m22 - m12 * m12
            return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det

        return acc

    def hub_rhs(self, th: float, ph: float, td: float, pd: float, tau: float, motor: bool, clamped: bool
                ) -> tuple[float, float, float, float, float]:
        """The right-hand side without the hub's dry friction, cogging included: (r1, r2, m11, m12, m22) of
        ``M q_ddot = r + (-F, F)`` for a hub friction torque F on the frame (on the clamped rig only r2 and m22
        matter: the wheel is held)."""
        s, c = math.sin(ph), math.cos(ph)
        p = self.plant
        m22 = self._m22(c)
        pd2 = pd * pd
        c2 = -self._b * pd2 * s * c if self.kind == "paper" else 0.0
        cog = self.cogging(th - ph)
        r2 = tau - c2 + self._grav * s - p.mu_phi * pd + cog
        m12 = self._a * c
        r1 = (-tau if motor and not clamped else 0.0) + self._a * pd2 * s - p.mu_theta * td - cog
        return r1, r2, self._m11, m12, m22

    def hub_acc(self, th: float, ph: float, td: float, pd: float, tau: float, motor: bool, clamped: bool,
                hub: float) -> tuple[float, float]:
        """(theta_ddot, phi_ddot) with a hub torque ``hub`` on the frame (reacted on the wheel) over the cogging
        already in :meth:`hub_rhs`; the clamped rig's theta_ddot is 0."""
        r1, r2, m11, m12, m22 = self.hub_rhs(th, ph, td, pd, tau, motor, clamped)
        r1, r2 = r1 - hub, r2 + hub
        if clamped:
            return 0.0, r2 / m22
        det = m11 * m22 - m12 * m12
        return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det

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
