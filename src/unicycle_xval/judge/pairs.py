"""One pair: run a simulator on a scenario against the reference's run, and judge and diagnose it.

:class:`PairRunner` holds a process's plants (built once, reset for every run) and runs :class:`PairTask`s, in
the comparison's own process or in a worker (:mod:`unicycle_xval.judge.parallel`); :func:`judge` turns one trajectory
into a verdict under its bars, :func:`step_parity` measures the one-interval map.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from . import diagnose
from ..core.loop import simulate
from .metrics import FAILED_METRICS, error_metrics, estimate_error, first_exceedance, scenario_figures
from ..core.params import Params
from ..core.plant import Plant
from .results import PairResult
from ..core.scenarios import Scenario
from ..core.simulators import get_simulator, make_plant
from .tolerances import Bar, Tolerances
from ..core.trajectory import Trajectory
from .validity import Note, reference_notes


def judge(traj: Trajectory, ref: Trajectory, reference: str, bars: Mapping[str, Bar], *,
          expected: str = "agree") -> PairResult:
    """Metrics and verdict of one simulated trajectory against the reference trajectory, under ``bars``."""
    metrics = error_metrics(traj, ref)
    limits = {k: b.bound for k, b in bars.items() if k in metrics or k == "max_abs_slip_m"}
    over = {k: metrics[k] for k, bound in limits.items() if k in metrics and metrics[k] > bound}
    verdict = "flagged" if over else "agree"
    return PairResult(
        scenario=traj.scenario, simulator=traj.simulator, reference=reference, verdict=verdict, expected=expected,
        metrics=metrics, first_exceedance=first_exceedance(traj, ref, limits) if over else None, trajectory=traj,
    )


def run_simulator(name: str, scenario: Scenario, params: Params,
                  options: Mapping[str, Any] | None = None) -> Trajectory:
    """Build ``name`` from ``params`` as ``scenario`` varies them (with plant ``options`` over its registered
    ones) and run ``scenario``."""
    params = scenario.params_for(params)
    with make_plant(name, params, **(options or {})) as plant:
        return simulate(plant, scenario, params)


def step_parity(plant: Plant, ref: Trajectory, scenario: Scenario) -> dict[str, float]:
    """The simulator's one-interval map against the reference's, from states spread over the reference
    trajectory (:func:`diagnose.samples`): reset the simulator to ``ref.state[k]``, advance one interval with
    ``ref.tau[k]``, compare with ``ref.state[k + 1]``. The largest differences [rad, rad/s]."""
    idx = diagnose.samples(ref)
    idx = idx[idx < len(ref) - 1]
    worst = np.zeros(4)
    for k in idx:
        plant.reset(ref.state[k], clamped=scenario.clamped, actuation=scenario.actuation)
        plant.advance(float(ref.tau[k]))
        worst = np.maximum(worst, np.abs(plant.observe().state - ref.state[k + 1]))
    return {"max_step_theta_err_rad": float(worst[0]), "max_step_phi_err_rad": float(worst[1]),
            "max_step_theta_dot_err_rad_s": float(worst[2]), "max_step_phi_dot_err_rad_s": float(worst[3])}


def _one_line(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"


class _Plants:
    """The plants of one run, each built once per parameter set, and each one's error-estimate twin (the same plant
    at a coarser resolution); closed together."""

    def __init__(self, options: Mapping[str, Mapping[str, Any]]) -> None:
        self.options = options  # by simulator: those of the task in hand (an ablation varies them per task)
        self._built: dict[tuple[str, bool, Params, str], Plant | Exception | None] = {}
        self._ratios: dict[tuple[str, bool, Params, str], float] = {}

    def _key(self, name: str, twin: bool, params: Params) -> tuple[str, bool, Params, str]:
        return name, twin, params, repr(sorted(self.options.get(name, {}).items()))

    def get(self, name: str, params: Params) -> Plant:
        key = self._key(name, False, params)
        if key not in self._built:
            try:
                self._built[key] = make_plant(name, params, **self.options.get(name, {}))
            except Exception as exc:  # an engine's own error types too: the pairs of this simulator fail
                self._built[key] = exc
        plant = self._built[key]
        if isinstance(plant, Exception):
            raise plant
        return plant

    def estimate(self, name: str, params: Params) -> tuple[Plant, float] | None:
        """The estimate twin of ``name`` and the ratio of its resolution, or None when there is none."""
        key = self._key(name, True, params)
        if key not in self._built:
            plant = self.get(name, params)
            est = plant.estimate_options()
            order = get_simulator(name).order
            if est is None or order is None:
                self._built[key] = None
            else:
                options, ratio = est
                twin = type(plant)(params, restore=tuple(sorted(plant.restored)), **options)  # the same defaults
                twin.name = name
                self._built[key] = twin
                self._ratios[key] = ratio  # kept here, not on the twin: an adapter's attributes are its own
        twin = self._built[key]
        if isinstance(twin, Exception):
            raise twin
        return None if twin is None else (twin, self._ratios[key])

    def close(self) -> None:
        for plant in self._built.values():
            if isinstance(plant, Plant):
                plant.close()


@dataclass
class _Reference:
    """What the comparison knows about the reference on one scenario."""

    traj: Trajectory
    estimate: dict[str, float] | None
    shadow_rad: float
    notes: list[Note]
    timing: dict[str, float] = dataclasses.field(default_factory=dict)  # [s]: run, estimate, shadow


def _estimate(plants: _Plants, name: str, traj: Trajectory, scenario: Scenario, params: Params
              ) -> dict[str, float] | None:
    twin = plants.estimate(name, params)
    if twin is None:
        return None
    plant, ratio = twin
    return estimate_error(traj, simulate(plant, scenario, params), order=get_simulator(name).order, ratio=ratio)


@dataclass(frozen=True)
class PairTask:
    """One (scenario, simulator) to run and judge: everything a worker needs, picklable."""

    index: int
    scenario: Scenario
    simulator: str
    reference: str
    params: Params  # the reference's
    sim_params: Params
    options: Mapping[str, Mapping[str, Any]]
    tolerances: Tolerances
    ref: "_Reference"
    verbose: bool = False  # say how far a long run has got (on stderr)


class PairRunner:
    """Runs pair tasks, every one on plants built for it alone: a plant, its error-estimate twin and the reference
    are built afresh for each run and closed after it, so that a pair computes the same bits whatever ran before
    it in the process (an engine's solver may keep state across resets: Drake's contact twin did, by 1e-4 of its
    error estimate)."""

    def __init__(self, options: Mapping[str, Mapping[str, Any]]) -> None:
        self.options = options

    def reference(self, name: str, scenario: Scenario, params: Params, *, verbose: bool = False) -> "_Reference":
        say = _say(f"{scenario.name} / {name} (reference)") if verbose and scenario.duration_s > LONG_RUN_S else None
        plants = _Plants(self.options)
        try:
            return _reference(plants, name, plants.get(name, params), scenario, params, say)
        finally:
            plants.close()

    def run(self, task: PairTask) -> PairResult:
        ref_plants, plants = _Plants(task.options), _Plants(task.options)
        try:
            ref_plant = ref_plants.get(task.reference, task.params)
            return _pair(plants, ref_plant, task.ref, task.simulator, task.reference, task.scenario,
                         task.sim_params, task.params, task.tolerances, verbose=task.verbose)
        finally:
            ref_plants.close()
            plants.close()

    def close(self) -> None:
        """Nothing is kept between runs: nothing to close (kept for the callers' ``try/finally``)."""


def _reference(plants: _Plants, name: str, plant: Plant, scenario: Scenario, params: Params,
               say: Callable[[float, float], None] | None = None) -> _Reference:
    """The reference on one scenario: its trajectory, its own error estimate, its shadow, its notes."""
    t0 = time.perf_counter()
    traj = simulate(plant, scenario, params, progress=say)
    t1 = time.perf_counter()
    estimate = _estimate(plants, name, traj, scenario, params)
    t2 = time.perf_counter()
    shadow = simulate(plant, dataclasses.replace(scenario, phi0_rad=scenario.phi0_rad + diagnose.SHADOW_RAD),
                      params)
    timing = {"run_s": t1 - t0, "estimate_s": t2 - t1, "shadow_s": time.perf_counter() - t2}
    return _Reference(traj, estimate, float(np.max(np.abs(shadow.phi - traj.phi))),
                      reference_notes(traj, scenario, params), timing)


#: A run longer than this [s of simulated time] reports its progress (with ``verbose``).
LONG_RUN_S = 60.0
#: Memory one sample of one kept trajectory takes [bytes] (8 columns and ~3 diagnostics of float64), and one
#: sample of a run in progress (Python floats in lists, before they become arrays), measured with tracemalloc.
KEPT_BYTES_PER_SAMPLE = 100
RUN_BYTES_PER_SAMPLE = 600


def memory_needed(samples: float, *, pairs: int, scenarios: int, jobs: int) -> float:
    """Bytes a comparison needs at its peak: every pair's and reference's trajectory kept, and one run (and its
    error-estimate twin) in progress per worker."""
    return samples * ((pairs + scenarios) * KEPT_BYTES_PER_SAMPLE + 2 * max(1, jobs) * RUN_BYTES_PER_SAMPLE)


def _say(label: str) -> Callable[[float, float], None]:
    import sys

    def say(t: float, duration: float) -> None:
        print(f"  {label}: {t:g} of {duration:g} s", file=sys.stderr, flush=True)
    return say


def _pair(plants: _Plants, ref_plant: Plant, r: _Reference, sim: str, reference: str, scenario: Scenario,
          sim_params: Params, params: Params, tolerances: Tolerances, verbose: bool = False) -> PairResult:
    """One pair run, judged and diagnosed (a failure of the simulator is a ``failed`` result)."""
    t0 = time.perf_counter()
    say = _say(f"{scenario.name} / {sim}") if verbose and scenario.duration_s > LONG_RUN_S else None
    try:
        if sim == reference and sim_params == params:
            plant, traj, estimate = ref_plant, r.traj, r.estimate
            t_run = t0
        else:
            plant = plants.get(sim, sim_params)
            traj = simulate(plant, scenario, sim_params, progress=say)
            t_run = time.perf_counter()
            estimate = _estimate(plants, sim, traj, scenario, sim_params)
        t_estimate = time.perf_counter()
        run_time = t_estimate - t0
        rw = float(getattr(plant, "rw", sim_params.plant.rw))
        bars = tolerances.bars(sim, reference, estimate=estimate, reference_estimate=r.estimate, rw=rw)
        result = judge(traj, r.traj, reference, bars)
        result.figures = scenario_figures(traj, scenario, sim_params)
        result.metrics.update(step_parity(plant, r.traj, scenario) if plant is not ref_plant else
                              dict.fromkeys(("max_step_theta_err_rad", "max_step_phi_err_rad",
                                             "max_step_theta_dot_err_rad_s", "max_step_phi_dot_err_rad_s"), 0.0))
        result.metrics["shadow_max_abs_phi_err_rad"] = r.shadow_rad
    except Exception as exc:  # an engine's own error types (pybullet.error, mujoco.FatalError) too
        return PairResult(scenario.name, sim, reference, "failed", "agree", metrics=dict(FAILED_METRICS),
                          diagnosis=_one_line(exc), causes=["engine-failed"])
    result.run_time_s = run_time
    result.bars = bars
    t_judged = time.perf_counter()
    try:
        terms = diagnose.term_table(plant, ref_plant, r.traj, scenario)
        accel = diagnose.acceleration_differences(plant, ref_plant, r.traj, scenario) if terms is None else None
        events = diagnose.contact_events(traj, scenario)
        result.terms = terms or []
        result.contact = events
        result.causes = diagnose.causes(result, terms, accel, events, bars, rw,
                                        hub_friction=params.plant.hub_friction)
        if result.verdict == "flagged":
            known = tolerances.known_for(scenario.name, sim, reference)
            result.diagnosis = diagnose.explain(result, r.traj, scenario, result.causes, terms, accel, events, bars,
                                                known.explanation if known else None)
    except Exception as exc:  # the verdict stands; say why there is no diagnosis
        result.diagnosis = f"diagnosis failed: {_one_line(exc)}"
    # where the pair's time went [s]: the simulator's run (its plant built), its error-estimate twin, the judging
    # (bars, metrics, the per-step parity from the reference's states), the diagnosis (terms, contact, causes)
    result.timing = {"run_s": t_run - t0, "estimate_s": t_estimate - t_run, "judge_s": t_judged - t_estimate,
                     "diagnosis_s": time.perf_counter() - t_judged}
    return result
