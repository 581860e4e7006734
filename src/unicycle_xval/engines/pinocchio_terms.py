"""Pinocchio's equations of motion of a URDF, projected onto (theta, phi): an independent, term-level check of
``models/unicycle.urdf`` (or any URDF of that structure) that no simulator's adapter stands between.

:func:`urdf_terms` loads the file with ``pinocchio.buildModelFromUrdf`` (fixed base: the link ``world``), evaluates
its joint-space terms at the state's joint coordinates (:mod:`unicycle_xval.engines.planar`: ``slide_x`` = rw theta,
``slide_z`` = 0, ``pitch`` = phi, ``wheel_hinge`` = theta - phi) and projects them through the rolling Jacobian:

- M: ``crba``, which fills only the upper triangle (symmetrised here);
- C: ``nonLinearEffects`` (C(q, v) v + g) minus ``computeGeneralizedGravity`` (g), both on the left-hand side;
- G: ``computeGeneralizedGravity``, with the model's gravity set to (0, 0, -g) from the parameters.

A URDF ``continuous`` joint is Pinocchio's unbounded revolute joint, two position coordinates (cos, sin): the
configuration is ``pinocchio.integrate(model, pinocchio.neutral(model), joint_coordinates)``. Pinocchio does not
model friction or the URDF's ``<transmission>``, so the terms' D and B are None.

Pinocchio is imported when a function here is first called, so the package imports without it.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from . import planar
from ..core.params import DEFAULT
from ..core.plant import DynamicsTerms


@functools.lru_cache(maxsize=8)
def _model(path: str, mtime_ns: int, size: int) -> tuple[Any, Any, np.ndarray]:
    """(model, data, index of each planar joint's velocity coordinate) for the URDF at ``path``; cached per file
    version."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(path)
    names = list(model.names)[1:]  # [0] is the universe
    if sorted(names) != sorted(planar.JOINTS):
        raise ValueError(f"{path}: Pinocchio finds the joints {', '.join(names) or 'none'}, not the suite's "
                         f"{', '.join(planar.JOINTS)}")
    order = np.array([model.joints[model.getJointId(j)].idx_v for j in planar.JOINTS])
    if sorted(model.joints[model.getJointId(j)].nv for j in planar.JOINTS) != [1, 1, 1, 1]:
        raise ValueError(f"{path}: every one of the joints {', '.join(planar.JOINTS)} must have one degree of "
                         "freedom")
    return model, model.createData(), order


def load(path: str | os.PathLike) -> tuple[Any, Any, np.ndarray]:
    """Pinocchio's model and data of the URDF ``path`` and where each of ``planar.JOINTS`` sits in its velocity
    vector (cached until the file changes)."""
    file = Path(path).resolve()
    stat = file.stat()
    return _model(str(file), stat.st_mtime_ns, stat.st_size)


def urdf_terms(path: str | os.PathLike, state: Sequence[float] | np.ndarray, *, rw: float,
               g: float = DEFAULT.plant.g) -> DynamicsTerms:
    """Pinocchio's M, C and G of the URDF ``path`` at ``state`` = (theta, phi, theta_dot, phi_dot), rolling with
    tyre radius ``rw`` [m] under gravity ``g`` [m/s^2], in (theta, phi) (D and B: None, see the module)."""
    import pinocchio as pin

    model, data, order = load(path)
    model.gravity.linear = np.array([0.0, 0.0, -float(g)])  # Pinocchio's default is -9.81: set it, always
    jac = np.zeros((model.nv, 2))
    jac[order] = planar.rolling_jacobian(rw)
    state = np.asarray(state, dtype=float)
    v = jac @ state[2:4]
    q = pin.integrate(model, pin.neutral(model), jac @ state[:2])
    upper = pin.crba(model, data, q)
    mass = np.triu(upper) + np.triu(upper, 1).T
    gravity = pin.computeGeneralizedGravity(model, data, q).copy()
    bias = pin.nonLinearEffects(model, data, q, v) - gravity
    return planar.project(jac, mass, bias, gravity)


def term_differences(got: DynamicsTerms, want: DynamicsTerms, *, floor: float = 1.0) -> Mapping[str, float]:
    """Each term's largest difference relative to the term's size, max |got - want| / max(floor, max |want|), for
    the terms both give (M, C, G, and D and B where neither is None); ``floor`` [SI units of the term] keeps a
    term that is ~0 at this state (C at rest) from turning round-off into a large ratio."""
    out = {}
    for name in DynamicsTerms._fields:
        a, b = getattr(got, name), getattr(want, name)
        if a is None or b is None:
            continue
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        out[name] = float(np.max(np.abs(a - b)) / max(floor, float(np.max(np.abs(b)))))
    return out
