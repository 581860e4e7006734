"""The pytest plugin (:mod:`unicycle_xval.integrations.pytest_plugin`) and the conformance module a user's project runs on its
own model: ``pytest --pyargs unicycle_xval.integrations.conformance --xval-mjcf my.xml``, in a subprocess, as a user would."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from importlib import metadata
from pathlib import Path

import pytest

from unicycle_xval import model_file

PLUGIN = "unicycle_xval.integrations.pytest_plugin"
#: short runs: one free-wheel scenario (the wheel's mass matters) and one on the clamped rig (it does not)
QUICK = ["--xval-duration", "1", "--xval-scenario", "fig8-closed-loop", "--xval-scenario", "fig14-clamped-30deg"]


def _entry_point() -> metadata.EntryPoint | None:
    return next((ep for ep in metadata.entry_points(group="pytest11") if ep.value == PLUGIN), None)


def run_pytest(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """``python -m pytest ARGS`` in ``cwd`` (no ini file there: a user's project). The plugin comes from its
    ``pytest11`` entry point once installed; before that from ``-p`` (both at once: pluggy refuses to register the
    module twice)."""
    load = [] if _entry_point() is not None else ["-p", PLUGIN]
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", *load, *args],
                          capture_output=True, text=True, cwd=cwd, timeout=600, check=False,
                          env={k: v for k, v in os.environ.items() if k != "PYTEST_ADDOPTS"})


def _copy(tmp_path: Path, name: str, edit=None) -> Path:
    text = model_file("unicycle.xml").read_text(encoding="utf-8")
    if edit is not None:
        edited = edit(text)
        assert edited != text
        text = edited
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_an_intact_copy_of_the_model_passes(tmp_path):
    mjcf = _copy(tmp_path, "my_unicycle.xml")
    out = run_pytest("--pyargs", "unicycle_xval.integrations.conformance", "--xval-mjcf", str(mjcf), *QUICK, "-v", cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    for sim in ("mujoco", "mujoco-contact"):
        for sc in ("fig8-closed-loop", "fig14-clamped-30deg"):
            assert re.search(rf"test_agrees\[{sim}-{sc}\] PASSED", out.stdout), out.stdout
    assert "4 passed" in out.stdout
    assert f"unicycle-xval conformance: reference lagrange; simulators mujoco, mujoco-contact; 2 scenarios of 1 s; " \
           f"--mjcf {mjcf}" in out.stdout


def test_a_heavier_wheel_fails_and_names_the_term(tmp_path):
    """The wheel's mass 7 -> 7.35 kg (5 %) in the user's file: the free-wheel pairs fail with the term
    M[theta,theta] named; on the clamped rig the wheel does not move, so those pairs still pass."""
    wheel = '<inertial pos="0 0 0" mass="7" '
    mjcf = _copy(tmp_path, "heavy_wheel.xml", lambda t: t.replace(wheel, wheel.replace('"7"', '"7.35"')))
    out = run_pytest("--pyargs", "unicycle_xval.integrations.conformance", "--xval-mjcf", str(mjcf), *QUICK, "-v", cwd=tmp_path)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "2 failed, 2 passed" in out.stdout
    for sim in ("mujoco", "mujoco-contact"):
        assert re.search(rf"test_agrees\[{sim}-fig8-closed-loop\] FAILED", out.stdout), out.stdout
        message = re.search(rf"^{sim} on fig8-closed-loop against lagrange: flagged, expected agree; .*$", out.stdout,
                            re.MULTILINE)
        assert message, out.stdout
        assert "causes: model; terms: M[theta,theta]; diagnosis: " in message.group(0)
        assert "M[theta,theta] (mass matrix) differs by up to 0.0144 kg m^2" in message.group(0)  # 0.35 rw^2
    assert re.search(r"test_agrees\[mujoco-fig14-clamped-30deg\] PASSED", out.stdout)


def test_bad_options_are_usage_errors_naming_the_option(tmp_path):
    out = run_pytest("--pyargs", "unicycle_xval.integrations.conformance", "--xval-simulator", "nope", cwd=tmp_path)
    assert out.returncode == 4, out.stdout + out.stderr
    assert "--xval-simulator: unknown simulator 'nope' (expected one of: paper, lagrange, " in out.stderr
    missing = tmp_path / "none.xml"
    out = run_pytest("--pyargs", "unicycle_xval.integrations.conformance", "--xval-mjcf", str(missing), cwd=tmp_path)
    assert out.returncode == 4 and f"--xval-mjcf {missing}: model file not found" in out.stderr, out.stderr


def test_the_fixtures_write_ones_own_checks(tmp_path):
    """A user's test module: ``xval_scenario`` parametrizes over the selected scenarios, ``xval_compare`` gives
    the session's comparisons (each scenario compared once), ``xval_config`` what was selected."""
    (tmp_path / "test_mine.py").write_text(textwrap.dedent("""
        import pytest

        @pytest.mark.conformance
        def test_pitch_error_is_tiny(xval_compare, xval_scenario):
            r = xval_compare.result("mujoco", xval_scenario)
            assert r.verdict == "agree" and r.metrics["max_abs_phi_err_deg"] < 1e-3

        def test_once_per_scenario(xval_compare, xval_config):
            assert xval_config.simulators == ("lagrange", "mujoco")
            first = xval_compare("fig13-clamped-15deg")
            assert xval_compare("fig13-clamped-15deg") is first
    """))
    out = run_pytest("--xval-simulator", "lagrange", "--xval-simulator", "mujoco", "--xval-duration", "0.5",
                     "--xval-scenario", "fig13-clamped-15deg", "--xval-scenario", "small-angle-5deg",
                     "--strict-markers", "-v", "test_mine.py", cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "test_pitch_error_is_tiny[fig13-clamped-15deg] PASSED" in out.stdout
    assert "test_pitch_error_is_tiny[small-angle-5deg] PASSED" in out.stdout
    assert "3 passed" in out.stdout


def test_the_entry_point_names_the_plugin():
    """``[project.entry-points.pytest11] unicycle_xval = "unicycle_xval.integrations.pytest_plugin"`` in pyproject.toml; under
    CI (a fresh ``pip install -e .``) it must be installed."""
    ep = _entry_point()
    if ep is None:
        if os.environ.get("CI"):
            pytest.fail("the pytest11 entry point of unicycle_xval.integrations.pytest_plugin is not installed (under CI)")
        pytest.skip("the pytest11 entry point is not installed yet (pyproject.toml, then pip install -e .)")
    assert ep.name == "unicycle_xval" and ep.load().__name__ == PLUGIN
