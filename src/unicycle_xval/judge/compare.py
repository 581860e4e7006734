"""Run simulators against a reference and judge every pair: the one implementation behind ``unicycle-xval
compare`` and the pytest conformance matrix.

For each scenario, :func:`compare` runs the reference, its error-estimate run (:meth:`Plant.estimate_options`)
and its shadow (the start perturbed by 1e-9 rad), and notes what the reference does that the scenario does not
intend (:mod:`unicycle_xval.judge.validity`). For each simulator it runs the pair and its estimate run, derives the
bars (:meth:`Tolerances.bars`), measures the per-step parity (one interval from 200 reference states) and the
diagnosis's numbers (:mod:`unicycle_xval.judge.diagnose`), and judges (:func:`judge`).
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable, Iterator, Mapping, Sequence

from ..core.modelcard import AS_WRITTEN, PLANT_KEYS, SAME, ModelCard
from .pairs import (  # noqa: F401
    KEPT_BYTES_PER_SAMPLE, RUN_BYTES_PER_SAMPLE, PairRunner, PairTask, judge, memory_needed, run_simulator,
    step_parity)
from ..core.params import Params
from .parallel import run_pairs
from .results import Comparison, PairResult
from ..core.scenarios import SCENARIOS, Scenario
from ..core.simulators import get_simulator, model_file_flags
from .tolerances import Tolerances, load_tolerances
from ..core.trajectory import Trajectory
from .validity import CONTACT_KINDS, Note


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
    model_cards: Mapping[str, ModelCard] | None = None,
    reference_from_model: bool = False,
    full_duration: Mapping[str, float] | None = None,
    jobs: int = 1,
    pair_timeout: float | None = None,
    verbose: bool = False,
    expect_differences: Mapping[str, str] | None = None,
) -> Comparison:
    """Run every (scenario, simulator) and judge it against ``reference`` (which runs with ``params``).

    ``simulator_params`` gives a simulator its own parameter set (a deliberate modelling error, or a
    sensitivity study) while the reference keeps ``params``. ``simulator_options`` gives a simulator plant
    options over its registered ones (e.g. ``{"mujoco": {"model_file": "my.xml"}}``), wherever it is built: as
    a simulator, as the reference, and for the diagnosis. A simulator that raises or diverges is ``failed``;
    the others carry on. A failure of the reference itself raises.

    ``jobs`` > 1 runs the pairs in that many worker processes (:mod:`unicycle_xval.judge.parallel`): the results are
    the same bit for bit, and a worker that dies or runs past ``pair_timeout`` [s] fails only its pair.
    ``progress`` is called with "scenario / simulator" as each pair finishes.

    ``model_cards`` (by model-file flag, from :meth:`Plant.model_card`) go into the result. With
    ``reference_from_model`` (the reference's plant parameters are a card's), where the card lists physics the
    analytic model cannot represent a difference is expected on the pairs of the simulators that use the file,
    but need not show on every scenario. Likewise where the reference notes that its wheel would slip or lift,
    on the contact simulators. ``full_duration`` (scenario -> its own duration [s], for a shortened run): a
    known discrepancy need not have shown yet, and is "not reached in this duration" when it has not.

    ``expect_differences`` (simulator -> why, e.g. its engine's out-of-the-box defaults are restored: ``--profile
    defaults``): those simulators may differ (expected flagged, agreeing is fine too), and a flagged pair's
    diagnosis leads with why and gets the cause ``defaults``.
    """
    tolerances = tolerances or load_tolerances()
    model_cards = dict(model_cards or {})
    unrepresented = _unrepresented(model_cards) if reference_from_model else {}
    unrepresented.update(expect_differences or {})
    files = {sim: card for flag, card in model_cards.items() for sim in model_file_flags().get(flag, [])}
    simulator_params = dict(simulator_params or {})
    simulator_options = {name: dict(options) for name, options in (simulator_options or {}).items()}
    refs: dict[str, Trajectory] = {}
    used: dict[str, Scenario] = {}
    notes: list[Note] = []
    runner = PairRunner(simulator_options)
    reference_timing: list[dict[str, Any]] = []
    tasks: list[PairTask] = []
    refs_s = 0.0

    def pair_tasks() -> Iterator[PairTask]:
        """Each scenario's reference, then its pairs: drawn as the workers come free, so that with ``jobs`` > 1
        the next scenario's reference is computed here while the workers run the pairs before it."""
        nonlocal refs_s
        for item in scenarios:
            scenario = SCENARIOS[item] if isinstance(item, str) else item
            used[scenario.name] = scenario
            own = scenario.params_for(params)  # the scenario's variant of the parameters, if it has one
            t_ref = time.perf_counter()
            r = runner.reference(reference, scenario, own, verbose=verbose)
            refs_s += time.perf_counter() - t_ref
            refs[scenario.name] = r.traj
            reference_timing.append({"scenario": scenario.name, **r.timing})
            notes.extend(r.notes)
            for sim in simulators:
                tasks.append(PairTask(len(tasks), scenario, sim, reference, own,
                                      scenario.params_for(simulator_params.get(sim, params)), simulator_options,
                                      tolerances, r, verbose))
                yield tasks[-1]

    t0 = time.perf_counter()
    try:
        if jobs <= 1:
            results = []
            for task in pair_tasks():
                results.append(runner.run(task))
                if progress:
                    progress(f"{task.scenario.name} / {task.simulator}")
        else:
            results = run_pairs(pair_tasks(), jobs=jobs, timeout=pair_timeout, progress=progress)
    finally:
        runner.close()
    # the references are computed between the pairs: their own time, and the rest of the phase
    timings = {"references_wall_s": refs_s, "pairs_wall_s": time.perf_counter() - t0 - refs_s, "jobs": jobs,
               "references": reference_timing}
    by_scenario_notes = {sc: [n for n in notes if n.scenario == sc] for sc in used}
    for task, result in zip(tasks, results):
        _expect(result, task, tolerances, unrepresented, by_scenario_notes[task.scenario.name], full_duration)
        if task.simulator in files and task.simulator != reference:
            _not_in_file(result, files[task.simulator], simulator_params.get(task.simulator, params), task)
        why = (expect_differences or {}).get(task.simulator)
        if why and result.verdict == "flagged":
            result.causes = ["defaults", *result.causes]
            result.diagnosis = f"{why}. {result.diagnosis}"
    return Comparison(reference, params, simulator_params, results, refs, used, simulator_options, model_cards,
                      notes, timings=timings)


