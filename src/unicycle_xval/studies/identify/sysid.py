"""MuJoCo's route: the same problem through ``mujoco.sysid``, the system-identification toolbox MuJoCo ships
(mujoco >= 4.2, ``pip install "mujoco[sysid]"``).

What of it is used: its parameters (:class:`mujoco.sysid.Parameter` in a :class:`~mujoco.sysid.ParameterDict`:
nominal value, bounds, the vector the optimiser sees), its optimiser (:func:`mujoco.sysid.optimize` with
``optimizer="mujoco"``: :func:`mujoco.minimize.least_squares`, MuJoCo's own Levenberg-Marquardt with its own
finite-difference Jacobian, batched over columns) and its confidence intervals
(:func:`mujoco.sysid.calculate_intervals`, kept next to the suite's in ``Fit.extra``). What is not: its rollout
and default residual. They resample the control linearly at the model's step, which smears the torque a discrete
controller holds from tick to tick, and a rollout starts from a recorded full physics state, where the suite's
residual fits the log's start, the sensors' zeros and the IMU's delay, and steps the hub's stick-slip friction in
Python. So the residual handed to the optimiser is :meth:`~.problem.Problem.residual` on the ``mujoco`` plant: the
two routes minimise one function with two optimisers, and agree to the optimisers' tolerance.
"""

from __future__ import annotations

import io
import time

import numpy as np

from .fit import Fit, summarise
from .problem import FitError, Problem


def available() -> str | None:
    """None when ``mujoco.sysid`` can be used, else why not (one line)."""
    try:
        from mujoco import sysid
    except ImportError as exc:  # pragma: no cover - mujoco is a dependency
        return f"mujoco.sysid cannot be imported ({exc})"
    if not hasattr(sysid, "optimize"):
        return ("mujoco.sysid is missing its optional dependencies: pip install \"mujoco[sysid]\" "
                "(mujoco >= 4.2)")
    return None


def fit_sysid(problem: Problem, *, max_iterations: int = 60) -> Fit:
    """The fit by ``mujoco.sysid.optimize`` (see the module docstring); ``problem`` on a MuJoCo plant."""
    why = available()
    if why is not None:
        raise FitError(f"{problem.simulator} (mujoco.sysid): {why}")
    from mujoco import sysid

    params = sysid.ParameterDict()
    for u, z0, lo, hi in zip(problem.unknowns, problem.z0, problem.lower, problem.upper):
        params.add(sysid.Parameter(u.name, z0, lo, hi))

    def residual_fn(x, _params):  # mujoco.minimize asks for columns of candidates at once for its Jacobian
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            return [problem.residual(x)], [], []
        return [np.column_stack([problem.residual(col) for col in x.T])], [], []

    start, runs0 = time.perf_counter(), problem.runs
    # optimize's own verbose is not passed on to mujoco.minimize, which prints each iteration to ``output``
    best, result = sysid.optimize(params, residual_fn, optimizer="mujoco", verbose=False,
                                  max_iters=max_iterations, output=io.StringIO())
    z = np.asarray(best.as_vector(), dtype=float)
    fit = summarise(problem, z, route="mujoco.sysid", runs=problem.runs - runs0,
                    seconds=time.perf_counter() - start, converged=True, message="mujoco.minimize.least_squares")
    J = getattr(result, "jac", None)
    if J is not None and np.size(J):
        _, half = sysid.calculate_intervals([problem.residual(z)], np.asarray(J, dtype=float))
        fit.extra["sysid_half_width"] = {u.name: float(h) * u.scale
                                         for u, h in zip(problem.unknowns, half) if u.fitted}
    return fit
