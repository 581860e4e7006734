"""``unicycle-xval model-card FILE`` (``scripts/model_card.py``): what a model file holds, read back from the engine,
next to the reference's parameters; no simulation."""

from __future__ import annotations

import json
import sys
from typing import Sequence

from ..core.formats import FORMATS, format_of
from ..core.params import ParameterError, load_params
from ..judge.config import model_cards
from .common import BadInput, Parser

DESCRIPTION = """Read a model file (any format of unicycle_xval.core.formats: MJCF, URDF) as the engine compiles it
and print its model card: the planar parameters it holds next to the reference's (--params, Table 1 by default),
every difference, what the analytic model cannot represent, and what the suite imposes when it simulates the file.
Nothing is simulated."""


def main(argv: Sequence[str] | None = None, prog: str = "model_card.py") -> int:
    p = Parser(prog=prog, description=DESCRIPTION)
    kinds = " or ".join(f"{f.name} ({', '.join(f.suffixes)})" for f in FORMATS.values())
    p.add_argument("file", metavar="FILE", help=f"a model file: {kinds}")
    p.add_argument("--format", choices=tuple(FORMATS), help="the file's format (default: from its suffix)")
    p.add_argument("--params", metavar="FILE.toml", help="the reference's parameters (default: Table 1)")
    p.add_argument("--json", action="store_true", help="print the card as JSON (as in summary.json)")
    try:
        args = p.parse_args(argv)
        fmt = args.format or getattr(format_of(args.file), "flag", None)
        if fmt is None:
            raise BadInput(f"{args.file}: cannot tell the format from the suffix; give --format "
                           f"{' or '.join(FORMATS)}")
        params = load_params(args.params)
        (card,) = model_cards({fmt: args.file}, params).values()
    except (BadInput, ParameterError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(card.to_json(), indent=2) if args.json else card.text(), end="" if not args.json else "\n")
    return 0
