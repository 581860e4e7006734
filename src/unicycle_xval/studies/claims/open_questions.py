"""Claims of the paper's Section 7.2 (its open questions): the rider's mass, the sensor's delay, the hub's
friction.
"""

from __future__ import annotations

import functools
import math
from typing import Any, Mapping, Sequence

import numpy as np

from ...analysis.closedloop import RECOVERY_RESOLUTION_DEG, RECOVERY_RUN_S, recovery_angle, recovery_run
from ...core.params import Params
from ...judge.results import Comparison
from ...core.scenarios import SCENARIOS
from ...judge.metrics import scenario_figures
from .common import (
    _DEG, _claim, _figures, _fmt, _list, _not_checkable, _own_runs_refused, _runs, _spectral_radius, combine,
    lower_gain_margin, reading, rider_masses, run_model)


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


#: The rider claim's delayed run: the IMU at 300 Hz with each sample this late [s] (the suite's fig14-imu-delay),
#: from a tilt every rider mass's saturated loop can lift [deg].
RIDER_DELAY_S, RIDER_TILT_DEG = 0.005, -5.0


def unstable_mass(base: Params, *, upto: float = 20.0) -> float | None:
    """The least frame mass [kg] (to 0.1 %) at which the clamped upright loop of ``base``'s PD is unstable
    (spectral radius >= 1), searched up to ``upto`` times ``base``'s mf; None when it is stable throughout."""
    def unstable(mf: float) -> bool:
        return _spectral_radius(base.replace(plant={"mf": mf})) >= 1.0

    lo, hi = base.plant.mf, base.plant.mf * upto
    if unstable(lo):
        return lo
    if not unstable(hi):
        return None
    while hi - lo > 1e-3 * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return hi


def _overshoot_change(a: float | None, b: float | None, *, refused: bool) -> float | None:
    """The relative fall of the overshoot from ``a`` to ``b`` [deg] (positive: better); a loop that no longer
    settles (None) is the worst there is: -1 when ``b`` does not settle, +1 when only ``a`` does not."""
    if refused:
        return None
    if b is None or a is None:
        return None if a is None and b is None else (-1.0 if b is None else 1.0)
    return (a - b) / max(a, b, 1e-12)


