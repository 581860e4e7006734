"""Write a comparison to its output folder: trajectories, ``summary.json`` and the report.

Everything is written into a temporary folder beside the target and moved into place only when complete, so an
interrupted run leaves the previous report as it was and no partial files. What a run killed without warning
(SIGKILL) leaves in the hidden work folders beside the report is put back or removed by the next run.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

from ..core import atomic
from .provenance import package_versions
from .provenance import Provenance
from .build import write_report
from ..judge.results import Comparison


class OutputError(OSError):
    """The output folder cannot be written; the message names it."""


class Guarded:
    """A section whose failure is news in the report, not the end of the run: when its ``blocks`` or ``to_json``
    raises, the report says so in its place and ``summary.json`` holds ``{"error": ...}`` under its key (the
    exception's type and message); every other part is written as usual."""

    def __init__(self, section: Any) -> None:
        self.section, self.key = section, section.key
        self.placement = getattr(section, "placement", "end")
        self.error: str | None = None
        self.seconds = 0.0  # the time its blocks and JSON took (timings.json)

    def _failed(self, exc: Exception) -> None:
        self.error = f"{type(exc).__name__}: {exc}".splitlines()[0][:500]

    def blocks(self, folder: Path) -> list[Any]:
        if self.error is None:
            t0 = time.perf_counter()
            try:
                return self.section.blocks(folder)
            except Exception as exc:  # noqa: BLE001 - one part failing must not take the report down
                self._failed(exc)
            finally:
                self.seconds += time.perf_counter() - t0
        from .document import Heading, Text

        return [Heading(f"{self.key}: not computed"),
                Text(f"This part of the report could not be computed on this run (`{self.error}`); the rest of the "
                     "report is complete. It is a bug of unicycle-xval: please report it with summary.json.")]

    def to_json(self) -> dict[str, Any]:
        if self.error is None:
            t0 = time.perf_counter()
            try:
                return self.section.to_json()
            except Exception as exc:  # noqa: BLE001
                self._failed(exc)
            finally:
                self.seconds += time.perf_counter() - t0
        return {"error": self.error}


def guard(comparison: Comparison) -> list[Guarded]:
    """Wrap every section of ``comparison`` in :class:`Guarded` (once); the wrapped ones, to ask afterwards which
    failed."""
    comparison.sections = [s if isinstance(s, Guarded) else Guarded(s) for s in comparison.sections]
    return comparison.sections


def summary(comparison: Comparison, provenance: Provenance | None = None) -> dict[str, Any]:
    """What ``summary.json`` holds: the run's inputs and results, and each section's under its key (e.g.
    ``paper_claims``). ``provenance``: where the run came from (without the date, so that the same inputs give the
    same file)."""
    return {
        "reference": comparison.reference,
        "provenance": (provenance or Provenance()).to_json(),
        "params": comparison.params.as_dict(),
        "simulator_params": {k: v.as_dict() for k, v in comparison.simulator_params.items()},
        "simulator_options": {k: {o: str(v) for o, v in opts.items()}
                              for k, opts in comparison.simulator_options.items()},
        "model_cards": [card.to_json() for card in comparison.model_cards.values()],
        "reference_notes": [note.to_json() for note in comparison.reference_notes],
        "unavailable": dict(comparison.unavailable),
        "versions": package_versions(),
        "all_as_expected": comparison.all_as_expected,
        "results": [r.to_json() for r in comparison.results],
        **{section.key: section.to_json() for section in comparison.sections},
    }


def _write_tree(comparison: Comparison, root: Path, *, report: bool, provenance: Provenance | None = None,
                plots: bool = True) -> None:
    t0 = time.perf_counter()
    for r in comparison.results:
        if r.trajectory is not None:
            r.trajectory.write_csv(root / "trajectories" / r.scenario / f"{r.simulator}.csv")
    for scenario, ref in comparison.references.items():
        path = root / "trajectories" / scenario / f"{comparison.reference}.csv"
        if not path.exists():
            ref.write_csv(path)
    t1 = time.perf_counter()
    if report:  # first: a section may say in summary.json what its report part wrote (a video, or why not)
        write_report(comparison, root, provenance=provenance, plots=plots)
    t2 = time.perf_counter()
    atomic.write_text(root / "summary.json",
                      json.dumps(summary(comparison, provenance), indent=2) + "\n")
    phases = {**comparison.timings, "trajectories_s": t1 - t0, "report_s": t2 - t1,
              "summary_s": time.perf_counter() - t2}
    # Wall-clock times vary from run to run: apart, so that everything else is the same for the same inputs.
    atomic.write_text(root / "timings.json", json.dumps(timings(comparison, phases), indent=2) + "\n")


def timings(comparison: Comparison, phases: dict[str, Any]) -> dict[str, Any]:
    """What ``timings.json`` holds: where the run's time went [s]. ``wall``: the phases of this process (the
    references, the pairs, the sections' own work, the report and summary writing; ``report_s`` includes the
    sections drawn into it); ``workers``: the pairs' time summed over the workers, by part; then every section,
    reference and pair."""
    parts = ("run_s", "estimate_s", "judge_s", "diagnosis_s")
    sections = {s.key: round(getattr(s, "seconds", 0.0), 6) for s in comparison.sections}
    wall = {k: v for k, v in phases.items() if k.endswith("_s")}
    workers = {part: sum(r.timing.get(part, 0.0) for r in comparison.results) for part in parts}
    return {"wall": wall, "jobs": phases.get("jobs", 1), "workers": workers, "sections": sections,
            "references": phases.get("references", []),
            "pairs": [{"scenario": r.scenario, "simulator": r.simulator, "run_time_s": r.run_time_s, **r.timing}
                      for r in comparison.results]}


#: The list of every file a report holds, written last into it: what the next run may replace.
MANIFEST = ".unicycle-xval-manifest"
#: What a report written before manifests held (recognised by its summary.json).
_LEGACY = ("summary.json", "timings.json", "report.md", "report.html", "figures/*.png", "trajectories/*/*.csv")


def _files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file() or p.is_symlink())


