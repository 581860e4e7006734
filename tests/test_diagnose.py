"""The diagnosis says the right thing in the cases a new user met (each through the comparison, as the CLI runs
it): a damping difference is named as a damping term, the clamped rig is never blamed on contact, a lifting wheel
is called lift-off with its sign kept, and the reference's own failure to do what a scenario intends is said."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from unicycle_xval.judge import diagnose
from unicycle_xval.cli.compare import main
from unicycle_xval.judge.compare import compare
from unicycle_xval.engines.analytic import AnalyticPlant
from unicycle_xval.core.params import DEFAULT, load_params
from unicycle_xval.core.scenarios import SCENARIOS, Scenario
from unicycle_xval.core.simulators import SIMULATORS, SimulatorSpec

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("simulator", ["mujoco", "pymunk", "pybullet"])
def test_a_friction_difference_is_named_as_the_friction_term(simulator):
    """mu_theta 0.12 -> 0.17 in the simulator only: D[theta], not 'refine the step'."""
    wrong = DEFAULT.replace(plant={"mu_theta": 0.17})
    (r,) = compare([dataclasses.replace(SCENARIOS["fig8-closed-loop"], duration_s=2.0)], [simulator], params=DEFAULT,
                   simulator_params={simulator: wrong}).results
    assert r.verdict == "flagged" and r.causes == ["model"]
    assert [t.term for t in r.terms] == ["D[theta]"] and r.terms[0].grows_as == "theta_dot"
    assert "D[theta] (the passive forces) differs" in r.diagnosis and "refine" not in r.diagnosis


@pytest.mark.parametrize("simulator", ["mujoco-contact", "pybullet", "pymunk"])
def test_the_clamped_rig_is_never_blamed_on_contact(simulator):
    """A pitch damping 10 % high on the clamped rig (no wheel-ground contact): the damping is named, no slip."""
    wrong = DEFAULT.replace(plant={"mu_phi": 3.85})
    (r,) = compare([dataclasses.replace(SCENARIOS["fig14-clamped-30deg"], duration_s=2.0)], [simulator],
                   params=DEFAULT, simulator_params={simulator: wrong}).results
    assert r.verdict == "flagged" and r.causes == ["model"] and r.contact is None
    assert [t.term for t in r.terms] == ["D[phi]"]
    assert "slip" not in r.diagnosis and "contact" not in r.diagnosis and "only the phi row acts" in r.diagnosis


@pytest.fixture(scope="module")
def light_fig8():
    params = load_params(EXAMPLES / "light.toml")
    sc = dataclasses.replace(SCENARIOS["fig8-closed-loop"], duration_s=1.0)
    return compare([sc], ["mujoco-contact", "pymunk", "mujoco"], params=params)


def test_a_lifting_wheel_is_lift_off_with_its_height_and_time(light_fig8):
    """The light unicycle's saturated start throws the frame so hard that the ground would have to pull the wheel
    down (the reference notes it); the contact engines' wheels rise off the ground instead."""
    notes = {n.kind: n for n in light_fig8.reference_notes}
    assert {"lift-off", "traction"} <= notes.keys() and 0.0 < notes["lift-off"].value < 0.1
    by_sim = {r.simulator: r for r in light_fig8.results}
    for sim in ("mujoco-contact", "pymunk"):
        r = by_sim[sim]
        assert r.verdict == "flagged" and r.as_expected and "lift-off" in r.causes, (sim, r.causes)
        assert r.contact.min_penetration_m < -diagnose.LIFT_M  # signed: a lift reads as negative
        assert 0.0 < r.contact.lift_off_t_s < 0.1 and r.contact.lift_off_height_m > 1e-4
        assert "lifts off the ground at t = " in r.diagnosis
    assert by_sim["mujoco"].verdict == "agree"  # the ideal constraint holds the wheel down, as the reference


