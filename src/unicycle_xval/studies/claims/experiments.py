"""Claims of the paper's Section 7.2 about its experiments (Figs. 11-14): the clamped closed loops are fast and
smooth, the motor saturates in every case yet lifts the frame, and the MICYCLE was ridden with these gains. What
the physical runs (Figs. 11, 12) show is not in the model; each claim is judged on the simulated Figs. 13 and 14
and says so.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from ...analysis.closedloop import RECOVERY_RESOLUTION_DEG, RECOVERY_RUN_S, recovery_angle
from ...judge.results import Comparison
from .common import (
    _DEG, FAST_SETTLING_S, MINIMAL_OVERSHOOT_FRACTION, _claim, _figures, _fmt, _missing, _not_checkable, _params_of,
    _runs, _short, combine, reading, rider_masses)

_CLAMPED = ("fig13-clamped-15deg", "fig14-clamped-30deg")


def _fast_smooth(comparison: Comparison) -> dict[str, Any]:
    cid = "clamped-fast-smooth"
    claim = ("For both the physical and the simulated systems, the response appears to be sufficiently fast and "
             "smooth")
    where = "Sec. 7.2, Figs. 13, 14"
    quantity = "2 % settling time of the clamped closed loop [s]"
    why = _missing(comparison, *_CLAMPED) or _short(comparison, *_CLAMPED)
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    ref = comparison.reference
    settle, over, robust = {}, {}, []
    for sc in _CLAMPED:
        traj = comparison.references[sc]
        f = _figures(comparison, sc, ref, traj)
        tilt = abs(comparison.scenarios[sc].phi0_rad) * _DEG
        settle[sc], over[sc] = f["settling_time_s"], (f["peak_overshoot_deg"] or 0.0) / tilt
        robust += [reading(f"{sc}: 2 % settling time", settle[sc], FAST_SETTLING_S, 0.5, 2.0, holds_if="below",
                           unit=" s"),
                   reading(f"{sc}: overshoot as a fraction of the tilt", over[sc], MINIMAL_OVERSHOOT_FRACTION, 0.01,
                           0.20, holds_if="below", spec=".2%")]
    verdict = combine({r["reading"]: r["holds"] for r in robust})
    explanation = (f"Judged on the simulated responses (`{ref}`; the physical ones of Figs. 11, 12 are not in the "
                   f"model): fast as settled within 2 % of the tilt for good within {FAST_SETTLING_S:g} s, smooth as "
                   f"an overshoot of at most {MINIMAL_OVERSHOOT_FRACTION:.0%} of the tilt, the readings of Fig. 8's "
                   "claim. "
                   + "; ".join(f"`{sc}` settles at {_fmt(settle[sc], '.3g')} s with {_fmt(over[sc], '.2%')} overshoot"
                               for sc in _CLAMPED) + ".")
    return _claim(cid, claim, where, quantity, settle, verdict, explanation,
                  [("overshoot as a fraction of the tilt", over)], robust)


#: "Saturates": the control signal sits at the limit for at least this long [s], and the range of readings.
SATURATED_S, SATURATED_RANGE_S = 0.001, (0.001, 0.05)


def _saturates_always(comparison: Comparison) -> dict[str, Any]:
    cid = "motor-saturates-all-cases"
    claim = "The motor saturates in all cases in Figures 11, 12, 13 and 14"
    where = "Sec. 7.2"
    quantity = "time the control signal is at its limit [s]"
    why = _missing(comparison, *_CLAMPED)
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    values: dict[str, dict[str, float | None]] = {}
    for sc in _CLAMPED:
        for name, traj in _runs(comparison, sc).items():
            u_max = _params_of(comparison, name, sc).controller.u_max
            values.setdefault(sc, {})[name] = (None if traj is None else
                                              float(np.count_nonzero(np.abs(traj.u) >= u_max * (1 - 1e-12)))
                                              * _params_of(comparison, name, sc).controller.dt)
    ref = comparison.reference
    robust = [reading(f"{sc}: time at the limit", values[sc][ref], SATURATED_S, *SATURATED_RANGE_S,
                      holds_if="above", unit=" s") for sc in _CLAMPED]
    verdict = combine({r["reading"]: r["holds"] for r in robust})
    explanation = (f"Judged on the simulated Figs. 13 and 14 (`{ref}`; Figs. 11, 12 are the physical runs): "
                   f"saturates when the signal sits at ±u_max for at least one control interval. "
                   + "; ".join(f"`{sc}` {_fmt(values[sc][ref], '.3g')} s" for sc in _CLAMPED)
                   + ". The proportional term alone asks Kp·φ0, far beyond the DAC range, from either tilt.")
    return _claim(cid, claim, where, quantity, values[_CLAMPED[1]], verdict, explanation,
                  [(f"time at the limit in `{_CLAMPED[0]}` [s]", values[_CLAMPED[0]])], robust)


#: "Over a range of initial conditions": the saturated clamped loop lifts the frame from at least this tilt [deg]
#: (Fig. 14's 30 deg, the largest the paper shows), and the range of readings.
LIFT_DEG, LIFT_RANGE_DEG = 30.0, (15.0, 45.0)


def _torque_lifts(comparison: Comparison) -> dict[str, Any]:
    cid = "saturated-torque-lifts-frame"
    claim = ("The saturated torque is still sufficient to overcome gravity and lift the frame. The system appears "
             "to work and does so over a range of initial conditions")
    where = "Sec. 7.2"
    quantity = "largest tilt the saturated clamped loop lifts the frame from [deg]"
    why = _missing(comparison, *_CLAMPED)
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    params = comparison.params
    p, c = params.plant, params.controller
    angle = recovery_angle(params, "clamped")
    torque = {f"{abs(comparison.scenarios[sc].phi0_rad) * _DEG:g}°":
              p.mf * p.g * p.rf * abs(math.sin(comparison.scenarios[sc].phi0_rad)) for sc in _CLAMPED}
    robust = [reading("largest tilt lifted from", angle, LIFT_DEG, *LIFT_RANGE_DEG, holds_if="above", unit="°")]
    verdict = "holds" if robust[0]["holds"] else "contradicted"
    explanation = (f"Holds when the saturated loop on the clamped rig lifts the frame from every tilt up to at least "
                   f"{LIFT_DEG:g}° (Fig. 14's, the largest the paper shows: its \"range of initial conditions\"). "
                   f"The full-scale torque is {c.tau_full_scale:g} N m against gravity's mf g rf sin φ0 = "
                   + ", ".join(f"{v:.3g} N m at {k}" for k, v in torque.items())
                   + f"; the bisection of `lagrange` runs ({RECOVERY_RUN_S:g} s each, to {RECOVERY_RESOLUTION_DEG:g}°)"
                   f" finds it lifts the frame from up to {_fmt(angle, '.3g')}° (the static limit is "
                   f"asin(τ_max / (mf g rf)) = "
                   f"{_fmt(math.degrees(math.asin(min(1.0, c.tau_full_scale / (p.mf * p.g * p.rf)))) if p.g else None, '.3g')}°).")
    return _claim(cid, claim, where, quantity, {"lagrange": angle}, verdict, explanation,
                  [("gravity's torque at the tilt [N m]", torque)], robust)


def _ridden(comparison: Comparison) -> dict[str, Any]:
    from .open_questions import unstable_mass

    cid = "ridden-with-these-gains"
    claim = "The physical system has been successfully ridden with these gains and controller configuration"
    where = "Sec. 7.2"
    quantity = "least frame mass at which the Table 3 upright loop is unstable, a passive rider [kg]"
    if "fig8-closed-loop" not in comparison.references:
        return _not_checkable(cid, claim, where, quantity, _missing(comparison, "fig8-closed-loop") or "")
    params = comparison.params
    limit = unstable_mass(params)
    heaviest = rider_masses(params.plant.mf)[-1]
    values: Mapping[str, float | None] = {"unstable from": limit, "frame + a heavy rider": heaviest}
    explanation = ("A fact about the physical MICYCLE and its rider: not checkable in a model with no rider who "
                   "balances. What the model can say: with a passive rider (mass added to the frame at its centre of "
                   "mass, If and rf unchanged) the upright loop with these gains is "
                   + (f"unstable from mf = {limit:.4g} kg ({limit / params.plant.mf:.3g} times the frame), below the "
                      f"{heaviest:g} kg of the frame with a heavy rider: a rider cannot sit still on it; the ride "
                      "must rely on the rider's own balancing (shifting weight, which the model does not have), or "
                      "the gains were retuned." if limit is not None and limit < heaviest else
                      "stable for every rider mass up to 20 times the frame: a passive rider would do."))
    return _not_checkable(cid, claim, where, quantity, explanation, values)
