"""The plant contract: what every simulator implements so that one closed loop can drive it.

A simulator is a subclass of :class:`Plant`. The base class does the shared work (scipy's ``OdeSolver`` pattern):
it checks the options, the actuation name and the state once, zeroes ``theta`` on the clamped rig, and turns the
engine step into a whole number of steps per control interval. Whoever writes a new simulator implements:

1. ``OPTIONS``: the plant's options, each an :class:`Option` (default, validator, meaning). Every engine's step
   is the option ``timestep`` [s]; the base class checks that it divides the control interval
   ``params.controller.dt`` and sets ``self.timestep`` and ``self.substeps``.
2. ``_build()``: build the model from ``self.params`` (a :class:`~unicycle_xval.core.params.Params`) and
   ``self.options`` and nothing else: no plant numbers baked into code (a user's model file, an option, is
   simulated as written).
3. ``_reset(theta, phi, theta_dot, phi_dot)``: place the plant at that state (floats) in the suite's coordinates
   (``phi`` frame pitch from the upward vertical, positive anticlockwise and towards +x; ``theta`` the wheel's
   absolute angle, rolling gives ``x = rw theta``). ``self.clamped`` (Section 7.1 rig: the wheel pinned, theta is
   already 0) and ``self.actuation`` (``"paper"``: torque on the frame only; ``"motor"``: frame +tau, wheel -tau)
   are set before it is called.
4. ``_advance(tau)``: integrate one control interval with the motor torque ``tau`` [N m] held constant, applying
   the plant's friction. Nothing else: the loop senses before and after.
5. ``_observe()``: an :class:`Observation` of the state now, the axle position ``x`` [m] and engine diagnostics
   (floats named in ``diagnostic_names``, e.g. ``slip_m`` = x - rw theta for contact rolling).
6. Optional, for the ablation of hidden defaults: ``HIDDEN_DEFAULTS``, each engine setting the suite changes from
   the engine's out-of-the-box value (:class:`HiddenDefault`). The option ``restore`` (names, or ``"all"``: the
   ``defaults`` profile, the engine as its documentation's first example sets it up) is checked by the base class
   into ``self.restored``, which ``_build`` reads. ``inert_defaults(clamped=...)``: those that cannot change its
   run there (a contact setting without a contact), which the ablation does not run again.
7. Optional, for the term-by-term diagnosis: ``terms(state, actuation=...)`` returns the engine's own :class:`DynamicsTerms`
   (M, C, G, D and the input map B of ``M q_ddot + C + G + D = B tau``) for the free-rolling wheel, projected onto
   ``(theta, phi)``; an engine with no mass-matrix API returns ``None`` and may implement
   ``accelerations(state, tau, actuation=...)`` instead (q_ddot of the free-rolling wheel, friction included).
8. For a plant that takes a model file (its registry row's ``model_file`` names a format of
   :data:`~unicycle_xval.core.formats.FORMATS`, whose ``option`` is the plant option that carries the file):
   the classmethod ``model_card(path, params)``, what the file holds read back from the engine next to
   ``params`` (a :class:`~unicycle_xval.core.modelcard.ModelCard`, ``ValueError("FILE: reason")`` for a file the
   engine cannot map). The base class raises :class:`NotImplementedError`.
9. Optional, for the derived bars: ``estimate_options()``, the plant's error-estimate twin (the same plant at
   ``r`` times its resolution, ``r`` from ``ESTIMATE_RATIOS``: 2 unless its error is first order and smooth in the
   step at coarser ones, see :meth:`Plant.estimate_ratio`).

The loop calls ``reset`` once, then ``observe`` / (controller) / ``advance`` per sample: sense, compute, act, step.
"""

from __future__ import annotations

import math
import os
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Mapping, NamedTuple, Sequence

import numpy as np

from .dynamics import ACTUATIONS, Actuation, fastest_rate
from .params import Params

if TYPE_CHECKING:
    from .modelcard import ModelCard


class Observation(NamedTuple):
    state: np.ndarray  # (theta, phi, theta_dot, phi_dot)
    x: float  # axle position [m]
    diagnostics: Mapping[str, float]


