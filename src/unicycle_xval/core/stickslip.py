"""The hub's dry friction in the reference: stick-slip integrated exactly, and a smooth approximation of it.

The hub torque on the frame (reacted on the wheel) from dry friction is, on the relative rate
``w = theta_dot - phi_dot`` (``-phi_dot`` on the clamped rig, whose wheel is held):

- slipping, ``w != 0``: ``F = f_k sign(w)``, with ``f_k = hub_coulomb_Nm``;
- stuck, ``w = 0``: ``F = F_s``, the torque that keeps ``w`` at zero, as long as ``|F_s| <= f_s = hub_static``;
  beyond, the hub breaks away and slips in the direction of ``F_s``.

With ``M q_ddot = r + (-F, F)`` (``r`` from :meth:`AnalyticModel.hub_rhs`, cogging included), sticking is
``theta_ddot = phi_ddot``, so ``F_s = ((m22 + m12) r1 - (m11 + m12) r2) / (m11 + m22 + 2 m12)``; on the clamped
rig ``F_s = -r2``. Each mode (slip +, slip -, stuck) is a smooth ODE, integrated by the reference's RK4 on its
fixed sub-steps; a sub-step in which the mode's event function changes sign (``s w`` for slip s, ``f_s - |F_s|``
when stuck) is retaken up to the event, located by Brent's method on the RK4 step length to ~1e-13 of the step,
and the rest of the sub-step is integrated in the new mode. Where the stick torque only grazes the static limit (a
breakaway whose slip would go the wrong way at once), the hub stays stuck for the rest of that sub-step. What the check at the sub-step's end cannot see is an
event function that dips below zero and back within one sub-step (0.5 ms for Table 1): w reversing twice in it.

The smooth approximation, ``F = tanh(w / eps) (f_k + (f_s - f_k) exp(-(w / (20 eps))^2))``, is what a regularised
engine does; it creeps at ``w ~ eps`` where the exact model sticks, and converges to the exact one as ``eps``
tightens (tests/test_stickslip.py measures the rate).
"""

from __future__ import annotations

import math

from .dynamics import AnalyticModel

State = tuple[float, float, float, float]

STUCK = 0

#: Event location on the RK4 step length, as a fraction of the sub-step.
XTOL = 1e-13


