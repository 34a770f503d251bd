#!/usr/bin/env bash
# Runs every tests/curl/[0-9]*.sh against its own server and prints "N passed, M failed".
# Uses $GASWARM_BIN, or builds target/debug/gaswarm first. Needs curl and python3.
set -uo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
if [[ -z "${GASWARM_BIN:-}" ]]; then
  (cd "$ROOT" && cargo build --quiet --locked --bin gaswarm) || { echo "0 passed, 1 failed"; exit 1; }
  export GASWARM_BIN="$ROOT/target/debug/gaswarm"
fi

passed=0
failed=0
for script in "$HERE"/[0-9]*.sh; do
  name="$(basename "$script")"
  echo "--- $name"
  if timeout 300 bash "$script"; then
    echo "ok: $name"
    passed=$((passed + 1))
  else
    echo "FAILED: $name"
    failed=$((failed + 1))
  fi
done
echo "$passed passed, $failed failed"
[[ "$failed" == 0 ]]
