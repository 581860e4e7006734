"""What every claim is built from: the readings of the paper's words (each threshold with why), the claim record,
and the helpers that read a comparison's runs.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from ...analysis.closedloop import least_stabilising_gain, spectral_radius
from ...analysis.linear import continuous, damping_ratio, reference, smooth
from ...core.params import Params
from ...core.scenarios import SCENARIOS, Scenario
from ...core.trajectory import Trajectory
from ...judge.metrics import scenario_figures
from ...judge.results import Comparison

#: holds, contradicted; mixed: the measures the claim names disagree; not checkable: something is missing (a run,
#: or a property of the hardware the model cannot have: the explanation says what); inconsistent: the paper's own
#: statements disagree with each other.
CLAIM_VERDICTS = ("holds", "contradicted", "mixed", "not checkable", "inconsistent")
CLAIM_KEYS = ("id", "claim", "where", "quantity", "values", "verdict", "explanation", "robustness")

#: Every simulated figure of the paper (Figs. 7, 8, 10, 13, 14) spans 0-5 s: a claim about how a response ends
#: ("comes to a rest") is judged at the end of a run only if the run is that long.
PAPER_SPAN_S = 5.0
#: "Comes to a rest at 180 deg": the pitch ends within this of 180 deg [deg], the same 1 deg within which the suite
#: calls the closed loop upright (validity.UPRIGHT_RAD) ...
REST_PHI_DEG = 1.0
#: ... and turns slower than this [deg/s] (1 deg/s: a swing of that speed would be seen within a second).
REST_RATE_DEG_S = 1.0
#: "Highly damped": a damping ratio of at least 0.5 (generous: heavily damped usually means near 1, critical
#: damping). Below 0.5 a second-order system overshoots by more than 16 % and swings visibly more than once.
HIGHLY_DAMPED_ZETA = 0.5
#: "Minimal overshoot": at most 5 % of the initial tilt, the usual specification for a well-damped step response
#: (a second-order system with a damping ratio of 0.7).
MINIMAL_OVERSHOOT_FRACTION = 0.05
#: "Fast": settled (within 2 % of the initial tilt for good) within 1 s, the first fifth of the 5 s over which the
#: paper plots it: on Fig. 8's time axis the transient is over near the start.
FAST_SETTLING_S = 1.0
#: "Little difference" between two pitch responses: at most 10 % of the swing (150 deg from 30 deg to 180 deg),
#: 15 deg or 0.26 rad, a sixteenth of the height of the paper's 0-4 rad axis; more is plainly visible.
LITTLE_DIFFERENCE_FRACTION = 0.10
#: "More overshoot" with the delay: at least 10 % more than without it, and more than 0.01 deg (the closed-loop
#: simulators agree on the overshoot to about 0.001 deg).
MORE_OVERSHOOT_FRACTION, MORE_OVERSHOOT_DEG = 0.10, 0.01
#: "Prevents the frame from toppling": the unpowered frame moves less than 1 deg from where it was left ...
HOLD_DEG = 1.0
#: ... while without the hold it "topples": it leaves by more than 45 deg.
TOPPLE_DEG = 45.0
#: Rider masses added to the frame for the rider claim, in thirds of the frame's own mass: none, then 4/3, 8/3 and
#: 14/3 mf (on Table 1's 15 kg frame a 20, 40 and 70 kg rider), so that the claim means the same on any unicycle
#: (a 70 kg rider on a 2.5 kg frame is a plant the reference cannot resolve).
RIDER_EXTRA_THIRDS = (0, 4, 8, 14)


def rider_masses(mf: float) -> tuple[float, ...]:
    """The frame masses of the rider claim [kg] for a frame of ``mf`` [kg]: mf (1 + k/3) for k in
    :data:`RIDER_EXTRA_THIRDS` (exact on Table 1: 15, 35, 55, 85 kg)."""
    return tuple(mf + mf * k / 3 for k in RIDER_EXTRA_THIRDS)

_DEG = 180.0 / math.pi


# --- small helpers -------------------------------------------------------------------------------------------
def _num(value: Any) -> float | None:
    """A JSON number: a finite float, or None."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def reading(what: str, measured: float | None, used: float, lo: float, hi: float, *, holds_if: str,
            unit: str = "", spec: str = ".3g") -> dict[str, Any]:
    """One threshold of a claim and how far its verdict depends on it: the claim's words read as ``measured``
    ``holds_if`` ("below" or "above") a threshold, ``used`` the one the verdict takes and [``lo``, ``hi``] the
    range of readings a reader could reasonably take. The verdict flips where the threshold crosses ``measured``:
    ``statement`` says "holds for any threshold >= X" (or <= X), and whether the verdict is the same over the whole
    range (``robust``)."""
    assert holds_if in ("below", "above") and lo <= used <= hi, (what, lo, used, hi)
    out: dict[str, Any] = {"reading": what, "measured": _num(measured), "threshold": used, "range": [lo, hi],
                           "unit": unit, "holds_if": holds_if}
    if measured is None or not math.isfinite(measured):
        return {**out, "holds": None, "robust": None, "statement": f"{what}: no measured value"}
    fmt = lambda v: f"{v:{spec}}{unit}"  # noqa: E731
    holds = measured <= used if holds_if == "below" else measured >= used
    # below: holds for every threshold >= measured; above: for every threshold <= measured
    everywhere = measured <= lo if holds_if == "below" else measured >= hi
    nowhere = measured > hi if holds_if == "below" else measured < lo
    sign = ">=" if holds_if == "below" else "<="
    if everywhere:
        text = f"holds for every threshold in {fmt(lo)}-{fmt(hi)} (measured {fmt(measured)})"
    elif nowhere:
        text = f"contradicted for every threshold in {fmt(lo)}-{fmt(hi)} (measured {fmt(measured)})"
    else:
        text = (f"holds for a threshold {sign} {fmt(measured)}, contradicted otherwise: the verdict depends on the "
                f"reading within {fmt(lo)}-{fmt(hi)}")
    return {**out, "holds": holds, "robust": everywhere or nowhere, "statement": f"{what}: {text}"}


