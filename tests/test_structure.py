"""The codebase's structure: the layers of the package (a sub-package imports only those below it), no import
cycles, no module over 500 lines, every module importable on its own, and no simulator list kept anywhere but the
registry."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import unicycle_xval

PACKAGE = Path(unicycle_xval.__file__).resolve().parent


def _modules() -> dict[str, Path]:
    found = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = path
    return found


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(module: str, path: Path, known: set[str]) -> set[str]:
    """The package modules ``module`` imports anywhere in its file (function-level imports too, so a cycle cannot
    hide behind a local import), except under ``if TYPE_CHECKING:``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.add(target)
            out.update(f"{target}.{a.name}" for a in node.names)  # "from . import planar" imports a module
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    edges = set()
    for name in out:
        # the longest known module that the imported name is, or lies in
        while name and name not in known:
            name = name.rpartition(".")[0]
        if name and name != module and not module.startswith(name + "."):  # a package's parent is not a cycle
            edges.add(name)
    return edges


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    return {m: _imports(m, p, set(mods)) for m, p in mods.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


#: The sub-packages from the bottom layer up: a module may import its own layer and those before it, never one
#: after it (the package root holds the version and re-exports ``core``'s model files).
LAYERS = ("core", "engines", "judge", "analysis", "report", "studies", "integrations", "cli")
MAX_LINES = 500


def _layer(module: str) -> int | None:
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else None


def _layer_violations(graph: dict[str, set[str]]) -> list[str]:
    out = []
    for module, targets in sorted(graph.items()):
        here = _layer(module)
        for target in sorted(targets):
            there = _layer(target)
            if module == "unicycle_xval" and there not in (None, 0):
                out.append(f"{module} -> {target} (the package root may import only core)")
            elif here is not None and there is not None and there > here:
                out.append(f"{module} ({LAYERS[here]}) -> {target} ({LAYERS[there]})")
    return out


def test_every_module_lives_in_a_layer():
    loose = [m for m in _modules() if m not in ("unicycle_xval", "unicycle_xval.__main__", "unicycle_xval.models")
             and _layer(m) is None]
    assert loose == [], f"modules outside the layers {LAYERS}: {loose}"


def test_a_layer_imports_only_the_layers_below_it():
    assert _layer_violations(_graph()) == []


def test_the_layer_check_finds_an_upward_import():
    graph = {"unicycle_xval.core.loop": {"unicycle_xval.judge.metrics"}, "unicycle_xval.judge.pairs": {
        "unicycle_xval.core.loop"}, "unicycle_xval": {"unicycle_xval.cli"}}
    assert _layer_violations(graph) == [
        "unicycle_xval -> unicycle_xval.cli (the package root may import only core)",
        "unicycle_xval.core.loop (core) -> unicycle_xval.judge.metrics (judge)"]
    assert "unicycle_xval.core.loop" in _graph()["unicycle_xval.judge.pairs"]  # the real graph has the edges


@pytest.mark.parametrize("layer", LAYERS)
def test_each_layer_says_what_it_holds_and_what_it_may_import(layer):
    doc = ast.get_docstring(ast.parse((PACKAGE / layer / "__init__.py").read_text(encoding="utf-8"))) or ""
    assert len(doc) > 80, f"unicycle_xval.{layer} has no docstring saying what it holds"
    if layer not in ("core", "cli"):
        assert "import" in doc, f"unicycle_xval.{layer}'s docstring does not say what it may import"


def test_no_module_is_over_500_lines():
    long = {str(p.relative_to(PACKAGE)): n for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert long == {}


def test_every_sub_package_is_installed():
    """pyproject.toml lists the packages setuptools installs: a sub-package missing there is missing from a wheel
    (and from a non-editable install) while every test of the source tree passes."""
    import tomllib

    listed = set(tomllib.loads((PACKAGE.parent.parent / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(PACKAGE.parent).parts) for p in PACKAGE.rglob("__init__.py")}
    assert found <= listed, sorted(found - listed)


def test_the_package_has_no_import_cycle():
    cycle = _cycle(_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_cycle_check_finds_a_cycle():
    """The checker itself: a graph with a cycle is caught, one without is not."""
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    graph = _graph()
    assert "unicycle_xval.judge.metrics" in graph["unicycle_xval.judge.pairs"]  # the edges are really read
    assert "unicycle_xval.report.build" in graph["unicycle_xval.report.outputs"]


@pytest.mark.parametrize("module", ["unicycle_xval.report.build", "unicycle_xval.report.outputs", "unicycle_xval.judge.diagnose",
                                    "unicycle_xval.judge.compare", "unicycle_xval.cli.sweep"])
def test_a_module_imports_first_in_a_fresh_interpreter(module):
    """The modules that once stood in a cycle import on their own, first thing."""
    proc = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_no_module_keeps_its_own_list_of_simulators():
    """Convergence, bench, outputs and the CLI read the registry: no other file spells out the engine names."""
    names = ("\"mujoco-contact\"", "\"pybullet-cylinder\"")
    root = PACKAGE.parent.parent
    offenders = []
    for path in [*PACKAGE.rglob("*.py"), root / "scripts" / "bench.py"]:
        if path.name == "simulators.py" or not path.is_file():
            continue
        text = path.read_text(encoding="utf-8")
        if all(n in text for n in names):
            offenders.append(str(path))
    assert offenders == []
