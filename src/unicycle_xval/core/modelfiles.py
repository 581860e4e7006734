"""The model files shipped with the package (the repository's top-level ``models/`` folder, installed as
``unicycle_xval.models``)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

#: The model files shipped with the package (the repository's top-level ``models/`` folder).
MODEL_FILES: tuple[str, ...] = ("unicycle.xml", "scene.xml", "unicycle.urdf")


def model_file(name: str) -> Path:
    """The installed copy of the model file ``name`` (one of :data:`MODEL_FILES`, e.g. ``"unicycle.xml"``)."""
    if name not in MODEL_FILES:
        raise ValueError(f"model file {name!r}: unknown (expected one of: {', '.join(MODEL_FILES)})")
    path = Path(str(resources.files("unicycle_xval.models").joinpath(name)))
    if not path.is_file():
        raise FileNotFoundError(f"model file {name!r} is missing from the installed package (looked at {path}); "
                                "reinstall unicycle-xval")
    return path
