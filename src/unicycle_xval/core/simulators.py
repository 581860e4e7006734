"""The simulator registry: public names mapped to a row that says everything about each simulator.

A row (:class:`SimulatorSpec`) gives the plant class and its options, the simulator's tags (``analytic``,
``rigid-body``, ``contact``, ``ablation``, ...), its integrator and the order at which its error should fall as its
``timestep`` is refined (the convergence study and the per-run tolerance read it), which model file it takes
(``--mjcf`` / ``--urdf``), and which packages the report lists for it. The comparison, the report, the
convergence study, the benchmarks and the pytest conformance matrix all read this table.

Adding a simulator is one adapter file (a :class:`~unicycle_xval.core.plant.Plant`) plus one row here (and a tolerance,
see ``tolerances.toml``). An installed package can add one with no change here: an entry point in the group
``unicycle_xval.simulators`` (``name = "module:Class"``) names a Plant subclass, whose class attributes
``description``, ``tags``, ``order``, ``integrator`` and ``tolerance`` fill its row (see :func:`plugin_spec`).
Engines are imported only when asked for, so a missing optional engine fails only the runs that need it; plugins
are loaded on the registry's first use (not when this module is imported), so a plugin may import any public
module of the suite, this one included. A plugin that cannot be loaded is a row that says why when it is asked for
(:class:`SimulatorUnavailable`, one line), and is left out of default runs like an engine that is not installed.
"""

from __future__ import annotations

import importlib
import warnings
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any, Iterator, Mapping, MutableMapping

from .formats import FORMATS
from .params import Params
from .plant import Plant

#: The entry-point group through which installed packages add simulators.
ENTRY_POINT_GROUP = "unicycle_xval.simulators"
#: The tags a row may carry, and what each means.
TAGS: dict[str, str] = {
    "analytic": "an analytic ODE model (no engine)",
    "consistent": "the consistently derived equations of motion (what a rigid body does)",
    "rigid-body": "a rigid-body physics engine",
    "ideal-rolling": "rolls through a kinematic constraint, not contact",
    "contact": "rolls on the ground through the engine's frictional contact",
    "ablation": "a deliberately degraded variant, shown for what it costs",
    "plugin": "added by an installed package through the entry-point group",
}


class SimulatorUnavailable(RuntimeError):
    """The simulator is registered but its adapter or its engine package cannot be imported."""


@dataclass(frozen=True)
class SimulatorSpec:
    """Everything the suite knows about one simulator.

    ``target`` is ``"module:Class"`` (a relative name is relative to the package ``unicycle_xval``:
    ``".engines.mujoco:MujocoPlant"``); ``options`` are passed to the
    class; ``order`` is the order at which the error against the reference falls as ``timestep`` is refined (None:
    not a step-refinable simulator), ``order_why`` explains an order that is not the integrator's own;
    ``convergence_divisions`` are the steps of the convergence study as divisions of the control interval;
    ``model_file`` is the command-line model flag the simulator takes (``"mjcf"``, ``"urdf"`` or None);
    ``packages`` the distributions whose versions the report lists; ``tolerance`` a plugin's own bar (the
    tolerance file's keys and a ``reason``), used when the tolerance file has none.
    """

    name: str
    target: str
    description: str
    options: Mapping[str, Any] = field(default_factory=dict)
    tags: frozenset[str] = frozenset()
    integrator: str = ""
    order: int | None = None
    order_why: str = ""
    convergence_divisions: tuple[int, ...] = ()
    model_file: str | None = None
    packages: tuple[str, ...] = ()
    tolerance: Mapping[str, Any] | None = None
    #: why the row cannot be loaded (a plugin that failed to load), or None
    broken: str | None = None

    def load(self) -> type[Plant]:
        if self.broken:
            raise SimulatorUnavailable(self.broken)
        module_name, _, cls_name = self.target.partition(":")
        try:
            module = importlib.import_module(module_name, package="unicycle_xval")  # ".engines.x" too
        except ModuleNotFoundError as exc:
            hint = (f"; install it with: pip install {' '.join(self.packages)}"
                    if self.packages and "pip install" not in str(exc) else "")
            raise SimulatorUnavailable(f"simulator {self.name!r} is not available ({exc}){hint}") from None
        return getattr(module, cls_name)


_MJ_WHY = ("RK4 is fourth order, but the error is the soft rolling constraint's: it grows as the square of the "
           "constraint time constant, which is 2 x timestep (MuJoCo's tightest), so it falls as timestep^2; at a "
           "fixed time constant the error does not change with the step (tests/test_convergence.py)")

