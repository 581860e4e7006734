"""Whether the reference does what a scenario intends: the closed loop returns upright, the motor is not
saturated most of the run, the wheel would not need more traction than the tyre has, nor lift off.

The traction and the normal force are those the consistent (lagrange) model needs along the reference trajectory,
from Newton's law for the whole unicycle (the only external forces are gravity and the ground's; the paper's
actuation adds a pure couple): ``N = (mw + mf) g - mf rf (phi_ddot sin(phi) + phi_dot^2 cos(phi))`` and
``F_t = (mw + mf) rw theta_ddot + mf rf (phi_ddot cos(phi) - phi_dot^2 sin(phi))``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.dynamics import AnalyticModel
from ..core.params import Params
from ..core.scenarios import Scenario
from ..core.trajectory import Trajectory

#: The closed loop "returns upright" when |phi| ends within this [rad] (and within 2 % of the start).
UPRIGHT_RAD = math.radians(1.0)
#: "Saturated most of the run": the control signal at its limit for more than this fraction of the run.
SATURATED_FRACTION = 0.5
#: Notes whose kind means the contact simulators should differ from the ideally rolling reference.
CONTACT_KINDS = ("traction", "lift-off")


@dataclass(frozen=True)
class Note:
    scenario: str
    kind: str  # "not-upright", "saturated", "traction", "lift-off"
    text: str
    value: float

    def to_json(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "kind": self.kind, "note": self.text, "value": self.value}


def ground_forces(ref: Trajectory, scenario: Scenario, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """(F_t, N) [N]: the tangential and normal ground force the consistent model needs at each sample."""
    p = params.plant
    model = AnalyticModel(p, "lagrange")
    acc = np.array([model.accelerations(s[:2], s[2:], tau, actuation=scenario.actuation)
                    for s, tau in zip(ref.state, ref.tau)])
    ph, pd = ref.phi, ref.phi_dot
    normal = (p.mw + p.mf) * p.g - p.mf * p.rf * (acc[:, 1] * np.sin(ph) + pd**2 * np.cos(ph))
    tangential = (p.mw + p.mf) * p.rw * acc[:, 0] + p.mf * p.rf * (acc[:, 1] * np.cos(ph) - pd**2 * np.sin(ph))
    return tangential, normal


def reference_notes(ref: Trajectory, scenario: Scenario, params: Params) -> list[Note]:
    """What the reference does that the scenario does not intend (see the module docstring)."""
    notes = []
    c = params.controller
    name = scenario.name
    if scenario.control:
        final = float(ref.phi[-1])
        if abs(final) > max(UPRIGHT_RAD, 0.02 * abs(scenario.phi0_rad)):
            notes.append(Note(name, "not-upright", f"the closed loop does not return upright: phi ends at "
                                                   f"{math.degrees(final):.3g} deg", math.degrees(final)))
        saturated = float(np.count_nonzero(np.abs(ref.u) >= c.u_max)) / len(ref)
        if saturated > SATURATED_FRACTION:
            notes.append(Note(name, "saturated", f"the motor is saturated ({c.u_max:g} V) for {saturated:.0%} of "
                                                 "the run: the controller cannot hold this plant", saturated))
    if not scenario.clamped:
        tangential, normal = ground_forces(ref, scenario, params)
        lifted = normal <= 0.0
        if np.any(lifted):
            k = int(np.argmax(lifted))
            notes.append(Note(name, "lift-off", f"the wheel would lift off: the ground would have to pull it down "
                                                f"from t = {ref.t[k]:.3f} s (normal force {normal[k]:.3g} N)",
                              float(ref.t[k])))
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(normal > 0, np.abs(tangential) / normal, np.inf)
        mu = params.plant.mu_tyre
        need = float(np.max(ratio[normal > 0])) if np.any(normal > 0) else math.inf
        if need > mu:
            k = int(np.argmax(np.where(normal > 0, ratio, -1.0)))
            notes.append(Note(name, "traction", f"the wheel would need a friction coefficient of {need:.3g} (at t = "
                                                f"{ref.t[k]:.3f} s), more than the tyre's mu_tyre = {mu:g}: it "
                                                "would slip", need))
    return notes


def required_traction(ref: Trajectory, scenario: Scenario, params: Params) -> float:
    """The largest |F_t / N| the consistent model needs along ``ref`` (0 on the clamped rig)."""
    if scenario.clamped:
        return 0.0
    tangential, normal = ground_forces(ref, scenario, params)
    ok = normal > 0
    return float(np.max(np.abs(tangential[ok]) / normal[ok])) if np.any(ok) else math.inf
