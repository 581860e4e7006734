"""The conformance matrix as a pytest module: one test per (simulator, scenario), judged exactly as
``unicycle-xval compare`` judges (the same :func:`unicycle_xval.judge.compare.compare`: the tolerance file, the bars
derived in the run, the known discrepancies, the diagnosis).

Check your own model (the plugin :mod:`unicycle_xval.integrations.pytest_plugin` adds the ``--xval-*`` options; it is loaded
automatically once unicycle-xval is installed, or with ``-p unicycle_xval.integrations.pytest_plugin``)::

    pytest --pyargs unicycle_xval.integrations.conformance --xval-mjcf my_unicycle.xml
    pytest --pyargs unicycle_xval.integrations.conformance --xval-urdf my_unicycle.urdf --xval-scenario fig8-closed-loop \\
        --xval-duration 1

Each test is ``test_agrees[<simulator>-<scenario>]``: it passes when the verdict is the one the tolerance file
expects (agreement, or a declared known discrepancy that is flagged) and fails with the numbers, the diagnosis,
its causes and the terms of ``M q_ddot + C + G + D = Q`` that differ. With a model file and no
``--xval-simulator``, the simulators are the ones that take that file (``--xval-mjcf``: ``mujoco``,
``mujoco-contact``; ``--xval-urdf``: ``pybullet``, ``pybullet-cylinder``); otherwise every registered simulator.
Every scenario unless ``--xval-scenario``. The reference is ``lagrange`` built from ``--xval-params`` (Table 1 by
default), so a physical difference in the file is flagged and named.

The same pieces write one's own checks, inside pytest (the plugin's fixtures ``xval_compare``, ``xval_config``)
or outside it: :func:`configure` (the command line's checks and defaults, through
:func:`unicycle_xval.judge.config.configure`), :class:`Matrix` (the comparisons, one per scenario, computed once) and
:func:`failure_message`.
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import pytest

from ..judge.compare import compare
from ..judge.config import ConfigError
from ..judge.config import configure as run_config
from ..core.modelcard import ModelCard
from ..core.params import Params
from ..judge.results import Comparison, PairResult
from ..core.scenarios import SCENARIOS, Scenario
from ..core.simulators import SIMULATORS, model_file_flags
from ..judge.tolerances import ToleranceError, Tolerances, load_tolerances


@dataclass(frozen=True)
class Config:
    """What a conformance run compares: the scenarios (with the duration in force), the simulators, the reference,
    the parameters, each simulator's plant options (the model files), the model cards and the tolerances."""

    scenarios: tuple[Scenario, ...]
    simulators: tuple[str, ...]
    reference: str
    params: Params
    simulator_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    model_cards: Mapping[str, ModelCard] = field(default_factory=dict)
    tolerances: Tolerances | None = None
    duration: float | None = None
    reference_from_model: bool = False

    @property
    def pairs(self) -> list[tuple[str, str]]:
        """(simulator, scenario name), simulator by simulator."""
        return [(sim, sc.name) for sim in self.simulators for sc in self.scenarios]

    @staticmethod
    def pair_id(simulator: str, scenario: str) -> str:
        return f"{simulator}-{scenario}"

    def scenario(self, name: str) -> Scenario:
        """The scenario ``name`` as this run uses it (with ``duration`` when one is set)."""
        for sc in self.scenarios:
            if sc.name == name:
                return sc
        if name not in SCENARIOS:
            raise KeyError(f"unknown scenario {name!r} (expected one of: {', '.join(SCENARIOS)})")
        sc = SCENARIOS[name]
        return sc if self.duration is None else dataclasses.replace(sc, duration_s=self.duration)

    def describe(self) -> str:
        files = ", ".join(f"--{flag} {card.file}" for flag, card in self.model_cards.items())
        return (f"reference {self.reference}; simulators {', '.join(self.simulators)}; "
                f"{len(self.scenarios)} scenarios" + (f" of {self.duration:g} s" if self.duration else "")
                + (f"; {files}" if files else ""))


