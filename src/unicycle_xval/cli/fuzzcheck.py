"""The fuzzer's properties: run one :class:`~unicycle_xval.cli.draws.Draw` through the commands a user would
run, in this process, and say what is wrong with the outcome.

For every draw:

- ``compare`` on its scenario with every available simulator ends with exit 0 or 1 and a complete report
  (every pair, ``summary.json``, ``report.md``, ``report.html``, every section computed or saying why not), or
  with exit 2 and one line; never an exception; and no simulator refuses the (valid) unicycle;
- every ``flagged`` pair has causes, every ``failed`` one a diagnosis, and a pair that is not as expected is put
  down to a physical cause (:data:`PHYSICAL`);
- one pair run alone gives the same numbers as in the full run, and (``check_jobs``) ``--jobs 2`` writes the same
  bytes as ``--jobs 1`` (``timings.json`` aside);
- the draw's extra command (``model-card``, ``linearise``, ``sweep``, ``paper-figures``, ``identify`` on a
  synthetic log, the Gymnasium environment's ``check_env``, the dm_control task) ends the same way: done, or one
  line, never an exception.

Each problem is a :class:`Problem` (its kind, a short name for grouping, and the detail).
"""

from __future__ import annotations

import contextlib
import io
import json
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from ..core.params import ParameterError
from .draws import Draw

#: The causes that explain a pair that is not as expected by physics the reference does not have (or by the
#: trajectory's own sensitivity): anything else (``model``, ``engine-failed``, no cause at all) is a finding.
PHYSICAL = frozenset({"slip", "lift-off", "penetration", "integration", "constraint", "chaos", "stiction"})
#: Files of a complete report.
REPORT_FILES = ("summary.json", "report.md", "report.html", "timings.json")


@dataclass(frozen=True)
class Problem:
    kind: str  # e.g. "compare: traceback", "compare: unexplained verdict"
    detail: str

    def __str__(self) -> str:
        return f"{self.kind}: {self.detail}"


@dataclass
class Outcome:
    """What one command did: its exit code (None: it raised), its stderr, and the exception's last frames."""

    code: int | None
    err: str
    trace: str = ""


def run_command(argv: Sequence[str]) -> Outcome:
    """``unicycle-xval ARGV`` in this process, its output captured."""
    from . import main

    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(list(argv))
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - what the fuzzer looks for
        return Outcome(None, err.getvalue(), _trace(exc))
    if code == 130:  # the command was interrupted (Ctrl-C, SIGTERM): so is the fuzzer
        raise KeyboardInterrupt
    return Outcome(code, err.getvalue())


def _trace(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)[-3:]
    where = " <- ".join(f"{Path(f.filename).name}:{f.lineno} {f.name}" for f in reversed(frames))
    return f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''} [{where}]"


def _ended_well(command: str, outcome: Outcome, allowed: tuple[int, ...] = (0, 1)) -> list[Problem]:
    """An exit code the command documents, and for exit 2 one line of error."""
    if outcome.code is None:
        return [Problem(f"{command}: traceback", outcome.trace)]
    if outcome.code == 2:
        errors = [line for line in outcome.err.splitlines() if line.strip() and ": note: " not in line]
        if len(errors) != 1 or ": error: " not in errors[0]:
            return [Problem(f"{command}: refusal not one line", " | ".join(errors)[:400])]
        return []
    if outcome.code not in allowed:
        return [Problem(f"{command}: exit code", f"{outcome.code}: {outcome.err.strip()[-300:]}")]
    return []


def refusal(outcome: Outcome) -> str | None:
    """The one line of an exit-2 outcome (what was refused), else None."""
    if outcome.code != 2:
        return None
    return next((line for line in outcome.err.splitlines() if ": error: " in line), "")


# --- compare -----------------------------------------------------------------------------------------------------

def _compare_argv(draw: Draw, params: Path, out: Path, *extra: str) -> list[str]:
    argv = ["compare", "--params", str(params), "--scenario", draw.scenario, "--out", str(out), "--no-video",
            "--quiet"]
    if draw.duration_s is not None:
        argv += ["--duration", repr(draw.duration_s)]
    if "--simulator" not in extra:
        argv += [word for name in draw.simulators for word in ("--simulator", name)]
    return argv + list(extra)


def _judged(result: dict[str, Any]) -> dict[str, Any]:
    """What a pair's numbers are (without its run time)."""
    return {k: result[k] for k in ("verdict", "metrics", "figures", "bars", "diagnosis_causes", "diagnosis") if k in result}


