"""Stability over parameters: the spectral radius over a (Kp, Td) grid and, against the frame mass, each
simulator's margins, damping and the recoverable tilt.

**Stability** (:func:`stability`): the spectral radius over a (Kp, Td) grid for each simulator's linearisation
(run on an executor, like :mod:`unicycle_xval.studies.sweep`); and against the frame mass mf: the spectral radius,
margins and the dominant damping ratio of each simulator's linearisation (each engine built and linearised again
at each mf), and the largest initial pitch the saturated loop recovers from (``loop.simulate`` of the
``lagrange`` plant, bisection on phi0).
"""

from __future__ import annotations

import dataclasses
import time
from concurrent.futures import Executor
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..core.params import DEFAULT, ControllerParams, Params
from ..core.simulators import make_plant
from .closedloop import _dominant_zeta, margins, poles, recovery_angle, slowest_mode, spectral_radius
from .jacobians import finite_difference, perturbation
from .linear import CASES

#: the (Kp [V/rad], Td [s]) grid of the stability region on Table 1 / Table 3, log-spaced: (start, stop, count). It
#: spans the static edge (Kp k_t = mf rf g: 147 V/rad for Table 1) and the high-gain edge set by the sampling
#: (Kp Td ~ 1e3 V s/rad, Kp ~ 5e4 V/rad). On another unicycle :func:`scaled_kp_axis` and :func:`scaled_td_axis` scale it.
KP_AXIS = (30.0, 3e5, 41)
TD_AXIS = (1e-4, 10.0, 41)
#: the frame masses of the mf study on Table 1 [kg] (its 15 kg, a light and a heavy rider): on another unicycle
#: :func:`scaled_mf_values` scales them with its mf (1/3 to 17/3 of it)
MF_VALUES = (5.0, 10.0, 15.0, 25.0, 40.0, 60.0, 75.0, 80.0, 85.0)


def _static_edge(params: Params) -> float:
    """The least Kp [V/rad] whose torque outweighs gravity's at small tilts: mf rf g / (tau_full_scale / u_max)."""
    p = params.plant
    return p.mf * p.rf * p.g / params.controller.torque_per_volt if p.g > 0 else 0.0


def scaled_kp_axis(params: Params, count: int = KP_AXIS[2]) -> tuple[float, float, int]:
    """:data:`KP_AXIS` for ``params``: scaled with the static edge (the same on Table 1, and where g = 0)."""
    edge, table = _static_edge(params), _static_edge(DEFAULT)
    scale = edge / table if edge > 0 else 1.0
    return (KP_AXIS[0] * scale, KP_AXIS[1] * scale, count)


def scaled_td_axis(params: Params, count: int = TD_AXIS[2]) -> tuple[float, float, int]:
    """:data:`TD_AXIS` for ``params``: scaled with the control interval (the same at 1 kHz)."""
    scale = params.controller.dt / DEFAULT.controller.dt
    return (TD_AXIS[0] * scale, TD_AXIS[1] * scale, count)


def scaled_mf_values(params: Params) -> tuple[float, ...]:
    """:data:`MF_VALUES` for ``params``: the same multiples of its frame mass (Table 1's values on Table 1)."""
    scale = params.plant.mf / DEFAULT.plant.mf
    return tuple(m * scale for m in MF_VALUES)


# --- stability regions and the mf study ------------------------------------------------------------------------


def _region_row(lins: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]], ctrl: ControllerParams,
                kp: float, tds: Sequence[float]) -> dict[str, dict[str, list[float]]]:
    """One Kp of the grid (an executor task): the spectral radius of each simulator and case for each Td."""
    out: dict[str, dict[str, list[float]]] = {}
    for sim, cases in lins.items():
        out[sim] = {}
        for case, (A, B) in cases.items():
            out[sim][case] = [spectral_radius(A, B, dataclasses.replace(ctrl, Kp=kp, Td=td), case) for td in tds]
    return out


