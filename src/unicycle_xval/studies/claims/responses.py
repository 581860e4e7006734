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
    _params_of, _runs, _short, _verdict_by_reference, combine, reading, run_model)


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
    off_ref = None if final[ref] is None else abs((final[ref] - 180.0 + 180.0) % 360.0 - 180.0)
    robust = [reading("distance from 180° at the end", off_ref, REST_PHI_DEG, 0.1, 5.0, holds_if="below", unit="°"),
              reading("turn rate at the end", rate[ref], REST_RATE_DEG_S, 0.1, 5.0, holds_if="below", unit="°/s")]
    explanation = (f"At rest at 180° is taken to mean the pitch ends within {REST_PHI_DEG:g}° of 180° (the 1° "
                   "within "
                   f"which the suite calls the closed loop upright) turning slower than {REST_RATE_DEG_S:g}°/s, at "
                   f"the end of the {_duration(comparison, sc):g} s run (Fig. 7 spans 5 s). `{ref}` ends at "
                   f"{_fmt(final[ref], '.2f')}°, turning at {_fmt(rate[ref], '.2g')}°/s." + note)
    return _claim(cid, claim, where, quantity, final, verdict, explanation,
                  [("|phi_dot| at the end of the run [deg/s]", rate)], robust)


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
    robust = [reading("damping ratio about the hanging equilibrium", zeta["lagrange"], HIGHLY_DAMPED_ZETA, 0.3, 1.0,
                      holds_if="above")]
    explanation += (" This judges the paper's wording (what highly damped means in control engineering) against "
                    "the model; the response the paper plots in Fig. 7 rings as the model's does.")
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
        over_bar = math.exp(-math.pi * 0.3 / math.sqrt(1 - 0.3**2))  # the most a reading of 0.3 allows
        robust.append(reading("first swing past 180° as a fraction of the travel", frac[ref], bar_over, 0.0,
                              over_bar, holds_if="below", spec=".2%"))
        ok = lin_ok and traj_verdict == "holds"
        if traj_verdict == "not checkable":
            ok = lin_ok
    else:
        ok = lin_ok
        explanation += " The comparison has no `fig7-open-loop` run, so only the linearisation is judged."
    return _claim(cid, claim, where, quantity, zeta, "holds" if ok else "contradicted", explanation, details,
                  robust)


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
    depth = None if u0[ref] is None else -u0[ref] / c.u_max
    robust = [reading("first control sample as a fraction of -u_max", depth, 1.0 - 1e-12, 0.9, 1.0, holds_if="above",
                      spec=".4g")]
    return _claim(cid, claim, where, quantity, u0, verdict, explanation,
                  [("time the control signal stays saturated from the start [s]", stretch),
                   ("largest control signal after the start [V]", peak)], robust)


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
    robust = [reading("overshoot as a fraction of the initial tilt",
                      None if over[ref] is None else over[ref] / phi0_deg, MINIMAL_OVERSHOOT_FRACTION, 0.01, 0.20,
                      holds_if="below", spec=".2%"),
              reading("2 % settling time", settle[ref], FAST_SETTLING_S, 0.5, 2.0, holds_if="below", unit=" s")]
    return _claim(cid, claim, where, quantity, over, verdict, explanation + note,
                  [("2 % settling time [s]", settle), ("pitch at the end of the run [deg]", final)], robust)


def _ring_time(traj: Trajectory, band: float) -> float:
    """When the pitch stays within ``band`` of the hanging position for good [s] (the run's end if it never does:
    then a lower bound)."""
    off = np.abs((traj.phi - math.pi + math.pi) % (2 * math.pi) - math.pi)
    outside = np.nonzero(off > band)[0]
    return float(traj.t[0]) if outside.size == 0 else float(traj.t[min(int(outside[-1]) + 1, len(traj.t) - 1)])


#: "Little difference" by each standard comparison of two responses: (what, the reading's range as (lo, hi)).
RING_RATIO, RING_RATIO_RANGE = 1.25, (1.1, 2.0)


