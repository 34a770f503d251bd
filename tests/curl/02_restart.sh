#!/usr/bin/env bash
# Results survive a restart on the same data dir, byte for byte; queued jobs run after it.
source "$(dirname "$0")/lib.sh"

start_server --workers 1
ID="$(submit '{"map": {"name": "map6"}, "uavs": 4, "ga": {"population": 100, "generations": 30, "seed": 3}}')"
wait_status "$ID" succeeded
cp "$WORK/body" "$WORK/before.json"

step "a long job runs, a short one waits behind it"
LONG="$(submit '{"map": {"name": "map6"}, "uavs": 1, "planner": "paper", "ga": {"population": 30, "generations": 1000000, "local_search": false}}')"
wait_status "$LONG" running
WAITING="$(submit '{"map": {"rows": ["....", ".#..", "...."]}, "uavs": 2, "ga": {"population": 30, "generations": 10}}')"
request GET "/v1/jobs/$WAITING" > /dev/null
expect_json 'j["status"]' queued

step "SIGTERM: graceful stop"
stop_server

step "restart on the same data dir"
start_server --workers 2
request GET "/v1/jobs/$ID" > /dev/null
expect_status 200
cmp -s "$WORK/before.json" "$WORK/body" || fail "the finished job reads back differently"
check_plan

step "the waiting job runs now, and the interrupted one runs again"
wait_status "$WAITING" succeeded
check_plan
wait_status "$LONG" running
request POST "/v1/jobs/$LONG/cancel" > /dev/null
wait_status "$LONG" cancelled
stop_server
echo "restart ok"
