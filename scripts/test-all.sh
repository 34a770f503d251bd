#!/usr/bin/env bash
# Runs every test of the project: the Rust unit and integration tests, then the script
# checks (curl walkthroughs, export parsers, Dockerfile lint) where they exist.
set -euo pipefail
cd "$(dirname "$0")/.."

cargo build --locked --release --bin gaswarm
cargo test --locked

for check in tests/curl/run.sh scripts/check-exports.sh scripts/check-dockerfile.sh; do
  if [ -x "$check" ]; then
    echo "== $check"
    "$check"
  fi
done
