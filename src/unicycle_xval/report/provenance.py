"""Where a result came from: the versions of the packages that made it, the git revision and the sha256 of the
inputs, the command line and the date (the report's first section)."""

from __future__ import annotations

import datetime as _dt
import functools
import hashlib
import os
import shlex
import subprocess
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from ..core.simulators import packages
from .document import Block, Table


def package_versions() -> dict[str, str]:
    """Installed version of every package the report lists (:func:`unicycle_xval.core.simulators.packages`)."""
    versions = {}
    for name in packages():
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


# --- provenance ----------------------------------------------------------------------------------------------
def sha256(path: str | os.PathLike) -> str | None:
    """The file's sha256 (hex), or None when it cannot be read."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


@functools.lru_cache(maxsize=None)
def git_revision(where: str | None = None) -> dict[str, Any] | None:
    """``{"commit", "dirty"}`` of the git checkout the package runs from (or ``where``), or None: not a checkout,
    or no git. Never raises."""
    folder = where or str(Path(__file__).resolve().parent)

    def git(*args: str) -> str | None:
        try:
            proc = subprocess.run(["git", "-C", folder, *args], capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None
        return proc.stdout.strip() if proc.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if not commit:
        return None
    changes = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": None if changes is None else bool(changes)}


def _version() -> str:
    from .. import __version__

    return __version__


def report_date() -> str:
    """Today's date (UTC, ISO 8601); ``SOURCE_DATE_EPOCH`` fixes it (reproducible builds). A date, not a time, so
    that two runs of the same inputs write the same report."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    try:
        when = _dt.datetime.fromtimestamp(int(epoch), _dt.timezone.utc) if epoch else _dt.datetime.now(_dt.timezone.utc)
    except (ValueError, OverflowError, OSError):
        when = _dt.datetime.now(_dt.timezone.utc)
    return when.date().isoformat()


@dataclass
class Provenance:
    """Where a report came from: the command line (the program first; None when written through the Python API),
    the input files by role (``("parameters", path)``, ...), each with its sha256 when written; the version and
    git commit are read when asked. ``notes``: (role, text) for an input that is no file (built-in values)."""

    command: list[str] | None = None
    files: list[tuple[str, str]] = field(default_factory=list)
    notes: list[tuple[str, str]] = field(default_factory=list)
    params_sha256: str | None = None  # set by the report: the digest of the parameters in use

    def to_json(self) -> dict[str, Any]:
        command = None if self.command is None else " ".join(self.command[:1] + [shlex.quote(w) for w in
                                                                                   self.command[1:]])
        return {"command": command,
                "version": _version(), "git": git_revision(),
                "files": [{"role": role, "path": str(path), "sha256": sha256(path)} for role, path in self.files],
                "inputs_without_file": [{"role": role, "what": text} for role, text in self.notes]}

    def blocks(self) -> list[Block]:
        data = self.to_json()
        git = data["git"]
        commit = ("not a git checkout (or no git)" if git is None else
                  git["commit"] + (" (with uncommitted changes)" if git["dirty"] else ""))
        rows = [["date", report_date()],
                ["command", data["command"] or "not recorded (written through the Python API)"],
                ["version", f"unicycle-xval {data['version']}"], ["git commit", commit]]
        rows += [[f["role"], f"{f['path']}\nsha256 {f['sha256'] or '(unreadable)'}"] for f in data["files"]]
        rows += [[n["role"], n["what"]] for n in data["inputs_without_file"]]
        if self.params_sha256:
            rows.append(["parameters in use", f"sha256 {self.params_sha256}\nof their canonical JSON (params in "
                         "summary.json)"])
        return [Table(["provenance", ""], rows, css="provenance")]
