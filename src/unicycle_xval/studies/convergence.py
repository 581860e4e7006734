"""Convergence study: refine each engine's step and measure how fast its error against the reference falls.

For each simulator the step is halved a few times on one scenario; the error is the largest |phi - phi_ref|
against the ``lagrange`` model integrated far more finely than any engine (RK4 with 64 sub-steps per interval).
The measured order is the least-squares log-log slope over the steps above round-off (the slopes between
successive steps are reported too), beside the order expected, with the run time of each setting: the
speed-accuracy curve of every engine.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..core import atomic
from ..core.loop import simulate
from ..core.params import Params
from ..core.scenarios import SCENARIOS
from ..core.simulators import SIMULATORS, get_simulator, make_plant

#: Errors below this [rad] are round-off (float64 angles summed over thousands of steps): not used for the order.
ROUND_OFF_RAD = 1e-13


@dataclass(frozen=True)
class Study:
    """How to refine one simulator (from its registry row): the steps, as divisions of the control interval (so
    that every step divides it at any control rate), and the order the error should fall at."""

    simulator: str
    divisions: tuple[int, ...]  # steps = control interval / each
    order: int  # the order the error should fall at, for this simulator as it is set up
    integrator: str
    why: str = ""  # when the order is not the integrator's own

    def steps_s(self, params: Params) -> tuple[float, ...]:
        return tuple(params.controller.dt / n for n in self.divisions)

    def options(self, division: int, params: Params) -> dict[str, Any]:
        return {"timestep": params.controller.dt / division}

    @classmethod
    def of(cls, simulator: str) -> "Study":
        spec = get_simulator(simulator)
        if not spec.convergence_divisions or spec.order is None:
            raise ValueError(f"simulator {simulator!r}: no convergence study (its registry row has no steps)")
        return cls(simulator, spec.convergence_divisions, spec.order, spec.integrator, spec.order_why)


def studied() -> list[str]:
    """The simulators whose registry row asks for a convergence study."""
    return [n for n, s in SIMULATORS.items() if s.convergence_divisions and s.order is not None]


@dataclass
class Point:
    step_s: float
    max_abs_phi_err_rad: float
    run_time_s: float


@dataclass
class Curve:
    study: Study
    points: list[Point]

    @property
    def orders(self) -> list[float | None]:
        """Slope of log(error) against log(step) between successive points (None near round-off)."""
        out: list[float | None] = []
        for a, b in zip(self.points, self.points[1:]):
            if min(a.max_abs_phi_err_rad, b.max_abs_phi_err_rad) <= ROUND_OFF_RAD:
                out.append(None)
            else:
                out.append(math.log(a.max_abs_phi_err_rad / b.max_abs_phi_err_rad) / math.log(a.step_s / b.step_s))
        return out

    @property
    def measured_order(self) -> float | None:
        """Least-squares slope over the points above round-off (None if fewer than two)."""
        pts = [p for p in self.points if p.max_abs_phi_err_rad > ROUND_OFF_RAD]
        if len(pts) < 2:
            return None
        x = np.log([p.step_s for p in pts])
        y = np.log([p.max_abs_phi_err_rad for p in pts])
        return float(np.polyfit(x, y, 1)[0])


def study(simulator: str, *, scenario: str = "fig8-closed-loop-motor", duration_s: float = 1.5,
          params: Params, divisions: Sequence[int] | None = None) -> Curve:
    """Run ``simulator`` at each step on ``scenario`` (shortened to ``duration_s``) and measure its error."""
    spec = Study.of(simulator)
    if divisions is not None:
        spec = dataclasses.replace(spec, divisions=tuple(divisions))
    sc = dataclasses.replace(SCENARIOS[scenario], duration_s=duration_s)
    params = sc.params_for(params)
    with make_plant("lagrange", params, timestep=params.controller.dt / 64) as ref_plant:
        ref = simulate(ref_plant, sc, params)
    warm_up = dataclasses.replace(sc, duration_s=params.controller.dt * 10)
    with make_plant(simulator, params, **spec.options(spec.divisions[0], params)) as plant:
        simulate(plant, warm_up, params)  # first import and compile, outside the timing
    points = []
    for division, step in zip(spec.divisions, spec.steps_s(params)):
        t0 = time.perf_counter()
        with make_plant(simulator, params, **spec.options(division, params)) as plant:
            traj = simulate(plant, sc, params)
        elapsed = time.perf_counter() - t0
        points.append(Point(step, float(np.max(np.abs(traj.phi - ref.phi))), elapsed))
    return Curve(spec, points)


def plot(curves: Sequence[Curve], path: Path, *, scenario: str) -> None:
    """Error against step (log-log, with the theoretical slopes) and error against run time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 5), constrained_layout=True)
    for c in curves:
        h = np.array([p.step_s for p in c.points])
        e = np.degrees([max(p.max_abs_phi_err_rad, 1e-16) for p in c.points])
        measured = c.measured_order
        label = f"{c.study.simulator} ({c.study.integrator}): measured {measured:.2f}, expected {c.study.order}" \
            if measured is not None else f"{c.study.simulator}: at round-off"
        line, = ax.loglog(h * 1e3, e, "o-", label=label)
        ax.loglog(h * 1e3, e[-1] * (h / h[-1]) ** c.study.order, ":", color=line.get_color(), lw=1)
        bx.loglog([p.run_time_s for p in c.points], e, "o-", color=line.get_color(), label=c.study.simulator)
    lowest = min(max(p.max_abs_phi_err_rad, 1e-16) for c in curves for p in c.points)
    ax.set_ylim(bottom=math.degrees(lowest) / 1e3)  # room for the legend under the curves
    ax.set_xlabel("engine step h [ms]")
    ax.set_ylabel("max |φ − φ_ref| [deg]")
    ax.set_title(f"Convergence on {scenario} (dotted: expected order)")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3, which="both")
    bx.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    bx.set_xlabel("run time [s]")
    bx.set_ylabel("max |φ − φ_ref| [deg]")
    bx.set_title("Speed against accuracy")
    bx.legend(fontsize=8)
    bx.grid(alpha=0.3, which="both")
    atomic.save_figure(fig, path, dpi=100)
    plt.close(fig)
