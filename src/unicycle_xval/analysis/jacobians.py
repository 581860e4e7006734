"""Each simulator's one-interval map linearised through the plant contract, by central differences, with bars
derived in the run, and MuJoCo's own ``mjd_transitionFD`` beside it.

**The map.** With the torque held over one control interval ``h = 1/rate_hz`` (SPEC section 2), every simulator is
a discrete map ``x_{k+1} = F(x_k, tau_k)`` through the plant contract (``reset`` to ``x``, ``advance(tau)``,
``observe``). ``x = (theta, phi, theta_dot, phi_dot)`` with the wheel free, ``x = (phi, phi_dot)`` on the clamped
rig; ``tau`` [N m]. Its Jacobians at an equilibrium, ``A = dF/dx`` and ``B = dF/dtau``, are taken by central
differences (:func:`finite_difference`). Three cases: ``free-paper`` and ``free-motor`` (the two actuation
semantics, wheel free) and ``clamped``; two equilibria, ``upright`` (phi = 0) and ``hanging`` (phi = pi). A
result is keyed ``"free-paper"`` for upright and ``"free-paper/hanging"`` for hanging (:func:`case_key`).

**Perturbations.** Each state is perturbed by the same dimensionless amount ``delta``: an angle by ``delta``
[rad], a rate by ``delta omega0`` [rad/s] (the rate that turns ``delta`` in the plant's gravity time ``1/omega0``,
``omega0 = sqrt(mf rf g / (If + mf rf^2))``, 4.95 1/s for Table 1). A central difference has a truncation error
~ ``delta^2 / 6`` relative (the map is smooth; its nonlinearity is sin(phi) and the rates squared) and a noise
error ~ ``noise / delta``, where the noise is whatever in the engine's map is not a smooth function of the state.
:func:`perturbation` chooses ``delta`` from the registry row:

- ``1e-5`` for the analytic ODEs (RK4 in float64: noise ~1e-16, so ``delta^2/6 ~ 1e-16/delta`` at ~1e-5; the
  Jacobians come out to ~1e-11 absolute);
- ``1e-3`` for first-order engines and every contact engine: their solvers are iterative and stop at a
  tolerance (Bullet's and Chipmunk's impulse iterations from a cold start, Drake SAP's relative tolerance, MuJoCo's
  soft contact started at its static sink, which is an equilibrium only to the solver's precision): measured,
  ``delta = 1e-6`` leaves Drake's contact and Pymunk's maps at 1e-7..1e-2 relative noise, while at 1e-3 the
  truncation (~2e-7) is far below their first-order error (1e-4..1e-1). A contact reset that starts at a static
  sink is not exactly at rest; the central difference cancels that common offset, since both sides start from it;
- ``1e-4`` otherwise (MuJoCo's ideal rolling: Newton to 1e-12, a smooth soft equality; truncation ~2e-9).

The torque is probed with :data:`TORQUE_DELTA` ``mf rf g`` (4.4 N m for Table 1) whatever the engine: it enters the
map linearly, and a small probe would leave the pitch's response at the hanging equilibrium (phi = pi, where an
angle is stored to ulp(pi) = 4.4e-16) at ~1e-6 relative round-off under motor actuation, where it nearly cancels.

**Errors.** The rows of the map have different units; each is compared in the dimensionless coordinates of the
perturbations (rates divided by ``omega0``), against that row's own change over the interval: row i of A has the
error ``|(A - A_ref)_i| / |(A_ref - I)_i|`` (2-norms of the scaled rows), B's angles and its rates (two blocks,
each in its own unit) ``|B_blk - B_ref,blk| / |B_ref,blk|`` (a block, not an entry: under motor actuation at the
hanging equilibrium phi's entry nearly cancels, M11 + M12 = 0.14 of M11). ``A_rel_err`` and ``B_rel_err`` are the
largest of these. (A norm of the whole matrix would be ruled by the identity and the kinematic ``h`` entries,
which every engine gets right, and hide the dynamics.)

**Bars.** Each row's bar is derived in the run, like ``tolerances.toml``'s: ``bar = min(3 (e_step + e_fd +
e_reset) + 1e-9, 1)``, each part relative like the errors:

- ``e_step``, the engine's own error from its step refinement: the same linearisation with
  :meth:`~unicycle_xval.core.plant.Plant.estimate_options` (``r`` times its resolution), order ``p`` from the registry
  row, ``e = |J_h - J_rh| / |r^p - 1|`` (Richardson, as :func:`~unicycle_xval.judge.metrics.estimate_error`). A
  first-order engine at ``n`` steps per interval (semi-implicit Euler) puts the input's effect on the angles
  ``1/n`` too high (``h^2 b (n+1)/(2n)`` where the exact map has ``h^2 b / 2``): 10 % on B's angles for PyBullet
  and Pymunk at 0.1 ms, 25 % for Drake at 0.25 ms; its estimate is exactly that, and the bar follows it. Its
  rates are accurate to ``O(h_engine)`` (~1e-4), and there a 5 % heavier frame (a few % in every row) is flagged;
- ``e_fd = |J_delta - J_2delta|``, the finite difference's own (truncation and noise);
- ``e_reset``, what a reset adds: the plant contract's map starts each interval from ``reset``, which starts every
  hidden state of the engine afresh (a soft constraint's residual, a tyre's depth and creep, SAP's constraint
  impulses), so one interval after a reset is not an interval inside a run. Measured on the engine alone, as the
  :data:`RESET_INTERVALS`-interval map against the power of the one-interval map (the same for an engine without
  hidden state: ~1e-13 for the analytic plants, ~1e-9 for PyBullet and Pymunk). For MuJoCo it is the whole of its
  1.4e-5: four intervals after the reset its map meets the reference to 4e-8; for its soft contact (a 2 ms tyre,
  longer than the interval, so that its step refinement barely moves) it is half of its 5e-5.

The 3 covers an order off by 20 % (Richardson is asymptotic); 1e-9 is the float64 floor of a difference quotient;
a bar of 1 (100 %) would mean the linearisation is not resolved at all. A simulator **agrees** when every row is
within its bar, else it is **flagged** (``failed``: it raised). A mass error is in none of the three parts, so it
stays above the bar: 5 % (even 1 %) more frame mass is flagged in every consistent engine (1 %: 3.6 to 5e6
x the bar). Every simulator is expected to
agree, except an ``ablation`` with its wheel on the ground (the faceted cylinder: its tyre rests on a facet, so
the wheel angle is no longer cyclic).
"""

