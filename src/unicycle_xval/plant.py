"""The plant contract: what every simulator implements so that one closed loop can drive it.

A simulator is a subclass of :class:`Plant`. Whoever writes a new one implements, in this order:

1. ``__init__(self, params, **options)``: build the model from ``params`` (a :class:`~unicycle_xval.params.Params`)
   and nothing else: no plant numbers baked into code. Reject bad options with ``ValueError`` naming the option.
   The control interval is ``params.controller.dt``; an engine whose step does not divide it raises here.
2. ``reset(state, *, clamped, actuation)``: place the plant at ``state = (theta, phi, theta_dot, phi_dot)`` in the
   suite's coordinates (``phi`` frame pitch from upward vertical, positive anticlockwise and towards +x;
   ``theta`` the wheel's absolute angle, rolling gives ``x = rw theta``). ``clamped`` pins the wheel (Section 7.1
   rig); ``actuation`` is ``"paper"`` (torque on the frame only) or ``"motor"`` (frame +tau, wheel -tau).
3. ``advance(tau)``: integrate one control interval with the motor torque ``tau`` [N m] held constant, applying
   the viscous friction of Table 1 on the absolute rates. Nothing else: the loop senses before and after.
4. ``observe()``: an :class:`Observation` of the state now, the axle position ``x`` [m] and engine diagnostics
   (floats named in ``diagnostic_names``, e.g. ``slip_m`` = x - rw theta for contact rolling).
5. Optional, for the term-by-term diagnosis of a discrepancy: ``terms(state)`` returns the engine's own
   :class:`DynamicsTerms` (M, C, G of ``M q_ddot + C + G + D = Q``) for the free-rolling wheel, projected onto
   ``(theta, phi)``; an engine with no mass-matrix API returns ``None`` and may implement
   ``accelerations(state, tau, actuation=...)`` instead (q_ddot of the free-rolling wheel, friction included).

The loop calls ``reset`` once, then ``observe`` / (controller) / ``advance`` per sample: sense, compute, act, step.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Mapping, NamedTuple

import numpy as np

from .dynamics import Actuation
from .params import Params


class Observation(NamedTuple):
    state: np.ndarray  # (theta, phi, theta_dot, phi_dot)
    x: float  # axle position [m]
    diagnostics: Mapping[str, float]


class DynamicsTerms(NamedTuple):
    M: np.ndarray  # mass matrix, 2x2 [kg m^2]
    C: np.ndarray  # velocity-dependent bias, (2,) [N m]
    G: np.ndarray  # gravity, (2,) [N m]


class Plant(ABC):
    """Base class of every simulator (see the module docstring for the contract)."""

    #: the registry name, set by each subclass
    name: str = ""
    #: keys of ``Observation.diagnostics``, fixed for the simulator
    diagnostic_names: tuple[str, ...] = ()

    def __init__(self, params: Params) -> None:
        self.params = params

    @abstractmethod
    def reset(self, state: np.ndarray, *, clamped: bool, actuation: Actuation) -> None: ...

    @abstractmethod
    def advance(self, tau: float) -> None: ...

    @abstractmethod
    def observe(self) -> Observation: ...

    def terms(self, state: np.ndarray) -> DynamicsTerms | None:
        """The engine's M, C, G at ``state`` in (theta, phi), free-rolling wheel; None if not exposed."""
        return None

    def accelerations(self, state: np.ndarray, tau: float, *, actuation: Actuation) -> np.ndarray | None:
        """The engine's q_ddot at ``state`` under ``tau`` (free-rolling wheel); None if not exposed."""
        return None

    def close(self) -> None:
        """Release engine resources (e.g. a physics server); safe to call twice."""

    def __enter__(self) -> "Plant":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def steps_per_interval(step: float, params: Params, *, option: str) -> int:
    """Engine steps of ``step`` [s] per control interval; a ``ValueError`` naming ``option`` and the control rate
    when ``step`` does not divide the interval into a whole number of steps (contract item 1)."""
    dt = params.controller.dt
    n = dt / step
    if round(n) < 1 or abs(n - round(n)) > 1e-9 * n:
        raise ValueError(f"{option}: {step!r} s does not divide the control interval 1/rate_hz = {dt!r} s "
                         f"(controller.rate_hz = {params.controller.rate_hz!r}) into a whole number of steps")
    return int(round(n))
