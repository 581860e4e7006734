"""Each simulator's one-interval map differentiated along the reference trajectory, against the reference's
**exact** derivative of its own discrete map, with bars derived in the run.

**The states.** On a scenario of the ideal plant (one that leaves the parameters as they are: no hub friction, no
sensor), :data:`STATES` states spread evenly over the reference trajectory (a subset of the per-step parity's
200, :func:`unicycle_xval.judge.diagnose.samples`), each with the torque the reference held there (moved inward
where the torque probe would pass the motor's full-scale torque: :func:`_torque`): away from equilibrium, where
MPC, iLQR and gradient-based identification use the derivatives.

**The exact reference.** ``lagrange``'s map is classic RK4 at its own sub-steps (:func:`unicycle_xval.engines.
analytic.rk4_interval`); its Jacobians ``A_k = dF/dx`` and ``B_k = dF/dtau`` are taken by a **complex step**
through that very map (the model's ``_acc`` with ``cmath``'s sine and cosine): ``Im F(x + i e e_j) / e`` has no
subtraction, so it is the derivative of the discrete map to round-off (~1e-16 relative), not a finite difference
of it. The plant is the viscous one, as at the equilibria (:func:`unicycle_xval.analysis.linear.smooth`: the hub's
dry friction and cogging left out), whose map is analytic.

**The engines' Jacobians** are the plant contract's central differences at each state
(:func:`unicycle_xval.analysis.jacobians.finite_difference_at`, the perturbation the equilibrium linearisation
uses), compared row by row as there (:func:`unicycle_xval.analysis.linear.row_errors`: each row of A against that
row's own change over the interval, B's angle and rate blocks). **Bars**, as the equilibrium's
(:func:`unicycle_xval.analysis.jacobians.bars`), per state: ``e_step`` from the engine's error-estimate twin
(Richardson at the registry's order), ``e_fd`` the difference at ``2 delta``, and ``e_reset``, what a reset adds
at that state: the 4-interval map's Jacobian against the chain rule's product of the one-interval Jacobians along
the engine's own 4 intervals from the state (at an equilibrium the product is the power the equilibrium
linearisation uses; a soft contact reset at a moving, loaded state starts its tyre afresh, which this measures);
``bar = min(3 (e_step + e_fd + e_reset) + 1e-9, 1)``. A simulator **agrees** on a scenario when every row is within
its bar at every state; the result gives each row's worst error over its bar and where it peaks. Every simulator
is expected to agree but a contact ablation on the free wheel (as at the equilibria:
:func:`unicycle_xval.analysis.jacobians.expected_verdict`) and the published model, whose sin^2(phi) difference,
invisible at the equilibria, is flagged all along the trajectory (measured: 4e7 to 9e8 times the bar).
"""

from __future__ import annotations

import cmath
import functools
import time
from typing import Any, Mapping, Sequence

import numpy as np

from ..core.dynamics import AnalyticModel
from ..core.loop import simulate
from ..core.params import Params
from ..core.scenarios import SCENARIOS, Scenario
from ..core.simulators import get_simulator, make_plant
from ..engines.analytic import rk4_interval
from ..judge import diagnose
from .jacobians import (CEILING, FACTOR, FLOOR, RESET_INTERVALS, TORQUE_DELTA, expected_verdict, finite_difference_at,
                        one_interval, perturbation)
from .linear import CASES, Case, relative_rows, row_errors, smooth, torque_scale

#: states per scenario, spread evenly over the reference trajectory (the first included, the last excluded: it
#: has no next interval)
STATES = 12
#: the complex step [in each state's own unit]: any size below ~1e-8 gives the same derivative to round-off
COMPLEX_STEP = 1e-30


def scenarios() -> list[str]:
    """The ideal-plant scenarios: those that leave the parameters as they are."""
    return [name for name, sc in SCENARIOS.items() if not sc.variant]


def case_of(scenario: Scenario) -> Case:
    return CASES["clamped" if scenario.clamped else f"free-{scenario.actuation}"]


def _full(case: Case, x) -> list:
    return [0.0, x[0], 0.0, x[1]] if case.clamped else list(x)


def _mine(case: Case, y) -> np.ndarray:
    return np.array([y[1], y[3]]) if case.clamped else np.array(y)


#: the terms of ``M q_ddot + C + G + D = Q`` a difference along the trajectory is put down to (the trajectory
#: diagnosis's names; lagrange's C[phi] and G[theta] are zero), each relative to the torque's Q: scaling every
#: term and Q alike leaves the motion as it is, so Q is the unit and not a term of the fit
TERMS = ("M[theta,theta]", "M[theta,phi]", "M[phi,phi]", "C[theta]", "G[phi]", "D[theta]", "D[phi]")
#: the relative change of a term whose effect on the map is the attribution's unit
TERM_STEP = 1e-4
#: the share of an engine's difference (rows over their bars, squared) a change of scale of the terms must explain
EXPLAINED = 0.998


