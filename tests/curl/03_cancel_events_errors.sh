#!/usr/bin/env bash
# Follow a job's events, cancel it (it keeps its best plan so far), and bad input gets problems.
source "$(dirname "$0")/lib.sh"

start_server --workers 2

step "a job that runs until cancelled"
ID="$(submit '{"map": {"name": "map6"}, "uavs": 1, "planner": "paper", "ga": {"population": 30, "generations": 1000000, "local_search": false}}')"
curl --silent --no-buffer --max-time 30 "$BASE/v1/jobs/$ID/events" > "$WORK/events" &
EVENTS_PID=$!
wait_generation "$ID" 3

step "cancel: 202 while it stops, then cancelled with a partial plan"
request POST "/v1/jobs/$ID/cancel" > /dev/null
[[ "$(status)" == 202 || "$(status)" == 200 ]] || fail "cancel answered $(status)"
wait_status "$ID" cancelled
expect_json 'j["result"]["stats"]["stop_reason"]' cancelled
check_plan
request POST "/v1/jobs/$ID/cancel" > /dev/null
expect_status 200

step "the event stream ended with done"
wait "$EVENTS_PID" || fail "the event stream did not end by itself"
grep -q '^event: progress' "$WORK/events" || fail "no progress events"
grep -q '^event: done' "$WORK/events" || fail "no done event"

step "bad input: problems that name the field"
request POST /v1/jobs -H 'content-type: application/json' -d '{"map": {"rows": ["..", ".x"]}, "uavs": 1}' > /dev/null
expect_status 422
[[ "$(header content-type)" == application/problem+json ]] || fail "not a problem"
expect_json 'j["field"]' 'map.rows[1]'
request POST /v1/jobs -H 'content-type: application/json' -d '{"map": {"name": "map6"}, "uavs": 2, "starts": [[1, 3]]}' > /dev/null
expect_status 422
expect_json 'j["field"]' 'starts[0]'
request POST /v1/jobs -H 'content-type: application/json' -d '{"map": {"name": "map6"}, "uavs": 2, "ga": {"mutation_rate": 2}}' > /dev/null
expect_status 422
expect_json 'j["field"]' 'ga.mutation_rate'
request POST /v1/jobs -H 'content-type: application/json' -d '{"map":' > /dev/null
expect_status 400
request POST /v1/jobs -d 'uavs=2' > /dev/null
expect_status 415
request GET /v1/jobs/not-a-job > /dev/null
expect_status 400
request GET /v1/jobs/01a2722a-f5a8-72e1-a620-669d3c31beb9 > /dev/null
expect_status 404
request GET '/v1/jobs?limit=1000' > /dev/null
expect_status 400
expect_json 'j["field"]' limit

stop_server
echo "cancel, events and errors ok"
