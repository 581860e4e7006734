#!/usr/bin/env python3
"""Sweep initial angle, gains and plant parameters for chosen simulators; see ``--help`` and the README."""

import sys

try:
    from unicycle_xval.cli_sweep import main
except ModuleNotFoundError as exc:  # run from a clone without installing
    sys.exit(f"sweep.py: error: {exc}; install the project first: python -m pip install -e .")

if __name__ == "__main__":
    sys.exit(main())
