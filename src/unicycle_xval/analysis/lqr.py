"""An LQR controller behind the controller interface (``--controller lqr``).

**LQR** (:func:`lqr_gain`, :class:`LQRController`): the discrete LQR of ``lagrange``'s exact ZOH for the free
wheel under motor actuation, upright (scipy's discrete Riccati solver).

"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import scipy.linalg

from ..core.params import Params
from .linear import reference

# --- LQR -------------------------------------------------------------------------------------------------------

#: Bryson's rule for the default weights: the largest acceptable excursion of each state and of the torque.
LQR_LIMITS = {"x_m": 1.0, "phi_rad": math.radians(5.0), "x_dot_m_s": 1.0, "phi_dot_rad_s": 1.0}


def lqr_weights(params: Params) -> tuple[np.ndarray, np.ndarray]:
    """The default (Q, R): Bryson's rule, Q = diag(1/max^2), R = 1/tau_max^2, with 1 m of wheel travel
    (theta_max = 1 m / rw), 5 deg of pitch, 1 m/s, 1 rad/s, and tau_max = tau_full_scale."""
    rw = params.plant.rw
    lim = np.array([LQR_LIMITS["x_m"] / rw, LQR_LIMITS["phi_rad"], LQR_LIMITS["x_dot_m_s"] / rw,
                    LQR_LIMITS["phi_dot_rad_s"]])
    return np.diag(1.0 / lim**2), np.array([[1.0 / params.controller.tau_full_scale**2]])


def lqr_gain(params: Params, Q: np.ndarray | None = None, R: np.ndarray | float | None = None) -> np.ndarray:
    """The discrete LQR gain K (1 x 4, tau = -K x [N m]) for lagrange's exact ZOH of the free wheel under motor
    actuation, upright, x = (theta, phi, theta_dot, phi_dot); weights default to :func:`lqr_weights`."""
    A, B = reference(params, "free-motor")
    Q0, R0 = lqr_weights(params)
    Q = Q0 if Q is None else np.atleast_2d(np.asarray(Q, dtype=float))
    R = R0 if R is None else np.atleast_2d(np.asarray(R, dtype=float))
    return dlqr(A, B, Q, R)


def dlqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The discrete LQR gain K (1 x n, tau = -K x) of the map (A, B) with weights (Q, R), from scipy's discrete
    Riccati solver (``LinAlgError`` when no stabilising solution exists)."""
    Bm = np.asarray(B, dtype=float).reshape(-1, 1)
    P = scipy.linalg.solve_discrete_are(A, Bm, Q, R)
    return np.linalg.solve(R + Bm.T @ P @ Bm, Bm.T @ P @ A)


class LQRController:
    """State feedback ``tau = -K x`` on x = (theta, phi, theta_dot, phi_dot), saturated like the PD: u = tau /
    k_t clipped at +-u_max [V], tau = k_t u [N m]. The loop must give it the whole state: :meth:`update_state`."""

    #: the loop hands this controller the whole sensed state (``update_state``), not the pitch alone
    needs_state = True

    def __init__(self, params: Params, K: np.ndarray | None = None) -> None:
        self.params = params.controller
        self.K = np.asarray(lqr_gain(params) if K is None else K, dtype=float).reshape(-1)
        if self.K.shape != (4,):
            raise ValueError(f"K: must be 1 x 4 (theta, phi, theta_dot, phi_dot), got shape {np.shape(K)}")

    @staticmethod
    def suits(scenario: Any) -> str | None:
        """Why the default gain cannot run ``scenario`` (None when it can): it is designed for the free wheel
        under motor actuation."""
        if scenario.clamped or scenario.actuation != "motor":
            return "the LQR gain is designed for the free wheel under motor actuation"
        return None

    def reset(self, phi0: float | Sequence[float] | None = None) -> None:
        """Start a run (stateless: nothing to reset; accepts the PD's ``phi0`` or a state for symmetry)."""

    def update_state(self, state: Sequence[float] | np.ndarray) -> tuple[float, float]:
        """One sample: the sensed state in, ``(u [V], tau [N m])`` out."""
        p = self.params
        tau = -float(self.K @ np.asarray(state, dtype=float)[:4])
        u = min(max(tau / p.torque_per_volt, -p.u_max), p.u_max)
        return u, p.torque_per_volt * u

    def update(self, phi: float) -> tuple[float, float]:
        raise TypeError("LQRController needs the whole state: call update_state((theta, phi, theta_dot, phi_dot))")
