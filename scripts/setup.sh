#!/usr/bin/env bash
# Create .venv (Python 3.11+), install the project with its dev tools and the Dask engine, and build the dashboard. Safe to re-run.
set -euo pipefail
cd "$(dirname "$0")/.."
python_bin="${PYTHON:-python3}"
"$python_bin" - <<'PY'
import sys
if sys.version_info < (3, 11):
    sys.exit(f"Worksite Planner needs Python 3.11 or newer; {sys.executable} is {sys.version.split()[0]}")
PY
if [ ! -x .venv/bin/python ]; then
  "$python_bin" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -e ".[dev,dask]"
# The dashboard: its npm packages (from package-lock.json) and its build, when missing or stale.
bash scripts/build_frontend.sh
