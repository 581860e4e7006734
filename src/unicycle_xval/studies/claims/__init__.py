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
    ``"holds"``, ``"contradicted"`` or ``"not checkable"``;
``explanation``
    the threshold each verdict is judged by (what "highly damped" or "little" is taken to mean, and why), the
    numbers it was judged on, and, for a claim that is not checkable, what is missing.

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

from typing import Any, Callable, Iterable, Mapping, Sequence

from ...judge.results import Comparison
from .common import CLAIM_KEYS, CLAIM_VERDICTS, RIDER_EXTRA_THIRDS, _fmt, lower_gain_margin, rider_masses
from .equations import _equations_verified, _theta_relative
from .open_questions import _coulomb_holds, _delay_overshoot, _rider_mass, rider_mass_claim, rider_mass_not_run
from .responses import _highly_damped, _little_difference, _minimal_overshoot, _rest_inverted, _starts_saturated

__all__ = ["CLAIMS", "CLAIM_KEYS", "CLAIM_VERDICTS", "RIDER_EXTRA_THIRDS", "ClaimsSection", "VERDICT_COLOURS",
           "lower_gain_margin", "paper_claims", "rider_mass_claim", "rider_mass_not_run", "rider_masses", "table_rows",
           "to_text"]

#: The scenarios the claims read beyond the paper's figures (those the suite has: the non-ideal plant's).
CLAIM_SCENARIOS: tuple[str, ...] = ("fig14-imu-delay", "fig9-unpowered-hold", "fig9-unpowered-topple")


#: The claims in the order they are reported: id -> the function that checks it.
CLAIMS: dict[str, Callable[..., dict[str, Any]]] = {
    "fig7-rest-inverted": _rest_inverted,
    "fig7-highly-damped": _highly_damped,
    "fig8-starts-saturated": _starts_saturated,
    "fig8-minimal-overshoot": _minimal_overshoot,
    "fig10-little-difference": _little_difference,
    "rider-mass-improves-stability": _rider_mass,
    "equations-verified": _equations_verified,
    "theta-relative-to-frame": _theta_relative,
    "delay-adds-overshoot": _delay_overshoot,
    "coulomb-holds-unpowered": _coulomb_holds,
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
        elif cid == "rider-mass-improves-stability":
            out.append(_rider_mass(comparison, rider_extra_kg, recovery))
        else:
            out.append(CLAIMS[cid](comparison))
    return out


# --- presenting them ------------------------------------------------------------------------------------------
def table_rows(claims: Sequence[Mapping[str, Any]], *, spec: str = ".3g") -> tuple[list[str], list[list[str]]]:
    """(head, rows) of a claims table: id, where, verdict, the quantity and its values (for report.Table)."""
    head = ["claim", "where", "verdict", "quantity", "values"]
    rows = [[c["id"], c["where"], c["verdict"], c["quantity"],
             "; ".join(f"{k}: {_fmt(v, spec)}" for k, v in c["values"].items()) or "—"] for c in claims]
    return head, rows


def to_text(claims: Sequence[Mapping[str, Any]]) -> str:
    """The claims as plain text, one block each (for a terminal)."""
    lines = []
    for c in claims:
        lines.append(f"[{c['verdict'].upper()}] {c['id']} ({c['where']}): \"{c['claim']}\"")
        lines.append(f"  {c['quantity']}: " + ("; ".join(f"{k} {_fmt(v)}" for k, v in c["values"].items()) or "—"))
        for d in c.get("details", []):
            lines.append(f"  {d['quantity']}: " + "; ".join(f"{k} {_fmt(v)}" for k, v in d["values"].items()))
        lines.append(f"  {c['explanation']}")
        lines.append("")
    return "\n".join(lines)


#: The colour of each claim verdict in the report.
VERDICT_COLOURS = {"holds": "#d9f2d9", "contradicted": "#ffd2c2", "not checkable": "#e6e6e6"}


class ClaimsSection:
    """The claims as a report section (:class:`unicycle_xval.judge.results.Section`) near the top of the report: a table
    (claim, where, verdict, quantity, values) and each explanation; ``summary.json`` key ``paper_claims`` (the list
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
        colours = [[None, None, VERDICT_COLOURS.get(c["verdict"]), None, None] for c in self.claims]
        return [Heading("The paper's claims, checked"),
                Text("Statements of Caldecott et al. (the MICYCLE paper), each judged by numbers this run computed "
                     f"(nothing is written in): {counts['holds']} hold, {counts['contradicted']} contradicted, "
                     f"{counts['not checkable']} not checkable in this run. The threshold each verdict is judged "
                     "by, and the numbers, are in its explanation below; *not checkable* says what the run lacks. "
                     "The same list is `paper_claims` in summary.json."),
                Table(head, rows, colours),
                Bullets([f"`{c['id']}` (**{c['verdict']}**): *\"{c['claim']}\"* ({c['where']}). {c['explanation']}"
                         for c in self.claims])]
