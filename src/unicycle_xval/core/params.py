"""Plant and controller parameters (SI units), with validation and TOML overrides.

Defaults are Table 1 (plant) and Table 3 (controller) of Caldecott et al., "Modelling, simulation and control of
an electric unicycle", plus the DAC range ``u_max``, the motor's full-scale torque ``tau_full_scale`` and the
control rate ``rate_hz``.

A parameter file is TOML with two optional tables, every key optional, unknown keys rejected::

    [plant]       # rw rf mw mf If Iw mu_phi mu_theta k_tau g mu_tyre
    mf = 85.0
    [controller]  # Kp Td Tf u_max tau_full_scale rate_hz
    Kp = 1200.0
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping


class ParameterError(ValueError):
    """An invalid parameter value or parameter file. The message names the key and the reason."""


def _positive(doc: str, default: float) -> Any:
    return field(default=default, metadata={"doc": doc, "min": 0.0, "strict": True})


def _nonnegative(doc: str, default: float) -> Any:
    return field(default=default, metadata={"doc": doc, "min": 0.0, "strict": False})


def _optional(doc: str) -> Any:
    """A value that may be left out (None): ``doc`` says what that means."""
    return field(default=None, metadata={"doc": doc, "min": 0.0, "strict": True, "optional": True})


def _whole(doc: str, default: int) -> Any:
    return field(default=default, metadata={"doc": doc, "min": 0.0, "strict": False, "whole": True})


def _check_number(section: str, name: str, value: Any, meta: Mapping[str, Any]) -> float | int | None:
    key = f"{section}.{name}"
    if value is None and meta.get("optional"):
        return None
    if meta.get("whole"):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ParameterError(f"{key}: must be a whole number >= 0, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{key}: must be a number, got {type(value).__name__} {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"{key}: must be finite, got {value!r}")
    lo, strict = meta["min"], meta["strict"]
    if strict and not value > lo:
        raise ParameterError(f"{key}: must be > {lo:g}, got {value!r}")
    if not strict and not value >= lo:
        raise ParameterError(f"{key}: must be >= {lo:g}, got {value!r}")
    return value


class _Validated:
    """Mixin: check every field on construction (frozen dataclasses only)."""

    _section = ""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            checked = _check_number(self._section, f.name, getattr(self, f.name), f.metadata)
            object.__setattr__(self, f.name, checked)
        self._check_consistency()

    def _check_consistency(self) -> None:
        pass

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)  # type: ignore[call-overload]

    @classmethod
    def docs(cls) -> dict[str, str]:
        return {f.name: f.metadata["doc"] for f in dataclasses.fields(cls)}  # type: ignore[arg-type]


@dataclass(frozen=True)
class PlantParams(_Validated):
    """Table 1: the wheel (thin solid disk) and the frame (rigid cylinder)."""

    _section = "plant"

    rw: float = _positive("wheel radius [m]", 0.203)
    rf: float = _positive("axle to frame centre of mass [m]", 0.3)
    mw: float = _positive("wheel mass [kg]", 7.0)
    mf: float = _positive("frame mass [kg]", 15.0)
    If: float = _positive("frame inertia about its centre of mass [kg m^2]", 0.45)
    Iw: float = _positive("wheel inertia about its axle [kg m^2]", 0.1445)
    mu_phi: float = _nonnegative("viscous friction on the frame angle [N m s/rad]", 3.5)
    mu_theta: float = _nonnegative("viscous friction on the wheel angle [N m s/rad]", 0.12)
    # Recorded for completeness: the torque map uses tau_full_scale / u_max, since the paper gives k_tau but not
    # the current at full scale. No simulator reads k_tau.
    k_tau: float = _positive("motor torque constant [N m/A] (informational: not used by the dynamics)", 1.64)
    g: float = _nonnegative("gravitational acceleration [m/s^2]", 9.81)
    # Not in Table 1: the tyre-ground Coulomb coefficient every contact simulator uses, twice the 0.47 the
    # saturated motor asks for in fig8-closed-loop-motor. The ideally rolling models never slip; the reference
    # notes where they would need more.
    mu_tyre: float = _positive("tyre-ground friction coefficient (contact simulators) [1]", 1.0)
    # The paper's open questions (Sec. 7.2), all off by default: dry friction and cogging in the hub motor, on
    # the wheel's rate relative to the frame, where the motor acts.
    hub_coulomb_Nm: float = _nonnegative("hub Coulomb (kinetic) friction torque [N m]", 0.0)
    hub_static_Nm: float | None = _optional("hub static friction torque [N m], >= the kinetic; default: equal to it")
    cogging_Nm: float = _nonnegative("hub cogging torque amplitude [N m]", 0.0)
    cogging_periods: float = _positive("cogging periods per revolution of the hub [1]: the 56 poles of the 28 pole "
                                       "pairs (the true count is LCM(slots, 56), a multiple of it)", 56.0)

    @property
    def hub_static(self) -> float:
        """The static friction torque in force [N m] (the kinetic one when none is given)."""
        return self.hub_coulomb_Nm if self.hub_static_Nm is None else self.hub_static_Nm

    @property
    def hub_friction(self) -> bool:
        return self.hub_coulomb_Nm > 0.0 or self.hub_static > 0.0 or self.cogging_Nm > 0.0

    def _check_consistency(self) -> None:
        if self.hub_static_Nm is not None and self.hub_static_Nm < self.hub_coulomb_Nm:
            raise ParameterError(f"plant.hub_static_Nm: {self.hub_static_Nm!r} N m is below the kinetic "
                                 f"plant.hub_coulomb_Nm = {self.hub_coulomb_Nm!r} N m: static friction is at least "
                                 "the kinetic")
        # No rigid wheel of mass mw and radius rw has more axial inertia than a thin ring, mw rw^2.
        ring = self.mw * self.rw**2
        if self.Iw > ring * (1 + 1e-12):
            raise ParameterError(
                f"plant.Iw: {self.Iw!r} kg m^2 exceeds mw*rw^2 = {ring:.6g} kg m^2, "
                "the inertia of a thin ring of that mass and radius; no wheel can have it"
            )


@dataclass(frozen=True)
class ControllerParams(_Validated):
    """Table 3 (PD gains and derivative filter), the DAC range and the motor's torque scale."""

    _section = "controller"

    Kp: float = _nonnegative("proportional gain [V/rad]", 800.0)
    Td: float = _nonnegative("derivative time [s]", 0.1)
    Tf: float = _nonnegative("derivative filter time constant, the paper's Td/N [s]", 0.01)
    u_max: float = _positive("control signal saturation, the DAC range [V]", 100.0)
    tau_full_scale: float = _positive("motor torque at u = u_max [N m] (an assumption: the paper gives the DAC range and k_tau, not the current at full scale)", 30.0)
    rate_hz: float = _positive("control rate [Hz]", 1000.0)

    @property
    def dt(self) -> float:
        """Control interval h = 1/rate_hz [s]."""
        return 1.0 / self.rate_hz

    @property
    def torque_per_volt(self) -> float:
        """Volts-to-torque map [N m/V]."""
        return self.tau_full_scale / self.u_max


