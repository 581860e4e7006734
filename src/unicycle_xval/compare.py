"""Compare simulators with a reference: error metrics, tolerances, verdicts.

The one implementation behind ``scripts/compare.py`` and the pytest conformance matrix.
"""

from __future__ import annotations

import math
import time
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from .loop import simulate
from .params import Params, read_toml
from .scenarios import SCENARIOS, Scenario
from .simulators import SIMULATORS, make_plant
from .trajectory import Trajectory

VERDICTS = ("agree", "flagged", "failed")
TOLERANCE_KEYS = {
    "max_abs_phi_err_deg": "largest |phi - phi_ref| [deg]",
    "max_abs_x_err_m": "largest |x - x_ref| [m]",
    "max_abs_slip_m": "largest |x - rw theta| [m]",
}


class ToleranceError(ValueError):
    """A malformed tolerance file; the message names the entry and the reason."""


@dataclass(frozen=True)
class Tolerance:
    simulator: str
    limits: Mapping[str, float]  # TOLERANCE_KEYS -> bound, for every scenario ...
    reason: str
    by_scenario: Mapping[str, Mapping[str, float]] = field(default_factory=dict)  # ... unless tightened here

    def limits_for(self, scenario: str | None) -> dict[str, float]:
        """The bounds on ``scenario``: the simulator's own, with that scenario's overrides."""
        return {**self.limits, **self.by_scenario.get(scenario or "", {})}


@dataclass(frozen=True)
class KnownDiscrepancy:
    simulators: frozenset[str]
    references: frozenset[str]
    scenarios: frozenset[str]
    explanation: str

    def covers(self, scenario: str, simulator: str, reference: str) -> bool:
        return simulator in self.simulators and reference in self.references and scenario in self.scenarios


@dataclass(frozen=True)
class Tolerances:
    by_simulator: Mapping[str, Tolerance]
    known: tuple[KnownDiscrepancy, ...]
    source: str

    def for_simulator(self, simulator: str) -> Tolerance:
        try:
            return self.by_simulator[simulator]
        except KeyError:
            raise ToleranceError(f"{self.source}: no tolerance for simulator {simulator!r}") from None

    def for_pair(self, simulator: str, reference: str, scenario: str | None = None) -> Tolerance:
        """The bounds a simulator is held to against ``reference``: the looser of the two simulators' own.

        A reference is trusted only as far as its own tolerance, so ``mujoco`` against ``paper`` is held to the
        paper model's bar, and the pair (paper, lagrange) gets the same bounds whichever is the reference.
        Slip is the simulator's own diagnostic and keeps its own bound.
        """
        sim, ref = self.for_simulator(simulator), self.for_simulator(reference)
        own, theirs = sim.limits_for(scenario), ref.limits_for(scenario)
        limits = {k: v if k == "max_abs_slip_m" else max(v, theirs.get(k, v)) for k, v in own.items()}
        return Tolerance(simulator, limits, sim.reason)

    def known_for(self, scenario: str, simulator: str, reference: str) -> KnownDiscrepancy | None:
        return next((k for k in self.known if k.covers(scenario, simulator, reference)), None)

    def expected_verdict(self, scenario: str, simulator: str, reference: str) -> str:
        return "flagged" if self.known_for(scenario, simulator, reference) else "agree"


def _names(entry: str, key: str, value: Any, valid: Iterable[str]) -> frozenset[str]:
    valid = list(valid)
    if value == "*":
        return frozenset(valid)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ToleranceError(f"{entry}.{key}: must be a list of names or \"*\"")
    unknown = [v for v in value if v not in valid]
    if unknown:
        raise ToleranceError(f"{entry}.{key}: unknown name {unknown[0]!r} (expected one of: {', '.join(valid)})")
    return frozenset(value)


def _limits(where: str, entry: Mapping[str, Any]) -> dict[str, float]:
    limits = {}
    for key, value in entry.items():
        if key not in TOLERANCE_KEYS:
            raise ToleranceError(f"{where}.{key}: unknown key (expected one of: {', '.join(TOLERANCE_KEYS)})")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ToleranceError(f"{where}.{key}: must be a finite number > 0, got {value!r}")
        limits[key] = float(value)
    return limits


