"""The human-readable report: ``report.md`` with PNG figures beside it, and a self-contained ``report.html``.

Both start with the verdict matrix (scenarios x simulators), then one section per scenario: overlaid phi(t),
x(t) and u(t) for every simulator, the error against the reference on a log scale, the figures and the
diagnoses; then the parameters and package versions.
"""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed; set before pyplot is imported
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .compare import Comparison, PairResult  # noqa: E402
from .outputs import package_versions  # noqa: E402
from .params import PlantParams, ControllerParams  # noqa: E402

#: Points per plotted line: at 90 dpi a 9-inch axis has ~800 pixels, so more only costs time.
PLOT_POINTS = 1000

_MARK = {"agree": "agree", "flagged": "FLAGGED", "failed": "FAILED"}
_COLOURS = {"agree": "#d9f2d9", "flagged": "#ffe0b3", "failed": "#f4b6b6"}


def _cell(r: PairResult) -> str:
    if r.metrics.get("max_abs_phi_err_deg") is None:
        text = _MARK[r.verdict]
    else:
        text = f"{_MARK[r.verdict]} {r.metrics['max_abs_phi_err_deg']:.2g}°"
    if r.verdict == "flagged" and r.as_expected:
        text += " (known)"
    if not r.as_expected:
        text += f" — UNEXPECTED, expected {r.expected}"
    return text


