"""One simulator's fit of a log: nonlinear least squares on :class:`~.problem.Problem`'s residual, and what the
optimum says: the estimates with confidence intervals, their correlations, and which parameters the log can
and cannot identify.

**Route** ``scipy``: :func:`scipy.optimize.least_squares` (the dogbox trust region, with bounds: on these small
problems it converges in a third of the evaluations of the default "trf") with the problem's own
forward-difference Jacobian (:meth:`~.problem.Problem.jacobian`); the MuJoCo route through ``mujoco.sysid`` is
:mod:`.sysid`. Both end in :func:`summarise`.

**Intervals**: from the Jacobian J of the residual at the optimum (every unknown, nuisances included), the
covariance is s^2 (J^T J)^-1 with s^2 = r^T r / (n - p) (the residual's own variance: the noise's, when the model
explains the log), and a parameter's 95 % statistical interval is its estimate +- t_{n-p, 0.975} sqrt(cov_ii)
(Student's t; the linearisation about the optimum is what Gauss-Newton confidence intervals are). An engine's
step biases what it estimates (a first-order engine at the suite's step moves If by ~0.5 % on a 1 s log): that
part is measured at the optimum (:meth:`~.problem.Problem.step_bias`, the suite's error estimate) and added to
the half-width, as the tolerances add an engine's own error to a bar; the interval a verdict uses is that one.
A parameter at a bound has no such interval (said so). **Identifiability**: the condition number of J with each
column scaled to unit length (the sensitivity matrix; 1 when every unknown moves the residual in its own
direction, large when the log sees only combinations), each parameter's relative sensitivity (its column's
length over the largest), and the pairs whose correlation exceeds :data:`CONFOUNDED`. **Explained**: the
residual's root mean square in units of each channel's noise (about 1 when the model explains the log; above
:func:`unexplained_above`, it does not).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
import scipy.stats

from .problem import Problem

#: the confidence level of the intervals
LEVEL = 0.95
#: two parameters whose estimates correlate beyond this are confounded: the log sees mostly their combination
CONFOUNDED = 0.95
#: a channel's residual is not explained by the model when its rms in units of the channel's noise is above
#: 1 + UNEXPLAINED / sqrt(n) (n samples): both the rms and the noise estimate spread by ~1/sqrt(n) relatively,
#: so six of that is far outside chance (1.19 at 1000 samples; measured 0.94-1.06 on the suite's synthetic logs)
UNEXPLAINED = 6.0


def unexplained_above(samples: int) -> float:
    """The rms / noise above which a channel of ``samples`` samples is not explained (see :data:`UNEXPLAINED`)."""
    return 1.0 + UNEXPLAINED / math.sqrt(max(1, samples))


@dataclass
class Estimate:
    name: str
    unit: str
    start: float
    value: float
    half_width: float  # of the 95 % interval; inf when the log cannot bound it
    lower: float
    upper: float
    sensitivity: float  # the length of its column of the sensitivity matrix over the largest
    at_bound: bool = False
    step_bias: float = 0.0  # the engine's step's part of the estimate (estimate - the step-free one)

    @property
    def engine_half_width(self) -> float:
        """The statistical half-width plus the step's bias: the interval of what this engine can say."""
        return self.half_width + abs(self.step_bias)

    @property
    def interval(self) -> tuple[float, float]:
        return self.value - self.engine_half_width, self.value + self.engine_half_width

    def covers(self, truth: float) -> bool:
        lo, hi = self.interval
        return lo <= truth <= hi


@dataclass
class Fit:
    """What one simulator's fit found (see the module docstring)."""

    simulator: str
    route: str
    estimates: list[Estimate]  # the fitted parameters
    nuisances: dict[str, float]  # the start and the sensors' zeros
    correlation: np.ndarray  # of the fitted parameters
    condition: float  # of the sensitivity matrix (every unknown)
    rms: dict[str, float]  # the residual's rms per channel, in the channel's unit
    sigma: dict[str, float]  # the noise per channel used as its weight
    samples: int
    runs: int  # simulator runs the fit took
    seconds: float
    converged: bool
    message: str
    times: dict[str, np.ndarray] = field(repr=False, default_factory=dict)  # each output's compared samples [s]
    measured: dict[str, np.ndarray] = field(repr=False, default_factory=dict)
    predicted: dict[str, np.ndarray] = field(repr=False, default_factory=dict)
    extra: dict = field(default_factory=dict)  # the route's own figures (e.g. mujoco.sysid's intervals)

    def estimate(self, name: str) -> Estimate:
        return next(e for e in self.estimates if e.name == name)

    @property
    def normalised_rms(self) -> dict[str, float]:
        return {c: self.rms[c] / self.sigma[c] for c in self.rms}

    @property
    def explained(self) -> bool:
        return all(v <= unexplained_above(len(self.measured.get(c, ())) or self.samples)
                   for c, v in self.normalised_rms.items())

    def confounded(self) -> list[tuple[str, str, float]]:
        names = [e.name for e in self.estimates]
        out = []
        for i in range(len(names)):
            for j in range(i + 1, len(names)):
                c = float(self.correlation[i, j])
                if abs(c) > CONFOUNDED:
                    out.append((names[i], names[j], c))
        return out


