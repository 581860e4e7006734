"""The discrete PD (backward Euler, filtered derivative, no kick, saturation, ZOH) and the controller interface."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicycle_xval.core.controller import PDController
from unicycle_xval.core.params import DEFAULT, Params


def test_hand_computed_samples():
    # Kp = 800, Td = 0.1, Tf = 0.01, h = 0.001: alpha = Tf/(Tf+h) = 10/11, beta = Kp Td/(Tf+h) = 80/0.011.
    c = PDController(DEFAULT.controller)
    c.reset(0.1)
    u0, tau0 = c.update(0.1)  # e = -0.1, d = 0 (no kick): u = -80 V
    assert u0 == pytest.approx(-80.0, rel=1e-12) and tau0 == pytest.approx(-24.0, rel=1e-12)  # 30 N m / 100 V
    u1, _ = c.update(0.1)  # no change of error: d stays 0
    assert u1 == pytest.approx(-80.0, rel=1e-12)
    u2, _ = c.update(0.09)  # d = beta * 0.01 = 72.7272..., u = -72 + 72.7272... = 0.72727...
    assert u2 == pytest.approx(-72.0 + 0.8 / 0.011, rel=1e-12)
    u3, tau3 = c.update(0.05)  # d = 10/11 * 72.72... + beta * 0.04 = 357.02...; u = -40 + 357.02 -> +100 V
    assert (u3, tau3) == (100.0, 30.0)
    u4, _ = c.update(0.05)  # d decays by alpha: 324.56...; u = -40 + 324.56... -> still saturated
    assert u4 == 100.0
    d4 = (10 / 11) * ((10 / 11) * (0.8 / 0.011) + 3.2 / 0.011)
    u5, _ = c.update(0.3)  # d = alpha d4 + beta (-0.3 + 0.05); u = -240 + d -> saturates low
    assert u5 == max(-100.0, -240.0 + (10 / 11) * d4 + (80 / 0.011) * (-0.25))


def test_first_sample_of_fig8_is_saturated_low():
    c = PDController(DEFAULT.controller)
    phi0 = math.radians(30)
    c.reset(phi0)
    u, tau = c.update(phi0)
    assert u == -100.0 and tau == -30.0  # Kp e0 = -419 V, clipped at the DAC range


def test_no_derivative_kick_from_a_nonzero_start():
    c = PDController(DEFAULT.controller)
    c.reset(0.05)
    u, _ = c.update(0.05)
    assert u == pytest.approx(-DEFAULT.controller.Kp * 0.05, rel=1e-15)


def test_derivative_filter_is_backward_euler_of_the_transfer_function():
    # A unit step in e after a start at rest: the filtered derivative jumps to Kp Td/(Tf+h) and decays by
    # Tf/(Tf+h) per sample (backward-Euler image of Kp Td s/(1 + s Tf)).
    params = Params().replace(controller={"u_max": 1e9}).controller
    c = PDController(params)
    c.reset(0.0)
    c.update(0.0)
    steps = [c.update(-1.0)[0] - params.Kp for _ in range(5)]  # e = +1 from here on
    h = params.dt
    for k, d in enumerate(steps):
        assert d == pytest.approx(params.Kp * params.Td / (params.Tf + h) * (params.Tf / (params.Tf + h)) ** k,
                                  rel=1e-12)


def test_saturation_and_torque_map_follow_the_parameters():
    params = Params().replace(controller={"u_max": 50.0, "tau_full_scale": 10.0}).controller
    c = PDController(params)
    c.reset(1.0)
    assert c.update(1.0) == (-50.0, -10.0)


def test_the_loop_seeds_the_derivative_from_the_sensed_pitch():
    """A plant that settles 0.01 rad off the scenario's phi0 on reset: the first sample still has no kick."""
    import dataclasses

    import numpy as np

    from unicycle_xval.engines.analytic import AnalyticPlant
    from unicycle_xval.core.loop import simulate
    from unicycle_xval.core.scenarios import SCENARIOS

    class Offset(AnalyticPlant):
        def reset(self, state, **kw):
            super().reset(np.asarray(state) + [0.0, 0.01, 0.0, 0.0], **kw)

    sc = dataclasses.replace(SCENARIOS["small-angle-5deg"], duration_s=0.01)
    traj = simulate(Offset(DEFAULT), sc, DEFAULT)
    assert traj.u[0] == -DEFAULT.controller.Kp * (sc.phi0_rad + 0.01)


def test_an_unsaturated_sequence_with_a_live_derivative_by_hand():
    """Every sample's u from the two recursions written out by hand (no saturation, the derivative never zero):
    alpha = Tf/(Tf+h) = 10/11 multiplies a non-zero d_{k-1} at every step, so any error in it shows."""
    c = PDController(DEFAULT.controller)
    phis = [0.01, 0.012, 0.0105, 0.008, 0.0095]
    c.reset(phis[0])
    alpha, beta, kp = 10.0 / 11.0, 80.0 / 0.011, 800.0  # Kp Td / (Tf + h)
    d, e_prev = 0.0, -phis[0]
    for phi in phis:
        e = -phi
        d = alpha * d + beta * (e - e_prev)
        e_prev = e
        u, tau = c.update(phi)
        assert abs(kp * e + d) < 100.0  # inside the DAC range: nothing clipped
        assert u == pytest.approx(kp * e + d, rel=1e-13, abs=1e-12) and tau == pytest.approx(0.3 * u, rel=1e-13)
    assert d != 0.0