def _fmt(value: float | None, scale: float = 1.0, spec: str = ".3g") -> str:
    return "—" if value is None else format(value * scale, spec)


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
    runs = [(comparison.reference, ref)] + [(r.simulator, r.trajectory) for r in results
                                            if r.trajectory is not None and r.simulator != comparison.reference]
    fig_no = f" — {sc.figure}" if sc.figure else ""

    k = _stride(len(ref))
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    fig.subplots_adjust(left=0.1, right=0.97, top=0.95, bottom=0.07, hspace=0.12)
    for name, traj in runs:
        style = {"color": "black", "lw": 2.2, "zorder": 1} if name == comparison.reference else {"lw": 1.2}
        label = f"{name} (reference)" if name == comparison.reference else name
        axes[0].plot(traj.t[::k], np.degrees(traj.phi[::k]), label=label, **style)
        axes[1].plot(traj.t[::k], traj.x[::k], label=label, **style)
        axes[2].plot(traj.t[::k], traj.u[::k], label=label, **style)
    axes[0].set_ylabel("frame pitch φ [deg]")
    axes[1].set_ylabel("axle position x [m]")
    axes[2].set_ylabel("control signal u [V]")
    axes[2].set_xlabel("time t [s]")
    axes[0].set_title(f"{scenario}{fig_no}: response of every simulator")
    axes[0].legend(loc="best", fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    response = folder / f"{scenario}.png"
    fig.savefig(response, dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    fig.subplots_adjust(left=0.1, right=0.97, top=0.94, bottom=0.09, hspace=0.1)
    floor = 1e-14
    t = ref.t[::k]
    for name, traj in runs[1:]:
        for ax, err in ((axes[0], np.degrees(np.abs(traj.phi - ref.phi))), (axes[1], np.abs(traj.x - ref.x))):
            ax.semilogy(t, np.maximum(_envelope(err, k), floor)[: len(t)], lw=1.1, label=name)
    axes[0].set_ylabel("|φ − φ_ref| [deg]")
    axes[1].set_ylabel("|x − x_ref| [m]")
    axes[1].set_xlabel("time t [s]")
    axes[0].set_title(f"{scenario}{fig_no}: error against {comparison.reference} (log scale)")
    if len(runs) > 1:
        axes[0].legend(loc="best", fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    error = folder / f"{scenario}-error.png"
    fig.savefig(error, dpi=90)
    plt.close(fig)
    return [response, error]


def _scenario_table(results: list[PairResult]) -> tuple[list[str], list[list[str]]]:
    head = ["simulator", "verdict", "max |Δφ| [deg]", "RMS Δφ [deg]", "max |Δx| [mm]", "max |Δφ̇| [rad/s]",
            "max |Δu| [V]", "max slip [mm]", "final φ [deg]", "overshoot [deg]", "settling [s]",
            "saturated [s]", "run time [s]"]
    rows = []
    for r in results:
        m, f = r.metrics, r.figures
        rows.append([
            r.simulator, r.verdict,
            _fmt(m.get("max_abs_phi_err_deg")), _fmt(m.get("rms_phi_err_rad"), 180 / math.pi),
            _fmt(m.get("max_abs_x_err_m"), 1e3), _fmt(m.get("max_abs_phi_dot_err_rad_s")),
            _fmt(m.get("max_abs_u_err_V")), _fmt(m.get("max_abs_slip_m"), 1e3),
            _fmt(f.get("final_phi_deg"), spec=".2f"), _fmt(f.get("peak_overshoot_deg")),
            _fmt(f.get("settling_time_s")), _fmt(f.get("time_saturated_s")), _fmt(r.run_time_s, spec=".2f"),
        ])
    return head, rows


def _md_table(head: list[str], rows: list[list[str]]) -> list[str]:
    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

    return [line(head), "|" + "---|" * len(head)] + [line(r) for r in rows]


def _html_table(head: list[str], rows: list[list[str]], colours: list[str] | None = None) -> str:
    out = ["<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]
    for i, row in enumerate(rows):
        style = f' style="background:{colours[i]}"' if colours else ""
        out.append(f"<tr{style}>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>")
    return "\n".join(out + ["</table>"])


def write_report(comparison: Comparison, root: Path) -> None:
    """Write ``report.md`` (+ ``figures/*.png``) and ``report.html`` into ``root``."""
    folder = root / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    by_scenario: dict[str, list[PairResult]] = {}
    for r in comparison.results:
        by_scenario.setdefault(r.scenario, []).append(r)
    simulators = list(dict.fromkeys(r.simulator for r in comparison.results))
    status = ("every verdict is as expected" if comparison.all_as_expected
              else "UNEXPECTED verdicts found (exit code 1)")

    matrix_head = ["scenario"] + simulators
    matrix_rows, matrix_html_rows = [], []
    for scenario, results in by_scenario.items():
        cells = {r.simulator: r for r in results}
        matrix_rows.append([scenario] + [_cell(cells[s]) if s in cells else "" for s in simulators])
        matrix_html_rows.append(
            f"<tr><th>{html.escape(scenario)}</th>" + "".join(
                f'<td style="background:{_COLOURS[cells[s].verdict]}">{html.escape(_cell(cells[s]))}</td>'
                if s in cells else "<td></td>" for s in simulators) + "</tr>")

    md = ["# unicycle-xval cross-validation report", "",
          f"Reference: `{comparison.reference}`. Result: {status}.", "",
          "Each cell: the verdict and the largest pitch error against the reference over the run. `(known)` marks a "
          "discrepancy the tolerance file declares as expected and explained; see the diagnoses below.", ""]
    md += _md_table(matrix_head, matrix_rows)
    body = [f"<h1>unicycle-xval cross-validation report</h1><p>Reference: <code>{comparison.reference}</code>. "
            f"Result: <b>{html.escape(status)}</b>.</p>",
            "<p>Each cell: the verdict and the largest pitch error against the reference over the run. "
            "<i>(known)</i> marks a discrepancy the tolerance file declares as expected and explained.</p>",
            "<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in matrix_head) + "</tr>"
            + "".join(matrix_html_rows) + "</table>"]

    for scenario, results in by_scenario.items():
        sc = comparison.scenarios[scenario]
        what = (f"{'closed loop (PD)' if sc.control else 'open loop'}, wheel {'clamped' if sc.clamped else 'free'}, "
                f"phi0 = {math.degrees(sc.phi0_rad):g} deg" + (f", {sc.actuation} actuation" if sc.control else ""))
        pngs = _plots(comparison, scenario, results, folder)
        head, rows = _scenario_table(results)
        md += ["", f"## {sc.title}", "", what, ""]
        md += [f"![{p.stem}](figures/{p.name})" for p in pngs]
        md += [""] + _md_table(head, rows)
        body.append(f"<h2>{html.escape(sc.title)}</h2><p>{html.escape(what)}</p>")
        for p in pngs:
            data = base64.b64encode(p.read_bytes()).decode()
            body.append(f'<img alt="{p.stem}" src="data:image/png;base64,{data}">')
        body.append(_html_table(head, rows, [_COLOURS[r.verdict] for r in results]))
        engine = [(r.simulator, ", ".join(f"{name} <= {r.metrics[f'max_abs_{name}']:.2g}"
                                          for name in r.trajectory.diagnostics))
                  for r in results if r.trajectory is not None and r.trajectory.diagnostics]
        if engine:
            md += ["", "Engine diagnostics (largest size over the run, SI units):", ""]
            md += [f"- **{sim}**: {text}" for sim, text in engine]
            body.append("<p>Engine diagnostics (largest size over the run, SI units):</p><ul>" + "".join(
                f"<li><b>{html.escape(sim)}</b>: {html.escape(text)}</li>" for sim, text in engine) + "</ul>")
        notes = [r for r in results if r.diagnosis]
        if notes:
            md += ["", "Diagnoses:", ""] + [f"- **{r.simulator}** ({r.verdict}): {r.diagnosis}" for r in notes]
            body.append("<ul>" + "".join(f"<li><b>{html.escape(r.simulator)}</b> ({r.verdict}): "
                                         f"{html.escape(r.diagnosis)}</li>" for r in notes) + "</ul>")

    param_rows = []
    for section, cls, values in (("plant", PlantParams, comparison.params.plant),
                                 ("controller", ControllerParams, comparison.params.controller)):
        docs = cls.docs()
        param_rows += [[f"{section}.{k}", f"{v:g}", docs[k]] for k, v in values.as_dict().items()]
    own = [[name, ", ".join(f"{sec}.{k} = {v:g}" for sec, d in p.as_dict().items() for k, v in d.items()
                            if v != comparison.params.as_dict()[sec][k]) or "(same)"]
           for name, p in comparison.simulator_params.items()]
    versions = [[k, v] for k, v in package_versions().items()]
    md += ["", "## Parameters", ""] + _md_table(["key", "value", "meaning"], param_rows)
    body.append("<h2>Parameters</h2>" + _html_table(["key", "value", "meaning"], param_rows))
    if own:
        md += ["", "Simulators run with their own parameters (the reference keeps the above):", ""]
        md += _md_table(["simulator", "differs in"], own)
        body.append("<p>Simulators run with their own parameters:</p>" + _html_table(["simulator", "differs in"], own))
    md += ["", "## Package versions", ""] + _md_table(["package", "version"], versions)
    body.append("<h2>Package versions</h2>" + _html_table(["package", "version"], versions))

    (root / "report.md").write_text("\n".join(md) + "\n", encoding="utf-8")
    style = ("body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}"
             "table{border-collapse:collapse;margin:0.5em 0;font-size:90%}"
             "td,th{border:1px solid #bbb;padding:3px 6px;text-align:left}img{max-width:100%;display:block}")
    (root / "report.html").write_text(
        f"<!doctype html><html><head><meta charset='utf-8'><title>unicycle-xval report</title>"
        f"<style>{style}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n", encoding="utf-8")
