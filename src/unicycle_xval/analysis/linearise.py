"""Linearisation and stability across engines: each simulator's one-interval map at the upright and hanging
equilibria, against the exact zero-order-hold discretisation of the analytic model; the discrete PD loop of
SPEC section 2 closed around each; stability regions and margins; an LQR gain.

The pieces, one module each: :mod:`~unicycle_xval.analysis.linear` (the analytic models' continuous and exact ZOH
linearisations), :mod:`~unicycle_xval.analysis.jacobians` (each engine's one-interval map by central differences,
its derived bars, MuJoCo's ``mjd_transitionFD``), :mod:`~unicycle_xval.analysis.closedloop` (poles, margins, the
recovery criterion), :mod:`~unicycle_xval.analysis.regions` (stability over (Kp, Td) and over the frame mass) and
:mod:`~unicycle_xval.analysis.lqr`. This module runs them all for a set of simulators (:func:`linearise`); the
outputs are written by :mod:`unicycle_xval.report.linearisation`.
"""

from __future__ import annotations

import time
from concurrent.futures import Executor
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from ..core.params import Params
from ..core.simulators import SimulatorUnavailable, get_simulator
from .closedloop import pole_summary, poles
from .jacobians import CEILING, FACTOR, FLOOR, _linearise_task, mujoco_transition_check
from .linear import CASES, EQUILIBRIA, paper_vs_lagrange, reference, smooth, time_scale, torque_scale
from .regions import stability

# --- everything ------------------------------------------------------------------------------------------------


