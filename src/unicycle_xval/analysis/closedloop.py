"""The discrete PD loop of SPEC section 2 closed around a linear map (A, B): its poles, spectral radius and
margins; and the one recovery criterion of the saturated nonlinear loop (the claims, the study, the sweep and
``linearise`` all judge recovery here).

**The closed loop.** The discrete PD of SPEC section 2, unsaturated (:func:`closed_loop`): with ``a = Tf/(Tf+h)``,
``b = Kp Td/(Tf+h)``, ``k_t = tau_full_scale/u_max``, ``e_k = -phi_k``, ``d_k = a d_{k-1} + b (e_k - e_{k-1})``,
``tau_k = k_t (Kp e_k + d_k)``, the state ``z_k = (x_k, d_{k-1}, e_{k-1})`` (6 free, 4 clamped). Its eigenvalues are
the closed-loop poles (z-plane), ``s = ln(z)/h``, with natural frequency |s| and damping ratio -Re(s)/|s|. Two poles
are structural: the wheel angle is cyclic (no force depends on it, and the PD does not see it), so ``z = 1`` with
eigenvector theta; and the two-state realisation of the first-order controller has a pole at ``z = 0``. The
**spectral radius** is taken without the wheel angle's mode (the system with theta's row and column removed, the
same system whenever theta is cyclic).

**Margins** (:func:`margins`), of the loop broken at the motor torque: ``L(z) = k_t (Kp + b (z-1)/(z-a)) P(z)``,
``P(z) = (phi row) (zI - A)^-1 B``, negative feedback. Computed here, not by python-control (whose
``stability_margins`` the tests cross-check): the plant is open-loop unstable, so the loop is conditionally
stable and has two gain margins: ``gain_margin`` is the factor by which the loop gain can rise before the closed
loop goes unstable, ``gain_margin_low`` (under ``checks``) the factor to which it can fall (an unstable plant needs
a least gain); both are found on the closed loop's own eigenvalues (bisection on the spectral radius), so they are
exact whatever the Nyquist plot's shape. ``phase_margin_deg`` is the smallest phase change at a gain crossover
(|L| = 1, found on the unit circle and refined) that puts L on -1; ``delay_margin_s`` the smallest extra delay
``tau_d`` (a factor ``exp(-j w tau_d)``) that does, ``min phi_lag / w_c``. A delay of whole samples just under it
keeps the loop stable and one over it does not (the tests check that on the closed loop). No margins when the
closed loop is unstable, and no closed-loop fields at all at the hanging equilibrium.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from ..core.params import ControllerParams, Params
from ..core.simulators import make_plant
from .linear import CASES, Case, _scales

#: A run is called stabilised when |phi| stays below this over its last 10 % [rad] ...
STABLE_BAND_RAD = math.radians(1.0)
#: ... and never passes this on the way [rad] (past horizontal the frame has fallen).
FALLEN_RAD = math.radians(90.0)
#: the length of a recovery run [s] (the scenarios' 5 s)
RECOVERY_RUN_S = 5.0
#: the recovery bisection: initial pitch bracket [deg] and resolution [deg]
RECOVERY_BRACKET_DEG = (0.0, 90.0)
RECOVERY_RESOLUTION_DEG = 0.1


# --- the closed loop -------------------------------------------------------------------------------------------


def _gains(ctrl: ControllerParams) -> tuple[float, float, float]:
    h = ctrl.dt
    return ctrl.Tf / (ctrl.Tf + h), ctrl.Kp * ctrl.Td / (ctrl.Tf + h), ctrl.torque_per_volt


def closed_loop(A: np.ndarray, B: np.ndarray, ctrl: ControllerParams, case: str | Case, *, gain: float = 1.0,
                delay_samples: int = 0) -> np.ndarray:
    """The closed loop's state matrix for ``z_k = (x_k, d_{k-1}, e_{k-1})`` under the unsaturated PD of SPEC
    section 2 (``gain`` scales the loop at the motor torque; ``delay_samples`` whole samples of extra delay on the
    torque append a delay line ``(tau_{k-1}, ..., tau_{k-n})`` to the state)."""
    case = CASES[case] if isinstance(case, str) else case
    a, b, kt = _gains(ctrl)
    n = case.n
    c = np.zeros(n)
    c[case.phi_index] = 1.0
    # tau_k = K z_k: e_k = -c x_k, d_k = a d_{k-1} + b (e_k - e_{k-1}), tau_k = k_t (Kp e_k + d_k)
    K = gain * kt * np.concatenate([-(ctrl.Kp + b) * c, [a, -b]])
    ctrl_rows = np.zeros((2, n + 2))
    ctrl_rows[0, :n], ctrl_rows[0, n], ctrl_rows[0, n + 1] = -b * c, a, -b
    ctrl_rows[1, :n] = -c
    if delay_samples == 0:
        top = np.hstack([A, np.zeros((n, 2))]) + np.outer(B, K)
        return np.vstack([top, ctrl_rows])
    m = n + 2 + delay_samples
    Phi = np.zeros((m, m))
    Phi[:n, :n] = A
    Phi[:n, m - 1] = B  # the oldest held torque drives the plant
    Phi[n:n + 2, :n + 2] = ctrl_rows
    Phi[n + 2, :n + 2] = K  # tau_k enters the delay line
    for i in range(1, delay_samples):
        Phi[n + 2 + i, n + 1 + i] = 1.0
    return Phi


def _drop_wheel_angle(Phi: np.ndarray, case: Case) -> np.ndarray:
    """The closed loop without the wheel angle's row and column (the free wheel's theta is cyclic)."""
    return Phi if case.clamped else Phi[1:, 1:]


def spectral_radius(A: np.ndarray, B: np.ndarray, ctrl: ControllerParams, case: str | Case, *,
                    gain: float = 1.0, delay_samples: int = 0) -> float:
    """The largest |z| of the closed loop, without the wheel angle's structural z = 1."""
    case = CASES[case] if isinstance(case, str) else case
    Phi = _drop_wheel_angle(closed_loop(A, B, ctrl, case, gain=gain, delay_samples=delay_samples), case)
    return float(np.max(np.abs(np.linalg.eigvals(Phi))))


