"""``scripts/paperfigs.py``: run the scenarios of the paper's simulated figures on every available simulator and
write the figures redrawn in the paper's layout (``fig7.png`` ... ``fig14.png``), the paper's claims checked
(``claims.json``) and a ``README.md`` that shows them together, to ``--out`` (default ``docs/paper``).

The folder is written by this one command and regenerated, never edited by hand. Exit codes: 0 when written, 2 on
bad input (one line naming the offending thing), 1 when the reference itself fails, 130 when interrupted.
"""

from __future__ import annotations

import json
import shlex
import sys
from typing import Sequence

from ..core import atomic
from ..core.loop import SimulationFailed
from ..core.params import ParameterError, load_params
from ..core.scenarios import SCENARIOS, inapplicable
from ..core.simulators import SIMULATORS, available
from .common import (BadInput, Parser, Progress, check_names, jobs_or_default, out_folder, positive_duration,
                     sigterm_as_interrupt, with_duration)

DESCRIPTION = """Redraw the paper's Figs. 7, 8, 10, 13 and 14 from a run of every available simulator (the
reference on top), check the paper's claims against the same run, and write both to --out."""


@sigterm_as_interrupt  # a kill unwinds like Ctrl-C: the workers are stopped
def main(argv: Sequence[str] | None = None, prog: str = "paperfigs.py") -> int:
    from ..studies.claims import CLAIM_SCENARIOS, paper_claims
    from ..judge.compare import compare
    from ..studies.paperfigs import SCENARIOS_NEEDED, draw, write_index

    p = Parser(prog=prog, description=DESCRIPTION)
    p.add_argument("--out", default="docs/paper", metavar="DIR", help="output folder (default: docs/paper)")
    p.add_argument("--simulator", action="append", metavar="NAME",
                   help=f"simulator to overlay (repeatable; default: every available one): {', '.join(SIMULATORS)}")
    p.add_argument("--reference", default="lagrange", metavar="NAME",
                   help="reference, drawn on top (default: lagrange)")
    p.add_argument("--params", metavar="FILE.toml", help="parameter file (TOML) over Table 1 / Table 3")
    p.add_argument("--duration", type=float, metavar="SECONDS",
                   help="run each scenario for this long instead of 5 s (a quick look; the axes keep the "
                        "paper's 0-5 s)")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="worker processes (default: the cores available)")
    p.add_argument("--no-claims", action="store_true",
                   help="draw the figures only (no claims.json, no claims in the README)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    try:
        args = p.parse_args(argv)
        check_names("reference", [args.reference], list(SIMULATORS))
        unavailable = {}
        if args.simulator is None:
            unavailable = {n: why for n in SIMULATORS if (why := available(n)) is not None}
            sims = [n for n in SIMULATORS if n not in unavailable and n != args.reference]
        else:
            sims = [n for n in check_names("simulator", args.simulator, list(SIMULATORS)) if n != args.reference]
            for n in sims:
                if (why := available(n)) is not None:
                    raise BadInput(f"--simulator {n}: {why}")
        if (why := available(args.reference)) is not None:
            raise BadInput(f"--reference {args.reference}: {why}")
        params = load_params(args.params)
        positive_duration("--duration", args.duration)
        names = list(SCENARIOS_NEEDED)
        left_out: dict[str, str] = {}
        if not args.no_claims:  # and those the claims read, where the suite has them and they apply
            left_out = {n: why for n in CLAIM_SCENARIOS if n in SCENARIOS
                        and (why := inapplicable(SCENARIOS[n], params)) is not None}
            names += [n for n in CLAIM_SCENARIOS if n in SCENARIOS and n not in names and n not in left_out]
        scenarios = with_duration([SCENARIOS[n] for n in names], args.duration, params.controller.rate_hz)
        jobs = jobs_or_default(args.jobs)
        out = out_folder(args.out)
    except (BadInput, ParameterError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2

    for why in unavailable.values():
        print(f"{prog}: note: {why}: left out of this run", file=sys.stderr)
    for name, why in left_out.items():
        print(f"{prog}: note: scenario {name} does not apply to these parameters ({why}): left out, and the claims "
              "that read it say so", file=sys.stderr)
    progress = Progress(len(scenarios) * len(sims), args.quiet)

    try:
        comparison = compare(scenarios, sims, reference=args.reference, params=params, progress=progress,
                             jobs=jobs, full_duration={s.name: SCENARIOS[s.name].duration_s for s in scenarios})
        comparison.unavailable = dict(unavailable)
        figures = draw(comparison, out)
        claims = None
        if not args.no_claims:
            claims = paper_claims(comparison)
            atomic.write_text(out / "claims.json", json.dumps(claims, indent=2, ensure_ascii=False) + "\n")
        command = " ".join(["python scripts/paperfigs.py", *map(shlex.quote, _output_args(
            sys.argv[1:] if argv is None else list(argv)))])
        index = write_index(comparison, out, figures, claims, command=command)
    except SimulationFailed as exc:
        print(f"{prog}: error: the reference failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    if claims is not None:
        width = max(len(c["id"]) for c in claims)
        for c in claims:
            print(f"{c['id']:{width}s}  {c['verdict']}")
    if not args.quiet:
        for path in [*figures, index]:
            print(f"wrote {path}", file=sys.stderr)
    return 0


def _output_args(argv: list[str]) -> list[str]:
    """The arguments that change what is written (not --quiet, --jobs N), to name the command in the README."""
    out, skip = [], False
    for i, a in enumerate(argv):
        if skip:
            skip = False
            continue
        if a == "--quiet" or a.startswith("--jobs="):
            continue
        if a == "--jobs":
            skip = True
            continue
        out.append(a)
    return out


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
