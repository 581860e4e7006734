"""The one closed loop: drive any :class:`~unicycle_xval.core.plant.Plant` through a scenario."""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from .controller import make_controller
from .params import Params
from .plant import Plant
from .scenarios import Scenario
from .sensor import Sensor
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


def _failure(plant: Plant, scenario: Scenario, t: float, state: np.ndarray, x: float) -> SimulationFailed:
    """The error for a sample that failed the loop's fast sanity check: non-finite, or beyond a limit."""
    if not (np.all(np.isfinite(state)) and math.isfinite(x)):
        return SimulationFailed(plant.name, scenario.name, t, state, "non-finite state")
    for name, value in (("theta_dot", state[2]), ("phi_dot", state[3]), ("x", x)):
        if abs(value) > SANE_LIMITS[name]:
            return SimulationFailed(plant.name, scenario.name, t, state,
                                    f"|{name}| = {abs(value):.3g} exceeds {SANE_LIMITS[name]:g}")
    return SimulationFailed(plant.name, scenario.name, t, state, "state outside the sane range")


def simulate(plant: Plant, scenario: Scenario, params: Params,
             progress: Callable[[float, float], None] | None = None, *, controller: Any = None,
             stop: Callable[[float], bool] | None = None) -> Trajectory:
    """Run ``scenario`` on ``plant`` under its controller (:mod:`unicycle_xval.core.controller`: by default the discrete
    PD loop of ``params.controller``), or u = 0 open loop.

    Each sample: sense the exact state at t_k, compute u_k and tau_k from the pitch the IMU gives
    (:mod:`unicycle_xval.core.sensor`; by default the exact pitch at t_k), hold tau_k over [t_k, t_{k+1}).
    Raises :class:`SimulationFailed` as soon as the state is non-finite or leaves :data:`SANE_LIMITS`.
    ``progress(t, duration)`` [s], if given, is called at every tenth of the run. ``controller``: an instance to
    run instead of the scenario's (a closed-loop scenario's; e.g. an LQR designed from one engine's Jacobians).
    ``stop(phi)``: end the run at the first sample whose pitch [rad] it is true of (that sample the last kept; e.g.
    a recovery run once the frame has fallen: nothing after it can change the verdict).
    """
    ctrl_params = params.controller
    n = scenario.samples(ctrl_params.rate_hz)
    h = ctrl_params.dt
    if not scenario.control:
        controller = None
    elif controller is None:
        controller = make_controller(scenario.controller, params)
    full_state = bool(getattr(controller, "needs_state", False))
    sensor = Sensor(params, scenario.phi0_rad) if controller is not None and not params.sensor.ideal else None

    # This loop is the harness around every engine step (scripts/bench.py measures it): it records into lists
    # and keeps the state as Python floats, which the controller and the engines' inner loops handle fastest.
    rows: list[list[float]] = []
    xs: list[float] = []
    us: list[float] = []
    taus: list[float] = []
    names = plant.diagnostic_names
    diags: dict[str, list[float]] = {name: [] for name in names}
    lim_thd, lim_phd, lim_x = SANE_LIMITS["theta_dot"], SANE_LIMITS["phi_dot"], SANE_LIMITS["x"]
    isfinite = math.isfinite

    plant.reset(scenario.initial_state, clamped=scenario.clamped, actuation=scenario.actuation)
    tenth = max(1, n // 10) if progress is not None else n + 1
    for k in range(n + 1):
        if k and k % tenth == 0:
            progress(k * h, n * h)
        obs = plant.observe()
        th, ph, thd, phd = values = obs.state.tolist()
        x_k = obs.x
        # Comparisons with NaN are False, so a NaN rate or position fails here too.
        if not (abs(thd) <= lim_thd and abs(phd) <= lim_phd and abs(x_k) <= lim_x and isfinite(th)
                and isfinite(ph)):
            raise _failure(plant, scenario, k * h, obs.state, x_k)
        rows.append(values)
        xs.append(x_k)
        for name in names:
            diags[name].append(obs.diagnostics[name])
        sensed = ph if sensor is None else sensor.read(k, rows)
        if controller is None:
            u_k, tau_k = 0.0, 0.0
        elif full_state:
            measured = (th, sensed, thd, phd)
            if k == 0:
                controller.reset(measured)
            u_k, tau_k = controller.update_state(measured)
        else:
            if k == 0:
                controller.reset(sensed)  # the PD: e_{-1} = e_0 from the sensed pitch, no derivative kick
            u_k, tau_k = controller.update(sensed)
        us.append(u_k)
        taus.append(tau_k)
        if stop is not None and stop(ph):
            break  # this sample is the run's last
        if k < n:
            plant.advance(tau_k)
    return Trajectory(t=np.arange(len(rows)) * h, state=np.array(rows, dtype=float), x=np.array(xs, dtype=float),
                      u=np.array(us, dtype=float), tau=np.array(taus, dtype=float), scenario=scenario.name,
                      simulator=plant.name, diagnostics={k: np.array(v, dtype=float) for k, v in diags.items()})
