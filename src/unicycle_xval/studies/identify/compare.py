"""The same log identified with every simulator, side by side: "if I identify on engine A, is the model right on
engine B?".

For each parameter the verdict is **agree** when the engines' 95 % intervals (each with its engine's measured
step part, :mod:`.fit`) have a common point (for intervals on a line, pairwise overlap and a common point are the
same thing), else **disagree**, with the engines that leave the consensus named: those whose interval misses the
exact reference's (``lagrange``, when it is fitted), then, one at a time, the farthest from the median estimate in
units of its own interval, until the rest agree. Each one's cause is said in the diagnosis's words
(:mod:`unicycle_xval.judge.diagnose`): ``model`` (another model of the unicycle: the published mass matrix, an
ablation, or a fit whose residual the noise cannot explain), ``slip`` (a contact engine: the tyre's compliance
and creep, which an ideally rolling model does not have), or ``unexplained`` (neither the noise nor the engine's
step part covers the difference: a finding to look into).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ...core.params import Params
from ...core.simulators import SimulatorUnavailable, get_simulator
from .fit import Fit, fit_scipy
from .log import Log
from .problem import FitError, Problem, problem_for, segments, unknowns
from .sysid import available as sysid_available, fit_sysid

#: the exact reference (the suite's): when it is among the fits, the consensus is what overlaps its interval
REFERENCE = "lagrange"
#: the simulator whose fit is also made through mujoco.sysid
SYSID_SIMULATOR = "mujoco"


@dataclass
class Verdict:
    name: str
    unit: str
    agree: bool
    common: tuple[float, float] | None  # the interval every agreeing engine's contains
    outliers: list[tuple[str, str]] = field(default_factory=list)  # (simulator, cause)


@dataclass
class Identification:
    log: Log
    params: Params
    names: list[str]
    fits: dict[str, Fit]
    failed: dict[str, str]  # simulator -> why it has no fit (one line)
    sysid: Fit | None = None
    verdicts: list[Verdict] = field(default_factory=list)
    settings: dict[str, Any] = field(default_factory=dict)


def cause(simulator: str, fit: Fit) -> str:
    """Why ``simulator``'s estimate leaves the consensus, in the diagnosis's vocabulary (module docstring)."""
    spec = get_simulator(simulator)
    unexplained = "its best fit leaves a residual the log's noise cannot explain"
    if "consistent" not in spec.tags:
        return f"model: {spec.description}" + ("" if fit.explained else f"; {unexplained}")
    if not fit.explained:
        return f"model: {unexplained}"
    if "contact" in spec.tags:
        return "slip: the tyre's contact compliance and creep, which the ideally rolling models do not have"
    return "unexplained: the difference is more than the noise and the engine's measured step part"


def _share(estimates) -> bool:
    """Whether the intervals have a common point."""
    es = list(estimates)
    return max(e.interval[0] for e in es) <= min(e.interval[1] for e in es)


def verdicts(fits: Mapping[str, Fit], names: Sequence[str], reference: str = REFERENCE) -> list[Verdict]:
    """One :class:`Verdict` per fitted parameter over the fits (see the module docstring)."""
    out = []
    for name in names:
        ests = {s: f.estimate(name) for s, f in fits.items()}
        usable = {s: e for s, e in ests.items() if math.isfinite(e.half_width)}
        if not usable:
            out.append(Verdict(name, next(iter(ests.values())).unit if ests else "", False, None,
                               [(s, "no interval: the log does not bound it") for s in ests]))
            continue
        unit = next(iter(usable.values())).unit
        left = dict(usable)
        if reference in left and not _share(left.values()):  # the reference anchors the consensus
            ref = left[reference].interval
            left = {s: e for s, e in left.items() if e.interval[0] <= ref[1] and ref[0] <= e.interval[1]}
        removed = [s for s in usable if s not in left]
        while len(left) > 1 and not _share(left.values()):
            med = float(np.median([e.value for e in left.values()]))
            far = max(left, key=lambda s: abs(left[s].value - med) / max(left[s].half_width, 1e-300))
            removed.append(far)
            del left[far]
        common = (max(e.interval[0] for e in left.values()), min(e.interval[1] for e in left.values()))
        outliers = [(s, cause(s, fits[s])) for s in removed]
        outliers += [(s, "no interval: the log does not bound it") for s in ests if s not in usable]
        out.append(Verdict(name, unit, not outliers, common, outliers))
    return out


def _fit_one(task: tuple) -> tuple[str, Fit | None, Fit | None, str | None]:
    """One simulator's fit (and MuJoCo's through mujoco.sysid), or why it has none: a worker's job."""
    sim, log, params, unk, segs, noise, actuation, clamped, sysid = task
    try:
        with Problem(sim, params, log, unk, actuation=actuation, clamped=clamped, noise=noise,
                     segments=segs) as problem:
            fit = fit_scipy(problem)
            return sim, fit, fit_sysid(problem) if sysid else None, None
    except (FitError, SimulatorUnavailable) as exc:
        return sim, None, None, " ".join(str(exc).split())