def check_compare(draw: Draw, params: Path, folder: Path) -> tuple[list[Problem], Outcome]:
    out = folder / "compare"
    outcome = run_command(_compare_argv(draw, params, out, "--jobs", "1"))
    problems = _ended_well("compare", outcome)
    line = refusal(outcome) or ""
    named = line.partition(": error: --simulator ")[2].partition(":")[0]
    if named and named != "lagrange":  # a drawn unicycle is valid: an engine the suite sets up must take it (the
        # reference may refuse a plant too stiff for its RK4 sub-steps, up front: what the issue asks of it)
        problems.append(Problem("compare: a simulator refuses a valid unicycle", line.split(": error: ", 1)[1]))
    if problems or outcome.code == 2:
        return problems, outcome
    missing = [name for name in REPORT_FILES if not (out / name).is_file()]
    if missing:
        return [Problem("compare: incomplete report", f"missing {', '.join(missing)}")], outcome
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    from ..core.simulators import SIMULATORS

    wanted = set(draw.simulators) or {s for s in SIMULATORS if s not in summary["unavailable"]}
    got = {r["simulator"] for r in summary["results"]}
    if got != wanted:
        problems.append(Problem("compare: pairs missing", f"{sorted(wanted - got)}"))
    for key, section in summary.items():
        if isinstance(section, dict) and "error" in section:
            problems.append(Problem(f"compare: section {key} failed", str(section["error"])[:300]))
    for r in summary["results"]:
        pair = f"{r['scenario']}/{r['simulator']}"
        if r["verdict"] == "flagged" and not r.get("diagnosis_causes"):
            problems.append(Problem("compare: flagged without a cause", pair))
        elif r["verdict"] == "failed" and not r.get("diagnosis"):
            problems.append(Problem("compare: failed without a diagnosis", pair))
        elif r["verdict"] != r["expected_verdict"] and not (set(r.get("diagnosis_causes") or ()) & PHYSICAL):
            if not (r["verdict"] == "agree" and r.get("expected_reason")):  # a lenient expected difference
                problems.append(Problem("compare: unexplained verdict",
                                        f"{pair} {r['verdict']} (expected {r['expected_verdict']}), causes "
                                        f"{r.get('causes')}: {str(r.get('diagnosis'))[:200]}"))
    by_sim = {r["simulator"]: r for r in summary["results"]}
    if draw.alone in by_sim:  # the same pair alone: the same numbers
        alone = folder / "alone"
        single = run_command(_compare_argv(draw, params, alone, "--jobs", "1", "--simulator", draw.alone))
        if single.code in (0, 1):
            lone = json.loads((alone / "summary.json").read_text(encoding="utf-8"))["results"][0]
            if _judged(lone) != _judged(by_sim[draw.alone]):
                problems.append(Problem("compare: depends on the other pairs",
                                        f"{draw.scenario}/{draw.alone} alone differs from the full run"))
        else:
            problems += _ended_well("compare alone", single) or [
                Problem("compare alone: refused", refusal(single) or "")]
    if draw.check_jobs:
        two = folder / "jobs2"
        parallel = run_command(_compare_argv(draw, params, two, "--jobs", "2"))
        problems += _ended_well("compare --jobs 2", parallel)
        if parallel.code in (0, 1):
            differ = [str(p.relative_to(out)) for p in sorted(out.rglob("*")) if p.is_file()
                      and p.name != "timings.json" and not _same(p, two / p.relative_to(out))]
            if differ:
                problems.append(Problem("compare: --jobs 2 differs", ", ".join(differ[:5])))
    return problems, outcome


def _same(a: Path, b: Path) -> bool:
    return b.is_file() and a.read_bytes() == b.read_bytes()


# --- the other commands ------------------------------------------------------------------------------------------

def _model_card(draw: Draw, params: Path, folder: Path) -> list[Problem]:
    from ..core.modelfiles import MODEL_FILES, model_file

    problems = []
    for name in MODEL_FILES:
        if name.endswith((".xml", ".urdf")) and name != "scene.xml":
            outcome = run_command(["model-card", "--params", str(params), str(model_file(name))])
            problems += _ended_well(f"model-card {name}", outcome)
    return problems


def _linearise(draw: Draw, params: Path, folder: Path) -> list[Problem]:
    argv = ["linearise", "--params", str(params), "--simulator", "lagrange", "--simulator", "mujoco",
            "--simulator", "pymunk", "--grid", "5", "--no-recovery", "--along-states", "3", "--out",
            str(folder / "linearise"), "--quiet"]
    return _ended_well("linearise", run_command(argv))


