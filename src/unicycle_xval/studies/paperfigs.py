"""The paper's simulated figures (Figs. 7, 8, 10, 13 and 14) redrawn from a run, in the paper's layout.

Each figure is one axes of amplitude against time, as the paper's: the pitch, the axle position and the control
signal in the paper's units and its legend words, on the paper's axis ranges (:data:`PAPER_FIGURES`), with every
simulator of the comparison overlaid (one colour each, one line style per quantity) and the reference drawn on top.
The legends sit outside the axes, and what leaves the paper's range is listed under them (Fig. 8's control signal
starts at -100 V, off the scale, as the paper itself notes).

:func:`draw` writes ``fig7.png`` ... ``fig14.png`` into a folder; :func:`write_index` writes the ``README.md`` that
shows them beside the paper's claims (:mod:`unicycle_xval.studies.claims`). ``unicycle-xval paper-figures`` /
``scripts/paperfigs.py`` (:mod:`unicycle_xval.cli.paperfigs`) runs the scenarios and writes ``docs/paper/``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")  # no display needed; set before pyplot is imported
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from ..core import atomic  # noqa: E402
from ..judge.results import Comparison  # noqa: E402
from ..core.trajectory import Trajectory  # noqa: E402


@dataclass(frozen=True)
class Series:
    """One quantity of a figure: the paper's legend words, how to get it from a trajectory, its line style."""

    label: str
    unit: str  # as the off-scale notes print it
    column: str  # "phi_rad", "phi_deg", "x" or "u"
    style: str


PITCH_RAD = Series("Pitch Angle (Radians)", "rad", "phi_rad", "-")
PITCH_DEG = Series("Pitch Angle (Degrees)", "deg", "phi_deg", "-")
X_POS = Series("X Position (m)", "m", "x", "--")
CONTROL = Series("Control Signal (V)", "V", "u", "-.")


@dataclass(frozen=True)
class PaperFigure:
    """One of the paper's simulated figures: its scenario, title, quantities and axes."""

    number: int
    scenario: str
    title: str  # the paper's plot title
    caption: str  # the paper's caption
    series: tuple[Series, ...]
    ylim: tuple[float, float]
    yticks: tuple[float, ...]
    xlim: tuple[float, float] = (0.0, 5.0)  # every simulated figure of the paper spans 0-5 s

    @property
    def file(self) -> str:
        return f"fig{self.number}.png"


#: The figures, as the paper's text gives them: titles, legend entries and tick labels (the tick labels are the
#: y range; where the paper's ticks leave it open, the comment says what was chosen).
PAPER_FIGURES: dict[int, PaperFigure] = {f.number: f for f in (
    # Fig. 7's tick labels run 0 to 4; the range starts at -0.5 (not 0) so that the axle's backward roll (to about
    # -0.09 m) is not cut off at the bottom edge. 4 rad keeps the swing past pi (3.98 rad at most) on the scale.
    PaperFigure(7, "fig7-open-loop", "Simulated Open Loop Response",
                "Open loop response from a 30° pitch angle position and released.",
                (PITCH_RAD, X_POS), (-0.5, 4.0), (0.0, 1.0, 2.0, 3.0, 4.0)),
    # Fig. 8 shows only part of the y axis, -0.4 to 1.2 in steps of 0.2: the control signal starts at -100 V, off
    # the scale, as the paper says.
    PaperFigure(8, "fig8-closed-loop", "Simulated Closed Loop Response",
                "Closed loop response from a 30° pitch angle position and released.",
                (PITCH_RAD, X_POS, CONTROL), (-0.4, 1.2), tuple(np.round(np.arange(-0.4, 1.21, 0.2), 1))),
    # Fig. 10: as Fig. 7 (its tick labels run 0 to 4 too; the same -0.5 start).
    PaperFigure(10, "fig10-open-loop-clamped", "Simulated Open Loop Response − Wheel Constrained",
                "Open loop response from a 30° pitch angle position and released with the wheel constrained in the "
                "simulated system. Note that there is little difference in the pitch angle response between here "
                "and the unconstrained response in Figure 7.",
                (PITCH_RAD, X_POS), (-0.5, 4.0), (0.0, 1.0, 2.0, 3.0, 4.0)),
    # Figs. 13 and 14 plot the pitch in degrees (the paper's legend) with the control signal, -100 to 100.
    PaperFigure(13, "fig13-clamped-15deg", "Closed Loop Response of Simulated System",
                "Closed loop response of the constrained simulated MICYCLE system when rotated to −15° and "
                "released.",
                (PITCH_DEG, CONTROL), (-100.0, 100.0), (-100.0, -50.0, 0.0, 50.0, 100.0)),
    PaperFigure(14, "fig14-clamped-30deg", "Closed Loop Response of Simulated System",
                "Closed loop response of the constrained simulated MICYCLE system when rotated to −30° and "
                "released.",
                (PITCH_DEG, CONTROL), (-100.0, 100.0), (-100.0, -50.0, 0.0, 50.0, 100.0)),
)}
#: The scenarios the figures need.
SCENARIOS_NEEDED: tuple[str, ...] = tuple(f.scenario for f in PAPER_FIGURES.values())

