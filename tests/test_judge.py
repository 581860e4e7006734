"""The judging core on signals with known answers: metrics, bars, the Richardson estimate, verdicts and causes.

Each expectation is worked out by hand from the formula the module documents, not read from the code's output.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicycle_xval.judge import diagnose
from unicycle_xval.judge.diagnose import ContactEvents, TermDiff, causes
from unicycle_xval.judge.metrics import error_metrics, estimate_error
from unicycle_xval.judge.pairs import judge
from unicycle_xval.judge.results import PairResult
from unicycle_xval.judge.tolerances import FLOORS, Bar, load_tolerances, parse_tolerance
from unicycle_xval.core.trajectory import Trajectory


def _traj(phi, x=None, name="s", diagnostics=None):
    phi = np.asarray(phi, dtype=float)
    n = len(phi)
    state = np.zeros((n, 4))
    state[:, 1] = phi
    return Trajectory(np.arange(n) * 1e-3, state, np.zeros(n) if x is None else np.asarray(x, dtype=float),
                      np.zeros(n), np.zeros(n), "fig8-closed-loop", name, diagnostics or {})


def _bars(phi_deg: float, x_m: float, slip_m: float | None = None) -> dict[str, Bar]:
    bars = {"max_abs_phi_err_deg": Bar("max_abs_phi_err_deg", phi_deg, "fixed"),
            "max_abs_x_err_m": Bar("max_abs_x_err_m", x_m, "fixed")}
    if slip_m is not None:
        bars["max_abs_slip_m"] = Bar("max_abs_slip_m", slip_m, "fixed")
    return bars


def test_a_discrepancy_in_x_alone_is_flagged():
    """The pitch is identical, the axle 2 mm off at one sample: the position bar alone decides."""
    ref = _traj(np.zeros(6), name="lagrange")
    sim = _traj(np.zeros(6), x=[0, 0, 0, 2e-3, 0, 0])
    r = judge(sim, ref, "lagrange", _bars(1e-3, 1e-3))
    assert r.verdict == "flagged" and r.metrics["max_abs_phi_err_deg"] == 0.0
    assert r.first_exceedance == (pytest.approx(0.003), "max_abs_x_err_m")
    assert judge(sim, ref, "lagrange", _bars(1e-3, 3e-3)).verdict == "agree"


def test_slip_alone_is_flagged():
    ref = _traj(np.zeros(4), name="lagrange")
    sim = _traj(np.zeros(4), diagnostics={"slip_m": np.array([0.0, 1e-5, 3e-4, 0.0])})
    r = judge(sim, ref, "lagrange", _bars(1.0, 1.0, slip_m=1e-4))
    assert r.verdict == "flagged" and r.first_exceedance == (pytest.approx(0.002), "max_abs_slip_m")
    assert judge(sim, ref, "lagrange", _bars(1.0, 1.0, slip_m=1e-3)).verdict == "agree"


def test_a_bound_is_inclusive():
    ref = _traj(np.zeros(3), name="lagrange")
    sim = _traj(np.radians([0.0, 1e-3, 0.0]))
    assert judge(sim, ref, "lagrange", _bars(math.degrees(math.radians(1e-3)), 1.0)).verdict == "agree"


def test_the_metrics_by_hand():
    ref = _traj(np.zeros(5), name="lagrange")
    sim = _traj(np.radians([0, 0, 0.5e-3, 2e-3, 1e-3]), x=[0, 0, 0, 0, 3e-5])
    m = error_metrics(sim, ref)
    assert m["max_abs_phi_err_deg"] == pytest.approx(2e-3, rel=1e-12)
    assert m["rms_phi_err_rad"] == pytest.approx(math.radians(math.sqrt((0.25e-6 + 4e-6 + 1e-6) / 5)), rel=1e-12)
    assert m["max_abs_x_err_m"] == pytest.approx(3e-5) and m["rms_x_err_m"] == pytest.approx(3e-5 / math.sqrt(5))
    with pytest.raises(ValueError, match="not sampled at the same instants"):
        error_metrics(_traj(np.zeros(4)), ref)


@pytest.mark.parametrize("order, ratio, divisor", [(1, 2.0, 1.0), (2, 2.0, 3.0), (4, 2.0, 15.0), (1, 0.5, 0.5)])
def test_the_richardson_estimate_by_hand(order, ratio, divisor):
    """e(h) = |y_h - y_(r h)| / |r^p - 1|: with y_h - y_2h = 0.3 deg at one sample, 0.3 / (2^p - 1)."""
    a = _traj(np.radians([0.0, 0.1, 0.3]), x=[0.0, 0.0, 6e-3])
    b = _traj(np.radians([0.0, 0.0, 0.0]), x=[0.0, 0.0, 0.0])
    e = estimate_error(a, b, order=order, ratio=ratio)
    assert e["max_abs_phi_err_deg"] == pytest.approx(0.3 / divisor, rel=1e-12)
    assert e["max_abs_x_err_m"] == pytest.approx(6e-3 / divisor, rel=1e-12)


def test_a_derived_bar_is_the_documented_sum_and_capped_at_the_ceiling():
    tol = load_tolerances()
    t = tol.for_simulator("pybullet")
    est, ref_est = {"max_abs_phi_err_deg": 0.01, "max_abs_x_err_m": 1e-4}, {"max_abs_phi_err_deg": 1e-10,
                                                                             "max_abs_x_err_m": 1e-12}
    bars = tol.bars("pybullet", "lagrange", estimate=est, reference_estimate=ref_est, rw=0.2)
    assert bars["max_abs_phi_err_deg"].bound == pytest.approx(3.0 * (0.01 + 1e-10) + FLOORS["max_abs_phi_err_deg"])
    assert bars["max_abs_x_err_m"].bound == pytest.approx(3.0 * (1e-4 + 1e-12) + FLOORS["max_abs_x_err_m"])
    assert bars["max_abs_slip_m"].bound == pytest.approx(t.slip_per_rw * 0.2)
    huge = {"max_abs_phi_err_deg": 50.0, "max_abs_x_err_m": 5.0}
    capped = tol.bars("pybullet", "lagrange", estimate=huge, reference_estimate=ref_est, rw=0.2)
    assert capped["max_abs_phi_err_deg"].bound == t.ceiling["max_abs_phi_err_deg"]
    assert capped["max_abs_x_err_m"].bound == t.ceiling["max_abs_x_err_m"]


def test_fixed_bars_are_the_looser_of_the_two_sides():
    tol = load_tolerances()
    tol.by_simulator["a"] = parse_tolerance("t", "a", {"max_abs_phi_err_deg": 1e-3, "max_abs_x_err_m": 1e-5,
                                                       "reason": "r"})
    tol.by_simulator["b"] = parse_tolerance("t", "b", {"max_abs_phi_err_deg": 1e-2, "max_abs_x_err_m": 1e-6,
                                                       "reason": "r"})
    bars = tol.bars("a", "b", estimate=None, reference_estimate=None, rw=0.2)
    assert bars["max_abs_phi_err_deg"].bound == 1e-2 and bars["max_abs_x_err_m"].bound == 1e-5


def _flagged(**metrics) -> PairResult:
    base = {"max_abs_phi_err_rad": 1e-6, "max_abs_phi_err_deg": math.degrees(1e-6), "max_abs_x_err_m": 1e-7,
            "max_step_phi_err_rad": 1e-12, "shadow_max_abs_phi_err_rad": 1e-9}
    return PairResult("sc", "sim", "lagrange", "flagged", "agree", metrics={**base, **metrics})


DERIVED = {"max_abs_phi_err_deg": Bar("max_abs_phi_err_deg", 1e-5, "derived", {"ceiling": 1.0}),
           "max_abs_x_err_m": Bar("max_abs_x_err_m", 1e-6, "derived", {"ceiling": 0.05}),
           "max_abs_slip_m": Bar("max_abs_slip_m", 1e-4, "derived", {})}


def _events(**kw) -> ContactEvents:
    base = dict(max_slip_m=0.0, slip_at_t_s=0.0, max_penetration_m=1e-7, min_penetration_m=0.0, lift_off_t_s=None,
                lift_off_duration_s=0.0, lift_off_height_m=0.0)
    return ContactEvents(**{**base, **kw})


def test_the_causes_follow_the_numbers():
    term = [TermDiff("M[phi,phi]", 0.1, 1.8, 0.3)]
    assert causes(_flagged(), term, None, None, DERIVED, 0.2) == ["model"]
    assert causes(_flagged(), None, ["phi_ddot differs"], None, DERIVED, 0.2) == ["model"]
    assert causes(_flagged(), [], None, _events(max_slip_m=2e-4), DERIVED, 0.2) == ["slip"]
    assert causes(_flagged(), [], None, _events(max_slip_m=0.5e-4), DERIVED, 0.2) == ["integration"]
    assert causes(_flagged(), [], None, _events(lift_off_t_s=0.1), DERIVED, 0.2) == ["lift-off"]
    pen = diagnose.PENETRATION_PER_RW * 0.2
    assert causes(_flagged(), [], None, _events(max_penetration_m=1.5 * pen), DERIVED, 0.2) == ["penetration"]
    assert causes(_flagged(), [], None, _events(max_penetration_m=0.5 * pen), DERIVED, 0.2) == ["integration"]
    assert causes(_flagged(max_abs_constraint_residual_m=2e-6), [], None, None, DERIVED, 0.2) == ["constraint"]
    creep = _flagged(max_hub_creep_rad=1e-3)  # a settled frame looks stuck: creep names a cause only with friction
    assert causes(creep, [], None, None, DERIVED, 0.2) == ["stiction"]
    assert "stiction" not in causes(creep, [], None, None, DERIVED, 0.2, hub_friction=False)
    # not flagged: no cause; failed: the engine's
    agree = PairResult("sc", "sim", "lagrange", "agree", "agree", metrics={})
    assert causes(agree, term, None, None, DERIVED, 0.2) == []
    assert causes(PairResult("sc", "sim", "lagrange", "failed", "agree"), None, None, None, {}, 0.2) == ["engine-failed"]


def test_chaos_needs_both_a_sensitive_trajectory_and_a_small_step_error():
    """chaos when the error is within CHAOS_MULTIPLE x (amplification) x (one-interval error) and the
    amplification (shadow error / 1e-9 rad) exceeds 1e3; otherwise integration."""
    amp = 1e5
    shadow = amp * diagnose.SHADOW_RAD
    step = 1e-10
    within = diagnose.CHAOS_MULTIPLE * amp * step * 0.9
    beyond = diagnose.CHAOS_MULTIPLE * amp * step * 1.1
    r = _flagged(max_abs_phi_err_rad=within, shadow_max_abs_phi_err_rad=shadow, max_step_phi_err_rad=step)
    assert causes(r, [], None, None, DERIVED, 0.2) == ["chaos"]
    r = _flagged(max_abs_phi_err_rad=beyond, shadow_max_abs_phi_err_rad=shadow, max_step_phi_err_rad=step)
    assert causes(r, [], None, None, DERIVED, 0.2) == ["integration"]
    calm = _flagged(max_abs_phi_err_rad=within, shadow_max_abs_phi_err_rad=100 * diagnose.SHADOW_RAD,
                    max_step_phi_err_rad=1.0)
    assert causes(calm, [], None, None, DERIVED, 0.2) == ["integration"]  # amplification 100 < 1e3


def test_a_bar_at_its_ceiling_is_an_integration_cause_even_when_the_trajectory_is_sensitive():
    capped = dict(DERIVED, max_abs_phi_err_deg=Bar("max_abs_phi_err_deg", 1.0, "derived", {"ceiling": 1.0}))
    r = _flagged(max_abs_phi_err_rad=1e-6, shadow_max_abs_phi_err_rad=1e-3, max_step_phi_err_rad=1e-6)
    assert causes(r, [], None, None, capped, 0.2) == ["integration"]


def test_a_term_is_named_beyond_round_off_and_only_then():
    """Along a real trajectory: the same model names nothing; 5 % on If names M[phi,phi] alone, by 0.05 If; a
    change of 1e-9 of If (below TERM_RTOL of the M scale) names nothing."""
    import dataclasses

    from conftest import run_cached
    from unicycle_xval.engines.analytic import AnalyticPlant
    from unicycle_xval.core.params import DEFAULT
    from unicycle_xval.core.scenarios import SCENARIOS

    ref = run_cached("lagrange", "fig8-closed-loop")
    scenario = SCENARIOS["fig8-closed-loop"]
    same = AnalyticPlant(DEFAULT)
    assert diagnose.term_table(same, AnalyticPlant(DEFAULT), ref, scenario) == []
    heavy = AnalyticPlant(DEFAULT.replace(plant={"If": 1.05 * DEFAULT.plant.If}))
    (d,) = diagnose.term_table(heavy, same, ref, scenario)
    assert d.term == "M[phi,phi]" and d.max_abs_diff == pytest.approx(0.05 * DEFAULT.plant.If, rel=1e-12)
    assert d.grows_as == "a constant"
    tiny = AnalyticPlant(DEFAULT.replace(plant={"If": (1 + 1e-9) * DEFAULT.plant.If}))
    assert diagnose.term_table(tiny, same, ref, dataclasses.replace(scenario)) == []


def test_the_slip_series_of_a_simulator_without_slip_is_zero():
    """A simulator that does not roll by contact has no slip diagnostic: its slip is zero, not an error (a plugin
    given a slip bar without the diagnostic is judged on the rest)."""
    import numpy as np

    from unicycle_xval.judge.metrics import BY_KEY
    from unicycle_xval.core.trajectory import Trajectory

    n = 5
    traj = Trajectory(t=np.arange(n) * 1e-3, state=np.zeros((n, 4)), x=np.zeros(n), u=np.zeros(n), tau=np.zeros(n),
                      scenario="s", simulator="a", diagnostics={})
    np.testing.assert_array_equal(BY_KEY["max_abs_slip_m"].per_sample(traj, traj), np.zeros(n))
    with_slip = Trajectory(t=traj.t, state=traj.state, x=traj.x, u=traj.u, tau=traj.tau, scenario="s",
                           simulator="b", diagnostics={"slip_m": np.array([0.0, -2e-3, 1e-3, 0.0, 0.0])})
    assert BY_KEY["max_abs_slip_m"].value(with_slip, traj) == 2e-3


# --- the metrics on hand-made trajectories (mutation-run survivors) -----------------------------------------------
def _hand(theta, phi, t=None, **diagnostics) -> Trajectory:
    theta, phi = np.asarray(theta, float), np.asarray(phi, float)
    n = len(theta)
    state = np.column_stack([theta, phi, np.zeros(n), np.zeros(n)])
    return Trajectory(np.arange(n) * 1e-3 if t is None else np.asarray(t, float), state, 0.2 * theta, np.zeros(n),
                      np.zeros(n), diagnostics={k: np.asarray(v, float) for k, v in diagnostics.items()})


def test_the_hub_creep_counts_the_hub_angle_only_where_the_reference_hub_is_stuck():
    from unicycle_xval.judge.metrics import BY_KEY

    # the reference's hub angle theta - phi: still over the first two intervals, then turning
    ref = _hand([0.0, 0.1, 0.2, 0.5, 0.9], [0.0, 0.1, 0.2, 0.2, 0.2])
    # the simulator's hub turns 0.01 then 0.02 while the reference's is stuck (theta + phi would say otherwise)
    sim = _hand([0.0, 0.11, 0.23, 0.6, 1.0], [0.0, 0.1, 0.2, 0.3, 0.3])
    creep = BY_KEY["max_hub_creep_rad"]
    np.testing.assert_allclose(creep.series(sim, ref), [0.0, 0.01, 0.03, 0.03, 0.03], atol=1e-15)
    assert creep.value(sim, ref) == pytest.approx(0.03, abs=1e-15)
    assert creep.value(ref, ref) == 0.0


def test_error_metrics_need_the_same_instants_and_leave_slip_to_the_engine():
    from unicycle_xval.judge.metrics import error_metrics

    ref = _hand([0.0, 0.1, 0.2], [0.3, 0.2, 0.1])
    shifted = _hand([0.0, 0.1, 0.2], [0.3, 0.2, 0.1], t=[0.0, 1e-3, 2.5e-3])
    with pytest.raises(ValueError, match="not sampled at the same instants"):
        error_metrics(shifted, ref)
    assert "max_abs_slip_m" not in error_metrics(ref, ref)  # no slip series: no slip figure, not a zero
    slipping = _hand([0.0, 0.1, 0.2], [0.3, 0.2, 0.1], slip_m=[0.0, -2e-3, 1e-3])
    assert error_metrics(slipping, ref)["max_abs_slip_m"] == 2e-3


def test_the_first_exceedance_is_the_first_sample_strictly_beyond_the_bound():
    from unicycle_xval.judge.metrics import BY_KEY, first_exceedance

    ref = _hand([0.0] * 6, [0.0] * 6)
    sim = _hand([0.0] * 6, [0.0, 0.0, 1e-3, 2e-3, 3e-3, 3e-3])
    assert first_exceedance(sim, ref, {"max_abs_phi_err_rad": 2e-3}) == (pytest.approx(4e-3), "max_abs_phi_err_rad")
    assert first_exceedance(sim, ref, {"max_abs_phi_err_rad": 3e-3}) is None  # at the bound is within it
    assert first_exceedance(sim, ref, {"max_abs_phi_err_rad": 5e-4}) == (pytest.approx(2e-3), "max_abs_phi_err_rad")
    np.testing.assert_allclose(BY_KEY["max_abs_phi_err_deg"].per_sample(sim, ref)[3], math.degrees(2e-3))


def test_a_derived_bar_names_its_metric_and_needs_both_estimates():
    tol = load_tolerances()
    est = {"max_abs_phi_err_deg": 1e-6, "max_abs_x_err_m": 1e-9}
    bars = tol.bars("mujoco", "lagrange", estimate=est, reference_estimate=est, rw=0.203)
    for key in ("max_abs_phi_err_deg", "max_abs_x_err_m"):
        assert bars[key].key == key and bars[key].source == "derived"
        factor = tol.for_simulator("mujoco").factor
        assert bars[key].bound == pytest.approx(min(factor * 2 * est[key] + FLOORS[key], bars[key].parts["ceiling"]))
    for missing in ({"estimate": None, "reference_estimate": est}, {"estimate": est, "reference_estimate": None}):
        try:
            fixed = tol.bars("mujoco", "lagrange", rw=0.203, **missing)
        except Exception as exc:  # no fixed bounds to fall back on: said so, never a derived bar from None
            assert "neither fixed bounds nor an error estimate" in str(exc), exc
        else:
            assert all(b.source == "fixed" for k, b in fixed.items() if k != "max_abs_slip_m")
