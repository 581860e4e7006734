"""The hub's dry friction and cogging as the engines apply them (the paper's Section 7.2; all off by default).

The hub torque ``F`` acts on the frame and is reacted on the wheel, like the motor's: ``Q_hub = (-F, F)`` on
(theta, phi), a torque ``-F`` on the joint ``wheel_hinge`` = theta - phi (:func:`planar.joint_forces`). On the
clamped rig the wheel is held, so the frame feels ``F`` and the hub's rate is ``w = -phi_dot``.

- Dry friction on the hub's rate ``w = theta_dot - phi_dot``: kinetic ``f_k sign(w)`` while slipping; stuck
  while the torque that keeps ``w = 0`` is within the static ``f_s``. The engines whose constraint solvers have a
  velocity-level friction (MuJoCo's ``frictionloss``, PyBullet's velocity motor, Pymunk's ``SimpleMotor``) hold
  one friction limit per step; :class:`StickSlip` gives it: ``f_s`` after a step in which the hub held (its
  friction constraint within its limit) or in which w reached or crossed zero, ``f_k`` after one in which it
  slipped (the constraint at its limit). So a hub that breaks away slips with f_s for one engine step, and one
  that stops holds with f_k for at most one: an error of the order of the step, which the suite's error estimate
  (the same plant at twice the step) sees. Drake, which has no joint dry friction, applies it explicitly.
- Cogging: ``F_cog = cogging_Nm sin(cogging_periods alpha)`` at the hub angle ``alpha = theta - phi``
  (detents at ``alpha = 0 mod 2 pi / n``), an explicit torque set at the start of every engine step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..core.params import PlantParams


@dataclass(frozen=True)
class Hub:
    """The hub's friction and cogging that a plant applies: kinetic ``fk`` and static ``fs`` [N m], cogging
    amplitude ``cogging`` [N m] over ``periods`` per revolution."""

    fk: float = 0.0
    fs: float = 0.0
    cogging: float = 0.0
    periods: float = 0.0

    @classmethod
    def from_params(cls, p: PlantParams) -> "Hub":
        return cls(p.hub_coulomb_Nm, p.hub_static, p.cogging_Nm, p.cogging_periods)

    @property
    def dry(self) -> bool:
        """Any dry friction."""
        return self.fk > 0.0 or self.fs > 0.0

    @property
    def switching(self) -> bool:
        """Static friction above the kinetic: the friction limit changes between the steps (:class:`StickSlip`)."""
        return self.fs > self.fk

    @property
    def on(self) -> bool:
        return self.dry or self.cogging > 0.0

    def cog(self, alpha: float) -> float:
        """The cogging torque on the frame [N m] at hub angle ``alpha`` = theta - phi [rad]."""
        return self.cogging * math.sin(self.periods * alpha) if self.cogging else 0.0


class StickSlip:
    """The friction limit of a hub held by an engine's friction constraint, one engine step at a time: the static
    ``fs`` while the hub is stuck, the kinetic ``fk`` while it slips (see the module docstring)."""

    def __init__(self, hub: Hub) -> None:
        self.hub = hub
        self.stuck = True

    def reset(self, w: float) -> None:
        """A new run from hub rate ``w`` [rad/s]: stuck if at rest."""
        self.stuck = w == 0.0

    @property
    def limit(self) -> float:
        """The friction limit for the next step [N m]."""
        return self.hub.fs if self.stuck else self.hub.fk

    def update(self, w_before: float, w_after: float, held: bool) -> None:
        """After a step from hub rate ``w_before`` to ``w_after`` [rad/s] in which the friction constraint was
        within its limit (``held``) or at it."""
        self.stuck = held or w_after == 0.0 or w_before * w_after < 0.0