class HubIntegrator:
    """Integrates one :class:`AnalyticModel` with the hub's dry friction over control intervals.

    ``mode`` is ``+1``/``-1`` (slipping with that sign of w), ``0`` (stuck) or ``None`` (undecided: at rest after
    a reset, decided at the next interval's start from the torque in force then). ``smooth`` [rad/s], if given,
    integrates the smooth approximation with that ``eps`` instead (no modes, no events).
    """

    def __init__(self, model: AnalyticModel, *, clamped: bool, motor: bool, smooth: float | None = None) -> None:
        p = model.plant
        self.model, self.clamped, self.motor, self.smooth = model, clamped, motor, smooth
        self.fk, self.fs = p.hub_coulomb_Nm, p.hub_static
        self.dry = self.fk > 0.0 or self.fs > 0.0
        self.mode: int | None = None
        self.events = 0  # mode switches so far: the tests count them

    def reset(self, y: State) -> None:
        w = self._w(y)
        self.mode = None if w == 0.0 else (1 if w > 0 else -1)

    # --- the hub's torque ------------------------------------------------------------------------------
    def _w(self, y: State) -> float:
        return -y[3] if self.clamped else y[2] - y[3]

    def stick_torque(self, y: State, tau: float) -> float:
        """F_s: the hub torque on the frame that keeps w at zero at state ``y`` [N m]."""
        r1, r2, m11, m12, m22 = self.model.hub_rhs(*y, tau, self.motor, self.clamped)
        if self.clamped:
            return -r2
        return ((m22 + m12) * r1 - (m11 + m12) * r2) / (m11 + m22 + 2.0 * m12)

    def _acc(self, y: State, tau: float, mode: int) -> tuple[float, float]:
        if self.smooth is not None:
            w, eps = self._w(y), self.smooth
            hub = math.tanh(w / eps) * (self.fk + (self.fs - self.fk) * math.exp(-(w / (20.0 * eps)) ** 2))
        elif mode == STUCK:
            r1, r2, m11, m12, m22 = self.model.hub_rhs(*y, tau, self.motor, self.clamped)
            if self.clamped:
                return 0.0, 0.0
            a = (r1 + r2) / (m11 + 2.0 * m12 + m22)  # frame and wheel turn together
            return a, a
        else:
            hub = self.fk * mode
        return self.model.hub_acc(*y, tau, self.motor, self.clamped, hub)

    def _event(self, y: State, tau: float, mode: int) -> float:
        """Positive while ``mode`` holds, crossing zero where it ends."""
        if mode == STUCK:
            return self.fs - abs(self.stick_torque(y, tau))
        return mode * self._w(y)

    def _settle(self, y: State, tau: float) -> tuple[State, int]:
        """The mode at a state where w = 0 (an event, or rest): stuck if the friction can hold, else slipping
        toward the torque it would take. A stuck state gets w = 0 exactly."""
        f_s = self.stick_torque(y, tau)
        if abs(f_s) <= self.fs:
            th, ph, td, pd = y
            if self.clamped:
                return (th, ph, td, 0.0), STUCK
            # The M-weighted projection onto w = 0 (what a plastic impulse at the hub does); w is ~1e-13 here.
            _, _, m11, m12, m22 = self.model.hub_rhs(*y, tau, self.motor, self.clamped)
            a = ((m11 + m12) * td + (m12 + m22) * pd) / (m11 + 2.0 * m12 + m22)
            return (th, ph, a, a), STUCK
        return y, (1 if f_s > 0 else -1)

    # --- integration -----------------------------------------------------------------------------------
    def _rk4(self, y: State, tau: float, mode: int, h: float) -> State:
        th, ph, thd, phd = y
        acc = self._acc
        a1, b1 = acc(y, tau, mode)
        a2, b2 = acc((th + 0.5 * h * thd, ph + 0.5 * h * phd, thd + 0.5 * h * a1, phd + 0.5 * h * b1), tau, mode)
        a3, b3 = acc((th + 0.5 * h * (thd + 0.5 * h * a1), ph + 0.5 * h * (phd + 0.5 * h * b1), thd + 0.5 * h * a2,
                      phd + 0.5 * h * b2), tau, mode)
        a4, b4 = acc((th + h * (thd + 0.5 * h * a2), ph + h * (phd + 0.5 * h * b2), thd + h * a3, phd + h * b3),
                     tau, mode)
        return (th + h / 6.0 * (thd + 2 * (thd + 0.5 * h * a1) + 2 * (thd + 0.5 * h * a2) + (thd + h * a3)),
                ph + h / 6.0 * (phd + 2 * (phd + 0.5 * h * b1) + 2 * (phd + 0.5 * h * b2) + (phd + h * b3)),
                thd + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4),
                phd + h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4))

    def advance(self, y: State, tau: float, h: float, substeps: int) -> State:
        """``substeps`` RK4 sub-steps of ``h`` [s] under the constant motor torque ``tau`` [N m]."""
        if self.smooth is not None or not self.dry:
            for _ in range(substeps):
                y = self._rk4(y, tau, 1, h)
            return y
        if self.mode is None or self.mode == STUCK:  # the torque changed: can the hub still hold?
            y, self.mode = self._settle(y, tau)
        for _ in range(substeps):
            left = h
            for _ in range(8):
                mode = self.mode
                end = self._rk4(y, tau, mode, left)
                if self._event(end, tau, mode) >= 0.0:
                    y = end
                    break
                from scipy.optimize import brentq  # here: scipy.optimize costs 0.5 s to import, events are rare

                g = lambda s: self._event(self._rk4(y, tau, mode, s * left), tau, mode)  # noqa: E731
                frac = brentq(g, 0.0, 1.0, xtol=XTOL) if g(0.0) > 0.0 else 0.0
                if frac == 0.0 and mode != STUCK:
                    # A slip that goes the wrong way at once: the stick torque only grazed the static limit (at
                    # the limit with equal static and kinetic friction, |F_s| touching it and turning back). The
                    # hub stays stuck for the rest of the sub-step.
                    y, self.mode = self._settle(y, tau)[0], STUCK
                    y = self._rk4(y, tau, STUCK, left)
                    self.events += 1
                    break
                if frac > 0.0:
                    y = self._rk4(y, tau, mode, frac * left)
                left *= 1.0 - frac
                self.events += 1
                y, self.mode = self._settle(y, tau) if mode != STUCK else (y, 1 if self.stick_torque(y, tau) > 0
                                                                            else -1)
                if left <= 0.0:
                    break
            else:
                raise RuntimeError(f"hub friction: more than 8 stick-slip switches in one {h:.3g} s sub-step "
                                   f"at state {y}: the sub-step is too coarse for this friction")
        return y
