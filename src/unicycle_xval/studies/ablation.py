"""What each engine's hidden defaults cost: from the suite's tuned setup, each default restored alone, on every
scenario, judged against the reference like any pair.

Every engine adapter lists the settings the suite changes from the engine's out-of-the-box values
(``Plant.HIDDEN_DEFAULTS``: what the engine does, what the suite sets, where the default is documented); the plant
option ``restore`` puts named ones back (``"all"`` is the ``defaults`` profile: the engine as its documentation's
first example sets it up). :func:`run` runs one pair per (simulator, default, scenario) through the comparison's
own machinery (:class:`~unicycle_xval.judge.pairs.PairRunner`, on worker processes with ``jobs`` > 1), so each row has
the same metrics, bars and diagnosis as a compared pair, and the rows are sorted by their effect on the pitch.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

from ..judge.pairs import PairRunner, PairTask
from ..judge.parallel import run_pairs
from ..core.params import Params
from ..core.plant import HiddenDefault
from ..report.document import Block, Heading, Table, Text
from ..judge.results import PairResult
from ..core.scenarios import SCENARIOS, Scenario
from ..core.simulators import get_simulator, make_plant
from ..judge.tolerances import Tolerances, load_tolerances

#: The ideal-plant scenarios: the defaults' cost on the plant every engine models (the open-question scenarios
#: add physics of their own).
IDEAL = tuple(name for name, s in SCENARIOS.items() if not s.variant)


def hidden_defaults(simulator: str) -> tuple[HiddenDefault, ...]:
    """The hidden defaults of ``simulator``'s plant class (empty for the analytic ones)."""
    return tuple(getattr(get_simulator(simulator).load(), "HIDDEN_DEFAULTS", ()))


@dataclass(frozen=True)
class Row:
    simulator: str
    default: HiddenDefault
    result: PairResult

    def to_json(self) -> dict[str, Any]:
        m = self.result.metrics
        return {"simulator": self.simulator, "default": self.default.name,
                "engine_value": self.default.engine_value, "suite_value": self.default.suite_value,
                "source": self.default.source, "scenario": self.result.scenario,
                "max_abs_phi_err_deg": m.get("max_abs_phi_err_deg"), "max_abs_x_err_m": m.get("max_abs_x_err_m"),
                "max_slip_m": m.get("max_abs_slip_m"), "max_step_phi_err_rad": m.get("max_step_phi_err_rad"),
                "verdict": self.result.verdict, "causes": list(self.result.causes),
                "diagnosis": self.result.diagnosis}


def _effect(row: Row | PairResult) -> float:
    v = (row.result if isinstance(row, Row) else row).metrics.get("max_abs_phi_err_deg")
    return math.inf if v is None else float(v)


@dataclass
class Ablation:
    """A report section (:class:`unicycle_xval.judge.results.Section`): ``summary.json`` key ``ablation``."""

    rows: list[Row]
    baseline: dict[tuple[str, str], float] = field(default_factory=dict)  # (simulator, scenario) -> the suite's
    #: the work done (``scripts/bench.py``): pairs run (the baselines included), rows not run again, and the pairs'
    #: run, estimate, judge and diagnosis seconds summed over the workers
    work: dict[str, float] = field(default_factory=dict)
    key = "ablation"

    def to_json(self) -> list[dict[str, Any]]:  # type: ignore[override]
        return [r.to_json() for r in self.rows]

    def worst(self) -> list[tuple[str, HiddenDefault, Row]]:
        """Per (simulator, default), the scenario where it costs most, sorted by that cost."""
        by: dict[tuple[str, str], Row] = {}
        for r in self.rows:
            k = (r.simulator, r.default.name)
            if k not in by or _effect(r) > _effect(by[k]):
                by[k] = r
        return sorted(((r.simulator, r.default, r) for r in by.values()), key=lambda t: -_effect(t[2]))

    def cause_of(self, simulator: str, scenario: str) -> Row | None:
        """The default that costs ``simulator`` most on ``scenario`` (None when none was ablated there)."""
        rows = [r for r in self.rows if r.simulator == simulator and r.result.scenario == scenario]
        return max(rows, key=_effect) if rows else None

    def blocks(self, folder: Path | None = None) -> list[Block]:
        head = ["simulator", "default", "out of the box", "the suite's", "worst max |Δphi| [deg]", "on",
                "nothing restored there [deg]", "max |Δx| [mm]", "slip [mm]", "flagged", "source"]
        rows = []
        for sim, d, r in self.worst():
            m = r.result.metrics
            flagged = sum(1 for x in self.rows if x.simulator == sim and x.default.name == d.name
                          and x.result.verdict != "agree")
            total = sum(1 for x in self.rows if x.simulator == sim and x.default.name == d.name)
            rows.append([sim, d.name, d.engine_value, d.suite_value, _fmt(m.get("max_abs_phi_err_deg")),
                         r.result.scenario, _fmt(self.baseline.get((sim, r.result.scenario))),
                         _fmt(m.get("max_abs_x_err_m"), 1e3), _fmt(m.get("max_abs_slip_m"), 1e3),
                         f"{flagged} of {total}", d.source])
        return [Heading("What each engine's defaults cost"),
                Text("From the suite's tuned setup, each hidden default restored alone, on every scenario, judged "
                     "against the reference like any pair: the scenario where it costs most, sorted by that cost, "
                     "beside the error of the suite's own setup on that scenario (nothing restored: a row no larger "
                     "costs nothing visible; every row is in summary.json, `ablation`)."),
                Table(head, rows)]


