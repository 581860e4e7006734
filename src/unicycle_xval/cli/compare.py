"""``unicycle-xval compare`` (``scripts/compare.py``): run scenarios x simulators against a reference and write
the report.

Exit codes: 0 when every verdict is as the tolerance file expects, 1 when an unexpected
discrepancy or failure is found, 2 on bad input, with one line naming the offending thing; 130 when interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Sequence

from ..core.formats import FORMATS
from ..core.loop import SimulationFailed
from ..core.modelcard import ModelCard
from ..core.params import ParameterError, Params, load_params
from ..core.scenarios import SCENARIOS
from ..core.simulators import SIMULATORS, available, model_file_flags
from ..judge.compare import compare, memory_needed
from ..judge.config import configure
from ..judge.results import Comparison
from ..judge.tolerances import ToleranceError, load_tolerances
from ..report.outputs import OutputError, preflight, write_outputs
from .common import BadInput, Parser, Progress, check_names, jobs_or_default, sigterm_as_interrupt

DESCRIPTION = """Run scenarios x simulators against a reference simulator and write the report
(report.html, report.md, summary.json, trajectories/) to --out."""


def _parser(prog: str) -> argparse.ArgumentParser:
    p = Parser(prog=prog, description=DESCRIPTION)
    p.add_argument("--scenario", action="append", metavar="NAME",
                   help=f"scenario to run (repeatable; default: all): {', '.join(SCENARIOS)}")
    p.add_argument("--simulator", action="append", metavar="NAME",
                   help=f"simulator to run (repeatable; default: all): {', '.join(SIMULATORS)}")
    p.add_argument("--reference", default="lagrange", metavar="NAME", help="reference simulator (default: lagrange)")
    p.add_argument("--params", metavar="FILE.toml", help="parameter file (TOML) over Table 1 / Table 3")
    p.add_argument("--simulator-params", action="append", default=[], metavar="NAME=FILE.toml",
                   help="give one simulator its own parameter file while the reference keeps --params "
                        "(a deliberate modelling error or a sensitivity study); repeatable")
    for flag, fmt in FORMATS.items():
        p.add_argument(f"--{flag}", metavar="FILE", help=fmt.help(model_file_flags()[flag]))
    p.add_argument("--reference-from-model", action="store_true",
                   help="take the plant parameters from the --mjcf or --urdf file instead (its model card), so "
                        "that only engine differences remain")
    p.add_argument("--set", action="append", default=[], metavar="SIM.OPTION=VALUE", dest="set_options",
                   help="a plant option of one simulator, e.g. pybullet.timestep=5e-5 (repeatable; the options are "
                        "in each engine's docstring and models/README.md)")
    p.add_argument("--profile", choices=("suite", "defaults"), default="suite",
                   help="suite: every engine set up as the suite does, its hidden defaults switched off (the "
                        "default); defaults: every engine as its documentation's first example sets it up (its "
                        "out-of-the-box step, damping, contact, solver; see `unicycle-xval ablation` for what each "
                        "costs)")
    p.add_argument("--controller", default="pd", metavar="NAME",
                   help="the controller of the closed-loop scenarios: pd (Table 3, the default), lqr (from the "
                        "linearisation; free wheel, motor actuation) or your own package.module:Class")
    p.add_argument("--duration", type=float, metavar="SECONDS",
                   help="run every scenario for this long instead of its own 5 s (a quick look)")
    p.add_argument("--tolerances", metavar="FILE.toml", help="tolerance file (default: the packaged one)")
    p.add_argument("--out", default="reports/latest", metavar="DIR",
                   help="output folder (default: reports/latest); a previous report there is replaced, a file the "
                        "suite did not write is refused")
    p.add_argument("--force", action="store_true",
                   help="write into an --out folder that holds files the suite did not write (they are kept)")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="worker processes for the pairs (default: the cores available; 1: in this process). The "
                        "outputs are the same for any N; a worker that crashes fails only its pair")
    p.add_argument("--pair-timeout", type=float, default=None, metavar="SECONDS",
                   help="with --jobs > 1, fail a pair that runs longer than this (default: no limit)")
    p.add_argument("--study", action="store_true",
                   help="also answer the paper's Section 7.2 hypotheses: the clamped -30 deg loop against the IMU's "
                        "delay (0-20 ms at 300 Hz) and the hub's Coulomb friction, and the delay at which it loses "
                        "stability, for every simulator run (minutes; a report section and summary.json "
                        "'open_questions')")
    p.add_argument("--no-video", action="store_true",
                   help="do not render the report's video (the Fig. 7 fall of the reference with the published "
                        "model ghosted, and any UNEXPECTED pair that differs visibly; about a second each)")
    p.add_argument("--no-plots", action="store_true",
                   help="do not draw the report's figures (each scenario's response and error, the paper's figures "
                        "redrawn; about a second per scenario): the report says where they would be, every number "
                        "is the same")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def _set_options(items: Sequence[str], running: Sequence[str]) -> dict[str, dict[str, Any]]:
    """``--set SIM.OPTION=VALUE`` items as plant options by simulator (the values read as TOML would)."""
    options: dict[str, dict[str, Any]] = {}
    for item in items:
        target, sep, text = item.partition("=")
        sim, dot, option = target.partition(".")
        if not sep or not dot or not option or not text:
            raise BadInput(f"--set: expected SIM.OPTION=VALUE, got {item!r}")
        check_names("simulator", [sim], list(SIMULATORS), flag="set")
        if sim not in running:
            raise BadInput(f"--set {item}: {sim!r} is not among the simulators being run")
        options.setdefault(sim, {})[option] = _literal(text)
    return options


def available_memory() -> float:
    """Bytes of memory available to a new run (MemAvailable on Linux; the physical memory elsewhere)."""
    import os

    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return math.inf


def _check_memory(args: argparse.Namespace, params: Params) -> None:
    """Refuse a --duration whose trajectories would not fit in memory, before anything runs."""
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise BadInput(f"--duration: must be a finite number of seconds > 0, got {args.duration!r}")
    samples = args.duration * params.controller.rate_hz + 1
    pairs, scenarios = len(args.scenario) * len(args.simulator), len(args.scenario)
    need = memory_needed(samples, pairs=pairs, scenarios=scenarios, jobs=args.jobs)
    have = 0.8 * available_memory()
    if need > have:
        per_second = need / args.duration
        longest = math.floor(have / per_second)
        raise BadInput(f"--duration {args.duration:g}: {pairs} pairs of {samples:.3g} samples would need "
                       f"{need / 1e9:.3g} GB of memory, more than the {have / 1e9:.3g} GB available; the longest "
                       f"run that fits is about {longest:g} s")


def _literal(text: str) -> Any:
    """A command-line value as TOML would read it: a number, true/false, or else the text itself."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