def test_the_reference_failing_its_scenario_is_said_at_the_top(tmp_path, capsys):
    out = tmp_path / "rep"
    # 2 s: the frame is down by then (at full length fig8 would bring in the rider claim's own runs, 7 s)
    main(["--jobs", "1", "--no-video", "--no-plots", "--params", str(EXAMPLES / "unholdable.toml"), "--simulator", "mujoco",
          "--scenario", "fig8-closed-loop", "--scenario", "fig14-clamped-30deg", "--duration", "2", "--out", str(out),
          "--quiet"])
    summary = json.loads((out / "summary.json").read_text())
    kinds = {(n["scenario"], n["kind"]) for n in summary["reference_notes"]}
    assert {("fig8-closed-loop", "not-upright"), ("fig8-closed-loop", "saturated"),
            ("fig14-clamped-30deg", "not-upright")} <= kinds
    report = (out / "report.md").read_text()
    top = report[:report.index("## fig8-closed-loop")]
    assert "The reference does not do what these scenarios intend" in top and "does not return upright" in top
    assert {r["verdict"] for r in summary["results"]} == {"agree"}  # the engine still follows the reference
    capsys.readouterr()


def test_table_1_raises_no_reference_note_but_where_the_scenario_means_one():
    c = compare([dataclasses.replace(SCENARIOS[n], duration_s=2.0) for n in SCENARIOS], ["lagrange"], params=DEFAULT)
    # fig8-traction-limit gives the tyre half the friction the saturated start needs: the one note there is.
    assert [(n.scenario, n.kind) for n in c.reference_notes] == [("fig8-traction-limit", "traction")]
    assert c.reference_notes[0].value > 1.9 * SCENARIOS["fig8-traction-limit"].params_for(DEFAULT).plant.mu_tyre


class StiffRK4(AnalyticPlant):
    """The consistent model with one RK4 step per interval: the same physics, another integrator."""

    def __init__(self, params, **options):
        super().__init__(params, kind="lagrange", timestep=params.controller.dt)


def test_a_sensitive_trajectory_is_diagnosed_as_chaos_not_model(monkeypatch):
    """An open-loop fall from 1e-4 rad, a hair from the upright equilibrium: a 1e-9 rad change of the start grows
    ~1e6-fold. Held to a fixed bar of round-off size, another integrator of the same equations differs, with
    tiny per-step errors: the diagnosis names the trajectory's sensitivity, not the model."""
    monkeypatch.setitem(SIMULATORS, "stiff", SimulatorSpec("stiff", f"{__name__}:StiffRK4", "stiff",
                                                           tags=frozenset({"analytic"})))
    from unicycle_xval.judge.tolerances import load_tolerances, parse_tolerance

    tol = load_tolerances()
    monkeypatch.setitem(tol.by_simulator, "stiff", parse_tolerance(
        "test", "stiff", {"max_abs_phi_err_deg": 1e-9, "max_abs_x_err_m": 1e-11, "reason": "round-off"}))
    sc = Scenario("balance-point", "", 1e-4, control=False, clamped=False, duration_s=2.0)
    (r,) = compare([sc], ["stiff"], params=DEFAULT, tolerances=tol).results
    assert r.verdict == "flagged" and r.causes == ["chaos"], (r.causes, r.metrics)
    assert r.terms == [] and r.metrics["shadow_max_abs_phi_err_rad"] / diagnose.SHADOW_RAD > 1e3
    assert "the trajectory's sensitivity, not a model difference" in r.diagnosis


def test_the_per_step_parity_is_each_engines_one_interval_error():
    """MuJoCo's one-interval map from reference states is ~1e-10 rad off, first-order Pymunk's ~1e-6: per-step
    error and trajectory error are separate numbers in every result."""
    sc = dataclasses.replace(SCENARIOS["fig8-closed-loop"], duration_s=1.0)
    by_sim = {r.simulator: r.metrics for r in compare([sc], ["mujoco", "pymunk"], params=DEFAULT).results}
    assert by_sim["mujoco"]["max_step_phi_err_rad"] < 1e-8 < by_sim["pymunk"]["max_step_phi_err_rad"] < 1e-5
    assert np.isfinite(by_sim["pymunk"]["max_step_phi_dot_err_rad_s"])


class AccelerationsOnly(AnalyticPlant):
    """A simulator with no mass-matrix API, only its accelerations (as a plugin may have): 5 % too light a frame."""

    def __init__(self, params, **options):
        super().__init__(params.replace(plant={"If": 0.95 * params.plant.If}), kind="lagrange")

    def terms(self, state, *, actuation="paper"):
        return None


class NoPassiveTerms(AnalyticPlant):
    """A simulator whose terms stop at M, C, G (no D, no B), with a 5 % heavier frame."""

    def __init__(self, params, **options):
        super().__init__(params.replace(plant={"mf": 1.05 * params.plant.mf}), kind="lagrange")

    def terms(self, state, *, actuation="paper"):
        t = super().terms(state, actuation=actuation)
        return t._replace(D=None, B=None)