def covariance(J: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, float]:
    """The unknowns' covariance s^2 (J^T J)^-1 (a pseudo-inverse: a direction the log does not see gets an
    infinite variance) and s^2."""
    n, p = J.shape
    s2 = float(r @ r) / max(1, n - p)
    U, sv, Vt = np.linalg.svd(J, full_matrices=False)
    tiny = sv <= sv.max() * 1e-12 if sv.size else sv
    inv = np.where(tiny, 0.0, 1.0 / np.where(tiny, 1.0, sv) ** 2)
    cov = (Vt.T * inv) @ Vt * s2
    if np.any(tiny):  # a direction with no sensitivity: every unknown it touches is unbounded
        blind = np.abs(Vt[tiny]).max(axis=0) > 1e-8
        cov[blind, :] = np.inf
        cov[:, blind] = np.inf
    return cov, s2


def condition(J: np.ndarray) -> float:
    """The condition number of ``J`` with each column scaled to unit length."""
    norms = np.linalg.norm(J, axis=0)
    if not np.all(norms > 0):
        return math.inf
    sv = np.linalg.svd(J / norms, compute_uv=False)
    return float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf


def summarise(problem: Problem, z: np.ndarray, *, route: str, runs: int, seconds: float, converged: bool,
              message: str, J: np.ndarray | None = None) -> Fit:
    """The :class:`Fit` at the optimum ``z`` (the Jacobian there is computed when not given)."""
    r = problem.residual(z)
    J = problem.jacobian(z, r) if J is None else J
    cov, _ = covariance(J, r)
    dof = max(1, len(r) - len(z))
    tq = float(scipy.stats.t.ppf(0.5 + LEVEL / 2, dof))
    norms = np.linalg.norm(J, axis=0)
    top = float(norms.max()) if norms.size else 1.0
    fitted = [i for i, u in enumerate(problem.unknowns) if u.fitted]
    bias = problem.step_bias(z, r, J)
    estimates = []
    for i in fitted:
        u = problem.unknowns[i]
        at_bound = bool(z[i] <= problem.lower[i] * (1 + 1e-9) + 1e-12 or z[i] >= problem.upper[i] * (1 - 1e-9))
        var = cov[i, i]
        half = math.inf if at_bound or not math.isfinite(var) else tq * math.sqrt(max(var, 0.0)) * u.scale
        estimates.append(Estimate(u.name, u.unit, u.start, float(z[i]) * u.scale, half, u.lower, u.upper,
                                  float(norms[i] / top) if top > 0 else 0.0, at_bound,
                                  0.0 if bias is None else float(bias[i]) * u.scale))
    sub = cov[np.ix_(fitted, fitted)]
    d = np.sqrt(np.abs(np.diag(sub)))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = sub / np.outer(d, d)
    corr = np.where(np.isfinite(corr), corr, np.nan)
    np.fill_diagonal(corr, 1.0)
    pred = problem.predict(z)
    rms = {c: float(np.sqrt(np.mean((pred[c] - problem.measured[c]) ** 2))) for c in problem.channels}
    v = problem.values(z)
    return Fit(problem.simulator, route, estimates, {u.name: v[u.name] for u in problem.unknowns if not u.fitted},
               corr, condition(J), rms, dict(problem.sigma), len(problem.log), runs, seconds, converged, message,
               times={c: problem.log.t[problem.rows[c]] for c in problem.channels},
               measured=dict(problem.measured), predicted=pred)


def fit_scipy(problem: Problem, *, max_evaluations: int = 60) -> Fit:
    """The fit by :func:`scipy.optimize.least_squares` (see the module docstring)."""
    start, runs0 = time.perf_counter(), problem.runs
    res = scipy.optimize.least_squares(problem.residual, problem.z0, jac=lambda z: problem.jacobian(z),
                                       bounds=(problem.lower, problem.upper), method="dogbox", x_scale=1.0,
                                       xtol=1e-7, ftol=1e-9, gtol=1e-10, max_nfev=max_evaluations)
    return summarise(problem, res.x, route="scipy", runs=problem.runs - runs0,
                     seconds=time.perf_counter() - start, converged=res.status > 0, message=res.message)