def _claim(cid: str, claim: str, where: str, quantity: str, values: Mapping[str, Any], verdict: str,
           explanation: str, details: Sequence[tuple[str, Mapping[str, Any]]] = (),
           robustness: Sequence[Mapping[str, Any]] = ()) -> dict[str, Any]:
    assert verdict in CLAIM_VERDICTS, verdict
    return {"id": cid, "claim": claim, "where": where, "quantity": quantity,
            "values": {k: _num(v) for k, v in values.items()}, "verdict": verdict, "explanation": explanation,
            "robustness": [dict(r) for r in robustness],
            "details": [{"quantity": q, "values": {k: _num(v) for k, v in vs.items()}} for q, vs in details]}


def _not_checkable(cid: str, claim: str, where: str, quantity: str, why: str,
                   values: Mapping[str, Any] | None = None,
                   details: Sequence[tuple[str, Mapping[str, Any]]] = ()) -> dict[str, Any]:
    return _claim(cid, claim, where, quantity, values or {}, "not checkable", why, details)


def combine(parts: Mapping[str, bool | None]) -> str:
    """The verdict of a claim that names several measures (name -> holds?): holds or contradicted when they agree,
    mixed when they disagree, not checkable when none answers."""
    known = [v for v in parts.values() if v is not None]
    if not known:
        return "not checkable"
    return "holds" if all(known) else ("contradicted" if not any(known) else "mixed")


def _runs(comparison: Comparison, scenario: str) -> dict[str, Trajectory | None]:
    """Simulator -> its trajectory on ``scenario`` (the reference first; None for a failed run); {} if not run."""
    if scenario not in comparison.references:
        return {}
    runs: dict[str, Trajectory | None] = {comparison.reference: comparison.references[scenario]}
    for r in comparison.results:
        if r.scenario == scenario and r.simulator != comparison.reference:
            runs[r.simulator] = r.trajectory if r.verdict != "failed" else None
    return runs


def _params_of(comparison: Comparison, simulator: str, scenario: str | None = None) -> Params:
    """The parameters ``simulator`` ran ``scenario`` with (its own, changed as the scenario's variant says)."""
    params = comparison.simulator_params.get(simulator, comparison.params)
    sc = comparison.scenarios.get(scenario) if scenario else None
    own = getattr(sc, "params_for", None)
    return own(params) if own is not None else params


def _figures(comparison: Comparison, scenario: str, simulator: str, traj: Trajectory) -> dict[str, float | None]:
    return scenario_figures(traj, comparison.scenarios[scenario], _params_of(comparison, simulator, scenario))


def _missing(comparison: Comparison, *scenarios: str) -> str | None:
    """Why the claim cannot be checked when a scenario is not in the comparison, else None."""
    absent = [s for s in scenarios if s not in comparison.references]
    if not absent:
        return None
    unknown = [s for s in absent if s not in SCENARIOS]
    why = f"the comparison has no {' or '.join(f'`{s}`' for s in absent)} run"
    if unknown:
        why += (f" ({', '.join(f'`{s}`' for s in unknown)} is not among the suite's scenarios yet: "
                f"{'it needs' if len(unknown) == 1 else 'they need'} the non-ideal plant)")
    else:
        why += f" (run `compare --scenario {' --scenario '.join(absent)}`)"
    return why


