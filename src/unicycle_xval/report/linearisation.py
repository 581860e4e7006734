"""``linearise``'s outputs: ``linearisation.json``, the pole and stability plots and ``linearisation.md``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..analysis.jacobians import FACTOR, RESET_INTERVALS
from ..analysis.linear import CASES
from ..core import atomic

# --- outputs ---------------------------------------------------------------------------------------------------


def _json_safe(value: Any) -> Any:
    """NaN and infinities as null (JSON has none)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, complex):
        return [_json_safe(value.real), _json_safe(value.imag)]
    if isinstance(value, np.generic):
        return _json_safe(value.item())
    return value


def write_outputs(result: Mapping[str, Any], out: str | Path) -> list[Path]:
    """``linearisation.json``, ``linearisation.md``, ``poles.png`` and ``stability.png`` in ``out`` (each written
    whole or not at all); the paths written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "linearisation.json", out / "poles.png", out / "stability.png", out / "linearisation.md"]
    atomic.write_text(paths[0], json.dumps(_json_safe(result), separators=(",", ":"), allow_nan=False) + "\n")
    plot_poles(result, paths[1])
    plot_stability(result, paths[2])
    if result.get("portability"):
        paths.append(out / "portability.png")
        plot_portability(result["portability"], paths[-1])
    atomic.write_text(paths[3], markdown(result))
    return paths


def _styles(names: Sequence[str]) -> dict[str, dict[str, Any]]:
    import matplotlib

    markers = "os^vD<>pP*Xh"
    colours = matplotlib.colormaps["tab10"].colors
    return {n: {"marker": markers[i % len(markers)], "color": colours[i % len(colours)]} for i, n in enumerate(names)}


def plot_poles(result: Mapping[str, Any], path: Path) -> None:
    """Closed-loop poles of every simulator at the upright equilibrium: z-plane (top) and s-plane (bottom), one
    column per case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = result["h_s"]
    sims = list(result["results"])
    style = _styles(sims)
    fig, axes = plt.subplots(2, len(CASES), figsize=(5.2 * len(CASES), 9.5), constrained_layout=True)
    for col, case in enumerate(CASES):
        az, as_ = axes[0, col], axes[1, col]
        t = np.linspace(0, 2 * np.pi, 400)
        az.plot(np.cos(t), np.sin(t), color="0.6", lw=0.8)
        for sim in sims:
            entry = result["results"][sim].get(case, {})
            if not entry.get("closed_loop_poles"):
                continue
            z = np.array([complex(r, i) for r, i in entry["closed_loop_poles"]])
            st = style[sim]
            az.scatter(z.real, z.imag, s=36, facecolors="none", edgecolors=st["color"], marker=st["marker"],
                       label=sim)
            nz = z[np.abs(z) > 1e-12]
            s = np.log(nz.astype(complex)) / h
            as_.scatter(s.real, s.imag, s=36, facecolors="none", edgecolors=st["color"], marker=st["marker"],
                        label=sim)
        near = [complex(r, i) for sim in sims for r, i in (result["results"][sim].get(case, {}).get(
            "closed_loop_poles") or []) if abs(complex(r, i)) > 1e-6]
        if near:
            re = [z.real for z in near]
            im = max([abs(z.imag) for z in near] + [1e-3])
            lo, hi = min(re), max(max(re), 1.0)
            pad = 0.08 * max(hi - lo, im, 1e-3)
            az.set_xlim(lo - pad, hi + pad)
            az.set_ylim(-im - pad, im + pad)
        az.axhline(0, color="0.85", lw=0.6)
        az.set_title(f"{case}: z-plane near z = 1 (h = {h * 1e3:g} ms;\nthe controller's z = 0 not shown), "
                     "grey: |z| = 1", fontsize=9)
        az.set_xlabel("Re z")
        az.set_ylabel("Im z")
        as_.axvline(0, color="0.6", lw=0.8)
        as_.set_xscale("symlog", linthresh=10.0)
        as_.set_title(f"{case}: s = ln(z)/h (z = 0 left out)")
        as_.set_xlabel("Re s [1/s]")
        as_.set_ylabel("Im s [rad/s]")
        as_.grid(True, color="0.92")
    axes[0, 0].legend(fontsize=8, loc="lower left")
    fig.suptitle("Closed-loop poles, discrete PD of Table 3 around each simulator's linearisation (upright)")
    atomic.save_figure(fig, path, dpi=90)
    plt.close(fig)


