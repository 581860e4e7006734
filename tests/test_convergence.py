"""Refining each engine's step shrinks its error at the engine's order: the residual is integration (or, for
MuJoCo, constraint-softness) error, not a modelling difference."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from unicycle_xval.studies.convergence import study, studied
from unicycle_xval.core.loop import simulate
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.scenarios import SCENARIOS
from unicycle_xval.core.simulators import make_plant


@pytest.fixture(scope="module")
def curves():
    return {name: study(name, params=DEFAULT, duration_s=1.0) for name in studied()}


@pytest.mark.parametrize("simulator", studied())
def test_measured_order_is_the_expected_one(curves, simulator):
    curve = curves[simulator]
    errors = [p.max_abs_phi_err_rad for p in curve.points]
    assert all(a > b for a, b in zip(errors, errors[1:]) if b > 1e-13), errors  # refining always helps
    assert curve.measured_order == pytest.approx(curve.study.order, abs=0.3), (curve.orders, errors)


def test_mujoco_error_is_the_constraint_softness_not_rk4():
    """At a fixed constraint time constant the MuJoCo error does not move with the step (RK4's own share is
    far smaller), and at a fixed step it grows as the time constant squared."""
    sc = dataclasses.replace(SCENARIOS["fig8-closed-loop-motor"], duration_s=1.0)
    ref = simulate(make_plant("lagrange", DEFAULT, timestep=DEFAULT.controller.dt / 64), sc, DEFAULT)

    def err(**options):
        return float(np.max(np.abs(simulate(make_plant("mujoco", DEFAULT, **options), sc, DEFAULT).phi - ref.phi)))

    by_step = [err(timestep=h, constraint_timeconst=2e-3) for h in (1e-3, 5e-4, 2.5e-4)]
    assert max(by_step) / min(by_step) < 1.001
    by_tc = [err(timestep=1.25e-4, constraint_timeconst=tc) for tc in (5e-4, 1e-3, 2e-3)]
    orders = np.log2(np.array(by_tc[1:]) / np.array(by_tc[:-1]))
    np.testing.assert_allclose(orders, 2.0, atol=0.1)


def test_convergence_script_writes_plot(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "scripts" / "convergence.py"
    proc = subprocess.run([sys.executable, str(script), "--simulator", "lagrange", "--simulator", "pymunk",
                           "--duration", "0.3", "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "convergence.png").stat().st_size > 10_000 and (tmp_path / "convergence.json").exists()