def _little_difference(comparison: Comparison) -> dict[str, Any]:
    cid = "fig10-little-difference"
    claim = "There is little difference in the pitch angle response between here and the unconstrained response"
    where = "Fig. 10 caption (against Fig. 7)"
    quantity = "largest |φ(free wheel, Fig. 7) - φ(clamped, Fig. 10)| over the run [deg]"
    free, clamped = "fig7-open-loop", "fig10-open-loop-clamped"
    why = _missing(comparison, free, clamped)
    why = why or _short(comparison, free, clamped)
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    a, b = _runs(comparison, free), _runs(comparison, clamped)
    phi0 = comparison.scenarios[free].phi0_rad
    travel = abs(math.pi - phi0) * _DEG
    bar = LITTLE_DIFFERENCE_FRACTION * travel
    band = 0.02 * abs(math.pi - phi0)  # ringing: until the pitch stays within 2 % of the travel of 180 deg
    measures = ("largest", "rms", "peak", "ring")
    values: dict[str, dict[str, float | None]] = {m: {} for m in measures}
    ring_free, ring_clamped, passes = {}, {}, {}
    for name in [n for n in a if n in b]:
        ta, tb = a[name], b[name]
        if ta is None or tb is None:
            for m in measures:
                values[m][name] = None
            ring_free[name] = ring_clamped[name] = passes[name] = None
            continue
        n = min(len(ta), len(tb))
        d = np.abs(ta.phi[:n] - tb.phi[:n]) * _DEG
        values["largest"][name] = float(np.max(d))
        values["rms"][name] = float(np.sqrt(np.mean(d**2)))
        values["peak"][name] = abs(float(np.max(ta.phi)) - float(np.max(tb.phi))) * _DEG
        ring_free[name], ring_clamped[name] = _ring_time(ta, band), _ring_time(tb, band)
        short, long_ = sorted((ring_free[name], ring_clamped[name]))
        values["ring"][name] = long_ / short if short > 0 else None
        passes[name] = values["largest"][name] <= bar
    ref = comparison.reference
    lo, hi = 0.05 * travel, 0.30 * travel
    robust = [reading("largest pointwise difference", values["largest"].get(ref), bar, lo, hi, holds_if="below",
                      unit="°"),
              reading("RMS difference", values["rms"].get(ref), bar, lo, hi, holds_if="below", unit="°"),
              reading("difference of the highest pitch (the first swing)", values["peak"].get(ref), bar, lo, hi,
                      holds_if="below", unit="°"),
              reading("ratio of the two ringing times", values["ring"].get(ref), RING_RATIO, *RING_RATIO_RANGE,
                      holds_if="below", spec=".3g")]
    verdict = combine({r["reading"]: r["holds"] for r in robust})
    _, note = _verdict_by_reference(comparison, passes)
    p = comparison.params.plant
    m11 = p.Iw + p.rw**2 * (p.mw + p.mf)
    m22 = p.If + p.mf * p.rf**2
    m12 = p.mf * p.rw * p.rf
    lin = {clamp: _hanging_damping(comparison.params, clamped=clamp)[1] for clamp in (False, True)}
    said = {True: "little", False: "not little", None: "no answer"}
    explanation = (f"Little difference is judged by four standard comparisons of two responses, each against "
                   f"{LITTLE_DIFFERENCE_FRACTION:.0%} of the {travel:.0f}° swing ({bar:.3g}°, a sixteenth of the "
                   f"height of the paper's 0-4 rad axis) or, for the ringing, a ratio of {RING_RATIO:g}: mixed when "
                   f"they disagree. `{ref}`: largest difference {_fmt(values['largest'].get(ref), '.3g')}° "
                   f"({said[robust[0]['holds']]}), RMS {_fmt(values['rms'].get(ref), '.3g')}° "
                   f"({said[robust[1]['holds']]}), highest pitch {_fmt(values['peak'].get(ref), '.3g')}° apart "
                   f"({said[robust[2]['holds']]}); it rings (until within {band * _DEG:.2g}° of 180° for good) "
                   f"{_fmt(ring_free.get(ref), '.3g')} s free and {_fmt(ring_clamped.get(ref), '.3g')} s clamped, a "
                   f"ratio of {_fmt(values['ring'].get(ref), '.3g')} ({said[robust[3]['holds']]}). The first swings "
                   "are alike; the clamped frame swings slower and longer. Clamping the wheel removes its reaction: "
                   f"the frame's inertia about the axle at the bottom rises from M22 - M12²/M11 = "
                   f"{m22 - m12**2 / m11:.3g} to M22 = {m22:.3g} kg m², so it swings slower (linearised about "
                   f"φ = π: {lin[False]:.2f} rad/s free, {lin[True]:.2f} rad/s clamped) and falls out of step with "
                   "the free response within a swing. By the largest difference alone:" + note)
    return _claim(cid, claim, where, quantity, values["largest"], verdict, explanation,
                  [("RMS |φ(free) - φ(clamped)| [deg]", values["rms"]),
                   ("|highest pitch free - clamped| [deg]", values["peak"]),
                   ("ringing time, free wheel (Fig. 7) [s]", ring_free),
                   ("ringing time, clamped (Fig. 10) [s]", ring_clamped),
                   ("ratio of the ringing times", values["ring"])], robust)