def _with(monkeypatch, name, cls, **tolerance):
    monkeypatch.setitem(SIMULATORS, name, SimulatorSpec(name, f"{__name__}:{cls.__name__}", name,
                                                        tags=frozenset({"analytic"}), order=4))
    from unicycle_xval.judge.tolerances import load_tolerances, parse_tolerance

    tol = load_tolerances()
    monkeypatch.setitem(tol.by_simulator, name, parse_tolerance("t", name, {"factor": 3.0, "reason": "r",
                                                                            **tolerance}))
    return tol


def test_a_simulator_with_only_accelerations_is_diagnosed_from_them(monkeypatch):
    tol = _with(monkeypatch, "accel", AccelerationsOnly)
    sc = dataclasses.replace(SCENARIOS["fig14-clamped-30deg"], duration_s=1.0)
    (r,) = compare([sc], ["accel"], params=DEFAULT, tolerances=tol).results
    assert r.verdict == "flagged" and r.causes == ["model"] and r.terms == []
    assert "The dynamics differ along the reference trajectory: phi_ddot differs by up to" in r.diagnosis
    assert "theta_ddot" not in r.diagnosis  # the clamped rig: phi only


def test_a_simulator_without_passive_terms_is_judged_on_m_c_g(monkeypatch):
    tol = _with(monkeypatch, "nod", NoPassiveTerms)
    sc = dataclasses.replace(SCENARIOS["fig14-clamped-30deg"], duration_s=1.0)
    (r,) = compare([sc], ["nod"], params=DEFAULT, tolerances=tol).results
    assert r.causes == ["model"] and {t.term for t in r.terms} == {"M[phi,phi]", "G[phi]"}


def test_a_bar_at_its_ceiling_says_the_step_is_too_coarse(monkeypatch):
    """Pymunk held to a ceiling below its own error estimate: flagged as integration, with the advice."""
    from unicycle_xval.judge.tolerances import load_tolerances, parse_tolerance

    tol = load_tolerances()
    monkeypatch.setitem(tol.by_simulator, "pymunk", parse_tolerance("t", "pymunk", {
        "factor": 3.0, "ceiling": {"max_abs_phi_err_deg": 1e-4, "max_abs_x_err_m": 1e-6}, "slip_per_rw": 5e-4,
        "reason": "a ceiling below the engine's own error"}))
    sc = dataclasses.replace(SCENARIOS["fig14-clamped-30deg"], duration_s=1.0)
    (r,) = compare([sc], ["pymunk"], params=DEFAULT, tolerances=tol).results
    assert r.verdict == "flagged" and r.causes == ["integration"]
    own = r.bars["max_abs_phi_err_deg"].parts["simulator"]
    assert 3.0 * own > 1e-4  # the engine's own estimate, x its factor, past the ceiling: it says so
    assert (f"as its own step-refinement estimate says: {own:.3g} deg on phi, which x3 reaches past the 0.0001 deg "
            "this simulator may differ by at most, so its step is too coarse for this plant") in r.diagnosis
    assert "one interval from the reference's states is off by up to" in r.diagnosis
    assert "wheel rolls" not in r.diagnosis  # the clamped rig holds it


def test_a_soft_constraint_is_named_when_its_residual_is_large():
    from unicycle_xval.judge.diagnose import causes, explain
    from unicycle_xval.judge.results import PairResult
    from unicycle_xval.judge.tolerances import Bar

    bars = {"max_abs_phi_err_deg": Bar("max_abs_phi_err_deg", 1e-6, "derived", {"ceiling": 1.0}),
            "max_abs_x_err_m": Bar("max_abs_x_err_m", 1e-8, "derived", {"ceiling": 1.0})}
    r = PairResult("fig8-closed-loop", "mujoco", "lagrange", "flagged", "agree",
                   metrics={"max_abs_phi_err_deg": 1e-3, "max_abs_phi_err_rad": 1.7e-5, "max_abs_x_err_m": 2e-6,
                            "max_abs_constraint_residual_m": 5e-6, "max_step_phi_err_rad": 1e-9,
                            "shadow_max_abs_phi_err_rad": 1e-9})
    ref = compare([dataclasses.replace(SCENARIOS["fig8-closed-loop"], duration_s=0.1)], ["lagrange"],
                  params=DEFAULT).references["fig8-closed-loop"]
    found = causes(r, [], None, None, bars, 0.2)
    assert found == ["constraint"]
    text = explain(r, ref, SCENARIOS["fig8-closed-loop"], found, [], None, None, bars, None)
    assert "The ideal constraint's residual reaches 0.005 mm" in text


