"""Controllers that travel: the LQR designed from each engine's own linearisation, run on every engine.

**Designs.** For each simulator *i*, the discrete LQR (:func:`unicycle_xval.analysis.lqr.lqr_gain`'s weights,
Bryson's rule) of *i*'s one-interval map at the upright equilibrium, free wheel under motor actuation: its
central-difference Jacobians ``(A_i, B_i)`` from the linearisation (:mod:`unicycle_xval.analysis.jacobians`).

**Cells.** Design *i* on engine *j*:

- **linear**: the closed-loop spectral radius of ``A_j - B_j K_i`` and the loop's gain margins (up, down), phase
  and delay margins there (:func:`unicycle_xval.analysis.closedloop.state_feedback_margins`);
- **nonlinear**: *i*'s gain run in the one closed loop on engine *j* on ``fig8-closed-loop-motor`` (30 deg, the
  motor saturated at the start): the largest overshoot past upright [deg], the settling time (the last time
  |phi| is over 1 deg) and whether it recovers (the one criterion, :func:`~unicycle_xval.analysis.closedloop.
  recovered`).

**Verdict** per cell: the design **holds** on *j* when it is stable there, recovers (where it recovers on its own
engine: a unicycle whose motor cannot lift its frame recovers on none, which is the plant's limit, not the
design's), and each margin is within :data:`MARGIN_TOL` of the design's own (the diagonal, *i* on *i*); otherwise
the cell names what fails and by how much. The tolerance: the first-order engines' maps put the torque's effect on the angles up to 25 % high (Drake
at 0.25 ms, 10 % for PyBullet and Pymunk at 0.1 ms: 1/n of the interval's n steps, the equilibrium
linearisation's finding), and a margin moves by about that much as the loop gain does; 25 % is what two engines
that both agree with the reference may differ by, so a design whose margin falls further on another engine has
met a different plant.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from ..core.loop import SimulationFailed, simulate
from ..core.params import Params
from ..core.scenarios import SCENARIOS
from ..core.simulators import make_plant
from .closedloop import recovered, state_feedback_margins
from .lqr import LQRController, dlqr, lqr_weights

#: the scenario of the nonlinear runs: the free wheel under motor actuation, the saturated start
SCENARIO = "fig8-closed-loop-motor"
#: how far a margin on another engine may fall below the design's own (see the module docstring)
MARGIN_TOL = 0.25
#: |phi| within this [deg] counts as settled
SETTLED_DEG = 1.0
MARGINS = ("gain_margin", "gain_margin_low", "phase_margin_deg", "delay_margin_s")


def design(A: np.ndarray, B: np.ndarray, params: Params) -> np.ndarray:
    """The discrete LQR gain (1 x 4, tau = -K x) of the map (A, B), with :func:`lqr_weights`."""
    return dlqr(A, B, *lqr_weights(params)).reshape(-1)


def _run(simulator: str, K: np.ndarray, params: Params) -> dict[str, Any]:
    sc = SCENARIOS[SCENARIO]
    try:
        with make_plant(simulator, params) as plant:
            traj = simulate(plant, sc, params, controller=LQRController(params, K))
    except (SimulationFailed, ValueError, RuntimeError) as exc:
        return {"recovers": False, "overshoot_deg": None, "settling_s": None,
                "failed": f"{type(exc).__name__}: {' '.join(str(exc).split())}"}
    phi = np.degrees(traj.phi)
    sign = math.copysign(1.0, sc.phi0_rad)
    over = float(max(0.0, -np.min(sign * phi)))  # past upright, on the other side
    late = np.nonzero(np.abs(phi) > SETTLED_DEG)[0]
    settling = float(traj.t[late[-1]]) if late.size else 0.0
    return {"recovers": recovered(traj.phi, sc.phi0_rad), "overshoot_deg": over, "settling_s": settling,
            "failed": None}


def _margin_check(own: Mapping[str, Any], there: Mapping[str, Any]) -> list[str]:
    """What falls more than MARGIN_TOL short of the design's own margins (the lower gain margin: rises above)."""
    out = []
    for key in MARGINS:
        a, b = own.get(key), there.get(key)
        if a is None or b is None:
            continue
        if key == "gain_margin_low":
            if b > a * (1 + MARGIN_TOL):
                out.append(f"{key} {b:.3g} against {a:.3g} (x{b / a:.2f})")
        elif b < a * (1 - MARGIN_TOL):
            out.append(f"{key} {b:.3g} against {a:.3g} (x{b / a:.2f})")
    return out


