#!/usr/bin/env bash
# Runs every test: lint and format checks, TypeScript unit tests (vitest, Node), Python tests (pytest), browser tests (headless Chromium).
set -euo pipefail
cd "$(dirname "$0")/.."
export NONSTOP_SHARED_DATA="${NONSTOP_SHARED_DATA:-$(cd .. && pwd)/shared/data}"
status=0
echo "== lint and format (biome for TypeScript: biome.json; ruff for Python: train/ruff.toml)"
npx biome ci . || status=1
(cd train && ../.venv/bin/ruff check . && ../.venv/bin/ruff format --check .) || status=1
echo "== typecheck"; npx tsc --noEmit -p tsconfig.json || status=1
echo "== vitest (node)"; npx vitest run || status=1
echo "== pytest"; .venv/bin/python -m pytest -q train/tests || status=1
echo "== browser (headless chromium)"; npm run -s test:browser || status=1
exit $status