def identify(log: Log, params: Params, simulators: Sequence[str], names: Sequence[str], *, actuation: str,
             clamped: bool, bounds: Mapping[str, tuple[float, float]] | None = None,
             noise: Mapping[str, float] | None = None, segment: float | None = None, sysid: bool = True,
             jobs: int = 1, progress: Callable[[str], None] | None = None) -> Identification:
    """Fit ``names`` to ``log`` with every simulator (and MuJoCo's also through ``mujoco.sysid``), in ``jobs``
    worker processes (each fit is independent of the others: the same results whatever ``jobs`` is). A simulator
    that cannot run or whose fit fails is named in ``failed`` with why; the others are compared."""
    say = progress or (lambda what: None)
    segs = segments(log, params, length=segment)
    unk = unknowns(params, names, log, clamped=clamped, bounds=bounds, segments=segs)
    names = [u.name for u in unk if u.fitted]  # "plant.If" is "If"
    use_sysid = sysid and sysid_available() is None
    tasks = [(sim, log, params, unk, segs, noise, actuation, clamped, use_sysid and sim == SYSID_SIMULATOR)
             for sim in simulators]
    done: dict[str, tuple] = {}
    if jobs <= 1 or len(tasks) == 1:
        for task in tasks:
            say(f"{task[0]}: fitting {', '.join(names)}" + (" (and through mujoco.sysid)" if task[-1] else ""))
            done[task[0]] = _fit_one(task)
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed
        from concurrent.futures.process import BrokenProcessPool

        # the engines that cost most first, so that the last to finish is a short one
        order = sorted(tasks, key=lambda t: ("analytic" in get_simulator(t[0]).tags, "contact" not in
                                             get_simulator(t[0]).tags))
        pool = ProcessPoolExecutor(min(jobs, len(tasks)), mp_context=multiprocessing.get_context("spawn"))
        try:
            futures = {pool.submit(_fit_one, task): task[0] for task in order}
            say(f"fitting {', '.join(names)} with {len(tasks)} simulators on {jobs} workers")
            for future in as_completed(futures):
                sim = futures[future]
                try:
                    done[sim] = future.result()
                except BrokenProcessPool as exc:
                    done[sim] = (sim, None, None, f"its worker process died ({exc})")
                say(f"{sim}: done")
        except BaseException:  # Ctrl-C or a kill: the workers are stopped, not waited for
            for process in list(getattr(pool, "_processes", {}).values()):  # no public terminate before 3.14
                process.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
    fits = {sim: done[sim][1] for sim in simulators if done[sim][1] is not None}
    failed = {sim: done[sim][3] for sim in simulators if done[sim][1] is None}
    sysid_fit = next((done[sim][2] for sim in simulators if done[sim][2] is not None), None)
    return Identification(log, params, list(names), fits, failed, sysid_fit, verdicts(fits, names),
                          {"actuation": actuation, "clamped": clamped, "open_loop": log.input is not None,
                           "segments": [[float(log.t[a]), float(log.t[b - 1])] for a, b in segs]})


def check_identifiable(log: Log, params: Params, simulator: str, names: Sequence[str], *, actuation: str,
                       clamped: bool, bounds: Mapping[str, tuple[float, float]] | None = None,
                       noise: Mapping[str, float] | None = None, segment: float | None = None) -> str | None:
    """Before any fit: None when the log depends on every parameter of ``names`` on ``simulator`` at the start,
    else one line naming those it does not depend on and why (a clamped wheel, an input that excites nothing)."""
    with problem_for(simulator, params, log, names, actuation=actuation, clamped=clamped, bounds=bounds,
                     noise=noise, segment=segment) as problem:
        dead = problem.insensitive(problem.jacobian(problem.z0))
        if not dead:
            return None
        parts = [f"{u.name} ({problem.why_insensitive(u)}; relative sensitivity {s:.1e})" for u, s in dead]
    return (f"{log.path}: cannot identify {', '.join(parts)}: fit without "
            f"{'it' if len(dead) == 1 else 'them'} or log a motion that excites {'it' if len(dead) == 1 else 'them'}")