#: Points per plotted line (a 6-inch axis at 110 dpi has ~660 pixels).
PLOT_POINTS = 1200
_REFERENCE_COLOUR = "black"


def _colours(names: Sequence[str]) -> dict[str, Any]:
    """One colour per simulator, fixed by its place in the registry: the same as in the report's own figures."""
    from ..report.plots import simulator_colours

    return simulator_colours(names)


def _values(traj: Trajectory, column: str) -> np.ndarray:
    if column == "phi_rad":
        return traj.phi
    if column == "phi_deg":
        return np.degrees(traj.phi)
    return getattr(traj, column)


def _runs(comparison: Comparison, scenario: str) -> list[tuple[str, Trajectory]]:
    """(simulator, trajectory) of every simulator that ran ``scenario``, the reference last (drawn on top)."""
    others = [(r.simulator, r.trajectory) for r in comparison.results
              if r.scenario == scenario and r.trajectory is not None and r.simulator != comparison.reference]
    return others + [(comparison.reference, comparison.references[scenario])]


def _off_scale(fig: PaperFigure, runs: Sequence[tuple[str, Trajectory]]) -> list[str]:
    """What leaves the axis range, one line per quantity and side, the simulators grouped by their extreme (to two
    significant figures): e.g. "Control Signal down to -100 V: every simulator"."""
    lo, hi = fig.ylim
    notes = []
    everyone = {name for name, _ in runs}
    for s in fig.series:
        for word, pick, beyond in (("up to", np.max, lambda v: v > hi), ("down to", np.min, lambda v: v < lo)):
            groups: dict[str, list[str]] = {}
            for name, traj in runs:
                inside = traj.t <= fig.xlim[1] + 1e-9
                v = float(pick(_values(traj, s.column)[inside]))
                if beyond(v):
                    groups.setdefault(f"{float(f'{v:.2g}'):g} {s.unit}", []).append(name)
            if groups:
                every = [set(names) == everyone and len(everyone) > 1 for names in groups.values()]
                parts = [f"{value}: {'every simulator' if all_ else ', '.join(names)}"
                         for (value, names), all_ in zip(groups.items(), every)]
                notes.append(f"{s.label.split(' (')[0]} {word} " + "; ".join(parts))
    return notes


