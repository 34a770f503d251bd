"""Re-checks a job's plan from its JSON, independently of the server.

Checks: one path per UAV, all of length epochs + 1, starting at the requested starts; every
cell free and inside the map; each step a wait or a move to a 4-neighbour; no two UAVs in one
cell at one epoch and no swaps; under the paper planner no UAV re-enters a cell it left;
a UAV of period p moves only in epochs divisible by p; with return to start every UAV ends
at its start; `covered`, `unvisited` and `coverage` match the cells visited.
Usage: check_plan.py JOB.json (the map must be inline or one of the built-in maps).
"""

import json
import os
import sys

job = json.load(open(sys.argv[1]))
request, plan = job["request"], job["result"]
if "rows" in request["map"]:
    rows = request["map"]["rows"]
else:
    path = os.path.join(os.path.dirname(__file__), "..", "..", "maps", request["map"]["name"] + ".txt")
    rows = [line.rstrip("\r\n") for line in open(path) if not line.startswith(";") and line.strip()]
free = {(r, c) for r, row in enumerate(rows) for c, ch in enumerate(row) if ch == "."}


def check(condition, message):
    if not condition:
        sys.exit("plan check failed: " + message)


paths = [[tuple(cell) for cell in p["cells"]] for p in plan["paths"]]
paper_rules = plan["planner"] == "paper"
periods = plan.get("periods") or [1] * len(paths)
check(len(paths) == request["uavs"] == plan["uavs"], "one path per UAV")
for uav, (p, start) in enumerate(zip(paths, request.get("starts", []))):
    check(p[0] == tuple(start), f"UAV {uav} starts at {p[0]}, not {start}")
for uav, p in enumerate(paths):
    check(len(p) == plan["epochs"] + 1, f"UAV {uav} has {len(p)} cells for {plan['epochs']} epochs")
    for t, cell in enumerate(p):
        check(cell in free, f"UAV {uav} at epoch {t} is on {cell}, not a free cell")
        if t:
            prev = p[t - 1]
            check(abs(prev[0] - cell[0]) + abs(prev[1] - cell[1]) <= 1, f"UAV {uav} jumps at epoch {t}")
            if paper_rules:
                check(cell == prev or cell not in p[:t], f"UAV {uav} re-enters {cell} at epoch {t}")
            check(cell == prev or t % periods[uav] == 0, f"UAV {uav} of period {periods[uav]} moves at epoch {t}")
    if plan.get("return_to_start"):
        check(p[-1] == p[0], f"UAV {uav} does not end at its start")
for t in range(plan["epochs"] + 1):
    here = [p[t] for p in paths]
    check(len(set(here)) == len(here), f"two UAVs share a cell at epoch {t}")
    if t:
        for a in range(len(paths)):
            for b in range(len(paths)):
                if a != b:
                    check(not (paths[a][t] == paths[b][t - 1] and paths[b][t] == paths[a][t - 1]), f"UAVs {a} and {b} swap at epoch {t}")
visited = {cell for p in paths for cell in p}
unvisited = sorted(free - visited)
check(sorted(tuple(c) for c in plan["unvisited"]) == unvisited, "unvisited cells match")
check(plan["covered"] == (not unvisited), "covered matches")
check(abs(plan["coverage"] - len(visited) / len(free)) < 1e-9, "coverage matches")
print(f"plan ok: {len(paths)} UAVs, {plan['epochs']} epochs, covered={plan['covered']}, coverage={plan['coverage']:.3f}")
