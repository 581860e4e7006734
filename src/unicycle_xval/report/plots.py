"""The report's plots: each scenario's trajectories and their errors against the reference, with each pair's bar.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, Sequence

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import LogFormatterSciNotation  # noqa: E402

from ..core import atomic  # noqa: E402
from ..judge.results import Comparison, PairResult  # noqa: E402

#: Points per plotted line: at 100 dpi a 7-inch axis has ~700 pixels, so more only costs time.
PLOT_POINTS = 1000
_DEG = 180.0 / math.pi
_REFERENCE_COLOUR = "black"
_DIFF_COLOUR = "#ffe9a8"


class PowerFormatter(LogFormatterSciNotation):
    """Matplotlib's log-axis labels (10^n at the decades; m x 10^n on a short axis) written with Unicode
    superscripts instead of mathtext, which parses every distinct label: a quarter of a report figure's time."""

    _LABEL = re.compile(r"^\$\\mathdefault\{(?:(-?[0-9.]+)\\times)?10\^\{(-?\d+)\}\}\$$")
    _SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")

    def __call__(self, x: float, pos: int | None = None) -> str:
        label = super().__call__(x, pos)
        m = self._LABEL.match(label)
        if m is None:
            return label
        mantissa, exponent = m.groups()
        return ("" if mantissa is None else f"{mantissa}\u00d7") + "10" + exponent.translate(self._SUPERSCRIPT)


def simulator_colours(names: Sequence[str]) -> dict[str, Any]:
    """One colour per simulator, fixed by its place in the registry, so that every figure (the report's and the
    paper's redrawn) and every run agree."""
    from ..core.simulators import SIMULATORS

    order = list(SIMULATORS) + [n for n in names if n not in SIMULATORS]
    palette = plt.get_cmap("tab10").colors
    return {n: palette[order.index(n) % len(palette)] for n in names}


