"""The tolerance file: each simulator's bar, and the known, explained discrepancies.

The schema is documented at the top of the packaged ``tolerances.toml``. The bounded keys are the metrics of
:data:`unicycle_xval.judge.metrics.BOUNDED`. In the lists of a ``[[known]]`` entry, ``"*"`` means every name and
``"tag:NAME"`` every simulator carrying that tag in the registry (e.g. ``"tag:consistent"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Iterable, Mapping

from .metrics import BOUNDED
from ..core.params import read_toml
from ..core.scenarios import SCENARIOS
from ..core.simulators import SIMULATORS, TAGS, get_simulator


class ToleranceError(ValueError):
    """A malformed tolerance file, or a simulator with no tolerance; the message names the entry and the reason."""


#: The smallest bar on each metric, whatever the estimates say: 1e4 x the float64 round-off of an angle [deg] or a
#: position [m] summed over a 5000-sample run, so that two runs of one model never disagree on noise.
FLOORS: dict[str, float] = {"max_abs_phi_err_deg": 1e-9, "max_abs_x_err_m": 1e-11}
#: The metrics whose bar is derived from the run's own error estimates.
DERIVED = tuple(FLOORS)


@dataclass(frozen=True)
class Bar:
    """The bound on one metric of one pair, and what it is made of (all in the metric's unit).

    ``derived``: ``min(factor x (simulator + reference) + floor, ceiling)``, where ``simulator`` and
    ``reference`` are each side's own integration-error estimate from the same run (Richardson, from its
    step-refinement difference); ``fixed``: the tolerance file's number.
    """

    key: str
    bound: float
    source: str  # "derived" or "fixed"
    parts: Mapping[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"bound": self.bound, "source": self.source, **self.parts}


@dataclass(frozen=True)
class Tolerance:
    """One simulator's entry: how its bars are made (``factor``, ``ceiling``), or fixed bounds, and its slip bar.

    ``limits`` are fixed bounds (metric key -> bound): for a simulator whose error cannot be estimated in the run
    (no step to refine); ``slip_per_rw``: the slip bar as a fraction of the tyre radius (contact simulators).
    """

    simulator: str
    limits: Mapping[str, float]
    reason: str
    factor: float | None = None
    ceiling: Mapping[str, float] = field(default_factory=dict)
    slip_per_rw: float | None = None

    @property
    def derived(self) -> bool:
        return self.factor is not None

    def limits_for(self, scenario: str | None = None) -> dict[str, float]:
        """The fixed bounds (kept for plugins that declare them; derived bars are made by :meth:`Tolerances.bars`)."""
        return dict(self.limits)


@dataclass(frozen=True)
class KnownDiscrepancy:
    simulators: frozenset[str]
    references: frozenset[str]
    scenarios: frozenset[str]
    explanation: str
    may_not_show: frozenset[str] = frozenset()  # scenarios where it may hide under the pair's own bar

    def covers(self, scenario: str, simulator: str, reference: str) -> bool:
        return simulator in self.simulators and reference in self.references and scenario in self.scenarios


@dataclass(frozen=True)
class Tolerances:
    by_simulator: Mapping[str, Tolerance]
    known: tuple[KnownDiscrepancy, ...]
    source: str

    def for_simulator(self, simulator: str) -> Tolerance:
        """The simulator's bar: from the file, else from its registry row (a plugin's own ``tolerance``)."""
        if simulator in self.by_simulator:
            return self.by_simulator[simulator]
        spec = SIMULATORS.get(simulator)
        if spec is not None and spec.tolerance is not None:
            return parse_tolerance(f"simulator {simulator!r} (its class's `tolerance`)", simulator, spec.tolerance)
        keys = ", ".join(BOUNDED)
        raise ToleranceError(
            f"{self.source}: no tolerance for simulator {simulator!r}: add a table [simulator.{simulator}] with "
            f"any of {keys} and a `reason` to a tolerance file given with --tolerances (start from a copy of the "
            f"packaged tolerances.toml), or declare `tolerance` on its class")

    def bars(self, simulator: str, reference: str, *, estimate: Mapping[str, float] | None,
             reference_estimate: Mapping[str, float] | None, rw: float) -> dict[str, Bar]:
        """The bar on each bounded metric of the pair (``simulator`` against ``reference``).

        A derived bar is ``factor x (the simulator's own error estimate + the reference's) + floor``, at most the
        simulator's ``ceiling`` (a larger estimate means the step is too coarse for the plant: the capped bar then
        flags it). It needs both estimates (metric key -> size, from :func:`estimate_error`);
        without them, or for a simulator with fixed bounds, the file's bounds are used, the looser of the two
        simulators' (a reference is trusted only as far as its own tolerance). The slip bar is
        ``slip_per_rw x rw``, the simulator's own.
        """
        sim, ref = self.for_simulator(simulator), self.for_simulator(reference)
        bars: dict[str, Bar] = {}
        if sim.derived and estimate is not None and reference_estimate is not None:
            for key in DERIVED:
                cap = sim.ceiling.get(key, math.inf)
                own, theirs = estimate[key], reference_estimate[key]
                bound = min(sim.factor * (own + theirs) + FLOORS[key], cap)
                bars[key] = Bar(key, bound, "derived", {"factor": sim.factor, "simulator": own, "reference": theirs,
                                                         "floor": FLOORS[key], "ceiling": cap})
        else:
            fixed = dict(sim.limits)
            if not fixed:
                raise ToleranceError(f"{self.source}: simulator {simulator!r} has neither fixed bounds nor an error "
                                     "estimate of its own to derive them from")
            for key, value in fixed.items():
                if key == "max_abs_slip_m":
                    continue
                theirs = ref.limits.get(key, value) if not ref.derived else value
                bars[key] = Bar(key, max(value, theirs), "fixed", {"simulator": value, "reference": theirs})
        if sim.slip_per_rw is not None:
            bars["max_abs_slip_m"] = Bar("max_abs_slip_m", sim.slip_per_rw * rw, "derived",
                                         {"slip_per_rw": sim.slip_per_rw, "rw": rw})
        elif "max_abs_slip_m" in sim.limits:
            bars["max_abs_slip_m"] = Bar("max_abs_slip_m", sim.limits["max_abs_slip_m"], "fixed", {})
        return bars

    def known_for(self, scenario: str, simulator: str, reference: str) -> KnownDiscrepancy | None:
        return next((k for k in self.known if k.covers(scenario, simulator, reference)), None)

    def expected_verdict(self, scenario: str, simulator: str, reference: str) -> str:
        return "flagged" if self.known_for(scenario, simulator, reference) else "agree"


def _names(entry: str, key: str, value: Any, valid: Iterable[str], *, tags: bool = False) -> frozenset[str]:
    valid = list(valid)
    if value == "*":
        return frozenset(valid)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ToleranceError(f"{entry}.{key}: must be a list of names or \"*\"")
    names: set[str] = set()
    for v in value:
        if tags and v.startswith("tag:"):
            tag = v.removeprefix("tag:")
            if tag not in TAGS:
                raise ToleranceError(f"{entry}.{key}: unknown tag {tag!r} (expected one of: {', '.join(TAGS)})")
            names.update(n for n in valid if tag in get_simulator(n).tags)
        elif v in valid:
            names.add(v)
        else:
            hint = " or tag:NAME" if tags else ""
            raise ToleranceError(f"{entry}.{key}: unknown name {v!r} (expected one of: {', '.join(valid)}{hint})")
    return frozenset(names)


def _limits(where: str, entry: Mapping[str, Any]) -> dict[str, float]:
    limits = {}
    for key, value in entry.items():
        if key not in BOUNDED:
            raise ToleranceError(f"{where}.{key}: unknown key (expected one of: {', '.join(BOUNDED)})")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ToleranceError(f"{where}.{key}: must be a finite number > 0, got {value!r}")
        limits[key] = float(value)
    return limits


_SETTINGS = ("reason", "factor", "ceiling", "slip_per_rw")


def _positive_number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ToleranceError(f"{where}: must be a finite number > 0, got {value!r}")
    return float(value)


def parse_tolerance(where: str, name: str, entry: Mapping[str, Any]) -> Tolerance:
    """One simulator's table: ``factor`` (and optional ``ceiling``, a table of the derived metrics) or fixed
    bounds, an optional ``slip_per_rw``, and its ``reason``."""
    if not isinstance(entry, Mapping):
        raise ToleranceError(f"{where}: must be a table of bounds and a reason")
    if "scenarios" in entry:
        raise ToleranceError(f"{where}.scenarios: per-scenario bounds are gone: bars are derived in each run "
                             "from the simulator's own error estimate (`factor`), see tolerances.toml")
    limits = _limits(where, {k: v for k, v in entry.items() if k not in _SETTINGS})
    factor = _positive_number(f"{where}.factor", entry["factor"]) if "factor" in entry else None
    ceiling = entry.get("ceiling", {})
    if not isinstance(ceiling, Mapping):
        raise ToleranceError(f"{where}.ceiling: must be a table of bounds")
    for key in ceiling:
        if key not in DERIVED:
            raise ToleranceError(f"{where}.ceiling.{key}: unknown key (expected one of: {', '.join(DERIVED)})")
    slip = _positive_number(f"{where}.slip_per_rw", entry["slip_per_rw"]) if "slip_per_rw" in entry else None
    if factor is None and not limits:
        raise ToleranceError(f"{where}: needs a `factor` (bars derived in the run) or fixed bounds "
                             f"({', '.join(BOUNDED)})")
    if not isinstance(entry.get("reason"), str) or not entry["reason"].strip():
        raise ToleranceError(f"{where}: every tolerance needs a `reason`")
    return Tolerance(name, limits, " ".join(entry["reason"].split()), factor,
                     {k: _positive_number(f"{where}.ceiling.{k}", v) for k, v in ceiling.items()}, slip)


def load_tolerances(path: str | Path | None = None) -> Tolerances:
    """Read the tolerance file (default: the packaged ``tolerances.toml``) and check every entry."""
    if path is None:
        packaged = resources.files(__package__).joinpath("tolerances.toml")
        data, source = read_toml(Path(str(packaged)), what="tolerance file", error=ToleranceError), "tolerances.toml"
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
        by_sim[name] = parse_tolerance(where, name, entry)
    known = []
    for i, entry in enumerate(data.get("known", [])):
        where = f"{source}: known[{i}]"
        extra = set(entry) - {"simulators", "references", "scenarios", "explanation", "may_not_show"}
        if extra:
            raise ToleranceError(f"{where}.{sorted(extra)[0]}: unknown key")
        if not isinstance(entry.get("explanation"), str):
            raise ToleranceError(f"{where}: needs an `explanation`")
        known.append(KnownDiscrepancy(
            simulators=_names(where, "simulators", entry.get("simulators"), SIMULATORS, tags=True),
            references=_names(where, "references", entry.get("references"), SIMULATORS, tags=True),
            scenarios=_names(where, "scenarios", entry.get("scenarios"), SCENARIOS),
            explanation=" ".join(entry["explanation"].split()),
            may_not_show=_names(where, "may_not_show", entry.get("may_not_show", []), SCENARIOS),
        ))
    return Tolerances(by_sim, tuple(known), source)