from __future__ import annotations

import time
from typing import Any, Mapping, Sequence

import numpy as np

from ..core.params import Params
from ..core.plant import Plant
from ..core.simulators import get_simulator, make_plant
from .closedloop import margins, match_poles, pole_summary, poles, spectral_radius
from .linear import (
    CASES, EQUILIBRIA, Case, _scales, case_key, powers, reference, relative_rows, row_errors, split_key, torque_scale)

#: the safety factor on the estimates (as ``tolerances.toml``'s: Richardson is asymptotic; 3 covers an order off
#: by 20 %)
FACTOR = 3.0
#: the smallest bar on a relative row error: the float64 floor of a difference quotient
FLOOR = 1e-9
#: the largest: an error estimate of 100 % means the linearisation is not resolved at all
CEILING = 1.0
#: the torque probe, in units of mf rf g: the torque enters the map linearly (its only nonlinearity is the state's
#: excursion over one interval, ~h^2/2 tau/M ~ 1e-6 rad here), so a large probe costs nothing and lifts the
#: response far above float64's spacing of an angle near pi (ulp(pi) = 4.4e-16), which a probe of delta leaves
#: at ~1e-6 relative under motor actuation at the hanging equilibrium (where phi's response nearly cancels)
TORQUE_DELTA = 0.1
#: intervals of the reset check: the k-interval map against the k-th power of the one-interval map (4 ms, twice
#: the longest soft time constant in the registry, MuJoCo's 2 ms tyre)
RESET_INTERVALS = 4


# --- the engines' one-interval map ---------------------------------------------------------------------------