@dataclass(frozen=True)
class SensorParams(_Validated):
    """The IMU that feeds the controller its pitch (the paper's 3DM-GX2 runs at 300 Hz): by default an ideal one,
    read at every control tick. Sample j is taken at t_j = j / rate_hz; at tick k the controller uses the newest
    sample with t_j + delay_s <= t_k (exact arithmetic); noise is added, then quantisation."""

    _section = "sensor"

    rate_hz: float | None = _optional("IMU sample rate [Hz]; default: the controller's (a sample every tick)")
    delay_s: float = _nonnegative("transport delay of each sample [s]", 0.0)
    noise_phi_rad: float = _nonnegative("standard deviation of white Gaussian noise per sample [rad]", 0.0)
    quantization_rad: float = _nonnegative("quantisation step of the pitch [rad]", 0.0)
    seed: int = _whole("seed of the noise [1]", 0)

    @property
    def ideal(self) -> bool:
        return self.rate_hz is None and self.delay_s == 0.0 and self.noise_phi_rad == 0.0 \
            and self.quantization_rad == 0.0


@dataclass(frozen=True)
class Params:
    """Everything a run needs: plant, controller and sensor parameters."""

    plant: PlantParams = field(default_factory=PlantParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    sensor: SensorParams = field(default_factory=SensorParams)

    def __post_init__(self) -> None:
        rate = self.sensor.rate_hz
        if rate is not None and rate > self.controller.rate_hz:
            raise ParameterError(f"sensor.rate_hz: {rate!r} Hz is above the controller's rate "
                                 f"controller.rate_hz = {self.controller.rate_hz!r} Hz: the controller reads at most "
                                 "one sample per tick")

    def as_dict(self) -> dict[str, dict[str, Any]]:
        return {"plant": self.plant.as_dict(), "controller": self.controller.as_dict(),
                "sensor": self.sensor.as_dict()}

    def replace(self, **overrides: Mapping[str, float]) -> "Params":
        """A copy with ``plant={...}`` and/or ``controller={...}`` overrides, validated."""
        return from_mapping(_merge(self.as_dict(), overrides))


DEFAULT = Params()

_SECTIONS = {"plant": PlantParams, "controller": ControllerParams, "sensor": SensorParams}


def _merge(base: dict[str, dict[str, float]], overrides: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    merged = {k: dict(v) for k, v in base.items()}
    for section, values in overrides.items():
        if section not in _SECTIONS:
            raise ParameterError(f"{section}: unknown section (expected one of: {', '.join(_SECTIONS)})")
        if not isinstance(values, Mapping):
            raise ParameterError(f"{section}: must be a table of key = value, got {type(values).__name__}")
        known = {f.name for f in dataclasses.fields(_SECTIONS[section])}
        for key, value in values.items():
            if key not in known:
                raise ParameterError(
                    f"{section}.{key}: unknown key (expected one of: {', '.join(sorted(known))})"
                )
            merged[section][key] = value
    return merged


def from_mapping(data: Mapping[str, Any]) -> Params:
    """Build validated :class:`Params` from ``{"plant": {...}, "controller": {...}}`` (any subset)."""
    merged = _merge(DEFAULT.as_dict(), data)
    return Params(plant=PlantParams(**merged["plant"]), controller=ControllerParams(**merged["controller"]),
                  sensor=SensorParams(**merged["sensor"]))


def read_toml(path: str | Path, *, what: str, error: type[ValueError]) -> dict[str, Any]:
    """The tables of the TOML file ``path``; ``error`` (naming the file and ``what`` it is) when it is missing,
    unreadable or malformed."""
    path = Path(path)
    try:
        # utf-8-sig: a byte-order mark (as Windows editors write) is not part of the text; CRLF line ends are
        # valid TOML already.
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise error(f"{path}: {what} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path}: cannot read {what} ({exc.__class__.__name__}: {exc})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: malformed TOML ({exc})") from None


def load_params(path: str | Path | None) -> Params:
    """Read a TOML parameter file over the defaults; ``None`` gives the defaults."""
    if path is None:
        return DEFAULT
    data = read_toml(path, what="parameter file", error=ParameterError)
    try:
        return from_mapping(data)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None