# --- the acceleration route and the growth law, against numbers worked out here --------------------------------
class ExactAccelerations(AnalyticPlant):
    """The consistent model exposing only its accelerations, with ``If`` scaled by the class's factor."""

    FACTOR = 1.0

    def __init__(self, params, **options):
        super().__init__(params.replace(plant={"If": self.FACTOR * params.plant.If}), kind="lagrange")

    def terms(self, state, *, actuation="paper"):
        return None


class SlightlyOff(ExactAccelerations):
    FACTOR = 1.0 + 1e-6  # far below the 1e-4 of the largest acceleration that one engine step may be off by


class FivePercentLight(ExactAccelerations):
    FACTOR = 0.95


def _acc_diff(cls, scenario):
    from unicycle_xval.judge.diagnose import acceleration_differences
    from unicycle_xval.core.loop import simulate

    sc = dataclasses.replace(SCENARIOS[scenario], duration_s=1.0)
    ref_plant = AnalyticPlant(DEFAULT, kind="lagrange")
    ref = simulate(ref_plant, sc, DEFAULT)
    return acceleration_differences(cls(DEFAULT), ref_plant, ref, sc), ref, sc


@pytest.mark.parametrize("scenario", ["fig8-closed-loop-motor", "fig8-closed-loop", "fig14-clamped-30deg"])
def test_the_same_accelerations_under_either_actuation_are_no_difference(scenario):
    """Sim and reference evaluated under the scenario's own actuation: identical plants give no sentence, and a
    1e-6 relative change stays below the 1e-4 of the largest acceleration that one engine step may be off by."""
    assert _acc_diff(ExactAccelerations, scenario)[0] == []
    assert _acc_diff(SlightlyOff, scenario)[0] == []


def test_the_acceleration_difference_is_the_one_newtons_law_gives():
    """5 % too light a frame, free wheel under motor actuation: both rows named, with the size and the share of
    the largest acceleration computed here from the two models at the same reference states."""
    import re

    from unicycle_xval.judge.diagnose import samples
    from unicycle_xval.core.dynamics import AnalyticModel

    found, ref, sc = _acc_diff(FivePercentLight, "fig8-closed-loop-motor")
    light = AnalyticModel(DEFAULT.replace(plant={"If": 0.95 * DEFAULT.plant.If}).plant, "lagrange")
    true = AnalyticModel(DEFAULT.plant, "lagrange")
    idx = samples(ref)
    a = np.array([true.accelerations(ref.state[k][:2], ref.state[k][2:], ref.tau[k], actuation="motor") for k in idx])
    b = np.array([light.accelerations(ref.state[k][:2], ref.state[k][2:], ref.tau[k], actuation="motor")
                  for k in idx])
    scale = float(np.max(np.abs(a)))
    assert [s.split(" ")[0] for s in found] == ["theta_ddot", "phi_ddot"]
    for sentence, j in zip(found, (0, 1)):
        size, share = re.search(r"differs by up to (\S+) rad/s\^2 \((\S+)% of the largest", sentence).groups()
        worst = float(np.max(np.abs(b[:, j] - a[:, j])))
        assert float(size) == pytest.approx(worst, rel=2e-3)  # printed to 3 digits
        assert float(share) == pytest.approx(100 * worst / scale, abs=0.06)


@pytest.mark.parametrize("law, make", [
    ("sin^2(phi)", lambda p, pd, td, tau: 1.35 * np.sin(p) ** 2),
    ("phi_dot", lambda p, pd, td, tau: -0.7 * pd),
    ("tau", lambda p, pd, td, tau: 0.05 * tau),
    ("a constant", lambda p, pd, td, tau: np.full_like(p, 2.0)),
])
def test_the_growth_law_is_the_shape_the_difference_was_made_of(law, make):
    from unicycle_xval.judge.diagnose import growth_shape

    rng = np.random.default_rng(3)
    phi, pd, td, tau = rng.uniform(-1.5, 1.5, (4, 200))
    assert growth_shape(make(phi, pd, td, tau), phi, pd, td, tau) == law
    assert growth_shape(1e-9 * make(phi, pd, td, tau), phi, pd, td, tau) == law  # the fit is scale-free
    if law == "tau":  # a shape that is zero (no wheel rate given) is skipped, not the end of the search
        assert growth_shape(make(phi, pd, td, tau), phi, pd, None, tau) == law
    assert growth_shape(np.zeros(200), phi, pd, td, tau) is None  # nothing differs: no law
    noise = rng.normal(0.0, 1.0, 200)
    assert growth_shape(noise, phi, pd, td, tau) is None  # no shape explains noise to R^2 0.999


