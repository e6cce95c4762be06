#!/usr/bin/env bash
# Sets up the app alone on a fresh Debian machine (run as root): Node.js with npm, and the npm packages from the
# lockfile. No Python and no browser: `npm start` then builds the page from src/ and the shipped models/ and serves it.
# tools/setup.sh runs this first, then adds what the tests and training need.
set -euo pipefail
cd "$(dirname "$0")/.."

# vite 8 needs Node ^20.19 or >= 22.12. Debian 12's own nodejs is 18.x, on which vite stops at start
# ("node:util does not provide an export named 'styleText'"), so there Node 22 comes from the npm registry
# (package node-linux-<arch>, the official binary), with Debian's npm as the client that fetches it.
node_ok() {
  command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1 &&
    node -e 'const [a, b] = process.versions.node.split(".").map(Number);
             process.exit((a === 20 && b >= 19) || (a === 22 && b >= 12) || a >= 23 ? 0 : 1)'
}
if ! node_ok; then
  if ! command -v npm >/dev/null 2>&1; then
    echo "setup-app: installing nodejs and npm from Debian"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nodejs npm
  fi
  if ! node_ok; then
    case "$(uname -m)" in
      x86_64) arch=x64 ;;
      aarch64) arch=arm64 ;;
      *) arch="$(uname -m)" ;;
    esac
    echo "setup-app: Node $(node --version) is too old for vite; installing Node 22 (npm package node-linux-$arch) into /usr/local"
    npm install -g --prefix /usr/local --no-audit --no-fund "node-linux-$arch@22"
    hash -r
    if ! node_ok; then
      echo "setup-app: still no Node >= 20.19 first on PATH (found $(node --version) at $(command -v node)); put /usr/local/bin before /usr/bin" >&2
      exit 1
    fi
  fi
fi

# package.json "allowScripts" (npm 11.16 and later list unreviewed install scripts; a later npm blocks them): esbuild's
# postinstall runs (it checks, and if need be fetches, its platform binary); protobufjs's (a notice about its
# dependents' version ranges) does not. `npm approve-scripts --allow-scripts-pending` lists any new one.
if [ ! -d node_modules ] || [ package-lock.json -nt node_modules/.package-lock.json ]; then
  echo "setup-app: npm ci (Node $(node --version))"
  npm ci --no-audit --no-fund
fi
echo "setup-app: done (start the app with: npm start, then open http://localhost:5173)"
