"""What every simulator reaches on Table 1: the one source of the measured figures in the README files and of the
accuracy guard in the tests.

``unicycle-xval measure`` runs the default comparison and writes ``measured.toml`` (beside this module,
``src/unicycle_xval/report/measured.toml``): per simulator and scenario the largest pitch and position errors
against ``lagrange`` and the engine's own diagnostics, with the package versions they were measured with.
:func:`render` turns it into the Markdown tables between ``<!-- measured: NAME -->`` and ``<!-- /measured -->``
markers in the repository's documents (:func:`documents`: README.md, models/README.md and docs/*.md;
``unicycle-xval measure --tables`` rewrites them); tests/test_docs.py checks that the tables in the files are the
rendering of the file (:func:`stale`), so the documents cannot drift from it. tests/test_conformance.py holds each
engine to 1.5 x its measured error: a step twice as coarse doubles a first-order engine's error and fails it.
"""

from __future__ import annotations

import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Mapping

from ..core import atomic
from ..judge.results import Comparison

#: The figures kept per (simulator, scenario): metric keys of summary.json.
FIGURES = ("max_abs_phi_err_deg", "max_abs_x_err_m", "max_abs_slip_m", "max_abs_penetration_m",
           "max_abs_constraint_residual_m", "max_abs_hinge_gap_m", "max_step_phi_err_rad", "max_hub_creep_rad")


def path() -> Path:
    return Path(str(resources.files(__package__).joinpath("measured.toml")))


def load(file: Path | None = None) -> dict[str, Any]:
    return tomllib.loads((file or path()).read_text(encoding="utf-8"))


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v))
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


def to_toml(comparison: Comparison, versions: Mapping[str, str]) -> str:
    """The measured file for one default comparison (against lagrange, Table 1)."""
    lines = ["# What every simulator reaches on Table 1 against `lagrange` over each 5 s scenario, written by",
             "# `unicycle-xval measure` (do not edit by hand: the README tables are rendered from this file and",
             "# tests/test_conformance.py holds each engine to 1.5 x these errors).", "", "[versions]"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in versions.items()]
    for r in comparison.results:
        lines += ["", f'[results."{r.simulator}"."{r.scenario}"]', f"verdict = {_toml_value(r.verdict)}"]
        lines += [f"{k} = {_toml_value(r.metrics[k])}" for k in FIGURES if r.metrics.get(k) is not None]
    return "\n".join(lines) + "\n"


# --- rendering ---------------------------------------------------------------------------------------------------
def _g(v: float | None, scale: float = 1.0, unit: str = "") -> str:
    if v is None:
        return "—"
    if v == 0.0:
        return f"0{unit}"
    x = v * scale
    if abs(x) >= 100:
        return f"{x:.0f}{unit}"
    return (f"{x:.2g}" if abs(x) >= 1e-3 else f"{x:.1e}") + unit


