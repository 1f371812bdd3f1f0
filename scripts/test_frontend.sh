#!/usr/bin/env bash
# The dashboard's checks: the typed client in step with the service's OpenAPI, type-check and build,
# Vitest unit tests, then the Playwright specs in Chromium against a real service the harness starts.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ensure_chromium.sh
bash scripts/build_frontend.sh
bash scripts/gen_api_client.sh --check
cd frontend
npx --no-install tsc --noEmit
npx --no-install vitest run
WORKSITE_BIN="${WORKSITE_BIN:-$PWD/../.venv/bin/worksite}" PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npx --no-install playwright test