def rider_mass_claim(base: Params, extras: Sequence[float] | None = None, recovery: bool = True
                     ) -> dict[str, Any]:
    """The rider-mass claim, which needs only the parameters (no trajectory of the run): the slowest claim (the
    recovery bisection, about 7 s), so that a run may compute it on another core while it draws its report.

    The sentence names stability and, before it, "as little overshoot as possible so that the rider does not react":
    each measure of both is judged for whether it improves as mf grows (the lower gain margin, the decay rate, the
    recoverable tilt; the delay margin and the overshoot with the IMU's delay), and the verdict is mixed where they
    disagree. ``extras``: the masses added to the frame [kg] (default: :func:`rider_masses`, relative to the frame in
    use). A mass whose plant the reference cannot resolve has no figure for the runs (None), and says why."""
    from ..study import linear_delay_margin, variant

    cid, claim, where, quantity = _RIDER
    masses = rider_masses(base.plant.mf) if extras is None else [base.plant.mf + e for e in extras]
    margin, margin_free, rho, decay, angle, small_over = {}, {}, {}, {}, {}, {}
    delay_margin, delayed_over = {}, {}
    refused: dict[str, str] = {}
    for mf in masses:
        key = f"mf = {mf:g} kg"
        params = base.replace(plant={"mf": mf})
        margin[key] = lower_gain_margin(params)
        rho[key] = _spectral_radius(params)
        margin_free[key] = lower_gain_margin(params, clamped=False)
        decay[key] = -math.log(rho[key]) / params.controller.dt
        delay_margin[key] = linear_delay_margin(params) if rho[key] < 1 else 0.0
        try:
            delayed_over[key] = _clamped_overshoot("lagrange", variant(params, "delay", RIDER_DELAY_S),
                                                   RIDER_TILT_DEG)
            if recovery:
                angle[key] = recovery_angle(params, "free-paper")
                ok, phi = recovery_run(params, "free-paper", math.radians(5.0))
                small_over[key] = (max(0.0, float(-np.min(phi))) * _DEG) if ok and phi is not None else None
        except ValueError as exc:  # the reference refuses this plant: not checkable, not "no recovery"
            refused[key] = " ".join(str(exc).split())
            angle[key] = small_over[key] = delayed_over[key] = None
    keys = list(margin)
    # Each measure is compared where the upright loop is stable (the lightest to the heaviest stable frame):
    # whether a rider makes the loop unstable at all is a measure of its own.
    stable = [k for k in keys if rho[k] < 1.0]
    first, last = (stable[0], stable[-1]) if len(stable) > 1 else (keys[0], keys[-1])

    def change(values: Mapping[str, float | None], better: str) -> float | None:
        """The relative change from the lightest to the heaviest frame, positive when it is for the better."""
        a, b = values.get(first), values.get(last)
        if a is None or b is None:
            return None
        scale = max(abs(a), abs(b), 1e-12)
        return (b - a) / scale if better == "up" else (a - b) / scale

    measures = {"lower gain margin": change(margin, "up"), "decay rate of the slowest mode": change(decay, "up"),
                "delay margin": change(delay_margin, "up"),
                f"overshoot from {RIDER_TILT_DEG:g}° with a {RIDER_DELAY_S * 1e3:g} ms IMU delay": _overshoot_change(
                    delayed_over.get(first), delayed_over.get(last), refused=first in refused or last in refused)}
    if recovery:
        measures["recoverable tilt"] = change(angle, "up")
    robust = [reading(f"{m}: relative change for the better from {first} to {last}", v, 0.0, 0.0, 0.05,
                      holds_if="above", spec=".2%") for m, v in measures.items()]
    parts = {r["reading"]: (None if r["measured"] is None else r["measured"] > 0) for r in robust}
    parts["the upright loop stays stable at every rider mass"] = len(stable) == len(keys)
    verdict = combine(parts)
    better = [m for m, v in measures.items() if v is not None and v > 0]
    worse = [m for m, v in measures.items() if v is not None and v <= 0]
    if len(stable) < len(keys):
        worse.append(f"stability itself (unstable at {', '.join(k for k in keys if k not in stable)})")
    limit = unstable_mass(base)
    c = base.controller
    kt = c.Kp * c.torque_per_volt
    explanation = (f"The sentence says a heavier frame improves stability, after asking for \"as little overshoot as "
                   "possible so that the rider does not react to the overshoot\": both are judged, each measure by "
                   f"whether it is better at {last} than at {first}, the heaviest frame whose upright loop is "
                   "stable and the lightest (mixed where they disagree); that the loop stays stable is one more "
                   "measure. The upright loop "
                   f"(clamped rig, linearised with the {c.rate_hz:g} Hz discrete PD and the zero-order hold): the "
                   f"lower gain margin goes from {margin[first]:.3g} to {margin[last]:.3g}"
                   + (" (below 1: unstable as tuned)" if margin[last] < 1 else "")
                   + f", the decay rate from {decay[first]:.3g} to {decay[last]:.3g} 1/s, the delay margin from "
                   f"{_fmt(delay_margin[first] * 1e3 if delay_margin[first] else None)} to "
                   f"{_fmt(delay_margin[last] * 1e3 if delay_margin[last] else None)} ms; the overshoot of the clamped "
                   f"loop from {RIDER_TILT_DEG:g}° with the IMU at 300 Hz, {RIDER_DELAY_S * 1e3:g} ms late, from "
                   f"{_fmt(delayed_over[first], '.3g')}° to {_fmt(delayed_over[last], '.3g')}°"
                   + (f", the recoverable tilt (free wheel, `lagrange`, {RECOVERY_RUN_S:g} s runs, to "
                      f"{RECOVERY_RESOLUTION_DEG:g}°) from {_fmt(angle[first])}° to {_fmt(angle[last])}°"
                      if recovery else "")
                   + ". Better: " + (", ".join(better) or "none") + "; worse: " + (", ".join(worse) or "none") + ". "
                   f"Only mf changes (a passive rider: If and rf as in use). What is solid: diminished feedback is "
                   f"smaller gain, and this plant is unstable without feedback (Kp·τ/u = {kt:.0f} N m/rad against "
                   f"the gravity stiffness mf rf g = {base.plant.rf * base.plant.g * masses[0]:.0f} N m/rad at "
                   f"{masses[0]:g} kg), so "
                   + (f"from mf = {limit:.4g} kg ({limit / base.plant.mf:.3g} times the frame) a passive rider makes "
                      "the upright loop unstable." if limit is not None else
                      "no mass up to 20 times the frame makes the loop unstable."))
    if refused:
        explanation += (" Not checkable at " + "; ".join(f"{k} ({why})" for k, why in refused.items())
                        + ": its runs are not judged.")
    if recovery and any(v is not None for v in small_over.values()):
        explanation += (" The overshoot past upright from 5° (where recovered; — where not) is "
                        + _list(small_over, "°", ".2g") + ".")
    details: list[tuple[str, Mapping[str, Any]]] = [
        ("lower gain margin, free wheel (the same static limit)", margin_free),
        ("closed-loop spectral radius, clamped rig (< 1: stable)", rho),
        ("decay rate of the slowest closed-loop mode, -ln(ρ)/h [1/s]", decay),
        ("delay margin, clamped rig [s]", delay_margin),
        (f"overshoot from {RIDER_TILT_DEG:g}°, clamped, IMU at 300 Hz + {RIDER_DELAY_S * 1e3:g} ms [deg]",
         delayed_over),
        ("least frame mass at which the upright loop is unstable [kg]", {"": limit})]
    if recovery:
        details += [("largest initial tilt recovered from, free wheel [deg]", angle),
                    ("overshoot past upright from 5°, free wheel [deg]", small_over)]
    return _claim(cid, claim, where, quantity, margin, verdict, explanation, details, robust)


