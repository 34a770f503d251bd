#!/usr/bin/env bash
# Runs every test of the project: the Rust unit and integration tests (against a real server on
# port 0), then the checks under tests/ against the release binary: the curl walkthroughs, the
# browser test of the mission page, the exports read by the ground-station tools' own parsers
# (tests/exports), the Dockerfile lint, a bounded schemathesis run of openapi.yaml against the
# live server (tests/contract), and the bounded load run (tests/load: 2,000 missions from 50
# clients; every accepted job checked). Last, each benchmark runs once with a tiny budget, so
# that none breaks unseen; they print figures and assert nothing about time.
set -euo pipefail
cd "$(dirname "$0")/.."

# The PostgreSQL store's tests need a server: without GASWARM_TEST_DATABASE_URL, a
# throwaway cluster in a temp dir, stopped on exit.
if [[ -z "${GASWARM_TEST_DATABASE_URL:-}" ]]; then
  PG_TMP="$(mktemp -d)"
  chmod 755 "$PG_TMP"
  trap 'bash scripts/pg-cluster.sh stop "$PG_TMP/pg" || true; rm -rf "$PG_TMP"' EXIT
  GASWARM_TEST_DATABASE_URL="$(bash scripts/pg-cluster.sh start "$PG_TMP/pg")"
  export GASWARM_TEST_DATABASE_URL
  echo "== PostgreSQL for the tests: $GASWARM_TEST_DATABASE_URL"
fi

cargo build --locked --release --bin gaswarm
export GASWARM_BIN="$PWD/target/release/gaswarm"
cargo test --locked

for check in tests/curl/run.sh tests/browser/run.sh tests/exports/run.sh scripts/check-dockerfile.sh tests/contract/run.sh tests/load/run.sh; do
  echo "== $check"
  bash "$check"
done

# A second or two: 50 timed GETs while two jobs keep both workers busy.
echo "== scripts/bench-latency.sh (REQUESTS=50)"
REQUESTS=50 bash scripts/bench-latency.sh
# Its smallest setting: 0.2 s per evaluations/s figure and no default-operator run; the one
# plain-operator run of population 5000 x 500 generations on map 6 has no knob (about 8 s).
echo "== gaswarm bench --seconds 0.2 --runs 0"
"$GASWARM_BIN" bench --seconds 0.2 --runs 0
