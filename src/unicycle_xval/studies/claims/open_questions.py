"""Claims of the paper's Section 7.2 (its open questions): the rider's mass, the sensor's delay, the hub's
friction.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from ...analysis.closedloop import RECOVERY_RESOLUTION_DEG, RECOVERY_RUN_S, recovery_angle, recovery_run
from ...core.params import Params
from ...judge.results import Comparison
from .common import (
    _DEG, HOLD_DEG, MORE_OVERSHOOT_DEG, MORE_OVERSHOOT_FRACTION, TOPPLE_DEG, _claim, _duration,
    _figures, _fmt, _list, _missing, _not_checkable, _params_of, _runs, _spectral_radius, _verdict_by_reference,
    lower_gain_margin, rider_masses)


def _rider_mass(comparison: Comparison, extras: Sequence[float], recovery: bool) -> dict[str, Any]:
    return rider_mass_claim(comparison.params, extras, recovery)


_RIDER = ("rider-mass-improves-stability",
          "With a rider present and thus increased mass, mf, the effect of the feedback is diminished, which is "
          "equivalent to smaller gains, and thus stability is improved", "Sec. 7.2",
          "lower gain margin of the upright loop, clamped rig (the factor the PD gain can be divided by before the "
          "loop goes unstable)")


def rider_mass_not_run(why: str) -> dict[str, Any]:
    """The rider-mass claim, not checked in this run (``why``: e.g. a run of selected scenarios, which leaves the
    claim's own runs out)."""
    return _not_checkable(*_RIDER, why)


def rider_mass_claim(base: Params, extras: Sequence[float] | None = None, recovery: bool = True
                     ) -> dict[str, Any]:
    """The rider-mass claim, which needs only the parameters (no trajectory of the run): the slowest claim (the
    recovery bisection, about 7 s), so that a run may compute it on another core while it draws its report.

    ``extras``: the masses added to the frame [kg] (default: :func:`rider_masses`, relative to the frame in use).
    A mass whose plant the reference cannot resolve has no recovery figure (None), and says why."""
    cid, claim, where, quantity = _RIDER
    masses = rider_masses(base.plant.mf) if extras is None else [base.plant.mf + e for e in extras]
    margin, margin_free, rho, decay, angle, small_over = {}, {}, {}, {}, {}, {}
    refused: dict[str, str] = {}
    for mf in masses:
        key = f"mf = {mf:g} kg"
        params = base.replace(plant={"mf": mf})
        margin[key] = lower_gain_margin(params)
        rho[key] = _spectral_radius(params)
        margin_free[key] = lower_gain_margin(params, clamped=False)
        decay[key] = -math.log(rho[key]) / params.controller.dt
        if recovery:
            try:
                angle[key] = recovery_angle(params, "free-paper")
                ok, phi = recovery_run(params, "free-paper", math.radians(5.0))
            except ValueError as exc:  # the reference refuses this plant: not checkable, not "no recovery"
                refused[key] = " ".join(str(exc).split())
                angle[key] = small_over[key] = None
                continue
            small_over[key] = (max(0.0, float(-np.min(phi))) * _DEG) if ok and phi is not None else None
    keys = list(margin)

    def trend(values: Mapping[str, float | None]) -> str:
        seq = [values[k] for k in keys if values.get(k) is not None]
        if len(seq) < 2:
            return "flat"
        diffs = np.diff(seq)
        if np.all(diffs >= -1e-12) and np.any(diffs > 1e-12):
            return "up"
        if np.all(diffs <= 1e-12) and np.any(diffs < -1e-12):
            return "down"
        return "flat" if np.all(np.abs(diffs) <= 1e-12) else "mixed"

    measures = {"gain margin": trend(margin), "decay rate": trend(decay)}
    if recovery:
        measures["recoverable tilt"] = trend(angle)
    worse = [m for m, t in measures.items() if t in ("down", "mixed")]
    verdict = "contradicted" if worse else "holds"
    c = base.controller
    kt = c.Kp * c.torque_per_volt
    first, last = keys[0], keys[-1]
    explanation = (f"Stability is taken to improve with mf when the upright loop keeps at least its margins as the "
                   f"frame gets heavier: the lower gain margin, the decay rate of its slowest mode (clamped rig, "
                   f"linearised about upright with the {c.rate_hz:g} Hz discrete PD of SPEC section 2 and the "
                   "zero-order "
                   "hold)" + (", and the largest initial tilt the saturated loop recovers from (free wheel, Fig. 8's "
                              f"setting, `lagrange`, {RECOVERY_RUN_S:g} s runs, bisection to "
                              f"{RECOVERY_RESOLUTION_DEG:g}°)" if recovery else "")
                   + f"; contradicted when any of them falls. Only mf changes (If and rf as in use: a rider also "
                   f"raises them). Diminished feedback is smaller gain, and this plant is unstable without feedback: "
                   f"the proportional torque Kp·τ/u = {kt:.0f} N m/rad must exceed the gravity stiffness mf rf g "
                   f"({base.plant.rf * base.plant.g * masses[0]:.0f} N m/rad at {masses[0]:g} kg, "
                   f"{base.plant.rf * base.plant.g * masses[-1]:.0f} at {masses[-1]:g} kg). From {first} to {last} the "
                   f"gain margin goes from {margin[first]:.3g} to {margin[last]:.3g}"
                   + (" (below 1: unstable as tuned)" if margin[last] < 1 else "")
                   + f", the decay rate from {decay[first]:.3g} to {decay[last]:.3g} 1/s")
    if recovery:
        explanation += f", the recoverable tilt from {_fmt(angle[first])}° to {_fmt(angle[last])}°"
    explanation += (". " + ("Falling: " + ", ".join(worse) + "." if worse else "None of them falls."))
    if refused:
        explanation += (" Not checkable at " + "; ".join(f"{k} ({why})" for k, why in refused.items())
                        + ": the recovery there is not judged.")
    if recovery and any(v is not None for v in small_over.values()):
        explanation += (" The overshoot past upright from 5° (where recovered; — where not) is "
                        + _list(small_over, "°", ".2g")
                        + ". A heavier frame does not trade its margins for a smoother response either.")
    details: list[tuple[str, Mapping[str, Any]]] = [
        ("lower gain margin, free wheel (the same static limit)", margin_free),
        ("closed-loop spectral radius, clamped rig (< 1: stable)", rho),
        ("decay rate of the slowest closed-loop mode, -ln(ρ)/h [1/s]", decay)]
    if recovery:
        details += [("largest initial tilt recovered from, free wheel [deg]", angle),
                    ("overshoot past upright from 5°, free wheel [deg]", small_over)]
    return _claim(cid, claim, where, quantity, margin, verdict, explanation, details)


def _delay_overshoot(comparison: Comparison) -> dict[str, Any]:
    cid = "delay-adds-overshoot"
    claim = ("The physical system has a time delay in the control system ... This would add phase lag in the "
             "control system leading to more overshoot in the response")
    where = "Sec. 7.2 (Figs. 12, 14)"
    quantity = "overshoot with the IMU delay minus without it, from -30° on the clamped rig [deg]"
    delayed, ideal = "fig14-imu-delay", "fig14-clamped-30deg"
    why = _missing(comparison, delayed, ideal)
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    a, b = _runs(comparison, delayed), _runs(comparison, ideal)
    extra, with_delay, without, passes = {}, {}, {}, {}
    for name in [n for n in a if n in b]:
        ta, tb = a[name], b[name]
        if ta is None or tb is None:
            extra[name] = with_delay[name] = without[name] = passes[name] = None
            continue
        oa = _figures(comparison, delayed, name, ta)["peak_overshoot_deg"] or 0.0
        ob = _figures(comparison, ideal, name, tb)["peak_overshoot_deg"] or 0.0
        with_delay[name], without[name], extra[name] = oa, ob, oa - ob
        passes[name] = oa - ob > max(MORE_OVERSHOOT_DEG, MORE_OVERSHOOT_FRACTION * ob)
    verdict, note = _verdict_by_reference(comparison, passes)
    ref = comparison.reference
    explanation = (f"More overshoot is taken to mean at least {MORE_OVERSHOOT_FRACTION:.0%} more than without the "
                   "delay "
                   f"and more than {MORE_OVERSHOOT_DEG:g}° (the rigid-body simulators agree on it to about 0.001°). "
                   f"`{ref}`: {_fmt(with_delay.get(ref), '.3g')}° with the delay, {_fmt(without.get(ref), '.3g')}° "
                   "without")
    if extra.get(ref) is not None and without.get(ref):
        explanation += f", {extra[ref]:+.2g}° ({extra[ref] / without[ref]:+.1%})"
    explanation += (". The paper offers the delay as a cause of the physical system's \"significantly more overshoot\" "
                    "(Figs. 11, 12 against 13, 14): a change this size could not be it." if verdict == "contradicted"
                    else ".") + note
    return _claim(cid, claim, where, quantity, extra, verdict, explanation,
                  [("overshoot with the delay [deg]", with_delay), ("overshoot without it [deg]", without)])


def _coulomb_holds(comparison: Comparison) -> dict[str, Any]:
    cid = "coulomb-holds-unpowered"
    claim = ("The MICYCLE was unpowered, yet the Coulomb friction was sufficient to prevent the frame from toppling "
             "over in the pitch direction when undisturbed")
    where = "Sec. 7.2 (Fig. 9)"
    quantity = "largest |φ - φ0| of the unpowered frame held by the hub's Coulomb friction [deg]"
    hold, topple = "fig9-unpowered-hold", "fig9-unpowered-topple"
    why = _missing(comparison, hold)
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    phi0 = comparison.scenarios[hold].phi0_rad
    moved, passes = {}, {}
    for name, traj in _runs(comparison, hold).items():
        if traj is None:
            moved[name] = passes[name] = None
            continue
        moved[name] = float(np.max(np.abs(traj.phi - phi0))) * _DEG
        passes[name] = moved[name] <= HOLD_DEG
    verdict, note = _verdict_by_reference(comparison, passes)
    ref = comparison.reference
    explanation = (f"Holds when the unpowered frame, left at {phi0 * _DEG:.3g}° and undisturbed, moves less than "
                   f"{HOLD_DEG:g}° over the {_duration(comparison, hold):g} s run. `{ref}` moves "
                   f"{_fmt(moved.get(ref), '.3g')}°." + note)
    plant = _params_of(comparison, ref, hold).plant
    static = getattr(plant, "hub_static", None)
    if static is not None:
        gravity = plant.mf * plant.g * plant.rf * abs(math.sin(phi0))
        explanation += (f" The scenario gives the hub {static:.3g} N m of static friction against gravity's "
                        f"{gravity:.3g} N m at {phi0 * _DEG:.3g}° (mf g rf sin φ0): the run shows that friction of "
                        "that size holds the frame, not that the real hub has it (the paper does not measure it).")
    details: list[tuple[str, Mapping[str, Any]]] = []
    if topple in comparison.references:
        phi0_t = comparison.scenarios[topple].phi0_rad
        fell = {name: (None if t is None else float(np.max(np.abs(t.phi - phi0_t))) * _DEG)
                for name, t in _runs(comparison, topple).items()}
        details.append((f"largest |φ - φ0| in `{topple}` [deg]", fell))
        toppled = fell.get(ref) is not None and fell[ref] > TOPPLE_DEG
        explanation += (f" In `{topple}` `{ref}` moves {_fmt(fell.get(ref), '.3g')}°: "
                        + (f"it topples (past {TOPPLE_DEG:g}°), so the hold is the friction's doing." if toppled else
                           f"it does not topple (under {TOPPLE_DEG:g}°), so the contrast does not show that the "
                           "friction is what holds the frame."))
    else:
        explanation += f" (No `{topple}` run to show the frame topples without the hold.)"
    return _claim(cid, claim, where, quantity, moved, verdict, explanation, details)
