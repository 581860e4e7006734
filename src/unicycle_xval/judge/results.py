"""The result types of a comparison: one :class:`PairResult` per (scenario, simulator), one :class:`Comparison`
per run."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Protocol

from ..core.modelcard import ModelCard
from ..core.params import Params
from ..core.scenarios import Scenario
from ..core.trajectory import Trajectory

VERDICTS = ("agree", "flagged", "failed")


class Section(Protocol):
    """A study a run adds to its outputs: under ``key`` in ``summary.json``, and as blocks of the report (which
    may draw figures into ``folder``)."""

    key: str

    def to_json(self) -> dict[str, Any]: ...

    def blocks(self, folder: Path) -> list[Any]: ...  # report.Block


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
    run_time_s: float = 0.0  # the simulator's run and its error estimate [s]
    timing: dict[str, float] = field(default_factory=dict)  # [s]: run, estimate, judge, diagnosis (judge.pairs)
    #: why the expected verdict is what it is, when it is not plain agreement (a known discrepancy, physics the
    #: reference cannot represent); ``lenient``: an expected difference may also not show (then "agree" is fine)
    expected_reason: str = ""
    lenient: bool = False
    #: the diagnosis's numbers: the causes, the terms that differ, the contact events, and the bars
    causes: list[str] = field(default_factory=list)
    terms: list[Any] = field(default_factory=list)  # diagnose.TermDiff
    contact: Any = None  # diagnose.ContactEvents
    bars: Mapping[str, Any] = field(default_factory=dict)  # metric -> tolerances.Bar

    @property
    def as_expected(self) -> bool:
        return self.verdict == self.expected or (self.lenient and self.verdict == "agree")

    def to_json(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "simulator": self.simulator,
            "reference": self.reference,
            "verdict": self.verdict,
            "expected_verdict": self.expected,
            "expected_reason": self.expected_reason,
            "metrics": self.metrics,
            "figures": self.figures,
            "first_exceedance": None if self.first_exceedance is None else
            {"t_s": self.first_exceedance[0], "metric": self.first_exceedance[1]},
            "diagnosis": self.diagnosis,
            "diagnosis_causes": list(self.causes),
            "diagnosis_terms": [t.to_json() for t in self.terms],
            "contact_events": None if self.contact is None else self.contact.to_json(),
            "bars": {k: b.to_json() for k, b in self.bars.items()},
        }


@dataclass
class Comparison:
    """Everything one run compared: the results, the reference trajectories and what they were run with."""

    reference: str
    params: Params
    simulator_params: Mapping[str, Params]
    results: list[PairResult]
    references: dict[str, Trajectory]
    scenarios: dict[str, Scenario]
    simulator_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    model_cards: Mapping[str, ModelCard] = field(default_factory=dict)  # by model-file flag (mjcf, urdf)
    reference_notes: list[Any] = field(default_factory=list)  # validity.Note
    unavailable: Mapping[str, str] = field(default_factory=dict)  # simulator -> why it was left out
    sections: list[Section] = field(default_factory=list)  # studies run beside the pairs (e.g. --study)
    #: where the run's wall time went [s] (timings.json): the references, the pairs, each section, the writing
    timings: dict[str, Any] = field(default_factory=dict)

    @property
    def all_as_expected(self) -> bool:
        return all(r.as_expected for r in self.results)