def configure(*, mjcf: str | os.PathLike | None = None, urdf: str | os.PathLike | None = None,
              params: str | os.PathLike | None = None, simulators: Sequence[str] | None = None,
              scenarios: Sequence[str] | None = None, duration: float | None = None, reference: str = "lagrange",
              tolerances: str | os.PathLike | None = None, reference_from_model: bool = False,
              model_files: Mapping[str, str | os.PathLike | None] | None = None) -> Config:
    """A checked :class:`Config`, from the same inputs as ``unicycle-xval compare`` and checked by the same code
    (:func:`unicycle_xval.judge.config.configure`: names, the parameter file, the duration, the model files, which
    are read by their engine and summarised in model cards, and every simulator built once), and the tolerance
    file; :class:`ConfigError` naming the command-line flag otherwise.

    Model files are ``mjcf``, ``urdf`` or any format of :data:`~unicycle_xval.core.formats.FORMATS` in
    ``model_files``. ``simulators`` defaults to the ones that take the model files given (``mjcf``: ``mujoco``,
    ``mujoco-contact``; ``urdf``: ``pybullet``, ``pybullet-cylinder``), or to every registered simulator.
    """
    files = {**{"mjcf": mjcf, "urdf": urdf}, **dict(model_files or {})}
    if simulators is None or not list(simulators):
        given = [flag for flag, value in files.items() if value is not None]
        flags = model_file_flags()
        simulators = [s for flag in given for s in flags.get(flag, [])] if given else list(SIMULATORS)
    try:
        run = run_config(scenarios=scenarios, simulators=simulators, reference=reference, params=params,
                         model_files=files, duration=duration, reference_from_model=reference_from_model)
        tol = load_tolerances(tolerances)
        for sim in dict.fromkeys([reference, *run.simulators]):
            tol.for_simulator(sim)
    except (ConfigError, ToleranceError) as exc:
        raise ConfigError(" ".join(str(exc).split())) from None
    return Config(scenarios=run.scenarios, simulators=run.simulators, reference=run.reference, params=run.params,
                  simulator_options={k: dict(v) for k, v in run.simulator_options.items()},
                  model_cards=run.model_cards, tolerances=tol, duration=duration,
                  reference_from_model=bool(reference_from_model))


class Matrix:
    """The comparisons of a :class:`Config`, computed on first use and kept: one :func:`compare` per
    (scenario, reference, simulators), every simulator of the run at once, as the command line runs them.

    ``matrix.result(sim, scenario)`` is one :class:`~unicycle_xval.judge.results.PairResult`;
    ``matrix.check(sim, scenario)`` fails the calling test (:func:`failure_message`) unless its verdict is the one
    the tolerance file expects; ``matrix(scenario)`` is the whole :class:`~unicycle_xval.judge.results.Comparison`.
    """

    def __init__(self, config: Config) -> None:
        self.config = config
        self._cache: dict[tuple[str, str, tuple[str, ...]], Comparison] = {}

    def comparison(self, scenario: str, *, reference: str | None = None,
                   simulators: Sequence[str] | None = None) -> Comparison:
        c = self.config
        reference = reference or c.reference
        sims = tuple(simulators) if simulators is not None else c.simulators
        key = (scenario, reference, sims)
        if key not in self._cache:
            sc = c.scenario(scenario)
            self._cache[key] = compare(
                [sc], list(sims), reference=reference, params=c.params, simulator_options=c.simulator_options,
                tolerances=c.tolerances, model_cards=c.model_cards, reference_from_model=c.reference_from_model,
                full_duration={sc.name: SCENARIOS[sc.name].duration_s} if sc.name in SCENARIOS else None)
        return self._cache[key]

    __call__ = comparison

    def result(self, simulator: str, scenario: str, *, reference: str | None = None,
               simulators: Sequence[str] | None = None) -> PairResult:
        sims = tuple(simulators) if simulators is not None else self.config.simulators
        if simulator not in sims:
            sims = (*sims, simulator)
        comparison = self.comparison(scenario, reference=reference, simulators=sims)
        return next(r for r in comparison.results if r.simulator == simulator)

    def check(self, simulator: str, scenario: str, *, reference: str | None = None,
              simulators: Sequence[str] | None = None) -> PairResult:
        """The pair's result; the calling test fails with :func:`failure_message` unless it is as expected."""
        r = self.result(simulator, scenario, reference=reference, simulators=simulators)
        if not r.as_expected:
            pytest.fail(failure_message(r), pytrace=False)
        return r


def _number(value: Any, unit: str) -> str:
    return "n/a" if value is None else f"{value:.3g} {unit}"


def failure_message(r: PairResult) -> str:
    """One paragraph: the pair, its verdict and the expected one (and why), the largest pitch and position errors
    with their bars, the causes, the terms that differ, and the diagnosis."""
    m, bars = r.metrics, r.bars
    phi_bar, x_bar = bars.get("max_abs_phi_err_deg"), bars.get("max_abs_x_err_m")
    text = (f"{r.simulator} on {r.scenario} against {r.reference}: {r.verdict}, expected {r.expected}"
            + (f" ({r.expected_reason})" if r.expected_reason else "")
            + f"; max |dphi| = {_number(m.get('max_abs_phi_err_deg'), 'deg')}"
            + (f" (bar {phi_bar.bound:.3g} deg)" if phi_bar is not None else "")
            + f", max |dx| = {_number(m.get('max_abs_x_err_m'), 'm')}"
            + (f" (bar {x_bar.bound:.3g} m)" if x_bar is not None else "")
            + f"; causes: {', '.join(r.causes) or 'none'}"
            + f"; terms: {', '.join(t.term for t in r.terms) or 'none'}"
            + f"; diagnosis: {r.diagnosis or 'none'}")
    return re.sub(r"\s+", " ", text).strip()


@pytest.mark.conformance
def test_agrees(xval_compare: Matrix, xval_simulator: str, xval_scenario: str) -> None:
    """The pair's verdict is the one the tolerance file expects (the plugin parametrizes the pairs)."""
    xval_compare.check(xval_simulator, xval_scenario)