def _sweep(draw: Draw, params: Path, folder: Path) -> list[Problem]:
    kp = draw.params().controller.Kp  # half to twice the unicycle's own gain
    argv = ["sweep", "--params", str(params), "--simulator", "mujoco", "--scenario", draw.scenario, "--random", "2",
            "--axis", f"Kp={kp / 2!r}:{kp * 2!r}:2", "--duration", "0.2", "--executor", "serial",
            "--out", str(folder / "sweep")]
    return _ended_well("sweep", run_command(argv))


def _paper_figures(draw: Draw, params: Path, folder: Path) -> list[Problem]:
    argv = ["paper-figures", "--params", str(params), "--simulator", "mujoco", "--duration", "0.2", "--jobs", "1",
            "--out", str(folder / "paper"), "--quiet"]
    return _ended_well("paper-figures", run_command(argv))


def _gym(draw: Draw, params: Path, folder: Path) -> list[Problem]:
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    from ..integrations.gym import ENV_ID

    try:
        env = gymnasium.make(ENV_ID, params=draw.params(), render_mode="rgb_array", width=64, height=48)
    except ParameterError:
        return []  # refused with a reason: what a user is told
    except Exception as exc:  # noqa: BLE001
        return [Problem("gym: make", _trace(exc))]
    try:
        check_env(env.unwrapped, skip_render_check=False)
    except Exception as exc:  # noqa: BLE001
        return [Problem("gym: check_env", _trace(exc))]
    finally:
        env.close()
    return []


def _dm(draw: Draw, params: Path, folder: Path) -> list[Problem]:
    import numpy as np

    from ..integrations.dm import balance_environment

    try:
        env = balance_environment(params=draw.params(), time_limit=0.2)
        step = env.reset()
        for _ in range(20):
            step = env.step(np.zeros(env.action_spec().shape))
        values = np.concatenate([np.ravel(v) for v in step.observation.values()])
    except ParameterError:
        return []
    except Exception as exc:  # noqa: BLE001
        return [Problem("dm: episode", _trace(exc))]
    if not np.all(np.isfinite(values)):
        return [Problem("dm: episode", "an observation is not finite")]
    return []


def _identify(draw: Draw, params: Path, folder: Path) -> list[Problem]:
    """A synthetic MuJoCo log of the drawn unicycle (0.3 s of the motor-actuated Fig. 8, its frame 10 % harder to
    turn) identified by lagrange and MuJoCo from the drawn values: done or one line."""
    import dataclasses

    from ..core.loop import SimulationFailed
    from ..core.scenarios import SCENARIOS
    from ..studies.identify.synthetic import Sensors, synthetic_log, write_log

    unicycle = draw.params()
    try:
        truth = unicycle.replace(plant={"If": unicycle.plant.If * 1.1})
        scenario = dataclasses.replace(SCENARIOS["fig8-closed-loop-motor"], duration_s=0.3)
        log = synthetic_log("mujoco", truth, scenario, Sensors(seed=0))
    except (ParameterError, SimulationFailed, ValueError):
        return []  # no log to identify from (a unicycle MuJoCo refuses is compare's finding)
    write_log(log, folder / "log.csv")
    argv = ["identify", "--log", str(folder / "log.csv"), "--params", str(params), "--fit", "If,mu_phi",
            "--simulator", "lagrange", "--simulator", "mujoco", "--jobs", "1", "--no-sysid", "--no-plots",
            "--out", str(folder / "identify"), "--quiet"]
    return _ended_well("identify", run_command(argv))


EXTRA_CHECKS: dict[str, Callable[[Draw, Path, Path], list[Problem]]] = {
    "model-card": _model_card, "linearise": _linearise, "sweep": _sweep, "paper-figures": _paper_figures,
    "gym": _gym, "dm": _dm, "identify": _identify,
}


@dataclass
class Checked:
    """One draw checked: its problems, and what compare did (``refused``: its one line, when it refused)."""

    problems: list[Problem]
    compare_code: int | None
    refused: str | None = None


def check(draw: Draw, folder: Path) -> Checked:
    """Run ``draw`` through compare and its extra command in ``folder`` (left as it is, for a look)."""
    folder.mkdir(parents=True, exist_ok=True)
    params = folder / "params.toml"
    params.write_text(draw.params_toml(), encoding="utf-8")
    problems, outcome = check_compare(draw, params, folder)
    if outcome.code != 2:  # a unicycle compare refuses is refused by every command: nothing more to learn
        problems += EXTRA_CHECKS[draw.extra](draw, params, folder)
    return Checked(problems, outcome.code, refusal(outcome))

