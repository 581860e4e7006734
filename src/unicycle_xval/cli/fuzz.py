"""``unicycle-xval fuzz``: the whole pipeline fuzzed with Hypothesis, on unicycles nobody tuned for.

Each example is a :class:`~unicycle_xval.cli.draws.Draw` (a physically valid unicycle, controller, sensor,
scenario and one more command) checked by :func:`~unicycle_xval.cli.fuzzcheck.check`. A failure is shrunk by
Hypothesis to its smallest case (towards Table 1), within a time budget: past it, no new case is run and the
smallest failing one found so far is the answer. Writes ``DIR/fuzz.json`` and ``DIR/fuzz.md`` (what was drawn,
how each run ended, every problem found with its smallest case) and, with ``--regressions DIR``, each smallest
case as a regression case (``examples/regressions/fuzz-*.toml``; ``tests/test_regressions.py`` runs them).

The examples are split over ``--workers`` campaigns (seeds ``SEED``, ``SEED + 1``, ...) on the sweeps'
executors: this process, a local process pool, or a Dask cluster.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
import tempfile
import time
from collections import Counter
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from ..core import atomic
from .common import BadInput, Parser, executor, out_folder, sigterm_as_interrupt
from .draws import Draw
from .fuzzcheck import Checked, Problem, check

DESCRIPTION = """Fuzz the whole pipeline: draw physically valid unicycles (every mass, length, inertia and
friction over two decades around Table 1), controllers, sensors and scenarios with Hypothesis, run each through
compare (every simulator) and one more command (model-card, linearise, sweep, paper-figures, the Gymnasium and
dm_control environments), and report every run that ends with a traceback, an incomplete report, an unexplained
verdict or numbers that depend on what else ran. Needs Hypothesis (python -m pip install hypothesis)."""


@dataclass
class Campaign:
    """What one campaign found: how many examples ran, how compare ended, what it refused, the problems (each
    with its smallest case)."""

    examples: int = 0
    codes: Counter = field(default_factory=Counter)
    refusals: Counter = field(default_factory=Counter)
    found: dict[str, tuple[Draw, str]] = field(default_factory=dict)  # kind -> (smallest case, detail)
    seconds: float = 0.0
    kept: str | None = None  # the folder holding the failing cases' outputs

    def merge(self, other: "Campaign") -> None:
        self.examples += other.examples
        self.codes.update(other.codes)
        self.refusals.update(other.refusals)
        for kind, case in other.found.items():
            self.found.setdefault(kind, case)
        self.seconds += other.seconds
        self.kept = self.kept or other.kept


class _Found(Exception):
    """A problem, raised for Hypothesis to shrink; one class per kind, so that Hypothesis keeps them apart."""


_KINDS: dict[str, type[_Found]] = {}


def _raise(problem: Problem) -> None:
    cls = _KINDS.setdefault(problem.kind, type(f"Found[{problem.kind}]", (_Found,), {}))
    raise cls(str(problem))


def campaign(examples: int, seed: int, *, shrink_budget_s: float = 120.0, verbose: bool = True,
             work: str | None = None) -> Campaign:
    """Run ``examples`` draws from Hypothesis with ``seed`` and shrink each distinct problem (by kind) within
    ``shrink_budget_s`` seconds of the first failure."""
    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as hseed

    from .draws import strategy

    result = Campaign()
    seen: dict[str, Checked] = {}  # by the case's text (a Draw holds dicts)
    first_failure: list[float] = []
    start = time.perf_counter()
    root = Path(work or tempfile.mkdtemp(prefix="unicycle-xval-fuzz-"))

    def checked(draw: Draw) -> Checked | None:
        key = draw.case_toml()
        if key in seen:
            return seen[key]
        if first_failure and time.perf_counter() - first_failure[0] > shrink_budget_s:
            return None  # past the budget: no new case (the smallest failing one so far stands)
        folder = root / f"case-{len(seen):04d}"
        outcome = check(draw, folder)
        seen[key] = outcome
        if not outcome.problems:  # a few MB each: only a failing case's outputs are kept, for a look
            shutil.rmtree(folder, ignore_errors=True)
        if len(seen) <= examples or outcome.problems:
            result.examples += 1
            result.codes[str(outcome.compare_code)] += 1
            if outcome.refused:
                result.refusals[_reason(outcome.refused)] += 1
        if verbose:
            mark = "ok" if not outcome.problems else "FOUND " + "; ".join(p.kind for p in outcome.problems)
            print(f"fuzz [{len(seen)}] {draw.summary()} -> exit {outcome.compare_code}: {mark}", file=sys.stderr,
                  flush=True)
        return outcome

    @settings(max_examples=examples, deadline=None, database=None, report_multiple_bugs=True,
              suppress_health_check=list(HealthCheck), phases=[Phase.generate, Phase.shrink], print_blob=False)
    @hseed(seed)
    @given(strategy())
    def prop(draw: Draw) -> None:
        outcome = checked(draw)
        if outcome is None or not outcome.problems:
            return
        if not first_failure:
            first_failure.append(time.perf_counter())
        problem = outcome.problems[0]
        result.found[problem.kind] = (draw, problem.detail)  # the last one recorded is Hypothesis's smallest
        _raise(problem)

    try:
        prop()
    except _Found:
        pass
    except BaseExceptionGroup as group:  # several distinct problems (anything else is raised again)
        _, rest = group.split(_Found)
        if rest is not None:
            raise rest from None
    finally:
        if root.is_dir() and not any(root.iterdir()):
            root.rmdir()
    result.seconds = time.perf_counter() - start
    result.kept = str(root) if root.is_dir() else None
    return result


def _reason(line: str) -> str:
    """A refusal's line without the numbers (so that the same reason counts once)."""
    text = line.split(": error: ", 1)[-1]
    return "".join("#" if ch.isdigit() else ch for ch in text)[:160]


