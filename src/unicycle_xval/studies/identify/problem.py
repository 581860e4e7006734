"""The identification problem on one simulator: the unknowns, the replay of the log, and the one residual every
route (scipy's and MuJoCo's ``mujoco.sysid``) minimises.

**Unknowns** (:func:`unknowns`): the parameters asked for (any of the plant's, the hub's friction and cogging,
the IMU's ``delay_s``), each with bounds and a scale, then the nuisances a log always has: the state at its first
sample (pitch, pitch rate, wheel rate; the wheel's only when it is free) and the zero of each angle or position
sensor (``theta``, ``x``). The optimisers see every unknown divided by its scale (about 1), so that one finite
difference step and one tolerance suit them all.

**Replay** (:meth:`Problem.rollout`): the simulator is built from the parameters in use with the unknowns'
values and run from the unknown start through the one closed loop (:func:`~unicycle_xval.core.loop.simulate`) at
the controller's rate: open loop with the log's input held from each sample to the next (a log with ``tau`` or
``u``), or closed loop through the parameters' controller and IMU (its delay and rate; no noise, which the model
cannot know). A plant is rebuilt only when a parameter changes (a change of start reuses it); the last runs are
kept, so a finite difference in a sensor's zero or (open loop) the IMU's delay, which only move the outputs, costs
no run.

**Residual** (:meth:`Problem.residual`): at every sample of the log and for every output measured, (predicted -
measured) / sigma, sigma the channel's noise. The prediction at a sample time is the cubic Hermite interpolant
of the simulator's state and rate at the control ticks (the pitch taken ``delay_s`` earlier, as the IMU read
it). An IMU with a rate of its own (``[sensor] rate_hz``) is read as the loop reads it (:mod:`~unicycle_xval.
core.sensor`): its sample j, taken at j / rate_hz from the log's start, held from its arrival ``delay_s`` later
until the next; the pitch is then compared once per IMU sample, at the sample's time (a held value repeated
over three ticks is one measurement, not three). Sigma is given (``noise``) or estimated from the log itself: for a smooth signal plus white noise of
variance s^2, the second differences have variance 6 s^2 (a quantisation of step q adds q^2/12 to s^2 when the
signal moves more than q per sample). With sigma right, the residual at the optimum has a root mean square near
1; well above it, the model cannot explain the log.
"""

from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from ...core.loop import SimulationFailed, simulate
from ...core.params import ParameterError, Params
from ...core.plant import Plant
from ...core.scenarios import Scenario
from ...core.simulators import get_simulator, make_plant
from ...core.trajectory import Trajectory
from .log import Log, hermite

#: the parameters a log can identify: name -> (section, unit)
FITTABLE: dict[str, tuple[str, str]] = {
    "rw": ("plant", "m"), "rf": ("plant", "m"), "mw": ("plant", "kg"), "mf": ("plant", "kg"),
    "If": ("plant", "kg m^2"), "Iw": ("plant", "kg m^2"), "mu_phi": ("plant", "N m s/rad"),
    "mu_theta": ("plant", "N m s/rad"), "g": ("plant", "m/s^2"), "mu_tyre": ("plant", "1"),
    "hub_coulomb_Nm": ("plant", "N m"), "hub_static_Nm": ("plant", "N m"), "cogging_Nm": ("plant", "N m"),
    "delay_s": ("sensor", "s"),
}
#: what the wheel alone carries: a clamped log cannot see these
WHEEL = ("rw", "mw", "Iw", "mu_theta", "mu_tyre")
#: the nuisances: name -> (unit, scale, bound)
NUISANCES: dict[str, tuple[str, float, float]] = {
    "phi0": ("rad", 0.1, math.pi / 2), "phi_dot0": ("rad/s", 1.0, 100.0), "theta_dot0": ("rad/s", 1.0, 1000.0),
    "theta_zero": ("rad", 1.0, 1e6), "x_zero": ("m", 0.1, 1e3),
}
#: forward-difference step on the scaled unknowns (about 1): well above the engines' round-off in a run, well
#: below the curvature of the residual
FD_STEP = 1e-6
#: a fitted parameter whose column of the sensitivity matrix is below this fraction of the largest is one the log
#: does not depend on
INSENSITIVE = 1e-6
#: an open-loop replay is split into stretches of this many e-folding times of the upright's unstable pole
SEGMENT_E_FOLDS = 3.0
#: no stretch shorter than this many samples
MIN_SEGMENT = 20