def perturbation(simulator: str) -> float:
    """The dimensionless central-difference step for ``simulator`` (see the module docstring)."""
    spec = get_simulator(simulator)
    if "analytic" in spec.tags:
        return 1e-5
    if spec.order == 1 or "contact" in spec.tags:
        return 1e-3
    return 1e-4


def one_interval(plant: Plant, case: Case, x: np.ndarray, tau: float, *, intervals: int = 1) -> np.ndarray:
    """F(x, tau): reset the plant to ``x`` (in the case's state), hold ``tau`` [N m] for one interval (or
    ``intervals`` of them), observe."""
    state = [0.0, x[0], 0.0, x[1]] if case.clamped else list(x)
    plant.reset(state, clamped=case.clamped, actuation=case.actuation)
    for _ in range(intervals):
        plant.advance(float(tau))
    obs = plant.observe().state
    return np.array([obs[1], obs[3]]) if case.clamped else np.asarray(obs, dtype=float)


def finite_difference(plant: Plant, case: str | Case, phi0: float, delta: float, params: Params, *,
                      torque_delta: float = TORQUE_DELTA, intervals: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of ``plant``'s one-interval map (or ``intervals``-interval map) at rest at ``phi0``, by central
    differences: angles ``delta`` rad, rates ``delta omega0``, the torque ``torque_delta mf rf g``."""
    case = CASES[case] if isinstance(case, str) else case
    x0 = np.zeros(case.n)
    x0[case.phi_index] = phi0
    return finite_difference_at(plant, case, x0, 0.0, delta, params, torque_delta=torque_delta, intervals=intervals)


def finite_difference_at(plant: Plant, case: Case, x0: np.ndarray, tau0: float, delta: float, params: Params, *,
                         torque_delta: float = TORQUE_DELTA, intervals: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of ``plant``'s map at any state ``x0`` (the case's coordinates) and torque ``tau0`` [N m], by the
    central differences of :func:`finite_difference`."""
    steps = delta * _scales(case, params)
    A = np.zeros((case.n, case.n))
    for j, e in enumerate(steps):
        dx = np.zeros(case.n)
        dx[j] = e
        A[:, j] = (one_interval(plant, case, x0 + dx, tau0, intervals=intervals)
                   - one_interval(plant, case, x0 - dx, tau0, intervals=intervals)) / (2 * e)
    et = torque_delta * torque_scale(params)
    B = (one_interval(plant, case, x0, tau0 + et, intervals=intervals)
         - one_interval(plant, case, x0, tau0 - et, intervals=intervals)) / (2 * et)
    return A, B


# --- one simulator ---------------------------------------------------------------------------------------------


def expected_verdict(simulator: str, case: str) -> tuple[str, str]:
    """(verdict, why) expected for ``simulator`` on ``case``."""
    spec = get_simulator(simulator)
    if "ablation" in spec.tags and "contact" in spec.tags and not CASES[case].clamped:
        return "flagged", ("an ablation rolling by contact: the degraded contact is in the linearisation "
                           "(the faceted cylinder rests on a facet, so the wheel angle is not cyclic)")
    return "agree", ("at phi = 0 and pi every consistent model and engine has the linearisation of lagrange; "
                     "paper's difference vanishes there as sin^2 phi")


def _engine_jacobians(name: str, params: Params, keys: Sequence[str], *, options: Mapping[str, Any] | None = None,
                      delta: float | None = None, refine: bool = True) -> dict[str, Any]:
    """For each case key: (A, B) at ``delta`` (``"h"``) and, with ``refine``, at ``2 delta`` and twice the torque
    probe (``"2delta"``), over RESET_INTERVALS intervals (``"k"``) and at the engine's estimate resolution
    (``"rh"``, from ``estimate_options``); the perturbation, order and ratio used."""
    spec = get_simulator(name)
    delta = perturbation(name) if delta is None else delta
    out: dict[str, Any] = {"delta": delta, "order": spec.order, "ratio": None, "jac": {}}
    with make_plant(name, params, **dict(options or {})) as plant:
        est = plant.estimate_options() if refine else None
        for key in keys:
            case, eq = split_key(key)
            phi0 = EQUILIBRIA[eq]
            entry = out["jac"][key] = {"h": finite_difference(plant, case, phi0, delta, params)}
            if refine:
                entry["2delta"] = finite_difference(plant, case, phi0, 2 * delta, params,
                                                    torque_delta=2 * TORQUE_DELTA)
                entry["k"] = finite_difference(plant, case, phi0, delta, params, intervals=RESET_INTERVALS)
    if est is not None and spec.order is not None:
        opts, ratio = est
        out["ratio"] = ratio
        with make_plant(name, params, **opts) as coarse:
            for key in keys:
                case, eq = split_key(key)
                out["jac"][key]["rh"] = finite_difference(coarse, case, EQUILIBRIA[eq], delta, params)
    return out


def all_keys() -> list[str]:
    return [case_key(c, e) for e in EQUILIBRIA for c in CASES]


def bars(jac: Mapping[str, Any], key: str, params: Params, *, order: int | None, ratio: float | None
         ) -> dict[str, np.ndarray]:
    """The three parts of each row's bar, and the bar: ``e_step`` (Richardson from the engine's own refinement,
    ``|J_h - J_rh| / |r^p - 1|``), ``e_fd`` (``|J_delta - J_2delta|``) and ``e_reset`` (the k-interval map against
    the k-th power of the one-interval map: what a reset, which starts every hidden state of the engine afresh,
    adds to one interval), each relative as the errors; ``bar = min(FACTOR (sum) + FLOOR, CEILING)``."""
    case_name, eq = split_key(key)
    case = CASES[case_name]
    A_ref, B_ref = reference(params, case, eq)
    J = jac[key]
    A, B = J["h"]
    A2, B2 = J["2delta"]
    parts = {"fd": relative_rows(A - A2, B - B2, A_ref, B_ref, case, params)}
    if "rh" in J and order is not None and ratio is not None:
        Ar, Br = J["rh"]
        scale = 1.0 / abs(ratio**order - 1.0)
        a, b = relative_rows(A - Ar, B - Br, A_ref, B_ref, case, params)
        parts["step"] = (a * scale, b * scale)
    else:  # no step to refine
        parts["step"] = (np.zeros(case.n), np.zeros(2))
    Ak, Bk = J["k"]
    Ap, Bp = powers(A, B, RESET_INTERVALS)
    parts["reset"] = relative_rows(Ak - Ap, Bk - Bp, *powers(A_ref, B_ref, RESET_INTERVALS), case, params)
    out: dict[str, np.ndarray] = {}
    for i, block in enumerate(("A", "B")):
        total = sum(parts[p][i] for p in ("step", "fd", "reset"))
        out[f"{block}_bar"] = np.minimum(FACTOR * total + FLOOR, CEILING)
        for p in ("step", "fd", "reset"):
            out[f"{block}_{p}"] = parts[p][i]
    return out


def linearise_simulator(name: str, params: Params, *, reference_params: Params | None = None,
                        keys: Sequence[str] | None = None, options: Mapping[str, Any] | None = None
                        ) -> dict[str, Any]:
    """Every case of one simulator: the JSON entries (``results[name]``) and the supporting figures (``checks``).

    ``params`` build the simulator, ``reference_params`` (default the same) the reference, e.g. an engine with a
    deliberately wrong mass against the true reference. Raises what the simulator raises.
    """
    ref_params = params if reference_params is None else reference_params
    keys = list(all_keys() if keys is None else keys)
    t0 = time.perf_counter()
    jac = _engine_jacobians(name, params, keys, options=options)
    seconds = time.perf_counter() - t0
    results, checks = {}, {}
    ctrl = ref_params.controller
    for key in keys:
        case_name, eq = split_key(key)
        case = CASES[case_name]
        A_ref, B_ref = reference(ref_params, case, eq)
        A, B = jac["jac"][key]["h"]
        a_err, b_err = row_errors(A, B, A_ref, B_ref, case, ref_params)
        bar = bars(jac["jac"], key, ref_params, order=jac["order"], ratio=jac["ratio"])
        verdict = "agree" if bool(np.all(a_err <= bar["A_bar"]) and np.all(b_err <= bar["B_bar"])) else "flagged"
        expected, why = expected_verdict(name, case_name)
        entry: dict[str, Any] = {"equilibrium": eq, "A": A.tolist(), "B": [[float(v)] for v in B]}
        check: dict[str, Any] = {"states": list(case.states), "B_blocks": ["angles", "rates"],
                                 "delta": jac["delta"], "torque_delta_Nm": TORQUE_DELTA * torque_scale(params),
                                 "order": jac["order"], "ratio": jac["ratio"], "reset_intervals": RESET_INTERVALS,
                                 "A_row_err": a_err.tolist(), "B_block_err": b_err.tolist(),
                                 **{k: v.tolist() for k, v in bar.items()},
                                 "worst_err_over_bar": float(max(np.max(a_err / bar["A_bar"]),
                                                                 np.max(b_err / bar["B_bar"]))),
                                 "expected": expected, "expected_why": why, "as_expected": verdict == expected}
        if eq == "upright":
            z, z_ref = poles(A, B, ctrl, case), poles(A_ref, B_ref, ctrl, case)
            m = margins(A, B, ctrl, case)
            entry.update({"closed_loop_poles": [[float(p.real), float(p.imag)] for p in z],
                          "gain_margin": m["gain_margin"], "phase_margin_deg": m["phase_margin_deg"],
                          "delay_margin_s": m["delay_margin_s"]})
            entry["pole_max_abs_err"] = match_poles(z, z_ref)
            check.update({"gain_margin_low": m["gain_margin_low"], "crossover_rad_s": m["crossover_rad_s"],
                          "spectral_radius": spectral_radius(A, B, ctrl, case),
                          "poles": pole_summary(z, ctrl.dt)})
        entry.update({"A_rel_err": float(np.max(a_err)), "B_rel_err": float(np.max(b_err)), "verdict": verdict})
        results[key] = entry
        checks[key] = check
    return {"results": results, "checks": checks, "seconds": seconds}


def _failed_entry(key: str, why: str) -> dict[str, Any]:
    _, eq = split_key(key)
    entry: dict[str, Any] = {"equilibrium": eq, "A": None, "B": None}
    if eq == "upright":
        entry.update({"closed_loop_poles": None, "gain_margin": None, "phase_margin_deg": None,
                      "delay_margin_s": None, "pole_max_abs_err": None})
    entry.update({"A_rel_err": None, "B_rel_err": None, "verdict": "failed"})
    return entry


def _linearise_task(name: str, params: Params) -> dict[str, Any]:
    """One simulator (an executor task): its entries, or failed entries with the reason."""
    try:
        return linearise_simulator(name, params)
    except Exception as exc:  # an engine that raises fails its own entries only
        why = " ".join(f"{type(exc).__name__}: {exc}".split())
        return {"results": {k: _failed_entry(k, why) for k in all_keys()},
                "checks": {k: {"error": why, "expected": expected_verdict(name, split_key(k)[0])[0],
                               "as_expected": False} for k in all_keys()}, "seconds": 0.0}


# --- MuJoCo's own finite differences ---------------------------------------------------------------------------


#: mjd_transitionFD's one perturbation (qpos, qvel and ctrl alike) per equilibrium: it perturbs joints off the
#: rolling manifold (slide_x alone), where the soft equality's impedance is nonlinear over solimp's width (1 mm),
#: so eps must be well under it (1e-3 leaves 2e-2, 1e-6 6e-8); at the hanging equilibrium the torque's effect on the
#: pitch over one 0.25 ms step is then below the float spacing near pi (ulp(pi) = 4.4e-16), and 1e-5 balances the
#: two (measured: 1e-5 relative in A, 1e-4 in B there)
TRANSITION_EPS = {"upright": 1e-6, "hanging": 1e-5}


def minimal_coordinates(nv: int, dof: Sequence[int], rw: float) -> tuple[np.ndarray, np.ndarray]:
    """(J, P) between MuJoCo's full state (qpos, qvel of ``nv`` dofs; ``dof`` the dof of slide_x, pitch and
    wheel_hinge) and (theta, phi, theta_dot, phi_dot): J the rolling Jacobian in (the perturbations the plant
    contract applies), P the plant's observation out (theta = pitch + wheel_hinge, phi = pitch)."""
    from ..engines import planar

    Jr = np.zeros((nv, 2))
    Jr[list(dof)] = planar.rolling_jacobian(rw, ("slide_x", "pitch", "wheel_hinge"))
    J = np.block([[Jr, np.zeros((nv, 2))], [np.zeros((nv, 2)), Jr]])
    L = np.zeros((2, nv))
    L[0, dof[1]] = L[0, dof[2]] = 1.0  # theta = pitch + wheel_hinge
    L[1, dof[1]] = 1.0  # phi = pitch
    return J, np.block([[L, np.zeros((2, nv))], [np.zeros((2, nv)), L]])


def mujoco_transition_check(simulator: str, params: Params, *, equilibrium: str = "upright",
                            eps: float | None = None) -> dict[str, Any]:
    """``mujoco.mjd_transitionFD`` against the plant-contract linearisation, on the same MuJoCo model with the
    implicitfast integrator (mjd_transitionFD refuses RK4), free wheel under motor actuation (the hub motor is the
    model's actuator, so B is its ctrl column; paper actuation's torque is an applied force mjd_transitionFD does
    not perturb).

    mjd_transitionFD gives one engine step in the full coordinates (slide_x, pitch, wheel_hinge, and their rates):
    its n-th power (the step map is stationary at the equilibrium) is the interval, whose minimal-coordinate map
    is ``P A^n J`` with J the rolling Jacobian (the perturbations the plant contract applies) and P the plant's
    observation (theta = pitch + wheel_hinge, phi = pitch). The soft rolling equality adds two modes of its own,
    the slip x - rw theta and its rate, fast and stable (its time constant is 2 x the step); they are in the full
    map's eigenvalues, not in the minimal one.
    """
    import mujoco

    case = CASES["free-motor"]
    phi0 = EQUILIBRIA[equilibrium]
    eps = TRANSITION_EPS[equilibrium] if eps is None else eps
    delta = perturbation(simulator)
    with make_plant(simulator, params, integrator="implicitfast") as plant:
        A_fd, B_fd = finite_difference(plant, case, phi0, delta, params)
        m, d = plant.model, plant.data
        plant.reset([0.0, phi0, 0.0, 0.0], clamped=False, actuation="motor")
        joints = ("slide_x", "pitch", "wheel_hinge")
        dof = [int(m.joint(j).dofadr[0]) for j in joints]
        nv, nu = m.nv, m.nu
        Af = np.zeros((2 * nv + m.na, 2 * nv + m.na))
        Bf = np.zeros((2 * nv + m.na, nu))
        mujoco.mjd_transitionFD(m, d, eps, True, Af, Bf, None, None)
        n = plant.substeps
        steps = [np.linalg.matrix_power(Af, k) for k in range(n + 1)]
        A_int = steps[n]
        B_int = sum(steps[k] for k in range(n)) @ Bf[:, int(m.actuator("hub_motor").id)]
        rw = float(plant.rw)
    J, P = minimal_coordinates(nv, dof, rw)
    A_min, B_min = P @ A_int @ J, P @ B_int  # P's rows are (theta, phi, theta_dot, phi_dot) already
    a_err, b_err = row_errors(A_min, B_min, A_fd, B_fd, case, params)
    full = np.linalg.eigvals(A_int)
    minimal = np.linalg.eigvals(A_min)
    extra = [complex(z) for z in full if np.min(np.abs(minimal - z)) > 1e-6 * max(1.0, abs(z))]
    return {"simulator": simulator, "integrator": "implicitfast", "equilibrium": equilibrium, "eps": eps,
            "A_transition_fd": A_min.tolist(), "B_transition_fd": B_min.tolist(),
            "A_plant_fd": A_fd.tolist(), "B_plant_fd": B_fd.tolist(),
            "A_rel_err": float(np.max(a_err)), "B_rel_err": float(np.max(b_err)),
            "full_eigenvalues": [[float(z.real), float(z.imag)] for z in full],
            "constraint_modes": [[z.real, z.imag] for z in extra]}
