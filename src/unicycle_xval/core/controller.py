"""The controllers the one closed loop can run: the paper's discrete PD (the default), an LQR from the
linearisation, or a user's own, behind one small interface (:class:`Controller`, :func:`make_controller`).

The PD controller: filtered derivative, saturation and volts-to-torque map.

Backward-Euler discretisation of ``Kp (1 + s Td / (1 + s Tf))`` at ``h = 1/rate_hz``. At sample ``k``::

    e_k = -phi_k
    d_k = Tf/(Tf+h) d_{k-1} + Kp Td/(Tf+h) (e_k - e_{k-1}),   d_{-1} = 0, e_{-1} = e_0 (no derivative kick)
    u_k = clip(Kp e_k + d_k, -u_max, u_max)                   [V]
    tau_k = (tau_full_scale / u_max) u_k                       [N m], held on [t_k, t_{k+1})
"""

from __future__ import annotations

import importlib
from typing import Any, Callable, Protocol, Sequence

from .params import ControllerParams, Params


class PDController:
    """Stateful PD loop; call :meth:`reset` with the initial pitch, then :meth:`update` once per sample."""

    def __init__(self, params: ControllerParams) -> None:
        self.params = params
        h = params.dt
        self._alpha = params.Tf / (params.Tf + h)
        self._beta = params.Kp * params.Td / (params.Tf + h)
        self.reset(0.0)

    def reset(self, phi0: float) -> None:
        """Start a run at pitch ``phi0`` [rad]: e_{-1} = e_0 so the first derivative term is zero."""
        self._e_prev = -phi0
        self._d = 0.0

    def update(self, phi: float) -> tuple[float, float]:
        """One sample: the pitch ``phi`` [rad] in, ``(u [V], tau [N m])`` out."""
        p = self.params
        e = -phi
        self._d = self._alpha * self._d + self._beta * (e - self._e_prev)
        self._e_prev = e
        u = min(max(p.Kp * e + self._d, -p.u_max), p.u_max)
        return u, p.torque_per_volt * u


class Controller(Protocol):
    """What the loop asks of a controller, once per control tick.

    By default it is handed the sensed pitch [rad]: ``reset(phi0)`` at k = 0, then ``update(phi) -> (u [V],
    tau [N m])``. A controller with ``needs_state = True`` is handed the whole sensed state instead,
    ``(theta, phi, theta_dot, phi_dot)`` (with the IMU's pitch), through ``reset(state)`` and
    ``update_state(state)``. It may define ``suits(scenario) -> str | None``: why it cannot run a scenario (None
    when it can), so that a mismatch is refused before anything runs.
    """

    def reset(self, measurement: Any) -> None: ...

    def update(self, phi: float) -> tuple[float, float]: ...


#: The controllers a scenario (or ``--controller``) can name: "module:attribute" of a callable ``f(params)``.
CONTROLLERS: dict[str, str] = {
    "pd": "unicycle_xval.core.controller:pd",
    "lqr": "unicycle_xval.analysis.lqr:LQRController",
}


def pd(params: Params) -> PDController:
    """The paper's Table 3 PD loop."""
    return PDController(params.controller)


def controller_factory(name: str) -> Callable[[Params], Any]:
    """The factory of ``name``: a key of :data:`CONTROLLERS`, or a user's own "package.module:Class" (called with
    the run's :class:`~unicycle_xval.core.params.Params`). ValueError naming the choices otherwise."""
    target = CONTROLLERS.get(name, name)
    module, sep, attr = target.partition(":")
    if not sep or not module or not attr:
        raise ValueError(f"controller: unknown {name!r} (expected one of: {', '.join(CONTROLLERS)}, or "
                         "package.module:Class)")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"controller {name!r}: cannot load {target}: {exc}") from None


def make_controller(name: str, params: Params) -> Any:
    """A new controller ``name`` built for ``params``."""
    return controller_factory(name)(params)


def unsuitable(name: str, scenarios: Sequence[Any]) -> dict[str, list[str]]:
    """The closed-loop scenarios the controller ``name`` says it cannot run, by the reason it gives."""
    suits = getattr(controller_factory(name), "suits", None)
    out: dict[str, list[str]] = {}
    for s in scenarios:
        why = suits(s) if suits is not None and s.control else None
        if why is not None:
            out.setdefault(why, []).append(s.name)
    return out