def scaled_acc(model: AnalyticModel, scale: Mapping[str, float]):
    """lagrange's ``_acc`` (complex-safe) with each term of :data:`TERMS` multiplied by ``scale[term]`` (1 when
    absent): a term's value and its partial derivatives together (``tests/test_along.py``: with no scale it is
    ``_acc`` to round-off)."""
    p, f = model.plant, (lambda term: scale.get(term, 1.0))

    def acc(phi, td, pd, tau, motor, clamped):
        s, c = cmath.sin(phi), cmath.cos(phi)
        m22 = model._m22(c) * f("M[phi,phi]")
        r2 = f("Q") * tau + f("G[phi]") * model._grav * s - f("D[phi]") * p.mu_phi * pd
        if clamped:
            return 0.0, r2 / m22
        m11, m12 = model._m11 * f("M[theta,theta]"), model._a * c * f("M[theta,phi]")
        r1 = (-f("Q") * tau if motor else 0.0) + f("C[theta]") * model._a * pd * pd * s - f("D[theta]") * p.mu_theta * td
        det = m11 * m22 - m12 * m12
        return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det
    return acc


@functools.lru_cache(maxsize=32)
def _rk4_steps(params: Params) -> tuple[float, int]:
    """(sub-step [s], sub-steps per interval) of lagrange's map under ``params`` (the plant's own choice)."""
    with make_plant("lagrange", params) as plant:
        return plant.params.controller.dt / plant.substeps, plant.substeps


