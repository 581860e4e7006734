"""``unicycle-xval sweep`` (``scripts/sweep.py``): run a grid or random sample of (phi0, gains, plant parameters)
for chosen simulators.

Writes ``DIR/sweep.csv`` (one row per run: the point, and per simulator its worst error against the
reference and whether it stabilised) and ``DIR/heatmap.png``. Exit code 2 on bad input.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from contextlib import ExitStack
from pathlib import Path
from typing import Sequence

from ..core.params import ParameterError, load_params
from ..core.scenarios import SCENARIOS
from ..core.simulators import SIMULATORS, make_plant
from .common import BadInput, Parser, check_names, executor
from ..studies.sweep import SweepConfig, qualify, grid, plot_heatmap, random_sample, run_sweep, write_table


def _range(text: str, what: str) -> tuple[float, float, int]:
    try:
        lo, hi, n = text.split(":")
        lo_f, hi_f, n_i = float(lo), float(hi), int(n)
    except ValueError:
        raise BadInput(f"{what}: expected START:STOP:COUNT, got {text!r}") from None
    if n_i < 1:
        raise BadInput(f"{what}: COUNT must be >= 1, got {n_i}")
    return lo_f, hi_f, n_i


DESCRIPTION = """Run a grid or a random sample of (initial pitch, gains, plant parameters) for chosen simulators,
compare each run with the reference, and write DIR/sweep.csv and DIR/heatmap.png."""


def _parser(prog: str) -> argparse.ArgumentParser:
    p = Parser(prog=prog, description=DESCRIPTION)
    p.add_argument("--simulator", action="append", metavar="NAME", help="simulator (repeatable; default: mujoco)")
    p.add_argument("--reference", default="lagrange", metavar="NAME")
    p.add_argument("--scenario", default="fig8-closed-loop", metavar="NAME", help="base scenario (default: fig8-closed-loop)")
    p.add_argument("--phi0-deg", default="-40:40:9", metavar="START:STOP:COUNT", help="initial pitch axis [deg]")
    p.add_argument("--axis", action="append", default=[], metavar="KEY=START:STOP:COUNT",
                   help="a parameter axis, e.g. Kp=400:1600:5 or plant.mf=10:20:3 (repeatable; default: Kp from half "
                        "to twice the Kp in use, 5 points: 400:1600:5 on Table 3)")
    p.add_argument("--random", type=int, metavar="N", help="draw N points uniformly in the ranges instead of a grid")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--duration", type=float, metavar="SECONDS", help="run length (default: the scenario's)")
    p.add_argument("--params", metavar="FILE.toml", help="base parameter file")
    p.add_argument("--executor", choices=("serial", "process", "dask"), default="process",
                   help="where runs go: serial, a local process pool (default), or a Dask cluster")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="process-pool or local-Dask workers")
    p.add_argument("--scheduler", metavar="ADDRESS", help="with --executor dask: an existing scheduler (default: a local cluster)")
    p.add_argument("--out", default="reports/sweep", metavar="DIR")
    return p


def main(argv: Sequence[str] | None = None, prog: str = "sweep.py") -> int:
    try:
        args = _parser(prog).parse_args(argv)
        sims = check_names("simulator", args.simulator or ["mujoco"], list(SIMULATORS))
        check_names("reference", [args.reference], list(SIMULATORS))
        check_names("scenario", [args.scenario], list(SCENARIOS))
        if args.workers < 1:
            raise BadInput(f"--workers: must be >= 1, got {args.workers}")
        params = load_params(args.params)
        axes: dict[str, tuple[float, float, int]] = {}
        kp = params.controller.Kp  # the default axis is the unicycle's own gain, halved to doubled
        for item in args.axis or [f"Kp={kp / 2!r}:{kp * 2!r}:5"]:
            key, sep, spec = item.partition("=")
            if not sep:
                raise BadInput(f"--axis: expected KEY=START:STOP:COUNT, got {item!r}")
            axes[qualify(key)] = _range(spec, f"--axis {key}")
        phi = _range(args.phi0_deg, "--phi0-deg")
        if args.random is not None:
            if args.random < 1:
                raise BadInput(f"--random: must be >= 1, got {args.random}")
            points = random_sample(args.random, seed=args.seed, phi0_deg=phi[:2],
                                   **{k: v[:2] for k, v in axes.items()})
        else:
            import numpy as np

            points = grid(list(np.linspace(*phi)), **{k: list(np.linspace(*v)) for k, v in axes.items()})
        by_rate = {pt.params(params).controller.rate_hz: pt for pt in points}  # validates every point's params
        config = SweepConfig(tuple(sims), args.reference, args.scenario, params, args.duration)
        if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
            raise BadInput(f"--duration: must be a finite number of seconds > 0, got {args.duration!r}")
        for rate, pt in by_rate.items():
            config.scenario_for(pt).samples(rate)
            for sim in dict.fromkeys([args.reference, *sims]):  # an engine whose step does not divide 1/rate_hz
                make_plant(sim, pt.params(params)).close()
    except (BadInput, ParameterError, ValueError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2

    from tqdm import tqdm

    bar = tqdm(total=len(points), unit="run", disable=not sys.stderr.isatty(), file=sys.stderr)

    def progress(done: int, total: int) -> None:
        bar.n = done
        bar.refresh()

    try:
        with ExitStack() as stack:
            pool = executor(stack, args.executor, args.workers, args.scheduler)
            rows = run_sweep(config, points, executor=pool, progress=progress)
    except BadInput as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        bar.close()
    out = Path(args.out)
    write_table(rows, out / "sweep.csv")
    x = next(iter(axes))
    plot_heatmap(rows, config, x, out / "heatmap.png")
    print(f"wrote {out / 'sweep.csv'} and {out / 'heatmap.png'} ({len(rows)} runs)", file=sys.stderr)
    return 0