#: "Significantly more overshoot": at least this many times the overshoot of the ideal sensor, and the range of
#: readings (a fifth more is visible on a plot; five times is unmistakable).
SIGNIFICANT_RATIO, SIGNIFICANT_RANGE = 2.0, (1.2, 5.0)
#: The delays of the delay claim [s]: 0 to 60 ms in 2.5 ms steps, at the IMU's 300 Hz (the stable ones are used).
DELAY_SWEEP_S = tuple(i * 0.0025 for i in range(25))
#: The cogging amplitudes of the cogging claim, as fractions of the motor's full-scale torque.
COGGING_SWEEP = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2)


@functools.lru_cache(maxsize=256)
def _clamped_overshoot(simulator: str, params: Params, phi0_deg: float | None = None) -> float | None:
    """The overshoot [deg] of the clamped loop of Fig. 14 (:mod:`..study`'s scenario, from -30 deg or from
    ``phi0_deg``); None when the loop does not settle (it falls or keeps swinging). A function of its inputs
    alone (each run on a plant built for it), so kept: the delay, IMU and cogging claims share their ideal run."""
    import dataclasses

    from ..study import SCENARIO, decays

    sc = SCENARIOS[SCENARIO]
    if phi0_deg is not None:
        sc = dataclasses.replace(sc, phi0_rad=math.radians(phi0_deg))
    traj = run_model(simulator, sc, params)
    if not decays(traj):
        return None
    return scenario_figures(traj, sc, params)["peak_overshoot_deg"] or 0.0