@dataclass
class Setup:
    """Everything a checked command line asks for."""

    args: argparse.Namespace
    params: Params
    sim_params: dict[str, Params]
    sim_options: dict[str, dict[str, Any]]
    cards: dict[str, ModelCard]


def parse(argv: Sequence[str] | None, prog: str = "compare.py") -> Setup:
    """The checked arguments and the run's configuration (:func:`unicycle_xval.judge.config.configure`: the
    parameters, the per-simulator parameters and plant options, the model cards); the command line's own checks
    (``--set``, ``--jobs``, ``--pair-timeout``, memory, ``--out``) around it."""
    args = _parser(prog).parse_args(argv)
    check_names("scenario", args.scenario or [], list(SCENARIOS))
    check_names("simulator", args.simulator or [], list(SIMULATORS))
    sim_files: dict[str, str] = {}
    for item in args.simulator_params:
        name, sep, path = item.partition("=")
        if not sep or not path:
            raise BadInput(f"--simulator-params: expected NAME=FILE.toml, got {item!r}")
        sim_files[name] = path
    args.jobs = jobs_or_default(args.jobs)
    if args.pair_timeout is not None and not (math.isfinite(args.pair_timeout) and args.pair_timeout > 0):
        raise BadInput(f"--pair-timeout: must be a finite number of seconds > 0, got {args.pair_timeout!r}")
    running = [args.reference, *(args.simulator or [n for n in SIMULATORS if available(n) is None])]
    options = _set_options(args.set_options, running)
    if args.duration is not None:
        params = load_params(args.params)
        check = argparse.Namespace(**{**vars(args), "scenario": args.scenario or list(SCENARIOS),
                                      "simulator": running[1:]})
        _check_memory(check, params)
    config = configure(scenarios=args.scenario, simulators=args.simulator, reference=args.reference,
                       params=args.params, simulator_params=sim_files, simulator_options=options,
                       model_files={flag: getattr(args, flag) for flag in FORMATS}, duration=args.duration,
                       controller=args.controller, profile=args.profile,
                       reference_from_model=args.reference_from_model)
    args.scenario, args.simulator = list(config.scenarios), list(config.simulators)
    args.unavailable, args.full_duration = dict(config.unavailable), dict(config.full_duration)
    args.expect_differences, args.defaults_in_force = dict(config.expect_differences), dict(config.defaults_in_force)
    preflight(Path(args.out), force=args.force)  # before anything runs, not after
    return Setup(args, config.params, dict(config.simulator_params),
                 {k: dict(v) for k, v in config.simulator_options.items()}, dict(config.model_cards))