def poles(A: np.ndarray, B: np.ndarray, ctrl: ControllerParams, case: str | Case) -> np.ndarray:
    """Every closed-loop pole (z-plane), sorted by |z| then angle."""
    z = np.linalg.eigvals(closed_loop(A, B, ctrl, case))
    return z[np.lexsort((np.angle(z), np.abs(z)))]


def pole_summary(z: np.ndarray, h: float) -> list[dict[str, float | None]]:
    """Each pole as z, s = ln(z)/h [1/s], natural frequency |s| [rad/s] and damping ratio -Re(s)/|s| (a pole at
    z = 0 is infinitely fast: s, w_n and zeta are None; at z = 1, s = 0, zeta is None)."""
    out = []
    for p in z:
        if abs(p) < 1e-12:  # the controller's structural z = 0 (to round-off)
            out.append({"z_re": float(p.real), "z_im": float(p.imag), "s_re": None, "s_im": None, "wn": None,
                        "zeta": None})
            continue
        s = np.log(complex(p)) / h
        wn = abs(s)
        out.append({"z_re": float(p.real), "z_im": float(p.imag), "s_re": float(s.real), "s_im": float(s.imag),
                    "wn": float(wn), "zeta": float(-s.real / wn) if wn > 0 else None})
    return out


def match_poles(z: np.ndarray, z_ref: np.ndarray) -> float:
    """The largest |z_i - z_ref,j| over the closest one-to-one pairing."""
    from scipy.optimize import linear_sum_assignment

    cost = np.abs(z[:, None] - z_ref[None, :])
    i, j = linear_sum_assignment(cost)
    return float(np.max(cost[i, j]))


def loop_gain(A: np.ndarray, B: np.ndarray, ctrl: ControllerParams, case: str | Case, w: np.ndarray
              ) -> np.ndarray:
    """L(e^{j w h}) at the angular frequencies ``w`` [rad/s], 0 < w <= pi/h, of the loop broken at the motor
    torque: ``k_t (Kp + b (z-1)/(z-a)) (phi row)(zI - A)^-1 B`` (wheel angle dropped: it is cyclic)."""
    case = CASES[case] if isinstance(case, str) else case
    a, b, kt = _gains(ctrl)
    keep = slice(0, None) if case.clamped else slice(1, None)
    Ar, Br = A[keep, keep], B[keep]
    ip = case.phi_index - (0 if case.clamped else 1)
    z = np.exp(1j * np.asarray(w, dtype=float) * ctrl.dt)
    P = _resolvent(Ar, Br, z)[:, ip]
    return kt * (ctrl.Kp + b * (z - 1) / (z - a)) * P


