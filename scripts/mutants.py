"""The deliberate bugs of docs/testing.md ("Testing the tests"), each put into a copy of the tree alone, and the
test suite run against it: every one must fail the suite, and this says how long it took to.

    python scripts/mutants.py                 # every bug, the whole suite (python -m pytest -x) against each
    python scripts/mutants.py --named         # every bug, only the tests the table names (quick)
    python scripts/mutants.py --bug mujoco-step-4x --bug filter-coefficient

Exit 0 when every bug is caught, 1 when one survives, 2 on bad input. The copy is every file git tracks (as it is
in the working tree) in a temporary folder, run with ``PYTHONPATH=<copy>/src``, so the checkout itself is never
edited.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Bug:
    """One deliberate bug: in ``file`` (relative to the repository), ``old`` (which must occur once) becomes
    ``new``; ``tests`` are the test files (or node ids) that the table says catch it."""

    name: str
    what: str
    file: str
    old: str
    new: str
    tests: tuple[str, ...]


BUGS: tuple[Bug, ...] = (
    Bug("verdict-ignores-x", "the verdict ignores the x error", "src/unicycle_xval/judge/pairs.py",
        "if k in metrics and metrics[k] > bound}",
        'if k in metrics and k != "max_abs_x_err_m" and metrics[k] > bound}', ("tests/test_judge.py",)),
    Bug("mujoco-step-4x", "MuJoCo's step 4x (1e-3 s)", "src/unicycle_xval/engines/mujoco_model.py",
        "DEFAULT_TIMESTEP = 2.5e-4", "DEFAULT_TIMESTEP = 1e-3", ("tests/test_conformance.py",)),
    Bug("mujoco-step-2x", "MuJoCo's step 2x (5e-4 s)", "src/unicycle_xval/engines/mujoco_model.py",
        "DEFAULT_TIMESTEP = 2.5e-4", "DEFAULT_TIMESTEP = 5e-4", ("tests/test_conformance.py",)),
    Bug("pybullet-step-2x", "PyBullet's step 2x", "src/unicycle_xval/engines/pybullet.py",
        '"timestep": Option(1e-4, positive,', '"timestep": Option(2e-4, positive,', ("tests/test_conformance.py",)),
    Bug("pymunk-step-2x", "Pymunk's step 2x", "src/unicycle_xval/engines/pymunk.py",
        '"timestep": Option(1e-4, positive,', '"timestep": Option(2e-4, positive,', ("tests/test_conformance.py",)),
    Bug("drake-step-2x", "Drake's step 2x", "src/unicycle_xval/engines/drake_config.py",
        "DEFAULT_TIMESTEP = 2.5e-4", "DEFAULT_TIMESTEP = 5e-4", ("tests/test_conformance.py",)),
    Bug("acceleration-threshold", "the acceleration-route threshold 1e4 instead of 1e-4",
        "src/unicycle_xval/judge/diagnose.py", "if abs(diff[worst, j]) > 1e-4 * scale:",
        "if abs(diff[worst, j]) > 1e4 * scale:", ("tests/test_diagnose.py",)),
    Bug("impratio", "MuJoCo's impratio 10 -> 1 in models/scene.xml", "models/scene.xml",
        'impratio="10"', 'impratio="1"', ("tests/test_mujoco_defaults.py", "tests/test_conformance.py")),
    Bug("filter-coefficient", "the controller's filter coefficient x 0.999", "src/unicycle_xval/core/controller.py",
        "self._alpha = params.Tf / (params.Tf + h)", "self._alpha = 0.999 * params.Tf / (params.Tf + h)",
        ("tests/test_controller.py",)),
    Bug("mujoco-frame-mass", "the frame's mass 5 % high in the MuJoCo model", "src/unicycle_xval/engines/mujoco_model.py",
        "    frame.mass = p.mf\n", "    frame.mass = 1.05 * p.mf\n",
        ("tests/test_mujoco_model.py", "tests/test_conformance.py")),
    Bug("estimate-ratio-ignored", "the error estimate's Richardson scale at r = 2 whatever the twin's ratio",
        "src/unicycle_xval/judge/pairs.py", "order=get_simulator(name).order, ratio=ratio)",
        "order=get_simulator(name).order, ratio=2.0)", ("tests/test_compare.py",)),
    Bug("ablation-inert-iterations", "Pymunk's solver iterations declared not read on the clamped rig",
        "src/unicycle_xval/engines/pymunk.py", 'return dict.fromkeys(("collision-slop", "shape-friction"),',
        'return dict.fromkeys(("collision-slop", "shape-friction", "iterations"),', ("tests/test_ablation.py",)),
    Bug("ablation-inert-drake-approximation", "Drake's lagged contact approximation declared to change nothing with "
        "a tyre contact", "src/unicycle_xval/engines/drake.py", '        inert = {"sampled-output-ports":',
        '        inert = {"discrete-contact-approximation": "a mutant", "sampled-output-ports":',
        ("tests/test_ablation.py",)),
    Bug("claims-own-runs-when-short", "the delay, IMU and cogging claims' own runs made in a shortened run",
        "src/unicycle_xval/studies/claims/common.py", "    if ran < full:", "    if ran < 0:",
        ("tests/test_claims.py",)),
    Bug("identify-intervals-2x", "identify's intervals twice as wide", "src/unicycle_xval/studies/identify/fit.py",
        "else tq * math.sqrt(max(var, 0.0)) * u.scale", "else 2 * tq * math.sqrt(max(var, 0.0)) * u.scale",
        ("tests/test_identify.py",)),
    Bug("identify-step-sign", "identify's step part with its sign flipped",
        "src/unicycle_xval/studies/identify/problem.py",
        "        return dz / (ratio ** order - 1)", "        return -dz / (ratio ** order - 1)",
        ("tests/test_identify.py",)),
    Bug("identify-delay-sign", "the IMU's delay applied the wrong way", "src/unicycle_xval/studies/identify/problem.py",
        "at = t - delay if self.imu_times is None", "at = t + delay if self.imu_times is None",
        ("tests/test_identify.py",)),
    Bug("identify-input-late", "the log's input applied one sample late",
        "src/unicycle_xval/studies/identify/problem.py",
        'j = np.searchsorted(log.t, ticks + 1e-9 * h, side="right") - 1',
        'j = np.searchsorted(log.t, ticks + 1e-9 * h, side="right") - 2', ("tests/test_identify.py",)),
    Bug("identify-noise-halved", "the log's noise estimated at half", "src/unicycle_xval/studies/identify/problem.py",
        "    return max(s, 1e-9 * float(np.ptp(values)), 1e-15)",
        "    return 0.5 * max(s, 1e-9 * float(np.ptp(values)), 1e-15)", ("tests/test_identify.py",)),
)
def _copy(into: Path) -> None:
    """Every file of the checkout as it is in the working tree (git's tracked files and the untracked ones it does
    not ignore), so that the whole suite runs in the copy as it does here."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, capture_output=True,
                           text=True, check=True).stdout.splitlines()
    for name in files:
        src = ROOT / name
        if src.is_file():
            (into / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, into / name)