def stability_region(lins: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]], ctrl: ControllerParams,
                     kps: Sequence[float], tds: Sequence[float], *, executor: Executor | None = None
                     ) -> dict[str, dict[str, np.ndarray]]:
    """Spectral radius [Kp index, Td index] of each simulator's closed loop (``lins[sim][case] = (A, B)``)."""
    kps, tds = [float(k) for k in kps], [float(t) for t in tds]
    if executor is None:
        rows = [_region_row(lins, ctrl, kp, tds) for kp in kps]
    else:
        futures = [executor.submit(_region_row, lins, ctrl, kp, tds) for kp in kps]
        rows = [f.result() for f in futures]
    return {sim: {case: np.array([r[sim][case] for r in rows]) for case in lins[sim]} for sim in lins}


def _mf_task(simulators: Sequence[str], params: Params, mf: float, recovery: bool, duration_s: float
             ) -> dict[str, Any]:
    """One frame mass (an executor task): each simulator's upright linearisation, spectral radius, margins and
    dominant damping, and the lagrange plant's recovery angle."""
    p = params.replace(plant={"mf": mf})
    ctrl = p.controller
    out: dict[str, Any] = {"mf": mf, "sims": {}, "recovery_deg": {}}
    for sim in simulators:
        out["sims"][sim] = {}
        try:
            with make_plant(sim, p) as plant:
                lin = {c: finite_difference(plant, c, 0.0, perturbation(sim), p) for c in CASES}
        except Exception as exc:  # noqa: BLE001 - an engine refusing these parameters fails only its own entries
            out["sims"][sim] = {c: {"error": " ".join(str(exc).split())} for c in CASES}
            continue
        for c, (A, B) in lin.items():
            m = margins(A, B, ctrl, c)
            z = poles(A, B, ctrl, c)
            out["sims"][sim][c] = {"spectral_radius": spectral_radius(A, B, ctrl, c),
                                   "gain_margin": m["gain_margin"], "gain_margin_low": m["gain_margin_low"],
                                   "phase_margin_deg": m["phase_margin_deg"], "delay_margin_s": m["delay_margin_s"],
                                   "dominant_zeta": _dominant_zeta(z, CASES[c], ctrl.dt),
                                   "slowest_mode": slowest_mode(A, B, p, c)}
    if recovery:
        for c in CASES:
            try:
                out["recovery_deg"][c] = recovery_angle(p, c, duration_s=duration_s)
            except ValueError:  # the reference cannot resolve this frame mass: no recovery figure
                out["recovery_deg"][c] = None
    return out


def stability(lins: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]], params: Params, *,
              simulators: Sequence[str], executor: Executor | None = None,
              kp_axis: tuple[float, float, int] | None = None, td_axis: tuple[float, float, int] | None = None,
              mf_values: Sequence[float] | None = None, recovery: bool = True, recovery_duration_s: float = 5.0,
              progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The ``"stability"`` entry: the (Kp, Td) grid and the mf study (see the module docstring). The axes and the
    masses default to Table 1's scaled to ``params`` (:func:`scaled_kp_axis`, :func:`scaled_td_axis`, :func:`scaled_mf_values`)."""
    kp_axis = kp_axis or scaled_kp_axis(params)
    td_axis = td_axis or scaled_td_axis(params)
    masses = mf_values if mf_values is not None else scaled_mf_values(params)
    say = progress or (lambda _m: None)
    kps, tds = np.geomspace(*kp_axis), np.geomspace(*td_axis)
    t0 = time.perf_counter()
    region = stability_region(lins, params.controller, kps, tds, executor=executor)
    say(f"stability region: {len(kps)} x {len(tds)} gains in {time.perf_counter() - t0:.1f} s")
    t0 = time.perf_counter()
    args = [(tuple(simulators), params, float(mf), recovery, recovery_duration_s) for mf in masses]
    if executor is None:
        rows = [_mf_task(*a) for a in args]
    else:
        rows = [f.result() for f in [executor.submit(_mf_task, *a) for a in args]]
    say(f"mf study: {len(args)} masses in {time.perf_counter() - t0:.1f} s")
    fields = ("spectral_radius", "gain_margin", "gain_margin_low", "phase_margin_deg", "delay_margin_s",
              "dominant_zeta", "slowest_mode")
    mf_out: dict[str, Any] = {"mf_kg": [r["mf"] for r in rows]}
    for f in fields:
        mf_out[f] = {sim: {c: [r["sims"][sim][c].get(f) for r in rows] for c in CASES} for sim in simulators}
    if recovery:
        mf_out["recovery_deg"] = {c: [r["recovery_deg"][c] for r in rows] for c in CASES}
        mf_out["recovery_simulator"] = "lagrange"
        mf_out["recovery_duration_s"] = recovery_duration_s
    ctrl = params.controller
    return {"grid": {"Kp": kps.tolist(), "Td": tds.tolist(), "spacing": "log",
                     "fixed": {"Tf": ctrl.Tf, "rate_hz": ctrl.rate_hz},
                     "spectral_radius": {sim: {c: np.round(v, 7).tolist() for c, v in cases.items()}
                                         for sim, cases in region.items()}},
            "mf": mf_out, "finding": _mf_finding(mf_out, params)}


