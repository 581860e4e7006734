"""MuJoCo in motion: the contact inside its friction cone, other parameters, energy conservation, and the
comparison CLI. The errors against ``lagrange`` on every scenario (and the slip, penetration and constraint
residual) are held to the measured figures (models/README.md, from measured.toml) by tests/test_conformance.py.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from unicycle_xval.core.dynamics import AnalyticModel
from unicycle_xval.engines.mujoco import MujocoPlant
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.scenarios import SCENARIOS, get_scenario

REPO = Path(__file__).resolve().parents[1]
DEG = math.pi / 180.0


#: the scenarios of the ideal plant (the others vary the parameters: hub friction, IMU, a slipping tyre). The
#: errors against lagrange on every scenario are held to the measured figures by tests/test_conformance.py.
IDEAL = [n for n, s in SCENARIOS.items() if not s.variant]


@pytest.mark.parametrize("scenario", IDEAL)
def test_mujoco_contact_stays_inside_the_friction_cone(run, scenario):
    """Table 1 needs at most half the tyre's mu = 1 (fig8-closed-loop-motor, 0.47): the contact never slides."""
    diags = run("mujoco-contact", scenario).diagnostics
    assert np.max(diags["traction_ratio"]) < 1.0


def test_mujoco_is_the_rigid_body_not_the_paper(run):
    """The engine simulates the real bodies: it sides with lagrange and is ~57 deg from paper in the fall."""
    tr, paper = run("mujoco", "fig7-open-loop"), run("paper", "fig7-open-loop")
    assert np.max(np.abs(tr.phi - paper.phi)) > 10 * DEG


def test_open_loop_frame_falls_through_the_floor(run):
    """Frame-ground collision is off: in the contact scene the frame swings down and settles at phi = 180 deg."""
    tr = run("mujoco-contact", "fig7-open-loop")
    assert abs(tr.phi[-1] - math.pi) < 5 * DEG and np.max(np.abs(tr.phi)) > math.pi


@pytest.mark.parametrize("scenario", ["fig8-closed-loop-motor", "fig14-clamped-30deg"])
def test_nondefault_parameters_run_through(run, scenario):
    """A changed plant and control rate (2 ms) reach the engine: mujoco still agrees with lagrange."""
    params = DEFAULT.replace(plant={"rw": 0.25, "rf": 0.42, "mw": 9.0, "mf": 27.0, "If": 0.8, "Iw": 0.21,
                                    "mu_phi": 2.2, "mu_theta": 0.31, "g": 9.7},
                             controller={"rate_hz": 500.0, "tau_full_scale": 45.0})
    from unicycle_xval.judge.compare import compare

    (r,) = compare([scenario], ["mujoco"], params=params).results  # the bar derived in the run
    assert r.verdict == "agree", r.diagnosis
    # and the parameters matter: the default-parameter run is far away
    assert np.max(np.abs(run("mujoco", scenario, params).phi[:1001]
                         - run("mujoco", scenario).phi[::2][:1001])) > 0.1 * DEG


def test_energy_is_conserved_without_friction_and_control():
    """Friction and control off, free wheel, released at 30 deg: MuJoCo's energy drifts < 1e-6 J over 5 s
    (measured ~4e-8 J) while ~82 J swing between potential and kinetic; it equals the analytic energy."""
    params = DEFAULT.replace(plant={"mu_phi": 0.0, "mu_theta": 0.0})
    plant = MujocoPlant(params, contact=False)
    scenario = get_scenario("fig7-open-loop")
    plant.reset(scenario.initial_state, clamped=False, actuation="paper")
    lagrange = AnalyticModel(params.plant, "lagrange")
    energy, analytic, kinetic = [], [], []
    for _ in range(scenario.samples(params.controller.rate_hz) + 1):
        d = plant.data
        energy.append(d.energy[0] + d.energy[1])
        kinetic.append(d.energy[1])
        analytic.append(lagrange.energy(plant.observe().state))
        plant.advance(0.0)
    energy, analytic = np.array(energy), np.array(analytic)
    assert max(kinetic) > 50.0  # the frame really swings (through the floor, to hanging and back)
    drift = np.max(np.abs(energy - energy[0]))
    assert drift < 1e-6, f"energy drift {drift:.3g} J"
    # MuJoCo's potential counts the wheel and the axle height: a constant offset from the analytic one
    np.testing.assert_allclose(energy - analytic, energy[0] - analytic[0], atol=1e-6)


def test_friction_dissipates_at_the_table1_rate():
    """With friction on and no control the energy falls at exactly mu_theta theta_dot^2 + mu_phi phi_dot^2."""
    plant = MujocoPlant(DEFAULT, contact=False)
    plant.reset(np.array([0.0, 30 * DEG, 0.0, 0.0]), clamped=False, actuation="paper")
    p, h = DEFAULT.plant, DEFAULT.controller.dt
    energy, power = [], []
    for _ in range(1001):
        d = plant.data
        energy.append(d.energy[0] + d.energy[1])
        _, _, thd, phd = plant.observe().state
        power.append(p.mu_theta * thd**2 + p.mu_phi * phd**2)
        plant.advance(0.0)
    energy, power = np.array(energy), np.array(power)
    dissipated = np.concatenate([[0.0], np.cumsum(0.5 * h * (power[1:] + power[:-1]))])  # trapezoid
    assert dissipated[-1] > 10.0
    np.testing.assert_allclose(energy[0] - energy, dissipated, atol=1e-3 * dissipated[-1])


# --- the comparison CLI (scripts/compare.py) ----------------------------------------------
def _compare(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO / "scripts" / "compare.py"), "--quiet", "--jobs", "1", *args],
                          capture_output=True, text=True, timeout=600, cwd=REPO)


def test_compare_cli_params_file_reaches_the_mujoco_model(tmp_path):
    """With a --params file both MuJoCo models are rebuilt from it: they still agree with lagrange run under the
    same file (a model left at Table 1 would be far off: frame mass and radius differ)."""
    params = tmp_path / "heavy.toml"
    params.write_text("[plant]\nmf = 25.0\nrw = 0.25\nIw = 0.2\nrf = 0.35\n[controller]\nKp = 1000.0\n")
    out = tmp_path / "report"
    proc = _compare("--simulator", "mujoco", "--simulator", "mujoco-contact", "--scenario",
                    "fig8-closed-loop-motor", "--params", str(params), "--duration", "1", "--out", str(out))
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["params"]["plant"]["mf"] == 25.0
    assert {r["simulator"]: r["verdict"] for r in summary["results"]} == {"mujoco": "agree",
                                                                           "mujoco-contact": "agree"}
