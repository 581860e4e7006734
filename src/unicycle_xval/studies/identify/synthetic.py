"""Synthetic logs with a known truth: one simulator runs a scenario on a unicycle whose parameters the caller
keeps hidden, and its run is read as a real rig's sensors would read it.

The run is the scenario's closed loop on the hidden unicycle, its controller fed by the IMU of ``params.sensor``
(rate, delay, noise and quantisation, as in any run of the suite). The log then holds, at every control tick:
the IMU's pitch (the state ``delay`` late, plus white Gaussian noise, rounded to its quantum), the wheel's
encoder angle and the axle position (each with its own noise and quantum, no delay), and the torque applied.
The noise of the log is drawn apart from the controller's (one stream from ``seed``), so the log's errors are
white and independent of the motion: the statistics the intervals of a fit assume.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Mapping

import numpy as np

from ...core import atomic
from ...core.controller import make_controller
from ...core.loop import simulate
from ...core.params import Params
from ...core.scenarios import Scenario
from ...core.sensor import Sensor
from ...core.simulators import make_plant
from .log import Log, hermite, log_csv_text, measure


@dataclasses.dataclass(frozen=True)
class Sensors:
    """How the log's sensors read the motion: noise (standard deviation) and quantum per output [rad, m]."""

    noise: Mapping[str, float] = dataclasses.field(default_factory=lambda: {"phi": 1e-3, "theta": 1e-3})
    quantum: Mapping[str, float] = dataclasses.field(default_factory=lambda: {"phi": 1e-4, "theta": 2 * np.pi / 4096})
    seed: int = 0


class Excited:
    """The scenario's controller with a pseudo-random binary excitation added to its torque, as an
    identification experiment injects one while the loop balances: +-``amplitude`` [N m], switching sign at
    random multiples of ``hold`` ticks (each switch with probability 1/2), from ``seed``."""

    def __init__(self, inner, amplitude: float, seed: int, hold: int = 20) -> None:
        self.inner, self.amplitude, self.hold = inner, amplitude, hold
        self.rng = np.random.default_rng(seed)
        self.sign, self.k = 1.0, 0

    def reset(self, measurement) -> None:
        self.inner.reset(measurement)
        self.k = 0

    def update(self, phi: float) -> tuple[float, float]:
        u, tau = self.inner.update(phi)
        if self.k % self.hold == 0 and self.rng.random() < 0.5:
            self.sign = -self.sign
        self.k += 1
        extra = self.sign * self.amplitude
        return u + extra / self.inner.params.torque_per_volt, tau + extra


def synthetic_log(simulator: str, truth: Params, scenario: Scenario, sensors: Sensors = Sensors(), *,
                  input_name: str = "tau", excite_Nm: float = 0.0, imu: bool = False,
                  path: str = "synthetic") -> Log:
    """The log of ``scenario`` run by ``simulator`` on the unicycle ``truth`` (see the module docstring), with
    a binary excitation of ``excite_Nm`` on the torque (:class:`Excited`; 0: none); the outputs are those
    ``sensors`` names (``phi`` always). ``imu``: the pitch column is what the controller read at each tick
    (:class:`~unicycle_xval.core.sensor.Sensor` of ``truth.sensor``: its rate, delay, noise and quantum, each
    sample held until the next), as a rig's log of its controller's input is, instead of ``sensors``' pitch."""
    controller = None
    if excite_Nm > 0:
        controller = Excited(make_controller(scenario.controller, truth), excite_Nm, seed=sensors.seed + 1)
    with make_plant(simulator, truth) as plant:
        traj = simulate(plant, scenario, truth, controller=controller)
    rng = np.random.default_rng(sensors.seed)
    delay = truth.sensor.delay_s
    true = {"phi": hermite(traj.t, traj.phi, traj.phi_dot, traj.t - delay), "theta": traj.theta, "x": traj.x}
    names = ["phi"] + [c for c in ("theta", "x") if c in sensors.noise or c in sensors.quantum]
    outputs = {c: measure(true[c], noise=sensors.noise.get(c, 0.0), quantum=sensors.quantum.get(c, 0.0), rng=rng)
               for c in names}
    if imu:
        reader, rows = Sensor(truth, scenario.phi0_rad), traj.state.tolist()
        outputs["phi"] = np.array([reader.read(k, rows) for k in range(len(rows))])
    inp = traj.tau if input_name == "tau" else traj.u if input_name == "u" else None
    return Log(path=path, t=traj.t.copy(), outputs=outputs, input_name=input_name if inp is not None else None,
               input=None if inp is None else inp.copy())


def write_log(log: Log, path: str | Path) -> None:
    """Write ``log`` as a CSV the reader takes (units in the header)."""
    atomic.write_text(path, log_csv_text(log.t, log.outputs, log.input_name, log.input))
