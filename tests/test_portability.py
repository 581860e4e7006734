"""Controllers that travel (unicycle_xval.analysis.portability): the LQR designed from one engine's map, run on the
others. The design and the state-feedback margins checked against hand computations; a deliberately different
plant (half the motor's effect) fails its cells and names the margin; real engines hold."""

from __future__ import annotations

import numpy as np
import pytest

from unicycle_xval.analysis.closedloop import state_feedback_margins
from unicycle_xval.analysis.linear import reference
from unicycle_xval.analysis.lqr import lqr_weights
from unicycle_xval.analysis.portability import MARGIN_TOL, design, portability
from unicycle_xval.core.params import DEFAULT

SPREAD = True


def test_the_design_is_the_riccati_recursions_fixed_point():
    """The gain from scipy's discrete Riccati solver equals the one the backward recursion converges to, run here
    by hand."""
    A, B = reference(DEFAULT, "free-motor")
    Q, R = lqr_weights(DEFAULT)
    Bm = B[:, None]
    P = Q.copy()
    for _ in range(200_000):
        K = np.linalg.solve(R + Bm.T @ P @ Bm, Bm.T @ P @ A)
        P_next = Q + A.T @ P @ (A - Bm @ K)
        if np.max(np.abs(P_next - P)) <= 1e-10 * np.max(np.abs(P)):
            break
        P = P_next
    assert np.allclose(design(A, B, DEFAULT), K.reshape(-1), rtol=1e-6)


def test_the_margins_of_a_scalar_loop_are_the_textbook_ones():
    """x+ = a x + b tau, tau = -k x: stable while |a - g k b| < 1, so the gain may scale from (a - 1)/(k b) to
    (a + 1)/(k b)."""
    a, b, k, h = 1.2, 0.5, 1.0, 1e-3
    m = state_feedback_margins(np.array([[a]]), np.array([b]), np.array([k]), h)
    assert m["gain_margin"] == pytest.approx((a + 1) / (k * b), rel=1e-9)
    assert m["gain_margin_low"] == pytest.approx((a - 1) / (k * b), rel=1e-9)


def test_a_plant_with_half_the_motors_effect_fails_and_the_margin_is_named():
    A, B = reference(DEFAULT, "free-motor")
    result = portability({"lagrange": (A, B), "weak-motor": (A, 0.5 * B)}, DEFAULT, runs=False)
    cells = {(c["design"], c["on"]): c for c in result["cells"]}
    assert cells[("lagrange", "lagrange")]["verdict"] == cells[("weak-motor", "weak-motor")]["verdict"] == "holds"
    bad = cells[("lagrange", "weak-motor")]
    assert bad["verdict"] == "fails" and "gain_margin_low" in bad["why"] and "x2.00" in bad["why"], bad["why"]
    assert cells[("weak-motor", "lagrange")]["verdict"] == "fails"  # its gain is twice too strong there
    almost = portability({"lagrange": (A, B), "close": (A, (1 - MARGIN_TOL / 2) * B)}, DEFAULT, runs=False)
    assert {c["verdict"] for c in almost["cells"]} == {"holds"}  # within the tolerance


def test_real_engines_hold_each_others_designs():
    """MuJoCo's and lagrange's maps give the same design to 1e-4, and each runs the other's gain to the same
    recovery from 30 deg (the overshoot within 1e-3 deg)."""
    from unicycle_xval.analysis.jacobians import _engine_jacobians

    maps = {n: _engine_jacobians(n, DEFAULT, ["free-motor"], refine=False)["jac"]["free-motor"]["h"]
            for n in ("lagrange", "mujoco")}
    result = portability(maps, DEFAULT)
    assert {c["verdict"] for c in result["cells"]} == {"holds"}
    K = {n: np.array(k) for n, k in result["designs"].items()}
    assert np.allclose(K["mujoco"], K["lagrange"], rtol=1e-4)
    overshoots = [c["overshoot_deg"] for c in result["cells"]]
    assert all(c["recovers"] for c in result["cells"]) and max(overshoots) - min(overshoots) < 1e-3


def test_a_cell_with_a_degraded_plant_may_fail_as_expected():
    """An ablation's linearisation (the faceted cylinder's) is expected to differ: its cells' failures are expected,
    any other cell's failure is not (and linearise exits 1 on it)."""
    from unicycle_xval.analysis.linearise import unexpected

    A, B = reference(DEFAULT, "free-motor")
    maps = {"lagrange": (A, B), "weak-motor": (A, 0.5 * B)}
    plain = portability(maps, DEFAULT, runs=False)
    said = portability(maps, DEFAULT, runs=False, degraded={"weak-motor": "an ablation"})
    assert [c["as_expected"] for c in plain["cells"]] == [c["verdict"] == "holds" for c in plain["cells"]]
    assert all(c["as_expected"] for c in said["cells"])
    assert [c["expected_why"] for c in said["cells"] if "weak-motor" in (c["design"], c["on"])] == ["an ablation"] * 3
    assert len(unexpected({"results": {}, "portability": plain})) == 2
    assert unexpected({"results": {}, "portability": said}) == []


def test_a_plant_that_no_design_can_lift_is_not_a_portability_failure():
    """examples/unholdable.toml (an 85 kg frame the motor cannot lift): the design recovers on no engine, its own
    included; that is the plant's limit, said in a note, and the cell still holds."""
    from pathlib import Path

    from unicycle_xval.core.params import load_params

    params = load_params(Path(__file__).resolve().parents[1] / "examples" / "unholdable.toml")
    (cell,) = portability({"lagrange": reference(params, "free-motor")}, params)["cells"]
    assert cell["recovers"] is False and cell["verdict"] == "holds" and "nor on the engine" in cell["note"]


def test_a_map_no_lqr_can_stabilise_is_a_result_not_a_traceback():
    """The fuzzer's case (examples/regressions/fuzz-stuck-hub-lqr.toml): a map whose unstable mode the torque
    cannot reach has no design; its row says so, the other designs are run on it as usual."""
    A, B = reference(DEFAULT, "free-motor")
    result = portability({"lagrange": (A, B), "no-torque": (A, 0.0 * B)}, DEFAULT, runs=False)
    assert result["designs"]["no-torque"] is None and "no LQR design from no-torque" in result["no_design"]["no-torque"]
    cells = {(c["design"], c["on"]): c for c in result["cells"]}
    assert cells[("no-torque", "lagrange")]["verdict"] == "no design" and cells[("no-torque", "lagrange")]["as_expected"]
    assert cells[("lagrange", "no-torque")]["verdict"] == "fails"  # nothing the gain does reaches it: unstable
