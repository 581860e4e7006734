"""What a run is asked to compare, checked before anything runs: the library's configuration, which
``unicycle-xval compare``, ``model-card``, the conformance matrix and the pytest plugin all build on.

:func:`configure` takes the inputs of a comparison (scenario and simulator names, the reference, the parameters,
per-simulator parameters and plant options, model files by format, a duration, the controller, the profile) and
returns a :class:`RunConfig`, or raises :class:`ConfigError`, one line naming the input as the command line spells
it (``--mjcf FILE: reason``). Every simulator is built once, so that an option or a model file its engine rejects
is bad input, not a failed run. :func:`model_cards` reads model files with the engine of the simulators that take
them (:mod:`unicycle_xval.core.formats`).
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from ..core.controller import unsuitable
from ..core.formats import FORMATS
from ..core.modelcard import ModelCard
from ..core.params import ParameterError, Params, load_params
from ..core.scenarios import SCENARIOS, Scenario, inapplicable
from ..core.simulators import (
    MODEL_FILE_OPTION, SIMULATORS, SimulatorUnavailable, available, get_simulator, make_plant, model_file_flags)

#: ``--profile``: the engines as the suite sets them up, or with every hidden default restored
PROFILES = ("suite", "defaults")


class ConfigError(ValueError):
    """Bad input to a run: one line naming the input (as the command-line flag, ``--mjcf``) and the reason."""


def check_names(kind: str, names: Sequence[str], valid: Sequence[str], *, flag: str | None = None) -> list[str]:
    """``names`` without repeats, in order; :class:`ConfigError` naming the flag for one that is not ``valid``."""
    for name in names:
        if name not in valid:
            raise ConfigError(f"--{flag or kind}: unknown {kind} {name!r} (expected one of: {', '.join(valid)})")
    return list(dict.fromkeys(names))


def positive_duration(flag: str, value: float | None) -> float | None:
    """``value`` if it is None or a finite number of seconds > 0; :class:`ConfigError` otherwise."""
    if value is not None and not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{flag}: must be a finite number of seconds > 0, got {value!r}")
    return value


def with_duration(scenarios: Sequence, duration: float | None, rate_hz: float) -> list:
    """The scenarios, each run for ``duration`` [s] when it is given; :class:`ConfigError` when that is not a
    finite number of seconds > 0, or a duration is not a whole number of control intervals at ``rate_hz``."""
    out = list(scenarios)
    if positive_duration("--duration", duration) is not None:
        out = [dataclasses.replace(s, duration_s=duration) for s in out]
    for s in out:
        try:
            s.samples(rate_hz)
        except ValueError as exc:
            raise ConfigError(f"--duration: {exc}") from None
    return out


@dataclass(frozen=True)
class RunConfig:
    """A checked comparison: what :func:`unicycle_xval.judge.compare.compare` runs.

    ``scenarios`` carry the duration and controller in force; ``unavailable`` names the simulators a default run
    left out (engine not installed, plugin not loadable) and why; ``full_duration`` is each scenario's own length;
    ``expect_differences`` and ``defaults_in_force`` are what ``--profile defaults`` changes."""

    scenarios: tuple[Scenario, ...]
    simulators: tuple[str, ...]
    reference: str
    params: Params
    simulator_params: Mapping[str, Params] = field(default_factory=dict)
    simulator_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    model_cards: Mapping[str, ModelCard] = field(default_factory=dict)
    model_files: Mapping[str, str] = field(default_factory=dict)
    unavailable: Mapping[str, str] = field(default_factory=dict)
    full_duration: Mapping[str, float] = field(default_factory=dict)
    duration: float | None = None
    reference_from_model: bool = False
    expect_differences: Mapping[str, str] = field(default_factory=dict)
    defaults_in_force: Mapping[str, tuple] = field(default_factory=dict)

    @property
    def pairs(self) -> list[tuple[str, str]]:
        """(simulator, scenario name), simulator by simulator."""
        return [(sim, sc.name) for sim in self.simulators for sc in self.scenarios]


def model_cards(files: Mapping[str, str | os.PathLike | None], params: Params) -> dict[str, ModelCard]:
    """The card of each model file (format flag -> path; None: not given), read by the engine of the simulators
    that take the format; a file the engine cannot map is :class:`ConfigError` naming the flag, the file and the
    element."""
    cards = {}
    flags = model_file_flags()
    for flag, path in files.items():
        if path is None:
            continue
        if flag not in FORMATS:
            raise ConfigError(f"unknown model format {flag!r} (expected one of: {', '.join(FORMATS)})")
        if not flags.get(flag):
            raise ConfigError(f"--{flag}: no registered simulator takes a {FORMATS[flag].name} file")
        try:
            cards[flag] = get_simulator(flags[flag][0]).load().model_card(path, params)
        except SimulatorUnavailable as exc:
            raise ConfigError(f"--{flag}: {exc}") from None
        except ValueError as exc:
            message = " ".join(str(exc).split())
            raise ConfigError(f"--{flag} {message.partition(': ')[2] or message}") from None
    return cards


def _load(what: str, source: str | os.PathLike | Params | None) -> Params:
    if isinstance(source, Params):
        return source
    try:
        return load_params(source)
    except ParameterError as exc:
        raise ConfigError(str(exc)) from None


def _check_simulators(names: Sequence[str], params: Params, sim_params: Mapping[str, Params],
                      sim_options: Mapping[str, Mapping[str, Any]]) -> None:
    """Build each simulator once, so that an option its engine rejects is bad input, not a failed run. A model
    file the engine rejects is named by its flag: the engine's ``model_file: FILE: reason`` becomes
    ``--mjcf FILE: reason``."""
    flags = {option: flag for flag, option in MODEL_FILE_OPTION.items()}
    for name in names:
        options = sim_options.get(name, {})
        try:
            make_plant(name, sim_params.get(name, params), **options).close()
        except SimulatorUnavailable as exc:
            raise ConfigError(f"--simulator {name}: {exc}") from None
        except ValueError as exc:
            message = " ".join(str(exc).split())  # one line, whatever the engine said
            for option in options:
                if option in flags and message.startswith(f"{option}: "):
                    raise ConfigError(f"--{flags[option]} {message.removeprefix(f'{option}: ')}") from None
            raise ConfigError(f"--simulator {name}: {message}") from None


def _check_variants(runs: Sequence[Any], reference: str, params: Params, options: Mapping[str, Any], *,
                    build: bool) -> None:
    """Refuse up front a scenario whose variant of the parameters is invalid on this unicycle (e.g. a 300 Hz IMU
    under a 250 Hz controller), or that the reference cannot run (``build``), naming the scenario: never a failure
    after the other pairs have run."""
    checked: set[str] = set()
    for scenario in runs:
        if not scenario.variant:
            continue
        why = inapplicable(scenario, params)
        if why is not None:
            raise ConfigError(f"--scenario {scenario.name}: on these parameters its variant ({scenario.variant}) "
                              f"is invalid: {why}; leave the scenario out or change the parameters")
        variant = scenario.params_for(params)
        key = repr(variant)
        if build and key not in checked:
            checked.add(key)
            try:
                make_plant(reference, variant, **options).close()
            except ValueError as exc:
                message = " ".join(str(exc).split())
                raise ConfigError(f"--scenario {scenario.name}: the reference {reference} cannot run its variant "
                                  f"({scenario.variant}) of these parameters: {message}") from None


def configure(*, scenarios: Sequence[str] | None = None, simulators: Sequence[str] | None = None,
              reference: str = "lagrange", params: str | os.PathLike | Params | None = None,
              simulator_params: Mapping[str, str | os.PathLike | Params] | None = None,
              simulator_options: Mapping[str, Mapping[str, Any]] | None = None,
              model_files: Mapping[str, str | os.PathLike | None] | None = None, duration: float | None = None,
              controller: str = "pd", profile: str = "suite", reference_from_model: bool = False,
              build: bool = True) -> RunConfig:
    """A checked :class:`RunConfig`; :class:`ConfigError` (one line naming the input) otherwise.

    ``scenarios`` defaults to every scenario; ``simulators`` to every registered one whose engine can be loaded
    (the others are in ``unavailable``); ``params`` is a parameter file, a :class:`Params` or None (Table 1 and
    Table 3); ``model_files`` maps a format flag (``mjcf``, ``urdf``) to a file, which goes to every simulator
    run that takes the format (and is read into a model card); ``build`` False skips building each simulator once.
    """
    unavailable: dict[str, str] = {}
    if not simulators:  # every simulator: those whose engine is not installed are left out, and said so
        unavailable = {n: why for n in SIMULATORS if (why := available(n)) is not None}
    names = check_names("scenario", list(scenarios or SCENARIOS), list(SCENARIOS))
    sims = check_names("simulator", list(simulators or [n for n in SIMULATORS if n not in unavailable]),
                       list(SIMULATORS))
    check_names("reference", [reference], list(SIMULATORS))
    if profile not in PROFILES:
        raise ConfigError(f"--profile: expected one of {', '.join(PROFILES)}, got {profile!r}")
    base = _load("--params", params)
    own: dict[str, Params] = {}
    for name, source in (simulator_params or {}).items():
        check_names("simulator", [name], list(SIMULATORS), flag="simulator-params")
        if name not in sims:
            raise ConfigError(f"--simulator-params: {name!r} is not among the simulators being run")
        if name == reference:
            raise ConfigError(f"--simulator-params: {name!r} is the reference; give the reference its parameters "
                              "with --params")
        p = own[name] = _load("--simulator-params", source)
        if p.controller.rate_hz != base.controller.rate_hz:
            shown = source if not isinstance(source, Params) else "(given)"
            raise ConfigError(f"--simulator-params {name}={shown}: controller.rate_hz = {p.controller.rate_hz:g} "
                              f"differs from the reference's {base.controller.rate_hz:g}: both must be sampled at "
                              "the same instants")
    full = {n: SCENARIOS[n].duration_s for n in names}
    runs = with_duration([SCENARIOS[n] for n in names], duration, base.controller.rate_hz)
    if controller != "pd":
        try:
            unfit = unsuitable(controller, runs)
        except ValueError as exc:
            raise ConfigError(f"--controller: {exc}") from None
        if unfit:
            why = "; ".join(f"{', '.join(n)} ({reason})" for reason, n in unfit.items())
            raise ConfigError(f"--controller {controller}: cannot run {why}; choose scenarios with --scenario")
        runs = [dataclasses.replace(s, controller=controller) if s.control else s for s in runs]
    for p in own.values():
        with_duration([SCENARIOS[n] for n in names], duration, p.controller.rate_hz)
    everyone = list(dict.fromkeys([reference, *sims]))
    options: dict[str, dict[str, Any]] = {k: dict(v) for k, v in (simulator_options or {}).items()}
    files = {flag: os.fspath(path) for flag, path in (model_files or {}).items() if path is not None}
    for flag, path in files.items():
        concerned = model_file_flags().get(flag)
        if concerned is None:
            raise ConfigError(f"unknown model format {flag!r} (expected one of: {', '.join(FORMATS)})")
        used = [n for n in everyone if n in concerned]
        if not used:
            raise ConfigError(f"--{flag}: applies to {', '.join(concerned) or 'no registered simulator'}, none of "
                              "which is being run")
        for name in used:
            options.setdefault(name, {})[MODEL_FILE_OPTION[flag]] = path
    expect: dict[str, str] = {}
    in_force: dict[str, tuple] = {}
    if profile == "defaults":
        for name in sims:
            cls = get_simulator(name).load()
            defaults = getattr(cls, "HIDDEN_DEFAULTS", ())
            if defaults and name != reference:
                options.setdefault(name, {}).setdefault("restore", "all")
                in_force[name] = tuple(defaults)
                expect[name] = (f"run with {cls.engine}'s out-of-the-box defaults (--profile defaults: "
                                f"{', '.join(d.name for d in defaults)}; values and sources under *Hidden defaults "
                                "in force*)")
    cards = model_cards(files, base)
    if reference_from_model:
        if len(cards) != 1:
            raise ConfigError("--reference-from-model: needs exactly one model file (--mjcf or --urdf), "
                              f"got {len(cards)}")
        (card,) = cards.values()
        base = Params(card.reference_plant(base.plant), base.controller, base.sensor)
        cards = {flag: type(c).build(c.file, c.engine, c.extracted, c.not_representable, c.imposed, base.plant)
                 for flag, c in cards.items()}  # the differences, now against the model's own parameters
    if build:
        _check_simulators(everyone, base, own, options)
    _check_variants(runs, reference, base, options.get(reference, {}), build=build)
    return RunConfig(scenarios=tuple(runs), simulators=tuple(sims), reference=reference, params=base,
                     simulator_params=own, simulator_options=options, model_cards=cards, model_files=files,
                     unavailable=unavailable, full_duration=full, duration=duration,
                     reference_from_model=reference_from_model, expect_differences=expect,
                     defaults_in_force=in_force)
