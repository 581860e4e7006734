"""The analytic models linearised: the continuous-time (A_c, B_c) at an equilibrium at rest, its exact
zero-order-hold discretisation over one control interval (the reference every engine's map is compared with),
the three cases (wheel free under either actuation, clamped) and the dimensionless scales the errors are
measured in.
"""

from __future__ import annotations

import dataclasses

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import scipy.linalg

from ..core.dynamics import Actuation, AnalyticModel
from ..core.params import Params

# --- cases -----------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One linearisation case: the wheel free or clamped, the actuation semantics."""

    name: str
    clamped: bool
    actuation: Actuation

    @property
    def states(self) -> tuple[str, ...]:
        return ("phi", "phi_dot") if self.clamped else ("theta", "phi", "theta_dot", "phi_dot")

    @property
    def n(self) -> int:
        return len(self.states)

    @property
    def phi_index(self) -> int:
        return self.states.index("phi")

    @property
    def rate_mask(self) -> np.ndarray:
        """True for the rates, False for the angles."""
        return np.array([s.endswith("_dot") for s in self.states])


CASES: dict[str, Case] = {c.name: c for c in (Case("free-paper", False, "paper"), Case("free-motor", False, "motor"),
                                               Case("clamped", True, "paper"))}
#: equilibrium name -> phi [rad]
EQUILIBRIA: dict[str, float] = {"upright": 0.0, "hanging": math.pi}


def case_key(case: str, equilibrium: str) -> str:
    """``"free-paper"`` (upright) or ``"free-paper/hanging"``."""
    return case if equilibrium == "upright" else f"{case}/{equilibrium}"


def split_key(key: str) -> tuple[str, str]:
    """The inverse of :func:`case_key`."""
    case, _, eq = key.partition("/")
    return case, eq or "upright"


def time_scale(params: Params) -> float:
    """omega0 = sqrt(mf rf g / (If + mf rf^2)) [1/s]: the frame's gravity rate, the unit of the rates here."""
    p = params.plant
    return math.sqrt(max(p.mf * p.rf * p.g, 1e-300) / (p.If + p.mf * p.rf**2))


def torque_scale(params: Params) -> float:
    """mf rf g [N m]: the torque that holds a 1 rad tilt (linearised); the unit of the input here."""
    p = params.plant
    return max(p.mf * p.rf * p.g, 1e-12)


def _scales(case: Case, params: Params) -> np.ndarray:
    """The size of one dimensionless unit of each state: 1 rad for an angle, omega0 rad/s for a rate."""
    return np.where(case.rate_mask, time_scale(params), 1.0)


# --- the analytic reference ------------------------------------------------------------------------------------


def continuous(params: Params, case: str | Case, phi0: float = 0.0, *, kind: str = "lagrange"
               ) -> tuple[np.ndarray, np.ndarray]:
    """(A_c, B_c) of the analytic model ``kind`` at rest at pitch ``phi0`` [rad], held there by the torque
    ``tau* = -mf rf g sin(phi0)`` (none at phi0 = 0 or pi).

    At an equilibrium at rest ``q_ddot = 0``, so ``dM/dphi q_ddot`` drops out, and the centrifugal terms are quadratic
    in the rates: ``A_c = [[0, I], [-M^-1 K, -M^-1 D]]``, ``B_c = [0; M^-1 b]`` with M the mass matrix, D the viscous
    friction, K = dG/dq (G = (0, -mf rf g sin phi)) and b the generalised force per unit torque. Clamped: the pitch
    row alone, ``M[phi,phi] phi_ddot + G + mu_phi phi_dot = tau``. Motor actuation with the wheel free has no
    equilibrium away from 0 and pi (the wheel takes -tau*): ValueError.
    """
    case = CASES[case] if isinstance(case, str) else case
    model = AnalyticModel(params.plant, kind)  # type: ignore[arg-type]
    p = params.plant
    q0 = np.array([0.0, phi0])
    if not case.clamped and case.actuation == "motor" and abs(math.sin(phi0)) > 1e-12:
        raise ValueError(f"phi0: {phi0!r} rad is no equilibrium of the free wheel under motor actuation")
    M = model.mass_matrix(q0)
    D = np.column_stack([model.friction(e) for e in np.eye(2)])
    K = np.array([[0.0, 0.0], [0.0, -p.mf * p.rf * p.g * math.cos(phi0)]])
    b = model.generalized_force(1.0, case.actuation)
    if case.clamped:
        m22 = M[1, 1]
        return (np.array([[0.0, 1.0], [-K[1, 1] / m22, -D[1, 1] / m22]]), np.array([0.0, 1.0 / m22]))
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ D]])
    return A, np.concatenate([np.zeros(2), Minv @ b])


