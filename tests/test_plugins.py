"""Simulators from installed packages: an entry point in the group ``unicycle_xval.simulators`` makes a Plant
class a simulator by that name in compare, sweeps and the conformance matrix, with no change to this project.

The plugin here is a real distribution (a ``.dist-info`` folder with ``entry_points.txt`` on ``sys.path``, as pip
leaves it), found by ``importlib.metadata`` in a fresh interpreter: nothing is monkeypatched.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from unicycle_xval.core.scenarios import SCENARIOS

ROOT = Path(__file__).resolve().parents[1]

PLUGIN = '''
"""A throw-away simulator package: the consistent analytic model, and the same without a tolerance."""
from unicycle_xval.engines.analytic import AnalyticPlant


class Demo(AnalyticPlant):
    """The lagrange model, shipped as a plugin."""

    tags = ("analytic", "consistent")
    tolerance = {"max_abs_phi_err_deg": 1e-6, "max_abs_x_err_m": 1e-8,
                 "reason": "the reference's own model: only round-off may differ"}


class Untolerated(AnalyticPlant):
    """A plugin that declares no tolerance."""


class Broken:
    """Not a Plant at all."""


from unicycle_xval.core.simulators import make_plant  # noqa: E402 - the registry itself, while it loads plugins


class Reuses(AnalyticPlant):
    """A plugin that reuses a built-in row through the registry (imported while the registry loads it)."""

    tags = ("analytic", "consistent")
    tolerance = {"max_abs_phi_err_deg": 1e-6, "max_abs_x_err_m": 1e-8, "reason": "the lagrange model"}

    def __init__(self, params, **options):
        super().__init__(params, kind=make_plant("lagrange", params).options["kind"])
'''

ENTRY_POINTS = """
[unicycle_xval.simulators]
demo = xval_demo_plugin:Demo
untolerated = xval_demo_plugin:Untolerated
broken = xval_demo_plugin:Broken
reuses = xval_demo_plugin:Reuses
mujoco = xval_demo_plugin:Demo
"""


def _site(folder: Path, entry_points: str) -> Path:
    (folder / "xval_demo_plugin.py").write_text(PLUGIN)
    info = folder / "xval_demo_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: xval-demo-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(entry_points)
    (info / "RECORD").write_text("")
    return folder


@pytest.fixture(scope="module")
def plugin_path(tmp_path_factory) -> Path:
    return _site(tmp_path_factory.mktemp("site"), ENTRY_POINTS)


@pytest.fixture(scope="module")
def demo_only(tmp_path_factory) -> Path:
    """Only the well-formed plugin (a registered simulator without a tolerance stops every default run: the
    run must say which tolerance it needs, as the test above shows)."""
    return _site(tmp_path_factory.mktemp("demo"), "[unicycle_xval.simulators]\ndemo = xval_demo_plugin:Demo\n")


def _run(plugin_path: Path, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(plugin_path), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env, timeout=600,
                          cwd=cwd or ROOT)


def test_a_plugin_is_a_simulator_of_compare(plugin_path, tmp_path):
    out = tmp_path / "rep"
    proc = _run(plugin_path, "scripts/compare.py", "--simulator", "demo", "--scenario", "small-angle-5deg",
                "--scenario", "fig14-clamped-30deg", "--duration", "0.2", "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    results = json.loads((out / "summary.json").read_text())["results"]
    assert [(r["simulator"], r["verdict"]) for r in results] == [("demo", "agree")] * 2
    # a broken plugin, and one that takes a built-in name, are skipped with a warning naming them
    assert "'broken'" in proc.stderr and "not a unicycle_xval.core.plant.Plant subclass" in proc.stderr
    assert "'mujoco'" in proc.stderr and "the name is taken" in proc.stderr


def test_a_plugin_without_a_tolerance_is_told_which_it_needs(plugin_path, tmp_path):
    proc = _run(plugin_path, "scripts/compare.py", "--simulator", "untolerated", "--out", str(tmp_path / "r"))
    assert proc.returncode == 2
    line = proc.stderr.strip().splitlines()[-1]
    assert "no tolerance for simulator 'untolerated'" in line and "[simulator.untolerated]" in line
    assert "max_abs_phi_err_deg" in line and "--tolerances" in line


def test_a_plugin_is_in_the_conformance_matrix_and_in_sweeps(plugin_path, demo_only, tmp_path):
    # the installed conformance matrix (the pytest plugin), on the plugin's simulator: one test per scenario
    proc = _run(demo_only, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--pyargs", "unicycle_xval.integrations.conformance",
                "--xval-simulator", "demo", "--xval-duration", "1", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"{len(SCENARIOS)} passed" in proc.stdout  # one per scenario
    proc = _run(plugin_path, "scripts/sweep.py", "--simulator", "demo", "--executor", "serial", "--phi0-deg=5:10:2",
                "--axis", "Kp=800:900:2", "--duration", "0.1", "--out", str(tmp_path / "sweep"))
    assert proc.returncode == 0, proc.stderr
    header = (tmp_path / "sweep" / "sweep.csv").read_text().splitlines()[0]
    assert "demo.max_abs_phi_err_deg" in header


def test_plugins_load_on_first_use_and_may_import_the_registry(plugin_path):
    """Importing the registry loads no plugin; its first use does, so a plugin importing
    ``unicycle_xval.core.simulators`` finds it whole; a plugin that cannot be loaded says why in one line when
    asked for, and a default run leaves it out like an engine that is not installed."""
    code = textwrap.dedent("""
        import sys, warnings
        warnings.simplefilter("ignore")
        import unicycle_xval.core.simulators as reg
        assert "xval_demo_plugin" not in sys.modules, "a plugin was imported with the registry"
        print("reuses" in reg.SIMULATORS, "xval_demo_plugin" in sys.modules)
        try:
            reg.get_simulator("broken").load()
        except reg.SimulatorUnavailable as exc:
            print("unavailable:", exc)
        print(reg.available("reuses"))
    """)
    proc = _run(plugin_path, "-c", code)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "True True"
    assert lines[1].startswith("unavailable: simulator plugin 'broken' (xval_demo_plugin:Broken) cannot be loaded: "
                               "TypeError:") and "not a unicycle_xval.core.plant.Plant subclass" in lines[1]
    assert lines[2] == "None" and len(lines) == 3


def test_the_plugin_row_comes_from_the_class(plugin_path):
    code = textwrap.dedent("""
        from unicycle_xval.core.simulators import SIMULATORS
        s = SIMULATORS["demo"]
        print(s.target, sorted(s.tags), s.description, s.tolerance["reason"])
    """)
    proc = _run(plugin_path, "-W", "ignore", "-c", code)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() [:4] == ["xval_demo_plugin:Demo", "['analytic',", "'consistent',", "'plugin']"]
    assert "The lagrange model, shipped as a plugin." in proc.stdout