class FitError(ValueError):
    """A fit that cannot go on: one line saying why."""


@dataclass(frozen=True)
class Unknown:
    name: str
    unit: str
    start: float
    lower: float
    upper: float
    scale: float
    kind: str  # "plant", "sensor" (the fitted parameters), "start" or "zero" (nuisances)
    segment: int = -1  # a nuisance's segment of the log (-1: a parameter, shared)

    @property
    def fitted(self) -> bool:
        return self.kind in ("plant", "sensor")


def _default_bounds(name: str, start: float, params: Params) -> tuple[float, float]:
    if name == "delay_s":
        return 0.0, max(0.1, 10 * start)
    if name in ("hub_coulomb_Nm", "hub_static_Nm", "cogging_Nm"):
        return 0.0, max(10 * start, params.controller.tau_full_scale)
    if name in ("mu_phi", "mu_theta"):
        return 0.0, max(10 * start, 10.0)
    return start / 10, start * 10


def segments(log: Log, params: Params, *, length: float | None = None) -> list[tuple[int, int]]:
    """The log's samples split into the stretches replayed each from its own start, as ``[first, end)`` index
    ranges: the whole log closed loop (the controller keeps the frame up); open loop, stretches of ``length``
    [s], by default :data:`SEGMENT_E_FOLDS` e-folding times of the upright's unstable pole (the frame's pendulum
    on a fixed axle, sqrt(mf g rf / (If + mf rf^2)): 0.6 s for Table 1), beyond which a replay's error in its
    start grows past what a fit can pull back (multiple shooting)."""
    n = len(log)
    if log.input is None:
        return [(0, n)]
    if length is None:
        p = params.plant
        rate = math.sqrt(p.mf * max(p.g, 1e-12) * p.rf / (p.If + p.mf * p.rf ** 2))
        length = SEGMENT_E_FOLDS / rate
    count = max(1, int(round(log.duration / length)))
    while True:  # equal stretches of time, as many as leave each at least MIN_SEGMENT samples
        edges = np.searchsorted(log.t, log.t[0] + log.duration * np.arange(count + 1) / count)
        edges[-1] = n
        if count == 1 or np.min(np.diff(edges)) >= MIN_SEGMENT:
            return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]
        count -= 1


def bare(name: str) -> str:
    """A parameter's name without its section: ``plant.If`` is ``If``."""
    return name.split(".", 1)[1] if name.startswith(("plant.", "sensor.")) else name


