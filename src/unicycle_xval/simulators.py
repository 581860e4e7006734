"""The simulator registry: public names mapped to the plant that implements each.

Adding a simulator is one entry here; the comparison, the report and the pytest conformance matrix pick it up.
Engines are imported only when asked for, so a missing optional engine fails only the runs that need it.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any, Mapping

from .params import Params
from .plant import Plant


class SimulatorUnavailable(RuntimeError):
    """The simulator is registered but its adapter or its engine package cannot be imported."""


@dataclass(frozen=True)
class SimulatorSpec:
    name: str
    target: str  # "module:Class", relative to the unicycle_xval package
    description: str
    options: Mapping[str, Any] = field(default_factory=dict)

    def load(self) -> type[Plant]:
        module_name, _, cls_name = self.target.partition(":")
        try:
            module = importlib.import_module(module_name, package=__package__)
        except ModuleNotFoundError as exc:
            raise SimulatorUnavailable(f"simulator {self.name!r} is not available yet ({exc})") from None
        return getattr(module, cls_name)


SIMULATORS: dict[str, SimulatorSpec] = {
    s.name: s
    for s in (
        SimulatorSpec("paper", ".engines.analytic:AnalyticPlant",
                      "analytic ODE, Section 3.2 as published", {"kind": "paper"}),
        SimulatorSpec("lagrange", ".engines.analytic:AnalyticPlant",
                      "analytic ODE, consistent kinetic energy (default reference)", {"kind": "lagrange"}),
        SimulatorSpec("mujoco", ".engines.mujoco:MujocoPlant",
                      "models/unicycle.xml, rolling as an ideal kinematic constraint", {"contact": False}),
        SimulatorSpec("mujoco-contact", ".engines.mujoco:MujocoPlant",
                      "models/unicycle.xml rolling on a plane through MuJoCo's soft frictional contact",
                      {"contact": True}),
        SimulatorSpec("pybullet", ".engines.pybullet:PybulletPlant",
                      "models/unicycle.urdf, wheel rolling on a plane by contact (sphere contact geometry)",
                      {"wheel_shape": "sphere"}),
        SimulatorSpec("pybullet-cylinder", ".engines.pybullet:PybulletPlant",
                      "models/unicycle.urdf with a cylinder contact geometry (ablation)",
                      {"wheel_shape": "cylinder"}),
        SimulatorSpec("pymunk", ".engines.pymunk:PymunkPlant",
                      "the plant built in Pymunk 2-D, wheel rolling on a ground segment", {}),
    )
}


def get_simulator(name: str) -> SimulatorSpec:
    try:
        return SIMULATORS[name]
    except KeyError:
        raise KeyError(f"unknown simulator {name!r} (expected one of: {', '.join(SIMULATORS)})") from None


def make_plant(name: str, params: Params, **overrides: Any) -> Plant:
    """Build the simulator ``name`` from ``params``; ``overrides`` replace its registered options."""
    spec = get_simulator(name)
    plant = spec.load()(params, **{**spec.options, **overrides})
    plant.name = name
    return plant
