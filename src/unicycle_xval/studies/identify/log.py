"""A log to identify the unicycle from: what a CSV must hold, read and checked, and synthetic logs with known truth.

**The log's columns** (a header line, then one row per sample; extra columns are ignored, so a trajectory CSV
that ``compare`` writes is a log too):

======  ======  ==================================================================================================
name    unit    what
======  ======  ==================================================================================================
t       s       the sample's time; strictly increasing, any rate (need not be the controller's), any start
phi     rad     the frame's pitch as the IMU read it (required)
theta   rad     the wheel's absolute angle (optional: an encoder on the wheel)
x       m       the axle's position (optional)
tau     N m     the motor torque applied from this sample until the next (optional)
u       V       the motor command, when there is no ``tau`` (``tau = tau_full_scale / u_max * u``)
======  ======  ==================================================================================================

A name may carry its unit in brackets, ``phi [rad]``; a different unit is refused (no conversions guessed). A log
with ``tau`` or ``u`` is replayed **open loop** (the input as applied: the noise the controller saw is already in
it); a log with neither is replayed **closed loop** through the controller of the parameters in use.

Every problem with the file is a :class:`LogError` whose message is one line naming the file and the reason (a
missing column, times that repeat or go back, a value that is not a finite number, a file that is not a CSV).
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from ...core.params import Params

#: column -> unit
UNITS: dict[str, str] = {"t": "s", "phi": "rad", "theta": "rad", "x": "m", "tau": "N m", "u": "V"}
#: the measured outputs a fit compares, in this order
OUTPUTS = ("phi", "theta", "x")
#: a log needs at least this many samples (and more than the unknowns of the fit)
MIN_SAMPLES = 20

_NAME = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[\s*([^\]]*?)\s*\])?\s*$")


class LogError(ValueError):
    """A log that cannot be used: one line naming the file and why."""


@dataclass(frozen=True, eq=False)
class Log:
    """A checked log: sample times, the measured outputs present, and the input (if any)."""

    path: str
    t: np.ndarray  # [s], strictly increasing
    outputs: Mapping[str, np.ndarray]  # "phi" always; "theta", "x" when measured
    input_name: str | None = None  # "tau" or "u", None: replay closed loop
    input: np.ndarray | None = None
    ignored: tuple[str, ...] = field(default=())  # columns present but not used

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def torque(self, params: Params) -> np.ndarray | None:
        """The input as motor torque [N m] (``u`` through the parameters' volts-to-torque map)."""
        if self.input is None:
            return None
        return self.input if self.input_name == "tau" else self.input * params.controller.torque_per_volt


def _column(path: str, raw: str, index: int) -> str:
    m = _NAME.match(raw)
    if not m:
        raise LogError(f"{path}: header column {index + 1} {raw!r} is not a column name (expected names such as "
                       f"{', '.join(UNITS)})")
    name, unit = m.group(1), m.group(2)
    if unit is not None and name in UNITS and unit.replace(" ", "") != UNITS[name].replace(" ", ""):
        raise LogError(f"{path}: column {name!r} is in [{unit}], expected [{UNITS[name]}] (no conversion is guessed)")
    return name


def read_log(path: str | Path) -> Log:
    """The log in the CSV ``path``, checked; :class:`LogError` (one line) otherwise."""
    where = str(path)
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise LogError(f"{where}: log not found") from None
    except OSError as exc:
        raise LogError(f"{where}: cannot read the log ({exc.__class__.__name__}: {exc})") from None
    if b"\0" in raw[:4096]:
        raise LogError(f"{where}: not a CSV file (binary content)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise LogError(f"{where}: not a CSV file (not UTF-8 text)") from None
    rows = [r for r in csv.reader(text.splitlines()) if any(cell.strip() for cell in r)]
    if not rows:
        raise LogError(f"{where}: the log is empty")
    if len(rows[0]) < 2:
        raise LogError(f"{where}: not a CSV file with a header (one column; expected t, phi and others "
                       "separated by commas)")
    names = [_column(where, cell, i) for i, cell in enumerate(rows[0])]
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise LogError(f"{where}: column {name!r} appears twice")
        seen.add(name)
    for needed in ("t", "phi"):
        if needed not in seen:
            raise LogError(f"{where}: no column {needed!r} [{UNITS[needed]}] (columns: {', '.join(names)}; "
                           "see the log format in docs/identify.md)")
    used = [n for n in names if n in UNITS and not (n == "u" and "tau" in seen)]
    index = {n: names.index(n) for n in used}
    data = {n: np.empty(len(rows) - 1) for n in used}
    for r, row in enumerate(rows[1:], start=2):
        if len(row) != len(names):
            raise LogError(f"{where}: line {r} has {len(row)} fields, the header {len(names)}")
        for n in used:
            cell = row[index[n]].strip()
            try:
                value = float(cell)
            except ValueError:
                raise LogError(f"{where}: line {r}, column {n!r}: {cell!r} is not a number") from None
            if not math.isfinite(value):
                raise LogError(f"{where}: line {r}, column {n!r}: {cell!r} is not a finite number")
            data[n][r - 2] = value
    t = data["t"]
    if len(t) < MIN_SAMPLES:
        raise LogError(f"{where}: {len(t)} samples; a fit needs at least {MIN_SAMPLES}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        j = int(np.argmax(steps <= 0))
        what = "repeats" if steps[j] == 0 else "goes back"
        raise LogError(f"{where}: the time {what} at line {j + 3} (t = {t[j + 1]!r} s after {t[j]!r} s): times must "
                       "increase strictly")
    inp = "tau" if "tau" in data else "u" if "u" in data else None
    return Log(path=where, t=t, outputs={n: data[n] for n in OUTPUTS if n in data}, input_name=inp,
               input=None if inp is None else data[inp],
               ignored=tuple(n for n in names if n not in used))


def log_csv_text(t: np.ndarray, outputs: Mapping[str, np.ndarray], input_name: str | None = None,
                 input: np.ndarray | None = None) -> str:
    """The CSV text of a log (units in the header), every float written to round-trip exactly."""
    cols: list[tuple[str, np.ndarray]] = [("t", t)] + [(n, outputs[n]) for n in OUTPUTS if n in outputs]
    if input_name is not None and input is not None:
        cols.append((input_name, input))
    head = ",".join(f"{n} [{UNITS[n]}]" for n, _ in cols)
    lines = [head] + [",".join(repr(float(v)) for v in row) for row in zip(*(c for _, c in cols))]
    return "\n".join(lines) + "\n"


def measure(values: np.ndarray, *, noise: float, quantum: float, rng: np.random.Generator) -> np.ndarray:
    """A sensor's reading of ``values``: white Gaussian noise of standard deviation ``noise``, then rounding to
    the nearest multiple of ``quantum`` (0: none)."""
    out = values + (rng.normal(0.0, noise, len(values)) if noise > 0 else 0.0)
    return quantum * np.floor(out / quantum + 0.5) if quantum > 0 else out


def hermite(t: np.ndarray, y: np.ndarray, dy: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The piecewise cubic Hermite interpolant of samples ``y`` and rates ``dy`` at times ``t``, evaluated at
    ``at`` (cubic extrapolation of the end intervals outside ``t``)."""
    i = np.clip(np.searchsorted(t, at, side="right") - 1, 0, len(t) - 2)
    h = t[i + 1] - t[i]
    s = (at - t[i]) / h
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * y[i] + (s3 - 2 * s2 + s) * h * dy[i] + (-2 * s3 + 3 * s2) * y[i + 1]
            + (s3 - s2) * h * dy[i + 1])


def coarse_input(log: Log, params: Params) -> str | None:
    """A warning when the log samples its input more coarsely than the controller acts (the replay holds each
    logged value until the next sample, which a discrete controller did not) or more finely (the replay takes the
    value at each tick), else None."""
    if log.input is None:
        return None
    step = float(np.median(np.diff(log.t)))
    if step < params.controller.dt / 1.5:
        return (f"the log samples its input every {step * 1e3:.3g} ms, finer than the controller's "
                f"{params.controller.dt * 1e3:.3g} ms: the replay holds the value in force at each control tick "
                "(a rig whose controller acts that often needs --params with its rate)")
    if step <= 1.5 * params.controller.dt:
        return None
    return (f"the log samples its input every {step * 1e3:.3g} ms, the controller acts every "
            f"{params.controller.dt * 1e3:.3g} ms: the replay holds each logged input until the next sample; if "
            "the rig's controller changed it in between, no parameters will explain the log (log at the "
            "controller's rate)")


def with_controller_input(log: Log, params: Params, controller: str = "pd") -> Log:
    """``log`` with the torque its controller applied, reconstructed: the controller of ``params`` (``pd`` by
    default) run on the log's own pitch, one sample per control tick. Valid when the logged pitch is what the
    controller read (a rig logging its controller's input); the log can then be replayed open loop, so that its
    noise is measurement noise only. :class:`LogError` when the log has an input already or is not sampled at
    the controller's ticks."""
    from ...core.controller import make_controller

    if log.input is not None:
        raise LogError(f"{log.path}: --input-from-controller: the log has its input ({log.input_name}) already")
    steps = np.diff(log.t)
    h = params.controller.dt
    if np.max(np.abs(steps - h)) > 1e-6 * h:
        raise LogError(f"{log.path}: --input-from-controller: the log must hold one sample per control tick "
                       f"({h * 1e3:.6g} ms); its samples are {np.min(steps) * 1e3:.6g}-{np.max(steps) * 1e3:.6g} ms "
                       "apart")
    ctrl = make_controller(controller, params)
    if getattr(ctrl, "needs_state", False):
        raise LogError(f"{log.path}: --input-from-controller: the controller {controller!r} needs the whole state, "
                       "which a log does not hold")
    phi = log.outputs["phi"].tolist()
    ctrl.reset(phi[0])
    taus = np.array([ctrl.update(p)[1] for p in phi])
    return Log(log.path, log.t, log.outputs, "tau", taus, log.ignored)
