"""The seven scenarios of the suite: the paper's Figs. 7, 8, 10, 13 and 14, a motor-actuated Fig. 8 and a small-angle
run. Names are a public interface."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .dynamics import Actuation


@dataclass(frozen=True)
class Scenario:
    """One run: initial pitch, wheel free or clamped, controller on or off, actuation semantics."""

    name: str
    figure: str  # the paper's figure this reproduces, or "" when it has none
    phi0_rad: float
    control: bool
    clamped: bool
    actuation: Actuation = "paper"  # irrelevant when control is off (tau = 0)
    duration_s: float = 5.0

    @property
    def initial_state(self) -> np.ndarray:
        """(theta, phi, theta_dot, phi_dot) at t = 0: at rest, theta = 0."""
        return np.array([0.0, self.phi0_rad, 0.0, 0.0])

    @property
    def title(self) -> str:
        return f"{self.name} ({self.figure})" if self.figure else self.name

    def samples(self, rate_hz: float) -> int:
        """N such that the run has samples t_k = k/rate_hz, k = 0..N."""
        n = self.duration_s * rate_hz
        if abs(n - round(n)) > 1e-9 * max(1.0, n):
            raise ValueError(
                f"scenario {self.name}: duration {self.duration_s} s is not a whole number of control "
                f"intervals at {rate_hz} Hz"
            )
        return int(round(n))


_DEG = math.pi / 180.0

SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario("fig7-open-loop", "Fig. 7", 30 * _DEG, control=False, clamped=False),
        Scenario("fig8-closed-loop", "Fig. 8", 30 * _DEG, control=True, clamped=False, actuation="paper"),
        Scenario("fig8-closed-loop-motor", "Fig. 8, motor actuation", 30 * _DEG, control=True, clamped=False,
                 actuation="motor"),
        Scenario("fig10-open-loop-clamped", "Fig. 10", 30 * _DEG, control=False, clamped=True),
        Scenario("fig13-clamped-15deg", "Fig. 13", -15 * _DEG, control=True, clamped=True),
        Scenario("fig14-clamped-30deg", "Fig. 14", -30 * _DEG, control=True, clamped=True),
        Scenario("small-angle-5deg", "", 5 * _DEG, control=True, clamped=False),
    )
}


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``; ``KeyError`` with the valid names otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise KeyError(f"unknown scenario {name!r} (expected one of: {', '.join(SCENARIOS)})") from None
