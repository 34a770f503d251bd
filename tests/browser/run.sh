#!/usr/bin/env bash
# The end-to-end browser test: installs Debian's Chromium and the pinned playwright-core when
# missing, then drives the mission page against the real server. Prints "N passed, M failed".
# Uses $GASWARM_BIN, or builds target/release/gaswarm first. Screenshots and server logs go to
# $GASWARM_BROWSER_ARTEFACTS (default target/browser).
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"

if [[ ! -x /usr/bin/chromium ]]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq chromium >/dev/null
fi
if ! node -e 'process.exit(Number(process.versions.node.split(".")[0]) >= 20 ? 0 : 1)' 2>/dev/null; then
  echo "tests/browser needs Node.js 20 or later (playwright-core 1.66)" >&2
  echo "0 passed, 1 failed"
  exit 1
fi
if [[ ! -d "$HERE/node_modules/playwright-core" ]]; then
  (cd "$HERE" && npm ci --no-audit --no-fund --silent)
fi
if [[ -z "${GASWARM_BIN:-}" ]]; then
  (cd "$ROOT" && cargo build --quiet --locked --release --bin gaswarm)
  export GASWARM_BIN="$ROOT/target/release/gaswarm"
fi

cd "$HERE"
exec timeout 600 node e2e.mjs
