"""The analytic plants ``paper`` and ``lagrange``: the ODEs of :mod:`unicycle_xval.core.dynamics`, integrated exactly
enough to be the reference (classic RK4 on fixed sub-steps of each control interval).

Why not ``scipy.integrate.solve_ivp``: the torque is piecewise constant, so every control interval is its own
initial-value problem, and solve_ivp's set-up per call costs about 100x a fixed RK4 sub-step here. The tests check
this integrator against ``solve_ivp`` (DOP853, rtol 1e-12) on the same piecewise-constant torque.
"""

from __future__ import annotations

import numpy as np

from ..core.dynamics import MODEL_KINDS, Actuation, AnalyticModel, ModelKind, fastest_rate
from ..core.params import Params
from ..core.plant import DynamicsTerms, Observation, Option, Plant, one_of, optional, positive, torques
from ..core.stickslip import HubIntegrator


#: Largest RK4 sub-step times the plant's fastest rate. Table 1's fastest rate is the velocity one, ~61 1/s, and
#: at h omega = 0.03 the measured error is 2e-11 rad; the error grows as (h omega)^4, so 0.1 stays below 1e-8.
OMEGA_H = 0.1


#: Beyond this many sub-steps per control interval (5 us at 1 kHz; Table 1 needs 2) a plant is outside what the
#: reference integrates in reasonable time: its parameters are refused rather than run for hours.
MAX_SUBSTEPS = 200


def auto_substeps(params: Params, kind: ModelKind, smoothing: float | None = None) -> int:
    """Sub-steps per control interval so that h * omega_max <= OMEGA_H (at least 2, at most MAX_SUBSTEPS:
    ValueError beyond, naming the time scale); omega_max is :func:`~unicycle_xval.core.dynamics.fastest_rate`."""
    omega = fastest_rate(params.plant, kind, smoothing)
    n = max(2, int(np.ceil(params.controller.dt * omega / OMEGA_H)))
    if n > MAX_SUBSTEPS:
        raise ValueError(
            f"plant: its fastest time scale, {1 / omega:.2g} s (from If, mf, rf, g and the hub), would need {n} RK4 sub-steps "
            f"per control interval, more than the {MAX_SUBSTEPS} the analytic reference allows"
        )
    return n


def rk4_interval(acc, y, tau, h: float, n: int, motor: bool, clamped: bool):
    """``n`` classic RK4 steps of ``h`` [s] of the state ``y = (theta, phi, theta_dot, phi_dot)`` with the torque
    ``tau`` held: the analytic plants' one-interval map. ``acc(phi, theta_dot, phi_dot, tau, motor, clamped)`` is
    :meth:`AnalyticModel._acc` (or a complex-safe version of it: the map is then differentiated exactly by a
    complex step)."""
    th, ph, thd, phd = y
    hh, h6 = 0.5 * h, h / 6.0  # the same products as written out in each stage: the same bits
    for _ in range(n):
        a1, b1 = acc(ph, thd, phd, tau, motor, clamped)
        a2, b2 = acc(ph + hh * phd, thd + hh * a1, phd + hh * b1, tau, motor, clamped)
        a3, b3 = acc(ph + hh * (phd + hh * b1), thd + hh * a2, phd + hh * b2, tau, motor, clamped)
        a4, b4 = acc(ph + h * (phd + hh * b2), thd + h * a3, phd + h * b3, tau, motor, clamped)
        th += h6 * (thd + 2 * (thd + hh * a1) + 2 * (thd + hh * a2) + (thd + h * a3))
        ph += h6 * (phd + 2 * (phd + hh * b1) + 2 * (phd + hh * b2) + (phd + h * b3))
        thd += h6 * (a1 + 2 * a2 + 2 * a3 + a4)
        phd += h6 * (b1 + 2 * b2 + 2 * b3 + b4)
    return (th, ph, thd, phd)


class AnalyticPlant(Plant):
    """Integrates one :class:`AnalyticModel` with classic RK4 on fixed sub-steps of each control interval.

    Options: ``kind`` (``"paper"`` or ``"lagrange"``); ``timestep`` [s], the RK4 sub-step, which must divide the
    control interval; ``hub_smoothing`` [rad/s]: integrate the hub's dry friction (when the parameters have any)
    by the smooth approximation of that width instead of exact stick-slip (:mod:`unicycle_xval.core.stickslip`). By default it is chosen from the plant's fastest time scale (:func:`auto_substeps`): for
    Table 1 that is two 0.5 ms steps, which keep the angle error near 2e-11 rad over the fastest scenario (the
    fig7 fall), 500 times inside the 1e-8 rad the reference must meet (measured against 64 sub-steps and DOP853).
    """

    engine = "analytic"
    diagnostic_names = ()
    OPTIONS = {
        "kind": Option("lagrange", one_of(*MODEL_KINDS), "which model: the published one or the consistent one"),
        "timestep": Option(None, optional(positive),
                           "RK4 sub-step [s]; default: from the plant's fastest time scale"),
        "hub_smoothing": Option(None, optional(positive),
                                "hub dry friction by its smooth approximation of this width [rad/s]; default: "
                                "exact stick-slip"),
    }

    def _default_timestep(self) -> float:
        return self.params.controller.dt / auto_substeps(self.params, self.options["kind"],
                                                         self.options["hub_smoothing"])

    def _build(self) -> None:
        kind = self.options["kind"]
        self.name = kind
        self.model = AnalyticModel(self.params.plant, kind)
        self._h = self.params.controller.dt / self.substeps
        self._y = (0.0, 0.0, 0.0, 0.0)
        self._motor = False
        self.hub: HubIntegrator | None = None

    def _reset(self, theta: float, phi: float, theta_dot: float, phi_dot: float) -> None:
        self._y = (theta, phi, theta_dot, phi_dot)
        self._motor = self.actuation == "motor"
        if self.params.plant.hub_friction:
            self.hub = HubIntegrator(self.model, clamped=self.clamped, motor=self._motor,
                                     smooth=self.options["hub_smoothing"])
            self.hub.reset(self._y)

    def _advance(self, tau: float) -> None:
        if self.hub is not None:
            self._y = self.hub.advance(self._y, tau, self._h, self.substeps)
            return
        self._y = rk4_interval(self.model._acc, self._y, tau, self._h, self.substeps, self._motor, self.clamped)

    def _observe(self) -> Observation:
        state = np.array(self._y)
        return Observation(state=state, x=self.params.plant.rw * state[0], diagnostics={})

    def terms(self, state: np.ndarray, *, actuation: Actuation = "paper") -> DynamicsTerms:
        m, q, qd = self.model, state[:2], state[2:4]
        return DynamicsTerms(m.mass_matrix(q), m.bias(q, qd), m.gravity(q), m.friction(qd),
                             m.generalized_force(1.0, actuation))

    def accelerations(self, state: np.ndarray, tau: float, *, actuation: Actuation) -> np.ndarray:
        return self.model.accelerations(state[:2], state[2:4], tau, actuation=actuation)

    def bare_run(self, n: int, tau) -> None:
        for t in torques(n, tau):
            self._advance(t)
