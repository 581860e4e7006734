"""The conformance matrix: every simulator x every scenario, judged exactly as ``unicycle-xval compare`` judges
(the same :func:`unicycle_xval.judge.compare.compare`: derived bars, estimate runs, diagnosis), through the very helpers
a user's ``pytest --pyargs unicycle_xval.integrations.conformance`` runs (:mod:`unicycle_xval.integrations.conformance`). A simulator added
to the registry (or by a plugin) is checked here with no other change. ``pytest -m conformance`` runs just this
matrix.
"""

from __future__ import annotations

import pytest

from unicycle_xval.integrations.conformance import Matrix, configure, failure_message
from unicycle_xval.engines.analytic import AnalyticPlant
from unicycle_xval.core.params import DEFAULT, Params
from unicycle_xval.core.scenarios import SCENARIOS, get_scenario
from unicycle_xval.core.simulators import SIMULATORS, SimulatorSpec, with_tag
from unicycle_xval.judge.tolerances import load_tolerances
from unicycle_xval.report import measured

#: every registered simulator on every scenario, the suite's own models, 5 s: one comparison per scenario
#: (and per reference), computed once for the session
MATRIX = Matrix(configure())
PAIRS = MATRIX.config.pairs
CONSISTENT = tuple(with_tag("consistent"))
TOLERANCES = load_tolerances()


def by_scenario(*values, scenario: str, id: str | None = None):
    """A parameter of a test of ``scenario``'s comparison: the tests of one scenario run on one worker (its
    comparison computed once there), the scenarios spread over the cores."""
    return pytest.param(*values, marks=pytest.mark.xdist_group(f"conformance-{scenario}"), id=id)


def test_the_default_configuration_is_the_whole_matrix():
    assert MATRIX.config.simulators == tuple(SIMULATORS)
    assert [s.name for s in MATRIX.config.scenarios] == list(SCENARIOS)
    assert all(s == SCENARIOS[s.name] for s in MATRIX.config.scenarios)  # their own 5 s
    assert MATRIX.config.reference == "lagrange" and not MATRIX.config.simulator_options
    assert PAIRS == [(sim, sc) for sim in SIMULATORS for sc in SCENARIOS]


@pytest.mark.conformance
@pytest.mark.parametrize("simulator, scenario", [by_scenario(a, b, scenario=b, id=f"{a}-{b}") for a, b in PAIRS])
def test_agrees(simulator, scenario):
    MATRIX.check(simulator, scenario)


#: The scenarios of the check against the published model: the free wheel's fall and the clamped closed loop (a
#: large swing each, so that the missing mf rf^2 sin^2(phi) shows in every engine's own mass matrix); that the
#: published model differs on every scenario is test_known_discrepancies_are_detected's.
PUBLISHED_MODEL_SCENARIOS = ("fig7-open-loop", "fig14-clamped-30deg")
#: their first second (the fall, the swing from -30 deg): every engine is flagged there already, at a fifth of the cost
PUBLISHED = Matrix(configure(duration=1.0))


@pytest.mark.conformance
@pytest.mark.parametrize("scenario", [by_scenario(s, scenario=s, id=s) for s in PUBLISHED_MODEL_SCENARIOS])
def test_against_the_published_model(scenario):
    """With ``paper`` as the reference, every consistent simulator is flagged, with the published model's terms
    named (it is the reference that lacks mf rf^2 sin^2(phi)), from each engine's own mass matrix."""
    for simulator in CONSISTENT:
        r = PUBLISHED.check(simulator, scenario, reference="paper", simulators=CONSISTENT)
        assert r.verdict == "flagged" and "model" in r.causes, (simulator, r.causes)
        assert "M[phi,phi]" in {t.term for t in r.terms}, simulator


@pytest.mark.conformance
@pytest.mark.parametrize("scenario", [by_scenario(s, scenario=s, id=s) for s in SCENARIOS])
def test_known_discrepancies_are_detected(scenario):
    """The paper model is flagged on every scenario, down to 5 deg, with M[phi,phi] named: the matrix would fail if
    it agreed."""
    r = MATRIX.check("paper", scenario)
    if scenario in TOLERANCES.known_for(scenario, "paper", "lagrange").may_not_show:
        assert r.verdict == "agree" and r.metrics["max_abs_phi_err_rad"] == 0.0  # held still, exactly
        return
    hub = get_scenario(scenario).params_for(DEFAULT).plant.hub_friction  # the published model's hub may stick apart
    assert r.verdict == "flagged" and r.causes[0] == "model" and set(r.causes) <= {"model", "stiction"} and (
        hub or r.causes == ["model"]), (scenario, r.causes)
    assert {t.term for t in r.terms} == {"M[phi,phi]", "C[phi]"}


#: What a consistent engine's difference may be put down to on the ideal plant: physics or numerics, never the
#: model (its bodies are the reference's).
PHYSICAL = {"slip", "lift-off", "penetration", "integration", "constraint", "chaos", "stiction"}


@pytest.mark.conformance
@pytest.mark.parametrize("scenario", [by_scenario(s, scenario=s, id=s) for s in SCENARIOS if not SCENARIOS[s].variant])
def test_a_consistent_engine_flagged_on_the_ideal_plant_is_explained_physically(scenario):
    """On a scenario that leaves the parameters as they are, a consistent rigid-body engine either agrees or is
    flagged for a physical cause the diagnosis names (the contact engines slip, MuJoCo's RK4 meets the hub's
    friction reversal, ...), never for ``model``; and every flagged verdict says why."""
    for simulator in with_tag("rigid-body"):
        if simulator not in CONSISTENT:
            continue
        r = MATRIX.result(simulator, scenario)
        assert r.verdict != "failed", (simulator, r.diagnosis)
        if r.verdict == "flagged":
            assert r.causes and set(r.causes) <= PHYSICAL, (simulator, r.causes, r.diagnosis)
            if "slip" in r.causes:
                assert "slip" in r.diagnosis.lower()