@sigterm_as_interrupt  # a kill unwinds like Ctrl-C, so the half-written output folder is removed on the way out
def main(argv: Sequence[str] | None = None, prog: str = "compare.py") -> int:
    return _main(argv, prog)


def _main(argv: Sequence[str] | None, prog: str) -> int:
    try:
        setup = parse(argv, prog)
        args, params, sim_params, sim_options = setup.args, setup.params, setup.sim_params, setup.sim_options
        tolerances = load_tolerances(args.tolerances)
        for sim in [args.reference, *args.simulator]:
            tolerances.for_simulator(sim)
    except (BadInput, ParameterError, ToleranceError, OutputError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2

    for name, why in args.unavailable.items():
        print(f"{prog}: note: {why}: left out of this run", file=sys.stderr)
    progress = Progress(len(args.scenario) * len(args.simulator), args.quiet)
    try:
        comparison = compare(args.scenario, args.simulator, reference=args.reference, params=params,
                             simulator_params=sim_params, simulator_options=sim_options, tolerances=tolerances,
                             progress=progress, model_cards=setup.cards,
                             reference_from_model=args.reference_from_model, full_duration=args.full_duration,
                             jobs=args.jobs, pair_timeout=args.pair_timeout, verbose=not args.quiet,
                             expect_differences=args.expect_differences)
        comparison.unavailable = dict(args.unavailable)
        if args.defaults_in_force:
            from ..studies.ablation import DefaultsInForce

            comparison.sections.append(DefaultsInForce(args.defaults_in_force))
        if args.study:
            from ..studies import study

            if not args.quiet:
                print("the Section 7.2 study ...", file=sys.stderr, flush=True)
            names = list(dict.fromkeys([args.reference, *args.simulator]))
            t_study = time.perf_counter()
            comparison.sections.append(study.run(names, params, jobs=args.jobs))
            comparison.timings["study_s"] = time.perf_counter() - t_study
        with _paper_sections(comparison, args, prog):
            write_outputs(comparison, Path(args.out), force=args.force, provenance=_provenance(args, argv, prog),
                          plots=not args.no_plots)
    except OutputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except SimulationFailed as exc:  # the reference itself: nothing can be judged
        print(f"{prog}: error: the reference failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; the previous report is untouched", file=sys.stderr)
        return 130
    _print_matrix(comparison)
    failed = [s for s in comparison.sections if getattr(s, "error", None)]
    for section in failed:
        print(f"{prog}: error: the report's {section.key} could not be computed ({section.error}); the rest of the "
              "report is complete", file=sys.stderr)
    if not args.quiet:
        print(f"wrote {args.out}", file=sys.stderr)
    return 0 if comparison.all_as_expected and not failed else 1


@contextlib.contextmanager
def _paper_sections(comparison: Comparison, args: argparse.Namespace, prog: str) -> Iterator[None]:
    """Add the paper's claims checked (summary.json ``paper_claims``), the video and the paper's figures redrawn to
    ``comparison``: the report's sections at its top, computed from this run.

    The slowest claim (rider mass: a bisection of short runs, ~7 s) needs only the parameters: it is checked when the
    run includes fig8-closed-loop at full length (otherwise it is "not checkable" in this run, saying so), and with
    ``--jobs`` > 1 on another process while this one draws the report, waited for when the report shows it."""
    from ..report.animate import VideoSection
    from ..studies.claims import CLAIMS, ClaimsSection, paper_claims
    from ..studies.claims.open_questions import rider_mass_claim, rider_mass_not_run
    from ..studies.paperfigs import PaperFiguresSection

    rider = "rider-mass-improves-stability"
    pool = future = None
    t0 = time.perf_counter()
    fig8 = comparison.scenarios.get("fig8-closed-loop")
    claims: Any
    if fig8 is None or fig8.duration_s < SCENARIOS[fig8.name].duration_s:  # its own runs: only in a full run
        why = ("its own runs (the gain margin and the recovered tilt against mf, about 7 s) are made only when the "
               "run includes fig8-closed-loop at full length")
        claims = figures_claims = paper_claims(comparison, computed={rider: rider_mass_not_run(why)})
    else:
        if args.jobs > 1:
            from concurrent.futures import ProcessPoolExecutor
            from multiprocessing import get_context

            try:
                pool = ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn"))
                future = pool.submit(rider_mass_claim, comparison.params)
            except (OSError, RuntimeError):  # no process to spare: compute it here
                pool = future = None
        if future is None:
            claims = figures_claims = paper_claims(comparison)
        else:
            done = {c["id"]: c for c in paper_claims(comparison, only=[c for c in CLAIMS if c != rider])}

            def claims() -> list[dict[str, Any]]:
                try:
                    done[rider] = future.result()
                except Exception:  # noqa: BLE001 - the worker died: compute it here instead
                    done[rider] = rider_mass_claim(comparison.params)
                return paper_claims(comparison, computed=done)

            figures_claims = list(done.values())
    comparison.timings["claims_s"] = time.perf_counter() - t0  # those computed here (the rider's may go on elsewhere)
    comparison.sections += [ClaimsSection(claims), VideoSection(comparison, enabled=not args.no_video, prog=prog),
                            PaperFiguresSection(comparison, figures_claims, enabled=not args.no_plots)]
    try:
        yield
    except BaseException:
        if pool is not None:  # interrupted: do not wait for the claim (the worker ends when it is done)
            pool.shutdown(wait=False, cancel_futures=True)
        raise
    if pool is not None:
        pool.shutdown(wait=True)


#: The options that change nothing a report holds (where it goes, how fast, how much is printed): left out of the
#: command line the report records, so that the same inputs give the same report.
_NOT_RECORDED = {"--out": True, "--jobs": True, "--pair-timeout": True, "--force": False, "--quiet": False}


def _provenance(args: argparse.Namespace, argv: Sequence[str] | None, prog: str) -> Any:
    """The command line (without the options of :data:`_NOT_RECORDED`) and the input files of this run."""
    from ..core.modelfiles import MODEL_FILES, model_file
    from ..report.provenance import Provenance

    words, skip = [], False
    for word in (sys.argv[1:] if argv is None else list(argv)):
        if skip:
            skip = False
            continue
        name = word.split("=", 1)[0]
        if name in _NOT_RECORDED:
            skip = _NOT_RECORDED[name] and "=" not in word
            continue
        words.append(word)
    program = "python scripts/compare.py" if prog == "compare.py" else prog
    files: list[tuple[str, str]] = []
    notes: list[tuple[str, str]] = []
    if args.params:
        files.append(("parameter file", args.params))
    else:
        notes.append(("parameter file", "none: the built-in values of the paper's Tables 1 and 3"))
    files += [(f"parameter file of {item.partition('=')[0]}", item.partition("=")[2])
              for item in args.simulator_params]
    if args.tolerances:
        files.append(("tolerance file", args.tolerances))
    else:
        import importlib.resources

        files.append(("tolerance file (packaged)",
                      str(importlib.resources.files("unicycle_xval.judge").joinpath("tolerances.toml"))))
    given = {flag: getattr(args, flag) for flag in FORMATS if getattr(args, flag, None)}
    files += [(f"model file (--{flag})", path) for flag, path in given.items()]
    replaced = {FORMATS[flag].stock for flag in given} | ({"scene.xml"} if "mjcf" in given else set())
    files += [("model template (filled with the parameters)", str(model_file(name)))
              for name in MODEL_FILES if name not in replaced]
    return Provenance([program, *words], files, notes)


def _print_matrix(comparison: Comparison) -> None:
    for r in comparison.results:
        mark = "" if r.as_expected else f"   <-- UNEXPECTED (expected {r.expected})"
        figs = (f"max|dphi| {r.metrics['max_abs_phi_err_deg']:.3g} deg, max|dx| {r.metrics['max_abs_x_err_m'] * 1e3:.3g} mm"
                if r.verdict != "failed" else r.diagnosis)
        print(f"{r.scenario:25s} {r.simulator:18s} {r.verdict:8s} {figs}{mark}")
