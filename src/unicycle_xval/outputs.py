"""Write a comparison to its output folder: trajectories, ``summary.json`` and the report.

Everything is written into a temporary folder beside the target and moved into place only when complete, so an
interrupted run leaves the previous report as it was and no partial files.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from importlib import metadata
from pathlib import Path
from typing import Any

from .compare import Comparison

PACKAGES = ("unicycle-xval", "numpy", "scipy", "mujoco", "pybullet", "pymunk", "matplotlib")


class OutputError(OSError):
    """The output folder cannot be written; the message names it."""


def package_versions() -> dict[str, str]:
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def summary(comparison: Comparison) -> dict[str, Any]:
    return {
        "reference": comparison.reference,
        "params": comparison.params.as_dict(),
        "simulator_params": {k: v.as_dict() for k, v in comparison.simulator_params.items()},
        "versions": package_versions(),
        "all_as_expected": comparison.all_as_expected,
        "results": [r.to_json() for r in comparison.results],
    }


def _write_tree(comparison: Comparison, root: Path, *, report: bool) -> None:
    for r in comparison.results:
        if r.trajectory is not None:
            r.trajectory.write_csv(root / "trajectories" / r.scenario / f"{r.simulator}.csv")
    for scenario, ref in comparison.references.items():
        path = root / "trajectories" / scenario / f"{comparison.reference}.csv"
        if not path.exists():
            ref.write_csv(path)
    (root / "summary.json").write_text(json.dumps(summary(comparison), indent=2) + "\n", encoding="utf-8")
    if report:
        from .report import write_report

        write_report(comparison, root)


def write_outputs(comparison: Comparison, out: Path, *, report: bool = True) -> None:
    """Write everything for ``comparison`` to ``out``, replacing what was there only once all is written."""
    out = Path(out)
    parent = out.parent if str(out.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{out.name}.partial-"))
    except OSError as exc:
        raise OutputError(f"--out {out}: cannot create the output folder ({exc.strerror or exc})") from None
    try:
        _write_tree(comparison, tmp, report=report)
        if out.exists():
            old = Path(tempfile.mkdtemp(dir=parent, prefix=f".{out.name}.old-"))
            os.replace(out, old / out.name)
            os.replace(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError):
            raise OutputError(f"--out {out}: cannot write the report ({exc.strerror or exc})") from None
        raise
