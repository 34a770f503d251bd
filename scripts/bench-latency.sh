#!/usr/bin/env bash
# Latency of GET /v1/jobs/{id} while every worker is busy on a long job.
#
# Starts the server (release build unless $GASWARM_BIN is set) on 127.0.0.1:0 with 2 workers
# and a temporary data dir (tests/lib/server.sh), submits 2 paper-planner jobs that run until
# cancelled, waits until both run, then times $REQUESTS (default 2000; the budget: 50 is a
# quick smoke run) sequential GETs over one keep-alive connection and prints p50/p90/p99/max.
# It asserts that the jobs run and the GETs succeed, nothing about time.
# Loopback only; bounded in count; cleans up after itself.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
REQUESTS="${REQUESTS:-2000}"
if [[ -z "${GASWARM_BIN:-}" ]]; then
  (cd "$ROOT" && cargo build --release --locked --quiet --bin gaswarm)
  GASWARM_BIN="$ROOT/target/release/gaswarm"
fi
source "$ROOT/tests/lib/server.sh"
RUST_LOG=warn server_start --workers 2

python3 - "$GASWARM_URL" "$REQUESTS" <<'PY'
import http.client, json, statistics, sys, time

url, requests = sys.argv[1], int(sys.argv[2])
assert requests >= 1, "REQUESTS must be at least 1"
host, port = url.removeprefix("http://").rsplit(":", 1)
conn = http.client.HTTPConnection(host, int(port), timeout=10)

def call(method, path, body=None):
    headers = {"content-type": "application/json"} if body is not None else {}
    conn.request(method, path, body=json.dumps(body) if body is not None else None, headers=headers)
    response = conn.getresponse()
    return response.status, json.loads(response.read() or b"null")

# The paper planner never re-enters a cell, so one UAV makes at most 59 moves on map 6's 60 free
# cells, and the parity bound needs 63: it can never cover the map and never stops early at the
# lower bound, so the job runs to its generation limit (1000 x 1,000,000 x 60 cells = 6e10
# evaluations, under the server's 1e11 limit; many minutes) until the cancel below.
long_job = {"map": {"name": "map6"}, "uavs": 1, "planner": "paper",
            "ga": {"population": 1000, "generations": 1000000, "local_search": False}}
ids = []
for _ in range(2):
    status, job = call("POST", "/v1/jobs", long_job)
    assert status == 202, job
    ids.append(job["id"])
deadline = time.monotonic() + 60
while True:
    states = [call("GET", f"/v1/jobs/{i}")[1] for i in ids]
    if all(s["status"] == "running" and (s["progress"] or {}).get("generation", 0) >= 1 for s in states):
        break
    assert time.monotonic() < deadline, f"the jobs did not start: {states}"
    time.sleep(0.05)

latencies = []
for n in range(requests):
    started = time.perf_counter()
    status, job = call("GET", f"/v1/jobs/{ids[n % 2]}")
    latencies.append((time.perf_counter() - started) * 1000)
    assert status == 200 and job["status"] == "running", job
generations = [call("GET", f"/v1/jobs/{i}")[1]["progress"]["generation"] for i in ids]
for i in ids:
    call("POST", f"/v1/jobs/{i}/cancel")

latencies.sort()
def pct(p):
    return latencies[min(len(latencies) - 1, int(p / 100 * len(latencies)))]
print(f"GET /v1/jobs/{{id}} with 2 of 2 workers busy: {requests} requests, "
      f"p50 {pct(50):.2f} ms, p90 {pct(90):.2f} ms, p99 {pct(99):.2f} ms, max {latencies[-1]:.2f} ms, "
      f"mean {statistics.mean(latencies):.2f} ms (jobs at generations {generations})")
PY
