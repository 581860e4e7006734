"""``unicycle-xval convergence`` (``scripts/convergence.py``): refine each engine's step, plot error against step
(log-log) and against run time; writes DIR/convergence.png and DIR/convergence.json."""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Sequence

from ..core import atomic
from ..studies.convergence import plot, study, studied
from ..core.params import ParameterError, load_params
from ..core.scenarios import SCENARIOS
from .common import BadInput, Parser, check_names, positive_duration

DESCRIPTION = """Refine each engine's step on one scenario, measure how fast its error against a finely
integrated lagrange reference falls (the order), and plot error against step and against run time."""


def main(argv: Sequence[str] | None = None, prog: str = "convergence.py") -> int:
    p = Parser(prog=prog, description=DESCRIPTION)
    p.add_argument("--simulator", action="append", metavar="NAME",
                   help=f"repeatable; default: every simulator with a study: {', '.join(studied())}")
    p.add_argument("--scenario", default="fig8-closed-loop-motor", metavar="NAME",
                   help="default: fig8-closed-loop-motor")
    p.add_argument("--duration", type=float, default=1.5, help="run length [s] (default 1.5)")
    p.add_argument("--params", metavar="FILE.toml")
    p.add_argument("--out", default="reports/convergence", metavar="DIR")
    try:
        args = p.parse_args(argv)
        sims = check_names("simulator", args.simulator or studied(), studied())
        check_names("scenario", [args.scenario], list(SCENARIOS))
        params = load_params(args.params)
        positive_duration("--duration", args.duration)
        dataclasses.replace(SCENARIOS[args.scenario], duration_s=args.duration).samples(params.controller.rate_hz)
    except (BadInput, ParameterError, ValueError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    curves = []
    for name in sims:
        print(f"{name} ...", file=sys.stderr, flush=True)
        curves.append(study(name, scenario=args.scenario, duration_s=args.duration, params=params))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(curves, out / "convergence.png", scenario=args.scenario)
    data = [{"simulator": c.study.simulator, "integrator": c.study.integrator, "expected_order": c.study.order,
             "why": c.study.why, "measured_order": c.measured_order, "pairwise_orders": c.orders,
             "points": [vars(pt) for pt in c.points]} for c in curves]
    atomic.write_text(out / "convergence.json", json.dumps(data, indent=2) + "\n")
    print(f"{'simulator':10s} {'expect':>6s} {'measured':>8s}  step [ms] -> max |dphi| [deg] (run time [s])")
    for c in curves:
        m = "—" if c.measured_order is None else f"{c.measured_order:.2f}"
        pts = ", ".join(f"{pt.step_s * 1e3:g}: {math.degrees(pt.max_abs_phi_err_rad):.2e} ({pt.run_time_s:.2f})"
                        for pt in c.points)
        print(f"{c.study.simulator:10s} {c.study.order:6d} {m:>8s}  {pts}")
    print(f"wrote {out / 'convergence.png'}", file=sys.stderr)
    return 0