_MJC_WHY = ("the error mixes the soft constraints' (order 2 in their time constant, tied to the step) with the "
            "tyre's creep, which in these runs grows between linearly and quadratically with the time constant; "
            "order 1, the slower, gives the larger (safe) estimate")

_BUILTIN: tuple[SimulatorSpec, ...] = (
    SimulatorSpec("paper", "unicycle_xval.engines.analytic:AnalyticPlant", "analytic ODE, Section 3.2 as published",
                  {"kind": "paper"}, frozenset({"analytic"}), "classic RK4", 4),
    SimulatorSpec("lagrange", "unicycle_xval.engines.analytic:AnalyticPlant",
                  "analytic ODE, consistent kinetic energy (default reference)", {"kind": "lagrange"},
                  frozenset({"analytic", "consistent"}), "classic RK4", 4, convergence_divisions=(1, 2, 4, 8)),
    SimulatorSpec("mujoco", "unicycle_xval.engines.mujoco:MujocoPlant",
                  "models/unicycle.xml, rolling as an ideal kinematic constraint", {"contact": False},
                  frozenset({"rigid-body", "consistent", "ideal-rolling"}), "MuJoCo RK4 + soft rolling constraint",
                  2, _MJ_WHY, (1, 2, 4, 8), "mjcf", ("mujoco",)),
    SimulatorSpec("mujoco-contact", "unicycle_xval.engines.mujoco:MujocoPlant",
                  "models/unicycle.xml rolling on a plane through MuJoCo's soft frictional contact",
                  {"contact": True}, frozenset({"rigid-body", "consistent", "contact"}), "MuJoCo RK4, soft contact",
                  1, _MJC_WHY, model_file="mjcf", packages=("mujoco",)),
    SimulatorSpec("pybullet", "unicycle_xval.engines.pybullet:PybulletPlant",
                  "models/unicycle.urdf, wheel rolling on a plane by contact (sphere contact geometry)",
                  {"wheel_shape": "sphere"}, frozenset({"rigid-body", "consistent", "contact"}),
                  "Bullet semi-implicit Euler", 1, convergence_divisions=(2, 4, 8, 16), model_file="urdf",
                  packages=("pybullet",)),
    SimulatorSpec("pybullet-cylinder", "unicycle_xval.engines.pybullet:PybulletPlant",
                  "models/unicycle.urdf with a cylinder contact geometry (ablation)", {"wheel_shape": "cylinder"},
                  frozenset({"rigid-body", "contact", "ablation"}), "Bullet semi-implicit Euler", 1,
                  model_file="urdf", packages=("pybullet",)),
    SimulatorSpec("drake", "unicycle_xval.engines.drake:DrakePlant",
                  "Drake MultibodyPlant (discrete SAP), rolling through a coupler constraint x = rw theta",
                  {"contact": False}, frozenset({"rigid-body", "consistent", "ideal-rolling"}),
                  "Drake SAP (semi-implicit Euler, implicit joint damping) + coupler constraint", 1,
                  convergence_divisions=(1, 2, 4, 8), packages=("drake",)),
    SimulatorSpec("drake-contact", "unicycle_xval.engines.drake:DrakePlant",
                  "Drake MultibodyPlant (discrete SAP), sphere tyre rolling on a half-space by point contact",
                  {"contact": True}, frozenset({"rigid-body", "consistent", "contact"}),
                  "Drake SAP (semi-implicit Euler, implicit joint damping), point contact", 1,
                  packages=("drake",)),
    SimulatorSpec("pymunk", "unicycle_xval.engines.pymunk:PymunkPlant",
                  "the plant built in Pymunk 2-D, wheel rolling on a ground segment", {},
                  frozenset({"rigid-body", "consistent", "contact"}), "Chipmunk semi-implicit Euler", 1,
                  convergence_divisions=(2, 4, 8, 16), packages=("pymunk",)),
)


def plugin_spec(name: str, cls: type) -> SimulatorSpec:
    """The registry row of a plugin's Plant class, from its class attributes (all optional): ``description``
    (default: the docstring's first line), ``tags``, ``integrator``, ``order``, ``model_file``, ``packages`` and
    ``tolerance`` (a mapping of the tolerance file's keys with a ``reason``)."""
    if not (isinstance(cls, type) and issubclass(cls, Plant)):
        raise TypeError(f"{cls!r} is not a unicycle_xval.core.plant.Plant subclass")
    doc = (cls.__doc__ or "").strip().splitlines()
    return SimulatorSpec(
        name, f"{cls.__module__}:{cls.__qualname__}",
        getattr(cls, "description", None) or (doc[0] if doc else f"plugin {cls.__qualname__}"),
        {}, frozenset(getattr(cls, "tags", ())) | {"plugin"},
        getattr(cls, "integrator", ""), getattr(cls, "order", None), model_file=getattr(cls, "model_file", None),
        packages=tuple(getattr(cls, "packages", ())), tolerance=getattr(cls, "tolerance", None))


