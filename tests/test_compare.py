"""The comparison machinery: metrics, tolerance file, verdicts, failures, diagnoses."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from unicycle_xval.judge.compare import compare
from unicycle_xval.judge.metrics import scenario_figures
from unicycle_xval.judge.tolerances import ToleranceError, load_tolerances
from unicycle_xval.judge.diagnose import growth_shape
from unicycle_xval.engines.analytic import AnalyticPlant
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.plant import Observation
from unicycle_xval.core.scenarios import SCENARIOS
from unicycle_xval.core.simulators import SIMULATORS, SimulatorSpec
from unicycle_xval.core.trajectory import Trajectory

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _traj(phi, x=None, name="s"):
    n = len(phi)
    state = np.zeros((n, 4))
    state[:, 1] = phi
    return Trajectory(np.arange(n) * 1e-3, state, np.zeros(n) if x is None else np.asarray(x), np.zeros(n),
                      np.zeros(n), "fig8-closed-loop", name)


def test_every_simulator_has_a_tolerance_with_a_reason():
    tol = load_tolerances()
    for name, spec in SIMULATORS.items():
        t = tol.for_simulator(name)
        assert t.reason and t.factor and t.factor > 1 and spec.order  # bars derived from the run, at its order
        assert (t.slip_per_rw is not None) == ("contact" in spec.tags)  # a slip bar exactly where a tyre rolls


@pytest.mark.parametrize("text, message", [
    ('[simulator.gazebo]\nmax_abs_phi_err_deg = 1\nreason = "r"\n', "simulator.gazebo: unknown simulator"),
    ('[simulator.mujoco]\nmax_abs_phi_err_deg = -1\nreason = "r"\n', "max_abs_phi_err_deg: must be a finite number > 0"),
    ('[simulator.mujoco]\nmax_abs_phi_err_deg = 1\n', "needs a `reason`"),
    ('[simulator.mujoco]\nphi = 1\nreason = "r"\n', "simulator.mujoco.phi: unknown key"),
    ('[[known]]\nsimulators = ["paper"]\nreferences = "*"\nscenarios = ["fig99"]\nexplanation = "e"\n',
     "known[0].scenarios: unknown name 'fig99'"),
    ('[limits]\n', "unknown table 'limits'"),
    ('[simulator.pybullet]\nfactor = 3\nreason = "r"\n[simulator.pybullet.scenarios]\nfig7-open-loop = {}\n',
     "simulator.pybullet.scenarios: per-scenario bounds are gone"),
    ('[simulator.pybullet]\nfactor = -3\nreason = "r"\n', "simulator.pybullet.factor: must be a finite number > 0"),
    ('[simulator.pybullet]\nfactor = 3\nceiling = { phi = 1 }\nreason = "r"\n',
     "simulator.pybullet.ceiling.phi: unknown key"),
    ('[simulator.pybullet]\nreason = "r"\n', "simulator.pybullet: needs a `factor`"),
    ('[[known]]\nsimulators = ["tag:wheeled"]\nreferences = "*"\nscenarios = "*"\nexplanation = "e"\n',
     "known[0].simulators: unknown tag 'wheeled'"),
    ('[simulator\n', "malformed TOML"),
])
def test_bad_tolerance_files_are_rejected(tmp_path, text, message):
    f = tmp_path / "tol.toml"
    f.write_text(text)
    with pytest.raises(ToleranceError, match=None) as err:
        load_tolerances(f)
    assert message in str(err.value) and str(f) in str(err.value)


def test_scenario_figures_of_the_reference(run):
    fig8 = scenario_figures(run("lagrange", "fig8-closed-loop"), SCENARIOS["fig8-closed-loop"], DEFAULT)
    assert abs(fig8["final_phi_deg"]) < 0.01 and 0.2 < fig8["settling_time_s"] < 1.0
    assert 0 <= fig8["peak_overshoot_deg"] < 3.0 and 0.2 < fig8["time_saturated_s"] < 0.4
    fig7 = scenario_figures(run("lagrange", "fig7-open-loop"), SCENARIOS["fig7-open-loop"], DEFAULT)
    assert abs(fig7["final_phi_deg"] - 180) < 3 and fig7["peak_overshoot_deg"] is None
    assert fig7["time_saturated_s"] == 0.0


class Diverges(AnalyticPlant):
    """A simulator whose state turns to NaN after 0.1 s."""

    def __init__(self, params, **options):
        super().__init__(params, kind="lagrange")
        self._k = 0

    def _reset(self, *state):
        super()._reset(*state)
        self._k = 0

    def _advance(self, tau):
        super()._advance(tau)
        self._k += 1

    def _observe(self):
        obs = super()._observe()
        return obs if self._k < 100 else Observation(obs.state * np.nan, obs.x, {})


def _register(monkeypatch, name: str, cls: type) -> object:
    """A test-only simulator ``name`` (the lagrange model's row and bar) and the tolerances that know it."""
    monkeypatch.setitem(SIMULATORS, name, SimulatorSpec(name, f"{__name__}:{cls.__name__}", name,
                                                        tags=frozenset({"analytic"}), order=4))
    tol = load_tolerances()
    monkeypatch.setitem(tol.by_simulator, name, tol.for_simulator("lagrange"))
    return tol


def test_a_failing_simulator_is_failed_and_the_rest_carries_on(monkeypatch):
    tol = _register(monkeypatch, "diverges", Diverges)
    comparison = compare(["small-angle-5deg"], ["diverges", "lagrange"], params=DEFAULT, tolerances=tol)
    failed, same = comparison.results
    assert failed.verdict == "failed" and "non-finite state at t = 0.1000 s" in failed.diagnosis
    assert failed.causes == ["engine-failed"]
    assert same.verdict == "agree" and not comparison.all_as_expected


def test_growth_shape_names_the_law():
    phi = np.linspace(-1.5, 1.5, 101)
    phid = np.cos(3 * phi) * 4
    assert growth_shape(1.35 * np.sin(phi) ** 2, phi, phid) == "sin^2(phi)"
    assert growth_shape(0.2 * np.cos(phi), phi, phid) == "cos(phi)"
    assert growth_shape(np.full_like(phi, 0.5), phi, phid) == "a constant"
    assert growth_shape(np.random.default_rng(0).normal(size=101), phi, phid) is None
    thd = np.sin(5 * phi) * 3
    assert growth_shape(0.05 * (thd - phid), phi, phid, thd) == "theta_dot - phi_dot"  # a relative damping


def test_a_simulator_with_its_own_parameters_is_flagged_with_the_terms_named():
    heavy = DEFAULT.replace(plant={"mf": 1.05 * DEFAULT.plant.mf})
    result, = compare(["fig8-closed-loop"], ["lagrange"], params=DEFAULT, simulator_params={"lagrange": heavy}).results
    assert result.verdict == "flagged" and result.expected == "agree" and result.causes == ["model"]
    named = {t.term for t in result.terms}
    assert named == {"M[theta,theta]", "M[theta,phi]", "M[phi,phi]", "G[phi]", "C[theta]"}  # C[phi] = 0 still
    for term in named:
        assert f"{term} (" in result.diagnosis


def test_the_cylinder_diagnosis_names_slip_not_the_step():
    result, = compare(["fig8-closed-loop"], ["pybullet-cylinder"], params=DEFAULT).results
    assert result.verdict == "flagged" and result.as_expected
    assert "slip" in result.causes and "model" not in result.causes and "integration" not in result.causes
    assert "The wheel slips" in result.diagnosis and "refine" not in result.diagnosis


class EngineError(Exception):
    """Stands for an engine's own exception type (pybullet.error and mujoco.FatalError derive from Exception)."""


class RaisesEngineError(AnalyticPlant):
    def _advance(self, tau):
        raise EngineError("the physics server went away")


def test_an_engine_error_of_any_type_fails_that_pair_only(monkeypatch):
    tol = _register(monkeypatch, "raises", RaisesEngineError)
    failed, same = compare(["small-angle-5deg"], ["raises", "lagrange"], params=DEFAULT, tolerances=tol).results
    assert failed.verdict == "failed" and failed.diagnosis == "EngineError: the physics server went away"
    assert failed.metrics["max_abs_phi_err_rad"] is None  # the keys are there, with no value
    assert same.verdict == "agree"


def test_a_failing_diagnosis_keeps_the_verdict(monkeypatch):
    import unicycle_xval.judge.diagnose as diagnose_module

    def broken(*args, **kwargs):
        raise RuntimeError("no terms today")

    monkeypatch.setattr(diagnose_module, "term_table", broken)
    (result,) = compare(["fig8-closed-loop"], ["paper"], params=DEFAULT).results
    assert result.verdict == "flagged" and result.diagnosis == "diagnosis failed: RuntimeError: no terms today"


def test_the_headline_diagnosis_names_the_paper_terms_and_their_laws():
    (result,) = compare(["fig7-open-loop"], ["paper"], params=DEFAULT).results
    terms = {t.term: t for t in result.terms}
    assert set(terms) == {"M[phi,phi]", "C[phi]"}  # the models share everything else
    p = DEFAULT.plant
    m22 = terms["M[phi,phi]"]
    # the whole missing term mf rf^2 sin^2(phi), reached near 90 deg: 15 * 0.09 = 1.35 kg m^2
    assert m22.max_abs_diff == pytest.approx(p.mf * p.rf**2, rel=1e-3) and m22.grows_as == "sin^2(phi)"
    assert terms["C[phi]"].grows_as == "phi_dot^2 sin(phi) cos(phi)"
    assert "M[phi,phi] (mass matrix) differs by up to 1.35 kg m^2" in result.diagnosis


def test_on_the_clamped_rig_only_the_phi_row_is_named():
    heavy = DEFAULT.replace(plant={"mf": 1.05 * DEFAULT.plant.mf})
    (result,) = compare(["fig14-clamped-30deg"], ["mujoco"], params=DEFAULT,
                        simulator_params={"mujoco": heavy}).results
    assert result.verdict == "flagged" and result.causes == ["model"]
    assert {t.term for t in result.terms} == {"M[phi,phi]", "G[phi]"}
    assert "only the phi row acts" in result.diagnosis and "slip" not in result.diagnosis


def test_engine_diagnostics_reach_the_metrics():
    mujoco, contact = compare(["small-angle-5deg"], ["mujoco", "mujoco-contact"], params=DEFAULT).results
    assert 0 < mujoco.metrics["max_abs_constraint_residual_m"] < 1e-8  # the rolling constraint holds to 10 nm
    assert 0 < contact.metrics["max_abs_penetration_m"] < 1e-5 and "max_abs_slip_m" in contact.metrics
    for r in (mujoco, contact):
        assert {"max_step_phi_err_rad", "max_step_phi_dot_err_rad_s", "max_step_theta_err_rad",
                "shadow_max_abs_phi_err_rad"} <= r.metrics.keys()


def test_a_twenty_percent_heavier_wheel_is_caught_even_in_a_first_order_engine():
    """The derived bar follows the engine's own integration error on the scenario (9e-4 deg on small-angle-5deg
    for PyBullet), not fig7's 0.04 deg, so a wheel 20 % heavier (0.046 deg) is flagged and its term named."""
    heavy_wheel = DEFAULT.replace(plant={"mw": 1.2 * DEFAULT.plant.mw, "Iw": 1.2 * DEFAULT.plant.Iw})
    (result,) = compare(["small-angle-5deg"], ["pybullet"], params=DEFAULT,
                        simulator_params={"pybullet": heavy_wheel}).results
    assert result.verdict == "flagged" and result.metrics["max_abs_phi_err_deg"] < 0.05
    assert [t.term for t in result.terms] == ["M[theta,theta]"] and result.causes == ["model"]


@pytest.mark.parametrize("simulator", ["mujoco", "mujoco-contact", "pybullet", "pymunk", "drake"])
def test_the_bar_is_built_from_the_runs_own_estimates(simulator):
    """bar = factor x (e_sim + e_ref) + floor, and the Richardson estimate e_sim is the engine's real error: within
    30 % of the measured error against the reference (whose own error is 1e-11 rad) on a fast fall and a gentle
    closed loop, for engines of order 1 and 2, from a twin at 2 x the step (MuJoCo), 4 x (Drake) or 5 x (PyBullet,
    Pymunk). MuJoCo's soft contact is estimated at order 1, the slower of its
    two error sources (see its registry row): its estimate is an upper bound, within 6 x."""
    for scenario in ("fig7-open-loop", "fig8-closed-loop"):
        (r,) = compare([scenario], [simulator], params=DEFAULT).results
        bar = r.bars["max_abs_phi_err_deg"]
        parts = bar.parts
        assert bar.bound == pytest.approx(parts["factor"] * (parts["simulator"] + parts["reference"]) + parts["floor"])
        assert parts["reference"] < 1e-8 and r.metrics["max_abs_phi_err_deg"] < bar.bound
        if simulator == "mujoco-contact":
            assert r.metrics["max_abs_phi_err_deg"] <= parts["simulator"] <= 6 * r.metrics["max_abs_phi_err_deg"]
        else:
            assert parts["simulator"] == pytest.approx(r.metrics["max_abs_phi_err_deg"], rel=0.3), scenario


def test_the_estimate_twin_is_coarser_only_where_its_step_still_resolves_the_plant():
    """Drake's twin at 4 x its step and PyBullet's and Pymunk's at 5 x on Table 1 (fastest rate 62 1/s: the coarse
    step times it 0.06 and 0.03); on a unicycle four times faster (examples/high-com.toml, 249 1/s) that would be
    0.25 and 0.12, beyond the 0.1 the estimate needs, and they fall back to twice the step. MuJoCo and the
    analytic models always use twice, and so does the cylinder ablation, whose faceted hull's error is not smooth in
    the step."""
    from unicycle_xval.core.params import load_params
    from unicycle_xval.core.simulators import make_plant

    expected = {"lagrange": 2.0, "mujoco": 2.0, "drake": 4.0, "pybullet": 5.0, "pymunk": 5.0, "pybullet-cylinder": 2.0}
    assert {n: make_plant(n, DEFAULT).estimate_ratio() for n in expected} == expected
    fast = load_params(EXAMPLES / "high-com.toml")
    assert {n: make_plant(n, fast).estimate_ratio() for n in ("drake", "pybullet", "pymunk")} == \
        {"drake": 2.0, "pybullet": 2.0, "pymunk": 2.0}
    options, ratio = make_plant("drake", DEFAULT).estimate_options()
    assert ratio == 4.0 and options["timestep"] == pytest.approx(4 * 2.5e-4)


class DivergesClamped(Diverges):
    """The lagrange model, but its state turns to NaN after 0.1 s on the clamped rig."""

    def _observe(self):
        return super()._observe() if self.clamped else AnalyticPlant._observe(self)


def test_a_reference_that_fails_midway_stops_the_run_and_its_workers(monkeypatch):
    """With workers, each scenario's reference is computed while they run the pairs before it: one that fails
    there still ends the run with SimulationFailed (the command: one line, exit 1), and leaves no worker behind."""
    import dataclasses
    import multiprocessing

    from unicycle_xval.core.loop import SimulationFailed

    tol = _register(monkeypatch, "diverges-clamped", DivergesClamped)
    short = [dataclasses.replace(SCENARIOS[n], duration_s=0.3) for n in ("fig8-closed-loop", "fig14-clamped-30deg")]
    for jobs in (1, 2):
        with pytest.raises(SimulationFailed, match="diverges-clamped on fig14-clamped-30deg: non-finite state"):
            compare(short, ["paper", "lagrange"], reference="diverges-clamped", params=DEFAULT, tolerances=tol,
                    jobs=jobs)
        assert multiprocessing.active_children() == []