# --- the controller interface: the loop runs the PD, the LQR, or a user's own --------------------------------
USER_CONTROLLER = '''
class Bang:
    """Full torque toward upright, from the whole sensed state; records what it was handed."""
    needs_state = True
    seen = []

    def __init__(self, params):  # one per run: what this run handed it
        self.c = params.controller
        Bang.seen = []

    def reset(self, state):
        Bang.seen.append(("reset", tuple(state)))

    def update_state(self, state):
        Bang.seen.append(("update", tuple(state)))
        u = -self.c.u_max if state[1] > 0 else self.c.u_max
        return u, self.c.torque_per_volt * u
'''


def test_a_users_own_controller_is_run_by_the_loop_with_the_sensed_state(tmp_path, monkeypatch):
    import dataclasses

    from unicycle_xval.core.loop import simulate
    from unicycle_xval.core.params import DEFAULT
    from unicycle_xval.core.scenarios import SCENARIOS
    from unicycle_xval.core.simulators import make_plant

    (tmp_path / "my_controllers.py").write_text(USER_CONTROLLER)
    monkeypatch.syspath_prepend(str(tmp_path))
    sc = dataclasses.replace(SCENARIOS["fig14-clamped-30deg"], duration_s=0.01, controller="my_controllers:Bang")
    params = DEFAULT.replace(sensor={"delay_s": 0.002})
    with make_plant("lagrange", params) as plant:
        traj = simulate(plant, sc, params)
    import my_controllers

    seen = my_controllers.Bang.seen
    assert seen[0] == ("reset", (0.0, sc.phi0_rad, 0.0, 0.0)) and len(seen) == 1 + len(traj)
    # The pitch it is handed is the IMU's: 2 ms late, so phi0 for ticks 0 and 1, then the pitch of tick k - 2.
    assert [s[1][1] for s in seen[1:4]] == [sc.phi0_rad, sc.phi0_rad, traj.phi[0]]
    assert seen[5][1][1] == traj.phi[2] and seen[5][1][3] == traj.phi_dot[4]  # tick 4: the rates are of now
    np.testing.assert_array_equal(traj.u, 100.0)  # phi < 0 throughout: full positive torque


def test_an_unknown_controller_names_the_choices():
    from unicycle_xval.core.controller import make_controller
    from unicycle_xval.core.params import DEFAULT

    with pytest.raises(ValueError, match=r"unknown 'nope' \(expected one of: pd, lqr"):
        make_controller("nope", DEFAULT)
    with pytest.raises(ValueError, match="cannot load no_such_module:C"):
        make_controller("no_such_module:C", DEFAULT)


def test_lqr_runs_the_free_motor_scenarios_and_refuses_the_others():
    import dataclasses

    from unicycle_xval.core.controller import unsuitable
    from unicycle_xval.core.loop import simulate
    from unicycle_xval.core.params import DEFAULT
    from unicycle_xval.core.scenarios import SCENARIOS
    from unicycle_xval.core.simulators import make_plant

    assert unsuitable("pd", list(SCENARIOS.values())) == {}  # the PD runs everything (it has no suits())
    bad = unsuitable("lqr", list(SCENARIOS.values()))
    assert list(bad) == ["the LQR gain is designed for the free wheel under motor actuation"]
    (names,) = bad.values()
    assert "fig8-closed-loop-motor" not in names and "fig14-clamped-30deg" in names
    assert "fig7-open-loop" not in names  # open loop: no controller runs
    sc = dataclasses.replace(SCENARIOS["fig8-closed-loop-motor"], controller="lqr", phi0_rad=0.1, duration_s=3.0)
    with make_plant("lagrange", DEFAULT) as plant:
        traj = simulate(plant, sc, DEFAULT)
    assert abs(traj.phi[-1]) < math.radians(0.5)  # LQR brings the frame back upright


def test_a_run_can_stop_at_a_sample_and_keeps_what_ran():
    """``simulate(..., stop=...)``: the run ends at the first sample the predicate is true of, and what it kept is
    the full run's beginning, bit for bit (the recovery criterion stops a run once the frame has fallen)."""
    import math

    import numpy as np

    from unicycle_xval.core.loop import simulate
    from unicycle_xval.core.params import DEFAULT
    from unicycle_xval.core.scenarios import SCENARIOS
    from unicycle_xval.core.simulators import make_plant

    sc = SCENARIOS["fig7-open-loop"]  # the open-loop fall from 30 deg
    with make_plant("lagrange", DEFAULT) as plant:
        full = simulate(plant, sc, DEFAULT)
        cut = simulate(plant, sc, DEFAULT, stop=lambda phi: abs(phi) >= math.radians(60.0))
    k = int(np.argmax(np.abs(full.phi) >= math.radians(60.0)))
    assert 0 < k < len(full) - 1 and len(cut) == k + 1
    assert np.array_equal(cut.state, full.state[: k + 1]) and np.array_equal(cut.t, full.t[: k + 1])
