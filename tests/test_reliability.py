"""Determinism, numerical faults, and properties over valid parameter sets (hypothesis)."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from unicycle_xval.judge.compare import compare
from unicycle_xval.core.dynamics import AnalyticModel
from unicycle_xval.engines.analytic import AnalyticPlant
from unicycle_xval.core.loop import SimulationFailed, simulate
from unicycle_xval.core.params import DEFAULT, from_mapping
from unicycle_xval.core.scenarios import SCENARIOS
from unicycle_xval.core.simulators import SIMULATORS, make_plant
from unicycle_xval.core.trajectory import Trajectory

SHORT = dataclasses.replace(SCENARIOS["fig8-closed-loop-motor"], duration_s=0.3)


def _run(name: str) -> Trajectory:
    with make_plant(name, DEFAULT) as plant:
        return simulate(plant, SHORT, DEFAULT)


@pytest.fixture(scope="module")
def other_process(tmp_path_factory):
    """Every simulator's run in one other process (one interpreter start and one import of every engine, not
    one per simulator): simulator -> the npz it wrote."""
    folder = tmp_path_factory.mktemp("other-process")
    names = list(SIMULATORS)
    code = ("import sys; sys.path.insert(0, %r); import test_reliability as t\n"
            "for name in %r: t._run(name).write_npz(%r + '/' + name + '.npz')"
            % (str(__import__("pathlib").Path(__file__).parent), names, str(folder)))
    subprocess.run([sys.executable, "-c", code], check=True, timeout=600)
    return {name: folder / f"{name}.npz" for name in names}


@pytest.mark.parametrize("simulator", list(SIMULATORS))
def test_runs_are_bit_identical_in_one_process_and_across_processes(simulator, other_process):
    first, second = _run(simulator), _run(simulator)
    assert first.equals(second)
    assert Trajectory.read_npz(other_process[simulator]).equals(first)


#: what runs before the pair in test_a_pair_computes_the_same_bits_whatever_ran_before_it: the clamped closed loop and
#: the open-loop fall, 1 s each (a solver that keeps state across resets keeps it from these)
BEFORE = tuple(dataclasses.replace(SCENARIOS[n], duration_s=1.0) for n in ("fig14-clamped-30deg", "fig7-open-loop"))
PAIR = dataclasses.replace(SCENARIOS["fig8-closed-loop"], duration_s=1.0)


@pytest.mark.parametrize("simulator", list(SIMULATORS))
def test_a_pair_computes_the_same_bits_whatever_ran_before_it(simulator):
    """A pair's numbers (metrics, bars from the error-estimate run, diagnosis) do not depend on the scenarios that
    ran before it in the process: every plant and twin is built for its run (Drake's contact twin kept state
    across resets, so fig8's bar moved by 1e-4 of itself after fig7)."""
    (alone,) = compare([PAIR], [simulator], params=DEFAULT).results
    after = compare([*BEFORE, PAIR], [simulator], params=DEFAULT).results[-1]
    assert after.scenario == PAIR.name
    assert np.array_equal(after.trajectory.state, alone.trajectory.state)
    assert after.metrics == alone.metrics and after.bars == alone.bars and after.diagnosis == alone.diagnosis


def test_an_absurd_motor_is_stopped_and_reported_with_time_and_state():
    absurd = DEFAULT.replace(controller={"tau_full_scale": 1e7})
    with pytest.raises(SimulationFailed, match=r"lagrange on fig8-closed-loop: \|phi_dot\| = .* exceeds 1000 at t = "):
        with make_plant("lagrange", absurd) as plant:
            simulate(plant, SCENARIOS["fig8-closed-loop"], absurd)


def test_a_diverging_simulator_fails_alone(tmp_path):
    absurd = DEFAULT.replace(controller={"tau_full_scale": 1e7})
    comparison = compare(["fig8-closed-loop"], ["paper", "lagrange"], params=DEFAULT,
                         simulator_params={"paper": absurd})
    paper, lagrange = comparison.results
    assert paper.verdict == "failed" and "exceeds" in paper.diagnosis and "t = " in paper.diagnosis
    assert lagrange.verdict == "agree"


# --- properties over valid parameter sets ---------------------------------------------------------------
@st.composite
def plants(draw):
    rw = draw(st.floats(0.05, 0.6))
    mw = draw(st.floats(0.5, 50.0))
    return {
        "rw": rw, "mw": mw, "rf": draw(st.floats(0.05, 1.5)), "mf": draw(st.floats(0.5, 150.0)),
        "If": draw(st.floats(1e-3, 10.0)), "Iw": draw(st.floats(0.05, 1.0)) * mw * rw**2,
        "mu_phi": draw(st.floats(0.0, 10.0)), "mu_theta": draw(st.floats(0.0, 1.0)),
        "g": draw(st.floats(0.0, 20.0)),
    }


states = st.tuples(st.floats(-10, 10), st.floats(-math.pi, math.pi), st.floats(-20, 20), st.floats(-20, 20))


@settings(max_examples=200, deadline=None)
@given(plant=plants(), state=states, kind=st.sampled_from(["paper", "lagrange"]))
def test_mass_matrix_is_positive_definite(plant, state, kind):
    M = AnalyticModel(from_mapping({"plant": plant}).plant, kind).mass_matrix(np.array(state[:2]))
    assert np.all(np.linalg.eigvalsh(M) > 0)


# derandomize: the same examples on every machine, so CI's run time and verdict do not depend on the draw.
@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(plant=plants(), phi0=st.floats(-3.0, 3.0), kind=st.sampled_from(["paper", "lagrange"]),
       clamped=st.booleans())
def test_energy_is_conserved_with_friction_off(plant, phi0, kind, clamped):
    params = from_mapping({"plant": {**plant, "mu_phi": 0.0, "mu_theta": 0.0}})
    try:
        p = AnalyticPlant(params, kind=kind)
    except ValueError as exc:  # a plant too fast for the reference is refused, with its time scale
        assert "fastest time scale" in str(exc)
        return
    p.reset(np.array([0.0, phi0, 0.0, 0.0]), clamped=clamped, actuation="paper")
    e0 = p.model.energy(p.observe().state)
    for _ in range(500):
        p.advance(0.0)
    scale = params.plant.mf * params.plant.g * params.plant.rf + 1e-9
    assert abs(p.model.energy(p.observe().state) - e0) <= 1e-8 * scale


@settings(max_examples=15, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(plant=plants(), kp=st.floats(0.0, 5000.0), td=st.floats(0.0, 0.5), phi0=st.floats(-1.0, 1.0))
def test_the_pipeline_completes_with_finite_results_or_fails_clearly(plant, kp, td, phi0):
    params = from_mapping({"plant": plant, "controller": {"Kp": kp, "Td": td}})
    scenario = dataclasses.replace(SCENARIOS["fig8-closed-loop"], phi0_rad=phi0, duration_s=0.2)
    try:
        comparison = compare([scenario], ["paper"], params=params)
    except SimulationFailed as exc:  # the reference itself left the sane range: a clear error too
        assert "at t = " in str(exc)
        return
    except ValueError as exc:  # a plant too fast for the reference is refused up front
        assert "fastest time scale" in str(exc)
        return
    (result,) = comparison.results
    # a flagged or failed verdict always says why
    assert result.verdict == "agree" or result.causes, (result.verdict, result.diagnosis)
    if result.verdict == "failed":  # diverged (with where and when), or refused as too fast for the reference
        assert "at t = " in result.diagnosis or "fastest time scale" in result.diagnosis
    else:
        assert all(math.isfinite(v) for v in result.metrics.values())
        assert np.all(np.isfinite(result.trajectory.state))