@dataclass
class DefaultsInForce:
    """A report section for ``--profile defaults``: every hidden default put back in the run, per simulator, as the
    engine has it, with the suite's value and the source (``summary.json`` key ``hidden_defaults``)."""

    simulators: dict[str, tuple[HiddenDefault, ...]]
    key = "hidden_defaults"
    placement = "top"

    def to_json(self) -> dict[str, list[dict[str, str]]]:  # type: ignore[override]
        return {sim: [{"default": d.name, "engine_value": d.engine_value, "suite_value": d.suite_value,
                       "source": d.source} for d in ds] for sim, ds in self.simulators.items()}

    def blocks(self, folder: Path | None = None) -> list[Block]:
        rows = [[sim, d.name, d.engine_value, d.suite_value, d.source]
                for sim, ds in self.simulators.items() for d in ds]
        return [Heading("Hidden defaults in force (--profile defaults)"),
                Text("These simulators run as each engine's documentation first sets it up: every default below is "
                     "the engine's own (read from the installed engine when the plant is built), not the suite's. "
                     "Their pairs are expected to differ; `unicycle-xval ablation` measures what each costs alone."),
                Table(["simulator", "default", "out of the box", "the suite's", "source"], rows)]


def _fmt(v: float | None, scale: float = 1.0) -> str:
    return "—" if v is None else ("0" if v == 0 else f"{v * scale:.3g}")


def run(simulators: Sequence[str], params: Params, *, scenarios: Sequence[Scenario] | None = None,
        reference: str = "lagrange", tolerances: Tolerances | None = None,
        options: Mapping[str, Mapping[str, Any]] | None = None, jobs: int = 1,
        progress: Callable[[str], None] | None = None) -> Ablation:
    """Every (simulator, default, scenario) of the simulators that have hidden defaults."""
    scenarios = list(scenarios if scenarios is not None else (SCENARIOS[n] for n in IDEAL))
    tolerances = tolerances or load_tolerances()
    base = {name: dict(o) for name, o in (options or {}).items()}
    runner = PairRunner(base)
    tasks: list[PairTask] = []
    meta: list[tuple[str, HiddenDefault | None]] = []
    plan: list[tuple[str, HiddenDefault, int, str | None]] = []  # each row: its task, or (inert) its baseline's and why

    def ablation_tasks() -> Iterator[PairTask]:
        """Each scenario's reference, then its tasks: drawn as the workers come free (as the comparison's)."""
        for sc in scenarios:
            own = sc.params_for(params)
            ref = runner.reference(reference, sc, own)
            for sim in simulators:
                if not hidden_defaults(sim):
                    continue
                # the suite's own setup, nothing restored: what each row is set against
                baseline = len(tasks)
                tasks.append(PairTask(baseline, sc, sim, reference, own, own, base, tolerances, ref))
                meta.append((sim, None))
                yield tasks[-1]
                try:
                    with make_plant(sim, own, **base.get(sim, {})) as plant:
                        unread = plant.inert_defaults(clamped=sc.clamped)
                except Exception:  # noqa: BLE001 - it does not build: every row runs, and fails, as a pair would
                    unread = {}
                for d in hidden_defaults(sim):
                    if d.name in unread:  # the same run bit for bit: the baseline's result, said so
                        plan.append((sim, d, baseline, unread[d.name]))
                        if progress:
                            progress(f"{sc.name} / {sim} / {d.name} (changes nothing here)")
                        continue
                    opts = {**base, sim: {**base.get(sim, {}), "restore": (d.name,)}}
                    plan.append((sim, d, len(tasks), None))
                    tasks.append(PairTask(len(tasks), sc, sim, reference, own, own, opts, tolerances, ref))
                    meta.append((sim, d))
                    yield tasks[-1]

    try:
        if jobs <= 1:
            results = []
            for task in ablation_tasks():
                results.append(runner.run(task))
                if progress:
                    d = meta[task.index][1]
                    progress(f"{task.scenario.name} / {task.simulator} / "
                             f"{'nothing restored' if d is None else d.name}")
        else:
            results = run_pairs(ablation_tasks(), jobs=jobs, progress=progress)
    finally:
        runner.close()
    rows = [Row(sim, d, _named(results[i] if why is None else copy.deepcopy(results[i]), d, inert=why))
            for sim, d, i, why in plan]
    rows.sort(key=lambda r: (r.simulator, -_effect(r)))
    baseline = {(sim, r.scenario): _effect(r) for (sim, d), r in zip(meta, results) if d is None}
    work: dict[str, float] = {"pairs_run": len(results), "rows_not_run_again": sum(why is not None for *_, why in plan)}
    for r in results:
        for k, v in r.timing.items():
            work[k] = work.get(k, 0.0) + v
    return Ablation(rows, baseline, work)


def _named(result: PairResult, d: HiddenDefault, inert: str | None = None) -> PairResult:
    """The pair's diagnosis, led by the default that was restored (the one thing changed from the suite's setup);
    ``inert``: why it cannot change the run here (the run is the suite's own, not run again)."""
    lead = f"With {d.name} restored ({d.engine_value}; the suite: {d.suite_value})"
    if inert is not None:
        result.diagnosis = f"{lead}: the suite's own run bit for bit, as it changes nothing here ({inert})" + (
            "." if result.verdict == "agree" else f": {result.diagnosis}")
    elif result.verdict == "agree":
        result.diagnosis = f"{lead}: still within the bar."
    else:
        result.diagnosis = f"{lead}: {result.diagnosis}"
        if "defaults" not in result.causes:
            result.causes = ["defaults", *result.causes]
    return result


__all__ = ["Ablation", "DefaultsInForce", "IDEAL", "Row", "hidden_defaults", "run"]
