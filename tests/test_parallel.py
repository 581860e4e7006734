"""Pairs on worker processes: the same outputs for any --jobs, and an engine that crashes or hangs fails only its
own pair (tested with simulators from a real plugin that really segfaults, aborts and hangs)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

PLUGIN = '''
"""Test-only simulators: the lagrange model, until it crashes or hangs on its 50th control interval."""
import os
import signal
import time

from unicycle_xval.engines.analytic import AnalyticPlant

_BAR = {"max_abs_phi_err_deg": 1e-6, "max_abs_x_err_m": 1e-8, "reason": "the reference's own model"}


class _Breaks(AnalyticPlant):
    tags = ("analytic",)
    tolerance = _BAR

    def _reset(self, *state):
        super()._reset(*state)
        self._k = 0

    def _advance(self, tau):
        self._k += 1
        if self._k == 50:
            self.fail()
        super()._advance(tau)


class Segfaults(_Breaks):
    def fail(self):
        os.kill(os.getpid(), signal.SIGSEGV)


class Aborts(_Breaks):
    def fail(self):
        os.abort()


class Hangs(_Breaks):
    def fail(self):
        time.sleep(3600)
'''

ENTRY_POINTS = """[unicycle_xval.simulators]
segfaults = xval_crash_plugin:Segfaults
aborts = xval_crash_plugin:Aborts
hangs = xval_crash_plugin:Hangs
"""


@pytest.fixture(scope="module")
def env(tmp_path_factory) -> dict[str, str]:
    site = tmp_path_factory.mktemp("site")
    (site / "xval_crash_plugin.py").write_text(PLUGIN)
    info = site / "xval_crash_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: xval-crash-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(ENTRY_POINTS)
    return {**os.environ, "PYTHONPATH": str(site)}


def _compare(env, *args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "scripts/compare.py", *args], capture_output=True, text=True, env=env,
                          cwd=ROOT, timeout=600, **kwargs)


def _tree(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()
            and p.name != "timings.json"}


def test_the_outputs_are_the_same_for_any_number_of_jobs(env, tmp_path):
    args = ["--simulator", "mujoco", "--simulator", "pymunk", "--simulator", "paper", "--scenario",
            "fig8-closed-loop", "--scenario", "fig14-clamped-30deg", "--duration", "1", "--quiet",
            "--no-video"]  # (the video is rendered in the main process, from the reference only)
    trees = []
    for jobs in ("1", "3"):  # in this process, and on more workers than cores (6 pairs: unevenly scheduled)
        proc = _compare(env, *args, "--jobs", jobs, "--out", str(tmp_path / jobs))
        assert proc.returncode == 0, proc.stderr
        trees.append(_tree(tmp_path / jobs))
    assert trees[0] == trees[1]  # CSVs, summary.json, report.md, report.html, figures: byte for byte
    assert {"summary.json", "report.html", "trajectories/fig8-closed-loop/mujoco.csv"} <= trees[0].keys()


def test_a_crashing_or_hanging_engine_fails_only_its_pair(env, tmp_path):
    out = tmp_path / "rep"
    t0 = time.monotonic()
    # (the two crashes take both workers first: the hang and lagrange run on the workers that replace them)
    proc = _compare(env, "--simulator", "segfaults", "--simulator", "aborts", "--simulator", "hangs", "--simulator",
                    "lagrange", "--scenario", "small-angle-5deg", "--duration", "0.5", "--jobs", "2",
                    "--pair-timeout", "4", "--no-video", "--no-plots", "--out", str(out), "--quiet")
    assert proc.returncode == 1, proc.stderr
    assert time.monotonic() - t0 < 120
    results = {(r["scenario"], r["simulator"]): r for r in json.loads((out / "summary.json").read_text())["results"]}
    for scenario in ("small-angle-5deg",):
        assert results[(scenario, "lagrange")]["verdict"] == "agree"
        for sim, why in (("segfaults", "died of SIGSEGV"), ("aborts", "died of SIGABRT"),
                         ("hangs", "did not finish within 4 s")):
            r = results[(scenario, sim)]
            assert r["verdict"] == "failed" and r["diagnosis_causes"] == ["engine-failed"], r
            assert why in r["diagnosis"], r["diagnosis"]


def _children(pid: int) -> list[int]:
    """The live child processes of ``pid`` (from /proc: no tool needed)."""
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            kids.append(int(stat.parent.name))
    return kids


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_an_interrupt_leaves_the_previous_report_and_no_worker(env, tmp_path, sig):
    from unicycle_xval.cli.compare import main

    out = tmp_path / "rep"
    assert main(["--simulator", "lagrange", "--scenario", "small-angle-5deg", "--duration", "0.2", "--jobs", "1",
                 "--out", str(out), "--quiet"]) == 0  # the previous report (written here: no process to start)
    before = _tree(out)
    # As from a terminal: Ctrl-C is not ignored in the run, whatever the test runner's own disposition (a test
    # runner started in the background by a non-interactive shell ignores SIGINT, and every child inherits that).
    proc = subprocess.Popen([sys.executable, "scripts/compare.py", "--simulator", "hangs", "--simulator", "lagrange",
                             "--scenario", "small-angle-5deg", "--jobs", "2", "--out", str(out), "--quiet"],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    while len(_children(proc.pid)) < 2 and time.monotonic() < deadline:  # both workers started
        time.sleep(0.2)
    workers = _children(proc.pid)
    assert workers, "no worker process was started"
    time.sleep(1.0)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "the previous report is untouched" in err
    for pid in workers:  # every worker is gone, not left running the hung engine
        deadline = time.monotonic() + 10
        while Path(f"/proc/{pid}").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not Path(f"/proc/{pid}").exists() or "zombie" in Path(f"/proc/{pid}/status").read_text().lower()
    assert _tree(out) == before


def test_a_script_without_a_main_guard_is_told_why_its_workers_cannot_start(tmp_path):
    """A spawned worker imports the calling script again; without `if __name__ == "__main__":` it cannot start.
    That is said in one error naming the guard, not a BrokenPipeError, nor every pair failed."""
    script = tmp_path / "unguarded.py"
    script.write_text("from unicycle_xval.core.params import DEFAULT\nfrom unicycle_xval.judge.compare import compare\n"
                      "compare(['small-angle-5deg'], ['lagrange', 'paper'], params=DEFAULT, jobs=2)\n")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    last = proc.stderr.strip().splitlines()[-1]
    assert proc.returncode == 1 and last.startswith("RuntimeError: a worker process exited as it started"), last
    assert 'if __name__ == "__main__":' in last and "BrokenPipeError" not in proc.stderr