class FrameInertiaTooSmall(AnalyticPlant):
    """A deliberately broken simulator: the consistent model with the frame's inertia 5 % low."""

    def __init__(self, params: Params, **options) -> None:
        super().__init__(params.replace(plant={"If": 0.95 * params.plant.If}), kind="lagrange")


def test_the_matrix_fails_for_a_simulator_broken_on_purpose(monkeypatch):
    """A registered simulator with a 5 % error fails its conformance test, and the failure names the cause and
    the term."""
    monkeypatch.setitem(SIMULATORS, "broken", SimulatorSpec(
        "broken", f"{__name__}:FrameInertiaTooSmall", "broken", tags=frozenset({"analytic"}), order=4,
        tolerance={"factor": 3.0, "reason": "as lagrange"}))
    matrix = Matrix(configure(simulators=["broken"], scenarios=["fig14-clamped-30deg"]))
    with pytest.raises(pytest.fail.Exception) as failure:
        matrix.check("broken", "fig14-clamped-30deg")
    r = matrix.result("broken", "fig14-clamped-30deg")
    assert r.verdict == "flagged" and not r.as_expected and r.causes == ["model"]
    assert [t.term for t in r.terms] == ["M[phi,phi]"]
    message = str(failure.value)
    assert message == failure_message(r)
    assert message.startswith("broken on fig14-clamped-30deg against lagrange: flagged, expected agree")
    assert "causes: model; terms: M[phi,phi]; diagnosis: " in message and r.diagnosis in message


def test_a_comparison_is_computed_once_per_scenario(monkeypatch):
    calls = []
    from unicycle_xval.integrations import conformance

    real = conformance.compare
    monkeypatch.setattr(conformance, "compare", lambda *a, **k: calls.append(a) or real(*a, **k))
    matrix = Matrix(configure(simulators=["lagrange", "paper"], scenarios=["fig13-clamped-15deg"], duration=0.2))
    assert matrix.config.scenarios[0].duration_s == 0.2
    matrix.check("lagrange", "fig13-clamped-15deg")
    matrix.check("paper", "fig13-clamped-15deg")  # flagged, as the tolerance file expects
    matrix("fig13-clamped-15deg")
    assert len(calls) == 1


def test_bad_input_names_the_flag():
    from unicycle_xval.integrations.conformance import ConfigError

    with pytest.raises(ConfigError, match=r"^--simulator: unknown simulator 'nope' \(expected one of: paper, "):
        configure(simulators=["nope"])
    with pytest.raises(ConfigError, match=r"^--duration: must be a finite number of seconds > 0"):
        configure(duration=-1.0)


# --- the measured figures ----------------------------------------------------------------------------------------
# Each simulator reaches the accuracy the documents state: no error more than 1.5 x its figure in
# ``src/unicycle_xval/report/measured.toml`` (the one source the documents' tables are rendered from, written by
# ``unicycle-xval measure`` from the same comparison), and none ten times below it where the figure is above
# round-off. The verdict bars follow an engine's own step (they are derived in the run), so they cannot see a step
# made coarser; this guard does: twice the step doubles a first-order engine's error (and quadruples MuJoCo's),
# well past 1.5 x. The lower bound catches the opposite: an engine that quietly became the reference (or stopped
# simulating what it claims) has an error far below what its integrator makes. A figure is a scale measured on
# the versions the file records, not a bit pattern: a release that moves the last bits stays inside both bounds.
# The numbers are the matrix's own (each pair's metrics), so the guard costs no run of its own.
MEASURED = measured.load()["results"]
MARGIN = 1.5
#: An error this many times below its figure is no longer the engine's own integration error.
LOW_MARGIN = 10.0
#: Below this a figure is round-off: the guard is an absolute one there [in each figure's unit]; the lower bound
#: applies only to figures 100 x above it.
ROUND_OFF = {"max_abs_phi_err_deg": 1e-10, "max_abs_x_err_m": 1e-12, "max_abs_slip_m": 1e-12,
             "max_abs_penetration_m": 1e-12, "max_abs_constraint_residual_m": 1e-13, "max_abs_hinge_gap_m": 1e-12,
             "max_hub_creep_rad": 1e-12, "max_step_phi_err_rad": 1e-14}
MEASURED_PAIRS = [(sim, sc) for sim in SIMULATORS if sim in MEASURED for sc in MEASURED[sim]]


def test_every_registered_simulator_has_measured_figures():
    assert set(MEASURED) == set(SIMULATORS), "run `unicycle-xval measure` after adding a simulator"
    assert set(measured.FIGURES) == set(ROUND_OFF)  # every measured figure is guarded


@pytest.mark.parametrize("simulator, scenario", [by_scenario(a, b, scenario=b, id=f"{a}-{b}")
                                                 for a, b in MEASURED_PAIRS])
def test_the_error_is_within_its_measured_figure(simulator, scenario):
    now, then = MATRIX.result(simulator, scenario).metrics, MEASURED[simulator][scenario]
    for key, bound in ROUND_OFF.items():
        if key in then:
            assert now[key] <= max(MARGIN * then[key], bound), (key, now[key], then[key])
            if then[key] > 100 * bound:
                assert now[key] >= then[key] / LOW_MARGIN, (key, now[key], then[key])