def portability(lins: Mapping[str, tuple[np.ndarray, np.ndarray]], params: Params, *, runs: bool = True,
                degraded: Mapping[str, str] | None = None) -> dict[str, Any]:
    """The matrix: ``lins`` maps each simulator to its free-motor upright (A, B). ``{"designs": {i: K}, "cells":
    [{"design", "on", "spectral_radius", margins..., "overshoot_deg", "settling_s", "recovers", "verdict",
    "why", "expected", "expected_why"}]}``, design-major. ``degraded``: simulator -> why its linearisation is
    expected to differ (an ablation's): a cell with it on either side may fail, as expected."""
    degraded = dict(degraded or {})
    h = params.controller.dt
    names = list(lins)
    K, no_design = {}, {}
    for i in names:
        try:
            K[i] = design(*lins[i], params)
        except (np.linalg.LinAlgError, ValueError) as exc:  # no stabilising solution: a result, said per cell
            no_design[i] = (f"no LQR design from {i}'s map: {' '.join(str(exc).split())} (a mode on the unit circle "
                            "the torque cannot reach, e.g. an undamped plant's)")
    cells = []
    own: dict[str, dict[str, Any]] = {}
    for i in names:
        if i in no_design:
            cells += [{"design": i, "on": j, "verdict": "no design", "why": no_design[i], "expected": "no design",
                       "expected_why": "", "as_expected": True, "spectral_radius": None,
                       **dict.fromkeys(MARGINS)} for j in names]
            continue
        for j in names:
            A, B = lins[j]
            rho = float(np.max(np.abs(np.linalg.eigvals(A - np.outer(B, K[i])))))
            m = state_feedback_margins(A, B, K[i], h)
            cell: dict[str, Any] = {"design": i, "on": j, "spectral_radius": rho,
                                    **{k: m[k] for k in MARGINS}}
            if i == j:
                own[i] = cell
            cell.update(_run(j, K[i], params) if runs else {"recovers": None})
            cells.append(cell)
    for cell in cells:
        if cell.get("verdict") == "no design":
            continue
        why = []
        if cell["spectral_radius"] >= 1.0:
            why.append(f"unstable on {cell['on']}'s linearisation (spectral radius {cell['spectral_radius']:.6f})")
        else:
            why += _margin_check(own[cell["design"]], cell)
        home = own[cell["design"]]
        if cell.get("failed"):
            why.append(f"the run failed: {cell['failed']}")
        elif cell["recovers"] is False and home.get("recovers") is not False:
            why.append("the nonlinear run does not recover")
        elif cell["recovers"] is False:  # nor on its own engine: the plant's limit, not the design's portability
            cell["note"] = "does not recover, nor on the engine it was designed on"
        cell["verdict"] = "holds" if not why else "fails"
        cell["why"] = "; ".join(why)
        odd = [degraded[n] for n in (cell["design"], cell["on"]) if n in degraded]
        cell["expected"] = "fails" if odd else "holds"
        cell["expected_why"] = odd[0] if odd else ""
        cell["as_expected"] = cell["verdict"] == cell["expected"] or bool(odd)  # a degraded plant may also hold
    return {"scenario": SCENARIO, "margin_tol": MARGIN_TOL,
            "designs": {i: K[i].tolist() if i in K else None for i in names}, "no_design": no_design, "cells": cells}


__all__ = ["MARGIN_TOL", "SCENARIO", "design", "portability"]
