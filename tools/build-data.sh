#!/usr/bin/env bash
# Builds data/: canonical motions (train/nonstop/data/build.py) and the music feature cache (npm run features).
# Usage: tools/build-data.sh [shared-data-dir]   (default: $NONSTOP_SHARED_DATA or ../shared/data)
set -euo pipefail
cd "$(dirname "$0")/.."
SHARED="${1:-${NONSTOP_SHARED_DATA:-$(cd .. && pwd)/shared/data}}"
SHARED="$(cd "$SHARED" && pwd)"
(cd train && ../.venv/bin/python -m nonstop.data.build --shared "$SHARED" --out ../data/motion)
npm run features -- --shared "$SHARED" --out data/features
