"""Work-precision: what a given accuracy costs in each engine.

For each simulator and scenario, the engine is run over a range of its own resolution and each run is placed by
its **error** against an exact reference and its **cost**:

- **error**: the largest ``|phi - phi_ref|`` [deg] and ``|x - x_ref|`` [mm] over the run, against ``lagrange``
  integrated far more finely than any engine (RK4 at 64 sub-steps per control interval, as the convergence study:
  its own error is ~1e-12 deg on these runs, below every engine's at every setting);
- **cost**: the wall time of the closed-loop run per simulated second [s/s] (the plant built, run and closed;
  the fastest of ``repeat`` runs, after a short warm-up run that pays the imports and first compilations: the
  machine's noise only ever adds time).

**Resolution axes** (:func:`axes`): every engine's step ``timestep``, from a quarter to four times the suite's
choice (the steps that divide the control interval); and where an engine has a second knob that sets its
accuracy, that knob at the suite's step: MuJoCo's soft contact its time constant (``contact_timeconst_scale``,
the tyre's solref; the equality constraints follow the step), Drake's point contact its stiffness
(``contact_stiffness``). The suite's chosen setting (the registry's default options) is on every axis and marked.

**Cheapest setting** (:func:`cheapest`): among an engine's settings on one scenario, the least costly whose pitch
and position errors are both within the targets (e.g. 0.01 deg and 0.1 mm); none when no setting reaches them,
which is itself the answer (a contact engine's creep, a first-order engine's step not fine enough in the range).

The diagram is the one ODE-solver benchmarks draw (error against cost, log-log, one line per method); here the
methods are engines and the errors are against an exact reference, in the closed loop the suite judges.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..core.loop import simulate
from ..core.params import Params
from ..core.plant import steps_per_interval
from ..core.scenarios import Scenario
from ..core.simulators import get_simulator, make_plant, with_tag
from ..core.trajectory import Trajectory

#: sub-steps per control interval of the exact reference (lagrange's RK4): 64, as the convergence study
REFERENCE_DIVISIONS = 64
#: the step axis: the suite's step times each of these (those that divide the control interval)
STEP_FACTORS = (4.0, 2.0, 1.0, 0.5, 0.25)
#: a second knob's axis: the suite's value times each of these
KNOB_FACTORS = (4.0, 2.0, 1.0, 0.5, 0.25)
#: simulator -> (option, what it is): the second knob of an engine whose accuracy it sets
KNOBS: dict[str, tuple[str, str]] = {
    "mujoco-contact": ("contact_timeconst_scale", "the tyre's contact time constant (solref), x the suite's"),
    "drake-contact": ("contact_stiffness", "the point contact's stiffness [N/m]"),
}
#: the default accuracy targets: a pitch error below what the paper's figures resolve, a position error of 0.1 mm
TARGET_PHI_DEG = 0.01
TARGET_X_MM = 0.1


def simulators() -> list[str]:
    """The simulators studied by default: every consistent one (the published model's error is its model's, not a
    resolution's)."""
    return list(with_tag("consistent"))


@dataclass(frozen=True)
class Setting:
    """One resolution of one engine: its plant ``options``, on ``axis`` (``"timestep"`` or a knob's option) at
    ``value``; ``chosen`` when it is the suite's own setting."""

    simulator: str
    axis: str
    value: float
    options: Mapping[str, Any]
    chosen: bool


def _chosen(simulator: str, params: Params) -> tuple[float, Mapping[str, Any]]:
    """The suite's step for ``simulator`` under ``params`` and its registered options."""
    spec = get_simulator(simulator)
    with make_plant(simulator, params) as plant:
        return float(plant.timestep), dict(spec.options)


def _knob_default(simulator: str, option: str) -> float:
    return float(get_simulator(simulator).load().OPTIONS[option].default)


def axes(simulator: str, params: Params) -> list[Setting]:
    """Every setting of ``simulator`` studied: its step axis, and its knob's (:data:`KNOBS`) at the suite's step."""
    step, _ = _chosen(simulator, params)
    settings = []
    for factor in STEP_FACTORS:
        h = step * factor
        try:
            steps_per_interval(h, params)
        except ValueError:
            continue  # does not divide the control interval
        settings.append(Setting(simulator, "timestep", h, {"timestep": h}, factor == 1.0))
    if simulator in KNOBS:
        option = KNOBS[simulator][0]
        default = _knob_default(simulator, option)
        for factor in KNOB_FACTORS:
            if factor != 1.0:  # the suite's own setting is the step axis's chosen point
                settings.append(Setting(simulator, option, default * factor, {option: default * factor}, False))
    return settings


@dataclass
class Point:
    """One setting's run: its errors and cost, or why it has none (``failed``: the engine refused or diverged)."""

    setting: Setting
    max_abs_phi_err_deg: float = math.nan
    max_abs_x_err_mm: float = math.nan
    cost_s_per_s: float = math.nan
    failed: str | None = None

    def reaches(self, phi_deg: float, x_mm: float) -> bool:
        return self.failed is None and self.max_abs_phi_err_deg <= phi_deg and self.max_abs_x_err_mm <= x_mm

    def to_json(self) -> dict[str, Any]:
        s = self.setting
        finite = lambda v: None if not math.isfinite(v) else v  # noqa: E731 - JSON has no NaN
        return {"simulator": s.simulator, "axis": s.axis, "value": finite(s.value), "chosen": s.chosen,
                "max_abs_phi_err_deg": finite(self.max_abs_phi_err_deg),
                "max_abs_x_err_mm": finite(self.max_abs_x_err_mm), "cost_s_per_s": finite(self.cost_s_per_s),
                "failed": self.failed}


@dataclass
class Study:
    """Every point of one scenario, by simulator."""

    scenario: Scenario
    points: dict[str, list[Point]] = field(default_factory=dict)


def reference(scenario: Scenario, params: Params) -> Trajectory:
    """The exact reference: lagrange at :data:`REFERENCE_DIVISIONS` RK4 sub-steps per control interval."""
    params = scenario.params_for(params)
    with make_plant("lagrange", params, timestep=params.controller.dt / REFERENCE_DIVISIONS) as plant:
        return simulate(plant, scenario, params)


def measure(setting: Setting, scenario: Scenario, params: Params, ref: Trajectory, *, repeat: int = 1) -> Point:
    """Run ``setting`` on ``scenario`` ``repeat`` times: its errors against ``ref`` and its fastest cost."""
    params = scenario.params_for(params)
    best = math.inf
    traj = None
    try:
        for _ in range(max(1, repeat)):
            t0 = time.perf_counter()
            with make_plant(setting.simulator, params, **setting.options) as plant:
                traj = simulate(plant, scenario, params)
            best = min(best, time.perf_counter() - t0)
    except Exception as exc:  # noqa: BLE001 - a setting the engine refuses or that diverges is a result
        return Point(setting, failed=f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:300])
    return Point(setting, float(np.degrees(np.max(np.abs(traj.phi - ref.phi)))),
                 float(np.max(np.abs(traj.x - ref.x)) * 1e3), best / scenario.duration_s)


