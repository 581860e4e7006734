"""The human-readable report: ``report.md`` with PNG figures beside it, and a self-contained ``report.html``.

In order: where the report came from (:class:`Provenance`: date, command line, version, git commit, the input files
with their sha256), the verdict matrix (scenarios x simulators), the known discrepancies (each explained once),
the sections a run puts at the top (the paper's claims, the video, the paper's figures: ``placement = "top"``),
the model cards, one section per scenario (overlaid phi(t), x(t), u(t) for every simulator, the errors against the
reference on a log scale with each pair's bar, the figures, the bars and the diagnoses), the other sections
(studies), then the parameters and package versions.

One unit per quantity throughout: pitch and its errors in deg (rates in deg/s), the axle position and every length
in mm, the control signal in V.

Each section is built once as a list of blocks (:class:`Heading`, :class:`Text`, :class:`Table`, :class:`Figure`,
:class:`Video`, :class:`Bullets`) and rendered to both formats by :func:`to_markdown` and :func:`to_html`. A
:class:`~unicycle_xval.judge.results.Section` may say where it goes with a ``placement`` attribute, ``"top"`` or
``"end"`` (the default).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed; set before pyplot is imported
import numpy as np  # noqa: E402

from ..core import atomic  # noqa: E402
from ..core.params import ControllerParams, PlantParams, SensorParams  # noqa: E402
from ..judge.metrics import COLUMNS  # noqa: E402
from ..judge.results import Comparison, PairResult  # noqa: E402
from .document import STATUS_COLOURS, Block, Bullets, Figure, Heading, Table, Text, to_html, to_markdown
from .plots import _DEG, _DIFF_COLOUR, _plots
from .provenance import package_versions  # noqa: E402
from .provenance import Provenance

_MARK = {"agree": "agree", "flagged": "FLAGGED", "failed": "FAILED"}


def status(r: PairResult) -> str:
    """``"agree"``, ``"known"`` (flagged or failed, as expected) or ``"unexpected"``."""
    if not r.as_expected:
        return "unexpected"
    return "agree" if r.verdict == "agree" else "known"


# --- the sections --------------------------------------------------------------------------------------------
def _phi_err(r: PairResult) -> str:
    value = r.metrics.get("max_abs_phi_err_deg")
    if value is None:
        return ""
    return "exactly 0" if value == 0.0 else f"{value:.2g}°"


def _cell(r: PairResult) -> str:
    lines = [_MARK[r.verdict]]
    if err := _phi_err(r):
        lines.append(err)
    state = status(r)
    if state == "known":
        lines.append("(known)")
    elif state == "unexpected":
        lines.append("UNEXPECTED")
    return "\n".join(lines)


def _fmt(value: float | None, scale: float = 1.0, spec: str = ".3g") -> str:
    return "—" if value is None else format(value * scale, spec)


#: The report's units where the metric's own column is in another (one unit per quantity: pitch rates in deg/s).
_COLUMN_UNITS = {"max_abs_phi_dot_err_rad_s": ("max |Δφ̇| [deg/s]", _DEG)}


def _scenario_table(results: list[PairResult]) -> Table:
    columns = [(_COLUMN_UNITS.get(m.key, (m.column, m.column_factor)), m.key) for m in COLUMNS]
    head = (["simulator", "verdict"] + [c[0][0] for c in columns]
            + ["final φ [deg]", "overshoot [deg]", "settling [s]", "saturated [s]"])
    rows = []
    for r in results:
        m, f = r.metrics, r.figures
        verdict = {"agree": r.verdict, "known": f"{r.verdict}\n(known)",
                   "unexpected": f"{r.verdict}\nUNEXPECTED\n(expected {r.expected})"}[status(r)]
        rows.append([r.simulator, verdict]
                    + [_fmt(m.get(key), factor) for (_, factor), key in columns]
                    + [_fmt(f.get("final_phi_deg"), spec=".2f"), _fmt(f.get("peak_overshoot_deg")),
                       _fmt(f.get("settling_time_s")), _fmt(f.get("time_saturated_s"))])
    return Table(head, rows, [[STATUS_COLOURS[status(r)]] * len(head) for r in results],
                 numeric=range(2, len(head)), css="compact")


def _matrix(comparison: Comparison, by_scenario: dict[str, list[PairResult]]) -> list[Block]:
    simulators = list(dict.fromkeys(r.simulator for r in comparison.results))
    unexpected = [r for r in comparison.results if not r.as_expected]
    status_text = ("every verdict is as expected" if not unexpected
                   else f"{len(unexpected)} UNEXPECTED verdict{'s' if len(unexpected) != 1 else ''} (exit code 1)")
    rows, colours = [], []
    for scenario, results in by_scenario.items():
        cells = {r.simulator: r for r in results}
        rows.append([scenario] + [_cell(cells[s]) if s in cells else "" for s in simulators])
        colours.append([None] + [STATUS_COLOURS[status(cells[s])] if s in cells else None for s in simulators])
    blocks: list[Block] = [
        Heading("Verdicts"),
        Text(f"Reference: `{comparison.reference}`. Result: **{status_text}**."),
        Text("Each cell: the verdict and the largest pitch error against the reference over the run. Green: agrees "
             "as expected. Yellow, *(known)*: differs as the suite expects and explains (see *Known discrepancies* "
             "below). Red, **UNEXPECTED**: not the verdict the tolerance file expects (the scenario's table says "
             "which was expected). Every bar is derived in the run from the simulator's and the reference's own "
             "integration-error estimates (each scenario's table of bars, and the dashed lines of its error plot)."),
        Table(["scenario"] + simulators, rows, colours, row_headers=True, css="matrix")]
    if comparison.reference_notes:
        blocks += [Text("**The reference does not do what these scenarios intend** (the verdicts still compare "
                        "each simulator with it):"),
                   Bullets([f"`{n.scenario}`: {n.text}" for n in comparison.reference_notes])]
    if comparison.unavailable:
        blocks.append(Text("Not run (not installed): " + "; ".join(f"`{n}` ({why})" for n, why in
                                                                   comparison.unavailable.items()) + "."))
    return blocks


def known_discrepancies(comparison: Comparison) -> dict[str, str]:
    """Each distinct reason a difference is expected (a known discrepancy of the tolerance file, a model card's or
    the reference's note), in order of first appearance -> its label, ``K1``, ``K2``, ..."""
    out: dict[str, str] = {}
    for r in comparison.results:
        if r.expected_reason and r.expected_reason not in out:
            out[r.expected_reason] = f"K{len(out) + 1}"
    return out


def _known_section(comparison: Comparison, labels: dict[str, str]) -> list[Block]:
    if not labels:
        return []
    items = []
    for reason, label in labels.items():
        pairs: dict[str, list[str]] = {}
        for r in comparison.results:
            if r.expected_reason == reason:
                shown = "" if r.verdict != "agree" else " (not shown)"
                pairs.setdefault(r.simulator, []).append(r.scenario + shown)
        where = "; ".join(f"`{sim}` on {', '.join(scs)}" for sim, scs in pairs.items())
        items.append(f"**{label}**: {reason.rstrip('.')}. *Applies to* {where}.")
    return [Heading("Known discrepancies"),
            Text("The differences the suite expects, each explained once; the matrix marks them *(known)* and each "
                 "diagnosis names its label. *(not shown)*: a difference that is expected but need not show on that "
                 "scenario (or in a shortened run)."),
            Bullets(items)]


def _model_cards(comparison: Comparison) -> list[Block]:
    """Each model file given: what the engine reads from it, next to the reference, every difference marked."""
    blocks: list[Block] = []
    for card in comparison.model_cards.values():
        blocks.append(Heading(f"Model card: {card.file}"))
        blocks.append(Text(f"{card.engine}, sha256 `{card.sha256}`. Read back from the compiled engine model; the "
                           "file is simulated exactly as written."))
        diffs = {d["key"]: d for d in card.differences}
        rows, colours = [], []
        for key, value in card.extracted.items():
            ref = card.reference.get(key)
            diff = diffs.get(key)
            rows.append([key, value if isinstance(value, str) else f"{value:.6g}",
                         "" if ref is None else f"{ref:.6g}", f"{diff['relative']:+.3%}" if diff else ""])
            colours.append([_DIFF_COLOUR if diff else None] * 4)
        blocks.append(Table(["quantity", "model file", "reference", "difference"], rows, colours, numeric=(1, 2, 3)))
        blocks.append(Text("Not representable by the analytic model:" if card.not_representable
                           else "Nothing in the file is beyond what the analytic model represents."))
        if card.not_representable:
            blocks.append(Bullets(card.not_representable))
        blocks += [Text("Imposed by the suite (what the cross-validation itself needs):"), Bullets(card.imposed)]
    return blocks


def _diagnostic(name: str, values: np.ndarray) -> str:
    """An engine diagnostic's range over the run, lengths in mm."""
    lo, hi = float(np.min(values)), float(np.max(values))
    if name.endswith("_m"):
        return f"{name[:-2]} from {lo * 1e3:.3g} to {hi * 1e3:.3g} mm"
    for suffix, unit in (("_N", "N"), ("_rad", "rad")):
        if name.endswith(suffix):
            return f"{name[: -len(suffix)]} from {lo:.3g} to {hi:.3g} {unit}"
    return f"{name} from {lo:.3g} to {hi:.3g}"


def _diagnosis(r: PairResult, labels: dict[str, str]) -> str:
    """The pair's diagnosis with its known discrepancy's text replaced by its label (the text is said once)."""
    text = r.diagnosis
    label = labels.get(r.expected_reason)
    if label:
        known = r.expected_reason.rstrip(".")
        for lead in ("Known discrepancy: ", "known discrepancy: "):
            text = text.replace(f"{lead}{known}.", f"Known discrepancy {label} (see *Known discrepancies*).")
    return text


def _scenario_section(comparison: Comparison, scenario: str, results: list[PairResult], folder: Path,
                      labels: dict[str, str], plots: bool = True) -> list[Block]:
    sc = comparison.scenarios[scenario]
    what = (f"{'closed loop (PD)' if sc.control else 'open loop'}, wheel {'clamped' if sc.clamped else 'free'}, "
            f"φ0 = {math.degrees(sc.phi0_rad):g}°, {sc.duration_s:g} s"
            + (f", {sc.actuation} actuation" if sc.control else ""))
    blocks: list[Block] = [Heading(sc.title), Text(what)]
    if plots:
        blocks += [Figure(p, p.stem) for p in _plots(comparison, scenario, results, folder)]
    else:
        blocks.append(Text(NOT_DRAWN))
    blocks.append(_scenario_table(results))
    own = [n for n in comparison.reference_notes if n.scenario == scenario]
    if own:
        blocks += [Text("The reference on this scenario:"), Bullets([n.text for n in own])]
    blocks += [Text("What each bar is made of: factor × (the simulator's own error estimate + the reference's) + "
                    "floor, at most the ceiling; pitch in deg, position in mm:"), _bars_table(results)]
    engine = [f"**{r.simulator}**: " + ", ".join(_diagnostic(name, v) for name, v in r.trajectory.diagnostics.items())
              for r in results if r.trajectory is not None and r.trajectory.diagnostics]
    if engine:
        blocks += [Text("Engine diagnostics (their range over the run; lengths in mm; a negative penetration is a "
                        "tyre above the ground):"), Bullets(engine)]
    notes = [f"**{r.simulator}** ({r.verdict}{'; causes: ' + ', '.join(r.causes) if r.causes else ''}): "
             f"{_diagnosis(r, labels)}" for r in results if r.diagnosis]
    if notes:
        blocks += [Text("Diagnoses:"), Bullets(notes)]
    return blocks


def _bars_table(results: list[PairResult]) -> Table:
    head = ["simulator", "pitch bar [deg]", "= factor", "× (own", "+ reference)", "+ floor", "ceiling",
            "x bar [mm]", "own [mm]", "slip bar [mm]"]
    rows = []
    for r in results:
        b = r.bars
        if not b:
            continue
        phi, x = b.get("max_abs_phi_err_deg"), b.get("max_abs_x_err_m")
        slip = b.get("max_abs_slip_m")
        if phi is None or x is None:
            continue
        p, q = phi.parts, x.parts
        rows.append([r.simulator, f"{phi.bound:.3g}", f"{p.get('factor', '')}", _fmt(p.get("simulator")),
                     _fmt(p.get("reference")), _fmt(p.get("floor")), _fmt(p.get("ceiling")),
                     _fmt(x.bound, 1e3), _fmt(q.get("simulator"), 1e3), "—" if slip is None else _fmt(slip.bound, 1e3)])
    return Table(head, rows, numeric=range(1, len(head)))


def _value(v: float | int | None) -> str:
    """A parameter's value for the table: a number, or "default" where it is left to its documented default."""
    return "default" if v is None else f"{v:g}"


def _parameters(comparison: Comparison) -> list[Block]:
    param_rows = []
    for section, cls, values in (("plant", PlantParams, comparison.params.plant),
                                 ("controller", ControllerParams, comparison.params.controller),
                                 ("sensor", SensorParams, comparison.params.sensor)):
        docs = cls.docs()
        param_rows += [[f"{section}.{k}", _value(v), docs[k]] for k, v in values.as_dict().items()]
    blocks: list[Block] = [Heading("Parameters"), Table(["key", "value", "meaning"], param_rows, numeric=(1,))]
    own = [[name, ", ".join(f"{sec}.{k} = {_value(v)}" for sec, d in p.as_dict().items() for k, v in d.items()
                            if v != comparison.params.as_dict()[sec][k]) or "(same)"]
           for name, p in comparison.simulator_params.items()]
    if own:
        blocks += [Text("Simulators run with their own parameters (the reference keeps the above):"),
                   Table(["simulator", "differs in"], own)]
    blocks += [Heading("Package versions"), Table(["package", "version"],
                                                  [[k, v] for k, v in package_versions().items()])]
    return blocks


def params_digest(comparison: Comparison) -> str:
    """The sha256 of the parameters in use (their canonical JSON): names them even where no file gave them."""
    text = json.dumps(comparison.params.as_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


#: What the report says where a figure would be, in a run given ``--no-plots``.
NOT_DRAWN = "Not drawn: the run was given `--no-plots`."


def build(comparison: Comparison, folder: Path, provenance: Provenance | None = None, *,
          plots: bool = True) -> list[Block]:
    """Every block of the report, drawing its figures into ``folder`` (``plots=False``: none, the report says so
    where they would be)."""
    provenance = provenance or Provenance()
    by_scenario: dict[str, list[PairResult]] = {}
    for r in comparison.results:
        by_scenario.setdefault(r.scenario, []).append(r)
    labels = known_discrepancies(comparison)
    top = [s for s in comparison.sections if getattr(s, "placement", "end") == "top"]
    end = [s for s in comparison.sections if getattr(s, "placement", "end") != "top"]
    blocks: list[Block] = [Heading("unicycle-xval cross-validation report", 1)]
    blocks += dataclasses.replace(provenance, params_sha256=params_digest(comparison)).blocks()
    blocks += _matrix(comparison, by_scenario) + _known_section(comparison, labels)
    # Drawn before the sections at the top (which go before them in the report), so that a section still being
    # computed elsewhere (the claims, on another process) has the time the scenarios' figures take.
    scenarios: list[Block] = []
    for scenario, results in by_scenario.items():
        scenarios += _scenario_section(comparison, scenario, results, folder, labels, plots)
    for section in top:
        blocks += section.blocks(folder)
    blocks += _model_cards(comparison) + scenarios
    for section in end:
        blocks += section.blocks(folder)
    blocks += _parameters(comparison)
    return blocks


def write_report(comparison: Comparison, root: Path, *, provenance: Provenance | None = None,
                 plots: bool = True) -> None:
    """Write ``report.md`` (+ ``figures/*.png`` unless ``plots=False``) and ``report.html`` into ``root``."""
    folder = root / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    blocks = build(comparison, folder, provenance, plots=plots)
    atomic.write_text(root / "report.md", to_markdown(blocks, root))
    atomic.write_text(root / "report.html", to_html(blocks, title="unicycle-xval report"))
