#!/usr/bin/env bash
# The oldest releases pyproject.toml allows (constraints/oldest.txt), installed into a fresh virtual environment
# in a temporary folder, and the test suite run on them (not in CI's time budget: a download and a suite run).
#   bash scripts/check_oldest.sh            # prints the versions installed, then pytest's summary; exit = pytest's
# The optional clients are not installed, so their tests skip: CI is unset here on purpose (under CI a declared
# test dependency that is missing fails).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
python -m venv "$work/venv"
. "$work/venv/bin/activate"
python -m pip install -q --upgrade pip
python -m pip install -q -c "$root/constraints/oldest.txt" -e "$root" pytest hypothesis pytest-xdist sympy
python -m pip list 2>/dev/null | grep -iE '^(numpy|scipy|mujoco|pybullet|pymunk|matplotlib|drake|pytest) ' || true
cd "$root"
env -u CI python -m pytest -q -p no:cacheprovider