def warm_up(simulator: str, scenario: Scenario, params: Params) -> None:
    """Ten control intervals of ``simulator``, outside every timing (imports, first compilations)."""
    params = scenario.params_for(params)
    short = dataclasses.replace(scenario, duration_s=10 * params.controller.dt)
    with make_plant(simulator, params) as plant:
        simulate(plant, short, params)


def run(names: Sequence[str], scenarios: Sequence[Scenario], params: Params, *, repeat: int = 1,
        progress: Callable[[str], None] | None = None) -> list[Study]:
    """The work-precision points of every simulator in ``names`` on every scenario (serially: the costs are
    measured one at a time, so that no run shares the cores with another)."""
    studies = []
    for sc in scenarios:
        ref = reference(sc, params)
        study = Study(sc)
        for name in names:
            if progress:
                progress(f"{sc.name} / {name}")
            try:
                settings = axes(name, sc.params_for(params))
                warm_up(name, sc, params)
            except Exception as exc:  # noqa: BLE001 - the engine refuses this unicycle: a result, said per engine
                why = f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:300]
                study.points[name] = [Point(Setting(name, "timestep", math.nan, {}, True), failed=why)]
                continue
            study.points[name] = [measure(s, sc, params, ref, repeat=repeat) for s in settings]
        studies.append(study)
    return studies