def unknowns(params: Params, names: Sequence[str], log: Log, *, clamped: bool,
             bounds: Mapping[str, tuple[float, float]] | None = None,
             segments: Sequence[tuple[int, int]] | None = None) -> list[Unknown]:
    """The fitted parameters ``names`` (from the values in ``params``, within ``bounds`` or the defaults: a
    tenth to ten times a positive value; 0 to ten times for a friction or delay, at least its natural range),
    then the nuisances of each of the log's ``segments`` (default: one). :class:`FitError` for an unknown name,
    a repeat, or a start outside bounds."""
    bounds = {bare(k): v for k, v in (bounds or {}).items()}
    out: list[Unknown] = []
    if {"hub_coulomb_Nm", "hub_static_Nm"} <= {bare(n) for n in names}:
        raise FitError("--fit: hub_coulomb_Nm and hub_static_Nm together: static friction must stay at least the "
                       "kinetic, which is no box bound; fit one with the other held in --params")
    for raw in names:
        name = bare(raw)
        if name not in FITTABLE or (raw != name and raw.split(".", 1)[0] != FITTABLE[name][0]):
            raise FitError(f"--fit: {raw!r} is not a parameter a log can identify (expected any of: "
                           f"{', '.join(FITTABLE)})")
        if any(u.name == name for u in out):
            raise FitError(f"--fit: {name!r} is given twice")
        section, unit = FITTABLE[name]
        value = params.plant.hub_static if name == "hub_static_Nm" else getattr(getattr(params, section), name)
        if name == "hub_static_Nm" and not value > 0:
            raise FitError("--fit hub_static_Nm: its start is 0 (no static friction, nor kinetic, in --params): "
                           "give plant.hub_static_Nm a start > 0")
        lo, hi = bounds.pop(name, None) or _default_bounds(name, value, params)
        if name == "hub_static_Nm":  # static friction is at least the kinetic
            lo = max(lo, params.plant.hub_coulomb_Nm, 1e-12)
        if not (lo <= value <= hi) or not lo < hi:
            raise FitError(f"--bounds {name}: the start {value!r} {unit} is not within [{lo!r}, {hi!r}]")
        if lo < 0:
            raise FitError(f"--bounds {name}: {lo!r} {unit} is below 0, which no unicycle has")
        scale = value if value > 0 else hi / 10
        out.append(Unknown(name, unit, value, lo, hi, scale, section))
    if bounds:
        raise FitError(f"--bounds: {sorted(bounds)[0]!r} is not among the fitted parameters")
    segs = list(segments or [(0, len(log))])
    for k, (a, b) in enumerate(segs):
        t = log.t[a:b]
        starts = {"theta_dot0": 0.0, "theta_zero": 0.0, "x_zero": 0.0}
        starts["phi0"], starts["phi_dot0"] = _start(t, log.outputs["phi"][a:b])
        if "theta" in log.outputs:
            starts["theta_zero"], starts["theta_dot0"] = _start(t, log.outputs["theta"][a:b])
        elif "x" in log.outputs:
            starts["theta_dot0"] = _start(t, log.outputs["x"][a:b])[1] / params.plant.rw
        if "x" in log.outputs:
            starts["x_zero"] = _start(t, log.outputs["x"][a:b])[0]
        nuisances = ["phi0", "phi_dot0"]
        if not clamped:
            nuisances.append("theta_dot0")
            nuisances += [f"{c}_zero" for c in ("theta", "x") if c in log.outputs]
        for name in nuisances:
            unit, scale, bound = NUISANCES[name]
            start = min(max(starts[name], -bound), bound)
            out.append(Unknown(name if len(segs) == 1 else f"{name}[{k}]", unit, start, -bound, bound, scale,
                               "zero" if name.endswith("_zero") else "start", k))
    return out


