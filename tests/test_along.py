"""The Jacobians along the trajectories (unicycle_xval.analysis.along): the reference's exact derivative checked
by two routes of the test's own, every engine within its bars away from equilibrium, and deliberate errors (a 5 %
heavier frame, the pitch damping's sign flipped) flagged where the equilibrium linearisation cannot see some of
them: the published model agrees at phi = 0 and is flagged all along its trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicycle_xval.analysis import along as al
from unicycle_xval.analysis.linear import CASES, reference
from unicycle_xval.cli.linearise import main
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.scenarios import SCENARIOS
from unicycle_xval.core.simulators import SIMULATORS, SimulatorSpec, make_plant
from unicycle_xval.engines.analytic import AnalyticPlant

SPREAD = True  # independent tests (tests/conftest.py)


def _map(plant, case, x, tau):
    state = [0.0, x[0], 0.0, x[1]] if case.clamped else list(x)
    plant.reset(state, clamped=case.clamped, actuation=case.actuation)
    plant.advance(tau)
    s = plant.observe().state
    return np.array([s[1], s[3]]) if case.clamped else np.array(s)


@pytest.mark.parametrize("case", ["free-paper", "free-motor", "clamped"])
def test_the_exact_derivative_is_the_maps_own(case):
    """The complex step against a central difference of the lagrange plant's one-interval map (delta 1e-6, through
    the plant contract: a route of its own), at a state far from equilibrium with a torque applied."""
    c = CASES[case]
    x = np.array([0.4, -0.5]) if c.clamped else np.array([1.0, 0.5, -2.0, 1.5])
    tau = 7.0
    A, B = al.exact_jacobian(DEFAULT, c, x, tau)
    with make_plant("lagrange", DEFAULT) as plant:
        d = 1e-6
        A_fd = np.column_stack([(_map(plant, c, x + d * e, tau) - _map(plant, c, x - d * e, tau)) / (2 * d)
                                for e in np.eye(c.n)])
        B_fd = (_map(plant, c, x, tau + 1e-3) - _map(plant, c, x, tau - 1e-3)) / 2e-3
    assert np.allclose(A, A_fd, rtol=1e-7, atol=1e-9) and np.allclose(B, B_fd, rtol=1e-7, atol=1e-12)


@pytest.mark.parametrize("case", ["free-paper", "clamped"])
def test_at_the_equilibrium_the_exact_derivative_is_the_zero_order_hold(case):
    """At rest upright the RK4 map's derivative is the analytic linear model's exact ZOH map to RK4's error
    (scipy's expm: a third route)."""
    c = CASES[case]
    A, B = al.exact_jacobian(DEFAULT, c, np.zeros(c.n), 0.0)
    A_ref, B_ref = reference(DEFAULT, c)
    assert np.allclose(A, A_ref, rtol=1e-9, atol=1e-12) and np.allclose(B, B_ref, rtol=1e-9, atol=1e-14)


@pytest.mark.parametrize("simulator", ["mujoco", "pymunk"])
@pytest.mark.parametrize("scenario", ["fig14-clamped-30deg", "fig8-closed-loop-motor"])
def test_an_engine_agrees_along_the_trajectory_and_a_heavier_frame_does_not(simulator, scenario):
    """Within its bars at every state (MuJoCo's RK4 and Pymunk's first order alike), and a frame 5 % heavier in
    the engine is flagged by far (the first-order engine's bars are the loosest)."""
    ok = al.along_simulator(simulator, scenario, DEFAULT, count=6)
    assert ok["verdict"] == "agree" and ok["as_expected"], ok["worst_err_over_bar"]
    assert len(ok["points"]) == 6 and ok["case"] == ("clamped" if "clamped" in scenario else "free-motor")
    heavy = DEFAULT.replace(plant={"mf": 1.05 * DEFAULT.plant.mf})
    bad = al.along_simulator(simulator, scenario, DEFAULT, sim_params=heavy, count=6)
    assert bad["verdict"] == "flagged" and bad["worst_err_over_bar"] > 10, bad["worst_err_over_bar"]


class _FlippedDamping(AnalyticPlant):
    """A deliberately broken simulator: the consistent model with the pitch damping's sign flipped."""

    def __init__(self, params, **options):
        super().__init__(params, kind="lagrange")

    def _build(self):
        super()._build()
        acc, mu = self.model._acc, self.params.plant.mu_phi

        def flipped(phi, td, pd, tau, motor, clamped, sin=math.sin, cos=math.cos):
            # +2 mu pd on the frame: r2 = tau - mu pd becomes tau + mu pd (clamped rig: the frame's row only)
            return acc(phi, td, pd, tau + 2 * mu * pd, motor, clamped, sin, cos)
        self.model._acc = flipped


def test_a_sign_flipped_in_a_velocity_term_is_flagged_in_the_rate_column(monkeypatch):
    monkeypatch.setitem(SIMULATORS, "flipped", SimulatorSpec(
        "flipped", f"{__name__}:_FlippedDamping", "flipped", tags=frozenset({"analytic", "consistent"}), order=4))
    r = al.along_simulator("flipped", "fig14-clamped-30deg", DEFAULT, count=6)
    assert r["verdict"] == "flagged"
    a = np.array(r["A_worst_err_over_bar"])  # rows (phi, phi_dot): the damping acts on phi_dot's row
    assert a[1] > 1e3 and a[1] > 10 * a[0], a  # (B moves too: the torque's effect is integrated by the dynamics)


def test_the_published_model_agrees_at_rest_and_is_flagged_along_its_trajectory():
    r = al.along_simulator("paper", "small-angle-5deg", DEFAULT, count=6)
    assert r["verdict"] == r["expected"] == "flagged" and r["as_expected"]
    assert r["worst_err_over_bar"] > 1e6  # at 5 deg, sin^2 phi = 0.0076 of mf rf^2: far above an RK4 map's bars
    A, B = al.exact_jacobian(DEFAULT, CASES["free-paper"], np.zeros(4), 0.0)
    # at phi = 0 the published model's map has the same derivative (its difference goes as sin^2 phi)
    with make_plant("paper", DEFAULT) as plant:
        d = 1e-6
        A_p = np.column_stack([(_map(plant, CASES["free-paper"], d * e, 0.0)
                                - _map(plant, CASES["free-paper"], -d * e, 0.0)) / (2 * d) for e in np.eye(4)])
    assert np.allclose(A_p, A, rtol=1e-6, atol=1e-9)


def test_the_torque_point_stays_inside_the_motors_range():
    """Where the reference's torque is within two probes of the full-scale torque (a saturated start), the
    linearisation point moves inward, so that no probe asks an engine for more than its actuator gives."""
    full = DEFAULT.controller.tau_full_scale
    assert al._torque(full, DEFAULT) < full and al._torque(-full, DEFAULT) > -full
    assert al._torque(3.0, DEFAULT) == 3.0


def test_a_scenario_that_changes_the_plant_is_refused():
    with pytest.raises(ValueError, match="changes the plant"):
        al.along_simulator("mujoco", "fig9-unpowered-hold", DEFAULT)
    assert set(al.scenarios()) == {n for n, s in SCENARIOS.items() if not s.variant}


def test_the_command_writes_the_along_section(tmp_path, capsys):
    out = tmp_path / "lin"
    # (paper is flagged along its trajectories, as expected: exit 0)
    assert main(["--simulator", "lagrange", "--simulator", "paper", "--grid", "3", "--no-recovery", "--along-states",
                 "3", "--no-portability", "--out", str(out), "--quiet"]) == 0
    import json

    data = json.loads((out / "linearisation.json").read_text())
    pairs = {(e["simulator"], e["scenario"]): e for e in data["along"]}
    assert set(pairs) == {(s, sc) for sc in al.scenarios() for s in ("lagrange", "paper")}
    assert all(len(e["points"]) == 3 for e in pairs.values())
    md = (out / "linearisation.md").read_text()
    assert "### Along the trajectories" in md and "flagged (known)" in md
    assert "along" in capsys.readouterr().out
    assert main(["--along-states", "-1", "--out", str(tmp_path / "x")]) == 2
    assert "--along-states: must be a whole number >= 0" in capsys.readouterr().err


def test_mujocos_own_route_along_the_trajectory():
    """mjd_transitionFD chained over the interval's steps along the engine's motion, in minimal coordinates: the
    centred differences meet the plant contract's on the same model (implicitfast) to 1e-3, the forward ones are
    coarser; against the exact RK4 reference both differ by implicitfast's first order on B's angles, which is
    1/n of the interval's n = 4 steps (the equilibrium linearisation's finding for the first-order engines)."""
    from conftest import require

    require("mujoco", why="MuJoCo's own derivative route")
    from unicycle_xval.analysis.routes import mujoco_transition_along

    centred = mujoco_transition_along("mujoco", DEFAULT, count=4, centred=True)
    forward = mujoco_transition_along("mujoco", DEFAULT, count=4, centred=False)
    assert centred["A_rel_err"] < 3e-4 and centred["B_rel_err"] < 1e-3, centred
    # the chain along the motion: taken as stationary over the interval (no step between the transitions) the
    # phi_dot row is 3e-4 off; chained, 1.6e-5 (measured)
    assert centred["A_row_err"][3] < 1e-4, centred["A_row_err"]
    assert forward["A_rel_err"] > 10 * centred["A_rel_err"]
    for r in (centred, forward):
        assert r["B_rel_err_exact"] == pytest.approx(0.25, abs=0.02)
        assert r["contract_s_per_jacobian"] > 0 and r["engine_s_per_jacobian"] > 0


def test_pinocchios_derivatives_of_the_urdf_are_the_models_own(monkeypatch):
    """Pinocchio's RNEA derivatives of the generated URDF, projected on the rolling constraint, meet the analytic
    model's partial derivatives to round-off (1e-8) on Table 1 and on another unicycle; against a model with a 5 %
    heavier frame they do not."""
    from conftest import require

    require("pinocchio", why="Pinocchio's own derivative route")
    from unicycle_xval.analysis import routes

    other = DEFAULT.replace(plant={"mf": 20.0, "rf": 0.4, "If": 0.8})
    for params in (DEFAULT, other):
        assert routes.pinocchio_along(params, count=4)["rel_err"] < 1e-8
    real = routes._analytic_partials
    heavy = DEFAULT.replace(plant={"mf": 1.05 * DEFAULT.plant.mf})
    monkeypatch.setattr(routes, "_analytic_partials", lambda params, x, tau: real(heavy, x, tau))
    assert routes.pinocchio_along(DEFAULT, count=4)["rel_err"] > 1e-3


def test_drakes_autodiff_route_and_its_refusal():
    """Drake's SAP steps taken on AutoDiffXd are the derivative of the very step the plant contract runs: they meet
    its central differences to 1e-5 (A, the difference's own error) and 1e-8 (B, linear in the torque); against the
    exact RK4 reference they differ by SAP's first order, 1/4 on B's angles. The contact variant's plant alone has
    no SceneGraph for its geometry query: Drake's own message is the result."""
    from conftest import require

    require("pydrake", why="Drake's own derivative route")
    from unicycle_xval.analysis.routes import drake_autodiff_along

    ideal = drake_autodiff_along("drake", DEFAULT, count=3)
    assert ideal["A_rel_err"] < 1e-5 and ideal["B_rel_err"] < 1e-8, ideal
    assert ideal["B_rel_err_exact"] == pytest.approx(0.25, abs=0.02)
    refused = drake_autodiff_along("drake-contact", DEFAULT, count=3)
    assert "query input port" in refused["refused"] and "A_rel_err" not in refused


def test_a_difference_is_put_down_to_the_terms_that_make_it():
    """The attribution (a change of scale of each term of M q_ddot + C + G + D = Q, fitted to the difference at
    every state): a 5 % heavier frame on the clamped rig is G[phi] +5 % and M[phi,phi] +3.75 % (mf rf^2 of
    If + mf rf^2), as the parameters say; the flipped damping is D[phi] -200 %; the published model's sin^2 phi
    is no change of scale, and said so."""
    heavy = DEFAULT.replace(plant={"mf": 1.05 * DEFAULT.plant.mf})
    p = DEFAULT.plant
    r = al.along_simulator("mujoco", "fig14-clamped-30deg", DEFAULT, sim_params=heavy, count=6)
    found = {a["term"]: a["relative_change"] for a in r["attribution"]}
    assert set(found) == {"G[phi]", "M[phi,phi]"}
    assert found["G[phi]"] == pytest.approx(0.05, abs=0.005)
    assert found["M[phi,phi]"] == pytest.approx(0.05 * p.mf * p.rf**2 / (p.If + p.mf * p.rf**2), abs=0.005)
    paper = al.along_simulator("paper", "fig14-clamped-30deg", DEFAULT, count=6)["attribution"]
    assert paper[0]["term"] is None and "shape" in paper[0]["why"]


def test_the_flipped_damping_is_put_down_to_d_phi(monkeypatch):
    monkeypatch.setitem(SIMULATORS, "flipped", SimulatorSpec(
        "flipped", f"{__name__}:_FlippedDamping", "flipped", tags=frozenset({"analytic", "consistent"}), order=4))
    found = {a["term"]: a["relative_change"]
             for a in al.along_simulator("flipped", "fig14-clamped-30deg", DEFAULT, count=6)["attribution"]}
    assert list(found) == ["D[phi]"] and found["D[phi]"] == pytest.approx(-2.0, rel=1e-2)  # (linearised: -2.004)


def test_the_scaled_equations_are_the_models_own():
    from unicycle_xval.core.dynamics import AnalyticModel

    model = AnalyticModel(DEFAULT.plant, "lagrange")
    acc = al.scaled_acc(model, {})
    for args in ((0.4, -2.0, 1.5, 7.0, True, False), (0.4, -2.0, 1.5, 7.0, False, False), (-0.3, 0.0, 2.0, 3.0, False, True)):
        assert np.allclose(np.real(acc(*args)), model._acc(*args), rtol=1e-14, atol=1e-14)