def load_tolerances(path: str | Path | None = None) -> Tolerances:
    """Read the tolerance file (default: the packaged ``tolerances.toml``) and check every entry."""
    if path is None:
        data = tomllib.loads(resources.files(__package__).joinpath("tolerances.toml").read_text(encoding="utf-8"))
        source = "tolerances.toml"
    else:
        data, source = read_toml(path, what="tolerance file", error=ToleranceError), str(path)
    unknown = set(data) - {"simulator", "known"}
    if unknown:
        raise ToleranceError(f"{source}: unknown table {sorted(unknown)[0]!r} (expected simulator, known)")
    by_sim: dict[str, Tolerance] = {}
    for name, entry in data.get("simulator", {}).items():
        where = f"{source}: simulator.{name}"
        if name not in SIMULATORS:
            raise ToleranceError(f"{where}: unknown simulator (expected one of: {', '.join(SIMULATORS)})")
        limits = _limits(where, {k: v for k, v in entry.items() if k not in ("reason", "scenarios")})
        overrides = entry.get("scenarios", {})
        if not isinstance(overrides, dict):
            raise ToleranceError(f"{where}.scenarios: must be a table of scenario tables")
        by_scenario = {}
        for scenario, values in overrides.items():
            if scenario not in SCENARIOS:
                raise ToleranceError(f"{where}.scenarios.{scenario}: unknown scenario "
                                     f"(expected one of: {', '.join(SCENARIOS)})")
            if not isinstance(values, dict):
                raise ToleranceError(f"{where}.scenarios.{scenario}: must be a table of bounds")
            by_scenario[scenario] = _limits(f"{where}.scenarios.{scenario}", values)
        if not isinstance(entry.get("reason"), str) or not entry["reason"].strip():
            raise ToleranceError(f"{where}: every tolerance needs a `reason`")
        by_sim[name] = Tolerance(name, limits, " ".join(entry["reason"].split()), by_scenario)
    known = []
    for i, entry in enumerate(data.get("known", [])):
        where = f"{source}: known[{i}]"
        extra = set(entry) - {"simulators", "references", "scenarios", "explanation"}
        if extra:
            raise ToleranceError(f"{where}.{sorted(extra)[0]}: unknown key")
        if not isinstance(entry.get("explanation"), str):
            raise ToleranceError(f"{where}: needs an `explanation`")
        known.append(KnownDiscrepancy(
            simulators=_names(where, "simulators", entry.get("simulators"), SIMULATORS),
            references=_names(where, "references", entry.get("references"), SIMULATORS),
            scenarios=_names(where, "scenarios", entry.get("scenarios"), SCENARIOS),
            explanation=" ".join(entry["explanation"].split()),
        ))
    return Tolerances(by_sim, tuple(known), source)


# --- metrics ----------------------------------------------------------------------------------------------
def error_metrics(traj: Trajectory, ref: Trajectory) -> dict[str, float]:
    """Errors of ``traj`` against ``ref`` sampled at the same instants (SI units)."""
    if len(traj) != len(ref) or not np.array_equal(traj.t, ref.t):
        raise ValueError(f"{traj.simulator} and {ref.simulator}: trajectories are not sampled at the same instants")
    d_phi = traj.phi - ref.phi
    d_x = traj.x - ref.x
    d_phid = traj.phi_dot - ref.phi_dot
    d_u = traj.u - ref.u
    m = {
        "max_abs_phi_err_rad": float(np.max(np.abs(d_phi))),
        "rms_phi_err_rad": float(np.sqrt(np.mean(d_phi**2))),
        "max_abs_x_err_m": float(np.max(np.abs(d_x))),
        "rms_x_err_m": float(np.sqrt(np.mean(d_x**2))),
        "max_abs_phi_dot_err_rad_s": float(np.max(np.abs(d_phid))),
        "rms_phi_dot_err_rad_s": float(np.sqrt(np.mean(d_phid**2))),
        "max_abs_u_err_V": float(np.max(np.abs(d_u))),
    }
    m["max_abs_phi_err_deg"] = math.degrees(m["max_abs_phi_err_rad"])
    # the engine's own diagnostics (slip, penetration, constraint residual, ...): their largest size over the run
    for name, values in traj.diagnostics.items():
        m[f"max_abs_{name}"] = float(np.max(np.abs(values)))
    return m


def _limit_series(traj: Trajectory, ref: Trajectory, key: str) -> np.ndarray:
    if key == "max_abs_phi_err_deg":
        return np.degrees(np.abs(traj.phi - ref.phi))
    if key == "max_abs_x_err_m":
        return np.abs(traj.x - ref.x)
    return np.abs(traj.diagnostics["slip_m"]) if "slip_m" in traj.diagnostics else np.zeros(len(traj))


def first_exceedance(traj: Trajectory, ref: Trajectory, tol: Tolerance) -> tuple[float, str] | None:
    """(time [s], metric) at which an error first leaves its tolerance, or None."""
    first: tuple[float, str] | None = None
    for key, bound in tol.limits.items():
        over = np.nonzero(_limit_series(traj, ref, key) > bound)[0]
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


# --- results ----------------------------------------------------------------------------------------------
@dataclass
class PairResult:
    """One (scenario, simulator) compared with the reference."""

    scenario: str
    simulator: str
    reference: str
    verdict: str
    expected: str
    metrics: dict[str, float | None] = field(default_factory=dict)
    diagnosis: str = ""
    first_exceedance: tuple[float, str] | None = None
    figures: dict[str, float | None] = field(default_factory=dict)
    trajectory: Trajectory | None = None
    run_time_s: float = 0.0

    @property
    def as_expected(self) -> bool:
        return self.verdict == self.expected

    def to_json(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "simulator": self.simulator,
            "reference": self.reference,
            "verdict": self.verdict,
            "expected_verdict": self.expected,
            "metrics": self.metrics,
            "figures": self.figures,
            "first_exceedance": None if self.first_exceedance is None else
            {"t_s": self.first_exceedance[0], "metric": self.first_exceedance[1]},
            "diagnosis": self.diagnosis,
            "run_time_s": self.run_time_s,
        }


