#!/usr/bin/env python3
"""Convergence study: refine each engine's step, plot error against step (log-log) and against run time.

Writes DIR/convergence.png and DIR/convergence.json, and prints the measured order beside the theoretical one.
"""

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

try:
    from unicycle_xval import atomic
    from unicycle_xval.convergence import STUDIES, plot, study
    from unicycle_xval.params import ParameterError, load_params
    from unicycle_xval.scenarios import SCENARIOS
except ModuleNotFoundError as exc:  # run from a clone without installing
    sys.exit(f"convergence.py: error: {exc}; install the project first: python -m pip install -e .")


def main() -> int:
    p = argparse.ArgumentParser(prog="convergence.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--simulator", action="append", choices=list(STUDIES), help="repeatable; default: all")
    p.add_argument("--scenario", default="fig8-closed-loop-motor", choices=list(SCENARIOS))
    p.add_argument("--duration", type=float, default=1.5, help="run length [s] (default 1.5)")
    p.add_argument("--params", metavar="FILE.toml")
    p.add_argument("--out", default="reports/convergence", metavar="DIR")
    args = p.parse_args()
    try:
        params = load_params(args.params)
        if not (math.isfinite(args.duration) and args.duration > 0):
            raise ParameterError(f"--duration: must be a finite number of seconds > 0, got {args.duration!r}")
        dataclasses.replace(SCENARIOS[args.scenario], duration_s=args.duration).samples(params.controller.rate_hz)
    except (ParameterError, ValueError) as exc:
        print(f"convergence.py: error: {exc}", file=sys.stderr)
        return 2
    curves = []
    for name in args.simulator or list(STUDIES):
        print(f"{name} ...", file=sys.stderr, flush=True)
        curves.append(study(name, scenario=args.scenario, duration_s=args.duration, params=params))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(curves, out / "convergence.png", scenario=args.scenario)
    data = [{"simulator": c.study.simulator, "integrator": c.study.integrator, "expected_order": c.study.order,
             "why": c.study.why,
             "measured_order": c.measured_order, "pairwise_orders": c.orders,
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


if __name__ == "__main__":
    sys.exit(main())
