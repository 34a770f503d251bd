#!/usr/bin/env bash
# Tokens are tenants, on the real binary: a token file names two clients and an operator;
# each client lists, reads, exports and cancels only its own jobs, the operator sees all.
source "$(dirname "$0")/lib.sh"

cat > "$WORK/tokens" <<'TOKENS'
# name token [admin]
north north-secret-1
north north-secret-2
south south-secret
ops ops-secret admin
TOKENS
start_server --workers 2 --api-token-file "$WORK/tokens"
BASE_CURL=("${CURL[@]}")
as() { CURL=("${BASE_CURL[@]}" -H "Authorization: Bearer $1"); }

step "north submits a mission and it plans"
as north-secret-1
ID="$(submit '{"map": {"name": "map2"}, "uavs": 2, "label": "north field"}')"
wait_status "$ID" succeeded failed cancelled
expect_json 'j["status"]' succeeded

step "north's second token is the same client: it sees the job"
as north-secret-2
request GET /v1/jobs > /dev/null
expect_status 200
expect_json '[i["id"] for i in j["items"]]' "['$ID']"

step "south sees none of it: list, job, exports and cancel answer as if it did not exist"
as south-secret
request GET /v1/jobs > /dev/null
expect_status 200
expect_json 'j["items"]' '[]'
for path in "/v1/jobs/$ID" "/v1/jobs/$ID/plan.svg" "/v1/jobs/$ID/events"; do
  request GET "$path" > /dev/null
  expect_status 404
  expect_json 'j["type"]' 'urn:gaswarm:problem:not-found'
  [[ "$(header content-type)" == application/problem+json ]] || fail "$path: $(header content-type)"
done
request POST "/v1/jobs/$ID/cancel" > /dev/null
expect_status 404

step "the operator sees every client's jobs"
as ops-secret
request GET /v1/jobs > /dev/null
expect_status 200
expect_json '[i["id"] for i in j["items"]]' "['$ID']"
request GET "/v1/jobs/$ID" > /dev/null
expect_status 200

step "no token: 401"
CURL=("${BASE_CURL[@]}")
request GET /v1/jobs > /dev/null
expect_status 401
stop_server
echo "tenants: ok"