def judge(traj: Trajectory, ref: Trajectory, reference: str, tolerances: Tolerances) -> PairResult:
    """Metrics and verdict of one simulated trajectory against the reference trajectory."""
    tol = tolerances.for_pair(traj.simulator, reference, traj.scenario)
    metrics = error_metrics(traj, ref)
    over = {k: metrics[k] for k, bound in tol.limits.items() if k in metrics and metrics[k] > bound}
    verdict = "flagged" if over else "agree"
    return PairResult(
        scenario=traj.scenario, simulator=traj.simulator, reference=reference, verdict=verdict,
        expected=tolerances.expected_verdict(traj.scenario, traj.simulator, reference), metrics=metrics,
        first_exceedance=first_exceedance(traj, ref, tol) if over else None, trajectory=traj,
    )


def run_simulator(name: str, scenario: Scenario, params: Params,
                  options: Mapping[str, Any] | None = None) -> Trajectory:
    """Build ``name`` from ``params`` (with plant ``options`` over its registered ones) and run ``scenario``."""
    with make_plant(name, params, **(options or {})) as plant:
        return simulate(plant, scenario, params)


@dataclass
class Comparison:
    reference: str
    params: Params
    simulator_params: Mapping[str, Params]
    results: list[PairResult]
    references: dict[str, Trajectory]
    scenarios: dict[str, Scenario]
    simulator_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    @property
    def all_as_expected(self) -> bool:
        return all(r.as_expected for r in self.results)


def compare(
    scenarios: Sequence[str | Scenario],
    simulators: Sequence[str],
    *,
    reference: str = "lagrange",
    params: Params,
    simulator_params: Mapping[str, Params] | None = None,
    simulator_options: Mapping[str, Mapping[str, Any]] | None = None,
    tolerances: Tolerances | None = None,
    progress: Callable[[str], None] | None = None,
) -> Comparison:
    """Run every (scenario, simulator) and judge it against ``reference`` (which runs with ``params``).

    ``simulator_params`` gives a simulator its own parameter set (a deliberate modelling error, or a
    sensitivity study) while the reference keeps ``params``. ``simulator_options`` gives a simulator plant
    options over its registered ones (e.g. ``{"mujoco": {"model_file": "my.xml"}}``), wherever it is built: as
    a simulator, as the reference, and for the diagnosis. A simulator that raises or diverges is ``failed``;
    the others carry on. A failure of the reference itself raises.
    """
    from .diagnose import diagnose  # local: diagnose needs the engines, compare does not

    tolerances = tolerances or load_tolerances()
    simulator_params = dict(simulator_params or {})
    simulator_options = {name: dict(options) for name, options in (simulator_options or {}).items()}
    results: list[PairResult] = []
    refs: dict[str, Trajectory] = {}
    used: dict[str, Scenario] = {}
    for item in scenarios:
        scenario = SCENARIOS[item] if isinstance(item, str) else item
        sc_name = scenario.name
        used[sc_name] = scenario
        ref = run_simulator(reference, scenario, params, simulator_options.get(reference))
        refs[sc_name] = ref
        for sim in simulators:
            if progress:
                progress(f"{sc_name} / {sim}")
            sim_params = simulator_params.get(sim, params)
            expected = tolerances.expected_verdict(sc_name, sim, reference)
            t0 = time.perf_counter()
            try:
                traj = ref if (sim == reference and sim_params == params) else run_simulator(
                    sim, scenario, sim_params, simulator_options.get(sim))
                run_time = time.perf_counter() - t0
                result = judge(traj, ref, reference, tolerances)
                result.figures = scenario_figures(traj, scenario, sim_params)
            except Exception as exc:  # an engine's own error types (pybullet.error, mujoco.FatalError) too
                results.append(PairResult(sc_name, sim, reference, "failed", expected, metrics=dict(FAILED_METRICS),
                                          diagnosis=f"{type(exc).__name__}: {' '.join(str(exc).split())}"))
                continue
            result.run_time_s = run_time
            if result.verdict == "flagged":
                try:
                    result.diagnosis = diagnose(result, ref, tolerances, scenario=scenario, params=params,
                                                sim_params=sim_params, simulator_options=simulator_options)
                except Exception as exc:  # the verdict stands; say why there is no diagnosis
                    result.diagnosis = f"diagnosis failed: {type(exc).__name__}: {' '.join(str(exc).split())}"
            results.append(result)
    return Comparison(reference, params, simulator_params, results, refs, used, simulator_options)
