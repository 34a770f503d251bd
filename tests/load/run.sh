#!/usr/bin/env bash
# Bounded load test on loopback: starts the gaswarm binary on port 0 with a temporary data dir
# (tests/lib/server.sh), then examples/load.rs submits 2,000 small missions from 50 concurrent
# clients while they poll status, checks every accepted job's plan and prints the figures;
# the server must then stop gracefully on SIGTERM.
# --workers N and --queue-capacity N (default 2 and 64) go to the server; the other arguments
# (--jobs N --clients N) go to the example.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
cd "$ROOT"

workers=2
queue_capacity=64
example_args=()
while (($#)); do
  case "$1" in
    --workers) workers="${2:?--workers needs a value}"; shift 2 ;;
    --queue-capacity) queue_capacity="${2:?--queue-capacity needs a value}"; shift 2 ;;
    *) example_args+=("$1"); shift ;;
  esac
done

# The test profile (opt-level 3) shares its build with `cargo test`.
if [[ -n "${GASWARM_BIN:-}" ]]; then
  cargo build --locked --profile test --example load
else
  cargo build --locked --profile test --bin gaswarm --example load
  GASWARM_BIN="$ROOT/target/debug/gaswarm"
fi

source "$ROOT/tests/lib/server.sh"
# tower-http's trace layer logs every 5xx, the expected 503s of a full queue included, at
# ERROR; those lines are noise here (the example counts the refusals). The rest of the log
# is shown if the run fails.
# The run measures capacity from 50 clients on one address, so the per-client submission
# rate (a protection, tested in tests/it/tenants.rs) is off here.
RUST_LOG=warn,tower_http::trace::on_failure=off \
  server_start --workers "$workers" --queue-capacity "$queue_capacity" --max-submissions-per-minute 0
timeout 900 target/debug/examples/load --url "$GASWARM_URL" --server-pid "$SERVER_PID" \
  "${example_args[@]}" || { status=$?; server_log_tail; exit "$status"; }
server_stop || { status=$?; echo "the server exited with status $status on SIGTERM" >&2; exit 1; }
