"""``unicycle-xval ablation`` (``scripts/ablation.py``): what each engine's hidden defaults cost, each restored
alone on every ideal-plant scenario (:mod:`unicycle_xval.studies.ablation`)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Sequence

from ..core import atomic
from ..studies.ablation import IDEAL, hidden_defaults
from ..studies.ablation import run as run_ablation
from ..core.params import ParameterError, load_params
from ..report.document import to_html, to_markdown
from ..core.scenarios import SCENARIOS
from ..core.simulators import SIMULATORS, available
from .common import BadInput, Parser, Progress, check_names, jobs_or_default, sigterm_as_interrupt, with_duration

DESCRIPTION = """From the suite's tuned setup, restore each engine's hidden defaults one at a time (the settings the
suite changes from the engine's out-of-the-box values: time step, damping, contact softness, solver settings, ...)
and measure what each costs on every ideal-plant scenario against the reference. Writes ablation.json (the rows,
as summary.json's `ablation`), ablation.md and ablation.html to --out."""


@sigterm_as_interrupt  # a kill unwinds like Ctrl-C: the workers are stopped
def main(argv: Sequence[str] | None = None, prog: str = "ablation.py") -> int:
    p = Parser(prog=prog, description=DESCRIPTION)
    p.add_argument("--simulator", action="append", metavar="NAME",
                   help="simulator to ablate (repeatable; default: every available one with hidden defaults)")
    p.add_argument("--scenario", action="append", metavar="NAME",
                   help=f"scenario (repeatable; default: the ideal-plant ones: {', '.join(IDEAL)})")
    p.add_argument("--params", metavar="FILE.toml", help="parameter file (TOML) over Table 1 / Table 3")
    p.add_argument("--duration", type=float, metavar="SECONDS", help="run each scenario this long (default: 5 s)")
    p.add_argument("--jobs", type=int, default=None, metavar="N", help="worker processes (default: the cores)")
    p.add_argument("--out", default="reports/ablation", metavar="DIR", help="output folder (default: reports/ablation)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    try:
        args = p.parse_args(argv)
        params = load_params(args.params)
        names = args.simulator or [n for n in SIMULATORS if available(n) is None and hidden_defaults(n)]
        names = check_names("simulator", names, list(SIMULATORS))
        for n in names:
            if (why := available(n)) is not None:
                raise BadInput(f"--simulator {n}: {why}")
            if not hidden_defaults(n):
                raise BadInput(f"--simulator {n}: has no hidden defaults to restore")
        scenarios = with_duration([SCENARIOS[n] for n in check_names("scenario", args.scenario or list(IDEAL),
                                                                     list(SCENARIOS))],
                                  args.duration, params.controller.rate_hz)
        jobs = jobs_or_default(args.jobs)
    except (BadInput, ParameterError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    # each default restored, and the suite's own setup once (what each is set against), per scenario
    progress = Progress(sum(len(hidden_defaults(n)) + 1 for n in names) * len(scenarios), args.quiet)
    try:
        ablation = run_ablation(names, params, scenarios=scenarios, jobs=jobs, progress=progress)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; nothing written", file=sys.stderr)
        return 130
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        atomic.write_text(out / "ablation.json", json.dumps(ablation.to_json(), indent=2) + "\n")
        blocks = ablation.blocks()
        atomic.write_text(out / "ablation.md", to_markdown(blocks, out))
        atomic.write_text(out / "ablation.html", to_html(blocks, title="unicycle-xval ablation"))
    except OSError as exc:
        print(f"{prog}: error: cannot write {out}: {exc}", file=sys.stderr)
        return 2
    for sim, d, r in ablation.worst():
        m = r.result.metrics.get("max_abs_phi_err_deg")
        print(f"{sim:18s} {d.name:28s} {'failed' if m is None else f'{m:.3g} deg'} on {r.result.scenario}")
    if not args.quiet:
        print(f"wrote {out}", file=sys.stderr)
    return 0
