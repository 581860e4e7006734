"""docs/clients.md's examples run as written: every ``<!-- example: NAME -->`` Python block, as a script (the
Gymnasium and dm_control ones) or, for ``pytest-*``, as a user's test module run by the ``# run: pytest ...``
command it states."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

from unicycle_xval import model_file
from unicycle_xval.integrations.pytest_plugin import require

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "clients.md"
PLUGIN = "unicycle_xval.integrations.pytest_plugin"
_BLOCK = re.compile(r"<!-- example: ([\w.-]+) -->\s*```python\n(.*?)```\s*<!-- /example -->", re.DOTALL)


def examples() -> dict[str, str]:
    """Name -> code of every marked example block in docs/clients.md, in order."""
    return {m.group(1): m.group(2) for m in _BLOCK.finditer(DOC.read_text(encoding="utf-8"))}


#: what each example needs, and what its output must show
NEEDS = {"gym": ("gymnasium", "gymnasium.envs.mujoco"), "dm": ("dm_control.composer",), "pytest": ()}
SHOWS = {
    "gym-pd-baseline": r"upright again: phi = .* deg at t = 5\.000 s.*\n"
                       r"max \|dphi\| against the suite's mujoco simulator: 0 deg",
    "gym-render": r"^6 \(480, 480, 3\)$",
    "dm-balance": r"\['unicycle/axle_x', 'unicycle/pitch', 'unicycle/pitch_rate', 'unicycle/wheel_angle', "
                  r"'unicycle/wheel_rate'\]\nphi = -?0\.0\d\d deg, x = 2\.9\d\d m, return 49\d\d of 5000",
}


def test_every_marked_block_is_found():
    text = DOC.read_text(encoding="utf-8")
    opened, closed = re.findall(r"^<!-- example: ", text, re.MULTILINE), re.findall(r"^<!-- /example -->", text, re.MULTILINE)
    assert len(examples()) == len(opened) == len(closed) >= 4
    assert {name.split("-")[0] for name in examples()} <= set(NEEDS)


def _headless() -> dict[str, str]:
    """The environment without MUJOCO_GL (the example sets none: the package finds an offscreen context itself);
    a machine with no offscreen context at all fails under CI and skips elsewhere."""
    from conftest import require_that

    from unicycle_xval.report import animate

    require_that(animate.available() is None, what=f"an offscreen OpenGL context ({animate.available()})")
    return {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}


def _pytest_command(code: str) -> list[str]:
    """The ``# ...; run: pytest ARGS`` line of a pytest example, as arguments to ``python -m pytest``."""
    match = re.search(r"^#.*\brun: pytest (.+)$", code, re.MULTILINE)
    assert match, "a pytest example states how to run it: '# ...; run: pytest ARGS'"
    installed = any(ep.value == PLUGIN for ep in metadata.entry_points(group="pytest11"))
    return ["-p", "no:cacheprovider", *([] if installed else ["-p", PLUGIN]), *shlex.split(match.group(1))]


@pytest.mark.parametrize("name", list(examples()))
def test_the_example_runs(name, tmp_path):
    code = examples()[name]
    kind = name.split("-")[0]
    for module in NEEDS[kind]:
        require(module)
    env = _headless() if name == "gym-render" else dict(os.environ)
    env.pop("PYTEST_ADDOPTS", None)
    if kind == "pytest":
        args = _pytest_command(code)
        (tmp_path / next(a for a in args if a.endswith(".py"))).write_text(code)  # the module it names
        (tmp_path / "my_unicycle.xml").write_text(model_file("unicycle.xml").read_text(encoding="utf-8"))
        out = subprocess.run([sys.executable, "-m", "pytest", *args, "-v"], capture_output=True, text=True,
                             cwd=tmp_path, env=env, timeout=600, check=False)
        assert out.returncode == 0, out.stdout + out.stderr
        assert re.search(r"\d+ passed", out.stdout) and " failed" not in out.stdout, out.stdout
        return
    (tmp_path / f"{name}.py").write_text(code)
    out = subprocess.run([sys.executable, f"{name}.py"], capture_output=True, text=True, cwd=tmp_path, env=env,
                         timeout=600, check=False)
    assert out.returncode == 0, out.stdout + out.stderr
    if name in SHOWS:
        assert re.search(SHOWS[name], out.stdout.strip(), re.MULTILINE), out.stdout
    if name == "gym-render":
        assert (tmp_path / "unicycle.png").stat().st_size > 1000
