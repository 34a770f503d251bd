#!/usr/bin/env bash
# Contract fuzzing: schemathesis (PyPI) generates requests from openapi.yaml and checks the
# live server's answers: no 5xx, every response matching its schema, status codes documented.
# The server runs on 127.0.0.1:0 with a temporary data dir; the run is bounded by
# $MAX_EXAMPLES per operation. The event stream is left out (it stays open while a job runs).
# positive_data_acceptance is skipped: some valid-looking missions are refused on purpose
# (tournament_size above the population, starts on obstacles), which a schema cannot say.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
MAX_EXAMPLES="${MAX_EXAMPLES:-30}"
command -v st > /dev/null || python3 -m pip install --quiet --disable-pip-version-check --root-user-action=ignore schemathesis
if [[ -z "${GASWARM_BIN:-}" ]]; then
  (cd "$ROOT" && cargo build --quiet --locked --bin gaswarm)
  GASWARM_BIN="$ROOT/target/debug/gaswarm"
fi
WORK="$(mktemp -d)"
PID=""
cleanup() {
  [[ -n "$PID" ]] && kill -TERM "$PID" 2> /dev/null && wait "$PID" 2> /dev/null
  rm -rf "$WORK"
}
trap cleanup EXIT
RUST_LOG=warn "$GASWARM_BIN" serve --addr 127.0.0.1:0 --workers 2 --queue-capacity 10000 \
  --data-dir "$WORK/data" > "$WORK/out" 2> "$WORK/log" &
PID=$!
for _ in $(seq 1 200); do
  grep -q '^gaswarm listening on ' "$WORK/out" && break
  sleep 0.05
done
BASE="$(sed -n 's/^gaswarm listening on //p' "$WORK/out")"
[[ -n "$BASE" ]] || { echo "the server did not start" >&2; exit 1; }
st run "$ROOT/openapi.yaml" --url "$BASE" --max-examples "$MAX_EXAMPLES" \
  --exclude-path '/v1/jobs/{id}/events' --exclude-checks positive_data_acceptance
