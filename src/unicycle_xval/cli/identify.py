"""``unicycle-xval identify`` (``scripts/identify.py``): fit the unicycle's parameters to a log with every
simulator and say whether the engines agree (:mod:`unicycle_xval.studies.identify`); writes DIR/identify.json,
.md, .html and .png."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Sequence

from ..core.params import ParameterError, load_params
from ..core.simulators import SIMULATORS, available, get_simulator
from ..studies.identify.compare import check_identifiable, identify
from ..studies.identify.log import LogError, coarse_input, read_log, with_controller_input
from ..studies.identify.output import write
from ..studies.identify.problem import FITTABLE, FitError
from ..studies.identify.sysid import available as sysid_available
from .common import BadInput, Parser, check_names, jobs_or_default, out_folder, sigterm_as_interrupt

DESCRIPTION = f"""Identify the unicycle from a log, with every simulator. The log is a CSV with a header: t [s],
phi [rad] (required), theta [rad] and x [m] (optional), and the input tau [N m] or u [V] (optional: without it
the log is replayed closed loop through the controller). For each simulator the parameters of --fit are fitted,
with the log's start and the sensors' zeros, by nonlinear least squares on the log replayed; MuJoCo's also
through mujoco.sysid. Writes each engine's estimates with 95 % intervals, their correlations, the sensitivity's
condition number, the residuals, and per parameter whether the engines agree. Progress on stderr. See
docs/identify.md. The parameters a log can fit:
  {', '.join(FITTABLE)}"""


def _pairs(flag: str, items: Sequence[str]) -> dict[str, str]:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise BadInput(f"{flag}: expected NAME=VALUE, got {item!r}")
        out[name.strip()] = value.strip()
    return out


def _number(flag: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise BadInput(f"{flag}: {text!r} is not a number") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise BadInput(f"{flag}: {text!r} is not a finite number")
    return value


@sigterm_as_interrupt  # a kill unwinds like Ctrl-C: the workers are stopped, nothing is written
def main(argv: Sequence[str] | None = None, prog: str = "identify.py") -> int:
    p = Parser(prog=prog, description=DESCRIPTION)
    p.add_argument("--log", required=True, metavar="LOG.csv", help="the log (see above)")
    p.add_argument("--fit", action="append", required=True, metavar="NAMES",
                   help="the parameters to fit, comma-separated (repeatable), e.g. If,mu_phi")
    p.add_argument("--simulator", action="append", metavar="NAME",
                   help="repeatable; default: every available simulator but the ablations")
    p.add_argument("--params", metavar="FILE.toml",
                   help="the unicycle the fit starts from and holds fixed otherwise (default: the paper's Tables)")
    p.add_argument("--bounds", action="append", default=[], metavar="NAME=LOW:HIGH",
                   help="a fitted parameter's bounds (default: a tenth to ten times its start; frictions and the "
                   "delay from 0)")
    p.add_argument("--noise", action="append", default=[], metavar="OUTPUT=SIGMA",
                   help="an output's noise (standard deviation, its unit; default: estimated from the log)")
    p.add_argument("--segment", type=float, default=None, metavar="SECONDS",
                   help="open loop: replay the log in stretches of this length, each from its own start (default: "
                   "three e-folding times of the upright's unstable pole, 0.6 s for Table 1)")
    p.add_argument("--actuation", choices=("motor", "paper"), default="motor",
                   help="where the torque acts (default motor: frame +tau, wheel -tau, the hub motor)")
    p.add_argument("--input-from-controller", action="store_true",
                   help="a log without input whose pitch is what the controller read (one sample per tick): the "
                   "controller of --params run on it gives the torque applied, and the log is replayed open loop")
    p.add_argument("--clamped", action="store_true", help="the log is of the Section 7.1 rig, the wheel pinned")
    p.add_argument("--no-sysid", action="store_true", help="MuJoCo through scipy only, not also mujoco.sysid")
    p.add_argument("--no-plots", action="store_true", help="no identify.png")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="worker processes, one simulator's fit each (default: every core)")
    p.add_argument("--out", default="reports/identify", metavar="DIR")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    try:
        args = p.parse_args(argv)
        names = [n.strip() for item in args.fit for n in item.split(",") if n.strip()]
        if not names:
            raise BadInput("--fit: no parameter named")
        default = [s for s in SIMULATORS if "ablation" not in get_simulator(s).tags and available(s) is None]
        simulators = check_names("simulator", args.simulator or default, list(SIMULATORS))
        for name in simulators:
            why = available(name)
            if why is not None:
                raise BadInput(f"--simulator {name}: {why}")
        params = load_params(args.params)
        bounds = {}
        for name, text in _pairs("--bounds", args.bounds).items():
            lo, sep, hi = text.partition(":")
            if not sep:
                raise BadInput(f"--bounds {name}: expected LOW:HIGH, got {text!r}")
            bounds[name] = (_number(f"--bounds {name}", lo), _number(f"--bounds {name}", hi))
        noise = {c: _number(f"--noise {c}", v) for c, v in _pairs("--noise", args.noise).items()}
        for c, v in noise.items():
            if not v > 0:
                raise BadInput(f"--noise {c}: must be > 0, got {v!r}")
        jobs = jobs_or_default(args.jobs)
        out_folder(args.out)
        log = read_log(args.log)
        if args.input_from_controller:
            log = with_controller_input(log, params)
        if len(log) <= len(names) + 5:
            raise BadInput(f"{args.log}: {len(log)} samples cannot fit {len(names)} parameters and the start")
        if args.segment is not None and not (args.segment > 0 and args.segment != float("inf")):
            raise BadInput(f"--segment: must be a finite number of seconds > 0, got {args.segment!r}")
        settings = dict(actuation=args.actuation, clamped=args.clamped, bounds=bounds, noise=noise,
                        segment=args.segment)
        why = check_identifiable(log, params, simulators[0], names, **settings)
        if why is not None:
            raise BadInput(why)
    except (BadInput, LogError, FitError, ParameterError, ValueError) as exc:
        print(f"{prog}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2

    def say(what: str) -> None:
        if not args.quiet:
            print(f"identify: {what} ...", file=sys.stderr, flush=True)

    held = coarse_input(log, params)
    if held is not None:
        say(held)
    use_sysid = not args.no_sysid and "mujoco" in simulators
    if use_sysid and sysid_available() is not None:
        say(f"mujoco.sysid skipped: {sysid_available()}")
    try:
        ident = identify(log, params, simulators, names, sysid=use_sysid, jobs=jobs, progress=say, **settings)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; nothing written", file=sys.stderr)
        return 130
    command = ["unicycle-xval identify", *(argv if argv is not None else sys.argv[1:])]
    written = write(ident, Path(args.out), command=command, plots=not args.no_plots)
    for v in ident.verdicts:
        print(f"{v.name:16s} {'agree' if v.agree else 'disagree':9s} "
              + ("; ".join(f"{s}: {c}" for s, c in v.outliers) or "every engine's interval shares a point"))
    for sim, fit in ident.fits.items():
        if not fit.explained:
            worst = max(fit.normalised_rms.items(), key=lambda kv: kv[1])
            print(f"{sim}: its best fit does not explain the log ({worst[0]}'s residual {worst[1]:.2f} x its noise)")
    for sim, why in ident.failed.items():
        print(f"{sim}: no fit: {why}")
    if not args.quiet:
        print(f"wrote {', '.join(str(w) for w in written)}", file=sys.stderr)
    return 1 if ident.failed else 0
