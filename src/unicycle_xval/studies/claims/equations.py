"""Claims about the paper's equations: their validation against a rigid-body model (Sec. 6) and the definition of
theta (Sec. 3).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...core.dynamics import AnalyticModel
from ...judge.results import Comparison
from .common import _claim, _fmt, _not_checkable, reading


def _equations_verified(comparison: Comparison) -> dict[str, Any]:
    from ...core.simulators import get_simulator

    cid = "equations-verified"
    claim = ("For validation of the differential equations and their implementation within SIMULINK, a parallel "
             "model was constructed using SIMMECHANICS")
    where = "Sec. 6, Fig. 5"
    quantity = "largest |φ - φ_ref| over the scenarios run [deg]"

    def tags(name: str) -> frozenset[str]:
        try:
            return get_simulator(name).tags
        except KeyError:
            return frozenset()

    ref = comparison.reference
    sims = list(dict.fromkeys(r.simulator for r in comparison.results))
    engines = [n for n in sims if "rigid-body" in tags(n) and "ablation" not in tags(n) and n != ref]
    has_paper = ref == "paper" or "paper" in sims
    if not has_paper or not engines:
        missing = [w for w, ok in (("the published model `paper`", has_paper),
                                   ("a rigid-body engine", bool(engines))) if not ok]
        return _not_checkable(cid, claim, where, quantity,
                              f"the comparison has no {' and no '.join(missing)}: the published equations are "
                              "checked against the rigid-body engines, SimMechanics' stand-ins")
    worst: dict[str, float | None] = {ref: 0.0}
    for name in sims:
        errs = [r.metrics.get("max_abs_phi_err_deg") for r in comparison.results if r.simulator == name]
        worst[name] = None if any(e is None for e in errs) else max(errs)
    by_scenario: dict[str, dict[str, str]] = {}
    for r in comparison.results:
        by_scenario.setdefault(r.scenario, {})[r.simulator] = r.verdict
    disagreements = []
    if ref == "paper":  # the engines judged against the published model
        for sc, verdicts in by_scenario.items():
            flagged = [e for e in engines if verdicts.get(e) == "flagged"]
            if flagged and all(verdicts.get(e) in ("flagged", "failed") for e in engines):
                disagreements.append(sc)
        consistent = "the rigid-body engines"
    else:
        consistent_ref = "consistent" in tags(ref) or "rigid-body" in tags(ref)
        if not consistent_ref:
            return _not_checkable(cid, claim, where, quantity,
                                  f"the reference `{ref}` is neither the consistent model nor a rigid-body engine")
        for sc, verdicts in by_scenario.items():
            ran = [e for e in engines if verdicts.get(e) not in (None, "failed")]
            if verdicts.get("paper") == "flagged" and ran and all(verdicts[e] == "agree" for e in ran):
                disagreements.append(sc)
        consistent = f"`{ref}` and the rigid-body engines"
    agree_sc = [sc for sc in by_scenario if sc not in disagreements]
    p = comparison.params.plant
    short = p.mf * p.rf**2 * math.sin(math.radians(30.0)) ** 2 / (p.If + p.mf * p.rf**2)
    verdict = "contradicted" if disagreements else "holds"
    per_sc = {sc: next((r.metrics.get("max_abs_phi_err_deg") for r in comparison.results
                        if r.scenario == sc and r.simulator == ("paper" if ref != "paper" else engines[0])), None)
              for sc in by_scenario}
    explanation = ("A validation by a rigid-body model (SimMechanics) implies the published equations (Sec. 3.2, "
                   "simulator `paper`) move as a rigid body does. Holds when the published model agrees with the "
                   "reference on every scenario where the rigid-body engines "
                   f"({', '.join(f'`{e}`' for e in engines)}, SimMechanics' stand-ins) agree with it, by the suite's "
                   "own verdicts (each pair's bar, derived from the simulators' own error estimates). ")
    if disagreements:
        explanation += (f"On {len(disagreements)} of {len(by_scenario)} scenarios the published model is flagged "
                        f"where {consistent} agree: "
                        + ", ".join(f"`{sc}` {_fmt(per_sc[sc], '.3g')}°" for sc in disagreements)
                        + ". Its frame kinetic energy keeps only the horizontal velocity of the frame's centre of "
                          f"mass, so M[φ,φ] lacks mf rf² sin²φ ({short:.0%} of the rigid body's at 30°): the "
                          "printed "
                          "equations are not the rigid body, whatever the SimMechanics model validated.")
        if agree_sc:
            explanation += (" It agrees on " + ", ".join(f"`{sc}`" for sc in agree_sc)
                            + " (small angles, or where sin²φ stays small).")
    else:
        explanation += (f"On every scenario run ({', '.join(f'`{sc}`' for sc in by_scenario)}) the published model "
                        f"agrees with {consistent}: at these angles the equations are indistinguishable from a rigid "
                        "body.")
    published = "paper" if ref != "paper" else engines[0]
    gap = max((r.metrics.get("max_abs_phi_err_deg") or 0.0 for r in comparison.results
               if r.simulator == published and (r.scenario in disagreements or not disagreements)), default=None)
    robust = [reading(f"largest |φ - φ_ref| of `{published}` where the engines agree with the reference", gap, 0.1,
                      0.01, 1.0, holds_if="below", unit="°")]
    explanation += (" Read with a bar a validation by eye could use instead (0.01° to 1°): "
                    + robust[0]["statement"].split(": ", 1)[1] + ".")
    return _claim(cid, claim, where, quantity, worst, verdict, explanation, robustness=robust)


def _theta_relative(comparison: Comparison) -> dict[str, Any]:
    cid, claim, where = ("theta-relative-to-frame", "θ - rotation of the wheel relative to the frame angle", "Sec. 3, "
                         "Table 2, Fig. 4")
    quantity = ("largest |M_derived - M_published| over φ in [0, 2π) [kg m²], the mass matrix derived from the "
                "paper's kinetic energy under each reading of θ")
    p = comparison.params.plant
    published = AnalyticModel(p, "paper")

    def kinetic(phi: float, qd: np.ndarray, relative: bool) -> float:
        """The paper's K_w + K_f (its horizontal-only frame velocity kept), with θ the absolute wheel angle or the
        angle relative to the frame (then the wheel's absolute rate is θ̇ + φ̇ and it rolls x = rw (θ + φ))."""
        th_d, ph_d = float(qd[0]), float(qd[1])
        wheel = th_d + ph_d if relative else th_d
        kw = 0.5 * p.Iw * wheel**2 + 0.5 * p.mw * (p.rw * wheel) ** 2
        kf = 0.5 * p.mf * (p.rw * wheel + p.rf * math.cos(phi) * ph_d) ** 2 + 0.5 * p.If * ph_d**2
        return kw + kf

    def mass_matrix(phi: float, relative: bool) -> np.ndarray:
        e1, e2 = np.array([1.0, 0.0]), np.array([0.0, 1.0])
        t1, t2, t12 = (kinetic(phi, v, relative) for v in (e1, e2, e1 + e2))
        return np.array([[2 * t1, t12 - t1 - t2], [t12 - t1 - t2, 2 * t2]])  # T quadratic: polarisation

    phis = np.linspace(0.0, 2 * math.pi, 73)[:-1]
    dev, dev12 = {}, {}
    for relative, key in ((False, "θ absolute"), (True, "θ relative to the frame")):
        diffs = [mass_matrix(ph, relative) - published.mass_matrix(np.array([0.0, ph])) for ph in phis]
        dev[key] = max(float(np.max(np.abs(d))) for d in diffs)
        dev12[key] = max(abs(float(d[0, 1])) for d in diffs)
    m_rel0 = mass_matrix(0.0, True)
    m_pub0 = published.mass_matrix(np.array([0.0, 0.0]))
    scale = float(np.max(np.abs(m_pub0)))
    rel_ok = dev["θ relative to the frame"] <= 1e-9 * scale
    verdict = "holds" if rel_ok else "inconsistent"  # the paper's text against its own equations
    robust = [reading("largest |M derived with θ relative - M published| / M's largest entry",
                      dev["θ relative to the frame"] / scale, 1e-9, 1e-12, 1e-2, holds_if="below", spec=".2g")]
    m11 = p.Iw + p.rw**2 * (p.mw + p.mf)
    explanation = ("Not a behavioural claim: a definition, checked against the paper's own equations (inconsistent "
                   "when they disagree). "
                   "Holds if the published M(q) follows from the paper's own kinetic energy with θ measured relative "
                   "to the frame (to 1e-9 of its largest entry). It follows exactly only with θ the wheel's absolute "
                   f"angle (largest difference {dev['θ absolute']:.2g} kg m²). With θ relative the wheel turns at "
                   f"θ̇ + φ̇ and M12 gains M11 = Iw + (mw + mf) rw² = {m11:.4g} kg m² (at φ = 0: "
                   f"{m_rel0[0, 1]:.4g} "
                   f"against the published {m_pub0[0, 1]:.4g}) and M22 gains M11 + 2 mf rw rf cos φ (at φ = 0: "
                   f"{m_rel0[1, 1]:.4g} against {m_pub0[1, 1]:.4g}). The paper's K_w = Iw θ̇²/2 + mw (rw θ̇)²/2 "
                   "already treats θ̇ as the wheel's absolute rate and rw θ̇ as the axle's speed: the text's "
                   "'relative to φ' is not what its equations use (the suite uses the absolute angle, SPEC §1).")
    return _claim(cid, claim, where, quantity, dev, verdict, explanation,
                  [("largest |M12 derived - M12 published| [kg m²]", dev12)], robust)