def plot_stability(result: Mapping[str, Any], path: Path) -> None:
    """Top: the edge of the stable (Kp, Td) region of each simulator (spectral radius = 1), one panel per case.
    Bottom: spectral radius, lower gain margin and recovery angle against the frame mass mf."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    stab = result["stability"]
    grid = stab["grid"]
    kps, tds = np.array(grid["Kp"]), np.array(grid["Td"])
    sims = list(grid["spectral_radius"])
    style = _styles(list(result["results"]))
    params = result["params"]["controller"]
    fig, axes = plt.subplots(2, len(CASES), figsize=(5.2 * len(CASES), 9.0), constrained_layout=True)
    for col, case in enumerate(CASES):
        ax = axes[0, col]
        handles = []
        for i, sim in enumerate(sims):
            rho = np.array(grid["spectral_radius"][sim][case], dtype=float)
            if i == 0:
                ax.pcolormesh(kps, tds, rho.T, shading="nearest", cmap="Greys_r", vmin=0.9, vmax=1.1, alpha=0.35)
            if len(kps) > 1 and len(tds) > 1 and np.nanmin(rho) < 1.0 < np.nanmax(rho):
                ax.contour(kps, tds, rho.T, levels=[1.0], colors=[style[sim]["color"]],
                           linewidths=2.4 - 1.6 * i / max(1, len(sims) - 1), linestyles="-" if i % 2 == 0 else "--")
            handles.append(Line2D([], [], color=style[sim]["color"], ls="-" if i % 2 == 0 else "--", label=sim))
        ax.plot([params["Kp"]], [params["Td"]], "k*", ms=12)
        if grid.get("spacing") == "log":
            ax.set_xscale("log")
            ax.set_yscale("log")
        ax.set_title(f"{case}: edge of the stable region (|z|max = 1)\nlight: stable (lagrange), star: Table 3")
        ax.set_xlabel("Kp [V/rad]")
        ax.set_ylabel("Td [s]")
        if col == 0:
            ax.legend(handles=handles, fontsize=7, loc="upper right")
    mf = stab["mf"]
    masses = np.array(mf["mf_kg"])
    ax = axes[1, 0]
    off = []
    for sim in mf["spectral_radius"]:
        for case, ls in zip(CASES, ("-", "--", ":")):
            v = np.array([np.nan if x is None else x for x in mf["spectral_radius"][sim][case]], dtype=float)
            if np.nanmin(v) > 1.01:
                off.append(f"{sim} {case}")
                continue
            ax.plot(masses, v, ls=ls, color=style[sim]["color"], marker=style[sim]["marker"], ms=4,
                    label=sim if case == "free-paper" else None)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_ylim(top=1.01)
    ax.set_xlabel("frame mass mf [kg]")
    ax.set_ylabel("spectral radius (wheel angle left out)")
    ax.set_title("closed-loop spectral radius vs mf (- free-paper, -- free-motor, : clamped)"
                 + (f"\nabove 1.01, not drawn: {', '.join(off)}" if off else ""), fontsize=9)
    ax.legend(fontsize=7)
    ax = axes[1, 1]
    for sim in mf["gain_margin"]:
        up = np.array([np.nan if x is None else x for x in mf["gain_margin"][sim]["free-paper"]], dtype=float)
        low = np.array([np.nan if x is None else x for x in mf["gain_margin_low"][sim]["free-paper"]], dtype=float)
        if np.all(np.isnan(up)):
            continue
        ax.semilogy(masses, up, color=style[sim]["color"], marker=style[sim]["marker"], ms=4, label=sim)
        ax.semilogy(masses, low, color=style[sim]["color"], marker=style[sim]["marker"], ms=4, ls="--")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_title("free-paper: loop-gain factors at the edge of stability vs mf\n(solid: up, dashed: down)",
                 fontsize=9)
    ax.set_xlabel("frame mass mf [kg]")
    ax.legend(fontsize=7)
    ax = axes[1, 2]
    if "recovery_deg" in mf:
        for case, ls in zip(CASES, ("-", "--", ":")):
            rec = [math.nan if v is None else v for v in mf["recovery_deg"][case]]  # None: refused by the reference
            ax.plot(masses, rec, ls=ls, marker="o", ms=4, label=case)
        g = result["params"]["plant"]
        tmax = params["tau_full_scale"]
        hold = [math.degrees(math.asin(min(1.0, tmax / (m * g["rf"] * g["g"])))) for m in masses]
        ax.plot(masses, hold, color="0.5", lw=0.8, label="asin(tau_max / (mf rf g))")
        ax.set_title(f"largest initial pitch the saturated loop recovers from\n({mf['recovery_simulator']}, "
                     f"{mf['recovery_duration_s']:g} s runs, bisection)")
        ax.set_xlabel("frame mass mf [kg]")
        ax.set_ylabel("phi0 [deg]")
        ax.legend(fontsize=7)
    else:
        ax.set_axis_off()
    atomic.save_figure(fig, path, dpi=90)
    plt.close(fig)


def _g(v: Any, fmt: str = ".3g") -> str:
    return "—" if v is None else format(v, fmt)


def markdown(result: Mapping[str, Any]) -> str:
    """The Markdown fragment: the verdict table, the reference poles, the margins, the mf study and the figures."""
    res, checks = result["results"], result["checks"]
    h = result["h_s"]
    lines = ["## Linearisation and stability", "",
             f"Each simulator's one-interval map (h = {h * 1e3:g} ms, torque held) differentiated by central "
             "differences through the plant contract, against `lagrange`'s exact zero-order-hold discretisation; "
             "relative errors are the largest over the rows (A: each row against its change over the interval, "
             f"rates in units of omega0 = {checks['omega0_per_s']:.3g} 1/s; B: its angles and its rates, each "
             f"block against the reference's). A row agrees within {FACTOR:g} x (the engine's own error estimate "
             "from its step refinement, Richardson at the registry's order + the finite difference's own error, "
             f"from twice the perturbation + what a reset adds to one interval, from the {RESET_INTERVALS}-interval "
             "map against the power of the one-interval map); \"worst row / bar\" is the largest ratio.", ""]
    if checks.get("viscous"):
        lines += ["The plant in use has the hub's dry friction or cogging: not smooth at rest (the hub sticks), so "
                  "every engine is linearised as the reference is, without them (the viscous plant).", ""]
    lines += ["| simulator | case | A rel. err | B rel. err | worst row / bar | pole err | gain margin | "
              "phase margin | delay margin | verdict |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for sim, cases in res.items():
        for key, e in cases.items():
            c = checks["simulators"][sim][key]
            if e["verdict"] == "failed":
                lines.append(f"| `{sim}` | {key} | — | — | — | — | — | — | — | failed: {c.get('error', '')} |")
                continue
            mark = "" if c["as_expected"] else f" **(unexpected: expected {c['expected']})**"
            known = " (known)" if c["expected"] == "flagged" and e["verdict"] == "flagged" else ""
            lines.append(
                f"| `{sim}` | {key} | {e['A_rel_err']:.2g} | {e['B_rel_err']:.2g} | {c['worst_err_over_bar']:.2g} | "
                f"{_g(e.get('pole_max_abs_err'), '.2g')} | {_g(e.get('gain_margin'))} | "
                f"{_g(e.get('phase_margin_deg'), '.3g')}{'°' if e.get('phase_margin_deg') is not None else ''} | "
                f"{_g(None if e.get('delay_margin_s') is None else e['delay_margin_s'] * 1e3)}"
                f"{' ms' if e.get('delay_margin_s') is not None else ''} | {e['verdict']}{known}{mark} |")
    lines += ["", "Closed-loop poles of the reference (`lagrange` ZOH, Table 3 PD, upright):", "",
              "| case | z | s [1/s] | w_n [rad/s] | zeta |", "|---|---|---|---|---|"]
    for case, pls in checks["reference_poles"].items():
        for p in pls:
            if p["z_im"] < -1e-15:
                continue
            zim = abs(p["z_im"])
            z = f"{p['z_re']:.6f}" + ("" if zim < 1e-15 else f" ± {zim:.6f}j")
            s = "-inf (z = 0)" if p["s_re"] is None else (
                f"{p['s_re']:.4g}" + ("" if abs(p["s_im"]) < 1e-9 else f" ± {abs(p['s_im']):.4g}j"))
            lines.append(f"| {case} | {z} | {s} | {_g(p['wn'], '.4g')} | {_g(p['zeta'], '.3g')} |")
    lines += ["", "The pole at z = 1 is the wheel angle (cyclic: nothing depends on it and the PD does not see it), "
              "the one at z = 0 the second state of the controller's two-state realisation. "
              "The gain margin is the factor by which the loop gain may rise; the plant is open-loop unstable, "
              "so it also has a least gain: "]
    lows = []
    for case in CASES:
        if "lagrange" in checks["simulators"]:
            lows.append(f"{case} {_g(checks['simulators']['lagrange'][case].get('gain_margin_low'))}")
    lines[-1] += ("lower gain margin of `lagrange`: " + ", ".join(lows) + ".") if lows else ""
    pvl = checks["paper_vs_lagrange"]
    lines += ["", "`paper` against `lagrange` at trimmed equilibria phi* (continuous linearisations, dynamic rows): "
              + ", ".join(f"{r['phi_deg']:g}°: {r['rel_diff']:.3g}" for r in pvl)
              + "; divided by sin² phi*: " + ", ".join(_g(r["over_sin2"], ".4g") for r in pvl if r["over_sin2"])
              + " (zero at upright: the difference grows as sin² phi)."]
    for sim, by_eq in checks.get("mujoco_transition_fd", {}).items():
        if "error" in by_eq:
            lines += ["", f"`mjd_transitionFD` for `{sim}`: {by_eq['error']}"]
            continue
        u = by_eq["upright"]
        lines += ["", f"`mujoco.mjd_transitionFD` for `{sim}` (implicitfast, motor actuation, in minimal "
                  "coordinates through the rolling Jacobian) against the plant-contract finite differences of the "
                  f"same model: A rows within {u['A_rel_err']:.2g}, B within {u['B_rel_err']:.2g} (upright), "
                  f"{by_eq['hanging']['A_rel_err']:.2g} and {by_eq['hanging']['B_rel_err']:.2g} (hanging); the "
                  "soft rolling equality's own modes in the full map: "
                  + ", ".join(f"{complex(*z):.3g}" for z in u["constraint_modes"]) + "."]
    mf = result["stability"]["mf"]
    ref = "lagrange" if "lagrange" in mf["spectral_radius"] else next(iter(mf["spectral_radius"]), None)
    if ref is not None:
        head = "| mf [kg] | " + " | ".join(f"rho {c}" for c in CASES) + " | " + " | ".join(
            f"GM down/up {c}" for c in CASES) + (" | " + " | ".join(f"recovers {c}" for c in CASES)
                                                 if "recovery_deg" in mf else "") + " |"
        lines += ["", f"Against the frame mass (`{ref}`; spectral radius rho without the wheel angle: with the wheel "
                  "free it is the wheel's rolling mode, which only its friction damps and the PD does not see; gain "
                  "margins down/up; the largest initial pitch from which the saturated loop is back within 1 deg "
                  f"and 10 % of it in {mf.get('recovery_duration_s', 5.0):g} s):", "", head,
                  "|" + "---|" * (head.count("|") - 1)]
        for i, m in enumerate(mf["mf_kg"]):
            row = [f"{m:g}"]
            row += [_g(mf["spectral_radius"][ref][c][i], ".5f") for c in CASES]
            row += [f"{_g(mf['gain_margin_low'][ref][c][i])} / {_g(mf['gain_margin'][ref][c][i])}" for c in CASES]
            if "recovery_deg" in mf:
                row += [f"{_g(mf['recovery_deg'][c][i])}°" for c in CASES]
            lines.append("| " + " | ".join(row) + " |")
    lines += ["", result["stability"]["finding"], "", "![closed-loop poles](poles.png)", "",
              "![stability regions and the mf study](stability.png)", ""]
    lines += _along(result.get("along", []))
    lines += _routes(result["checks"].get("routes_along", {}), result["checks"].get("pinocchio_along"))
    lines += _portability(result.get("portability"))
    return "\n".join(lines)


def _routes(routes: Mapping[str, Sequence[Mapping[str, Any]]], pin: Mapping[str, Any] | None = None) -> list[str]:
    """The engines' own derivative routes along the trajectory (MuJoCo's mjd_transitionFD, Pinocchio's)."""
    rows = [r for entries in routes.values() for r in entries if "error" not in r and "refused" not in r]
    refused = [r for entries in routes.values() for r in entries if "refused" in r]
    if not rows and not pin and not refused:
        return []
    lines = ["#### The engines' own derivative routes, along the trajectory", "",
             "MuJoCo's `mjd_transitionFD` (its finite-differenced step, chained over the interval's steps along the "
             "engine's own motion, in minimal coordinates, on implicitfast) and Drake's AutoDiffXd (its SAP steps on "
             "AutoDiffXd: exact) against the plant contract's central differences of the same model and against the "
             "reference's exact derivative (which differs by each engine's first-order error), at states along "
             "`fig8-closed-loop-motor`:", "",
             "| simulator | route | A / B rel. err vs plant contract | A / B rel. err vs exact | cost per Jacobian: "
             "contract / route |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| `{r['simulator']}` | {r['route']} | {r['A_rel_err']:.2g} / {r['B_rel_err']:.2g} | "
                     f"{r['A_rel_err_exact']:.2g} / {r['B_rel_err_exact']:.2g} | "
                     f"{r['contract_s_per_jacobian'] * 1e3:.2g} ms / {r['engine_s_per_jacobian'] * 1e3:.2g} ms |")
    errors = [f"`{s}`: {r['error']}" for s, entries in routes.items() for r in entries if "error" in r]
    for r in refused:
        lines += ["", f"`{r['simulator']}`, {r['route']}: Drake refuses: \"{r['refused']}\""]
    if pin and "error" not in pin:
        lines += ["", f"Pinocchio on the URDF ({pin['route']}), continuous time, against the analytic model's own "
                      f"partial derivatives (a complex step), friction left out: largest relative difference "
                      f"{pin['rel_err']:.2g} over {pin['states']} states ({pin['engine_s_per_jacobian'] * 1e3:.2g} ms "
                      "per Jacobian)."]
    elif pin:
        errors.append(f"Pinocchio: {pin['error']}")
    return lines + ([""] + errors if errors else []) + [""]