def _stride(n: int) -> int:
    return max(1, -(-n // PLOT_POINTS))


def _envelope(values: np.ndarray, step: int) -> np.ndarray:
    """The largest value in each block of ``step`` samples, so a thinned error curve keeps its peaks."""
    n = len(values) // step * step
    head = values[:n].reshape(-1, step).max(axis=1)
    return np.append(head, values[n:].max()) if n < len(values) else head


def _plots(comparison: Comparison, scenario: str, results: list[PairResult], folder: Path) -> list[Path]:
    sc = comparison.scenarios[scenario]
    ref = comparison.references[scenario]
    ref_name = comparison.reference
    others = [(r.simulator, r.trajectory) for r in results
              if r.trajectory is not None and r.simulator != ref_name]
    by_sim = {r.simulator: r for r in results}
    colours = simulator_colours([n for n, _ in others] + [ref_name])
    fig_no = f" — {sc.figure}" if sc.figure else ""
    k = _stride(len(ref))
    # The legend sits right of the axes, never over the curves; the reference is drawn last, on top.
    legend = [Line2D([], [], color=colours[n], lw=2.4, label=n) for n, _ in others]
    legend.append(Line2D([], [], color=_REFERENCE_COLOUR, lw=1.2, label=f"{ref_name}\n(reference, on top)"))

    quantities = [("frame pitch φ [deg]", lambda tr: np.degrees(tr.phi)),
                  ("axle position x [mm]", lambda tr: tr.x * 1e3)]
    if sc.control or np.any(ref.u != 0.0):
        quantities.append(("control signal u [V]", lambda tr: tr.u))
    height = 1.0 + 2.6 * len(quantities)
    fig, axes = plt.subplots(len(quantities), 1, figsize=(10.5, height), sharex=True, squeeze=False)
    axes = axes[:, 0]
    fig.subplots_adjust(left=0.085, right=0.79, top=1 - 0.45 / height, bottom=0.55 / height, hspace=0.1)
    for ax, (label, values) in zip(axes, quantities):
        for name, traj in others:
            ax.plot(traj.t[::k], values(traj)[::k], color=colours[name], lw=2.4, alpha=0.85, zorder=2)
        ax.plot(ref.t[::k], values(ref)[::k], color=_REFERENCE_COLOUR, lw=1.2, zorder=10)
        ax.set_ylabel(label)
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time t [s]")
    axes[0].set_title(f"{scenario}{fig_no}: response of every simulator")
    axes[0].legend(handles=legend, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9, frameon=False,
                   title="simulator", title_fontsize=9)
    if not (sc.control or np.any(ref.u != 0.0)):
        axes[-1].text(1.01, 0.0, "open loop: the control\nsignal u is 0 V\nthroughout (not plotted)",
                      transform=axes[-1].transAxes, ha="left", va="bottom", fontsize=8.5, color="0.3")
    response = folder / f"{scenario}.png"
    atomic.save_figure(fig, response, dpi=100)
    plt.close(fig)

    errors = [("|φ − φ_ref| [deg]", "max_abs_phi_err_deg", 1.0, lambda tr: np.degrees(np.abs(tr.phi - ref.phi))),
              ("|x − x_ref| [mm]", "max_abs_x_err_m", 1e3, lambda tr: np.abs(tr.x - ref.x) * 1e3)]
    fig, axes = plt.subplots(2, 1, figsize=(10.5, 6.6), sharex=True)
    fig.subplots_adjust(left=0.085, right=0.79, top=0.93, bottom=0.09, hspace=0.12)
    t = ref.t[::k]
    for ax, (label, key, scale, error) in zip(axes, errors):
        series = {name: error(traj) for name, traj in others}
        exact, gaps = zero_errors(series, k)
        for name, err in series.items():
            bar = by_sim[name].bars.get(key) if name in by_sim else None
            if bar is not None and math.isfinite(bar.bound) and bar.bound > 0:
                ax.axhline(bar.bound * scale, color=colours[name], ls=(0, (5, 3)), lw=1.1, alpha=0.9, zorder=1)
            if name in exact:
                continue
            curve = _envelope(err, k)[: len(t)].astype(float)
            curve[curve == 0.0] = np.nan  # exactly 0 has no place on a log axis: a gap, said beside the plot
            ax.semilogy(t, curve, color=colours[name], lw=1.4, zorder=3)
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(PowerFormatter())
        ax.yaxis.set_minor_formatter(PowerFormatter(labelOnlyBase=False))
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
        notes = []
        if exact:
            every = len(exact) == len(others) and len(others) > 1
            notes.append("exactly 0 throughout:\n" + ("every simulator" if every else _wrap_names(exact)))
        if gaps:
            notes.append("gaps where exactly 0:\n" + _wrap_names(gaps))
        if exact and len(exact) == len(others):
            ax.text(0.5, 0.5, "exactly 0 for " + ("every simulator" if len(others) > 1 else exact[0]),
                    transform=ax.transAxes, ha="center", va="center", fontsize=12, color="0.25")
        if notes:
            ax.text(1.01, 0.0, "\n".join(notes), transform=ax.transAxes, ha="left", va="bottom", fontsize=8.5,
                    color="0.2")
    axes[1].set_xlabel("time t [s]")
    axes[0].set_title(f"{scenario}{fig_no}: error against {ref_name} (log scale)")
    if others:
        handles = [Line2D([], [], color=colours[n], lw=1.6, label=n) for n, _ in others]
        handles.append(Line2D([], [], color="0.35", ls=(0, (5, 3)), lw=1.1, label="the pair's bar\n(dashed)"))
        axes[0].legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9, frameon=False)
    error_png = folder / f"{scenario}-error.png"
    atomic.save_figure(fig, error_png, dpi=100)
    plt.close(fig)
    return [response, error_png]


def zero_errors(errors: dict[str, np.ndarray], step: int = 1) -> tuple[list[str], list[str]]:
    """(the simulators whose error is exactly 0 throughout, those whose plotted error (the envelope of ``step``
    samples) is exactly 0 somewhere): an exact zero is said, never drawn as a flat line at a floor."""
    exact = [n for n, e in errors.items() if not np.any(e > 0.0)]
    gaps = [n for n, e in errors.items() if n not in exact and np.any(_envelope(e, step) == 0.0)]
    return exact, gaps


def _wrap_names(names: Sequence[str]) -> str:
    lines, line = [], ""
    for n in names:
        add = (", " if line else "") + n
        if len(line) + len(add) > 24 and line:
            lines.append(line + ",")
            line = n
        else:
            line += add
    return "\n".join(lines + [line])