def _first_reaching(xs: Sequence[float], ys: Sequence[float | None], level: float) -> float | None:
    """The least x at which y reaches ``level`` (linear between samples), None if it never does."""
    for (x0, y0), (x1, y1) in zip(zip(xs, ys), zip(xs[1:], ys[1:])):
        if y0 is not None and y0 >= level:
            return x0
        if y0 is not None and y1 is not None and y1 >= level:
            return x0 + (x1 - x0) * (level - y0) / (y1 - y0)
    return xs[-1] if ys and ys[-1] is not None and ys[-1] >= level else None


def _delay_sweep(comparison: Comparison) -> tuple[list[float], list[float | None], float]:
    """(delays [s], overshoot at each with the IMU at 300 Hz [deg], the ideal sensor's overshoot [deg]) on the
    reference; the sweep stops at the first delay whose loop does not settle."""
    from ..study import variant

    ref, params = comparison.reference, comparison.params
    ideal = _clamped_overshoot(ref, params)
    delays, over = [], []
    for d in DELAY_SWEEP_S:
        o = _clamped_overshoot(ref, variant(params, "delay", d))
        delays.append(d)
        over.append(o)
        if o is None:
            break
    return delays, over, ideal


_DELAY_CLAIM = ("delay-adds-overshoot",
                "The physical system has a time delay in the control system ... This would add phase lag in the "
                "control system leading to more overshoot in the response", "Sec. 7.2 (Figs. 12, 14)",
                "overshoot of the clamped -30° loop against the IMU's delay (300 Hz) [deg]")
_IMU_CLAIM = ("imu-300hz-delay-source", "The most likely source of this time delay is the IMU. The IMU operates at "
              "300 Hz", "Sec. 7.2",
              "overshoot of the clamped -30° loop, IMU at 300 Hz without delay / ideal sensor")


def _delay_overshoot(comparison: Comparison) -> dict[str, Any]:
    cid, claim, where, quantity = _DELAY_CLAIM
    why = _own_runs_refused(comparison, "fig14-clamped-30deg",
                            f"Fig. 14's clamped loop at up to {len(DELAY_SWEEP_S)} delays, 5 s each")
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    delays, over, ideal = _delay_sweep(comparison)
    if not ideal:
        return _not_checkable(cid, claim, where, quantity, "the clamped loop without delay does not overshoot or "
                              "does not settle on these parameters: there is no overshoot to grow")
    stable = [(d, o) for d, o in zip(delays, over) if o is not None]
    seq = [o for _, o in stable]
    rising = len(seq) > 1 and all(b >= a - 1e-3 for a, b in zip(seq, seq[1:])) and seq[-1] > seq[0]
    ratio = max(seq) / ideal
    robust = [reading("largest overshoot over the stable delays / the ideal sensor's", ratio, SIGNIFICANT_RATIO,
                      *SIGNIFICANT_RANGE, holds_if="above", spec=".3g")]
    reach = {f"{k:g}x": _first_reaching([d * 1e3 for d, _ in stable], [o / ideal for o in seq], k)
             for k in (1.2, 1.5, 2.0, 5.0)}
    limit = delays[-1] if over[-1] is None else None
    verdict = combine({"more delay, more overshoot": rising, "significantly more": robust[0]["holds"]})
    ref = comparison.reference
    explanation = (f"The claim names a direction (more delay, more overshoot) and the size the physical system shows "
                   f"(\"significantly more overshoot\"), without a delay. On `{ref}`'s own runs of Fig. 14's clamped "
                   f"-30° loop with the IMU at 300 Hz and delays of 0 to {stable[-1][0] * 1e3:.1f} ms in 2.5 ms steps"
                   + (f" (at {limit * 1e3:.1f} ms the loop no longer settles)" if limit is not None else "")
                   + f", the overshoot {'rises with the delay' if rising else 'does not rise steadily'}, from "
                   f"{seq[0]:.3g}° to {seq[-1]:.3g}° (ideal sensor {ideal:.3g}°). Significantly more is taken to "
                   f"mean {SIGNIFICANT_RATIO:g} times the ideal sensor's: reached from a delay of "
                   f"{_fmt(reach['2x'], '.3g')} ms (1.5 times from {_fmt(reach['1.5x'], '.3g')} ms, 5 times from "
                   f"{_fmt(reach['5x'], '.3g')} ms; — where never within the stable delays). A delay that size is "
                   "what it takes; the paper does not state one.")
    details: list[tuple[str, Mapping[str, Any]]] = [
        ("delay at which the overshoot reaches k times the ideal sensor's [ms]", reach)]
    if "fig14-imu-delay" in comparison.references:  # the suite's 5 ms scenario, every simulator
        a, b = _runs(comparison, "fig14-imu-delay"), _runs(comparison, "fig14-clamped-30deg")
        extra = {n: (None if a[n] is None or b.get(n) is None else
                     (_figures(comparison, "fig14-imu-delay", n, a[n])["peak_overshoot_deg"] or 0.0)
                     - (_figures(comparison, "fig14-clamped-30deg", n, b[n])["peak_overshoot_deg"] or 0.0))
                 for n in a if n in b}
        details.append(("overshoot with 5 ms minus without, every simulator (fig14-imu-delay) [deg]", extra))
    values = {f"{d * 1e3:.1f} ms": o for d, o in zip(delays, over)}
    return _claim(cid, claim, where, quantity, values, verdict, explanation, details, robust)