class DynamicsTerms(NamedTuple):
    """The terms of ``M q_ddot + C + G + D = B tau`` at one state, in (theta, phi)."""

    M: np.ndarray  # mass matrix, 2x2 [kg m^2]
    C: np.ndarray  # velocity-dependent bias, (2,) [N m]
    G: np.ndarray  # gravity, (2,) [N m]
    D: np.ndarray | None = None  # friction and other passive forces at the state's rates, (2,) [N m]
    B: np.ndarray | None = None  # generalised force per unit motor torque, (2,) [1]: Q = B tau


@dataclass(frozen=True)
class HiddenDefault:
    """One of an engine's out-of-the-box settings that the suite's setup changes: what the engine does, what the
    suite sets instead, and where the default is documented (a documentation page or the code's default)."""

    name: str  # e.g. "link-damping"
    engine_value: str
    suite_value: str
    source: str


# --- option validators: each returns the checked value or raises ValueError("name: reason") ---------------------
Check = Callable[[str, Any], Any]


def positive(name: str, value: Any) -> float:
    """A finite number > 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
    return float(value)


def at_least(low: float) -> Check:
    """A finite number >= ``low``."""
    def check(name: str, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value)
                                                                                 and value >= low):
            raise ValueError(f"{name}: must be a finite number >= {low:g}, got {value!r}")
        return float(value)
    return check


def whole(low: int = 1) -> Check:
    """A whole number >= ``low``."""
    def check(name: str, value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ValueError(f"{name}: must be a whole number >= {low}, got {value!r}")
        return value
    return check


def boolean(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"{name}: must be True or False, got {value!r}")
    return value


def one_of(*choices: str) -> Check:
    def check(name: str, value: Any) -> str:
        if value not in choices:
            raise ValueError(f"{name}: unknown {value!r} (expected one of: {', '.join(choices)})")
        return value
    return check


def path(name: str, value: Any) -> str | os.PathLike:
    if not isinstance(value, (str, os.PathLike)):
        raise ValueError(f"{name}: must be a path, got {value!r}")
    return value


def optional(check: Check) -> Check:
    """``None`` or what ``check`` accepts."""
    def check_optional(name: str, value: Any) -> Any:
        return None if value is None else check(name, value)
    return check_optional


@dataclass(frozen=True)
class Option:
    """One plant option: its default, its validator and what it means (with its unit)."""

    default: Any
    check: Check
    doc: str


def steps_per_interval(step: float, params: Params, *, option: str = "timestep") -> int:
    """Engine steps of ``step`` [s] per control interval; a ``ValueError`` naming ``option`` and the control rate
    when ``step`` does not divide the interval into a whole number of steps."""
    dt = params.controller.dt
    n = dt / step
    if round(n) < 1 or abs(n - round(n)) > 1e-9 * n:
        raise ValueError(f"{option}: {step!r} s does not divide the control interval 1/rate_hz = {dt!r} s "
                         f"(controller.rate_hz = {params.controller.rate_hz!r}) into a whole number of steps")
    return int(round(n))


def torques(n: int, tau: float | Sequence[float]) -> Sequence[float]:
    """The ``n`` torques of a bare run: ``tau`` for every interval, or the sequence ``tau`` itself."""
    if isinstance(tau, (int, float)):
        return [float(tau)] * n
    if len(tau) != n:
        raise ValueError(f"tau: {len(tau)} torques for {n} intervals")
    return [float(t) for t in tau]


#: The coarsest step an error-estimate run beyond twice the step may take, times the plant's fastest rate: there
#: the next term of a first-order engine's error is ~10 % of the leading one, which the bars' factor 3 covers.
#: Table 1 (61.8 1/s): Drake's 4 x 0.25 ms is 0.06, PyBullet's and Pymunk's 5 x 0.1 ms 0.03.
ESTIMATE_OMEGA_H = 0.1
#: The ``ESTIMATE_RATIOS`` of an engine whose error is first order and smooth in its step (Drake, PyBullet's sphere
#: wheel, Pymunk): its twin at 4-5 x the step estimates what the one at 2 x does, within 0.6 % on every scenario of
#: Table 1 without a slip or stick event (docs/judging.md), at half the cost.
SMOOTH_FIRST_ORDER = (5, 4, 2)


class Plant(ABC):
    """Base class of every simulator (see the module docstring for the contract)."""

    #: the registry name; set by the registry when it builds the plant
    name: str = ""
    #: what the error messages call this engine, e.g. "MuJoCo"
    engine: ClassVar[str] = ""
    #: keys of ``Observation.diagnostics``, fixed for the simulator (may depend on the options: set in _build)
    diagnostic_names: tuple[str, ...] = ()
    #: the plant's options; every engine's step is ``timestep`` [s]
    OPTIONS: ClassVar[Mapping[str, Option]] = {}
    #: the engine's hidden defaults the suite's setup changes (the option ``restore`` puts them back)
    HIDDEN_DEFAULTS: ClassVar[tuple[HiddenDefault, ...]] = ()
    #: the coarsenings the error-estimate run may use, largest first (:meth:`estimate_ratio`); beyond 2 only for an
    #: engine whose error is first order and smooth in its step at them (measured: docs/judging.md)
    ESTIMATE_RATIOS: ClassVar[tuple[int, ...]] = (2,)

    def __init__(self, params: Params, **options: Any) -> None:
        self.params = params
        self.restored = self.check_restore(options.pop("restore", ()))
        self.options = self.check_options(options)
        self.clamped = False
        self.actuation: Actuation = "paper"
        if "timestep" in self.OPTIONS:
            step = self.options["timestep"]
            self.timestep = self._default_timestep() if step is None else step
            self.substeps = steps_per_interval(self.timestep, params)
        self._build()

    @classmethod
    def check_options(cls, given: Mapping[str, Any]) -> dict[str, Any]:
        """Every option checked and completed with its default: ``ValueError("name: reason")`` otherwise."""
        unknown = sorted(set(given) - set(cls.OPTIONS))
        if unknown:
            raise ValueError(f"{unknown[0]}: unknown option for the {cls.engine or cls.__name__} simulator "
                             f"(expected one of: {', '.join(cls.OPTIONS) or 'none'})")
        return {name: (opt.check(name, given[name]) if name in given else opt.default)
                for name, opt in cls.OPTIONS.items()}

    @classmethod
    def check_restore(cls, value: Any) -> frozenset[str]:
        """The hidden defaults to restore: ``"all"``, or names of :attr:`HIDDEN_DEFAULTS` (a string or a list);
        ``ValueError("restore: reason")`` otherwise."""
        names = [d.name for d in cls.HIDDEN_DEFAULTS]
        if value == "all":
            return frozenset(names)
        items = [value] if isinstance(value, str) else value
        if not isinstance(items, (list, tuple, set, frozenset)) or not all(isinstance(v, str) for v in items):
            raise ValueError(f"restore: must be \"all\" or names of hidden defaults, got {value!r}")
        unknown = sorted(set(items) - set(names))
        if unknown:
            raise ValueError(f"restore: {unknown[0]!r} is not a hidden default of the {cls.engine or cls.__name__} "
                             f"simulator (expected one of: {', '.join(names) or 'none'})")
        return frozenset(items)

    def _default_timestep(self) -> float:
        """The step when the ``timestep`` option is None (an engine that chooses its own overrides this)."""
        raise ValueError("timestep: must be given")

    # --- the contract: public methods do the bookkeeping, the hooks do the engine's work ----------------------
    def reset(self, state: Sequence[float] | np.ndarray, *, clamped: bool, actuation: Actuation) -> None:
        """Place the plant at ``state = (theta, phi, theta_dot, phi_dot)``, wheel clamped or free, under the
        given actuation semantics."""
        if actuation not in ACTUATIONS:
            raise ValueError(f"actuation: unknown {actuation!r} (expected one of: {', '.join(ACTUATIONS)})")
        th, ph, thd, phd = (float(v) for v in state)
        if clamped:
            th, thd = 0.0, 0.0
        self.clamped, self.actuation = bool(clamped), actuation
        self._reset(th, ph, thd, phd)

    def advance(self, tau: float) -> None:
        """Integrate one control interval with the motor torque ``tau`` [N m] held constant."""
        self._advance(tau)

    def observe(self) -> Observation:
        """The state now, the axle position and the engine diagnostics."""
        return self._observe()

    @abstractmethod
    def _build(self) -> None: ...

    @abstractmethod
    def _reset(self, theta: float, phi: float, theta_dot: float, phi_dot: float) -> None: ...

    @abstractmethod
    def _advance(self, tau: float) -> None: ...

    @abstractmethod
    def _observe(self) -> Observation: ...

    # --- optional: the engine's own equations of motion, for the diagnosis --------------------------------------
    def terms(self, state: np.ndarray, *, actuation: Actuation = "paper") -> DynamicsTerms | None:
        """The engine's M, C, G, D and B (under ``actuation``) at ``state`` in (theta, phi), free-rolling wheel;
        None if not exposed."""
        return None

    def accelerations(self, state: np.ndarray, tau: float, *, actuation: Actuation) -> np.ndarray | None:
        """The engine's q_ddot at ``state`` under ``tau`` (free-rolling wheel); None if not exposed."""
        return None

    @classmethod
    def model_card(cls, path: str | os.PathLike, params: Params) -> "ModelCard":
        """What the model file ``path`` holds, read back from the engine, next to ``params`` (contract item 8)."""
        raise NotImplementedError(f"{cls.__name__} takes no model file, so it has no model card")

    def estimate_options(self) -> tuple[dict[str, Any], float] | None:
        """The options of this plant's error-estimate run and the ratio r of its resolution to this one's: the
        same plant with every numerical resolution scaled by r (its step, and whatever error scales with the
        step), so that with its order p its own error is ``max |y - y_r| / |r^p - 1|`` (Richardson; the tolerance
        file's derived bars). Default: :meth:`estimate_ratio` times the step. None: the error cannot be estimated
        this way."""
        if "timestep" not in self.OPTIONS:
            return None
        ratio = self.estimate_ratio()
        return {**self.options, "timestep": self.timestep * ratio}, ratio

    def estimate_ratio(self, ratios: Sequence[int] | None = None) -> float:
        """The coarsening r of the error-estimate run: the largest of ``ratios`` (default :attr:`ESTIMATE_RATIOS`)
        that divides the interval's steps and keeps the coarse step times the plant's fastest rate
        (:func:`~unicycle_xval.core.dynamics.fastest_rate`) within :data:`ESTIMATE_OMEGA_H`, else 2 when the steps
        are even, else 1/2 (half the step: a plant that steps once per interval). A larger r costs less (the twin
        takes 1/r of the run's steps) and estimates the same error while both steps are in the asymptotic range."""
        for r in self.ESTIMATE_RATIOS if ratios is None else ratios:
            if r > 2 and self.substeps % r == 0 and \
                    r * self.timestep * fastest_rate(self.params.plant) <= ESTIMATE_OMEGA_H:
                return float(r)
        return 2.0 if self.substeps % 2 == 0 else 0.5

    def inert_defaults(self, *, clamped: bool) -> dict[str, str]:
        """The hidden defaults that cannot change this plant's run on the clamped rig (or rolling free), each
        with why (never read there, or read to the same effect): restored, such a default leaves the run and its
        error-estimate twin the same bit for bit
        (``tests/test_ablation.py`` runs every one), so the ablation reports the suite's own result for it instead
        of running the same thing again. Default: none."""
        return {}

    def bare_run(self, n: int, tau: float | Sequence[float]) -> None:
        """For ``scripts/bench.py``: ``n`` control intervals of engine calls only (what ``advance`` costs without
        the harness), from the state the plant is in, under the torque ``tau`` [N m] or the ``n`` torques of
        ``tau`` (one per interval: a closed-loop run's, so that the engine does the same work as in it).
        Optional; :func:`torques` gives the sequence either way."""
        raise NotImplementedError

    def _restore_step(self, restored_timestep: float | None) -> None:
        """For an engine whose own step cannot divide the control interval: with the ``timestep`` default restored,
        one engine step per control interval (or ``restored_timestep`` [s], the error-estimate run's), winning over
        the option ``timestep``; ``restored_timestep`` without it is a ``ValueError``."""
        if restored_timestep is not None and "timestep" not in self.restored:
            raise ValueError("restored_timestep: only applies with the timestep default restored "
                             "(restore='timestep' or 'all')")
        if "timestep" in self.restored:
            self.timestep = self.params.controller.dt if restored_timestep is None else restored_timestep
            self.substeps = steps_per_interval(self.timestep, self.params, option="restored_timestep")

    def close(self) -> None:
        """Release engine resources (e.g. a physics server); safe to call twice."""

    def __enter__(self) -> "Plant":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
