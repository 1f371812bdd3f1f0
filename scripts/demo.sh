#!/usr/bin/env bash
# The main job: set up, then start the web service on http://127.0.0.1:8000 over SQLite (data in ./data),
# with two demo sites seeded: the report's scene with its reference scenarios, and a pad with two spoil
# mounds whose shift plan for three loaders the local workers make at start (about a minute the first
# time). Prints the URL and an admin API key. Stop it with Ctrl-C. The CLI works beside it.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export WORKSITE_DATA_DIR="${WORKSITE_DATA_DIR:-data}"
exec .venv/bin/worksite serve --demo --host 127.0.0.1 --port "${WORKSITE_PORT:-8000}"
