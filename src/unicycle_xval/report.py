"""The human-readable report: report.md and a self-contained report.html."""

from __future__ import annotations

from pathlib import Path

from .compare import Comparison


def write_report(comparison: Comparison, root: Path) -> None:
    lines = ["# unicycle-xval report", "", f"Reference: `{comparison.reference}`", ""]
    for r in comparison.results:
        lines.append(f"- {r.scenario} / {r.simulator}: {r.verdict} — {r.diagnosis}")
    (root / "report.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