# --- the diagnosis text, word for word, for numbers chosen here ------------------------------------------------
def _ref(n: int = 11):
    """A 10 ms reference trajectory with phi = 0.1 rad throughout (the terms' sentences quote it, in degrees)."""
    from unicycle_xval.core.trajectory import Trajectory

    t = np.arange(n) * 1e-3
    state = np.tile([0.0, 0.1, 0.0, 0.0], (n, 1))
    return Trajectory(t=t, state=state, x=np.zeros(n), u=np.zeros(n), tau=np.zeros(n), scenario="s",
                      simulator="lagrange", diagnostics={})


def _bars():
    from unicycle_xval.judge.tolerances import Bar

    return {"max_abs_phi_err_deg": Bar("max_abs_phi_err_deg", 0.002, "derived", {"ceiling": 1.0}),
            "max_abs_x_err_m": Bar("max_abs_x_err_m", 3e-5, "derived", {"ceiling": 0.05}),
            "max_abs_slip_m": Bar("max_abs_slip_m", 1e-4, "derived", {})}


def _flagged(**metrics):
    from unicycle_xval.judge.results import PairResult

    m = {"max_abs_phi_err_deg": 0.5, "max_abs_x_err_m": 0.004, "max_step_phi_err_rad": 2e-7,
         "shadow_max_abs_phi_err_rad": 1e-9, **metrics}
    return PairResult("s", "sim", "lagrange", "flagged", "agree", metrics=m, first_exceedance=(0.004, "max_abs_x_err_m"))


