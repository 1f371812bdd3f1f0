#!/usr/bin/env bash
# Refresh requirements.lock to the newest releases pyproject.toml allows (with hashes), reinstall from it
# and run every test. Commit the new lock only if the tests pass. Arguments go to pip-compile
# (e.g. --upgrade-package mypy to move one package only; with none, everything is upgraded).
set -euo pipefail
cd "$(dirname "$0")/.."
python_bin="${PYTHON:-python3}"
if [ ! -x .venv-lock/bin/pip-compile ]; then
  "$python_bin" -m venv .venv-lock
  .venv-lock/bin/python -m pip install --quiet "pip-tools==7.7.0"
fi
args=("$@")
[ ${#args[@]} -eq 0 ] && args=(--upgrade)
# --allow-unsafe pins pip and setuptools too (requirements-build.in), which scripts/setup.sh installs with.
.venv-lock/bin/pip-compile --quiet --generate-hashes --allow-unsafe --strip-extras \
  --no-emit-index-url --no-emit-find-links --extra dev --extra dask \
  -o requirements.lock "${args[@]}" pyproject.toml requirements-build.in
bash scripts/test.sh