def cheapest(points: Sequence[Point], *, phi_deg: float = TARGET_PHI_DEG, x_mm: float = TARGET_X_MM) -> Point | None:
    """The least costly point within both targets, or None."""
    good = [p for p in points if p.reaches(phi_deg, x_mm)]
    return min(good, key=lambda p: p.cost_s_per_s) if good else None


__all__ = ["KNOBS", "Point", "Setting", "Study", "TARGET_PHI_DEG", "TARGET_X_MM", "axes", "cheapest",
           "describe_setting", "measure", "reference", "run", "simulators", "warm_up"]


# --- the outputs -------------------------------------------------------------------------------------------------
def to_json(studies: Sequence[Study], *, phi_deg: float, x_mm: float) -> dict[str, Any]:
    """``work-precision.json``: every point, and each engine's cheapest setting within the targets."""
    out: dict[str, Any] = {"targets": {"max_abs_phi_err_deg": phi_deg, "max_abs_x_err_mm": x_mm},
                           "reference": f"lagrange, RK4 at {REFERENCE_DIVISIONS} sub-steps per control interval",
                           "scenarios": []}
    for st in studies:
        rows = []
        for name, points in st.points.items():
            best = cheapest(points, phi_deg=phi_deg, x_mm=x_mm)
            chosen = next((p for p in points if p.setting.chosen), None)
            rows.append({"simulator": name, "points": [p.to_json() for p in points],
                         "chosen": None if chosen is None else chosen.to_json(),
                         "cheapest": None if best is None else best.to_json()})
        out["scenarios"].append({"scenario": st.scenario.name, "duration_s": st.scenario.duration_s,
                                 "simulators": rows})
    return out


def describe_setting(p: Point | None) -> str:
    if p is None:
        return "none in range"
    s = p.setting
    value = f"{s.value * 1e3:g} ms" if s.axis == "timestep" else f"{s.value:g}"
    return f"{s.axis} {value}" + (" (the suite's)" if s.chosen else "")


def to_markdown(studies: Sequence[Study], *, phi_deg: float, x_mm: float, command: str) -> str:
    """``work-precision.md``: per scenario, each engine's chosen setting (error, cost) and its cheapest setting
    within the targets."""
    lines = ["# Work-precision", "", f"`{command}`", "",
             f"Error against the exact reference (lagrange, RK4 at {REFERENCE_DIVISIONS} sub-steps per control "
             "interval) against cost (wall time per simulated second, the fastest of the repeats). The cheapest "
             f"setting is the least costly within both targets: |Δφ| ≤ {phi_deg:g} deg and |Δx| ≤ {x_mm:g} mm. "
             "Seconds are this machine's: compare engines by their ratios.", ""]
    for st in studies:
        lines += [f"## {st.scenario.name} ({st.scenario.duration_s:g} s)", "",
                  "| simulator | the suite's setting | its max abs dphi [deg] | its max abs dx [mm] | its cost [s/s] "
                  "| cheapest within the targets | its cost [s/s] | x the suite's cost |",
                  "|---|---|---|---|---|---|---|---|"]
        for name, points in st.points.items():
            chosen = next((p for p in points if p.setting.chosen), None)
            best = cheapest(points, phi_deg=phi_deg, x_mm=x_mm)
            if chosen is None or chosen.failed:
                mine = ["failed: " + (chosen.failed if chosen else "no run"), "", "", ""]
            else:
                mine = [describe_setting(chosen), f"{chosen.max_abs_phi_err_deg:.2e}", f"{chosen.max_abs_x_err_mm:.2e}",
                        f"{chosen.cost_s_per_s:.3g}"]
            ratio = (f"{best.cost_s_per_s / chosen.cost_s_per_s:.2f}"
                     if best is not None and chosen is not None and not chosen.failed else "")
            lines.append(f"| {name} | " + " | ".join(mine) + f" | {describe_setting(best)} | "
                         + (f"{best.cost_s_per_s:.3g}" if best else "") + f" | {ratio} |")
        failed = [p for points in st.points.values() for p in points if p.failed]
        if failed:
            lines += ["", "Settings with no result: " + "; ".join(
                f"{p.setting.simulator} {describe_setting(p)}: {p.failed}" for p in failed) + "."]
        lines.append("")
    return "\n".join(lines)


