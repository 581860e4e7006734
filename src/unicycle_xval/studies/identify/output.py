"""What ``unicycle-xval identify`` writes: ``identify.json`` (every figure), ``identify.md`` and ``identify.html``
(the report's document model and style: provenance, the cross-engine table, the verdicts, identifiability, the
residual plot) and ``identify.png``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ...core import atomic
from ...report.document import STATUS_COLOURS, Block, Bullets, Figure, Heading, Table, Text, to_html, to_markdown
from ...report.provenance import Provenance, package_versions
from .compare import Identification
from .log import coarse_input
from .problem import FITTABLE
from .fit import CONFOUNDED, LEVEL, Estimate, Fit, unexplained_above


#: a parameter whose interval's half-width is above this fraction of its value is poorly identified by the log
POOR = 0.5


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def fit_json(fit: Fit) -> dict[str, Any]:
    return {
        "route": fit.route,
        "estimates": {e.name: {"value": e.value, "unit": e.unit, "start": e.start, "half_width": _num(e.half_width),
                               "step_bias": e.step_bias, "engine_half_width": _num(e.engine_half_width),
                               "interval": [_num(x) for x in e.interval], "bounds": [e.lower, e.upper],
                               "at_bound": e.at_bound, "relative_sensitivity": e.sensitivity}
                      for e in fit.estimates},
        "nuisances": fit.nuisances,
        "correlation": [[_num(c) for c in row] for row in np.asarray(fit.correlation)],
        "condition_number": _num(fit.condition),
        "residual_rms": fit.rms, "noise_sigma": fit.sigma, "residual_rms_in_noise": fit.normalised_rms,
        "explained": fit.explained, "confounded": [list(c) for c in fit.confounded()],
        "samples": fit.samples, "simulator_runs": fit.runs, "seconds": fit.seconds, "converged": fit.converged,
        "message": str(fit.message), **({"route_figures": fit.extra} if fit.extra else {}),
    }


def to_json(ident: Identification, *, command: list[str] | None = None) -> dict[str, Any]:
    log = ident.log
    return {
        "log": {"path": log.path, "samples": len(log), "duration_s": log.duration,
                "outputs": list(log.outputs), "input": log.input_name, "ignored_columns": list(log.ignored)},
        "settings": ident.settings, "fitted": ident.names, "level": LEVEL,
        "fits": {s: fit_json(f) for s, f in ident.fits.items()},
        "mujoco_sysid": None if ident.sysid is None else fit_json(ident.sysid),
        "failed": ident.failed,
        "verdicts": {v.name: {"agree": v.agree, "unit": v.unit, "common_interval": v.common,
                              "outliers": [{"simulator": s, "cause": c} for s, c in v.outliers]}
                     for v in ident.verdicts},
        "params": ident.params.as_dict(),
        "provenance": Provenance(command=command, files=[("log", log.path)]).to_json(),
        "versions": package_versions(),
    }


def _pm(e: Estimate) -> str:
    if not math.isfinite(e.half_width):
        return f"{e.value:.5g} (unbounded)" + (" at a bound" if e.at_bound else "")
    shown = abs(e.step_bias) > 1e-3 * e.half_width  # a step's part below a thousandth of the noise's is not news
    return f"{e.value:.5g} ± {e.half_width:.2g}" + (f"\nstep {e.step_bias:+.2g}" if shown else "")


def blocks(ident: Identification, *, command: list[str] | None, figure: Path | None) -> list[Block]:
    log = ident.log
    mode = "open loop (the log's input replayed)" if ident.settings.get("open_loop") else \
        "closed loop (no input in the log: the controller of the parameters in use replayed)"
    out: list[Block] = [Heading("Identification from a log", 1),
                        *Provenance(command=command, files=[("log", log.path)]).blocks(),
                        Text(f"`{log.path}`: {len(log)} samples over {log.duration:.4g} s, outputs "
                             f"{', '.join(log.outputs)}, replayed {mode}. Fitted: {', '.join(ident.names)} "
                             f"(with the start and the sensors' zeros). Intervals: {LEVEL:.0%}.")]
    held = coarse_input(log, ident.params)
    if held is not None:
        out.append(Bullets([f"Note: {held}."]))
    out.append(Heading("Estimates by simulator"))
    head = ["simulator"] + [f"{n} [{FITTABLE[n][1]}]" for n in ident.names] + ["residual / noise", "runs", "s"]
    rows, colours = [], []
    fits = list(ident.fits.items()) + ([("mujoco (mujoco.sysid)", ident.sysid)] if ident.sysid else [])
    for sim, fit in fits:
        norm = fit.normalised_rms
        rows.append([sim] + [_pm(fit.estimate(n)) for n in ident.names]
                    + [", ".join(f"{c} {v:.2f}" for c, v in norm.items()), str(fit.runs), f"{fit.seconds:.1f}"])
        colours.append([None] * (1 + len(ident.names)) + [None if fit.explained else STATUS_COLOURS["unexpected"],
                                                           None, None])
    out.append(Table(head, rows, colours=colours, row_headers=True))
    if ident.failed:
        out.append(Bullets([f"**{s}**: {why}" for s, why in ident.failed.items()]))
    out.append(Text(f"Each estimate ± the half-width of its {LEVEL:.0%} interval from the noise; *step*: the "
                    "part of the estimate the engine's own step makes (its error estimate: the estimate minus "
                    "the step-free one), added to the half-width where engines are compared. "
                    f"A residual / noise above {unexplained_above(len(log)):.3g} (red: 1 + 6/sqrt(samples)) is one "
                    "the model cannot explain with the log's noise: a parameter left out of the fit, or another "
                    "model of the unicycle."))
    out.append(Heading("Do the engines agree?"))
    vrows, vcol = [], []
    for v in ident.verdicts:
        common = "" if v.common is None else f"[{v.common[0]:.5g}, {v.common[1]:.5g}]"
        vrows.append([v.name, "agree" if v.agree else "disagree", common,
                      "; ".join(f"{s}: {c}" for s, c in v.outliers) or "none"])
        vcol.append([None, STATUS_COLOURS["agree" if v.agree else "known"], None, None])
    out.append(Table(["parameter", "verdict", "common interval", "outside it, and why"], vrows, colours=vcol,
                     row_headers=True))
    out.append(Heading("What the log can identify"))
    irows = []
    for sim, fit in ident.fits.items():
        sens = ", ".join(f"{e.name} {e.sensitivity:.2g}" for e in fit.estimates)
        conf = "; ".join(f"{a}/{b} {c:+.3f}" for a, b, c in fit.confounded()) or "none"
        irows.append([sim, f"{fit.condition:.3g}", sens, conf])
    out.append(Table(["simulator", "condition number", "relative sensitivity", f"confounded (|corr| > "
                      f"{CONFOUNDED:g})"], irows, row_headers=True))
    notes = []
    for sim, fit in ident.fits.items():
        if not fit.converged:
            notes.append(f"**{sim}**: the fit stopped before converging ({fit.message}): its estimates are where "
                         "it stopped; a start nearer the truth (--params) or narrower --bounds would help")
        for e in fit.estimates:
            if e.at_bound:
                notes.append(f"**{sim}**: {e.name} ended at its bound ({e.value:.4g} {e.unit}): widen --bounds or "
                             "fit without it; no interval is given")
            elif not e.half_width < POOR * abs(e.value):
                notes.append(f"**{sim}**: {e.name} is poorly identified by this log (± {e.half_width:.2g} {e.unit} "
                             f"on {e.value:.4g}): the log hardly depends on it (relative sensitivity "
                             f"{e.sensitivity:.2g}); a motion that excites it, or a longer log, would")
        for a, b, c in fit.confounded():
            notes.append(f"**{sim}**: {a} and {b} are confounded (correlation {c:+.3f}): the log sees mostly a "
                         "combination of them; hold one fixed, or log a motion that separates them")
    if notes:
        out.append(Bullets(notes))
    out.append(Text("The condition number is that of the sensitivity matrix (the residual's Jacobian, every "
                    "column scaled to unit length, the start and zeros included): near 1 the log sees each unknown "
                    "apart; large, it sees only combinations. A confounded pair is one the log cannot separate."))
    if figure is not None:
        out += [Heading("Residuals"), Figure(figure, "measured and predicted pitch, and each fit's residual")]
    return out


def plot(ident: Identification, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ...report.plots import simulator_colours

    colours = simulator_colours(list(ident.fits))
    channels = list(next(iter(ident.fits.values())).measured) if ident.fits else []
    fig, axes = plt.subplots(2, max(1, len(channels)), figsize=(6 * max(1, len(channels)), 6), squeeze=False,
                             sharex=True)
    scale = {"phi": (180 / math.pi, "deg"), "theta": (180 / math.pi, "deg"), "x": (1000.0, "mm")}
    for j, c in enumerate(channels):
        k, unit = scale[c]
        first = next(iter(ident.fits.values()))
        axes[0, j].plot(first.times[c], first.measured[c] * k, color="0.6", lw=0.8, label="log")
        for sim, fit in ident.fits.items():
            axes[0, j].plot(fit.times[c], fit.predicted[c] * k, color=colours[sim], lw=1.0, label=sim)
            axes[1, j].plot(fit.times[c], (fit.predicted[c] - fit.measured[c]) * k, color=colours[sim], lw=0.6)
        axes[0, j].set_ylabel(f"{c} [{unit}]")
        axes[1, j].set_ylabel(f"residual {c} [{unit}]")
        axes[1, j].set_xlabel("t [s]")
    if channels:
        axes[0, 0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    atomic.save_figure(fig, path, dpi=100)
    plt.close(fig)


def write(ident: Identification, out: Path, *, command: list[str] | None, plots: bool = True) -> list[Path]:
    """identify.json, .md, .html (and .png) in ``out``; each file written whole or not at all."""
    import json

    out.mkdir(parents=True, exist_ok=True)
    figure = out / "identify.png" if plots and ident.fits else None
    if figure is not None:
        plot(ident, figure)
    doc = blocks(ident, command=command, figure=figure)
    atomic.write_text(out / "identify.json", json.dumps(to_json(ident, command=command), indent=2,
                                                        allow_nan=False) + "\n")
    atomic.write_text(out / "identify.md", to_markdown(doc, out))
    atomic.write_text(out / "identify.html", to_html(doc, title="unicycle-xval identify"))
    return [p for p in (out / "identify.json", out / "identify.md", out / "identify.html", figure) if p]