def make_figure(comparison: Comparison, number: int) -> plt.Figure:
    """Fig. ``number`` of the paper redrawn from ``comparison`` (which must have run its scenario)."""
    from ..core.simulators import SIMULATORS

    fig_spec = PAPER_FIGURES[number]
    scenario = fig_spec.scenario
    if scenario not in comparison.references:
        raise KeyError(f"Fig. {number}: the comparison has no {scenario!r} run")
    runs = _runs(comparison, scenario)
    colours = _colours([n for n, _ in runs])
    ref = comparison.reference
    ablation = {n for n, _ in runs if n in SIMULATORS and "ablation" in SIMULATORS[n].tags}
    sc = comparison.scenarios[scenario]
    footer = _wrap(f"Fig. {number} of Caldecott et al. redrawn from the run: scenario {scenario}, {sc.duration_s:g} s; "
                   f"reference {ref} drawn on top (engines that agree with it lie under it).", 128).splitlines()
    notes = _off_scale(fig_spec, runs)
    if notes:
        footer += _wrap("Off the scale: " + ". ".join(notes) + ".", 128).splitlines()

    # Fixed sizes in inches: the axes keep their shape however many lines the footer has.
    axes_h, top_in, bottom_in = 3.4, 0.4, 0.55 + 0.15 * len(footer)
    height = axes_h + top_in + bottom_in
    fig, ax = plt.subplots(figsize=(8.4, height))
    fig.subplots_adjust(left=0.085, right=0.66, top=1 - top_in / height, bottom=bottom_in / height)
    for name, traj in runs:
        k = max(1, -(-len(traj) // PLOT_POINTS))
        is_ref = name == ref
        lw, alpha = (1.1, 1.0) if is_ref else ((1.0, 0.6) if name in ablation else (2.4, 0.85))
        for s in fig_spec.series:
            ax.plot(traj.t[::k], _values(traj, s.column)[::k], s.style,
                    color=_REFERENCE_COLOUR if is_ref else colours[name], lw=lw, alpha=alpha,
                    zorder=10 if is_ref else (1 if name in ablation else 2))
    ax.set_xlim(*fig_spec.xlim)
    ax.set_ylim(*fig_spec.ylim)
    ax.set_yticks(fig_spec.yticks)
    ax.set_xticks(np.arange(fig_spec.xlim[0], fig_spec.xlim[1] + 0.5, 1.0))
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("Amplitude")
    ax.set_title(fig_spec.title)
    ax.grid(alpha=0.25)

    quantities = [Line2D([], [], color="0.3", ls=s.style, lw=1.6, label=s.label) for s in fig_spec.series]
    first = ax.legend(handles=quantities, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8.5,
                      title="quantity", title_fontsize=8.5, frameon=False)
    ax.add_artist(first)
    sims = [Line2D([], [], color=colours[n], lw=1.0 if n in ablation else 2.4, alpha=0.6 if n in ablation else 1.0,
                   label=f"{n} (ablation)" if n in ablation else n) for n, _ in runs if n != ref]
    sims.append(Line2D([], [], color=_REFERENCE_COLOUR, lw=1.1, label=f"{ref} (reference, on top)"))
    ax.legend(handles=sims, loc="upper left", bbox_to_anchor=(1.02, 0.72), fontsize=8.5, title="simulator",
              title_fontsize=8.5, frameon=False)
    for i, line in enumerate(footer):
        fig.text(0.085, (0.12 + 0.15 * (len(footer) - 1 - i)) / height, line, fontsize=7.5,
                 color="0.25", ha="left", va="bottom")
    return fig


def _wrap(text: str, width: int) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, width, subsequent_indent="    "))


def draw(comparison: Comparison, folder: str | Path, *, dpi: int = 110) -> list[Path]:
    """Write ``fig7.png``, ``fig8.png``, ``fig10.png``, ``fig13.png``, ``fig14.png`` (those whose scenario the
    comparison ran) into ``folder``, each atomically; the paths written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for number, spec in PAPER_FIGURES.items():
        if spec.scenario not in comparison.references:
            continue
        fig = make_figure(comparison, number)
        path = folder / spec.file
        try:
            atomic.save_figure(fig, path, dpi=dpi)
        finally:
            plt.close(fig)
        written.append(path)
    return written


def write_index(comparison: Comparison, folder: str | Path, figures: Sequence[Path],
                claims: Sequence[Mapping[str, Any]] | None = None, *, command: str = "python scripts/paperfigs.py"
                ) -> Path:
    """``folder/README.md``: each figure with the paper's caption and the claims about it, then every claim."""
    folder = Path(folder)
    claims = list(claims or [])
    sims = list(dict.fromkeys([comparison.reference] + [r.simulator for r in comparison.results]))
    out = ["# The paper's figures, redrawn", "",
           f"Written by `{command}` from one run (by default of every available simulator); regenerated, not "
           f"hand-edited. Reference: `{comparison.reference}`; simulators: {', '.join(f'`{s}`' for s in sims)}.", "",
           "Each figure is Caldecott et al.'s, in its layout: amplitude against time, on the paper's axis ranges and "
           "in its units (Figs. 13 and 14 plot the pitch in degrees, as the paper does). Every simulator is "
           "overlaid, the reference drawn on top; what leaves the paper's range is listed under each figure.", ""]
    if comparison.unavailable:
        out += ["Not run (not installed): " + ", ".join(f"`{n}`" for n in comparison.unavailable) + ".", ""]
    by_file = {p.name: p for p in figures}
    for number, spec in PAPER_FIGURES.items():
        path = by_file.get(spec.file)
        if path is None:
            continue
        out += [f"## Fig. {number}: `{spec.scenario}`", "", f"*{spec.caption}*", "",
                f"![Fig. {number} redrawn]({path.relative_to(folder).as_posix()})", ""]
        mine = [c for c in claims if _about_figure(c, number)]
        out += [f"- **{c['verdict']}**: *\"{c['claim']}\"* ({c['where']}). {c['explanation']}" for c in mine]
        out += [""] if mine else []
    if claims:
        from .claims import table_rows

        head, rows = table_rows(claims)
        out += ["## The paper's claims, checked", "",
                "Each verdict is computed from this run (the thresholds and numbers are in each explanation, the "
                "range of readings each threshold could take in the robustness column); *mixed*: the measures a "
                "claim names disagree; *not checkable* says what is missing; *inconsistent*: the paper's own "
                "statements disagree.", ""]
        out += [_row(head), "|" + "---|" * len(head)] + [_row(r) for r in rows] + [""]
        out += [f"- `{c['id']}` (**{c['verdict']}**): {c['explanation']}" for c in claims] + [""]
    path = folder / "README.md"
    atomic.write_text(path, "\n".join(out).rstrip("\n") + "\n")
    return path