@pytest.mark.parametrize("case, expected", [
    ("model", "X leaves its bar first, at t = 0.004 s. Max |dphi| = 0.5 deg (bar 0.002 deg), max |dx| = 4 mm (bar "
              "0.03 mm). The equations of motion differ along the reference trajectory: M[phi,phi] (mass matrix) "
              "differs by up to 1.35 kg m^2 at t = 0.007 s, phi = 5.7 deg (the reference's M terms reach 1.8 kg m^2), "
              "growing as sin^2(phi); D[phi] (the passive forces) differs by up to 0.2 N m at t = 0.002 s, phi = "
              "5.7 deg (the reference's D terms reach 3.5 N m)."),
    ("clamped", "X leaves its bar first, at t = 0.004 s. Max |dphi| = 0.5 deg (bar 0.002 deg), max |dx| = 4 mm "
                "(bar 0.03 mm). The equations of motion differ along the reference trajectory (the wheel is clamped, "
                "so only the phi row acts): D[phi] (the passive forces) differs by up to 0.2 N m at t = 0.002 s, "
                "phi = 5.7 deg (the reference's D terms reach 3.5 N m)."),
    ("accel", "X leaves its bar first, at t = 0.004 s. Max |dphi| = 0.5 deg (bar 0.002 deg), max |dx| = 4 mm (bar "
              "0.03 mm). The dynamics differ along the reference trajectory: theta_ddot differs by up to 2 rad/s^2; "
              "phi_ddot differs by up to 1 rad/s^2."),
    ("slip", "X leaves its bar first, at t = 0.004 s. Max |dphi| = 0.5 deg (bar 0.002 deg), max |dx| = 4 mm (bar "
             "0.03 mm). The wheel slips: |x - rw theta| reaches 2.5 mm at t = 0.006 s, beyond the 0.1 mm slip bar. "
             "The wheel lifts off the ground at t = 0.003 s, by up to 0.04 mm, for 0.002 s in all (the reference's "
             "wheel cannot leave the ground). The tyre sinks 0.3 mm into the ground, so it rolls on a smaller "
             "radius."),
    ("rolls", "X leaves its bar first, at t = 0.004 s. Max |dphi| = 0.5 deg (bar 0.002 deg), max |dx| = 4 mm (bar "
              "0.03 mm). The wheel rolls without slipping (|x - rw theta| <= 2.5e-05 mm) and stays on the ground "
              "(penetration 0.0002 to 0.0015 mm). The terms of the equations of motion agree and the wheel rolls as "
              "the reference's: the difference is the engine's integration, larger than its own step-refinement "
              "estimate allows (refine its step, and check its convergence order); one interval from the "
              "reference's states is off by up to 2e-07 rad."),
    ("stiction", "X leaves its bar first, at t = 0.004 s. Max |dphi| = 0.5 deg (bar 0.002 deg), max |dx| = 4 mm "
                 "(bar 0.03 mm). The hub creeps: where the reference's hub is stuck (its dry friction holds), the "
                 "simulator's turns by 0.0573 deg in all, beyond the 0.002 deg bar (a dry friction solved as a soft "
                 "constraint or a force-limited motor slides a little under any load). Known discrepancy: as "
                 "declared."),
    ("capped", "X leaves its bar first, at t = 0.004 s. Max |dphi| = 0.5 deg (bar 0.002 deg), max |dx| = 4 mm (bar "
               "0.05 mm). The terms of the equations of motion agree and the wheel rolls as the reference's: the "
               "difference is the engine's integration, as its own step-refinement estimate says: 0.02 mm on x, which "
               "x3 reaches past the 0.05 mm this simulator may differ by at most, so its step is too coarse for this "
               "plant (refine it, and check its convergence order); one interval from the reference's states is off "
               "by up to 2e-07 rad."),
    ("chaos", "X leaves its bar first, at t = 0.004 s. Max |dphi| = 0.5 deg (bar 0.002 deg), max |dx| = 4 mm (bar "
              "0.03 mm). The terms agree and one interval from the reference's states is off by only 2e-07 rad, but "
              "the trajectory amplifies a change of its start 3e+06-fold (shadow run): the difference is the "
              "trajectory's sensitivity, not a model difference."),
])
def test_the_diagnosis_reads_as_written_here(case, expected):
    """Each branch of the text from numbers chosen here: the units (deg, mm), the scales (x 1e3 for mm) and which
    sentence goes with which cause (the first names the metric's quantity, x, capitalised as every sentence)."""
    from unicycle_xval.judge.diagnose import ContactEvents, TermDiff, explain

    ref, sc, bars = _ref(), SCENARIOS["fig8-closed-loop"], _bars()
    terms = [TermDiff("M[phi,phi]", 1.35, 1.8, 0.007, "sin^2(phi)"), TermDiff("D[phi]", 0.2, 3.5, 0.002)]
    r, causes_, events, accel, known = _flagged(), [], None, None, None
    if case == "model":
        causes_ = ["model"]
    elif case == "clamped":
        causes_, terms, sc = ["model"], terms[1:], SCENARIOS["fig14-clamped-30deg"]
    elif case == "accel":
        causes_, terms, accel = ["model"], [], ["theta_ddot differs by up to 2 rad/s^2", "phi_ddot differs by up to "
                                                                                        "1 rad/s^2"]
    elif case in ("slip", "rolls"):
        causes_ = ["slip", "lift-off", "penetration"] if case == "slip" else ["integration"]
        events = (ContactEvents(2.5e-3, 0.006, 3e-4, -4e-5, 0.003, 0.002, 4e-5) if case == "slip"
                  else ContactEvents(2.5e-8, 0.006, 1.5e-6, 2e-7, None, 0.0, 0.0))
    elif case == "stiction":
        r, causes_, known = _flagged(max_hub_creep_rad=1e-3), ["stiction"], "as declared."
    elif case == "chaos":
        r, causes_ = _flagged(shadow_max_abs_phi_err_rad=3e-3), ["chaos"]
    elif case == "capped":  # x's bar at its ceiling: 3 x (2e-5 + 0) + floor > 5e-5
        from unicycle_xval.judge.tolerances import Bar

        causes_ = ["integration"]
        bars = {**bars, "max_abs_x_err_m": Bar("max_abs_x_err_m", 5e-5, "derived", {
            "factor": 3.0, "simulator": 2e-5, "reference": 0.0, "floor": 1e-12, "ceiling": 5e-5})}
    text = explain(r, ref, sc, causes_, terms if case != "accel" else [], accel, events, bars, known)
    assert text == expected