def agreement(data: Mapping[str, Any]) -> str:
    """Scenarios x engines: the largest pitch and position errors (and the verdict where it is not agree)."""
    res = data["results"]
    sims = [s for s in res if s not in ("paper", "lagrange")]
    scenarios = list(next(iter(res.values())))
    rows = ["| scenario | " + " | ".join(f"`{s}`" for s in sims) + " |", "|---|" + "---|" * len(sims)]
    for sc in scenarios:
        cells = []
        for s in sims:
            m = res[s][sc]
            cell = f"{_g(m['max_abs_phi_err_deg'], unit='°')} / {_g(m['max_abs_x_err_m'], 1e3, ' mm')}"
            if m["verdict"] != "agree":
                cell += f" ({m['verdict']})"
            cells.append(cell)
        rows.append(f"| `{sc}` | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def headline(data: Mapping[str, Any]) -> str:
    """The published model against the consistent one, per scenario."""
    rows = ["| scenario | max \\|Δphi\\| [deg] | max \\|Δx\\| [mm] | verdict |", "|---|---|---|---|"]
    for sc, m in data["results"]["paper"].items():
        rows.append(f"| `{sc}` | {_g(m['max_abs_phi_err_deg'])} | {_g(m['max_abs_x_err_m'], 1e3)} | "
                    f"{m['verdict']} |")
    return "\n".join(rows)


#: The column of each figure in an engine's table: (header, scale).
_COLUMNS = {"max_abs_phi_err_deg": ("max \\|Δphi\\| [deg]", 1.0), "max_abs_x_err_m": ("max \\|Δx\\| [mm]", 1e3),
            "max_abs_slip_m": ("slip [m]", 1.0), "max_abs_penetration_m": ("penetration [m]", 1.0),
            "max_abs_constraint_residual_m": ("constraint residual [m]", 1.0),
            "max_abs_hinge_gap_m": ("hinge gap [m]", 1.0), "max_step_phi_err_rad": ("one interval [rad]", 1.0),
            "max_hub_creep_rad": ("hub creep [rad]", 1.0)}


def engine(data: Mapping[str, Any], name: str) -> str:
    """One simulator's table: every figure measured for it, per scenario."""
    res = data["results"][name]
    keys = [k for k in _COLUMNS if any(k in m for m in res.values())]
    rows = ["| scenario | " + " | ".join(_COLUMNS[k][0] for k in keys) + " |", "|---|" + "---|" * len(keys)]
    for sc, m in res.items():
        rows.append(f"| `{sc}` | " + " | ".join(_g(m.get(k), _COLUMNS[k][1]) for k in keys) + " |")
    return "\n".join(rows)


def versions(data: Mapping[str, Any]) -> str:
    v = data["versions"]
    return ", ".join(f"{k} {v[k]}" for k in v if k != "unicycle-xval")


#: The tables a document can hold; any simulator's name is its own table (:func:`engine`).
TABLES: dict[str, Callable[[Mapping[str, Any]], str]] = {"agreement": agreement, "headline": headline,
                                                         "versions": versions}


_BLOCK = re.compile(r"(<!-- measured: ([\w-]+) -->\n)(.*?)(<!-- /measured -->)", re.S)


def render(text: str, data: Mapping[str, Any]) -> str:
    """``text`` with every measured block replaced by its rendering of ``data``."""
    def repl(m: re.Match) -> str:
        name = m.group(2)
        if name in TABLES:
            table = TABLES[name](data)
        elif name in data["results"]:
            table = engine(data, name)
        else:
            raise KeyError(f"unknown measured table {name!r} (expected one of: {', '.join(TABLES)} or a "
                           "simulator's name)")
        return m.group(1) + table + "\n" + m.group(4)
    return _BLOCK.sub(repl, text)


def blocks(text: str) -> list[str]:
    """The names of the measured blocks in ``text``."""
    return [m.group(2) for m in _BLOCK.finditer(text)]


def documents(root: Path) -> list[Path]:
    """The documents of the repository at ``root`` that hold measured blocks: README.md, models/README.md and
    docs/*.md, in that order."""
    candidates = [root / "README.md", root / "models" / "README.md", *sorted((root / "docs").glob("*.md"))]
    return [f for f in candidates if f.is_file() and blocks(f.read_text(encoding="utf-8"))]


def stale(files: list[Path], data: Mapping[str, Any]) -> list[Path]:
    """The ``files`` whose measured blocks are not the rendering of ``data`` (what :func:`rewrite` would change)."""
    return [f for f in files if render(text := f.read_text(encoding="utf-8"), data) != text]


def rewrite(files: list[Path], data: Mapping[str, Any]) -> list[Path]:
    """Re-render the measured blocks of ``files`` in place; the files that changed."""
    changed = []
    for f in files:
        old = f.read_text(encoding="utf-8")
        new = render(old, data)
        if new != old:
            atomic.write_text(f, new)
            changed.append(f)
    return changed