def _imu_source(comparison: Comparison) -> dict[str, Any]:
    cid, claim, where, quantity = _IMU_CLAIM
    why = _own_runs_refused(comparison, "fig14-clamped-30deg", "Fig. 14's clamped loop with and without the IMU")
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    from ..study import IMU_RATE_HZ, variant

    ref, params = comparison.reference, comparison.params
    ideal = _clamped_overshoot(ref, params)
    sampled = _clamped_overshoot(ref, variant(params, "delay", 0.0))
    if not ideal or sampled is None:
        return _not_checkable(cid, claim, where, quantity, "the clamped loop does not overshoot or does not settle "
                              "on these parameters")
    ratio = sampled / ideal
    robust = [reading("overshoot at 300 Hz / the ideal sensor's", ratio, SIGNIFICANT_RATIO, *SIGNIFICANT_RANGE,
                      holds_if="above", spec=".3g")]
    verdict = "holds" if robust[0]["holds"] else "contradicted"
    explanation = (f"Judged as a cause of the physical system's significantly more overshoot ({SIGNIFICANT_RATIO:g} "
                   f"times the ideal sensor's): the {IMU_RATE_HZ:g} Hz sampling alone, on `{ref}`'s own run of "
                   f"Fig. 14's clamped loop, gives {sampled:.3g}° against {ideal:.3g}° (a ratio of {ratio:.3g}): a "
                   f"sample held for 1/{IMU_RATE_HZ:g} s is on average {0.5e3 / IMU_RATE_HZ:.2g} ms old, far short "
                   "of the delay the delay claim finds it takes. The IMU may be the delay's source only through a "
                   "latency beyond its sampling (filtering, transmission), which the paper does not give.")
    return _claim(cid, claim, where, quantity, {"300 Hz": sampled, "ideal": ideal}, verdict, explanation,
                  robustness=robust)