def _own_runs_refused(comparison: Comparison, scenario: str, runs: str) -> str | None:
    """Why a claim that makes its own runs of ``scenario`` (``runs``: what they are) is not checked in this
    comparison, else None: the scenario is not in it, or not at its full length (a shortened run is a quick check,
    and leaves the claims' own full-length runs out, as the rider claim's)."""
    why = _missing(comparison, scenario)
    if why:
        return why
    full, ran = SCENARIOS[scenario].duration_s, comparison.scenarios[scenario].duration_s
    if ran < full:
        return (f"its own runs ({runs}) are made only when the run includes `{scenario}` at full length "
                f"({full:g} s; here {ran:g} s)")
    return None


def _short(comparison: Comparison, *scenarios: str) -> str | None:
    """Why a claim about how a response goes on cannot be judged on a run shorter than the paper's 5 s, else
    None."""
    short = [s for s in scenarios if comparison.scenarios[s].duration_s < PAPER_SPAN_S]
    if not short:
        return None
    return (f"the {' and '.join(f'`{s}`' for s in short)} run lasts "
            f"{comparison.scenarios[short[0]].duration_s:g} s, shorter than the {PAPER_SPAN_S:g} s the paper plots "
            "and the claim is about")


def _verdict_by_reference(comparison: Comparison, passes: Mapping[str, bool | None]) -> tuple[str, str]:
    """The verdict of the reference's trajectory, and a sentence naming the simulators that would differ."""
    ref = comparison.reference
    mine = passes.get(ref)
    if mine is None:
        return "not checkable", ""
    verdict = "holds" if mine else "contradicted"
    other = [n for n, p in passes.items() if n != ref and p is not None and p != mine]
    failed = [n for n, p in passes.items() if p is None and n != ref]
    note = ""
    if other:
        note += (f" Judged on the reference `{ref}`; it would be {'contradicted' if mine else 'holding'} by "
                 f"{', '.join(f'`{n}`' for n in other)}.")
    else:
        note += f" Judged on the reference `{ref}`; every other simulator that answers gives the same verdict."
    if failed:
        note += f" No answer from {', '.join(f'`{n}`' for n in failed)} (failed or not decidable in this run)."
    return verdict, note


def run_model(simulator: str, scenario: Scenario, params: Params) -> Trajectory:
    """A claim's own run: ``scenario`` on ``simulator`` built for ``params`` (raises ValueError when the simulator
    refuses the plant, :class:`~unicycle_xval.core.loop.SimulationFailed` when the run fails)."""
    from ...core.loop import simulate
    from ...core.simulators import make_plant

    plant = make_plant(simulator, params)
    try:
        return simulate(plant, scenario, params)
    finally:
        plant.close()


def _duration(comparison: Comparison, scenario: str) -> float:
    return float(comparison.scenarios[scenario].duration_s)


def _fmt(v: float | None, spec: str = ".3g") -> str:
    return "—" if v is None else format(v, spec)


def _list(values: Mapping[str, float | None], unit: str = "", spec: str = ".3g") -> str:
    return ", ".join(f"`{k}` {_fmt(v, spec)}{unit if v is not None else ''}" for k, v in values.items())


# --- linearisation of the analytic models ---------------------------------------------------------------------
def _hanging_damping(params: Params, *, clamped: bool = False, kind: str = "lagrange") -> tuple[float, float]:
    """(damping ratio, natural frequency [rad/s]) of the frame's swing about phi = pi: the analytic model ``kind``
    linearised there (:func:`~unicycle_xval.analysis.linear.continuous`), its hub's dry friction and cogging left
    out (:func:`~unicycle_xval.analysis.linear.smooth`)."""
    return damping_ratio(continuous(smooth(params), "clamped" if clamped else "free-paper", math.pi, kind=kind)[0])


def lower_gain_margin(params: Params, *, clamped: bool = True) -> float:
    """The factor by which the whole PD gain can be divided before the upright loop goes unstable: 1 / the least
    stabilising gain factor of the loop closed around the reference's exact ZOH
    (:func:`~unicycle_xval.analysis.closedloop.least_stabilising_gain`, which is ``linearisation.json``'s
    ``gain_margin_low`` for a stable loop); < 1 when the loop is unstable as tuned (the gain would have to rise),
    0 when no gain factor up to 100 stabilises it."""
    case = "clamped" if clamped else "free-paper"
    params = smooth(params)
    k = least_stabilising_gain(*reference(params, case), params.controller, case)
    return 0.0 if k is None else 1.0 / k


def _spectral_radius(params: Params) -> float:
    """The clamped upright loop's spectral radius (< 1: stable)."""
    params = smooth(params)
    return spectral_radius(*reference(params, "clamped"), params.controller, "clamped")
