"""The scenarios of the suite: the paper's Figs. 7, 8, 10, 13 and 14, a motor-actuated Fig. 8 and a small-angle
run (the ideal plant); and the paper's open questions of Section 7.2 (the unpowered hold of Fig. 9, the IMU's
300 Hz and delay, the hub's Coulomb friction and cogging, a tyre at its traction limit), each a variant of the
parameters in use. Names are a public interface."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .dynamics import Actuation, AnalyticModel
from .params import Params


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
    variant: str = ""  # a key of VARIANTS: how this scenario changes the parameters in use ("" = not at all)
    controller: str = "pd"  # a key of controller.CONTROLLERS, or "package.module:Class" (closed loop only)

    def params_for(self, params: Params) -> Params:
        """The parameters this scenario runs with: ``params``, changed as its variant says (derived from them, so
        that the variant means the same on any unicycle)."""
        return VARIANTS[self.variant].apply(params, self) if self.variant else params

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


@dataclass(frozen=True)
class Variant:
    """A change of the parameters in use that a scenario makes, and why."""

    apply: Callable[[Params, "Scenario"], Params]
    doc: str


def hold_threshold(params: Params, phi0: float) -> float:
    """The hub torque that holds the unpowered frame at rest at ``phi0`` on the clamped rig, mf g rf sin(phi0)
    [N m]: gravity's torque about the axle."""
    p = params.plant
    return p.mf * p.g * p.rf * abs(math.sin(phi0))


def start_traction(params: Params, scenario: "Scenario") -> float:
    """|F_t / N| the ideally rolling (lagrange) unicycle needs at t = 0 of ``scenario`` under its first control
    torque: at rest, so N = (mw + mf) g - mf rf phi_ddot sin(phi0), F_t = (mw + mf) rw theta_ddot
    + mf rf phi_ddot cos(phi0)."""
    p, c = params.plant, params.controller
    u = min(max(-c.Kp * scenario.phi0_rad, -c.u_max), c.u_max)
    model = AnalyticModel(p, "lagrange")
    th_dd, ph_dd = model.accelerations(np.array([0.0, scenario.phi0_rad]), np.zeros(2), c.torque_per_volt * u,
                                       actuation=scenario.actuation)
    s, co = math.sin(scenario.phi0_rad), math.cos(scenario.phi0_rad)
    normal = (p.mw + p.mf) * p.g - p.mf * p.rf * ph_dd * s
    return abs((p.mw + p.mf) * p.rw * th_dd + p.mf * p.rf * ph_dd * co) / normal


#: Hub friction of fig14-coulomb-cogging as fractions of the motor's full-scale torque: Coulomb 10 % (3 N m for
#: Table 3), enough to hold Table 1's unpowered frame within 3.9 deg of upright, as the paper's Fig. 9 shows it
#: held; cogging 3 % (0.9 N m), "quite pronounced" by the paper, where hub motors' cogging is 1-5 % of rated torque.
COULOMB_OF_FULL_SCALE = 0.10
COGGING_OF_FULL_SCALE = 0.03


def _plant(**changes: Callable[[Params, "Scenario"], float]) -> Callable[[Params, "Scenario"], Params]:
    return lambda params, sc: params.replace(plant={k: f(params, sc) for k, f in changes.items()})


VARIANTS: dict[str, Variant] = {
    "unpowered-hold": Variant(
        _plant(hub_static_Nm=lambda p, sc: 1.10 * hold_threshold(p, sc.phi0_rad),
               hub_coulomb_Nm=lambda p, sc: 0.80 * hold_threshold(p, sc.phi0_rad)),
        "hub static friction 110 % of the hold threshold mf g rf sin(phi0), kinetic 80 %: the frame must stay"),
    "unpowered-topple": Variant(
        _plant(hub_static_Nm=lambda p, sc: 0.90 * hold_threshold(p, sc.phi0_rad),
               hub_coulomb_Nm=lambda p, sc: 0.80 * hold_threshold(p, sc.phi0_rad)),
        "hub static friction 90 % of the hold threshold mf g rf sin(phi0), kinetic 80 %: the frame must fall"),
    "imu-300hz": Variant(lambda p, sc: p.replace(sensor={"rate_hz": 300.0}),
                         "the IMU samples the pitch at 300 Hz (the 3DM-GX2's rate), the controller runs at its own"),
    "imu-delay": Variant(lambda p, sc: p.replace(sensor={"rate_hz": 300.0, "delay_s": 0.005}),
                         "the IMU at 300 Hz, each sample 5 ms late"),
    "coulomb-cogging": Variant(
        _plant(hub_coulomb_Nm=lambda p, sc: COULOMB_OF_FULL_SCALE * p.controller.tau_full_scale,
               # static at least the new kinetic (a hub of the parameters in use may have less: the fuzzer)
               hub_static_Nm=lambda p, sc: max(p.plant.hub_static, COULOMB_OF_FULL_SCALE * p.controller.tau_full_scale),
               cogging_Nm=lambda p, sc: COGGING_OF_FULL_SCALE * p.controller.tau_full_scale),
        "hub Coulomb friction 10 % and cogging 3 % of the motor's full-scale torque (static friction at least that)"),
    "traction-limit": Variant(_plant(mu_tyre=lambda p, sc: 0.5 * start_traction(p, sc)),
                              "a tyre friction half the traction the saturated start needs: the wheel must slip"),
}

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
        # The paper's open questions (Section 7.2), each a variant of the parameters in use:
        Scenario("fig9-unpowered-hold", "Fig. 9, unpowered", 5 * _DEG, control=False, clamped=True,
                 variant="unpowered-hold"),
        Scenario("fig9-unpowered-topple", "Fig. 9, unpowered", 5 * _DEG, control=False, clamped=True,
                 variant="unpowered-topple"),
        Scenario("fig13-imu-300hz", "Fig. 13, IMU at 300 Hz", -15 * _DEG, control=True, clamped=True,
                 variant="imu-300hz"),
        Scenario("fig14-imu-delay", "Fig. 14, IMU at 300 Hz + 5 ms", -30 * _DEG, control=True, clamped=True,
                 variant="imu-delay"),
        Scenario("fig14-coulomb-cogging", "Fig. 14, hub friction and cogging", -30 * _DEG, control=True,
                 clamped=True, variant="coulomb-cogging"),
        Scenario("fig8-traction-limit", "Fig. 8, motor, low tyre friction", 30 * _DEG, control=True,
                 clamped=False, actuation="motor", variant="traction-limit"),
    )
}


def inapplicable(scenario: Scenario, params: Params) -> str | None:
    """Why ``scenario``'s variant cannot be applied to ``params`` (e.g. a 300 Hz IMU under a 250 Hz controller),
    or None when it can."""
    from .params import ParameterError

    try:
        scenario.params_for(params)
    except ParameterError as exc:
        return str(exc)
    return None


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``; ``KeyError`` with the valid names otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise KeyError(f"unknown scenario {name!r} (expected one of: {', '.join(SCENARIOS)})") from None
