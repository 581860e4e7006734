"""``unicycle-xval work-precision`` (``scripts/work_precision.py``): each engine's error against the exact
reference and its cost per simulated second over a range of its own resolution (:mod:`unicycle_xval.studies.
workprecision`); writes DIR/work-precision.png, .json and .md."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path
from typing import Sequence

from ..core import atomic
from ..core.params import ParameterError, load_params
from ..core.scenarios import SCENARIOS, inapplicable
from ..core.simulators import SIMULATORS, available, make_plant
from ..studies import workprecision as wp
from .common import BadInput, Parser, check_names, positive_duration

DESCRIPTION = """What a given accuracy costs in each engine: every simulator run over a range of its own
resolution (its step from a quarter to four times the suite's; MuJoCo's contact time constant; Drake's contact
stiffness), each run's pitch and position error against lagrange integrated at 64 RK4 sub-steps per interval
against its wall time per simulated second, as a log-log diagram (the suite's setting starred), and each engine's
cheapest setting within the targets. Runs one at a time (the costs are timed)."""


def main(argv: Sequence[str] | None = None, prog: str = "work_precision.py") -> int:
    p = Parser(prog=prog, description=DESCRIPTION)
    p.add_argument("--simulator", action="append", metavar="NAME",
                   help=f"repeatable; default: every consistent simulator ({', '.join(wp.simulators())})")
    p.add_argument("--scenario", action="append", metavar="NAME", help="repeatable; default: fig8-closed-loop")
    p.add_argument("--duration", type=float, default=None, metavar="SECONDS",
                   help="run length [s] (default: each scenario's own)")
    p.add_argument("--params", metavar="FILE.toml", help="the unicycle (default: the paper's Tables 1 and 3)")
    p.add_argument("--target-phi-deg", type=float, default=wp.TARGET_PHI_DEG, metavar="DEG",
                   help=f"pitch accuracy target (default {wp.TARGET_PHI_DEG:g} deg)")
    p.add_argument("--target-x-mm", type=float, default=wp.TARGET_X_MM, metavar="MM",
                   help=f"position accuracy target (default {wp.TARGET_X_MM:g} mm)")
    p.add_argument("--repeat", type=int, default=1, metavar="N",
                   help="runs per setting, the fastest timed (default 1; more on a noisy machine)")
    p.add_argument("--out", default="reports/work-precision", metavar="DIR")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    try:
        args = p.parse_args(argv)
        names = check_names("simulator", args.simulator or [s for s in wp.simulators() if available(s) is None],
                            list(SIMULATORS))
        for name in names:
            why = available(name)
            if why is not None:
                raise BadInput(f"--simulator {name}: {why}")
        chosen = check_names("scenario", args.scenario or ["fig8-closed-loop"], list(SCENARIOS))
        params = load_params(args.params)
        try:  # the exact reference must resolve the unicycle (a plant too stiff for it is refused, with why)
            make_plant("lagrange", params).close()
        except ValueError as exc:
            raise BadInput(f"--params: the reference cannot run this unicycle: {exc}") from None
        if args.duration is not None:
            positive_duration("--duration", args.duration)
        for flag, value in (("--target-phi-deg", args.target_phi_deg), ("--target-x-mm", args.target_x_mm)):
            if not value > 0 or value == float("inf"):
                raise BadInput(f"{flag}: must be a finite number > 0, got {value!r}")
        if args.repeat < 1:
            raise BadInput(f"--repeat: must be a whole number >= 1, got {args.repeat!r}")
        scenarios = []
        for name in chosen:
            sc = SCENARIOS[name]
            if args.duration is not None:
                sc = dataclasses.replace(sc, duration_s=args.duration)
            why = inapplicable(sc, params)
            if why:
                raise BadInput(f"--scenario {name}: {why}")
            sc.samples(params.controller.rate_hz)
            scenarios.append(sc)
    except (BadInput, ParameterError, ValueError) as exc:
        print(f"{prog}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2

    def say(what: str) -> None:
        if not args.quiet:
            print(f"work-precision: {what} ...", file=sys.stderr, flush=True)

    studies = wp.run(names, scenarios, params, repeat=args.repeat, progress=say)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    targets = {"phi_deg": args.target_phi_deg, "x_mm": args.target_x_mm}
    command = " ".join(["unicycle-xval work-precision", *(argv if argv is not None else sys.argv[1:])])
    wp.plot(studies, out / "work-precision.png", **targets)
    atomic.write_text(out / "work-precision.json",
                      json.dumps(wp.to_json(studies, **targets), indent=2, allow_nan=False) + "\n")
    atomic.write_text(out / "work-precision.md", wp.to_markdown(studies, command=command, **targets))
    for st in studies:
        for name, points in st.points.items():
            best = wp.cheapest(points, phi_deg=args.target_phi_deg, x_mm=args.target_x_mm)
            print(f"{st.scenario.name:22s} {name:16s} cheapest within the targets: {wp.describe_setting(best)}"
                  + (f" ({best.cost_s_per_s:.3g} s/s)" if best else ""))
    if not args.quiet:
        print(f"wrote {out / 'work-precision.png'}, .json, .md", file=sys.stderr)
    return 0