def exact_jacobian(params: Params, case: Case, x: np.ndarray, tau: float, *,
                   scale: Mapping[str, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of lagrange's one-interval RK4 map at state ``x`` (the case's coordinates) and torque ``tau``, by a
    complex step through the map itself (``scale``: with the terms scaled, :func:`scaled_acc`)."""
    h, n = _rk4_steps(params)
    model = AnalyticModel(params.plant, "lagrange")

    if scale:
        acc = scaled_acc(model, scale)
    else:
        def acc(phi, td, pd, t, motor, clamped):
            return model._acc(phi, td, pd, t, motor, clamped, sin=cmath.sin, cos=cmath.cos)

    motor = case.actuation == "motor" and not case.clamped

    def F(xc, tc) -> np.ndarray:
        return _mine(case, rk4_interval(acc, _full(case, xc), tc, h, n, motor, case.clamped))

    A = np.zeros((case.n, case.n))
    for j in range(case.n):
        xc = np.array(x, dtype=complex)
        xc[j] += 1j * COMPLEX_STEP
        A[:, j] = np.imag(F(xc, complex(tau))) / COMPLEX_STEP
    B = np.imag(F(np.array(x, dtype=complex), tau + 1j * COMPLEX_STEP)) / COMPLEX_STEP
    return A, B


def states(ref, count: int = STATES) -> np.ndarray:
    """``count`` of the per-step parity's sample indices, evenly spread (the last sample excluded)."""
    idx = diagnose.samples(ref)
    idx = idx[idx < len(ref) - 1]
    pick = np.unique(np.linspace(0, len(idx) - 1, min(count, len(idx))).round().astype(int))
    return idx[pick]


def _expected(name: str, case: Case) -> tuple[str, str]:
    """(verdict, why) expected along the trajectory: the equilibria's, but for the published model, whose
    difference vanishes only at phi = 0 and pi."""
    spec = get_simulator(name)
    if "analytic" in spec.tags and "consistent" not in spec.tags:
        return "flagged", ("the published model: M[phi,phi] lacks mf rf^2 sin^2(phi) and C[phi] has an extra term, "
                           "so its Jacobians differ wherever phi is not 0 or pi")
    return expected_verdict(name, case.name)


def _torque(tau: float, params: Params) -> float:
    """The linearisation point's torque: the reference's, moved inward where the 2x torque probe would reach past
    the motor's full-scale torque (an engine's actuator clamps there: MuJoCo's ctrlrange), so that every probe is
    a torque the engines apply as asked. (The map is affine in the torque to ~1e-6: the point hardly moves it.)"""
    limit = params.controller.tau_full_scale - 2 * TORQUE_DELTA * torque_scale(params)
    return float(np.clip(tau, -limit, limit)) if limit > 0 else 0.0


def _reset_part(plant, case: Case, x: np.ndarray, tau: float, delta: float, params: Params,
                A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """e_reset at state ``x``: the k-interval map's Jacobian against the chain of the one-interval ones along the
    engine's own k intervals from ``x`` (torque held), each relative to the chain. (A, B): the first link."""
    Ak, Bk = finite_difference_at(plant, case, x, tau, delta, params, intervals=RESET_INTERVALS)
    Ac, Bc, xi = A, B, x
    for _ in range(RESET_INTERVALS - 1):
        xi = one_interval(plant, case, xi, tau)
        Ai, Bi = finite_difference_at(plant, case, xi, tau, delta, params)
        Ac, Bc = Ai @ Ac, Ai @ Bc + Bi
    return relative_rows(Ak - Ac, Bk - Bc, Ac, Bc, case, params)


def along_simulator(name: str, scenario: str | Scenario, params: Params, *, sim_params: Params | None = None,
                    count: int = STATES, options: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """One simulator on one ideal-plant scenario: each state's row errors and bars, each row's worst error over
    its bar and where, and the verdict. ``sim_params`` build the simulator (default ``params``: the reference's),
    e.g. a deliberately heavier frame."""
    sc = SCENARIOS[scenario] if isinstance(scenario, str) else scenario
    if sc.variant:
        raise ValueError(f"scenario {sc.name!r} changes the plant: the along-trajectory Jacobians are of the ideal "
                         f"plant's scenarios ({', '.join(scenarios())})")
    sim_params = smooth(params if sim_params is None else sim_params)
    params = smooth(params)  # the viscous plant, as the equilibria's: the hub's dry friction has no derivative
    case = case_of(sc)
    with make_plant("lagrange", params) as ref_plant:
        ref = simulate(ref_plant, sc, params)
    idx = states(ref, count)
    spec = get_simulator(name)
    delta = perturbation(name)
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    with make_plant(name, sim_params, **dict(options or {})) as plant:
        est = plant.estimate_options()
        fd, reset = {}, {}
        for k in idx:
            x = _mine(case, ref.state[k])
            tau = _torque(float(ref.tau[k]), params)
            fd[k] = (finite_difference_at(plant, case, x, tau, delta, params),
                     finite_difference_at(plant, case, x, tau, 2 * delta, params, torque_delta=2 * TORQUE_DELTA))
            reset[k] = _reset_part(plant, case, x, tau, delta, params, *fd[k][0])
    coarse: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    ratio = None
    if est is not None and spec.order is not None:
        opts, ratio = est
        with make_plant(name, sim_params, **{**dict(options or {}), **opts}) as twin:
            for k in idx:
                coarse[k] = finite_difference_at(twin, case, _mine(case, ref.state[k]),
                                                 _torque(float(ref.tau[k]), params), delta, params)
    seconds = time.perf_counter() - t0
    worst_a, worst_b = np.zeros(case.n), np.zeros(2)
    at_a, at_b = np.zeros(case.n), np.zeros(2)
    kept: list[tuple] = []
    for k in idx:
        x, tau = _mine(case, ref.state[k]), _torque(float(ref.tau[k]), params)
        A_ref, B_ref = exact_jacobian(params, case, x, tau)
        (A, B), (A2, B2) = fd[k]
        a_err, b_err = row_errors(A, B, A_ref, B_ref, case, params)
        parts = [relative_rows(A - A2, B - B2, A_ref, B_ref, case, params), reset[k]]
        if k in coarse:
            Ar, Br = coarse[k]
            a, b = relative_rows(A - Ar, B - Br, A_ref, B_ref, case, params)
            scale = 1.0 / abs(ratio**spec.order - 1.0)
            parts.append((a * scale, b * scale))
        a_bar = np.minimum(FACTOR * sum(p[0] for p in parts) + FLOOR, CEILING)
        b_bar = np.minimum(FACTOR * sum(p[1] for p in parts) + FLOOR, CEILING)
        t = float(ref.t[k])
        kept.append((x, tau, A - A_ref, B - B_ref, A_ref, B_ref, a_bar, b_bar))
        rows.append({"t_s": t, "tau_Nm": tau, "A_row_err": a_err.tolist(), "B_block_err": b_err.tolist(),
                     "A_bar": a_bar.tolist(), "B_bar": b_bar.tolist()})
        for worst, at, err, bar in ((worst_a, at_a, a_err, a_bar), (worst_b, at_b, b_err, b_bar)):
            over = err / bar
            better = over > worst
            worst[better], at[better] = over[better], t
    agree = bool(np.all(worst_a <= 1.0) and np.all(worst_b <= 1.0))
    expected, why = _expected(name, case)
    verdict = "agree" if agree else "flagged"
    return {"simulator": name, "scenario": sc.name, "case": case.name, "states": list(case.states),
            "delta": delta, "order": spec.order, "ratio": ratio, "seconds": seconds,
            "A_worst_err_over_bar": worst_a.tolist(), "A_worst_at_t_s": at_a.tolist(),
            "B_worst_err_over_bar": worst_b.tolist(), "B_worst_at_t_s": at_b.tolist(),
            "worst_err_over_bar": float(max(worst_a.max(), worst_b.max())),
            "verdict": verdict, "expected": expected, "expected_why": why, "as_expected": verdict == expected,
            "attribution": attribute(params, case, kept) if verdict == "flagged" else [], "points": rows}


def _normalised(case: Case, params: Params, dA, dB, A_ref, B_ref, a_bar, b_bar) -> np.ndarray:
    """A difference of the map as the errors measure it (each row of A in the dimensionless coordinates against
    its change over the interval, B's blocks against the reference's), each row over its bar: one vector."""
    from .linear import _scales

    s = _scales(case, params)
    S, Si = np.diag(1.0 / s), np.diag(s)
    inc = np.maximum(np.linalg.norm(S @ (A_ref - np.eye(case.n)) @ Si, axis=1), 1e-300)
    a = (S @ dA @ Si) / (inc * a_bar)[:, None]
    b = np.concatenate([dB[m] / (max(float(np.linalg.norm(B_ref[m])), 1e-300) * bar)
                        for m, bar in zip((~case.rate_mask, case.rate_mask), b_bar)])
    return np.concatenate([a.ravel(), b])


def attribute(params: Params, case: Case, kept: Sequence[tuple]) -> list[dict[str, Any]]:
    """Which terms' values and partial derivatives the difference is: the relative change of each term of
    :data:`TERMS` (scaled in a copy of the model's equations, :func:`scaled_acc`) whose effect on the exact map
    best explains the engine's difference at every state, by least squares on the rows each over its bar (so the
    engine's own integration error, under its bar, weighs little). The terms whose change exceeds 0.5 %, largest
    first, with the share of the difference the fit explains."""
    terms = [t for t in TERMS if not (case.clamped and ("theta" in t))]
    residual, columns = [], {t: [] for t in terms}
    for x, tau, dA, dB, A_ref, B_ref, a_bar, b_bar in kept:
        residual.append(_normalised(case, params, dA, dB, A_ref, B_ref, a_bar, b_bar))
        for t in terms:
            At, Bt = exact_jacobian(params, case, x, tau, scale={t: 1.0 + TERM_STEP})
            columns[t].append(_normalised(case, params, (At - A_ref) / TERM_STEP, (Bt - B_ref) / TERM_STEP, A_ref,
                                          B_ref, a_bar, b_bar))
    r = np.concatenate(residual)
    S = np.column_stack([np.concatenate(columns[t]) for t in terms])
    eps, *_ = np.linalg.lstsq(S, r, rcond=None)
    explained = 1.0 - float(np.sum((r - S @ eps) ** 2) / max(float(np.sum(r**2)), 1e-300))
    # A change of scale of the terms explains an engine's difference but for its integration error, which is under
    # its bar (a third of it in the first-order engines): (1/3 / the difference over its bar)^2 unexplained, 0.1 %
    # for a difference 10 x its bar (a 5 % heavier frame: 10-1e5 x; 0.11 % left in Drake's fig7 fall, 0.0 % on the
    # clamped rig). A difference of shape leaves more (the published model's sin^2 phi: 0.35 % on fig8, 90 % on
    # fig14). A weakly excited term (C[theta] = -mf rw rf phi_dot^2 sin phi, small on most states) is fitted loosely.
    if explained < EXPLAINED:
        return [{"term": None, "relative_change": None, "explained": explained,
                 "why": f"no change of scale of the terms explains it (the fit leaves {1 - explained:.2%}): a "
                        "difference of their shape, as the published model's sin^2(phi) in M[phi,phi]"}]
    out = [{"term": t, "relative_change": float(e), "explained": explained} for t, e in zip(terms, eps)
           if abs(e) > 5e-3]
    return sorted(out, key=lambda d: -abs(d["relative_change"]))


def along(names: Sequence[str], params: Params, *, scenario_names: Sequence[str] | None = None,
          count: int = STATES, sim_params: Mapping[str, Params] | None = None) -> list[dict[str, Any]]:
    """Every simulator on every ideal-plant scenario (or ``scenario_names``); a simulator that raises is
    ``failed`` with its one-line reason."""
    out = []
    for sc in scenario_names or scenarios():
        for name in names:
            try:
                out.append(along_simulator(name, sc, params, sim_params=(sim_params or {}).get(name), count=count))
            except Exception as exc:  # noqa: BLE001 - an engine's own error types too
                out.append({"simulator": name, "scenario": sc, "verdict": "failed",
                            "reason": f"{type(exc).__name__}: {' '.join(str(exc).split())}"})
    return out


__all__ = ["COMPLEX_STEP", "STATES", "along", "along_simulator", "case_of", "exact_jacobian", "scenarios", "states"]