def _campaign_json(c: Campaign) -> dict[str, Any]:
    return {
        "examples": c.examples, "seconds": round(c.seconds, 1), "compare_exit_codes": dict(sorted(c.codes.items())),
        "refusals": dict(c.refusals.most_common()),
        "found": [{"kind": kind, "detail": detail, "case": draw.to_json(), "summary": draw.summary()}
                  for kind, (draw, detail) in sorted(c.found.items())],
        "failing_outputs": c.kept,
    }


def _markdown(data: dict[str, Any], command: str) -> str:
    lines = ["# unicycle-xval fuzz", "", f"`{command}`: {data['examples']} examples in {data['seconds']:.0f} s "
             f"(compare's exit codes: {', '.join(f'{k}: {v}' for k, v in data['compare_exit_codes'].items())}).",
             ""]
    if data["refusals"]:
        lines += ["Refused up front (exit 2, one line):", ""]
        lines += [f"- {n} x {reason}" for reason, n in data["refusals"].items()] + [""]
    if not data["found"]:
        lines += ["No problem found: every run ended with a complete report or one line, every verdict explained, "
                  "the same numbers whatever else ran."]
    else:
        lines += [f"{len(data['found'])} problem(s) found, each with its smallest case:", ""]
        lines += [f"- **{f['kind']}**: {f['detail']}  \n  case: {f['summary']}" for f in data["found"]]
        if data.get("failing_outputs"):
            lines += ["", f"The failing cases' outputs are in `{data['failing_outputs']}`."]
    return "\n".join(lines) + "\n"


def _one_campaign(args: tuple[int, int, float]) -> Campaign:
    examples, seed, budget = args
    return campaign(examples, seed, shrink_budget_s=budget, verbose=False)


def _parser(prog: str) -> argparse.ArgumentParser:
    p = Parser(prog=prog, description=DESCRIPTION)
    p.add_argument("--examples", type=int, default=100, help="draws in all (default: 100; about 10 s each)")
    p.add_argument("--seed", type=int, default=0, help="Hypothesis seed (each worker's campaign: SEED + i)")
    p.add_argument("--shrink-budget", type=float, default=300.0, metavar="SECONDS",
                   help="seconds of shrinking after the first failure (default: 300)")
    p.add_argument("--executor", choices=("serial", "process", "dask"), default="serial",
                   help="where the campaigns run (default: this process, with progress)")
    p.add_argument("--workers", type=int, default=1, help="campaigns side by side (default: 1)")
    p.add_argument("--scheduler", default=None, help="with --executor dask: an existing scheduler")
    p.add_argument("--out", default="reports/fuzz", help="output folder for fuzz.json and fuzz.md")
    p.add_argument("--regressions", default=None, metavar="DIR",
                   help="write each problem's smallest case there as a regression case (fuzz-*.toml)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


@sigterm_as_interrupt
def main(argv: Sequence[str] | None = None, prog: str = "fuzz.py") -> int:
    try:
        args = _parser(prog).parse_args(argv)
        for name in ("examples", "workers"):
            if getattr(args, name) < 1:
                raise BadInput(f"--{name}: must be a whole number >= 1, got {getattr(args, name)}")
        out = out_folder(args.out)
        try:
            import hypothesis  # noqa: F401
        except ImportError:
            raise BadInput("needs Hypothesis: python -m pip install -e \".[fuzz]\" (or hypothesis)") from None
    except BadInput as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    total = Campaign()
    shares = [args.examples // args.workers + (i < args.examples % args.workers) for i in range(args.workers)]
    jobs = [(n, args.seed + i, args.shrink_budget) for i, n in enumerate(shares) if n]
    try:
        with ExitStack() as stack:
            pool = executor(stack, args.executor, args.workers, args.scheduler)
            if pool is None:
                for n, seed, budget in jobs:
                    total.merge(campaign(n, seed, shrink_budget_s=budget, verbose=not args.quiet))
            else:
                for one in pool.map(_one_campaign, jobs):
                    total.merge(one)
    except BadInput as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    data = _campaign_json(total)
    command = " ".join(["unicycle-xval fuzz", *(argv if argv is not None else sys.argv[1:])])
    out.mkdir(parents=True, exist_ok=True)
    atomic.write_text(out / "fuzz.json", json.dumps(data, indent=2) + "\n")
    atomic.write_text(out / "fuzz.md", _markdown(data, command))
    if args.regressions:
        folder = Path(args.regressions)
        folder.mkdir(parents=True, exist_ok=True)
        for kind, (draw, detail) in total.found.items():
            name = hashlib.sha256(draw.case_toml().encode()).hexdigest()[:8]
            atomic.write_text(folder / f"fuzz-{name}.toml",
                              draw.case_toml(f"Found by `{command}`:\n{kind}: {detail}"))
    print(_markdown(data, command), end="")
    return 1 if total.found else 0
