#!/usr/bin/env bash
# Runs every test of the project: the Rust unit and integration tests (against a real
# server on port 0), then the script checks against the release binary: the curl
# walkthroughs, the exports read by the ground-station tools' own parsers, the Dockerfile
# lint, a bounded schemathesis run of openapi.yaml against the live server, and the bounded
# load run (2,000 missions from 50 clients; every accepted job checked).
set -euo pipefail
cd "$(dirname "$0")/.."

cargo build --locked --release --bin gaswarm
export GASWARM_BIN="$PWD/target/release/gaswarm"
cargo test --locked

for check in tests/curl/run.sh tests/browser/run.sh tests/exports/run.sh scripts/check-dockerfile.sh tests/contract/run.sh tests/load/run.sh; do
  echo "== $check"
  bash "$check"
done
