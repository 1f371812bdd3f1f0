#!/usr/bin/env bash
# Regenerate the dashboard's typed client from the service's own OpenAPI document.
#   bash scripts/gen_api_client.sh          writes frontend/src/api/schema.d.ts
#   bash scripts/gen_api_client.sh --check  fails (exit 1) when the committed file is stale
set -euo pipefail
cd "$(dirname "$0")/.."
python_bin="${PYTHON:-.venv/bin/python}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}" "$python_bin" scripts/export_openapi.py "$work/openapi.json"
(cd frontend && npx --no-install openapi-typescript "$work/openapi.json" --default-non-nullable false -o "$work/schema.d.ts" >/dev/null)
target=frontend/src/api/schema.d.ts
if [ "${1:-}" = "--check" ]; then
  if ! diff -u "$target" "$work/schema.d.ts" >"$work/diff"; then
    head -40 "$work/diff" >&2
    echo "gen_api_client: $target is stale against the service's OpenAPI; run bash scripts/gen_api_client.sh and commit it" >&2
    exit 1
  fi
  echo "gen_api_client: $target matches the service's OpenAPI"
else
  cp "$work/schema.d.ts" "$target"
  echo "gen_api_client: wrote $target"
fi