#: "Observable in the damping": removing the friction changes the late swing (the run's second half) by at least
#: this fraction, and the range of readings.
OBSERVABLE_FRACTION, OBSERVABLE_RANGE = 0.10, (0.05, 0.50)


def _late_swing(traj: Trajectory) -> tuple[float, float]:
    """(largest |φ - π| [deg], peak-to-peak x [mm]) over the second half of a fall: what damping leaves."""
    late = traj.t >= traj.t[-1] / 2
    return (float(np.max(np.abs(traj.phi[late] - math.pi))) * _DEG, float(np.ptp(traj.x[late])) * 1e3)


def _friction_observable(comparison: Comparison) -> dict[str, Any]:
    cid = "fig7-friction-observable"
    claim = ("The effects of both the linear and the rotational friction are observable in the damping of φ and x "
             "respectively")
    where = "Sec. 6.1, Fig. 7"
    quantity = "change of the late swing when the friction is removed (fraction)"
    sc = "fig7-open-loop"
    why = _missing(comparison, sc)
    why = why or _short(comparison, sc)
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    scenario, ref = comparison.scenarios[sc], comparison.reference
    params = _params_of(comparison, ref, sc)
    base = _late_swing(comparison.references[sc])
    change: dict[str, float | None] = {}
    swings = {"as in use": base}
    for key, name in (("mu_theta", "translational μθ"), ("mu_phi", "rotational μφ")):
        if getattr(params.plant, key) == 0.0:
            change[f"{name} on φ"] = change[f"{name} on x"] = None
            continue
        without = _late_swing(run_model(ref, scenario, params.replace(plant={key: 0.0})))
        swings[f"without {name}"] = without
        for i, q in enumerate(("φ", "x")):
            change[f"{name} on {q}"] = abs(without[i] - base[i]) / base[i] if base[i] > 0 else None
    lo, hi = OBSERVABLE_RANGE
    # The sentence pairs them "respectively": the linear (translational, μθ) in φ, the rotational (μφ) in x.
    robust = [reading("μθ (translational) observable in the damping of φ", change.get("translational μθ on φ"),
                      OBSERVABLE_FRACTION, lo, hi, holds_if="above", spec=".1%"),
              reading("μφ (rotational) observable in the damping of x", change.get("rotational μφ on x"),
                      OBSERVABLE_FRACTION, lo, hi, holds_if="above", spec=".1%")]
    verdict = combine({r["reading"]: r["holds"] for r in robust})
    explanation = (f"Observable in the damping is taken to mean that removing the friction changes the late swing "
                   f"(the second half of the {_duration(comparison, sc):g} s fall: the largest |φ - 180°| and the "
                   f"peak-to-peak x) by at least {OBSERVABLE_FRACTION:.0%}, each on `{ref}`'s own runs. The sentence "
                   "pairs them respectively: the linear (translational, μθ, rolling resistance) friction in φ and the "
                   "rotational (μφ, bearing) friction in x. Removing μθ changes φ's late swing by "
                   f"{_fmt(change.get('translational μθ on φ'), '.1%')} and x's by "
                   f"{_fmt(change.get('translational μθ on x'), '.1%')}; removing μφ changes φ's by "
                   f"{_fmt(change.get('rotational μφ on φ'), '.1%')} and x's by "
                   f"{_fmt(change.get('rotational μφ on x'), '.1%')}. In the equations μφ acts on φ and μθ on the "
                   "wheel, so the natural pairing is the other way round; μφ damps both, being the larger.")
    return _claim(cid, claim, where, quantity, change, verdict, explanation,
                  [(f"late swing {what}: largest |φ - 180°| [deg]", {"": v[0]}) for what, v in swings.items()]
                  + [(f"late swing {what}: peak-to-peak x [mm]", {"": v[1]}) for what, v in swings.items()], robust)


#: "The linear translation can be observed": the axle travels at least this far during the fall [mm] (Fig. 7's x
#: axis spans tenths of a metre), and the range of readings.
TRAVEL_MM, TRAVEL_RANGE_MM = 10.0, (1.0, 50.0)


