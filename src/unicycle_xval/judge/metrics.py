"""Error metrics of a trajectory against the reference, and each scenario's own figures.

:data:`METRICS` is the one table of what is measured: each row names the metric (its key in ``summary.json``),
how it is computed, its unit, whether the tolerance file may bound it, how the report shows it and what the
diagnosis calls it. The metrics, the tolerance keys, the report's columns and the diagnosis wording all read it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Literal

import numpy as np

from ..core.params import Params
from ..core.scenarios import Scenario
from ..core.trajectory import Trajectory

Series = Callable[[Trajectory, Trajectory], np.ndarray]

_DEG = 180.0 / math.pi


@dataclass(frozen=True)
class Metric:
    """One error metric.

    ``series(traj, ref)`` is the signed error per sample in SI units (rad, m, V, ...); ``reduce`` makes it one
    number (``max_abs`` or ``rms``), which ``factor`` turns into the metric's unit (e.g. degrees). ``bound``: the
    tolerance file may set a limit on it. ``column`` (the report's header, shown times ``column_factor``) and
    ``quantity`` (what the diagnosis calls it) are the words around it.
    """

    key: str
    series: Series
    reduce: Literal["max_abs", "rms"]
    meaning: str
    factor: float = 1.0
    bound: bool = False
    column: str = ""
    column_factor: float = 1.0
    quantity: str = ""

    def value(self, traj: Trajectory, ref: Trajectory) -> float:
        e = self.series(traj, ref)
        v = float(np.max(np.abs(e))) if self.reduce == "max_abs" else float(np.sqrt(np.mean(e**2)))
        return v * self.factor if self.factor != 1.0 else v

    def per_sample(self, traj: Trajectory, ref: Trajectory) -> np.ndarray:
        """|error| per sample in the metric's unit (what a bound is compared with, sample by sample)."""
        return np.abs(self.series(traj, ref)) * self.factor


def _state(column: str) -> Series:
    return lambda traj, ref: getattr(traj, column) - getattr(ref, column)


#: The reference's hub is stuck over an interval where its angle theta - phi moves less than this [rad] (exact
#: stick-slip holds it to round-off, ~1e-16).
STUCK_RAD = 1e-12


def _creep(traj: Trajectory, ref: Trajectory) -> np.ndarray:
    """The simulator's hub rotation |d(theta - phi)| accumulated over the intervals where the reference's hub is
    stuck: how far a dry friction that should hold creeps."""
    stuck = np.abs(np.diff(ref.theta - ref.phi)) <= STUCK_RAD
    moved = np.where(stuck, np.abs(np.diff(traj.theta - traj.phi)), 0.0)
    return np.concatenate([[0.0], np.cumsum(moved)])


def _slip(traj: Trajectory, ref: Trajectory) -> np.ndarray:
    return traj.diagnostics["slip_m"] if "slip_m" in traj.diagnostics else np.zeros(len(traj))


METRICS: tuple[Metric, ...] = (
    Metric("max_abs_phi_err_rad", _state("phi"), "max_abs", "largest |phi - phi_ref| [rad]"),
    Metric("rms_phi_err_rad", _state("phi"), "rms", "RMS of phi - phi_ref [rad]",
           column="RMS Δφ [deg]", column_factor=_DEG),
    Metric("max_abs_x_err_m", _state("x"), "max_abs", "largest |x - x_ref| [m]", bound=True,
           column="max |Δx| [mm]", column_factor=1e3, quantity="x"),
    Metric("rms_x_err_m", _state("x"), "rms", "RMS of x - x_ref [m]"),
    Metric("max_abs_phi_dot_err_rad_s", _state("phi_dot"), "max_abs", "largest |phi_dot - phi_dot_ref| [rad/s]",
           column="max |Δφ̇| [rad/s]"),
    Metric("rms_phi_dot_err_rad_s", _state("phi_dot"), "rms", "RMS of phi_dot - phi_dot_ref [rad/s]"),
    Metric("max_abs_u_err_V", _state("u"), "max_abs", "largest |u - u_ref| [V]", column="max |Δu| [V]"),
    Metric("max_abs_phi_err_deg", _state("phi"), "max_abs", "largest |phi - phi_ref| [deg]", factor=_DEG,
           bound=True, column="max |Δφ| [deg]", quantity="phi"),
    Metric("max_abs_slip_m", _slip, "max_abs", "largest |x - rw theta| [m] (contact-rolling simulators only)",
           bound=True, column="max slip [mm]", column_factor=1e3, quantity="slip"),
    Metric("max_hub_creep_rad", _creep, "max_abs", "hub rotation [rad] while the reference's hub is stuck (dry "
           "friction that creeps instead of holding)", quantity="hub creep"),
)
BY_KEY: dict[str, Metric] = {m.key: m for m in METRICS}
#: The metrics a tolerance file may bound, with their meaning.
BOUNDED: dict[str, str] = {m.key: m.meaning for m in METRICS if m.bound}
#: The metric columns of the report, in order.
COLUMNS: tuple[Metric, ...] = tuple(BY_KEY[k] for k in ("max_abs_phi_err_deg", "rms_phi_err_rad", "max_abs_x_err_m",
                                                       "max_abs_phi_dot_err_rad_s", "max_abs_u_err_V",
                                                       "max_abs_slip_m"))


def error_metrics(traj: Trajectory, ref: Trajectory) -> dict[str, float]:
    """Every metric of :data:`METRICS` for ``traj`` against ``ref`` sampled at the same instants, and the largest
    size of each engine diagnostic (``max_abs_<name>``: slip, penetration, constraint residual, ...)."""
    if len(traj) != len(ref) or not np.array_equal(traj.t, ref.t):
        raise ValueError(f"{traj.simulator} and {ref.simulator}: trajectories are not sampled at the same instants")
    m = {metric.key: metric.value(traj, ref) for metric in METRICS if metric.key != "max_abs_slip_m"}
    for name, values in traj.diagnostics.items():
        m[f"max_abs_{name}"] = float(np.max(np.abs(values)))
    return m


def estimate_error(traj: Trajectory, other: Trajectory, *, order: float, ratio: float) -> dict[str, float]:
    """A run's own integration error from a second run at ``ratio`` times its resolution (Richardson): with the
    error ~ C h^order, ``e(h) = |y_h - y_(ratio h)| / |ratio^order - 1|``, per sample; the largest over the run, for
    the metrics whose bars are derived (pitch [deg], axle position [m])."""
    scale = 1.0 / abs(ratio**order - 1.0)
    return {"max_abs_phi_err_deg": float(np.max(np.abs(traj.phi - other.phi))) * scale * _DEG,
            "max_abs_x_err_m": float(np.max(np.abs(traj.x - other.x))) * scale}


def first_exceedance(traj: Trajectory, ref: Trajectory, limits: dict[str, float]) -> tuple[float, str] | None:
    """(time [s], metric key) at which an error first leaves its bound in ``limits``, or None."""
    first: tuple[float, str] | None = None
    for key, bound in limits.items():
        over = np.nonzero(BY_KEY[key].per_sample(traj, ref) > bound)[0]
        if over.size and (first is None or traj.t[over[0]] < first[0]):
            first = (float(traj.t[over[0]]), key)
    return first


def scenario_figures(traj: Trajectory, scenario: Scenario, params: Params) -> dict[str, float | None]:
    """The scenario's own figures for one trajectory: final pitch, overshoot, settling time, saturation.

    The target is upright for a closed-loop run and hanging down (phi = pi) for an open-loop fall. Settling time is
    the first instant from which |phi - target| stays within 2 % of the initial distance to the target; overshoot is
    the largest excursion past the target, away from the start (closed loop only).
    """
    target = 0.0 if scenario.control else math.pi
    err = traj.phi - target
    band = 0.02 * abs(scenario.phi0_rad - target)
    outside = np.nonzero(np.abs(err) > band)[0]
    settled = outside.size == 0 or outside[-1] < len(traj) - 1
    settling = float(traj.t[outside[-1] + 1]) if outside.size and settled else (0.0 if settled else None)
    overshoot = None
    if scenario.control:
        overshoot = math.degrees(max(0.0, float(np.max(-math.copysign(1.0, scenario.phi0_rad) * err))))
    saturated = float(np.count_nonzero(np.abs(traj.u) >= params.controller.u_max)) * params.controller.dt
    return {"final_phi_deg": math.degrees(float(traj.phi[-1])), "peak_overshoot_deg": overshoot,
            "settling_time_s": settling, "time_saturated_s": saturated}


#: A failed pair has no errors to report: the metric keys are there, with no value (null in summary.json).
FAILED_METRICS: dict[str, float | None] = {"max_abs_phi_err_rad": None, "rms_phi_err_rad": None,
                                           "max_abs_x_err_m": None, "max_abs_phi_err_deg": None}