def linearise(simulators: Iterable[str], params: Params, *, executor: Executor | None = None,
              kp_axis: tuple[float, float, int] | None = None, td_axis: tuple[float, float, int] | None = None,
              mf_values: Sequence[float] | None = None, recovery: bool = True, recovery_duration_s: float = 5.0,
              progress: Callable[[str], None] | None = None, along_states: int = 0,
              portable: bool = False) -> dict[str, Any]:
    """Linearise every simulator in ``simulators`` (each case, both equilibria), close the PD loop around each,
    and study stability: the dict written to ``linearisation.json``.

    ``{"h_s", "params", "results": {sim: {key: {"equilibrium", "A", "B", "closed_loop_poles", "gain_margin",
    "phase_margin_deg", "delay_margin_s", "A_rel_err", "B_rel_err", "pole_max_abs_err", "verdict"}}},
    "stability": {...}, "checks": {...}}``; the closed-loop fields only at the upright equilibrium. ``checks``
    holds what the verdicts are made of (each row's error and bar, the perturbation, the order and ratio of the
    refinement, the expected verdict), MuJoCo's ``mjd_transitionFD`` cross-check, the paper-vs-lagrange sin^2 check,
    the lagrange poles with s, w_n and zeta, and the run times. Simulators run on ``executor`` (serial when None).
    ``along_states`` > 0: also ``"along"``, each simulator's Jacobians at that many states along every ideal-plant
    scenario's reference trajectory against the reference's exact derivative (:mod:`unicycle_xval.analysis.along`).
    ``portable``: also ``"portability"``, the LQR designed from each simulator's free-wheel motor-actuation map run
    on every other (:mod:`unicycle_xval.analysis.portability`).
    """
    say = progress or (lambda _m: None)
    simulators = list(dict.fromkeys(simulators))
    t_start = time.perf_counter()
    # The engines are linearised as the reference is: the viscous plant (the hub's dry friction and cogging, which
    # are not smooth at rest, left out: with them the hub sticks at rest in every engine, lagrange too, and no
    # engine's map is the smooth reference's).
    viscous = smooth(params)
    if executor is None:
        done = {}
        for s in simulators:
            done[s] = _linearise_task(s, viscous)
            say(f"{s}: linearised in {done[s]['seconds']:.2f} s")
    else:
        futures = {s: executor.submit(_linearise_task, s, viscous) for s in simulators}
        done = {s: f.result() for s, f in futures.items()}
        for s in simulators:
            say(f"{s}: linearised in {done[s]['seconds']:.2f} s")
    results = {s: done[s]["results"] for s in simulators}
    checks: dict[str, Any] = {"simulators": {s: done[s]["checks"] for s in simulators},
                              "seconds": {s: done[s]["seconds"] for s in simulators},
                              "reference": "lagrange, exact zero-order hold (scipy.linalg.expm)",
                              "factor": FACTOR, "floor": FLOOR, "ceiling": CEILING,
                              "omega0_per_s": time_scale(params), "torque_scale_Nm": torque_scale(params),
                              "viscous": viscous is not params}
    checks["reference_poles"] = {}
    for c in CASES:
        A, B = reference(params, c)
        checks["reference_poles"][c] = pole_summary(poles(A, B, params.controller, c), params.controller.dt)
    checks["paper_vs_lagrange"] = paper_vs_lagrange(params)
    checks["mujoco_transition_fd"] = {}
    for s in simulators:
        spec = get_simulator(s)
        if "ideal-rolling" in spec.tags and spec.target.endswith(":MujocoPlant"):
            try:
                checks["mujoco_transition_fd"][s] = {eq: mujoco_transition_check(s, viscous, equilibrium=eq)
                                                     for eq in EQUILIBRIA}
            except (SimulatorUnavailable, ValueError, RuntimeError) as exc:
                checks["mujoco_transition_fd"][s] = {"error": str(exc)}
    lins = {s: {c: (np.array(results[s][c]["A"]), np.array(results[s][c]["B"])[:, 0]) for c in CASES}
            for s in simulators if all(results[s][c]["verdict"] != "failed" for c in CASES)}
    t0 = time.perf_counter()
    stab = stability(lins, params, simulators=list(lins), executor=executor, kp_axis=kp_axis, td_axis=td_axis,
                     mf_values=mf_values, recovery=recovery, recovery_duration_s=recovery_duration_s,
                     progress=progress)
    checks["seconds"]["stability"] = time.perf_counter() - t0
    out = {"h_s": params.controller.dt, "params": params.as_dict(), "results": results, "stability": stab,
           "checks": checks}
    if along_states > 0:
        from .along import along

        t0 = time.perf_counter()
        out["along"] = along(simulators, params, count=along_states)
        from .routes import mujoco_transition_along

        checks["routes_along"] = {}
        for s in simulators:
            spec = get_simulator(s)
            if "ideal-rolling" in spec.tags and spec.target.endswith(":MujocoPlant"):
                try:
                    checks["routes_along"][s] = [
                        mujoco_transition_along(s, params, count=min(along_states, 6), centred=c)
                        for c in (True, False)]
                except (SimulatorUnavailable, ValueError, RuntimeError) as exc:
                    checks["routes_along"][s] = [{"error": str(exc)}]
        from .routes import drake_autodiff_along

        for s in simulators:
            if get_simulator(s).target.endswith(":DrakePlant"):
                try:
                    checks["routes_along"].setdefault(s, []).append(
                        drake_autodiff_along(s, params, count=min(along_states, 6)))
                except (SimulatorUnavailable, ImportError, ValueError) as exc:
                    checks["routes_along"].setdefault(s, []).append({"error": str(exc)})
        try:
            from .routes import pinocchio_along

            checks["pinocchio_along"] = pinocchio_along(params, count=min(along_states, 6))
        except ImportError as exc:  # Pinocchio is optional (the test extra has it)
            checks["pinocchio_along"] = {"error": f"Pinocchio is not installed ({exc})"}
        checks["seconds"]["along"] = time.perf_counter() - t0
        say(f"along the trajectories: {len(out['along'])} pairs in {checks['seconds']['along']:.1f} s")
    if portable:
        from .portability import portability

        t0 = time.perf_counter()
        maps = {s: (np.array(results[s]["free-motor"]["A"]), np.array(results[s]["free-motor"]["B"])[:, 0])
                for s in simulators if results[s].get("free-motor", {}).get("verdict") not in (None, "failed")}
        degraded = {s: checks["simulators"][s]["free-motor"]["expected_why"] for s in maps
                    if checks["simulators"][s]["free-motor"]["expected"] == "flagged"}
        out["portability"] = portability(maps, params, degraded=degraded)
        checks["seconds"]["portability"] = time.perf_counter() - t0
        say(f"portability: {len(maps)} designs x {len(maps)} engines in {checks['seconds']['portability']:.1f} s")
    checks["seconds"]["total"] = time.perf_counter() - t_start
    return out


def unexpected(result: Mapping[str, Any]) -> list[str]:
    """``"simulator case: verdict (expected ...)"`` for every verdict that is not the expected one."""
    out = []
    for sim, cases in result["results"].items():
        for key, entry in cases.items():
            expected = result["checks"]["simulators"][sim][key]["expected"]
            if entry["verdict"] != expected:
                out.append(f"{sim} {key}: {entry['verdict']} (expected {expected})")
    for cell in result.get("portability", {}).get("cells", []):
        if not cell["as_expected"]:
            out.append(f"LQR designed on {cell['design']} run on {cell['on']}: {cell['why']}")
    for entry in result.get("along", []):
        if entry["verdict"] != entry.get("expected", "agree"):
            out.append(f"{entry['simulator']} along {entry['scenario']}: {entry['verdict']} "
                       f"(expected {entry.get('expected', 'agree')})")
    return out
