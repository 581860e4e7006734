"""The paper's own statements, checked by numbers computed from a run.

:func:`paper_claims` takes a :class:`~unicycle_xval.judge.results.Comparison` and returns one JSON-ready dict per claim:

``id``
    a stable name (``fig7-rest-inverted``, ...);
``claim``, ``where``
    a short quote of the paper and its section or figure;
``quantity``, ``values``
    what is measured and its value per simulator or model that can answer it (``{name: number or None}``; None: a
    failed run, or a model for which the quantity does not exist);
``details``
    further measured quantities behind the verdict, each ``{"quantity", "values"}`` as above;
``verdict``
    ``"holds"``, ``"contradicted"``, ``"mixed"`` (the measures the claim names disagree), ``"not checkable"`` (a
    run is missing, or the claim is about the hardware: the explanation says what the model can say instead) or
    ``"inconsistent"`` (the paper's own statements disagree);
``explanation``
    the threshold each verdict is judged by (what "highly damped" or "little" is taken to mean, and why), the
    numbers it was judged on, and, for a claim that is not checkable, what is missing;
``robustness``
    for each threshold the verdict rests on, the range of readings a reader could take and whether the verdict
    holds over all of it ("holds for any threshold >= X"), from :func:`.common.reading`.

No scenario's parameters are chosen to make a claim true: where a claim is about the hardware (the hub's friction
in Fig. 9, the ride), the model says what the claim requires and the verdict is "not checkable".

Nothing is written in: every number comes from the run's trajectories (``comparison.references`` and each
``PairResult.trajectory``), from the linear analysis of :mod:`unicycle_xval.analysis` (the same functions, criterion and
resolution as ``linearise``) for the parameters in use, or from short closed-loop runs of the ``lagrange`` plant (the
rider-mass claim). A claim about a
trajectory is judged on the comparison's reference (the consistent model by default, which the rigid-body engines
follow); the explanation names every other simulator whose trajectory would give a different verdict.

A new claim is one function in the module of its kind (:mod:`.responses` for the plotted responses,
:mod:`.equations` for the equations, :mod:`.open_questions` for Section 7.2), built from :mod:`.common`'s record and
readings, and one row of :data:`CLAIMS`.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Iterable, Mapping, Sequence

from ...judge.results import Comparison
from .common import (
    CLAIM_KEYS, CLAIM_VERDICTS, RIDER_EXTRA_THIRDS, _fmt, _not_checkable, lower_gain_margin, rider_masses)
from .equations import _equations_verified, _theta_relative
from .experiments import _fast_smooth, _ridden, _saturates_always, _torque_lifts
from .open_questions import (
    _cogging_overshoot, _coulomb_holds, _delay_overshoot, _imu_source, _rider_mass, rider_mass_claim,
    rider_mass_not_run)
from .responses import (
    _control_increases, _friction_observable, _highly_damped, _little_difference, _minimal_overshoot,
    _moves_whilst_resting, _rest_inverted, _starts_saturated)

__all__ = ["CLAIMS", "CLAIM_KEYS", "CLAIM_VERDICTS", "RIDER_EXTRA_THIRDS", "ClaimsSection", "VERDICT_COLOURS",
           "lower_gain_margin", "paper_claims", "rider_mass_claim", "rider_mass_not_run", "rider_masses", "table_rows",
           "to_text"]

#: The scenarios the claims read beyond the paper's figures (those the suite has: the non-ideal plant's).
CLAIM_SCENARIOS: tuple[str, ...] = ("fig14-imu-delay", "fig9-unpowered-hold", "fig9-unpowered-topple")


#: The claims in the order they are reported: id -> the function that checks it.
CLAIMS: dict[str, Callable[..., dict[str, Any]]] = {
    "fig7-rest-inverted": _rest_inverted,
    "fig7-moves-whilst-resting": _moves_whilst_resting,
    "fig7-friction-observable": _friction_observable,
    "fig7-highly-damped": _highly_damped,
    "fig8-starts-saturated": _starts_saturated,
    "fig8-control-increases": _control_increases,
    "fig8-minimal-overshoot": _minimal_overshoot,
    "fig10-little-difference": _little_difference,
    "equations-verified": _equations_verified,
    "theta-relative-to-frame": _theta_relative,
    "clamped-fast-smooth": _fast_smooth,
    "motor-saturates-all-cases": _saturates_always,
    "saturated-torque-lifts-frame": _torque_lifts,
    "ridden-with-these-gains": _ridden,
    "rider-mass-improves-stability": _rider_mass,
    "cogging-causes-overshoot": _cogging_overshoot,
    "coulomb-holds-unpowered": _coulomb_holds,
    "delay-adds-overshoot": _delay_overshoot,
    "imu-300hz-delay-source": _imu_source,
}


def paper_claims(comparison: Comparison, *, only: Iterable[str] | None = None,
                 rider_extra_kg: Sequence[float] | None = None, recovery: bool = True,
                 computed: Mapping[str, Mapping[str, Any]] | None = None) -> list[dict[str, Any]]:
    """Every claim of :data:`CLAIMS` (or those named in ``only``) checked against ``comparison``.

    ``rider_extra_kg``: the masses added to the frame for the rider claim [kg] (default: relative to the frame,
    :func:`rider_masses`); ``recovery``: also find, by bisection
    with short ``lagrange`` runs (about a second in all), the largest tilt the saturated loop recovers from at each
    mass (False: the linear margins only). A claim whose scenarios or simulators the comparison lacks is "not
    checkable", with the reason. ``computed``: claims already checked elsewhere (id -> claim, e.g.
    :func:`rider_mass_claim` on another process), taken as they are.
    """
    ids = list(CLAIMS) if only is None else list(only)
    for cid in ids:
        if cid not in CLAIMS:
            raise KeyError(f"unknown claim {cid!r} (expected one of: {', '.join(CLAIMS)})")
    out = []
    for cid in ids:
        if computed and cid in computed:
            out.append(dict(computed[cid]))
        else:
            out.append(_checked(cid, comparison, rider_extra_kg, recovery))
    return out


def _checked(cid: str, comparison: Comparison, rider_extra_kg: Sequence[float] | None, recovery: bool
             ) -> dict[str, Any]:
    """One claim; a claim whose own runs the reference refuses on this unicycle (ValueError) or cannot finish
    (SimulationFailed) is "not checkable", with the reason."""
    from ...core.loop import SimulationFailed

    try:
        if cid == "rider-mass-improves-stability":
            return _rider_mass(comparison, rider_extra_kg, recovery)
        return CLAIMS[cid](comparison)
    except (ValueError, SimulationFailed) as exc:
        why = "its own runs cannot be made on these parameters: " + " ".join(str(exc).split())
        if cid == "rider-mass-improves-stability":
            return rider_mass_not_run(why)
        try:  # the claim's quote, where and quantity: what it says of a comparison with no runs (no run made)
            blank = dataclasses.replace(comparison, results=[], references={}, scenarios={})
            meta = CLAIMS[cid](blank)
        except Exception:  # noqa: BLE001 - only the wording is wanted
            meta = {}
        return _not_checkable(cid, meta.get("claim", cid), meta.get("where", "—"), meta.get("quantity", "—"), why)


# --- presenting them ------------------------------------------------------------------------------------------
def table_rows(claims: Sequence[Mapping[str, Any]], *, spec: str = ".3g") -> tuple[list[str], list[list[str]]]:
    """(head, rows) of a claims table: id, where, verdict, the quantity and its values (for report.Table)."""
    head = ["claim", "where", "verdict", "robustness", "quantity", "values"]
    rows = [[c["id"], c["where"], c["verdict"], robustness_text(c), c["quantity"],
             "; ".join(f"{k}: {_fmt(v, spec)}" for k, v in c["values"].items()) or "—"] for c in claims]
    return head, rows


def robustness_text(claim: Mapping[str, Any]) -> str:
    """One line per threshold: the reading, and whether the verdict holds over its whole range."""
    return "\n".join(r["statement"] for r in claim.get("robustness", [])) or "—"


def to_text(claims: Sequence[Mapping[str, Any]]) -> str:
    """The claims as plain text, one block each (for a terminal)."""
    lines = []
    for c in claims:
        lines.append(f"[{c['verdict'].upper()}] {c['id']} ({c['where']}): \"{c['claim']}\"")
        lines.append(f"  {c['quantity']}: " + ("; ".join(f"{k} {_fmt(v)}" for k, v in c["values"].items()) or "—"))
        for d in c.get("details", []):
            lines.append(f"  {d['quantity']}: " + "; ".join(f"{k} {_fmt(v)}" for k, v in d["values"].items()))
        lines += [f"  robustness: {r['statement']}" for r in c.get("robustness", [])]
        lines.append(f"  {c['explanation']}")
        lines.append("")
    return "\n".join(lines)


#: The colour of each claim verdict in the report.
VERDICT_COLOURS = {"holds": "#d9f2d9", "contradicted": "#ffd2c2", "mixed": "#fff0b3", "not checkable": "#e6e6e6",
                   "inconsistent": "#e0d4f5"}


class ClaimsSection:
    """The claims as a report section (:class:`unicycle_xval.judge.results.Section`) near the top of the report: a table
    (claim, where, verdict, robustness, quantity, values) and each explanation; ``summary.json`` key ``paper_claims`` (the list
    of :func:`paper_claims`)."""

    key = "paper_claims"
    placement = "top"

    def __init__(self, claims: Sequence[Mapping[str, Any]] | Callable[[], Sequence[Mapping[str, Any]]]):
        """``claims``: the list of :func:`paper_claims`, or a function that gives it when first needed (a run that
        computes part of it on another process while the report is drawn)."""
        self._claims = None if callable(claims) else [dict(c) for c in claims]
        self._pending = claims if callable(claims) else None

    @property
    def claims(self) -> list[dict[str, Any]]:
        if self._claims is None:
            self._claims = [dict(c) for c in self._pending()]  # type: ignore[misc]
        return self._claims

    @classmethod
    def of(cls, comparison: Comparison, **kwargs: Any) -> "ClaimsSection":
        return cls(paper_claims(comparison, **kwargs))

    def to_json(self) -> list[dict[str, Any]]:  # type: ignore[override]  # a list, as the issue asks
        return self.claims

    def blocks(self, folder: Any) -> list[Any]:
        from ...report.document import Bullets, Heading, Table, Text

        head, rows = table_rows(self.claims)
        counts = {v: sum(c["verdict"] == v for c in self.claims) for v in CLAIM_VERDICTS}
        colours = [[VERDICT_COLOURS.get(c["verdict"]) if h == "verdict" else None for h in head] for c in self.claims]
        tally = ", ".join(f"{counts[v]} {v}" for v in CLAIM_VERDICTS if counts[v])
        return [Heading("The paper's claims, checked"),
                Text(f"{len(self.claims)} statements of Caldecott et al. (the MICYCLE paper), each judged by numbers "
                     f"this run computed (nothing is written in, and no scenario's parameters are chosen to make a "
                     f"claim true): {tally}. *Mixed*: the measures the claim names disagree; *not checkable*: what "
                     "the run lacks, or a property of the hardware (the explanation says what the model can say "
                     "instead); *inconsistent*: the paper's own statements disagree. The robustness column says, "
                     "for each threshold a verdict rests on, whether it holds over the range of readings one could "
                     "reasonably take. The same list is `paper_claims` in summary.json."),
                Table(head, rows, colours),
                Bullets([f"`{c['id']}` (**{c['verdict']}**): *\"{c['claim']}\"* ({c['where']}). {c['explanation']}"
                         for c in self.claims])]