def _moves_whilst_resting(comparison: Comparison) -> dict[str, Any]:
    cid = "fig7-moves-whilst-resting"
    claim = "The linear translation of the frame can also be observed as it moves whilst coming to a rest"
    where = "Sec. 6.1, Fig. 7"
    quantity = "largest |x| during the fall [mm]"
    sc = "fig7-open-loop"
    why = _missing(comparison, sc)
    why = why or _short(comparison, sc)
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    travel, end_speed, passes = {}, {}, {}
    for name, traj in _runs(comparison, sc).items():
        if traj is None:
            travel[name] = end_speed[name] = passes[name] = None
            continue
        travel[name] = float(np.max(np.abs(traj.x - traj.x[0]))) * 1e3
        end_speed[name] = abs(float(np.gradient(traj.x, traj.t)[-1])) * 1e3
        passes[name] = travel[name] >= TRAVEL_MM
    verdict, note = _verdict_by_reference(comparison, passes)
    ref = comparison.reference
    robust = [reading("largest axle travel", travel.get(ref), TRAVEL_MM, *TRAVEL_RANGE_MM, holds_if="above",
                      unit=" mm")]
    explanation = (f"Observed is taken to mean that the axle travels at least {TRAVEL_MM:g} mm (a visible fraction "
                   f"of Fig. 7's x axis) while the frame falls and comes to rest. `{ref}` travels up to "
                   f"{_fmt(travel.get(ref), '.3g')} mm and ends moving at {_fmt(end_speed.get(ref), '.2g')} mm/s: the "
                   "wheel rolls as the frame swings (their coupling M12 = mf rw rf cos φ) and stops as the swing "
                   "dies out." + note)
    return _claim(cid, claim, where, quantity, travel, verdict, explanation,
                  [("axle speed at the end of the run [mm/s]", end_speed)], robust)


#: "Then increases to the values shown in the graph": after it leaves the limit the control signal never returns
#: to saturation and ends within this fraction of u_max of zero, with the range of readings.
SHOWN_FRACTION, SHOWN_RANGE = 0.10, (0.02, 0.30)


def _control_increases(comparison: Comparison) -> dict[str, Any]:
    cid = "fig8-control-increases"
    claim = "The control signal actually starts at -100 V, where it is saturated, and then increases to the values " \
            "shown in the graph"
    where = "Sec. 6.2, Fig. 8"
    quantity = "largest |u| after the first second [V]"
    sc = "fig8-closed-loop"
    why = _missing(comparison, sc)
    why = why or _short(comparison, sc)
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    late_u, resaturates, passes = {}, {}, {}
    for name, traj in _runs(comparison, sc).items():
        if traj is None:
            late_u[name] = resaturates[name] = passes[name] = None
            continue
        u_max = _params_of(comparison, name, sc).controller.u_max
        at = np.abs(traj.u) >= u_max * (1 - 1e-12)
        left = int(np.argmin(at)) if at[0] and not np.all(at) else 0
        resaturates[name] = float(np.count_nonzero(at[left:]))
        late = traj.t >= min(FAST_SETTLING_S, traj.t[-1] / 2)
        late_u[name] = float(np.max(np.abs(traj.u[late])))
        rises = bool(at[0]) and left > 0 and traj.u[left] > traj.u[0]
        passes[name] = rises and resaturates[name] == 0 and late_u[name] <= SHOWN_FRACTION * u_max
    _, note = _verdict_by_reference(comparison, passes)
    ref = comparison.reference
    u_max = _params_of(comparison, ref, sc).controller.u_max
    robust = [reading("largest |u| after the first second, as a fraction of u_max",
                      None if late_u.get(ref) is None else late_u[ref] / u_max, SHOWN_FRACTION, *SHOWN_RANGE,
                      holds_if="below", spec=".2%"),
              reading("samples at the limit after first leaving it", resaturates.get(ref), 0.0, 0.0, 10.0,
                      holds_if="below", spec=".0f")]
    traj = comparison.references[sc]
    at = np.abs(traj.u) >= u_max * (1 - 1e-12)
    rises = bool(at[0]) and not bool(np.all(at)) and traj.u[int(np.argmin(at))] > traj.u[0]
    verdict = combine({r["reading"]: r["holds"] for r in robust}) if rises else "contradicted"
    explanation = (f"Holds when the signal leaves -{u_max:g} V upwards, never saturates again, and after the first "
                   f"second stays within {SHOWN_FRACTION:.0%} of the range (mixed when only one of the two holds; Fig. "
                   "8 shows only part of the y axis, "
                   f"around zero). `{ref}` is at the limit for {_fmt(resaturates.get(ref), '.0f')} samples after "
                   f"leaving it and within {_fmt(late_u.get(ref), '.3g')} V after the first second." + note)
    return _claim(cid, claim, where, quantity, late_u, verdict, explanation,
                  [("samples at the limit after first leaving it", resaturates)], robust)
