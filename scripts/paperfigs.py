#!/usr/bin/env python3
"""The paper's Figs. 7, 8, 10, 13 and 14 redrawn from a run, and its claims checked, into docs/paper/; see `--help`."""

import sys

if __name__ == "__main__":  # only then: a worker process re-imports this file as its main module
    try:
        from unicycle_xval.cli.paperfigs import main
    except ModuleNotFoundError as exc:  # run from a clone without installing
        sys.exit(f"paperfigs.py: error: {exc}; install the project first: python -m pip install -e .")
    sys.exit(main())
