"""Claims about the responses the paper plots (Figs. 7, 8, 10): judged on the run's trajectories.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from ...analysis.linear import smooth
from ...core.trajectory import Trajectory
from ...judge.results import Comparison
from .common import (
    _DEG, FAST_SETTLING_S, HIGHLY_DAMPED_ZETA, LITTLE_DIFFERENCE_FRACTION, MINIMAL_OVERSHOOT_FRACTION, PAPER_SPAN_S,
    REST_PHI_DEG, REST_RATE_DEG_S, _claim, _duration, _figures, _fmt, _hanging_damping, _missing, _not_checkable,
    _params_of, _runs, _verdict_by_reference)


# --- the claims ---------------------------------------------------------------------------------------------
def _rest_inverted(comparison: Comparison) -> dict[str, Any]:
    cid, claim, where = "fig7-rest-inverted", "The frame comes to a rest at 180° in an inverted position", \
        "Sec. 6.1, Fig. 7"
    quantity = "pitch at the end of the open-loop fall from 30° [deg]"
    sc = "fig7-open-loop"
    why = _missing(comparison, sc)
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    if _duration(comparison, sc) < PAPER_SPAN_S:
        return _not_checkable(cid, claim, where, quantity,
                              f"the run lasts {_duration(comparison, sc):g} s, shorter than the {PAPER_SPAN_S:g} s "
                              "over which the paper's Fig. 7 shows the frame come to rest")
    final, rate, passes = {}, {}, {}
    for name, traj in _runs(comparison, sc).items():
        if traj is None:
            final[name] = rate[name] = passes[name] = None
            continue
        end = float(traj.phi[-1]) * _DEG
        final[name], rate[name] = end, abs(float(traj.phi_dot[-1])) * _DEG
        off = abs((end - 180.0 + 180.0) % 360.0 - 180.0)  # from the nearest hanging position, +-180 deg
        passes[name] = off <= REST_PHI_DEG and rate[name] <= REST_RATE_DEG_S
    verdict, note = _verdict_by_reference(comparison, passes)
    ref = comparison.reference
    explanation = (f"At rest at 180° is taken to mean the pitch ends within {REST_PHI_DEG:g}° of 180° (the 1° "
                   "within "
                   f"which the suite calls the closed loop upright) turning slower than {REST_RATE_DEG_S:g}°/s, at "
                   f"the end of the {_duration(comparison, sc):g} s run (Fig. 7 spans 5 s). `{ref}` ends at "
                   f"{_fmt(final[ref], '.2f')}°, turning at {_fmt(rate[ref], '.2g')}°/s." + note)
    return _claim(cid, claim, where, quantity, final, verdict, explanation,
                  [("|phi_dot| at the end of the run [deg/s]", rate)])


def _first_swing(traj: Trajectory, target: float, phi0: float) -> tuple[float, int, bool]:
    """(largest excursion past ``target`` on the first swing beyond it [rad], 0 if it never passes; the number of
    times the pitch crosses the target over the run; whether that swing is over, i.e. turned back before the run
    ends: if not, the excursion is only a lower bound)."""
    side = math.copysign(1.0, target - phi0)
    past = side * (traj.phi - target) > 0
    crossings = int(np.count_nonzero(past[1:] != past[:-1]))
    if not np.any(past):
        return 0.0, crossings, bool(np.all(np.abs(traj.phi_dot[-10:]) < 1e-3))
    k0 = int(np.argmax(past))
    swing = side * (traj.phi[k0:] - target)
    back = np.nonzero(swing <= 0)[0]
    k1 = int(back[0]) if back.size else len(swing)
    peak = int(np.argmax(swing[:k1]))
    turned = k1 < len(swing) or peak < k1 - 1  # came back, or the peak lies before the end of the run
    return float(swing[peak]), crossings, turned


def _highly_damped(comparison: Comparison) -> dict[str, Any]:
    cid, claim, where = "fig7-highly-damped", "Note that the system is highly damped", "Sec. 6.1, Fig. 7"
    quantity = "damping ratio of the frame's swing about the hanging equilibrium (free wheel, linearised at φ = π)"
    plant = comparison.params.plant
    zeta, omega, zeta_c = {}, {}, {}
    for kind in ("paper", "lagrange"):
        zeta[kind], omega[kind] = _hanging_damping(comparison.params, kind=kind)
        zeta_c[kind] = _hanging_damping(comparison.params, clamped=True, kind=kind)[0]
    bar_over = math.exp(-math.pi * HIGHLY_DAMPED_ZETA / math.sqrt(1 - HIGHLY_DAMPED_ZETA**2))
    linear_over = {k: (math.exp(-math.pi * z / math.sqrt(1 - z * z)) if z < 1 else 0.0) for k, z in zeta.items()}
    explanation = (f"Highly damped is taken (generously: heavily damped usually means near critical damping, 1) to "
                   f"mean a damping ratio of at least {HIGHLY_DAMPED_ZETA:g}, for which a second-order response "
                   f"overshoots by at most {bar_over:.1%} of its travel. Linearised about φ = π both analytic models "
                   f"have the same terms (cos²π = 1), so one number answers for both: ζ = {zeta['lagrange']:.3f} at "
                   f"{omega['lagrange']:.2f} rad/s (a linear overshoot of {linear_over['lagrange']:.0%}); clamped "
                   f"(Fig. 10) ζ = {zeta_c['lagrange']:.3f}. The friction of Table 1 "
                   f"(μφ = {plant.mu_phi:g} N m s/rad) "
                   "is light for a frame of this inertia."
                   + (" (The hub's dry friction and cogging of the parameters in use are left out of the "
                      "linearisation: they are not smooth at rest.)" if smooth(comparison.params) is not comparison.params
                      else ""))
    details: list[tuple[str, Mapping[str, Any]]] = [
        ("damping ratio on the clamped rig (Fig. 10), linearised at φ = π", zeta_c)]
    lin_ok = zeta["lagrange"] >= HIGHLY_DAMPED_ZETA
    sc = "fig7-open-loop"
    if sc in comparison.references:
        phi0 = comparison.scenarios[sc].phi0_rad
        travel = abs(math.pi - phi0)
        swing, frac, cross, passes = {}, {}, {}, {}
        for name, traj in _runs(comparison, sc).items():
            if traj is None:
                swing[name] = frac[name] = cross[name] = passes[name] = None
                continue
            over, n, turned = _first_swing(traj, math.pi, phi0)
            swing[name], frac[name], cross[name] = over * _DEG, over / travel, n
            passes[name] = False if over / travel > bar_over else (True if turned else None)
        details = [("first swing past 180° in the Fig. 7 fall [deg]", swing),
                   ("first swing past 180° as a fraction of the 30°-to-180° travel", frac),
                   (f"times the pitch crosses 180° in {_duration(comparison, sc):g} s", cross)] + details
        ref = comparison.reference
        traj_verdict, note = _verdict_by_reference(comparison, passes)
        explanation += (f" In the run the frame swings {_fmt(swing[ref], '.1f')}° past 180° "
                        f"({_fmt(frac[ref], '.0%')} of "
                        f"its {travel * _DEG:.0f}° travel, against the {bar_over:.1%} a damping ratio of "
                        f"{HIGHLY_DAMPED_ZETA:g} allows) and crosses 180° "
                        + ("once" if cross[ref] == 1 else f"{cross[ref]} times")
                        + f" in the {_duration(comparison, sc):g} s run." + note)
        ok = lin_ok and traj_verdict == "holds"
        if traj_verdict == "not checkable":
            ok = lin_ok
    else:
        ok = lin_ok
        explanation += " The comparison has no `fig7-open-loop` run, so only the linearisation is judged."
    return _claim(cid, claim, where, quantity, zeta, "holds" if ok else "contradicted", explanation, details)


def _starts_saturated(comparison: Comparison) -> dict[str, Any]:
    cid, claim, where = ("fig8-starts-saturated", "The control signal actually starts at -100 V, where it is "
                         "saturated", "Sec. 6.2, Fig. 8")
    quantity = "control signal at t = 0 [V]"
    sc = "fig8-closed-loop"
    why = _missing(comparison, sc)
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    u0, stretch, peak, passes = {}, {}, {}, {}
    for name, traj in _runs(comparison, sc).items():
        if traj is None:
            u0[name] = stretch[name] = peak[name] = passes[name] = None
            continue
        u_max = _params_of(comparison, name, sc).controller.u_max
        u0[name] = float(traj.u[0])
        at_limit = np.abs(traj.u) >= u_max * (1 - 1e-12)
        stretch[name] = (float(traj.t[int(np.argmin(at_limit))]) if not np.all(at_limit) else float(traj.t[-1])) \
            if at_limit[0] else 0.0
        peak[name] = float(np.max(traj.u))
        passes[name] = u0[name] <= -u_max * (1 - 1e-12)
    verdict, note = _verdict_by_reference(comparison, passes)
    ref = comparison.reference
    c = _params_of(comparison, ref, sc).controller
    kp_e0 = -c.Kp * comparison.scenarios[sc].phi0_rad
    explanation = (f"Holds when the first sample of the control signal is at the negative limit, -{c.u_max:g} V "
                   f"(the DAC range). The proportional term alone asks Kp e0 = {kp_e0:.0f} V from 30°, so the loop "
                   f"starts saturated: `{ref}` starts at {_fmt(u0[ref], '.4g')} V and leaves the limit at "
                   f"t = {_fmt(stretch[ref], '.3f')} s, then peaks at {_fmt(peak[ref], '.3g')} V." + note)
    return _claim(cid, claim, where, quantity, u0, verdict, explanation,
                  [("time the control signal stays saturated from the start [s]", stretch),
                   ("largest control signal after the start [V]", peak)])


def _minimal_overshoot(comparison: Comparison) -> dict[str, Any]:
    cid, claim, where = ("fig8-minimal-overshoot", "Despite the saturation, the response is fast and there is "
                         "minimal overshoot", "Sec. 6.2, Fig. 8")
    quantity = "overshoot past upright [deg]"
    sc = "fig8-closed-loop"
    why = _missing(comparison, sc)
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    scenario = comparison.scenarios[sc]
    phi0_deg = abs(scenario.phi0_rad) * _DEG
    bar = MINIMAL_OVERSHOOT_FRACTION * phi0_deg
    full = _duration(comparison, sc) >= PAPER_SPAN_S
    over, settle, final, passes = {}, {}, {}, {}
    for name, traj in _runs(comparison, sc).items():
        if traj is None:
            over[name] = settle[name] = final[name] = passes[name] = None
            continue
        f = _figures(comparison, sc, name, traj)
        over[name], settle[name], final[name] = f["peak_overshoot_deg"], f["settling_time_s"], f["final_phi_deg"]
        fallen = float(np.max(np.abs(traj.phi))) >= math.pi / 2
        if fallen:
            passes[name] = False
        elif settle[name] is None:  # still moving at the end of the run
            passes[name] = False if full or traj.t[-1] >= FAST_SETTLING_S else None
        else:
            passes[name] = over[name] <= bar and settle[name] <= FAST_SETTLING_S
    verdict, note = _verdict_by_reference(comparison, passes)
    ref = comparison.reference
    explanation = (f"Minimal overshoot is taken to mean at most {MINIMAL_OVERSHOOT_FRACTION:.0%} of the initial tilt "
                   f"({bar:.2g}° from {phi0_deg:g}°; the usual specification of a well-damped step response, a "
                   f"damping ratio of 0.7) and fast to mean settled within 2 % of the tilt for good within "
                   f"{FAST_SETTLING_S:g} s, the first fifth of Fig. 8's 5 s. ")
    if verdict == "not checkable":
        explanation += (f"`{ref}` has not settled by the end of this {_duration(comparison, sc):g} s run, which is "
                        "too short to tell.")
    elif float(np.max(np.abs(comparison.references[sc].phi))) >= math.pi / 2:
        explanation += (f"`{ref}` does not return upright: it falls past 90° and the pitch ends at "
                        f"{_fmt(final[ref], '.3g')}°.")
    elif settle[ref] is None:
        explanation += (f"`{ref}` has not settled by the end of the {_duration(comparison, sc):g} s run (the pitch "
                        f"ends at {_fmt(final[ref], '.3g')}°, overshoot {_fmt(over[ref], '.2g')}°).")
    else:
        explanation += (f"`{ref}` overshoots by {_fmt(over[ref], '.2g')}° and settles at "
                        f"{_fmt(settle[ref], '.3g')} s.")
    return _claim(cid, claim, where, quantity, over, verdict, explanation + note,
                  [("2 % settling time [s]", settle), ("pitch at the end of the run [deg]", final)])


def _little_difference(comparison: Comparison) -> dict[str, Any]:
    cid = "fig10-little-difference"
    claim = "There is little difference in the pitch angle response between here and the unconstrained response"
    where = "Fig. 10 caption (against Fig. 7)"
    quantity = "largest |φ(free wheel, Fig. 7) - φ(clamped, Fig. 10)| over the run [deg]"
    free, clamped = "fig7-open-loop", "fig10-open-loop-clamped"
    why = _missing(comparison, free, clamped)
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    a, b = _runs(comparison, free), _runs(comparison, clamped)
    phi0 = comparison.scenarios[free].phi0_rad
    bar = LITTLE_DIFFERENCE_FRACTION * abs(math.pi - phi0) * _DEG
    diff, peak_free, peak_clamped, passes = {}, {}, {}, {}
    for name in [n for n in a if n in b]:
        ta, tb = a[name], b[name]
        if ta is None or tb is None:
            diff[name] = peak_free[name] = peak_clamped[name] = passes[name] = None
            continue
        n = min(len(ta), len(tb))
        diff[name] = float(np.max(np.abs(ta.phi[:n] - tb.phi[:n]))) * _DEG
        peak_free[name], peak_clamped[name] = float(np.max(ta.phi)) * _DEG, float(np.max(tb.phi)) * _DEG
        passes[name] = diff[name] <= bar
    verdict, note = _verdict_by_reference(comparison, passes)
    ref = comparison.reference
    p = comparison.params.plant
    m11 = p.Iw + p.rw**2 * (p.mw + p.mf)
    m22 = p.If + p.mf * p.rf**2
    m12 = p.mf * p.rw * p.rf
    lin = {}
    for clamp in (False, True):
        lin[clamp] = _hanging_damping(comparison.params, clamped=clamp)[1]
    explanation = (f"Little difference is taken to mean at most {LITTLE_DIFFERENCE_FRACTION:.0%} of the "
                   f"{abs(math.pi - phi0) * _DEG:.0f}° swing ({bar:.3g}°, a sixteenth of the height of the paper's "
                   f"0-4 rad axis); more is plainly visible between the two plots. `{ref}` differs by up to "
                   f"{_fmt(diff.get(ref), '.3g')}°: it swings to {_fmt(peak_free.get(ref), '.4g')}° free and "
                   f"{_fmt(peak_clamped.get(ref), '.4g')}° clamped. Clamping the wheel removes its reaction: the "
                   f"frame's inertia about the axle at the bottom rises from M22 - M12²/M11 = "
                   f"{m22 - m12**2 / m11:.3g} to M22 = {m22:.3g} kg m², so it swings slower (linearised about "
                   "φ = π: "
                   f"{lin[False]:.2f} rad/s free, {lin[True]:.2f} rad/s clamped) and falls out of step with the free "
                   "response within a swing." + note)
    return _claim(cid, claim, where, quantity, diff, verdict, explanation,
                  [("highest pitch, free wheel (Fig. 7) [deg]", peak_free),
                   ("highest pitch, clamped (Fig. 10) [deg]", peak_clamped)])