def zoh(A_c: np.ndarray, B_c: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact zero-order-hold discretisation over ``h`` [s]: the blocks of ``expm([[A_c, B_c], [0, 0]] h)``."""
    n = A_c.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n], aug[:n, n] = A_c, B_c
    e = scipy.linalg.expm(aug * h)
    return e[:n, :n], e[:n, n]


def reference(params: Params, case: str | Case, equilibrium: str = "upright", *, kind: str = "lagrange"
              ) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the analytic model's exact ZOH discretisation at the equilibrium, over one control interval."""
    return zoh(*continuous(params, case, EQUILIBRIA[equilibrium], kind=kind), params.controller.dt)


def paper_vs_lagrange(params: Params, phis_deg: Sequence[float] = (0.0, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0)
                      ) -> list[dict[str, float]]:
    """How the two models' linearisations differ at trimmed equilibria phi* (free wheel, paper actuation, held by
    tau*): the largest relative difference of the dynamic rows of A_c and of B_c, and its ratio to sin^2 phi*
    (constant when the difference grows as sin^2, zero at phi* = 0)."""
    out = []
    for deg in phis_deg:
        phi = math.radians(deg)
        A_l, B_l = continuous(params, "free-paper", phi, kind="lagrange")
        A_p, B_p = continuous(params, "free-paper", phi, kind="paper")
        rows = slice(2, 4)
        diff = max(float(np.max(np.abs(A_p[rows] - A_l[rows])) / np.max(np.abs(A_l[rows]))),
                   float(np.max(np.abs(B_p - B_l)) / np.max(np.abs(B_l))))
        s2 = math.sin(phi) ** 2
        out.append({"phi_deg": float(deg), "rel_diff": diff, "over_sin2": diff / s2 if s2 > 0 else None})
    return out


def powers(A: np.ndarray, B: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The k-interval map of (A, B) with the torque held throughout: (A^k, (I + A + ... + A^(k-1)) B)."""
    Bk, P = np.zeros_like(B), np.eye(A.shape[0])
    for _ in range(k):
        Bk = Bk + P @ B
        P = P @ A
    return P, Bk


def relative_rows(dA: np.ndarray, dB: np.ndarray, A_ref: np.ndarray, B_ref: np.ndarray, case: Case,
                  params: Params) -> tuple[np.ndarray, np.ndarray]:
    """A difference (dA, dB) relative to the reference map (A_ref, B_ref), as the errors are measured: each row of
    dA in the dimensionless coordinates (rates in units of omega0) against that row of ``A_ref - I`` (2-norms), and
    dB's angles and its rates (each block in its own unit) against B_ref's: (one value per row, (angles, rates))."""
    s = _scales(case, params)
    S, Si = np.diag(1.0 / s), np.diag(s)  # x~ = S x
    inc = S @ (A_ref - np.eye(case.n)) @ Si
    a = np.linalg.norm(S @ dA @ Si, axis=1) / np.maximum(np.linalg.norm(inc, axis=1), 1e-300)
    rates = case.rate_mask
    b = np.array([np.linalg.norm(dB[m]) / max(float(np.linalg.norm(B_ref[m])), 1e-300) for m in (~rates, rates)])
    return a, b


def row_errors(A: np.ndarray, B: np.ndarray, A_ref: np.ndarray, B_ref: np.ndarray, case: str | Case,
               params: Params) -> tuple[np.ndarray, np.ndarray]:
    """The relative error of each row of A and of B's angle and rate blocks (:func:`relative_rows`)."""
    case = CASES[case] if isinstance(case, str) else case
    return relative_rows(A - A_ref, B - B_ref, A_ref, B_ref, case, params)


def smooth(params: Params) -> Params:
    """``params`` without the hub's dry friction and cogging (non-smooth at rest, or dependent on the wheel's
    angle): the viscous plant, which is what a linearisation describes."""
    plant = params.plant
    changes: dict[str, Any] = {k: 0.0 for k in ("hub_coulomb_Nm", "cogging_Nm") if getattr(plant, k, 0.0)}
    if getattr(plant, "hub_static_Nm", None) is not None:
        changes["hub_static_Nm"] = None
    return dataclasses.replace(params, plant=dataclasses.replace(plant, **changes)) if changes else params


def damping_ratio(A_c: np.ndarray) -> tuple[float, float]:
    """(damping ratio, natural frequency [rad/s]) of the oscillatory mode of the continuous-time ``A_c`` with the
    slowest decay; an ``A_c`` with no oscillatory mode is overdamped: (1.0, the slowest nonzero real rate). A zero
    eigenvalue (the free wheel's cyclic angle) is no mode."""
    ev = np.linalg.eigvals(A_c)
    osc = [e for e in ev if e.imag > 1e-9]
    if not osc:
        real = [abs(e.real) for e in ev if abs(e) > 1e-9]
        return 1.0, float(min(real)) if real else 0.0
    e = max(osc, key=lambda z: z.real)  # slowest decay
    return float(-e.real / abs(e)), float(abs(e))
