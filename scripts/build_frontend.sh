#!/usr/bin/env bash
# Build the dashboard (frontend/dist) when it is missing or older than its sources; install its packages
# (npm ci, from package-lock.json) when they are missing or the lock changed. Safe to re-run.
set -euo pipefail
cd "$(dirname "$0")/../frontend"
if ! command -v npm >/dev/null; then
  echo "build_frontend: npm is missing; install Node.js 20 or newer (Debian: apt-get install nodejs npm)" >&2
  exit 1
fi
if [ ! -d node_modules ] || [ package-lock.json -nt node_modules/.package-lock.json ]; then
  PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error
fi
stale=yes
if [ -f dist/index.html ]; then
  newer="$(find src public index.html vite.config.ts tsconfig.json package-lock.json -newer dist/index.html -print -quit)"
  [ -z "$newer" ] && stale=no
fi
if [ "$stale" = yes ]; then
  npm run --silent build >/dev/null
  echo "build_frontend: built frontend/dist"
fi
