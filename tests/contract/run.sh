#!/usr/bin/env bash
# Contract fuzzing: schemathesis (PyPI) generates requests from openapi.yaml and checks the
# live server's answers: no 5xx, every response matching its schema, status codes documented.
# The server runs on 127.0.0.1:0 with a temporary data dir (tests/lib/server.sh); the run is
# bounded by $MAX_EXAMPLES per operation. The event stream is left out (it stays open while a
# job runs).
# positive_data_acceptance is skipped: some valid-looking missions are refused on purpose
# (tournament_size above the population, starts on obstacles), which a schema cannot say.
# The pinned schemathesis goes into a venv under the temp dir, reused across runs.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
MAX_EXAMPLES="${MAX_EXAMPLES:-30}"
VENV="${GASWARM_CONTRACT_VENV:-${TMPDIR:-/tmp}/gaswarm-contract-venv}"
SCHEMATHESIS_VERSION=4.32.5
if ! "$VENV/bin/python" -c 'import importlib.metadata as m, sys; sys.exit(m.version("schemathesis") != sys.argv[1])' \
  "$SCHEMATHESIS_VERSION" 2> /dev/null; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet --disable-pip-version-check "schemathesis==$SCHEMATHESIS_VERSION"
fi
if [[ -z "${GASWARM_BIN:-}" ]]; then
  (cd "$ROOT" && cargo build --quiet --locked --bin gaswarm)
  GASWARM_BIN="$ROOT/target/debug/gaswarm"
fi
source "$ROOT/tests/lib/server.sh"
RUST_LOG=warn server_start --workers 2 --queue-capacity 10000
"$VENV/bin/st" run "$ROOT/openapi.yaml" --url "$GASWARM_URL" --max-examples "$MAX_EXAMPLES" \
  --exclude-path '/v1/jobs/{id}/events' --exclude-checks positive_data_acceptance