def _trend(values: Sequence[float | None]) -> str:
    v = [x for x in values if x is not None]
    if len(v) < 2 or abs(v[-1] - v[0]) < 1e-3 * max(abs(v[0]), 1e-12):
        return "stays"
    return "rises" if v[-1] > v[0] else "falls"


def _mf_finding(mf: Mapping[str, Any], params: Params) -> str:
    """What the linearisation says about a heavier frame, in one paragraph (from the numbers, not in advance)."""
    masses = mf["mf_kg"]
    ref = "lagrange" if "lagrange" in mf["spectral_radius"] else next(iter(mf["spectral_radius"]), None)
    if ref is None:
        return ""
    p, c = params.plant, params.controller
    limit = c.Kp * c.torque_per_volt / (p.rf * p.g)
    parts = []
    for case in CASES:
        rho = mf["spectral_radius"][ref][case]
        unstable = [m for m, r in zip(masses, rho) if r is not None and r >= 1.0]
        low = [(m, v) for m, v in zip(masses, mf["gain_margin_low"][ref][case]) if v is not None]
        zeta = [(m, v) for m, v in zip(masses, mf["dominant_zeta"][ref][case]) if v is not None]
        text = f"{case}: " + (f"unstable from mf = {min(unstable):g} kg" if unstable
                              else f"stable up to {max(masses):g} kg")
        if unstable:
            mode = mf["slowest_mode"][ref][case][masses.index(min(unstable))]
            text += (f" (s = {mode['s_re']:+.3g} 1/s, mostly {mode['state']}"
                     + (": the pitch holds while the wheel drifts away" if mode["state"].startswith("theta")
                        else "") + ")")
        if low:
            text += f", lower gain margin {low[0][1]:.3g} at {low[0][0]:g} kg to {low[-1][1]:.3g} at {low[-1][0]:g} kg"
        if zeta:
            text += (f", dominant damping ratio {zeta[0][1]:.3g} at {zeta[0][0]:g} kg to {zeta[-1][1]:.3g} at "
                     f"{zeta[-1][0]:g} kg ({_trend([z for _, z in zeta])})")
            later = [m for m, v, r in zip(masses, mf["dominant_zeta"][ref][case], rho)
                     if v is None and m > zeta[-1][0] and r is not None and r < 1.0]
            if later:
                text += f", no oscillating pair from {min(later):g} kg (overdamped)"
        if "recovery_deg" in mf:
            rec = [r for r in mf["recovery_deg"][case] if r is not None]  # None: the reference refused that mass
            if rec:
                text += f", recovery from {rec[0]:.3g} deg to {rec[-1]:.3g} deg"
        parts.append(text)
    return ("The paper expects a heavier rider to improve stability (\"the effect of the feedback is diminished, "
            "which is equivalent to smaller gains\"). Linearised, the feedback is indeed weaker against gravity, "
            "and that brings the loop nearer its edge rather than away from it: the proportional torque must exceed "
            f"the gravity stiffness, Kp k_t > mf rf g, so the lower gain margin is mf rf g / (Kp k_t) and Table 3 "
            f"(Kp k_t = {c.Kp * c.torque_per_volt:g} N m/rad) loses it at mf = {limit:.3g} kg; and the saturated "
            "loop recovers from ever smaller angles (the motor's 30 N m against mf rf g sin phi0). Only the "
            "damping ratio of the dominant pole pair can read as \"better\" (less overshoot) where it rises. Over "
            f"mf = {masses[0]:g} to {masses[-1]:g} kg (`{ref}`): " + "; ".join(parts) + ".")