def _expect(result: PairResult, task: PairTask, tolerances: Tolerances, unrepresented: Mapping[str, str],
            notes: Sequence[Note], full_duration: Mapping[str, float] | None) -> None:
    """Set the verdict the pair is expected to have, and why (see :func:`compare`)."""
    sc, sim, reference = task.scenario, task.simulator, task.reference
    shortened = full_duration is not None and sc.duration_s < full_duration.get(sc.name, math.inf)
    contact_note = next((n for n in notes if n.kind in CONTACT_KINDS), None)
    expected = tolerances.expected_verdict(sc.name, sim, reference)
    known = tolerances.known_for(sc.name, sim, reference)
    reason, lenient = (known.explanation, shortened or sc.name in known.may_not_show) if known else ("", False)
    if sim in unrepresented and sim != reference:
        expected, reason, lenient = "flagged", unrepresented[sim], True
    elif contact_note is not None and "contact" in get_simulator(sim).tags and known is None:
        expected, reason, lenient = "flagged", "the reference notes that " + contact_note.text, True
    result.expected, result.expected_reason, result.lenient = expected, reason, lenient
    if result.verdict == "agree" and lenient and expected == "flagged" and known and shortened:
        result.diagnosis = (f"not reached in this duration ({sc.duration_s:g} s of {full_duration[sc.name]:g} s): "
                            "the known discrepancy has not shown yet")


def _not_in_file(result: PairResult, card: ModelCard, base: Params, task: PairTask) -> None:
    """A scenario that changes the plant (its variant: the hub's friction, the tyre's grip) changes the reference
    and every simulator built from the parameters, but not a model file, which is simulated as written: where the
    file holds another value than the scenario asks for, the pair is expected to differ (or agree, if the change
    does not show), and a flagged pair's diagnosis leads with it (cause ``model``)."""
    wanted = task.sim_params.plant
    if wanted == base.plant:
        return
    written = {**{k: float(card.extracted[k]) for k in PLANT_KEYS if k in card.extracted}, **AS_WRITTEN}
    written["hub_static_Nm"] = written.get("hub_coulomb_Nm", 0.0)  # the file's one dry friction: static = kinetic
    wanted_values = {**{k: float(getattr(wanted, k)) for k in PLANT_KEYS}, "hub_static_Nm": wanted.hub_static,
                     "cogging_Nm": wanted.cogging_Nm}
    base_values = {**{k: float(getattr(base.plant, k)) for k in PLANT_KEYS}, "hub_static_Nm": base.plant.hub_static,
                   "cogging_Nm": base.plant.cogging_Nm}
    missing = [f"{k} = {wanted_values[k]:.4g} (the file: {written[k]:.4g})" for k in wanted_values
               if wanted_values[k] != base_values[k] and k in written
               and abs(written[k] - wanted_values[k]) > SAME * max(abs(wanted_values[k]), 1e-12)]
    if not missing:
        return
    why = (f"scenario {task.scenario.name} changes the plant, {'; '.join(missing)}, but {card.file} is simulated "
           "as written: the difference is the file's, not the engine's")
    result.expected, result.expected_reason, result.lenient = "flagged", why, True
    if result.verdict == "flagged":
        result.causes = ["model", *[c for c in result.causes if c != "model"]]
        result.diagnosis = f"{why[0].upper()}{why[1:]}. {result.diagnosis}"


def _unrepresented(cards: Mapping[str, ModelCard]) -> dict[str, str]:
    """Simulator -> why a difference is expected: its model file holds physics the analytic model cannot
    represent (and the reference's parameters are the file's own, so nothing else should differ)."""
    out = {}
    for flag, card in cards.items():
        if card.not_representable:
            why = "the model file holds physics the analytic model cannot represent: " + "; ".join(
                card.not_representable)
            out.update({sim: why for sim in model_file_flags().get(flag, [])})
    return out
