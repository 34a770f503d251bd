# Starts `gaswarm serve` for a check and stops it on exit; sourced, not run.
#
#   GASWARM_BIN=target/release/gaswarm
#   source tests/lib/server.sh
#   server_start --workers 2        # extra flags go to `gaswarm serve`
#   curl "$GASWARM_URL/healthz"
#   server_stop                     # optional; the exit trap stops it otherwise
#
# server_start runs "$GASWARM_BIN" serve --addr 127.0.0.1:0 --data-dir "$SERVER_DATA_DIR",
# waits at most $SERVER_START_SECS seconds (default 10) for the line
# "gaswarm listening on http://ADDR" that the server prints on stdout once it accepts
# connections, and exports GASWARM_URL (http://ADDR) and SERVER_PID.
# The data dir is fresh for each script and kept across restarts, so a second server_start
# reads the store the first one wrote.
# The server's stderr is appended to $SERVER_LOG, so set RUST_LOG for the call
# (`RUST_LOG=warn server_start ...`) to keep it small.
# On exit, whatever the cause, a running server gets SIGTERM and $SERVER_TMP, the temporary
# dir that holds all of this, is removed; a script may keep its own scratch files there.
# This file sets the EXIT trap: a script that sources it must not set its own.

SERVER_TMP="$(mktemp -d "${TMPDIR:-/tmp}/gaswarm-server.XXXXXX")"
SERVER_DATA_DIR="$SERVER_TMP/data"
SERVER_LOG="$SERVER_TMP/server.log"
SERVER_PID=""
GASWARM_URL=""
export GASWARM_URL SERVER_PID

# server_log_tail: the last lines of the server's stderr, on stderr.
server_log_tail() {
  if [[ -s "$SERVER_LOG" ]]; then
    echo "--- last server log lines ($SERVER_LOG) ---" >&2
    tail -n 20 "$SERVER_LOG" >&2
  fi
}

# server_start [serve flags...]: starts the server and sets GASWARM_URL and SERVER_PID.
# Returns non-zero, with the reason and the log's tail on stderr, when the binary exits or
# prints no address in time.
server_start() {
  if [[ -z "${GASWARM_BIN:-}" ]]; then
    echo "server_start: GASWARM_BIN is not set" >&2
    return 1
  fi
  if [[ -n "$SERVER_PID" ]]; then
    echo "server_start: a server is already running (pid $SERVER_PID)" >&2
    return 1
  fi
  local out="$SERVER_TMP/server.out"
  : > "$out"
  "$GASWARM_BIN" serve --addr 127.0.0.1:0 --data-dir "$SERVER_DATA_DIR" "$@" \
    > "$out" 2>> "$SERVER_LOG" < /dev/null &
  SERVER_PID=$!
  local deadline=$((SECONDS + ${SERVER_START_SECS:-10}))
  local line
  while ((SECONDS <= deadline)); do
    line="$(grep -m 1 '^gaswarm listening on http://' "$out" || true)"
    if [[ -n "$line" ]]; then
      GASWARM_URL="${line#gaswarm listening on }"
      return 0
    fi
    if ! kill -0 "$SERVER_PID" 2> /dev/null; then
      local status=0
      wait "$SERVER_PID" || status=$?
      SERVER_PID=""
      echo "server_start: $GASWARM_BIN serve exited with status $status before it listened" >&2
      server_log_tail
      return 1
    fi
    sleep 0.05
  done
  echo "server_start: no 'gaswarm listening on' line within ${SERVER_START_SECS:-10} s" >&2
  server_log_tail
  server_stop || true
  return 1
}

# server_stop: SIGTERM, then a bounded wait ($SERVER_STOP_SECS, default 15; SIGKILL after it).
# Returns the server's exit status: 0 after a graceful stop.
server_stop() {
  [[ -n "$SERVER_PID" ]] || return 0
  local pid="$SERVER_PID" status=0
  SERVER_PID=""
  GASWARM_URL=""
  kill -TERM "$pid" 2> /dev/null || true
  local deadline=$((SECONDS + ${SERVER_STOP_SECS:-15}))
  while kill -0 "$pid" 2> /dev/null; do
    if ((SECONDS > deadline)); then
      echo "server_stop: pid $pid still running ${SERVER_STOP_SECS:-15} s after SIGTERM; SIGKILL" >&2
      kill -KILL "$pid" 2> /dev/null || true
      break
    fi
    sleep 0.05
  done
  wait "$pid" 2> /dev/null || status=$?
  return "$status"
}

server_cleanup() {
  server_stop || true
  rm -rf "$SERVER_TMP"
}
trap server_cleanup EXIT
