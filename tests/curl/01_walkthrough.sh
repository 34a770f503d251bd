#!/usr/bin/env bash
# A new user's session: plan map 6 with 4 UAVs, from submit to a checked plan.
source "$(dirname "$0")/lib.sh"

start_server --workers 2

step "the built-in maps"
request GET /v1/maps/map6 > /dev/null
expect_status 200
expect_json 'j["free_cells"]' 60

step "submit map6 with 4 UAVs: 202 and a Location"
ID="$(submit '{"map": {"name": "map6"}, "uavs": 4, "ga": {"population": 200, "generations": 60, "seed": 7}, "label": "field 12 north"}')"
echo "job $ID"
request GET "/v1/jobs/$ID" > /dev/null
expect_json 'j["label"]' "field 12 north"

step "poll until succeeded"
wait_status "$ID" succeeded failed cancelled
expect_json 'j["status"]' succeeded
expect_json 'j["result"]["uavs"]' 4
expect_json 'j["result"]["stats"]["seed"]' 7
expect_json 'j["progress"]["generation"] == j["result"]["stats"]["generations"]' True

step "the plan passes an independent check"
check_plan

step "it is listed"
request GET '/v1/jobs?limit=5' > /dev/null
expect_status 200
expect_json 'j["items"][0]["id"]' "$ID"

stop_server
echo "walkthrough ok"