def _resolution(p: Point, axis: str) -> float:
    """Where a point lies on ``axis``: its step, or its knob's value (the suite's setting, on a knob's line, at
    the knob's default)."""
    if p.setting.axis == axis or axis == "timestep":
        return p.setting.value
    return _knob_default(p.setting.simulator, axis)


def plot(studies: Sequence[Study], path, *, phi_deg: float, x_mm: float) -> None:
    """One row per scenario, pitch and position error against cost (log-log), one line per engine and axis (the
    step solid, a second knob dashed), the suite's setting a star, the targets dotted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    from ..core import atomic
    from ..report.plots import simulator_colours

    names = list(dict.fromkeys(n for st in studies for n in st.points))
    colours = simulator_colours(names)
    fig, axes_ = plt.subplots(len(studies), 2, figsize=(12, 4.6 * len(studies)), squeeze=False,
                              constrained_layout=True)
    for row, st in zip(axes_, studies):
        for ax, key, target, label in ((row[0], "max_abs_phi_err_deg", phi_deg, "max |φ − φ_ref| [deg]"),
                                       (row[1], "max_abs_x_err_mm", x_mm, "max |x − x_ref| [mm]")):
            for name, points in st.points.items():
                for axis in dict.fromkeys(p.setting.axis for p in points):
                    # in the order of the resolution (a noisy cost must not reorder the line)
                    on = sorted((p for p in points if p.failed is None and (p.setting.axis == axis or p.setting.chosen)
                                 and getattr(p, key) > 0), key=lambda p: -_resolution(p, axis))
                    if not on:
                        continue
                    ax.loglog([p.cost_s_per_s for p in on], [getattr(p, key) for p in on],
                              "o-" if axis == "timestep" else "s--", color=colours[name], ms=4, lw=1.3,
                              label=name if axis == "timestep" else f"{name}: {axis}")
                for p in points:
                    if p.setting.chosen and p.failed is None and getattr(p, key) > 0:
                        ax.loglog([p.cost_s_per_s], [getattr(p, key)], "*", color=colours[name], ms=14,
                                  mec="black", mew=0.6, zorder=5)
            ax.axhline(target, color="0.3", ls=":", lw=1.2)
            ax.xaxis.set_minor_formatter(NullFormatter())  # the decades only: the minor labels collide
            ax.set_xlabel("cost: wall time per simulated second [s/s]")
            ax.set_ylabel(label)
            ax.set_title(f"{st.scenario.name}: {label.split(' [')[0]}", fontsize=10)
            ax.grid(alpha=0.3, which="both")
    handles, labels = axes_[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=8, frameon=False,
               title="★ the suite's setting\ndotted: the target", title_fontsize=8)
    atomic.save_figure(fig, path, dpi=90)
    plt.close(fig)
