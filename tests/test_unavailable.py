"""An engine that is not installed (Drake has wheels for some platforms only): a default run leaves its
simulators out, says so, and keeps its exit code; asking for one by name is bad input with the install hint."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _without_pydrake(tmp_path: Path) -> dict[str, str]:
    """An environment where ``import pydrake`` fails as it does where Drake has no wheel."""
    blocker = tmp_path / "blocker" / "pydrake"
    blocker.mkdir(parents=True)
    (blocker / "__init__.py").write_text('raise ModuleNotFoundError("No module named \'pydrake\'", name="pydrake")\n')
    return {**os.environ, "PYTHONPATH": str(blocker.parent)}


def test_a_default_run_leaves_an_engine_that_is_not_installed_out(tmp_path):
    env = _without_pydrake(tmp_path)
    out = tmp_path / "rep"
    proc = subprocess.run([sys.executable, "scripts/compare.py", "--scenario", "fig14-clamped-30deg", "--duration",
                           "0.1", "--no-video", "--no-plots", "--out", str(out), "--quiet"], capture_output=True, text=True, env=env, cwd=ROOT,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "note: simulator 'drake' is not available" in proc.stderr and "pip install drake" in proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["unavailable"]) == {"drake", "drake-contact"}
    assert {r["simulator"] for r in summary["results"]} >= {"mujoco", "pybullet", "pymunk"}
    assert not {"drake", "drake-contact"} & {r["simulator"] for r in summary["results"]}


def test_asking_for_an_engine_that_is_not_installed_is_bad_input(tmp_path):
    env = _without_pydrake(tmp_path)
    proc = subprocess.run([sys.executable, "scripts/compare.py", "--simulator", "drake", "--out",
                           str(tmp_path / "rep")], capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "--simulator drake: simulator 'drake' is not available" in proc.stderr and "pip install drake" in proc.stderr
