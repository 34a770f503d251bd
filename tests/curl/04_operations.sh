#!/usr/bin/env bash
# Health, readiness, metrics, the healthcheck subcommand, a full queue, and pagination.
source "$(dirname "$0")/lib.sh"

start_server --workers 1 --queue-capacity 1

step "healthz, readyz and the healthcheck subcommand"
request GET /healthz > /dev/null
expect_status 200
expect_json 'j["status"]' ok
request GET /readyz > /dev/null
expect_status 200
expect_json 'j["workers"]' 1
"$GASWARM_BIN" healthcheck --addr "${BASE#http://}" || fail "healthcheck failed"

step "a full queue answers 503 with Retry-After"
LONG="$(submit '{"map": {"name": "map6"}, "uavs": 1, "planner": "paper", "ga": {"population": 30, "generations": 1000000, "local_search": false}}')"
wait_status "$LONG" running
WAITING="$(submit '{"map": {"name": "map1"}, "uavs": 2, "ga": {"population": 20, "generations": 5}}')"
request POST /v1/jobs -H 'content-type: application/json' -d '{"map": {"name": "map1"}, "uavs": 2}' > /dev/null
expect_status 503
[[ -n "$(header retry-after)" ]] || fail "no Retry-After"
expect_json 'j["type"]' 'urn:gaswarm:problem:queue-full'

step "metrics"
request GET /metrics > /dev/null
expect_status 200
grep -q '^gaswarm_queue_depth 1$' "$WORK/body" || fail "queue depth is not 1"
grep -q '^gaswarm_workers_busy 1$' "$WORK/body" || fail "busy workers is not 1"
grep -q '^gaswarm_jobs{status="running"} 1$' "$WORK/body" || fail "running jobs is not 1"
grep -q '^gaswarm_http_request_duration_seconds_bucket{method="GET",route="/v1/jobs/{id}",le="+Inf"}' "$WORK/body" || fail "no latency histogram"

step "pagination: newest first, a cursor to the next page"
request GET '/v1/jobs?limit=1' > /dev/null
expect_json 'j["items"][0]["id"]' "$WAITING"
CURSOR="$(json 'j["next_cursor"]')"
request GET "/v1/jobs?limit=1&cursor=$CURSOR" > /dev/null
expect_json 'j["items"][0]["id"]' "$LONG"
expect_json 'j["next_cursor"]' None

request POST "/v1/jobs/$WAITING/cancel" > /dev/null
expect_status 200
request POST "/v1/jobs/$LONG/cancel" > /dev/null
wait_status "$LONG" cancelled

step "an online backup while the server runs, and a second server started on it"
"$GASWARM_BIN" backup --data-dir "$SERVER_DATA_DIR" "$WORK/backup.db" | tee "$WORK/backup.out"
grep -q '^backed up 2 jobs from ' "$WORK/backup.out" || fail "backup said: $(cat "$WORK/backup.out")"
"$GASWARM_BIN" backup --data-dir "$SERVER_DATA_DIR" "$WORK/backup.db" 2> "$WORK/backup.err" \
  && fail "a backup over an existing file succeeded"
grep -q 'exists' "$WORK/backup.err" || fail "the refusal does not say why: $(cat "$WORK/backup.err")"
stop_server
mkdir -p "$WORK/restored"
cp "$WORK/backup.db" "$WORK/restored/gaswarm.db"
SERVER_DATA_DIR="$WORK/restored" start_server --workers 1
request GET "/v1/jobs/$LONG" > /dev/null
expect_status 200
expect_json 'j["status"]' cancelled
stop_server
echo "operations ok"
