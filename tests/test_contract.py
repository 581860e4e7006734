"""The plant contract, checked generically for every registered simulator (dm_control's ``suite_test`` pattern):
a simulator added to the registry, or by a plugin, is held to all of this with no new test.

Engine-specific test files keep only what is specific to their engine.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from unicycle_xval.core.dynamics import AnalyticModel
from unicycle_xval.core.loop import simulate
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.plant import Plant
from unicycle_xval.core.scenarios import SCENARIOS
from unicycle_xval.core.simulators import SIMULATORS, make_plant

ALL = list(SIMULATORS)
#: the simulators whose equations of motion are the consistent ones: they must match lagrange term by term
CONSISTENT = [n for n, s in SIMULATORS.items() if "consistent" in s.tags]
SHORT = dataclasses.replace(SCENARIOS["fig8-closed-loop-motor"], duration_s=0.05)
#: How still a clamped wheel must stay [rad, rad/s, m]: MuJoCo's clamp is a soft equality (time constant 2 engine
#: steps) whose residual reaches ~2e-9 under 10 N m; a clamp that does not hold moves the wheel by ~1e-2.
CLAMP_RESIDUAL = 1e-8


@pytest.fixture(scope="module")
def plants():
    built = {}
    yield lambda name: built.setdefault(name, make_plant(name, DEFAULT))
    for plant in built.values():
        plant.close()


def _states(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-3, 3, n), rng.uniform(-0.6, 0.6, n), rng.uniform(-2, 2, n),
                            rng.uniform(-2, 2, n)])


@pytest.mark.parametrize("simulator", ALL)
def test_a_run_has_the_trajectory_shape_and_is_finite(plants, simulator):
    plant = plants(simulator)
    traj = simulate(plant, SHORT, DEFAULT)
    n = SHORT.samples(DEFAULT.controller.rate_hz) + 1
    assert traj.state.shape == (n, 4) and traj.x.shape == traj.u.shape == traj.tau.shape == (n,)
    assert np.all(np.isfinite(traj.state)) and np.all(np.isfinite(traj.x))
    assert set(traj.diagnostics) == set(plant.diagnostic_names)
    assert all(np.all(np.isfinite(v)) for v in traj.diagnostics.values())
    assert traj.simulator == simulator and traj.scenario == SHORT.name


@pytest.mark.parametrize("simulator", ALL)
def test_reset_then_observe_gives_the_state_back(plants, simulator):
    plant = plants(simulator)
    for state in _states(5, 1):
        plant.reset(state, clamped=False, actuation="paper")
        obs = plant.observe()
        np.testing.assert_allclose(obs.state, state, rtol=0, atol=1e-12)
        assert obs.x == pytest.approx(DEFAULT.plant.rw * state[0], abs=1e-12)
        assert set(obs.diagnostics) == set(plant.diagnostic_names)


@pytest.mark.parametrize("simulator", ALL)
@pytest.mark.parametrize("clamped, actuation", [(False, "paper"), (False, "motor"), (True, "paper")],
                         ids=["free-paper", "free-motor", "clamped"])
def test_a_positive_torque_tilts_the_frame_forwards(plants, simulator, clamped, actuation):
    """The sign convention: upright at rest, +5 N m for one interval gives phi_dot > 0, and the wheel turns the
    way the lagrange model says (backwards, under either actuation)."""
    plant = plants(simulator)
    plant.reset(np.zeros(4), clamped=clamped, actuation=actuation)
    plant.advance(5.0)
    theta, phi, theta_dot, phi_dot = plant.observe().state
    assert phi > 0 and phi_dot > 0
    expected = AnalyticModel(DEFAULT.plant).accelerations(np.zeros(2), np.zeros(2), 5.0, actuation=actuation,
                                                          clamped=clamped)[0]
    if clamped:  # MuJoCo's clamp is a soft equality: its residual rate is ~6e-9 rad/s here
        assert abs(theta) < 1e-9 and abs(theta_dot) < CLAMP_RESIDUAL
    else:
        assert np.sign(theta_dot) == np.sign(expected) != 0


@pytest.mark.parametrize("simulator", ALL)
def test_the_clamped_rig_holds_the_wheel(plants, simulator):
    plant = plants(simulator)
    plant.reset([0.7, 0.4, 2.0, -1.0], clamped=True, actuation="motor")
    for _ in range(20):
        plant.advance(10.0)
    obs = plant.observe()
    assert max(abs(obs.state[0]), abs(obs.state[2]), abs(obs.x)) < CLAMP_RESIDUAL
    assert obs.state[3] != -1.0  # the frame moves


@pytest.mark.parametrize("simulator", ALL)
def test_bad_options_are_value_errors_naming_the_option(simulator):
    with pytest.raises(ValueError, match=r"^bogus: unknown option for the .* simulator \(expected one of: .*timestep"):
        make_plant(simulator, DEFAULT, bogus=1)
    for bad in (-1e-4, 0.0, float("nan"), "1e-4", True):
        with pytest.raises(ValueError, match=r"^timestep: "):
            make_plant(simulator, DEFAULT, timestep=bad)
    with pytest.raises(ValueError, match=r"^timestep: 0.0003 s does not divide the control interval"):
        make_plant(simulator, DEFAULT, timestep=3e-4)
    plant = make_plant(simulator, DEFAULT)
    with pytest.raises(ValueError, match=r"^actuation: unknown 'pedal'"):
        plant.reset(np.zeros(4), clamped=False, actuation="pedal")
    plant.close()
    plant.close()  # safe twice


@pytest.mark.parametrize("simulator", ALL)
def test_runs_are_deterministic(plants, simulator):
    """The same plant reset, and a fresh one, give the same trajectory bit for bit."""
    first = simulate(plants(simulator), SHORT, DEFAULT)
    again = simulate(plants(simulator), SHORT, DEFAULT)
    with make_plant(simulator, DEFAULT) as fresh:
        other = simulate(fresh, SHORT, DEFAULT)
    assert first.equals(again) and first.equals(other)


def _traction(state: np.ndarray, tau: float, actuation: str) -> float:
    """|F_t / N| the ground must supply for the lagrange model to roll at ``state`` under ``tau``."""
    p = DEFAULT.plant
    th_dd, ph_dd = AnalyticModel(p).accelerations(state[:2], state[2:], tau, actuation=actuation)
    ph, pd = state[1], state[3]
    fx = (p.mw + p.mf) * p.rw * th_dd + p.mf * p.rf * (np.cos(ph) * ph_dd - np.sin(ph) * pd**2)
    fz = (p.mw + p.mf) * p.g - p.mf * p.rf * (np.sin(ph) * ph_dd + np.cos(ph) * pd**2)
    return abs(fx / fz)


@pytest.mark.parametrize("simulator", CONSISTENT)
@pytest.mark.parametrize("clamped, actuation", [(False, "paper"), (False, "motor"), (True, "paper")],
                         ids=["free-paper", "free-motor", "clamped"])
def test_one_interval_changes_the_rates_as_lagrange_does(plants, simulator, clamped, actuation):
    """From random states, one control interval under tau changes the rates as the lagrange model does: the sign
    of tau under each actuation, the friction on the absolute rates, tau held for the whole interval (held for one
    engine step only would give a fraction of the change). A first-order 0.1 ms step leaves ~1e-5 rad/s here; a
    wrong sign or a missing friction term is >= 2e-4 rad/s."""
    plant, ref = plants(simulator), plants("lagrange")
    rng = np.random.default_rng(7)
    tested = 0
    for state in _states(60, 3):
        if clamped:
            state[[0, 2]] = 0.0
        tau = float(rng.uniform(-30, 30))
        if not clamped and _traction(state, tau, actuation) > 0.4:
            continue  # a state where a real wheel on a tyre of friction 1 could slide: not the rolling model's
        out = []
        for p in (plant, ref):
            p.reset(state, clamped=clamped, actuation=actuation)
            p.advance(tau)
            out.append(p.observe().state)
        np.testing.assert_allclose(out[0][2:] - state[2:], out[1][2:] - state[2:], rtol=1e-3, atol=2e-5)
        tested += 1
        if tested == 10:
            break
    assert tested == 10


@pytest.mark.parametrize("simulator", CONSISTENT)
def test_the_engines_own_terms_are_lagrange(plants, simulator):
    """Drake's acrobot practice: M, C, G, D and B from the engine's own API at random states equal the lagrange
    model's to round-off; an engine with no mass-matrix API gives its accelerations instead (one tiny step, first
    order in it)."""
    plant, ref = plants(simulator), plants("lagrange")
    for actuation in ("paper", "motor"):
        for state in _states(20, 5):
            terms = plant.terms(state, actuation=actuation)
            if terms is None:
                acc = plant.accelerations(state, 7.0, actuation=actuation)
                assert acc is not None, f"{simulator} exposes neither terms nor accelerations"
                want = ref.accelerations(state, 7.0, actuation=actuation)
                np.testing.assert_allclose(acc, want, rtol=0, atol=2e-3 * np.max(np.abs(want)))
                continue
            want = ref.terms(state, actuation=actuation)
            for name in ("M", "C", "G", "D", "B"):
                got, expected = getattr(terms, name), getattr(want, name)
                assert got is not None, f"{simulator}: no {name}"
                scale = max(1.0, float(np.max(np.abs(expected))))
                np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9 * scale, err_msg=f"{name} at {state}")


@pytest.mark.parametrize("simulator", CONSISTENT)
def test_the_bare_loop_replaying_a_runs_torques_ends_where_the_run_does(plants, simulator):
    """``bare_run`` (scripts/bench.py's floor) does the engine work of the closed loop and nothing else: fed the
    run's own torques from the run's start, it ends in the run's last state, bit for bit (a constant torque would
    time another trajectory: Drake's solver works harder on some than on others)."""
    plant = plants(simulator)
    if type(plant).bare_run is Plant.bare_run:
        pytest.skip(f"{simulator} has no bare_run (optional: only the benchmarks use it)")
    traj = simulate(plant, SHORT, DEFAULT)
    n = len(traj) - 1
    plant.reset(SHORT.initial_state, clamped=False, actuation="motor")
    plant.bare_run(n, traj.tau[:n])
    assert np.array_equal(plant.observe().state, traj.state[-1])
    with pytest.raises(ValueError, match="3 torques for 4 intervals"):
        plant.bare_run(4, [0.0, 0.0, 0.0])
