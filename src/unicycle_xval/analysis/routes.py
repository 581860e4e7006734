"""Each engine's own derivative route along the trajectories, beside the plant contract's central differences.

**MuJoCo**: ``mujoco.mjd_transitionFD`` (its finite-differenced step, forward or centred) along the reference
trajectory, on the suite's ideal-rolling model with the ``implicitfast`` integrator (``mjd_transitionFD`` refuses
RK4), free wheel under motor actuation (the hub motor is the model's actuator: B is its ctrl column). Away from
equilibrium the step map is not stationary, so the interval's Jacobian is the chain of the steps' along the
engine's own motion from the state with the control held: ``A = A_n ... A_1``, ``B = sum_k A_n ... A_{k+1} B_k``,
each step's taken where the previous one left the model; mapped to the minimal coordinates as at the equilibrium
(:func:`unicycle_xval.analysis.jacobians.mujoco_transition_check`: the rolling Jacobian in, the observation out).
It is compared with the plant contract's central differences of the same model (the same integrator), row by row
as everywhere (:func:`unicycle_xval.analysis.linear.row_errors`), and with the reference's exact derivative (which
differs by implicitfast's own first-order error: 10-25 % on B's angles, as the first-order engines'), with the
cost of one interval's Jacobian by each route.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..core.loop import simulate
from ..core.params import Params
from ..core.scenarios import SCENARIOS
from ..core.simulators import make_plant
from .along import _torque, exact_jacobian, states
from .jacobians import finite_difference_at, minimal_coordinates, perturbation
from .linear import CASES, row_errors, smooth

#: mjd_transitionFD's perturbation away from equilibrium (as at the upright one: well under solimp's 1 mm width)
TRANSITION_EPS = 1e-6
#: the scenarios of the route: the free wheel under motor actuation (the hub motor is MuJoCo's actuator)
SCENARIOS_MOTOR = ("fig8-closed-loop-motor",)


def _setup(scenario: str, params: Params):
    """(the viscous parameters, the free-motor case, the reference trajectory) of a route on ``scenario``, which
    must be the free wheel under motor actuation (the hub motor is the engines' actuator)."""
    sc = SCENARIOS[scenario]
    if sc.clamped or sc.actuation != "motor":
        raise ValueError(f"{scenario}: the engines' routes need the free wheel under motor actuation")
    params = smooth(params)
    with make_plant("lagrange", params) as ref_plant:
        return params, CASES["free-motor"], simulate(ref_plant, sc, params)


def mujoco_transition_along(simulator: str, params: Params, *, scenario: str = "fig8-closed-loop-motor",
                            count: int = 6, centred: bool = True, eps: float = TRANSITION_EPS) -> dict[str, Any]:
    """mjd_transitionFD's interval Jacobians at ``count`` states along ``scenario``'s reference trajectory against
    the plant contract's central differences of the same model; the largest row errors and each route's cost."""
    import mujoco

    params, case, ref = _setup(scenario, params)
    delta = perturbation(simulator)
    worst_a, worst_b = np.zeros(case.n), np.zeros(2)
    exact_a, exact_b = np.zeros(case.n), np.zeros(2)
    t_contract = t_engine = 0.0
    with make_plant(simulator, params, integrator="implicitfast") as plant:
        m, d = plant.model, plant.data
        dof = [int(m.joint(j).dofadr[0]) for j in ("slide_x", "pitch", "wheel_hinge")]
        nv, n, act = m.nv, plant.substeps, int(m.actuator("hub_motor").id)
        J, P = minimal_coordinates(nv, dof, float(plant.rw))
        size = 2 * nv + m.na
        for k in states(ref, count):
            x, tau = np.array(ref.state[k]), _torque(float(ref.tau[k]), params)
            t0 = time.perf_counter()
            A_fd, B_fd = finite_difference_at(plant, case, x, tau, delta, params)
            t1 = time.perf_counter()
            plant.reset(list(x), clamped=False, actuation="motor")
            d.ctrl[act] = tau
            A_int, B_int = np.eye(size), np.zeros(size)
            for _ in range(n):
                As, Bs = np.zeros((size, size)), np.zeros((size, m.nu))
                mujoco.mjd_transitionFD(m, d, eps, centred, As, Bs, None, None)
                A_int, B_int = As @ A_int, As @ B_int + Bs[:, act]
                mujoco.mj_step(m, d)
            t2 = time.perf_counter()
            t_contract, t_engine = t_contract + (t1 - t0), t_engine + (t2 - t1)
            A_min, B_min = P @ A_int @ J, P @ B_int
            a_err, b_err = row_errors(A_min, B_min, A_fd, B_fd, case, params)
            worst_a, worst_b = np.maximum(worst_a, a_err), np.maximum(worst_b, b_err)
            a_ex, b_ex = row_errors(A_min, B_min, *exact_jacobian(params, case, x, tau), case, params)
            exact_a, exact_b = np.maximum(exact_a, a_ex), np.maximum(exact_b, b_ex)
    runs = max(1, len(states(ref, count)))
    return {"simulator": simulator, "route": f"mjd_transitionFD ({'centred' if centred else 'forward'}, eps {eps:g})",
            "scenario": scenario, "states": count, "integrator": "implicitfast",
            "A_rel_err": float(worst_a.max()), "B_rel_err": float(worst_b.max()),
            "A_row_err": worst_a.tolist(), "B_block_err": worst_b.tolist(),
            "A_rel_err_exact": float(exact_a.max()), "B_rel_err_exact": float(exact_b.max()),
            "contract_s_per_jacobian": t_contract / runs, "engine_s_per_jacobian": t_engine / runs}




# --- Pinocchio ---------------------------------------------------------------------------------------------------


def _analytic_partials(params: Params, x: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """d(theta_ddot, phi_ddot)/d(theta, phi, theta_dot, phi_dot) and d/dtau of the lagrange model, motor actuation,
    free wheel, no viscous friction (Pinocchio has none): a complex step through the model's ``_acc``."""
    import cmath

    from ..core.dynamics import AnalyticModel

    model = AnalyticModel(params.replace(plant={"mu_phi": 0.0, "mu_theta": 0.0}).plant, "lagrange")

    def acc(phi, td, pd, t):
        return np.array(model._acc(phi, td, pd, t, True, False, sin=cmath.sin, cos=cmath.cos))

    h = 1e-30
    dx = np.zeros((2, 4))
    for j in (1, 2, 3):  # theta is cyclic: its column is 0
        args = [complex(x[1]), complex(x[2]), complex(x[3])]
        args[j - 1] += 1j * h
        dx[:, j] = np.imag(acc(*args, complex(tau))) / h
    du = np.imag(acc(complex(x[1]), complex(x[2]), complex(x[3]), tau + 1j * h)) / h
    return dx, du


def pinocchio_along(params: Params, *, scenario: str = "fig8-closed-loop-motor", count: int = 6) -> dict[str, Any]:
    """Pinocchio's analytic derivatives of the URDF's dynamics (``computeRNEADerivatives``, continuous time) along
    ``scenario``'s reference trajectory, projected onto (theta, phi) through the rolling Jacobian (constant: x =
    rw theta), against the analytic model's own partial derivatives (a complex step through its accelerations),
    friction left out (Pinocchio models none).

    With ``tau_j = RNEA(q, v, a)`` of the tree and ``J`` the rolling Jacobian, the rolling dynamics are
    ``J^T RNEA(J q, J v, J qdd) = Q tau``, so ``dqdd/dq = -M^-1 J^T (dtau_j/dq) J``, ``dqdd/dv = -M^-1 J^T
    (dtau_j/dv) J`` and ``dqdd/dtau = M^-1 Q`` with ``M = J^T M_j J`` (ABA's derivatives are the tree's, which
    has no rolling: the projection needs the inverse dynamics')."""
    import os
    import tempfile

    import pinocchio as pin

    from ..engines import planar
    from ..engines.pinocchio_terms import load
    from ..engines.urdf import urdf_text

    params, _, ref = _setup(scenario, params.replace(plant={"mu_phi": 0.0, "mu_theta": 0.0}))
    fd, file = tempfile.mkstemp(prefix="unicycle-", suffix=".urdf")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(urdf_text(params.plant))
        model, data, order = load(file)
        model.gravity.linear = np.array([0.0, 0.0, -float(params.plant.g)])
        J = np.zeros((model.nv, 2))
        J[order] = planar.rolling_jacobian(params.plant.rw)
        Q = np.array([-1.0, 1.0])  # motor actuation
        worst, scale = 0.0, 0.0
        t_pin = t_ref = 0.0
        picked = states(ref, count)
        for k in picked:
            x, tau = np.array(ref.state[k]), float(ref.tau[k])
            t0 = time.perf_counter()
            q = pin.integrate(model, pin.neutral(model), J @ x[:2])
            v = J @ x[2:]
            upper = pin.crba(model, data, q)
            M = J.T @ (np.triu(upper) + np.triu(upper, 1).T) @ J
            bias = J.T @ pin.nonLinearEffects(model, data, q, v)
            qdd = np.linalg.solve(M, Q * tau - bias)
            pin.computeRNEADerivatives(model, data, q, v, J @ qdd)
            Minv = np.linalg.inv(M)
            dq = -Minv @ J.T @ data.dtau_dq @ J
            dv = -Minv @ J.T @ data.dtau_dv @ J
            pin_x, pin_u = np.hstack([dq, dv]), Minv @ Q
            t1 = time.perf_counter()
            ref_x, ref_u = _analytic_partials(params, x, tau)
            t2 = time.perf_counter()
            t_pin, t_ref = t_pin + (t1 - t0), t_ref + (t2 - t1)
            size = max(float(np.max(np.abs(ref_x))), float(np.max(np.abs(ref_u))))
            worst = max(worst, float(np.max(np.abs(pin_x - ref_x))) / size,
                        float(np.max(np.abs(pin_u - ref_u))) / float(np.max(np.abs(ref_u))))
            scale = max(scale, size)
    finally:
        os.unlink(file)
    runs = max(1, len(picked))
    return {"route": "Pinocchio computeRNEADerivatives (continuous time), projected on the rolling constraint",
            "scenario": scenario, "states": count, "rel_err": worst,
            "engine_s_per_jacobian": t_pin / runs, "reference_s_per_jacobian": t_ref / runs}


# --- Drake -------------------------------------------------------------------------------------------------------


def drake_autodiff_along(simulator: str, params: Params, *, scenario: str = "fig8-closed-loop-motor",
                         count: int = 6) -> dict[str, Any]:
    """Drake's own route: the adapter's MultibodyPlant converted with ``ToAutoDiffXd``, the interval's discrete
    steps (SAP, the coupler constraint active) taken on AutoDiffXd state and torque seeded with the minimal
    coordinates' identity (slide_x = rw theta, pitch = phi, wheel = theta): the derivative of the very step the
    plant contract runs, exact to round-off, at ``count`` states along ``scenario``'s reference trajectory, against
    the plant contract's central differences and the reference's exact derivative. Where Drake refuses (the contact
    variant's plant alone has no SceneGraph to answer its geometry query), the result carries Drake's own message
    under ``"refused"``."""
    from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff

    params, case, ref = _setup(scenario, params)
    delta = perturbation(simulator)
    worst_a, worst_b = np.zeros(case.n), np.zeros(2)
    exact_a, exact_b = np.zeros(case.n), np.zeros(2)
    t_contract = t_engine = 0.0
    picked = states(ref, count)
    with make_plant(simulator, params) as plant:
        iq, iv, rw, nv = plant._iq, plant._iv, plant.rw, plant.nv
        ad = plant.plant.ToAutoDiffXd()
        ctx = ad.CreateDefaultContext()
        if plant.coupler is not None:
            ad.SetConstraintActiveStatus(ctx, plant.coupler, True)
        zero = AutoDiffXd(0.0)
        ad.get_actuation_input_port().FixValue(ctx, np.array([zero] * ad.num_actuated_dofs(), dtype=object))
        for k in picked:
            x, tau = np.array(ref.state[k]), _torque(float(ref.tau[k]), params)
            t0 = time.perf_counter()
            A_fd, B_fd = finite_difference_at(plant, case, x, tau, delta, params)
            t1 = time.perf_counter()
            z = InitializeAutoDiff(np.r_[x, tau]).reshape(-1)
            q, v, Q = (np.array([zero] * nv, dtype=object) for _ in range(3))
            q[iq["slide_x"]], q[iq["pitch"]], q[iq["wheel_absolute"]] = rw * z[0], z[1], z[0]
            v[iv["slide_x"]], v[iv["pitch"]], v[iv["wheel_absolute"]] = rw * z[2], z[3], z[2]
            Q[iv["pitch"]], Q[iv["wheel_absolute"]] = z[4], -z[4]  # the hub motor: frame and wheel pushed apart
            try:
                ad.SetPositions(ctx, q)
                ad.SetVelocities(ctx, v)
                ad.get_applied_generalized_force_input_port().FixValue(ctx, Q)
                for _ in range(plant.substeps):
                    ctx.SetDiscreteState(ad.EvalUniquePeriodicDiscreteUpdate(ctx).value())
            except RuntimeError as exc:  # Drake's own refusal, verbatim
                return {"simulator": simulator, "route": "Drake AutoDiffXd (ToAutoDiffXd)",
                        "refused": " ".join(str(exc).split())}
            qf, vf = ad.GetPositions(ctx), ad.GetVelocities(ctx)
            G = ExtractGradient(np.array([qf[iq["wheel_absolute"]], qf[iq["pitch"]], vf[iv["wheel_absolute"]],
                                          vf[iv["pitch"]]]))
            t2 = time.perf_counter()
            t_contract, t_engine = t_contract + (t1 - t0), t_engine + (t2 - t1)
            A_ad, B_ad = G[:, :4], G[:, 4]
            a_err, b_err = row_errors(A_ad, B_ad, A_fd, B_fd, case, params)
            worst_a, worst_b = np.maximum(worst_a, a_err), np.maximum(worst_b, b_err)
            a_ex, b_ex = row_errors(A_ad, B_ad, *exact_jacobian(params, case, x, tau), case, params)
            exact_a, exact_b = np.maximum(exact_a, a_ex), np.maximum(exact_b, b_ex)
    runs = max(1, len(picked))
    return {"simulator": simulator, "route": "Drake AutoDiffXd (ToAutoDiffXd, SAP steps on AutoDiffXd)",
            "scenario": scenario, "states": count, "A_rel_err": float(worst_a.max()),
            "B_rel_err": float(worst_b.max()), "A_rel_err_exact": float(exact_a.max()),
            "B_rel_err_exact": float(exact_b.max()), "contract_s_per_jacobian": t_contract / runs,
            "engine_s_per_jacobian": t_engine / runs}


__all__ = ["drake_autodiff_along", "mujoco_transition_along", "pinocchio_along"]