def _worst_ratio(cell: Mapping[str, Any], own: Mapping[str, Any]) -> float | None:
    """The margin that moved most against the design's own, as a ratio (< 1: smaller; the lower gain margin
    inverted, so that < 1 is worse for every margin)."""
    ratios = []
    for key in ("gain_margin", "gain_margin_low", "phase_margin_deg", "delay_margin_s"):
        a, b = own.get(key), cell.get(key)
        if a and b:
            ratios.append(a / b if key == "gain_margin_low" else b / a)
    return min(ratios) if ratios else None


def plot_portability(port: Mapping[str, Any], path: Path) -> None:
    """The matrix as a heatmap: each cell the worst margin ratio against the design's own (1 = the same), a tick
    where the design holds, a cross where it fails."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = port["cells"]
    names = list(dict.fromkeys(c["design"] for c in cells))
    own = {c["design"]: c for c in cells if c["design"] == c["on"] and c["verdict"] != "no design"}
    grid = np.full((len(names), len(names)), np.nan)
    for c in cells:
        if c["design"] not in own:
            continue
        r = _worst_ratio(c, own[c["design"]])
        if r is not None and c["spectral_radius"] < 1.0:
            grid[names.index(c["design"]), names.index(c["on"])] = r
    fig, ax = plt.subplots(figsize=(1.1 * len(names) + 3, 0.8 * len(names) + 2), constrained_layout=True)
    im = ax.imshow(grid, cmap="RdYlGn", vmin=1 - 2 * port["margin_tol"], vmax=1.0)
    for c in cells:
        i, j = names.index(c["design"]), names.index(c["on"])
        mark = "✓" if c["verdict"] == "holds" else "✗"
        value = grid[i, j]
        what = "no design" if c["verdict"] == "no design" else "unstable"
        ax.text(j, i, f"{mark}\n{value:.4f}" if np.isfinite(value) else f"{mark}\n{what}", ha="center",
                va="center", fontsize=8)
    ax.set_xticks(range(len(names)), names, rotation=35, ha="right", fontsize=8)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    ax.set_xlabel("run on")
    ax.set_ylabel("LQR designed from")
    ax.set_title(f"Portability: the worst margin on each engine over the design's own\n(✓ holds: within "
                 f"{port['margin_tol']:.0%} and recovers on {port['scenario']})", fontsize=9)
    fig.colorbar(im, ax=ax, shrink=0.8, label="worst margin ratio")
    atomic.save_figure(fig, path, dpi=90)
    plt.close(fig)


def _portability(port: Mapping[str, Any] | None) -> list[str]:
    """The portability section: each design's margins and nonlinear run on every engine, and the verdicts."""
    if not port:
        return []
    cells = port["cells"]
    own = {c["design"]: c for c in cells if c["design"] == c["on"] and c["verdict"] != "no design"}
    held = sum(c["verdict"] == "holds" for c in cells)
    lines = ["### Portability: a controller designed on one engine, run on the others", "",
             "The discrete LQR (Bryson's weights) designed from each simulator's own one-interval map (free wheel, "
             "motor actuation, upright), run on every simulator: its margins on that engine's map and its "
             f"nonlinear `{port['scenario']}` run (30 deg, the motor saturated at the start). A cell holds when the "
             f"loop is stable there, recovers, and no margin falls more than {port['margin_tol']:.0%} short of the "
             f"design's own (the diagonal). {held} of {len(cells)} cells hold.", "",
             "| designed from | run on | spectral radius | gain margin up / down | phase margin | delay margin | "
             "overshoot | settled at | worst margin ratio | verdict |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for c in cells:
        if c["verdict"] == "no design":
            lines.append(f"| `{c['design']}` | `{c['on']}` | — | — | — | — | — | — | — | {c['why']} |")
            continue
        r = _worst_ratio(c, own[c["design"]])
        lines.append(
            f"| `{c['design']}` | `{c['on']}` | {c['spectral_radius']:.6f} | {_g(c['gain_margin'])} / "
            f"{_g(c['gain_margin_low'])} | {_g(c['phase_margin_deg'])}° | "
            f"{_g(None if c['delay_margin_s'] is None else c['delay_margin_s'] * 1e3)} ms | "
            f"{_g(c.get('overshoot_deg'))}° | {_g(c.get('settling_s'))} s | {_g(r, '.4f')} | "
            f"{c['verdict']}{': ' + c['why'] if c['why'] else ''}"
            + (" (expected: " + c["expected_why"] + ")" if c.get("expected_why") else "")
            + ("" if c.get("as_expected", True) else " **(unexpected)**") + " |")
    return lines + ["", "![portability](portability.png)", ""]


def _along(entries: Sequence[Mapping[str, Any]]) -> list[str]:
    """The along-trajectory section: each simulator's worst row over its bar on each ideal-plant scenario."""
    if not entries:
        return []
    scenarios = list(dict.fromkeys(e["scenario"] for e in entries))
    sims = list(dict.fromkeys(e["simulator"] for e in entries))
    cell = {(e["simulator"], e["scenario"]): e for e in entries}
    states = next((len(e["points"]) for e in entries if "points" in e), 0)
    lines = ["### Along the trajectories", "",
             f"Each simulator's one-interval map differentiated at {states} states spread over each ideal-plant "
             "scenario's reference trajectory (with the torque held there), against the exact derivative of "
             "`lagrange`'s own RK4 map (a complex step through it), row by row as at the equilibria, each row within "
             f"{FACTOR:g} x (step refinement + the finite difference's own error + what a reset adds at that "
             "state). A cell is the worst row's error over its bar; above 1 is flagged.", "",
             "| simulator | " + " | ".join(f"`{s}`" for s in scenarios) + " |",
             "|---|" + "---|" * len(scenarios)]
    for sim in sims:
        row = []
        for sc in scenarios:
            e = cell.get((sim, sc))
            if e is None:
                row.append("")
            elif e["verdict"] == "failed":
                row.append(f"failed: {e.get('reason', '')}")
            else:
                mark = "" if e.get("as_expected", True) else " **(unexpected)**"
                known = " (known)" if e["verdict"] == "flagged" and e.get("expected") == "flagged" else ""
                row.append(f"{e['worst_err_over_bar']:.2g} {e['verdict']}{known}{mark}")
        lines.append(f"| `{sim}` | " + " | ".join(row) + " |")
    why = {e["expected_why"] for e in entries if e.get("expected") == "flagged"}
    if why:
        lines += ["", "Expected flagged: " + "; ".join(sorted(why)) + "."]
    said = []
    for e in entries:
        parts = e.get("attribution") or []
        if not parts:
            continue
        if parts[0]["term"] is None:
            said.append(f"`{e['simulator']}` on `{e['scenario']}`: {parts[0]['why']}")
        else:
            said.append(f"`{e['simulator']}` on `{e['scenario']}`: " + ", ".join(
                f"{a['term']} {a['relative_change']:+.1%}" for a in parts[:4]))
    if said:
        lines += ["", "What each flagged difference is, as a change of scale of the terms of M q_ddot + C + G + D = Q "
                      "(their values and partial derivatives) fitted at every state:", ""] + [f"- {s}" for s in said]
    return lines + [""]
