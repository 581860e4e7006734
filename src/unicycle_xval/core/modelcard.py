"""Model cards: what a model file really holds, read back from the compiled engine model, next to the reference.

A user's model file (``--mjcf``, ``--urdf``) is the thing under test and is simulated as written. Its card says,
before anything runs, which planar parameters the engine will use (``extracted``: the ``[plant]`` keys of the
parameter file and a few more), how they differ from the reference's (``differences``), what the analytic model
cannot represent (``not_representable``: a centre of mass off the frame axis, armature, dry friction other than the hub's, ...), what
the suite imposes (``imposed``: the step and integrator, the initial state, the controller's torque, ...), and the
file's sha256.

The engines hand :func:`planar_parameters` the rigid parts of the frame and of the wheel (each body welded to
them included: an extra body is lumped in), the axle and hinge positions and the damping matrix in (theta, phi),
all at the reference configuration (every joint at 0: upright, x = 0); this module does the rest.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .params import PlantParams

#: The [plant] keys a model file determines (k_tau is the motor's, not the plant's geometry). ``hub_coulomb_Nm`` is
#: the hub's dry friction (MJCF frictionloss on wheel_hinge, URDF <dynamics friction> on it).
PLANT_KEYS: tuple[str, ...] = ("rw", "rf", "mw", "mf", "If", "Iw", "mu_phi", "mu_theta", "g", "mu_tyre",
                               "hub_coulomb_Nm")
#: What a model file's one dry-friction value implies for the [plant] keys it cannot hold: the static friction equal
#: to the kinetic, and no cogging (the engines simulate a user's file as written).
AS_WRITTEN: dict[str, Any] = {"hub_static_Nm": None, "cogging_Nm": 0.0}
#: Relative size below which a number is the same as the reference's, or an offset is zero (round-off of a
#: parsed decimal and of the engines' own sums is ~1e-15).
SAME = 1e-9


@dataclass(frozen=True)
class Part:
    """One rigid body: mass [kg], centre of mass [m] and inertia about it [kg m^2], in world axes."""

    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray


def _group(parts: Sequence[Part]) -> tuple[float, np.ndarray, np.ndarray]:
    """Total mass, centre of mass, and inertia about the centre of mass of rigidly joined parts."""
    mass = sum(p.mass for p in parts)
    com = sum((p.mass * p.com for p in parts), np.zeros(3)) / mass if mass > 0 else np.zeros(3)
    inertia = np.zeros((3, 3))
    for p in parts:
        d = p.com - com
        inertia += p.inertia + p.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


def about_y(inertia: np.ndarray, mass: float, com: np.ndarray, point: np.ndarray) -> float:
    """Inertia about the y axis through ``point`` [kg m^2] of a body with ``inertia`` about its ``com``."""
    d = com - point
    return float(inertia[1, 1] + mass * (d[0] ** 2 + d[2] ** 2))


def planar_parameters(frame: Sequence[Part], wheel: Sequence[Part], *, axle: np.ndarray, hinge: np.ndarray,
                      rw: float, damping: np.ndarray, gravity: np.ndarray,
                      rolling_radius: float | None = None) -> tuple[dict[str, Any], list[str]]:
    """The planar parameters (the ``[plant]`` keys and extras) of a two-body unicycle, and what in it the analytic
    model cannot represent.

    ``axle`` is where the frame pivots (the ``pitch`` joint), ``hinge`` where the wheel turns; ``rw`` the tyre's
    radius; ``damping`` the 2x2 viscous matrix D in ``D (theta_dot, phi_dot)``; ``gravity`` the acceleration
    vector; ``rolling_radius`` the radius of an ideal rolling constraint, where the model has one.
    """
    notes: list[str] = []
    mf, cf, i_f = _group(frame)
    mw, cw, i_w = _group(wheel)
    rf = float(cf[2] - axle[2])
    extracted: dict[str, Any] = {
        "rw": float(rw), "rf": rf, "mw": mw, "mf": mf,
        "If": about_y(i_f, mf, cf, cf), "Iw": about_y(i_w, mw, cw, hinge),
        "mu_phi": float(damping[1, 1]), "mu_theta": float(damping[0, 0]), "g": float(-gravity[2]),
        "frame_com_x_m": float(cf[0] - axle[0]), "wheel_com_offset_m": float(np.linalg.norm((cw - hinge)[[0, 2]])),
        "hinge_offset_m": float(np.linalg.norm((hinge - axle)[[0, 2]])),
    }
    scale = max(abs(rw), abs(rf), 1e-3)
    if abs(extracted["frame_com_x_m"]) > SAME * scale:
        notes.append(f"the frame's centre of mass is {extracted['frame_com_x_m'] * 1e3:+.4g} mm off its axis in x "
                     "(the analytic model has it on the line through the axle)")
    if extracted["wheel_com_offset_m"] > SAME * scale:
        notes.append(f"the wheel's centre of mass is {extracted['wheel_com_offset_m'] * 1e3:.4g} mm off the axle")
    if extracted["hinge_offset_m"] > SAME * scale:
        notes.append(f"the wheel's hinge is {extracted['hinge_offset_m'] * 1e3:.4g} mm from the frame's pivot")
    if abs(gravity[0]) > SAME * abs(gravity[2]) or abs(gravity[1]) > SAME * abs(gravity[2]):
        notes.append(f"gravity ({', '.join(f'{g:g}' for g in gravity)}) m/s^2 is not along -z")
    off = max(abs(damping[0, 1]), abs(damping[1, 0]))
    if off > SAME * max(abs(damping[0, 0]), abs(damping[1, 1]), 1e-12):
        notes.append(f"the damping couples theta and phi (D[theta,phi] = {damping[0, 1]:.4g}, "
                     f"D[phi,theta] = {damping[1, 0]:.4g} N m s/rad; e.g. damping on wheel_hinge, the wheel's "
                     "angle relative to the frame): the analytic model damps the absolute rates only")
    if rolling_radius is not None:
        extracted["rolling_radius_m"] = float(rolling_radius)
        if abs(rolling_radius - rw) > SAME * rw:
            notes.append(f"the ideal rolling constraint rolls on a radius of {rolling_radius:.6g} m, the tyre is "
                         f"{rw:.6g} m: the ideal-rolling and the contact simulators disagree with each other")
    return extracted, notes


def sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass
class ModelCard:
    """What one model file holds, for one engine; see the module docstring."""

    file: str
    sha256: str
    engine: str
    extracted: dict[str, Any]
    reference: dict[str, float]
    differences: list[dict[str, Any]] = field(default_factory=list)
    not_representable: list[str] = field(default_factory=list)
    imposed: list[str] = field(default_factory=list)

    @classmethod
    def build(cls, file: str | Path, engine: str, extracted: dict[str, Any], notes: list[str], imposed: list[str],
              reference: PlantParams) -> "ModelCard":
        ref = {k: float(getattr(reference, k)) for k in PLANT_KEYS}
        differences = []
        for key in PLANT_KEYS:
            model, want = float(extracted[key]), ref[key]
            if abs(model - want) > SAME * max(abs(want), 1e-12):
                rel = (model - want) / want if want != 0 else math.inf
                differences.append({"key": key, "model": model, "reference": want, "relative": rel})
        return cls(str(file), sha256(file), engine, extracted, ref, differences, list(notes), list(imposed))

    @property
    def representable(self) -> bool:
        return not self.not_representable

    def reference_plant(self, base: PlantParams) -> PlantParams:
        """``base`` with every [plant] key the file determines taken from the file, and the hub's static friction
        and cogging as the file implies them (:data:`AS_WRITTEN`) (``--reference-from-model``)."""
        return replace(base, **{k: float(self.extracted[k]) for k in PLANT_KEYS}, **AS_WRITTEN)

    def to_json(self) -> dict[str, Any]:
        return {"file": self.file, "sha256": self.sha256, "engine": self.engine, "extracted": self.extracted,
                "reference": self.reference, "differences": self.differences,
                "not_representable": self.not_representable, "imposed": self.imposed}

    def text(self) -> str:
        """The card as a terminal reads it."""
        lines = [f"model card: {self.file} ({self.engine})", f"sha256: {self.sha256}", "",
                 f"{'key':20s} {'model':>14s} {'reference':>14s}  difference"]
        diffs = {d["key"]: d for d in self.differences}
        for key, value in self.extracted.items():
            ref = self.reference.get(key)
            mark = f"  {diffs[key]['relative']:+.2%}" if key in diffs else ""
            ref_text = f"{ref:14.6g}" if ref is not None else f"{'':14s}"
            lines.append(f"{key:20s} {value:14.6g} {ref_text}{mark}")
        lines += ["", "not representable by the analytic model:"]
        lines += [f"  - {n}" for n in self.not_representable] or ["  (nothing)"]
        lines += ["", "imposed by the suite:"] + [f"  - {i}" for i in self.imposed]
        return "\n".join(lines) + "\n"
