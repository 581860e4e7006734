"""A real install: ``pip install .`` (not editable) into a fresh virtual environment, run from another folder,
finds its models and runs the console script and the scripts' code."""

from __future__ import annotations

import json
import shutil
import site
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> Path:
    """A venv that sees this interpreter's packages (numpy, the engines: nothing is downloaded for them) with
    unicycle-xval installed into it from a copy of the source tree, so the venv's own copy is the one imported.

    The packages are this interpreter's own site-packages, named in a ``.pth`` file of the new venv (after its
    own): ``--system-site-packages`` would give the base interpreter's, which inside a virtual environment (the
    README's recommendation) are not the ones installed."""
    tmp = tmp_path_factory.mktemp("install")
    src = tmp / "src"
    src.mkdir()
    for item in ("pyproject.toml", "README.md", "src", "models"):
        if (ROOT / item).is_dir():
            shutil.copytree(ROOT / item, src / item, ignore=shutil.ignore_patterns("*.egg-info", "__pycache__"))
        else:
            shutil.copy(ROOT / item, src / item)
    env = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(env)], check=True, timeout=300)
    (site_dir,) = (env / "lib").glob("python*/site-packages")
    (site_dir / "unicycle-xval-test-outer.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    proc = subprocess.run([str(env / "bin" / "python"), "-m", "pip", "install", "-q", "--no-deps", str(src)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    shutil.rmtree(src)  # nothing may depend on the source tree any more
    return env


def test_the_installed_package_ships_its_models(venv, tmp_path):
    code = ("import unicycle_xval, sys; from unicycle_xval import model_file; "
            "print(unicycle_xval.__file__); [print(model_file(n)) for n in unicycle_xval.MODEL_FILES]")
    proc = subprocess.run([str(venv / "bin" / "python"), "-c", code], capture_output=True, text=True, cwd=tmp_path,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.split()
    assert all(line.startswith(str(venv)) for line in lines), lines  # the installed copy, not the source tree
    assert [Path(p).name for p in lines[1:]] == ["unicycle.xml", "scene.xml", "unicycle.urdf"]


def test_the_console_script_runs_every_engine_from_another_folder(venv, tmp_path):
    proc = subprocess.run([str(venv / "bin" / "unicycle-xval"), "compare", "--simulator", "mujoco", "--simulator",
                           "mujoco-contact", "--simulator", "pybullet", "--simulator", "pymunk", "--scenario",
                           "small-angle-5deg", "--duration", "0.1", "--out", "rep", "--quiet"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert {r["verdict"] for r in summary["results"]} == {"agree"}
    help_ = subprocess.run([str(venv / "bin" / "unicycle-xval"), "--help"], capture_output=True, text=True,
                           timeout=120)
    assert help_.returncode == 0 and "compare" in help_.stdout and "sweep" in help_.stdout
