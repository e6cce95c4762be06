#!/usr/bin/env bash
# Sets up everything Nonstop needs on a fresh Debian machine (run as root): the app (tools/setup-app.sh: Node.js and
# the npm packages from the lockfile), then what the tests and training add: Debian chromium + ffmpeg, and the pinned
# Python env in .venv (NONSTOP_SKIP_PYTHON=1 leaves it out).
set -euo pipefail
cd "$(dirname "$0")/.."

bash tools/setup-app.sh

need_apt=()
command -v chromium >/dev/null 2>&1 || need_apt+=(chromium)
command -v ffmpeg >/dev/null 2>&1 || need_apt+=(ffmpeg)
if [ "${NONSTOP_SKIP_PYTHON:-0}" != 1 ] && ! python3 -c 'import venv, ensurepip' >/dev/null 2>&1; then
  need_apt+=(python3 python3-venv)
fi
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "setup: installing ${need_apt[*]} from Debian"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need_apt[@]}"
fi

if [ "${NONSTOP_SKIP_PYTHON:-0}" != 1 ]; then
  if [ ! -x .venv/bin/python ] || ! cmp -s train/requirements.txt .venv/requirements.txt; then
    echo "setup: Python environment in .venv (pinned by train/requirements.txt)"
    python3 -m venv .venv
    .venv/bin/pip install -q --disable-pip-version-check -r train/requirements.txt
    cp train/requirements.txt .venv/requirements.txt
  fi
fi
echo "setup: done"