def _resolvent(A: np.ndarray, B: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``(z_k I - A)^-1 B`` for every ``z_k``, one row each: one stacked solve (the same LAPACK call per matrix as a
    loop of solves, so the same numbers, without a Python loop over the thousands of frequencies)."""
    n = A.shape[0]
    lhs = z[:, None, None] * np.eye(n) - A
    rhs = np.broadcast_to(np.asarray(B, dtype=complex).reshape(1, n, 1), (len(z), n, 1))
    return np.linalg.solve(lhs, rhs)[:, :, 0]


def _gain_limit(stable: Callable[[float], bool], upward: bool) -> float | None:
    """The loop-gain factor at which the closed loop stops being stable, going up (or down) from 1; None if it
    stays stable to 1e6 (or 1e-9)."""
    k, factor = 1.0, (2.0 if upward else 0.5)
    for _ in range(30 if upward else 40):
        nxt = k * factor
        if not stable(nxt):
            lo, hi = (k, nxt) if upward else (nxt, k)  # stable at the end nearer 1
            for _ in range(60):
                mid = math.sqrt(lo * hi)
                if stable(mid) == upward:
                    lo = mid
                else:
                    hi = mid
                if hi / lo - 1 < 1e-12:
                    break
            return hi if upward else lo
        k = nxt
    return None


def least_stabilising_gain(A: np.ndarray, B: np.ndarray, ctrl: ControllerParams, case: str | Case, *,
                           top: float = 100.0) -> float | None:
    """The smallest factor on the loop gain that keeps the closed loop stable: :func:`margins`'
    ``gain_margin_low`` when the loop is stable as tuned (< 1), and, when it is not, the factor (> 1) to which the
    gain must rise (None: no factor up to ``top`` stabilises it, or the loop stays stable down to 1e-9)."""
    case = CASES[case] if isinstance(case, str) else case

    def stable(k: float) -> bool:
        return spectral_radius(A, B, ctrl, case, gain=k) < 1.0

    if stable(1.0):
        return _gain_limit(stable, False)
    grid = np.geomspace(1.0, top, 60)
    found = next((i for i, k in enumerate(grid) if i and stable(float(k))), None)
    if found is None:
        return None
    lo, hi = float(grid[found - 1]), float(grid[found])  # unstable, stable
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if stable(mid) else (mid, hi)
        if hi / lo - 1 < 1e-12:
            break
    return hi


def margins(A: np.ndarray, B: np.ndarray, ctrl: ControllerParams, case: str | Case) -> dict[str, Any]:
    """Gain margins (up and down), phase margin [deg] and delay margin [s] of the loop broken at the motor torque,
    with the gain-crossover frequencies [rad/s]; all None when the closed loop is unstable."""
    case = CASES[case] if isinstance(case, str) else case
    return loop_margins(lambda k: spectral_radius(A, B, ctrl, case, gain=k) < 1.0,
                        lambda w: loop_gain(A, B, ctrl, case, w), ctrl.dt)


def state_feedback_margins(A: np.ndarray, B: np.ndarray, K: np.ndarray, h: float) -> dict[str, Any]:
    """:func:`margins` of the state feedback ``tau = -K x`` on the map (A, B) (an LQR), the loop broken at the
    torque: ``L(z) = K (zI - A)^-1 B``."""
    B, K = np.asarray(B, dtype=float).reshape(-1, 1), np.asarray(K, dtype=float).reshape(1, -1)

    def stable(k: float) -> bool:
        return float(np.max(np.abs(np.linalg.eigvals(A - k * B @ K)))) < 1.0

    def loop(w: np.ndarray) -> np.ndarray:
        return _resolvent(A, B[:, 0], np.exp(1j * np.asarray(w) * h)) @ K[0]

    return loop_margins(stable, loop, h)


def loop_margins(stable: Callable[[float], bool], loop: Callable[[np.ndarray], np.ndarray], h: float
                 ) -> dict[str, Any]:
    """The margins of a sampled loop (period ``h`` [s]) from ``stable(k)`` (is the closed loop with the loop gain
    scaled by k stable?) and ``loop(w)``, its gain at the angular frequencies ``w`` [rad/s]."""
    none = {"gain_margin": None, "gain_margin_low": None, "phase_margin_deg": None, "delay_margin_s": None,
            "crossover_rad_s": []}
    if not stable(1.0):
        return none
    gm_up, gm_low = _gain_limit(stable, True), _gain_limit(stable, False)
    w = np.geomspace(1e-3, math.pi / h, 6000)
    mag = np.log(np.abs(loop(w)))
    from scipy.optimize import brentq

    def log_gain(log_w: float) -> float:
        return float(np.log(np.abs(loop(np.array([math.exp(log_w)]))[0])))

    crossings = [math.exp(brentq(log_gain, math.log(w[i]), math.log(w[i + 1]), xtol=1e-14))
                 for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]]
    pm = dm = None
    for wc in crossings:
        lag = (float(np.angle(loop(np.array([wc]))[0])) + math.pi) % (2 * math.pi)
        change = min(lag, 2 * math.pi - lag)  # the smallest lag or lead that puts L on -1
        pm = change if pm is None else min(pm, change)
        dm = lag / wc if dm is None else min(dm, lag / wc)
    return {"gain_margin": gm_up, "gain_margin_low": gm_low,
            "phase_margin_deg": None if pm is None else math.degrees(pm), "delay_margin_s": dm,
            "crossover_rad_s": crossings}


def recovery_run(params: Params, case: str | Case, phi0: float, *, duration_s: float = RECOVERY_RUN_S
                 ) -> tuple[bool, np.ndarray | None]:
    """The one recovery criterion, with the run it judged: whether the saturated PD loop brings the ``lagrange``
    plant back upright from ``phi0`` [rad] (|phi| never past 90 deg and, over the last 10 %, within 1 deg (the
    sweep's band) and within 10 % of |phi0|, so that a slow divergence from a small angle, which stays under 1 deg
    for a few seconds, is not taken for a recovery), and the pitch [rad] at each sample (None: the run failed).
    A plant the reference cannot resolve is no failed recovery: the reference's ``ValueError`` is raised."""
    from ..core.loop import SimulationFailed, simulate
    from ..core.scenarios import Scenario

    case = CASES[case] if isinstance(case, str) else case
    scenario = Scenario(f"recovery-{case.name}", "", phi0, control=True, clamped=case.clamped,
                        actuation=case.actuation, duration_s=duration_s)
    with make_plant("lagrange", params) as plant:  # a plant the reference cannot resolve: its ValueError, raised
        try:
            phi = simulate(plant, scenario, params, stop=lambda p: abs(p) >= FALLEN_RAD).phi
        except (SimulationFailed, ValueError):
            return False, None
    return recovered(phi, phi0), phi


def recovered(phi: np.ndarray, phi0: float) -> bool:
    """The one recovery criterion on a run's pitch record [rad] from ``phi0``: never past 90 deg and, over the last
    10 %, within 1 deg and within 10 % of |phi0| (:func:`recovery_run`)."""
    tail = phi[int(0.9 * len(phi)):]
    band = min(STABLE_BAND_RAD, 0.1 * abs(phi0))
    return bool(np.max(np.abs(phi)) < FALLEN_RAD and np.max(np.abs(tail)) < band)


def recovers(params: Params, case: str | Case, phi0: float, *, duration_s: float = RECOVERY_RUN_S) -> bool:
    """:func:`recovery_run`'s verdict alone."""
    return recovery_run(params, case, phi0, duration_s=duration_s)[0]


def recovery_angle(params: Params, case: str | Case, *, bracket_deg: tuple[float, float] = RECOVERY_BRACKET_DEG,
                   resolution_deg: float = RECOVERY_RESOLUTION_DEG, duration_s: float = RECOVERY_RUN_S) -> float:
    """The largest initial pitch [deg] the saturated loop recovers from (bisection; 0 if it does not recover from
    the smallest angle tried, resolution_deg)."""
    lo, hi = bracket_deg
    if not recovers(params, case, math.radians(max(lo, resolution_deg)), duration_s=duration_s):
        return 0.0
    lo = max(lo, resolution_deg)
    if recovers(params, case, math.radians(hi), duration_s=duration_s):
        return hi
    while hi - lo > resolution_deg:
        mid = 0.5 * (lo + hi)
        if recovers(params, case, math.radians(mid), duration_s=duration_s):
            lo = mid
        else:
            hi = mid
    return lo


def slowest_mode(A: np.ndarray, B: np.ndarray, params: Params, case: str | Case) -> dict[str, Any]:
    """The closed-loop mode of largest |z| (without the wheel angle's structural z = 1): its s [1/s] and the plant
    state that dominates its eigenvector (rates in units of omega0)."""
    case = CASES[case] if isinstance(case, str) else case
    Phi = _drop_wheel_angle(closed_loop(A, B, params.controller, case), case)
    w, V = np.linalg.eig(Phi)
    i = int(np.argmax(np.abs(w)))
    names = case.states if case.clamped else case.states[1:]
    scale = _scales(case, params) if case.clamped else _scales(case, params)[1:]
    v = np.abs(V[: len(names), i]) / scale
    s_ = np.log(complex(w[i])) / params.controller.dt if abs(w[i]) > 0 else complex(-math.inf)
    return {"s_re": float(s_.real), "s_im": float(abs(s_.imag)), "state": names[int(np.argmax(v))]}


def _dominant_zeta(z: np.ndarray, case: Case, h: float) -> float | None:
    """The damping ratio of the slowest oscillatory pole pair (None when none oscillates)."""
    summary = [s for s in pole_summary(z, h) if s["wn"] is not None and s["s_im"] and s["s_im"] > 0]
    if not summary:
        return None
    return min(summary, key=lambda s: s["wn"])["zeta"]