def _plugins(taken: set[str]) -> list[SimulatorSpec]:
    """Rows for the simulators that installed packages declare in :data:`ENTRY_POINT_GROUP`. A plugin that
    cannot be loaded is a broken row saying why (and a warning naming it); one that takes a built-in name is
    skipped with a warning."""
    specs = []
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in taken:
            warnings.warn(f"simulator plugin {ep.name!r} ({ep.value}) ignored: the name is taken", stacklevel=3)
            continue
        try:
            spec = plugin_spec(ep.name, ep.load())
        except Exception as exc:  # a broken plugin must not take the suite down
            why = (f"simulator plugin {ep.name!r} ({ep.value}) cannot be loaded: "
                   + " ".join(f"{type(exc).__name__}: {exc}".split()))
            warnings.warn(why, stacklevel=3)
            spec = SimulatorSpec(ep.name, ep.value, f"plugin {ep.value} (cannot be loaded)",
                                 tags=frozenset({"plugin"}), broken=why)
        specs.append(spec)
        taken.add(ep.name)
    return specs


class Registry(MutableMapping[str, SimulatorSpec]):
    """Name -> row, the built-in rows first, then the plugins' (loaded on first use: iterating, looking up,
    counting). A mutable mapping, so that a test can register a row for its duration
    (``monkeypatch.setitem(SIMULATORS, name, spec)``)."""

    def __init__(self, builtin: tuple[SimulatorSpec, ...]) -> None:
        self._rows: dict[str, SimulatorSpec] = {s.name: s for s in builtin}
        self._loaded = False

    def _load(self) -> dict[str, SimulatorSpec]:
        if not self._loaded:
            self._loaded = True
            self._rows.update({s.name: s for s in _plugins(set(self._rows))})
        return self._rows

    def __getitem__(self, name: str) -> SimulatorSpec:
        return self._load()[name]

    def __setitem__(self, name: str, spec: SimulatorSpec) -> None:
        self._load()[name] = spec

    def __delitem__(self, name: str) -> None:
        del self._load()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._load()))

    def __len__(self) -> int:
        return len(self._load())

    def __repr__(self) -> str:
        return f"Registry({list(self)!r})"


#: Every simulator: the built-in rows and the installed plugins' (loaded on first use).
SIMULATORS: Registry = Registry(_BUILTIN)


def get_simulator(name: str) -> SimulatorSpec:
    try:
        return SIMULATORS[name]
    except KeyError:
        raise KeyError(f"unknown simulator {name!r} (expected one of: {', '.join(SIMULATORS)})") from None


def with_tag(tag: str) -> list[str]:
    """The names of the simulators carrying ``tag``, in registry order."""
    return [n for n, s in SIMULATORS.items() if tag in s.tags]


def model_file_flags() -> dict[str, list[str]]:
    """Model-file flag (``mjcf``, ``urdf``: the rows of :data:`~unicycle_xval.core.formats.FORMATS`) -> the
    simulators that take it (a format no simulator takes has none)."""
    flags: dict[str, list[str]] = {flag: [] for flag in FORMATS}
    for name, spec in SIMULATORS.items():
        if spec.model_file:
            flags.setdefault(spec.model_file, []).append(name)
    return flags


#: The plant option each model-file flag sets.
MODEL_FILE_OPTION = {f.flag: f.option for f in FORMATS.values()}


def available(name: str) -> str | None:
    """None when the simulator ``name`` can be loaded, else why not (with the install hint)."""
    try:
        get_simulator(name).load()
    except SimulatorUnavailable as exc:
        return str(exc)
    return None


def make_plant(name: str, params: Params, **overrides: Any) -> Plant:
    """Build the simulator ``name`` from ``params``; ``overrides`` replace its registered options."""
    spec = get_simulator(name)
    plant = spec.load()(params, **{**spec.options, **overrides})
    plant.name = name
    return plant


def packages() -> tuple[str, ...]:
    """Every distribution the report lists: the suite's own and each registered simulator's."""
    base = ("unicycle-xval", "numpy", "scipy", "matplotlib")
    return tuple(dict.fromkeys([*base, *(p for s in SIMULATORS.values() for p in s.packages)]))