def _start(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """The value and rate at the first sample: a parabola fitted to the first 50 samples (or the first quarter
    of a shorter log), not a difference of two noisy samples (1e-3 rad of noise at 1 kHz is 1 rad/s of slope)."""
    n = max(3, min(50, len(t) // 4))
    c = np.polyfit(t[:n] - t[0], y[:n], 2)
    return float(c[2]), float(c[1])


def noise_of(values: np.ndarray) -> float:
    """The white noise's standard deviation in a smooth signal, from its second differences (var = 6 s^2); a
    floor of 1e-9 of the signal's range (a noiseless log still has a finite weight)."""
    d2 = np.diff(values, 2)
    s = math.sqrt(float(np.mean(d2 * d2)) / 6.0) if len(d2) else 0.0
    return max(s, 1e-9 * float(np.ptp(values)), 1e-15)


@dataclass(frozen=True)
class _LogScenario(Scenario):
    """A scenario whose start is the log's (rates included), not at rest."""

    start: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    @property
    def initial_state(self) -> np.ndarray:
        return np.array(self.start, dtype=float)


class _Replay:
    """The log's input as a controller: the torque held from each log sample to the next, at every tick."""

    def __init__(self, taus: np.ndarray, per_volt: float) -> None:
        self.taus, self.per_volt, self.k = taus.tolist(), per_volt, 0

    def reset(self, measurement: Any) -> None:
        self.k = 0

    def update(self, phi: float) -> tuple[float, float]:
        tau = self.taus[min(self.k, len(self.taus) - 1)]
        self.k += 1
        return tau / self.per_volt, tau


class Problem:
    """The residual of ``log`` on ``simulator`` over the unknowns (see the module docstring)."""

    def __init__(self, simulator: str, params: Params, log: Log, unknowns: Sequence[Unknown], *, actuation: str,
                 clamped: bool, noise: Mapping[str, float] | None = None, options: Mapping[str, Any] | None = None,
                 segments: Sequence[tuple[int, int]] | None = None) -> None:
        self.simulator, self.params, self.log = simulator, params, log
        self.unknowns = list(unknowns)
        self.actuation, self.clamped = actuation, clamped
        self.options = dict(options or {})
        self.channels = ("phi",) if clamped else tuple(log.outputs)
        # The samples each output is compared at: every one, but the pitch of an IMU with a rate of its own
        # ([sensor] rate_hz) is held over the ticks, as the controller read it: each IMU sample once, at its time.
        self.rows = {c: np.arange(len(log)) for c in self.channels}
        self.imu_times: np.ndarray | None = None
        if params.sensor.rate_hz is not None:
            if any(u.name == "delay_s" for u in unknowns):
                raise FitError("--fit delay_s: with the IMU's rate given ([sensor] rate_hz) the log holds each IMU "
                               "sample over ticks, and the delay moves which sample is read, not its value: fit it "
                               "from a log of every sample (no [sensor] rate_hz), or hold it")
            rate, delay = params.sensor.rate_hz, params.sensor.delay_s
            j = np.floor((log.t - log.t[0] - delay) * rate + 1e-9).astype(int)
            first = np.flatnonzero((j >= 0) & np.r_[True, j[1:] != j[:-1]])
            if len(first) < MIN_SEGMENT:
                raise FitError(f"{log.path}: {len(first)} IMU samples at {rate:g} Hz ([sensor] rate_hz); a fit needs "
                               f"at least {MIN_SEGMENT}")
            self.rows["phi"], self.imu_times = first, log.t[0] + j[first] / rate
        self.measured = {c: log.outputs[c][self.rows[c]] for c in self.channels}
        given = dict(noise or {})
        self.sigma = {c: float(given.pop(c)) if c in given else noise_of(self.measured[c]) for c in self.channels}
        if given:
            raise FitError(f"--noise: {sorted(given)[0]!r} is not an output of this log "
                           f"(measured: {', '.join(self.channels)})")
        self.open_loop = log.input is not None
        self.segments = list(segments or [(0, len(log))])
        if max((u.segment for u in self.unknowns), default=-1) + 1 != len(self.segments):
            raise ValueError("the unknowns are not those of these segments")
        h = params.controller.dt
        self.h = h
        self.ticks, self.taus = [], []
        taus = log.torque(params)
        for a, b in self.segments:  # each stretch's control ticks, from its first sample to its last
            n = max(1, int(math.ceil((log.t[b - 1] - log.t[a] - 1e-9 * h) / h)))
            ticks = log.t[a] + h * np.arange(n + 1)
            self.ticks.append(ticks)
            if taus is not None:  # the input in force at each tick: the latest log sample at or before it
                j = np.searchsorted(log.t, ticks + 1e-9 * h, side="right") - 1
                self.taus.append(taus[np.clip(j, 0, len(taus) - 1)])
        self._index = {u.name: i for i, u in enumerate(self.unknowns)}
        self.z0 = np.array([u.start / u.scale for u in self.unknowns])
        self.lower = np.array([u.lower / u.scale for u in self.unknowns])
        self.upper = np.array([u.upper / u.scale for u in self.unknowns])
        self._plant: Plant | None = None
        self._plant_params: Params | None = None
        self._runs: OrderedDict[tuple, Trajectory] = OrderedDict()
        self._keep = 4 * len(self.segments) + 24  # a Jacobian's runs, for every segment
        self._jac: tuple[bytes, np.ndarray] | None = None
        self.runs = 0  # simulator runs made

    # --- from the scaled unknowns to a run ------------------------------------------------------------------
    def values(self, z: np.ndarray) -> dict[str, float]:
        return {u.name: float(zi) * u.scale for u, zi in zip(self.unknowns, z)}

    def run_params(self, v: Mapping[str, float]) -> Params:
        """The parameters in use with the fitted values (the IMU without noise: the model cannot know it)."""
        plant = {u.name: v[u.name] for u in self.unknowns if u.kind == "plant"}
        sensor: dict[str, Any] = {"noise_phi_rad": 0.0}
        if "delay_s" in v and not self.open_loop:
            sensor["delay_s"] = v["delay_s"]
        try:
            return self.params.replace(plant=plant, sensor=sensor)
        except ParameterError as exc:
            raise FitError(f"{self.simulator}: the fit reached a unicycle that is not physical ({exc}); narrow "
                           "--bounds") from None

    def nuisance(self, v: Mapping[str, float], base: str, k: int) -> float:
        """The value in ``v`` of nuisance ``base`` (e.g. ``phi0``) of segment ``k``."""
        return v[base if len(self.segments) == 1 else f"{base}[{k}]"]

    def rollout(self, v: Mapping[str, float], k: int = 0) -> Trajectory:
        """The simulator's run of segment ``k`` from its start in ``v`` with the parameters in ``v``."""
        params = self.run_params(v)
        start = (0.0, self.nuisance(v, "phi0", k), 0.0 if self.clamped else self.nuisance(v, "theta_dot0", k),
                 self.nuisance(v, "phi_dot0", k))
        key = (params, k, start)
        if key in self._runs:
            self._runs.move_to_end(key)
            return self._runs[key]
        if self._plant is None or self._plant_params != params:
            self.close()
            try:
                self._plant = make_plant(self.simulator, params, **self.options)
            except ValueError as exc:
                raise FitError(f"{self.simulator}: cannot build the plant at {self._describe(v)}: {exc}") from None
            self._plant_params = params
        n = len(self.ticks[k]) - 1
        scenario = _LogScenario(name="log", figure="", phi0_rad=start[1], control=True, clamped=self.clamped,
                                actuation=self.actuation, duration_s=n * self.h, start=start)
        controller = _Replay(self.taus[k], params.controller.torque_per_volt) if self.open_loop else None
        if self.open_loop:  # the replay reads no sensor
            params = dataclasses.replace(params, sensor=type(params.sensor)())
        try:
            traj = simulate(self._plant, scenario, params, controller=controller)
        except SimulationFailed as exc:
            raise FitError(f"{self.simulator}: the replay failed at {self._describe(v)}: {exc.reason} at "
                           f"t = {exc.t:.4f} s; narrow --bounds or check the log's input") from None
        self.runs += 1
        self._runs[key] = traj
        while len(self._runs) > self._keep:
            self._runs.popitem(last=False)
        return traj

    def _describe(self, v: Mapping[str, float]) -> str:
        return ", ".join(f"{u.name} = {v[u.name]:.6g}" for u in self.unknowns if u.fitted) or "the start"

    def predict(self, z: np.ndarray) -> dict[str, np.ndarray]:
        """Each output at the log's sample times, as the simulator predicts it."""
        v = self.values(z)
        delay = v.get("delay_s", self.params.sensor.delay_s)
        parts: dict[str, list[np.ndarray]] = {c: [] for c in self.channels}
        previous = None
        for k, (a, b) in enumerate(self.segments):
            traj, ticks = self.rollout(v, k), self.ticks[k]
            for c in self.channels:
                rows = self.rows[c]
                inside = (rows >= a) & (rows < b)
                t = self.log.t[rows[inside]]
                if c == "phi":
                    at = t - delay if self.imu_times is None else self.imu_times[inside]
                    phi = hermite(ticks, traj.phi, traj.phi_dot, at)
                    early = at < ticks[0]
                    if previous is not None and early.any():  # read before this stretch began: the last one's run
                        p_traj, p_ticks = previous
                        phi[early] = hermite(p_ticks, p_traj.phi, p_traj.phi_dot, at[early])
                    parts[c].append(phi)
                elif c == "theta":
                    parts[c].append(hermite(ticks, traj.theta, traj.theta_dot, t) + self.nuisance(v, "theta_zero", k))
                else:
                    parts[c].append(np.interp(t, ticks, traj.x) + self.nuisance(v, "x_zero", k))
            previous = (traj, ticks)
        return {c: np.concatenate(p) for c, p in parts.items()}

    def residual(self, z: np.ndarray) -> np.ndarray:
        pred = self.predict(np.asarray(z, dtype=float))
        return np.concatenate([(pred[c] - self.measured[c]) / self.sigma[c] for c in self.channels])

    def jacobian(self, z: np.ndarray, r0: np.ndarray | None = None) -> np.ndarray:
        """Forward differences of the residual at ``z`` (a step into the box at a bound); the last one kept."""
        z = np.asarray(z, dtype=float)
        if self._jac is not None and self._jac[0] == z.tobytes():
            return self._jac[1]
        r0 = self.residual(z) if r0 is None else r0
        J = np.empty((len(r0), len(z)))
        for i in range(len(z)):
            step = FD_STEP * max(1.0, abs(z[i]))
            if z[i] + step > self.upper[i]:
                step = -step
            zi = z.copy()
            zi[i] += step
            J[:, i] = (self.residual(zi) - r0) / step
        self._jac = (z.tobytes(), J)
        return J

    def step_bias(self, z: np.ndarray, r: np.ndarray, J: np.ndarray) -> np.ndarray | None:
        """What the engine's own step does to the estimates at the optimum ``z`` (scaled units): the suite's
        error estimate (:meth:`~unicycle_xval.core.plant.Plant.estimate_options`: the same engine with its
        resolution scaled by r, of order p) replayed once at ``z``, and the Gauss-Newton step that refits it,
        dz = -J^+ (r_r - r); the estimate at the engine's step is then off the step-free one by dz / (r^p - 1)
        (Richardson). None when the engine has no such estimate."""
        if self._plant is None:
            self.rollout(self.values(z))
        est = self._plant.estimate_options() if self._plant is not None else None
        order = get_simulator(self.simulator).order
        if est is None or not order:
            return None
        options, ratio = est
        with Problem(self.simulator, self.params, self.log, self.unknowns, actuation=self.actuation,
                     clamped=self.clamped, noise=self.sigma, options=options, segments=self.segments) as alt:
            r_alt = alt.residual(z)
        dz = -np.linalg.lstsq(J, r_alt - r, rcond=None)[0]
        return dz / (ratio ** order - 1)

    def insensitive(self, J: np.ndarray) -> list[tuple[Unknown, float]]:
        """The fitted parameters the residual does not depend on at ``J``, with their relative sensitivity."""
        norms = np.linalg.norm(J, axis=0)
        top = float(norms.max()) if norms.size else 0.0
        return [(u, float(n / top) if top > 0 else 0.0) for u, n in zip(self.unknowns, norms)
                if u.fitted and not n > INSENSITIVE * top]

    def why_insensitive(self, u: Unknown) -> str:
        """Why a log cannot see ``u``, in words: the rig, the input, or the simulator."""
        if self.clamped and u.name in WHEEL:
            return "the wheel is clamped, so the log does not depend on it"
        inp = self.log.input
        if inp is not None and np.ptp(inp) == 0:
            unit = "N m" if self.log.input_name == "tau" else "V"
            return f"the input {self.log.input_name} is constant ({inp[0]:g} {unit}) throughout and excites nothing"
        if u.name == "mu_tyre":
            return f"{self.simulator} has no tyre friction to fit (it rolls ideally)"
        if u.name == "delay_s" and "phi" not in self.channels:
            return "no pitch is measured"
        return "the log does not depend on it"

    def close(self) -> None:
        if self._plant is not None:
            self._plant.close()
            self._plant = None

    def __enter__(self) -> "Problem":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def problem_for(simulator: str, params: Params, log: Log, names: Sequence[str], *, actuation: str, clamped: bool,
                bounds: Mapping[str, tuple[float, float]] | None = None, noise: Mapping[str, float] | None = None,
                segment: float | None = None, options: Mapping[str, Any] | None = None) -> Problem:
    """The :class:`Problem` of fitting ``names`` to ``log`` on ``simulator``: the log's stretches
    (:func:`segments`, ``segment`` long) and their unknowns (:func:`unknowns`) made for it."""
    segs = segments(log, params, length=segment)
    unk = unknowns(params, names, log, clamped=clamped, bounds=bounds, segments=segs)
    return Problem(simulator, params, log, unk, actuation=actuation, clamped=clamped, noise=noise, options=options,
                   segments=segs)