def _coulomb_holds(comparison: Comparison) -> dict[str, Any]:
    cid = "coulomb-holds-unpowered"
    claim = ("The MICYCLE was unpowered, yet the Coulomb friction was sufficient to prevent the frame from toppling "
             "over in the pitch direction when undisturbed")
    where = "Sec. 7.2 (Fig. 9)"
    quantity = "hub torque needed to hold the unpowered frame, mf g rf sin φ [N m]"
    plant = comparison.params.plant
    phi9 = SCENARIOS["fig9-unpowered-hold"].phi0_rad
    needed = {f"{d:g}°": plant.mf * plant.g * plant.rf * math.sin(math.radians(d)) for d in (1, 2, 5, 10, 20, 30)}
    full = comparison.params.controller.tau_full_scale
    at9 = plant.mf * plant.g * plant.rf * abs(math.sin(phi9))
    explanation = (f"A property of the physical hub, which the paper does not measure: not checkable. The model says "
                   f"what the claim requires: to hold the frame at Fig. 9's tilt ({phi9 * _DEG:.3g}°, as the suite "
                   f"takes it) the hub's static friction must be at least mf g rf sin φ = {at9:.3g} N m "
                   f"({at9 / full:.0%} of the motor's {full:g} N m full-scale torque), and it grows with the tilt "
                   "(the values). The suite's `fig9-unpowered-hold` gives the hub 110 % of that by construction, so "
                   "it can never confirm the claim; it and `fig9-unpowered-topple` (90 %) check only that each "
                   "engine's friction holds and lets go where it should.")
    details: list[tuple[str, Mapping[str, Any]]] = []
    for sc in ("fig9-unpowered-hold", "fig9-unpowered-topple"):
        if sc in comparison.references:
            phi0 = comparison.scenarios[sc].phi0_rad
            moved = {n: (None if t is None else float(np.max(np.abs(t.phi - phi0))) * _DEG)
                     for n, t in _runs(comparison, sc).items()}
            details.append((f"largest |φ - φ0| in `{sc}` (the model's friction, by construction) [deg]", moved))
    return _not_checkable(cid, claim, where, quantity, explanation, needed, details)


_COGGING_CLAIM = ("cogging-causes-overshoot",
                  "It is possible that the overshoot seen in the physical system is the motor having just passed a "
                  "pole pair and thus overshooting until the next pole pair has been reached", "Sec. 7.2",
                  "overshoot of the clamped -30° loop against the hub's cogging amplitude [deg]")


def _cogging_overshoot(comparison: Comparison) -> dict[str, Any]:
    cid, claim, where, quantity = _COGGING_CLAIM
    why = _own_runs_refused(comparison, "fig14-clamped-30deg",
                            f"Fig. 14's clamped loop at {len(COGGING_SWEEP)} cogging amplitudes")
    if why:
        return _not_checkable(cid, claim, where, quantity, why)
    ref, params = comparison.reference, comparison.params
    full = params.controller.tau_full_scale
    over = {f"{f:.0%} of full scale": _clamped_overshoot(ref, params.replace(plant={"cogging_Nm": f * full}))
            for f in COGGING_SWEEP}
    ideal = over[f"{0:.0%} of full scale"]
    if not ideal:
        return _not_checkable(cid, claim, where, quantity, "the clamped loop without cogging does not overshoot or "
                              "does not settle on these parameters")
    ratios = [o / ideal for o in over.values() if o is not None]
    robust = [reading(f"largest overshoot with cogging up to {COGGING_SWEEP[-1]:.0%} of full scale / without",
                      max(ratios), SIGNIFICANT_RATIO, *SIGNIFICANT_RANGE, holds_if="above", spec=".3g")]
    verdict = "holds" if robust[0]["holds"] else "contradicted"
    explanation = (f"The hypothesis is judged as a cause of significantly more overshoot ({SIGNIFICANT_RATIO:g} times "
                   f"the loop's without cogging), with a cogging torque of the paper's 56 poles per turn from none to "
                   f"{COGGING_SWEEP[-1]:.0%} of the motor's {full:g} N m full-scale torque, on `{ref}`'s own runs of "
                   f"Fig. 14's clamped loop: the overshoot goes from {ideal:.3g}° to "
                   f"{_fmt(over[f'{COGGING_SWEEP[-1]:.0%} of full scale'], '.3g')}° (at most {max(ratios):.3g} "
                   "times). Cogging does push the frame past upright, more as it grows; the cogging amplitude of the "
                   "physical hub is not given.")
    if "fig14-coulomb-cogging" in comparison.references:
        explanation += (" With the hub's Coulomb friction as well (`fig14-coulomb-cogging`, 10 % and 3 % of full "
                        "scale) the friction holds the frame short of upright instead: the two act against each "
                        "other.")
    return _claim(cid, claim, where, quantity, over, verdict, explanation, robustness=robust)