def _ours(folder: Path) -> set[str] | None:
    """The files of ``folder`` that unicycle-xval wrote (its manifest's, or a report's without one), or None when
    it holds no report of ours."""
    manifest = folder / MANIFEST
    if manifest.is_file():
        return set(manifest.read_text(encoding="utf-8").splitlines()) | {MANIFEST}
    try:
        data = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not (isinstance(data, dict) and {"reference", "results", "versions"} <= data.keys()):
        return None
    return {f for f in _files(folder) if any(Path(f).match(p) for p in _LEGACY)}


#: A hidden work folder beside the report older than this [s] was left by a killed run (SIGKILL, power loss).
STALE_S = 3600.0


def _recover(out: Path) -> None:
    """Tidy what a run killed without warning left beside ``out``: put back a previous report caught between the
    two renames of the swap, and remove work folders older than :data:`STALE_S`."""
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        return
    now = time.time()
    for old in sorted(parent.glob(f".{out.name}.old-*")):
        if not out.exists() and (old / out.name).is_dir():
            os.replace(old / out.name, out)
        if now - old.stat().st_mtime > STALE_S or not any(old.iterdir()):
            shutil.rmtree(old, ignore_errors=True)
    for partial in parent.glob(f".{out.name}.partial-*"):
        if now - partial.stat().st_mtime > STALE_S:
            shutil.rmtree(partial, ignore_errors=True)


def preflight(out: Path, *, force: bool = False) -> list[str]:
    """Check, before anything runs, that ``out`` can take a report: the files there the suite did not write
    (refused with OutputError naming the first, unless ``force``)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out}: is a file, not a folder")
    foreign: list[str] = []
    if out.is_dir():
        ours = _ours(out)
        foreign = [f for f in _files(out) if ours is None or f not in ours]
        if foreign and not force:
            what = "holds no unicycle-xval report" if ours is None else "holds a file unicycle-xval did not write"
            raise OutputError(f"--out {out}: the folder {what} ({foreign[0]}): move it away, choose another folder, "
                              "or give --force to keep such files beside the new report")
    return foreign


def write_outputs(comparison: Comparison, out: Path, *, report: bool = True, force: bool = False,
                  provenance: Provenance | None = None, plots: bool = True) -> None:
    """Write everything for ``comparison`` to ``out``, replacing a previous report only once all is written.

    ``out`` may be new, empty, or a previous report: only the files the suite wrote there (its manifest) are
    replaced. A file it did not write is refused (OutputError naming the first one), so a mistyped ``--out``
    never deletes a user's files; with ``force`` such files are kept, carried over beside the new report.
    ``provenance``: the command line and input files, shown at the top of the report and kept in summary.json.
    ``plots=False``: the report without its figures (``--no-plots``).
    """
    out = Path(out)
    guard(comparison)
    _recover(out)
    foreign = preflight(out, force=force)
    parent = out.parent if str(out.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{out.name}.partial-"))
        os.chmod(tmp, 0o777 & ~atomic.umask())  # mkdtemp makes 0700; give the report the mode mkdir would
    except OSError as exc:
        raise OutputError(f"--out {out}: cannot create the output folder ({exc.strerror or exc})") from None
    try:
        _write_tree(comparison, tmp, report=report, provenance=provenance, plots=plots)
        atomic.write_text(tmp / MANIFEST, "\n".join(_files(tmp)) + "\n")
        for name in foreign:  # --force: the user's own files stay, beside the new report
            target = tmp / name
            if not target.exists():
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(out / name, target)
        if out.exists():
            _swap(tmp, out, parent)
        else:
            os.replace(tmp, out)
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError):
            raise OutputError(f"--out {out}: cannot write the report ({exc.strerror or exc})") from None
        raise


def _swap(new: Path, out: Path, parent: Path) -> None:
    """Put the folder ``new`` in the place of ``out``, with the previous one back if anything fails, and no work
    folder left behind either way."""
    old = Path(tempfile.mkdtemp(dir=parent, prefix=f".{out.name}.old-"))
    try:
        os.replace(out, old / out.name)
    except BaseException:
        shutil.rmtree(old, ignore_errors=True)  # e.g. a read-only mount: nothing was moved
        raise
    try:
        os.replace(new, out)
    except BaseException:
        os.replace(old / out.name, out)  # put the previous report back
        shutil.rmtree(old, ignore_errors=True)
        raise
    shutil.rmtree(old, ignore_errors=True)