def _row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(str(c).replace("|", "\\|").replace("\n", "<br>") for c in cells) + " |"


def _about_figure(claim: Mapping[str, Any], number: int) -> bool:
    import re

    where = str(claim.get("where", ""))
    return re.search(rf"\bFigs?\. (?:\d+, )*{number}\b", where) is not None


class PaperFiguresSection:
    """The redrawn figures as a report section (:class:`unicycle_xval.judge.results.Section`), "The paper's figures",
    near the top of the report: each figure the run can draw (its scenario ran), with the paper's caption and the
    verdicts of the claims about it; ``summary.json`` key ``paper_figures`` (the figures and their files). The
    figures are drawn into ``figures/paper/`` when the report is written."""

    key = "paper_figures"
    placement = "top"
    SUBFOLDER = "paper"

    def __init__(self, comparison: Comparison, claims: Sequence[Mapping[str, Any]] | None = None, *, dpi: int = 100,
                 enabled: bool = True):
        self.comparison = comparison
        self.claims = list(claims or [])
        self.dpi = dpi
        self.enabled = enabled  # False (--no-plots): the section says the figures were not drawn

    def _drawable(self) -> list[PaperFigure]:
        return [f for f in PAPER_FIGURES.values() if f.scenario in self.comparison.references]

    def _why_not(self, f: PaperFigure) -> str | None:
        if f.scenario not in self.comparison.references:
            return f"no {f.scenario} run"
        return None if self.enabled else "the run was given --no-plots"

    def to_json(self) -> dict[str, Any]:
        return {"figures": [{"number": f.number, "scenario": f.scenario,
                             "file": f"figures/{self.SUBFOLDER}/{f.file}"}
                            for f in PAPER_FIGURES.values() if self._why_not(f) is None],
                "not_drawn": [{"number": f.number, "scenario": f.scenario, "why": why}
                              for f in PAPER_FIGURES.values() if (why := self._why_not(f)) is not None]}

    def blocks(self, folder: Path) -> list[Any]:
        from ..report.document import Figure, Heading, Text

        blocks: list[Any] = [Heading("The paper's figures"),
                             Text("Figs. 7, 8, 10, 13 and 14 of the paper redrawn from this run in its layout "
                                  "(amplitude against time on the paper's axes and in its units), every simulator "
                                  "overlaid, the reference drawn on top: an engine that agrees with it lies under it. "
                                  "What leaves the paper's range is listed under each figure.")]
        missing = [f for f in PAPER_FIGURES.values() if f.scenario not in self.comparison.references]
        if missing:
            blocks.append(Text("Not drawn (their scenario is not in this run): "
                               + ", ".join(f"Fig. {f.number} (`{f.scenario}`)" for f in missing) + "."))
        if not self.enabled:
            return blocks + [Text("Not drawn: the run was given `--no-plots`.")] if self._drawable() else blocks
        drawn = {p.name: p for p in draw(self.comparison, Path(folder) / self.SUBFOLDER, dpi=self.dpi)}
        for spec in self._drawable():
            blocks += [Heading(f"Fig. {spec.number}: {spec.scenario}", 3), Text(f"*{spec.caption}*"),
                       Figure(drawn[spec.file], f"Fig. {spec.number} redrawn")]
            mine = [c for c in self.claims if _about_figure(c, spec.number)]
            if mine:
                blocks.append(Text("The paper's claims about it (see *The paper's claims, checked*): "
                                   + "; ".join(f"`{c['id']}` **{c['verdict']}**" for c in mine) + "."))
        return blocks


__all__ = ["PAPER_FIGURES", "SCENARIOS_NEEDED", "PaperFigure", "PaperFiguresSection", "Series", "draw",
           "make_figure", "write_index"]
