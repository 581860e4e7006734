"""The ``unicycle-xval`` command: one subcommand per job, each also runnable as ``scripts/<job>.py``.

``unicycle-xval compare ...`` runs :mod:`unicycle_xval.cli.compare` (the cross-validation and its report),
``sweep`` :mod:`~unicycle_xval.cli.sweep`, ``convergence`` :mod:`~unicycle_xval.cli.convergence`, ``model-card``
:mod:`~unicycle_xval.cli.model_card`, ``linearise`` :mod:`~unicycle_xval.cli.linearise`, ``paper-figures``
:mod:`~unicycle_xval.cli.paperfigs`, ``fuzz``
:mod:`~unicycle_xval.cli.fuzz`, ``work-precision`` :mod:`~unicycle_xval.cli.workprecision`, ``identify``
:mod:`~unicycle_xval.cli.identify`.
"""

from __future__ import annotations

import importlib
import sys
from typing import Sequence

#: subcommand -> (module, one line of help)
COMMANDS: dict[str, tuple[str, str]] = {
    "compare": (".compare", "run scenarios x simulators against a reference and write the report"),
    "sweep": (".sweep", "sweep the initial pitch, gains and plant parameters"),
    "convergence": (".convergence", "refine each engine's step and measure its order of convergence"),
    "work-precision": (".workprecision", "each engine's error against its cost over its own resolution"),
    "model-card": (".model_card", "what a model file holds, read back from the engine (no simulation)"),
    "ablation": (".ablation", "what each engine's hidden defaults cost, each restored alone on every scenario"),
    "linearise": (".linearise", "linearise every simulator at the equilibria: poles, margins, stability regions"),
    "paper-figures": (".paperfigs", "the paper's figures redrawn and its claims checked, into docs/paper"),
    "fuzz": (".fuzz", "fuzz the whole pipeline on drawn unicycles, controllers and scenarios (Hypothesis)"),
    "identify": (".identify", "fit the unicycle's parameters to a log with every simulator: do the engines agree?"),
    "measure": (".measure", "measure every simulator on Table 1 and render the README tables (developers)"),
}


def _usage() -> str:
    width = max(map(len, COMMANDS))
    lines = ["usage: unicycle-xval COMMAND [options]   (unicycle-xval COMMAND --help for each)", "", "commands:"]
    lines += [f"  {name:{width}s}  {help_}" for name, (_, help_) in COMMANDS.items()]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"unicycle-xval: error: unknown command {name!r} (expected one of: {', '.join(COMMANDS)})",
              file=sys.stderr)
        return 2
    module = importlib.import_module(COMMANDS[name][0], package=__name__)
    return module.main(rest, prog=f"unicycle-xval {name}")
