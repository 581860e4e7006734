#!/usr/bin/env python3
"""`unicycle-xval model-card` as a script; see `--help` and the README."""

import sys

if __name__ == "__main__":  # only then: a worker process re-imports this file as its main module
    try:
        from unicycle_xval.cli.model_card import main
    except ModuleNotFoundError as exc:  # run from a clone without installing
        sys.exit(f"model_card.py: error: {exc}; install the project first: python -m pip install -e .")
    sys.exit(main())
