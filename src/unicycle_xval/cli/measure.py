"""``unicycle-xval measure`` (``scripts/measure.py``): measure what every simulator reaches on Table 1 and render the
tables of README.md, models/README.md and docs/*.md from it (the one source of the documents' figures:
:mod:`unicycle_xval.report.measured`)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Sequence

from ..core import atomic
from ..report import measured
from ..judge.compare import compare
from ..core.params import DEFAULT
from ..report.provenance import package_versions
from ..core.scenarios import SCENARIOS
from ..core.simulators import SIMULATORS
from .common import Parser

DESCRIPTION = """Run every simulator on every scenario against lagrange with Table 1 and write the measured figures
(src/unicycle_xval/report/measured.toml), then re-render the tables between <!-- measured: NAME --> markers in
every document that has them (README.md, models/README.md and docs/*.md) from them. With --tables, only the
rendering (no run)."""

#: The repository around the package (an editable install from a clone).
ROOT = Path(__file__).resolve().parents[3]


def main(argv: Sequence[str] | None = None, prog: str = "measure.py") -> int:
    p = Parser(prog=prog, description=DESCRIPTION)
    p.add_argument("--tables", action="store_true", help="only re-render the documents' tables from measured.toml")
    p.add_argument("--root", default=str(ROOT), metavar="DIR", help="the repository whose documents to rewrite")
    p.add_argument("--jobs", type=int, default=2, metavar="N", help="worker processes (default 2)")
    args = p.parse_args(argv)
    if not args.tables:
        comparison = compare(list(SCENARIOS), list(SIMULATORS), params=DEFAULT, jobs=args.jobs,
                             progress=lambda what: print(what, file=sys.stderr, flush=True))
        atomic.write_text(measured.path(), measured.to_toml(comparison, package_versions()))
        print(f"wrote {measured.path()}", file=sys.stderr)
    root = Path(args.root)
    for f in measured.rewrite(measured.documents(root), measured.load()):
        print(f"rewrote the measured tables of {f}", file=sys.stderr)
    return 0
