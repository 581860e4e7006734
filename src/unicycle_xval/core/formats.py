"""The model-file formats a simulator can take: one row per format.

A row says everything the command line, the pytest plugin, the conformance matrix and ``model-card`` need: the flag
(``--mjcf``; ``--xval-mjcf`` in the plugin), the file suffixes that name it, the plant option it sets on the
simulators that take it, the shipped model it must be read like (its names) and the engine that reads it. The
simulators that take a format are the registry rows whose ``model_file`` is its flag
(:func:`unicycle_xval.core.simulators.model_file_flags`); each of their plants reads the file
(:meth:`~unicycle_xval.core.plant.Plant.model_card`).

Adding a format is one row here and an adapter that reads it (a plant option named by ``option`` and a
``model_card``); every flag and the conformance matrix follow.
"""

from __future__ import annotations

import os
from dataclasses import dataclass


@dataclass(frozen=True)
class ModelFormat:
    """One model-file format: ``flag`` (``mjcf``), its ``name`` (``MJCF``), the ``suffixes`` that name it, the plant
    ``option`` it sets, the ``stock`` model shipped in ``models/`` whose names a user's file must use, and the
    ``engine`` that reads it."""

    flag: str
    name: str
    suffixes: tuple[str, ...]
    option: str
    stock: str
    engine: str

    def help(self, simulators: list[str]) -> str:
        """The flag's help: what it takes, for which simulators, and what happens to it."""
        return (f"your {self.name} model for {', '.join(simulators) or 'no registered simulator'}, simulated "
                f"exactly as written (the names of models/{self.stock}); the reference keeps --params, so what "
                "differs is flagged")


FORMATS: dict[str, ModelFormat] = {f.flag: f for f in (
    ModelFormat("mjcf", "MJCF", (".xml", ".mjcf"), "model_file", "unicycle.xml", "MuJoCo"),
    ModelFormat("urdf", "URDF", (".urdf",), "urdf_file", "unicycle.urdf", "PyBullet"),
)}


def format_of(path: str | os.PathLike) -> ModelFormat | None:
    """The format a file's suffix names (case-insensitive), or None."""
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    return next((f for f in FORMATS.values() if suffix in f.suffixes), None)
