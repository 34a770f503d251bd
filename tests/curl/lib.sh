# Shared helpers for the curl walkthroughs; sourced, not run.
#
# Each script starts its own server on port 0 with a temporary data dir (tests/lib/server.sh
# reads the address the server prints), talks to it with curl over loopback only, and cleans
# up on exit.

set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
GASWARM_BIN="${GASWARM_BIN:-$ROOT/target/debug/gaswarm}"
CURL=(curl --silent --show-error --max-time 10)

# The server helper owns the temporary dir and the exit trap; the walkthroughs keep their
# scratch files (bodies, headers, statuses) beside the server's.
source "$ROOT/tests/lib/server.sh"
WORK="$SERVER_TMP"
BASE=""

fail() {
  echo "FAIL: $*" >&2
  server_log_tail
  exit 1
}

step() { echo "== $*"; }

# start_server [extra flags...]: starts gaswarm serve on 127.0.0.1:0 and sets BASE.
start_server() {
  server_start "$@" || { echo "FAIL: the server did not start" >&2; exit 1; }
  BASE="$GASWARM_URL"
  echo "server at $BASE (pid $SERVER_PID)"
}

# stop_server: SIGTERM and wait for a graceful exit (status 0).
stop_server() {
  local status=0
  server_stop || status=$?
  [[ "$status" == 0 ]] || fail "the server exited with status $status on SIGTERM"
}

# request METHOD PATH [curl args...]: prints the body; the status goes to $WORK/status and the
# headers to $WORK/headers.
request() {
  local method="$1" path="$2"
  shift 2
  "${CURL[@]}" -X "$method" -D "$WORK/headers" -o "$WORK/body" -w '%{http_code}' \
    "$@" "$BASE$path" > "$WORK/status"
  cat "$WORK/body"
}

status() { cat "$WORK/status"; }

header() { grep -i "^$1:" "$WORK/headers" | head -n 1 | cut -d' ' -f2- | tr -d '\r'; }

expect_status() {
  local want="$1"
  [[ "$(status)" == "$want" ]] || fail "expected HTTP $want, got $(status): $(cat "$WORK/body")"
}

# json EXPR: evaluates a Python expression on the last body, bound to `j`.
json() { python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print($1)" "$WORK/body"; }

expect_json() {
  local expr="$1" want="$2" got
  got="$(json "$expr")"
  [[ "$got" == "$want" ]] || fail "expected $expr == $want, got $got"
}

# submit JSON: POST /v1/jobs, expect 202 and a Location, print the job id.
submit() {
  request POST /v1/jobs -H 'content-type: application/json' -d "$1" > /dev/null
  expect_status 202
  local id location
  id="$(json 'j["id"]')"
  location="$(header location)"
  [[ "$location" == "/v1/jobs/$id" ]] || fail "Location is $location for job $id"
  echo "$id"
}

# wait_status ID STATUS...: polls GET /v1/jobs/ID (bounded) until its status is one of STATUS.
wait_status() {
  local id="$1"
  shift
  for _ in $(seq 1 600); do
    request GET "/v1/jobs/$id" > /dev/null
    expect_status 200
    local now
    now="$(json 'j["status"]')"
    for want in "$@"; do
      [[ "$now" == "$want" ]] && return 0
    done
    sleep 0.1
  done
  fail "job $id did not reach $* in time (last: $(cat "$WORK/body"))"
}

# wait_generation ID N: polls until the running job has completed N generations.
wait_generation() {
  local id="$1" want="$2"
  for _ in $(seq 1 600); do
    request GET "/v1/jobs/$id" > /dev/null
    [[ "$(json 'j["status"] == "running" and (j["progress"] or {}).get("generation", 0) >= '"$want")" == True ]] && return 0
    sleep 0.1
  done
  fail "job $id did not reach generation $want in time (last: $(cat "$WORK/body"))"
}

# check_plan: re-checks the plan in the last body (a job) against its own request.
check_plan() {
  python3 "$HERE/check_plan.py" "$WORK/body" || fail "the plan does not check"
}
