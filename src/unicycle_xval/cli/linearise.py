"""``unicycle-xval linearise`` (``scripts/linearise.py``): every simulator's linearisation at the upright and
hanging equilibria against the exact zero-order hold of ``lagrange``, the Table 3 PD closed around each, stability
regions and margins; writes ``DIR/linearisation.json``, ``DIR/linearisation.md``, ``DIR/poles.png`` and
``DIR/stability.png`` (:mod:`unicycle_xval.analysis.linearise`).

Exit codes: 0 when every verdict is as expected, 1 when one is not (or a simulator failed), 2 on bad input, with one
line naming the offending thing; 130 when interrupted.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from contextlib import ExitStack
from typing import Sequence

from ..core.params import ParameterError, load_params
from ..core.simulators import SIMULATORS, SimulatorUnavailable, available, make_plant
from .common import BadInput, Parser, check_names, out_folder, sigterm_as_interrupt

DESCRIPTION = """Linearise every simulator at the upright and hanging equilibria (free wheel under paper and motor
actuation, clamped rig) against the exact zero-order hold of lagrange, close the Table 3 PD around each (poles,
gain, phase and delay margins), map the stable (Kp, Td) region and study the frame mass; write
DIR/linearisation.json, DIR/linearisation.md, DIR/poles.png and DIR/stability.png."""


def _parser(prog: str) -> argparse.ArgumentParser:
    from ..analysis import regions

    p = Parser(prog=prog, description=DESCRIPTION)
    p.add_argument("--simulator", action="append", metavar="NAME",
                   help=f"simulator to linearise (repeatable; default: all available): {', '.join(SIMULATORS)}")
    p.add_argument("--params", metavar="FILE.toml", help="parameter file (TOML) over Table 1 / Table 3")
    p.add_argument("--out", default="reports/linearise", metavar="DIR",
                   help="output folder (default: reports/linearise); its four files are replaced, nothing else")
    p.add_argument("--executor", choices=("serial", "process"), default="serial",
                   help="where the simulators and the stability points run: in this process (default) or a local "
                        "process pool; the outputs are the same")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, metavar="N", help="process-pool workers")
    p.add_argument("--grid", type=int, default=regions.KP_AXIS[2], metavar="N",
                   help=f"points per axis of the (Kp, Td) grid (log-spaced; on Table 1, Kp {regions.KP_AXIS[0]:g}.."
                        f"{regions.KP_AXIS[1]:g} V/rad, Td {regions.TD_AXIS[0]:g}..{regions.TD_AXIS[1]:g} s, scaled "
                        f"with the static edge mf rf g/k_t and the control interval; default {regions.KP_AXIS[2]})")
    p.add_argument("--mf", metavar="KG,KG,...",
                   help="frame masses of the mf study [kg] (default: the same multiples of the frame's mass as "
                        f"{','.join(f'{m:g}' for m in regions.MF_VALUES)} of Table 1's 15 kg)")
    p.add_argument("--no-recovery", action="store_true",
                   help="leave out the saturated loop's recovery angle (the slow part of the mf study)")
    p.add_argument("--along-states", type=int, default=12, metavar="N",
                   help="also differentiate every simulator at N states along each ideal-plant scenario's reference "
                        "trajectory, against the reference's exact derivative (complex step through its RK4 map); "
                        "0: only the equilibria (default 12)")
    p.add_argument("--no-portability", action="store_true",
                   help="skip the portability matrix (the LQR designed from each simulator's linearisation, run on "
                        "every simulator: its margins there and the nonlinear fig8-closed-loop-motor run)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def _masses(text: str | None) -> tuple[float, ...] | None:
    """``--mf``: the masses given, or None (the default: :func:`~unicycle_xval.analysis.regions.scaled_mf_values`)."""

    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise BadInput(f"--mf: expected comma-separated masses in kg, got {text!r}") from None
    for v in values:
        if not (math.isfinite(v) and v > 0):
            raise BadInput(f"--mf: every mass must be a finite number of kg > 0, got {v!r}")
    return values


@sigterm_as_interrupt  # a kill unwinds like Ctrl-C
def main(argv: Sequence[str] | None = None, prog: str = "linearise.py") -> int:
    return _main(argv, prog)


def _main(argv: Sequence[str] | None, prog: str) -> int:
    from ..analysis import linearise, regions
    from ..report import linearisation

    try:
        args = _parser(prog).parse_args(argv)
        unavailable = {}
        if args.simulator is None:  # every simulator: those whose engine is not installed are left out, and said so
            unavailable = {n: why for n in SIMULATORS if (why := available(n)) is not None}
        sims = check_names("simulator", args.simulator or [n for n in SIMULATORS if n not in unavailable],
                           list(SIMULATORS))
        if "lagrange" not in SIMULATORS:
            raise BadInput("the reference simulator 'lagrange' is not registered")
        params = load_params(args.params)
        masses = _masses(args.mf)
        if args.grid < 2:
            raise BadInput(f"--grid: must be a whole number >= 2, got {args.grid}")
        if args.along_states < 0:
            raise BadInput(f"--along-states: must be a whole number >= 0, got {args.along_states}")
        if args.workers < 1:
            raise BadInput(f"--workers: must be >= 1, got {args.workers}")
        from ..analysis.regions import scaled_mf_values

        for m in masses or scaled_mf_values(params):  # every mass must make a valid plant
            params.replace(plant={"mf": m})
        for name in sims:  # an engine that refuses these parameters is bad input, not a failed run
            try:
                make_plant(name, params).close()
            except SimulatorUnavailable as exc:
                raise BadInput(f"--simulator {name}: {exc}") from None
            except ValueError as exc:
                raise BadInput(f"--simulator {name}: {' '.join(str(exc).split())}") from None
        out = out_folder(args.out)
    except (BadInput, ParameterError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2

    for why in unavailable.values():
        print(f"{prog}: note: {why}: left out of this run", file=sys.stderr)

    def progress(message: str) -> None:
        if not args.quiet:
            print(message, file=sys.stderr, flush=True)

    try:
        with ExitStack() as stack:
            executor = None
            if args.executor == "process":
                from concurrent.futures import ProcessPoolExecutor

                executor = stack.enter_context(ProcessPoolExecutor(max_workers=args.workers))
            result = linearise.linearise(sims, params, executor=executor,
                                   kp_axis=regions.scaled_kp_axis(params, args.grid),
                                   td_axis=regions.scaled_td_axis(params, args.grid), mf_values=masses,
                                   recovery=not args.no_recovery, progress=progress, along_states=args.along_states,
                                   portable=not args.no_portability)
        paths = linearisation.write_outputs(result, out)
    except OSError as exc:
        print(f"{prog}: error: cannot write {args.out}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; files already in {args.out} are as they were or whole", file=sys.stderr)
        return 130
    bad = linearise.unexpected(result)
    for sim, cases in result["results"].items():
        for key, entry in cases.items():
            check = result["checks"]["simulators"][sim][key]
            mark = "" if check["as_expected"] else f"   <-- UNEXPECTED (expected {check['expected']})"
            figs = (check.get("error", "") if entry["verdict"] == "failed" else
                    f"A {entry['A_rel_err']:.2g}, B {entry['B_rel_err']:.2g}, worst/bar "
                    f"{check['worst_err_over_bar']:.2g}")
            print(f"{sim:18s} {key:20s} {entry['verdict']:8s} {figs}{mark}")
    for cell in result.get("portability", {}).get("cells", []):
        if not cell["as_expected"]:
            print(f"LQR from {cell['design']:15s} on {cell['on']:15s} {cell['verdict']:6s} {cell['why']}"
                  "   <-- UNEXPECTED (expected holds)")
    cells = result.get("portability", {}).get("cells", [])
    if cells:
        print(f"portability: {sum(c['verdict'] == 'holds' for c in cells)} of {len(cells)} cells hold, "
              f"{sum(not c['as_expected'] for c in cells)} unexpected")
    for entry in result.get("along", []):
        mark = "" if entry.get("as_expected") else f"   <-- UNEXPECTED (expected {entry.get('expected', 'agree')})"
        figs = entry.get("reason", "") if entry["verdict"] == "failed" else \
            f"worst/bar {entry['worst_err_over_bar']:.2g} along {entry['scenario']}"
        print(f"{entry['simulator']:18s} {'along':20s} {entry['verdict']:8s} {figs}{mark}")
    if not args.quiet:
        print(f"wrote {', '.join(str(p) for p in paths)}", file=sys.stderr)
    return 1 if bad else 0
