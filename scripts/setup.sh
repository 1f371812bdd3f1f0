#!/usr/bin/env bash
# Create .venv (Python 3.11+), install every Python package from requirements.lock (pinned, with hashes;
# dev tools and the Dask engine included), then the project itself, build the dashboard and compile the
# shared solver structures.
# Safe to re-run: when the lock and pyproject.toml are unchanged since the last install, nothing is reinstalled.
# To upgrade the pins: bash scripts/upgrade_lock.sh.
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
stamp=.venv/.worksite-installed
wanted="$(cat requirements.lock pyproject.toml | sha256sum | cut -d' ' -f1)"
if [ "$(cat "$stamp" 2>/dev/null)" != "$wanted" ] || ! .venv/bin/python -c "import backend, worksite_engine" 2>/dev/null; then
  echo "setup: installing the Python packages from requirements.lock" >&2
  .venv/bin/python -m pip install -qq --require-hashes --only-binary=:all: -r requirements.lock
  # The project itself: its dependencies are all in the lock, its build backend too (no isolated download).
  .venv/bin/python -m pip install -qq --no-deps --no-build-isolation -e .
  .venv/bin/python -m pip check >&2
  echo "$wanted" > "$stamp"
fi
# The dashboard: its npm packages (from package-lock.json) and its build, when missing or stale.
bash scripts/build_frontend.sh
# The shared NLP structures (the report's scenes, a site face per machine model), compiled into the solver
# cache once per machine so that a first solve loads them (about 4 min of gcc the first time; a re-run only
# finds them). WORKSITE_SOLVER_CACHE=off skips it.
if [ "${WORKSITE_SOLVER_CACHE:-use}" != "off" ]; then
  .venv/bin/worksite compile-solvers --jobs 2 >&2
fi