def _install_models(copy: Path) -> None:
    """The copy's models/ where its package looks for them (``unicycle_xval.models``, which an install maps to
    the top-level folder): a bug in a model file must reach the copy's runs, not the checkout's models."""
    shutil.copytree(copy / "models", copy / "src" / "unicycle_xval" / "models", dirs_exist_ok=True)


def run(bug: Bug, *, named: bool, timeout: float) -> tuple[bool, float, str]:
    """(caught, seconds until the suite stopped, the first failing test or why not caught)."""
    with tempfile.TemporaryDirectory(prefix=f"mutant-{bug.name}-") as tmp:
        copy = Path(tmp)
        _copy(copy)
        target = copy / bug.file
        text = target.read_text(encoding="utf-8")
        if text.count(bug.old) != 1:
            raise SystemExit(f"mutants.py: error: {bug.name}: {bug.old!r} occurs {text.count(bug.old)} times in "
                             f"{bug.file} (expected once): update BUGS")
        target.write_text(text.replace(bug.old, bug.new), encoding="utf-8")
        _install_models(copy)
        env = {**os.environ, "PYTHONPATH": str(copy / "src")}
        args = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *(bug.tests if named else ())]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(args, cwd=copy, env=env, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return False, time.perf_counter() - t0, f"not failed within {timeout:g} s"
        seconds = time.perf_counter() - t0
        failed = [line for line in proc.stdout.splitlines() if line.startswith(("FAILED", "ERROR"))]
        if proc.returncode == 0:
            return False, seconds, "the suite passed"
        return True, seconds, failed[0] if failed else proc.stdout.strip().splitlines()[-1]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="mutants.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--bug", action="append", metavar="NAME",
                   help=f"a bug to run (repeatable; default: all): {', '.join(b.name for b in BUGS)}")
    p.add_argument("--named", action="store_true", help="run only the tests the table names, not the whole suite")
    p.add_argument("--timeout", type=float, default=1800.0, metavar="SECONDS", help="per bug (default 1800)")
    args = p.parse_args(argv)
    names = {b.name: b for b in BUGS}
    for name in args.bug or []:
        if name not in names:
            print(f"mutants.py: error: --bug: unknown bug {name!r} (expected one of: {', '.join(names)})",
                  file=sys.stderr)
            return 2
    chosen = [names[n] for n in args.bug] if args.bug else list(BUGS)
    survived = 0
    for bug in chosen:
        caught, seconds, why = run(bug, named=args.named, timeout=args.timeout)
        survived += not caught
        print(f"{'caught  ' if caught else 'SURVIVED'} {bug.name:24s} {seconds:6.0f} s  {why}", flush=True)
    return 1 if survived else 0


if __name__ == "__main__":
    raise SystemExit(main())
