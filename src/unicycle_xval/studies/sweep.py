"""Parameter sweeps: many runs over initial angle, controller gains and plant parameters, on any executor.

A sweep is a list of :class:`SweepPoint` (a grid or a random sample) and a :class:`SweepConfig` (which
simulators, against which reference, on which base scenario). :func:`run_sweep` sends the points to a
``concurrent.futures``-style executor (``submit`` returning futures): none for a serial run, a local process pool
by default from the command line, or a Dask distributed cluster through ``Client.get_executor()``. Each point is
computed by the same pure function wherever it runs, so the rows are bit-for-bit identical on every executor.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import itertools
import math
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from ..analysis.closedloop import FALLEN_RAD, STABLE_BAND_RAD
from ..core import atomic
from ..core.loop import SimulationFailed, simulate
from ..core.params import ParameterError, Params
from ..core.trajectory import Trajectory
from ..core.scenarios import SCENARIOS, Scenario
from ..core.simulators import make_plant
from ..judge.metrics import error_metrics


@dataclass(frozen=True)
class SweepPoint:
    """One run: an initial pitch and parameter overrides such as ``("controller.Kp", 1200.0)``."""

    index: int
    phi0_rad: float
    overrides: tuple[tuple[str, float], ...] = ()

    def params(self, base: Params) -> Params:
        nested: dict[str, dict[str, float]] = {}
        for key, value in self.overrides:
            section, _, name = key.partition(".")
            nested.setdefault(section, {})[name] = value
        return base.replace(**nested)


@dataclass(frozen=True)
class SweepConfig:
    simulators: tuple[str, ...]
    reference: str = "lagrange"
    scenario: str = "fig8-closed-loop"
    params: Params = field(default_factory=Params)
    duration_s: float | None = None  # None: the scenario's own

    def scenario_for(self, point: SweepPoint) -> Scenario:
        base = SCENARIOS[self.scenario]
        return dataclasses.replace(base, phi0_rad=point.phi0_rad,
                                   duration_s=self.duration_s if self.duration_s is not None else base.duration_s)


def qualify(name: str) -> str:
    """``Kp`` -> ``controller.Kp``; ``plant.mf`` stays; unknown names raise ParameterError."""
    if "." in name:
        return name
    for section, values in Params().as_dict().items():
        if name in values:
            return f"{section}.{name}"
    raise ParameterError(f"sweep axis {name!r}: not a parameter (plant or controller key)")


def grid(phi0_deg: Sequence[float], **axes: Sequence[float]) -> list[SweepPoint]:
    """Every combination of ``phi0_deg`` [deg] and the values of each parameter axis (e.g. ``Kp=[...]``)."""
    names = [qualify(n) for n in axes]
    points = []
    for i, combo in enumerate(itertools.product(phi0_deg, *axes.values())):
        points.append(SweepPoint(i, math.radians(combo[0]), tuple(zip(names, map(float, combo[1:])))))
    return points


def random_sample(n: int, *, seed: int, phi0_deg: tuple[float, float],
                  **axes: tuple[float, float]) -> list[SweepPoint]:
    """``n`` points drawn uniformly in ``phi0_deg = (lo, hi)`` and each axis ``name = (lo, hi)``."""
    rng = np.random.default_rng(seed)
    names = [qualify(a) for a in axes]
    phi = rng.uniform(*phi0_deg, n)
    cols = [rng.uniform(lo, hi, n) for lo, hi in axes.values()]
    return [SweepPoint(i, math.radians(phi[i]), tuple((nm, float(c[i])) for nm, c in zip(names, cols)))
            for i in range(n)]


def _run(simulator: str, scenario: Scenario, params: Params) -> Trajectory:
    """One run on a plant built for it and closed after it, so that a row does not depend on the points that ran
    before it in the worker (an engine's solver may keep state across resets, as Drake's contact twin did)."""
    with make_plant(simulator, params) as plant:
        return simulate(plant, scenario, params)


def _stabilised(phi: np.ndarray) -> bool:
    tail = phi[int(0.9 * len(phi)):]
    return bool(np.max(np.abs(phi)) < FALLEN_RAD and np.max(np.abs(tail)) < STABLE_BAND_RAD)


def run_point(config: SweepConfig, point: SweepPoint) -> dict[str, Any]:
    """One row of the sweep table: the point, and for each simulator its error against the reference."""
    scenario = config.scenario_for(point)
    params = scenario.params_for(point.params(config.params))
    row: dict[str, Any] = {"index": point.index, "phi0_deg": math.degrees(point.phi0_rad)}
    row.update({k: v for k, v in point.overrides})
    try:
        ref = _run(config.reference, scenario, params)
        row[f"{config.reference}.stabilised"] = _stabilised(ref.phi)
    except (SimulationFailed, ValueError):  # diverged, or an engine refused this point's parameters
        row[f"{config.reference}.stabilised"] = False
        ref = None
    for sim in config.simulators:
        if sim == config.reference:
            continue
        try:
            traj = _run(sim, scenario, params)
        except (SimulationFailed, ValueError):
            row.update({f"{sim}.max_abs_phi_err_deg": math.nan, f"{sim}.max_abs_x_err_m": math.nan,
                        f"{sim}.stabilised": False, f"{sim}.failed": True})
            continue
        m = error_metrics(traj, ref) if ref is not None else {"max_abs_phi_err_deg": math.nan,
                                                              "max_abs_x_err_m": math.nan}
        row.update({f"{sim}.max_abs_phi_err_deg": m["max_abs_phi_err_deg"],
                    f"{sim}.max_abs_x_err_m": m["max_abs_x_err_m"],
                    f"{sim}.stabilised": _stabilised(traj.phi), f"{sim}.failed": False})
    return row


def run_sweep(config: SweepConfig, points: Iterable[SweepPoint], *, executor: Executor | None = None,
              progress: Callable[[int, int], None] | None = None) -> list[dict[str, Any]]:
    """Run every point (serially when ``executor`` is None) and return the rows in point order."""
    points = list(points)
    if executor is None:
        rows = []
        for i, p in enumerate(points):
            rows.append(run_point(config, p))
            if progress:
                progress(i + 1, len(points))
        return rows
    futures = {executor.submit(run_point, config, p): p.index for p in points}
    for done, _ in enumerate(as_completed(futures), start=1):
        if progress:
            progress(done, len(points))
    by_index = {futures[f]: f.result() for f in futures}
    return [by_index[p.index] for p in points]


def write_table(rows: Sequence[Mapping[str, Any]], path: Path) -> None:
    """The sweep table as CSV, one row per point (floats at full precision), written atomically."""
    columns = list(dict.fromkeys(k for r in rows for k in r))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, columns, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: repr(v) if isinstance(v, float) else v for k, v in r.items()})
    atomic.write_text(path, buf.getvalue())


def plot_heatmap(rows: Sequence[Mapping[str, Any]], config: SweepConfig, x: str, path: Path) -> None:
    """Worst pitch error of each simulator over (phi0, ``x``), with the reference's stabilised region outlined."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sims = [s for s in config.simulators if s != config.reference]
    phi0 = np.array([r["phi0_deg"] for r in rows])
    xv = np.array([r[x] for r in rows])
    stable = np.array([r[f"{config.reference}.stabilised"] for r in rows], dtype=float)
    ux, up = np.unique(xv), np.unique(phi0)
    is_grid = len(ux) * len(up) == len(rows)
    fig, axes = plt.subplots(1, max(1, len(sims)), figsize=(6 * max(1, len(sims)), 4.8), squeeze=False,
                             constrained_layout=True)
    for ax, sim in zip(axes[0], sims or [config.reference]):
        key = f"{sim}.max_abs_phi_err_deg"
        err = np.array([r.get(key, math.nan) for r in rows], dtype=float)
        val = np.log10(np.maximum(err, 1e-12))
        if is_grid:
            order = np.lexsort((xv, phi0))
            z = val[order].reshape(len(up), len(ux))
            mesh = ax.pcolormesh(ux, up, z, shading="nearest", cmap="viridis")
            if len(ux) > 1 and len(up) > 1:  # a contour needs a 2-D grid
                ax.contour(ux, up, stable[order].reshape(len(up), len(ux)), levels=[0.5], colors="white",
                           linewidths=1.5)
        else:
            mesh = ax.scatter(xv, phi0, c=val, cmap="viridis", s=12)
            ax.scatter(xv[stable == 0], phi0[stable == 0], marker="x", c="white", s=8, linewidths=0.6)
        fig.colorbar(mesh, ax=ax, label=f"log10 max |Δφ| against {config.reference} [deg]")
        ax.set_xlabel(x)
        ax.set_ylabel("initial pitch φ0 [deg]")
        ax.set_title(f"{sim}: worst pitch error ({config.scenario})\nwhite: edge of the region where "
                     f"{config.reference} stabilises")
    atomic.save_figure(fig, path, dpi=100)
    plt.close(fig)
