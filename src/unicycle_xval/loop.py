"""The one closed loop: drive any :class:`~unicycle_xval.plant.Plant` through a scenario."""

from __future__ import annotations

import math

import numpy as np

from .controller import PDController
from .params import Params
from .plant import Plant
from .scenarios import Scenario
from .trajectory import Trajectory

#: Beyond these the run has left any physical meaning (the plant's rates are tens of rad/s at most).
SANE_LIMITS = {"theta_dot": 1e4, "phi_dot": 1e3, "x": 1e3}


class SimulationFailed(RuntimeError):
    """A simulator's state became non-finite or left the sane range; carries where and when."""

    def __init__(self, simulator: str, scenario: str, t: float, state: np.ndarray, reason: str) -> None:
        self.simulator, self.scenario, self.t, self.state, self.reason = simulator, scenario, t, state, reason
        super().__init__(
            f"{simulator} on {scenario}: {reason} at t = {t:.4f} s, state (theta, phi, theta_dot, phi_dot) = "
            f"({', '.join(f'{v:.6g}' for v in state)})"
        )


def _check_sane(plant: Plant, scenario: Scenario, t: float, state: np.ndarray, x: float) -> None:
    th, ph, thd, phd = state
    # Fast path (every sample): comparisons with NaN are False, so a NaN rate or x falls through to the detail.
    if (abs(thd) <= SANE_LIMITS["theta_dot"] and abs(phd) <= SANE_LIMITS["phi_dot"] and abs(x) <= SANE_LIMITS["x"]
            and math.isfinite(th) and math.isfinite(ph)):
        return
    if not (np.all(np.isfinite(state)) and math.isfinite(x)):
        raise SimulationFailed(plant.name, scenario.name, t, state, "non-finite state")
    for name, value in (("theta_dot", thd), ("phi_dot", phd), ("x", x)):
        if abs(value) > SANE_LIMITS[name]:
            raise SimulationFailed(plant.name, scenario.name, t, state,
                                   f"|{name}| = {abs(value):.3g} exceeds {SANE_LIMITS[name]:g}")


def simulate(plant: Plant, scenario: Scenario, params: Params) -> Trajectory:
    """Run ``scenario`` on ``plant`` under the discrete PD loop of ``params.controller`` (or u = 0 open loop).

    Each sample: sense the exact state at t_k, compute u_k and tau_k, hold tau_k over [t_k, t_{k+1}).
    Raises :class:`SimulationFailed` as soon as the state is non-finite or leaves :data:`SANE_LIMITS`.
    """
    ctrl_params = params.controller
    n = scenario.samples(ctrl_params.rate_hz)
    h = ctrl_params.dt
    controller = PDController(ctrl_params) if scenario.control else None
    if controller is not None:
        controller.reset(scenario.phi0_rad)

    t = np.arange(n + 1) * h
    state = np.empty((n + 1, 4))
    x = np.empty(n + 1)
    u = np.zeros(n + 1)
    tau = np.zeros(n + 1)
    diags = {name: np.empty(n + 1) for name in plant.diagnostic_names}

    plant.reset(scenario.initial_state, clamped=scenario.clamped, actuation=scenario.actuation)
    for k in range(n + 1):
        obs = plant.observe()
        _check_sane(plant, scenario, t[k], obs.state, obs.x)
        state[k] = obs.state
        x[k] = obs.x
        for name in diags:
            diags[name][k] = obs.diagnostics[name]
        tau_k = 0.0
        if controller is not None:
            # Python floats, not numpy scalars: the engines' inner loops run several times faster on them.
            u[k], tau_k = controller.update(float(obs.state[1]))
            tau[k] = tau_k
        if k < n:
            plant.advance(tau_k)
    return Trajectory(t=t, state=state, x=x, u=u, tau=tau, scenario=scenario.name, simulator=plant.name,
                      diagnostics=diags)
