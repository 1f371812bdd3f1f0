#!/usr/bin/env bash
# Set up, make sure PostgreSQL answers (the service's database tests run on it and on SQLite),
# then lint and run the whole test suite and the dashboard's (scripts/test_frontend.sh). Extra arguments go to pytest (e.g. -m "not slow").
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/ensure_postgres.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/mypy worksite_engine api_schemas backend
.venv/bin/python -m pytest "$@"
# The dashboard: client in step with the OpenAPI, Vitest, and the Playwright specs in Debian's Chromium.
bash scripts/test_frontend.sh
