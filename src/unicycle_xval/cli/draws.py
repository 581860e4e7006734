"""What the fuzzer draws (``unicycle-xval fuzz``): physically valid unicycles, controllers, sensors and scenarios,
as Hypothesis strategies, and the one command per draw a user would run besides ``compare``.

Every length, mass, inertia, damping and friction is Table 1's times ``10**e`` with ``e`` in [-1, 1] (two decades
around it), except the wheel radius, which runs from 3 cm to half a metre. The inertias follow the bodies' shapes:
the wheel's ``Iw = k mw rw^2`` with ``k`` from 1/4 (mass near the hub) to 1 (a thin ring, the most any wheel can
have), the frame's ``If = c mf rf^2`` with ``c`` from 1/9 to 1 (Table 1's 1/3 is a uniform rod of length 2 rf
about its middle). Every draw shrinks towards Table 1 and the first scenario, so that a failure Hypothesis shrinks
reads as "Table 1, except ...".

A :class:`Draw` is plain data (its parameter file as TOML, its scenario and duration, its extra command), so it
is written as a regression case (``examples/regressions/*.toml``: the parameter tables and a ``[fuzz]`` table)
and read back by :func:`read_case`.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ..core.params import DEFAULT, Params, from_mapping
from ..core.scenarios import SCENARIOS
from ..core.simulators import SIMULATORS

#: The commands a draw runs besides ``compare`` (one per draw, drawn): see :mod:`unicycle_xval.cli.fuzzcheck`.
EXTRAS = ("model-card", "linearise", "sweep", "paper-figures", "gym", "dm", "identify")
#: The run lengths a draw picks from [s]; None: the scenario's own (5 s), which brings in the claims' own runs.
DURATIONS = (0.2, 0.5, 1.0, None)
#: Control rates [Hz] (each divides every duration above into whole intervals).
RATES = (1000.0, 500.0, 2000.0, 250.0)


@dataclass(frozen=True)
class Draw:
    """One fuzz case: the parameter overrides over Table 1 / Table 3, a scenario, its length, an extra command,
    and which pair is also run alone (``alone``) and whether ``--jobs 2`` is checked against ``--jobs 1``."""

    plant: dict[str, float] = field(default_factory=dict)
    controller: dict[str, float] = field(default_factory=dict)
    sensor: dict[str, float] = field(default_factory=dict)
    scenario: str = "fig7-open-loop"
    duration_s: float | None = 0.2
    extra: str = EXTRAS[0]
    alone: str = "mujoco"
    check_jobs: bool = False
    simulators: tuple[str, ...] = ()  # () every available one (what the fuzzer draws); a regression case may narrow

    def params(self) -> Params:
        """The parameters (raises :class:`~unicycle_xval.core.params.ParameterError` when invalid)."""
        return from_mapping({"plant": self.plant, "controller": self.controller, "sensor": self.sensor})

    def params_toml(self) -> str:
        lines: list[str] = []
        for section in ("plant", "controller", "sensor"):
            values = getattr(self, section)
            if values:
                lines += [f"[{section}]", *(f"{k} = {_toml(v)}" for k, v in values.items()), ""]
        return "\n".join(lines)

    def case_toml(self, comment: str = "") -> str:
        """The draw as a regression case: the parameter tables and ``[fuzz]`` (scenario, duration, extra, ...)."""
        head = "".join(f"# {line}\n" for line in comment.splitlines())
        fuzz = {"scenario": self.scenario, "duration_s": "full" if self.duration_s is None else self.duration_s,
                "extra": self.extra, "alone": self.alone, "check_jobs": self.check_jobs}
        if self.simulators:
            fuzz["simulators"] = list(self.simulators)
        body = "[fuzz]\n" + "".join(f"{k} = {_toml(v)}\n" for k, v in fuzz.items()) + "\n"
        return head + body + self.params_toml()

    def summary(self) -> str:
        """One line: what differs from Table 1 / Table 3, the scenario and the extra command."""
        changed = [f"{'sensor.' if section == 'sensor' else ''}{k}={_short(v)}"
                   for section in ("plant", "controller", "sensor") for k, v in getattr(self, section).items()]
        length = "full" if self.duration_s is None else f"{self.duration_s:g} s"
        return f"{self.scenario} ({length}) + {self.extra}: {' '.join(changed) or 'Table 1'}"

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def _toml(value: Any) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(map(_toml, value)) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(float(value)) if isinstance(value, float) else repr(value)


def _short(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def read_case(path: str | Path) -> Draw:
    """A regression case written by :meth:`Draw.case_toml` (a file without ``[fuzz]`` is a parameter file: it
    runs the first scenario for 0.2 s)."""
    data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    fuzz = data.pop("fuzz", {})
    if fuzz.get("duration_s") == "full":  # the scenario's own length (TOML has no None)
        fuzz["duration_s"] = None
    fuzz["simulators"] = tuple(fuzz.get("simulators", ()))
    return Draw(plant=data.get("plant", {}), controller=data.get("controller", {}), sensor=data.get("sensor", {}),
                **fuzz)


def _round(x: float) -> float:
    """Four significant digits: a parameter file a person can read."""
    return float(f"{x:.4g}")


def strategy():
    """The Hypothesis strategy of :class:`Draw` (Hypothesis is imported here: only the fuzzer needs it)."""
    from hypothesis import strategies as st

    decade = st.floats(-1.0, 1.0, allow_nan=False)  # shrinks to 0: Table 1's value
    p, c = DEFAULT.plant, DEFAULT.controller

    @st.composite
    def draws(draw) -> Draw:
        plant: dict[str, float] = {}
        # the wheel: 3 cm to 0.5 m, Iw = k mw rw^2 (k = 1/2 a uniform disk, 1 a thin ring)
        e_rw = draw(st.floats(math.log10(0.03 / p.rw), math.log10(0.5 / p.rw)))
        rw, mw = p.rw * 10 ** e_rw, p.mw * 10 ** draw(decade)
        k = (p.Iw / (p.mw * p.rw**2)) * 2 ** draw(decade)  # Table 1's 0.50 (a uniform disk) times 1/2 .. 2
        rf, mf = p.rf * 10 ** draw(decade), p.mf * 10 ** draw(decade)
        cf = (p.If / (p.mf * p.rf**2)) * 3 ** draw(decade)  # 1/9 .. 1
        for key, value in (("rw", rw), ("mw", mw), ("Iw", min(k, 1.0) * mw * rw**2), ("rf", rf), ("mf", mf),
                           ("If", cf * mf * rf**2)):
            plant[key] = _round(value)
        plant["Iw"] = min(plant["Iw"], float(f"{plant['mw'] * plant['rw'] ** 2:.4g}") * (1 - 1e-3))  # <= a ring
        for key in ("mu_phi", "mu_theta"):
            plant[key] = 0.0 if draw(st.booleans()) else _round(getattr(p, key) * 10 ** draw(decade))
        plant["mu_tyre"] = _round(p.mu_tyre * 10 ** (0.5 * draw(decade)))
        if draw(st.booleans()):  # the hub's dry friction and cogging, a fraction of gravity's torque mf g rf
            gravity = plant["mf"] * p.g * plant["rf"]
            coulomb = _round(gravity * 0.1 * 10 ** draw(decade))
            plant["hub_coulomb_Nm"] = coulomb
            plant["hub_static_Nm"] = _round(coulomb * (1 + draw(st.floats(0.0, 1.0))))
            plant["cogging_Nm"] = _round(gravity * 0.01 * 10 ** draw(decade))
        plant = {k: v for k, v in plant.items() if v != getattr(p, k)}
        controller = {
            "Kp": _round(c.Kp * 10 ** draw(decade)), "Td": _round(c.Td * 10 ** draw(decade)),
            "u_max": _round(c.u_max * 10 ** draw(decade)),
            "tau_full_scale": _round(c.tau_full_scale * 10 ** draw(decade)),
            "rate_hz": draw(st.sampled_from(RATES)),
        }
        controller["Tf"] = _round(controller["Td"] / (10 * 10 ** (0.5 * draw(decade))))  # Td/N, N 3..30
        controller = {k: v for k, v in controller.items() if v != getattr(c, k)}
        sensor: dict[str, float] = {}
        if draw(st.booleans()):  # a real IMU: its rate, delay, noise and quantisation
            rate = controller.get("rate_hz", c.rate_hz)
            sensor["rate_hz"] = draw(st.sampled_from([r for r in (300.0, 100.0, 250.0) if r <= rate]))
            sensor["delay_s"] = round(draw(st.floats(0.0, 0.02)), 4)  # whole 0.1 ms
            sensor["noise_phi_rad"] = round(math.radians(draw(st.floats(0.0, 0.5))), 5)
            sensor["quantization_rad"] = round(math.radians(draw(st.floats(0.0, 0.05))), 6)
            sensor["seed"] = draw(st.integers(0, 9))
        return Draw(plant=plant, controller=controller, sensor=sensor,
                    scenario=draw(st.sampled_from(list(SCENARIOS))), duration_s=draw(st.sampled_from(DURATIONS)),
                    extra=draw(st.sampled_from(EXTRAS)),
                    alone=draw(st.sampled_from([n for n in SIMULATORS if n != "lagrange"])),
                    check_jobs=draw(st.integers(0, 7)) == 7)

    return draws()
