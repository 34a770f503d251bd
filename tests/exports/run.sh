#!/usr/bin/env bash
# Exports map 6 with 4 UAVs and checks every file with the tools' own parsers
# (pymavlink, the geojson package, shapely, fastkml, a re-implementation of QGroundControl's
# and Mission Planner's plan-loader rules, an XML parser); see check_exports.py beside this
# file. Then flies the exported missions of the paper maps and random fields through a
# kinematic model (fly.py).
# It needs no server: the exports come from `gaswarm plan --export` and `gaswarm export`,
# and from `gaswarm plan --field` for a field with a hole and a no-go zone.
# Needs cargo and python3 with venv; PyPI packages go into a venv under the temp dir, reused
# across runs. Prints "N passed, M failed" last and exits non-zero on any failure.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
tmp_root="${TMPDIR:-/tmp}"
venv="${GASWARM_EXPORT_VENV:-$tmp_root/gaswarm-export-venv}"
out="$(mktemp -d "$tmp_root/gaswarm-exports.XXXXXX")"
trap '[[ -n "${GASWARM_KEEP_EXPORTS:-}" ]] || rm -rf "$out"' EXIT

cd "$root"
# GASWARM_BIN reuses a built binary; otherwise a debug build (the GA on map 6 takes
# seconds, and it spares a slow LTO release build).
if [[ -n "${GASWARM_BIN:-}" ]]; then
    bin="$GASWARM_BIN"
else
    cargo build --quiet --locked
    bin="${CARGO_TARGET_DIR:-$root/target}/debug/gaswarm"
fi

if [[ ! -x "$venv/bin/python" ]] || ! "$venv/bin/python" -c 'import pymavlink, geojson, shapely, fastkml' 2>/dev/null; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check \
        'pymavlink==2.4.50' 'geojson==3.3.0' 'shapely==2.2.0' 'fastkml==1.4.0'
fi

cell_size=10
uavs=4
# A field near Zurich, rotated 15° so that rotation is exercised; seeded, so runs repeat.
"$bin" plan maps/map6.txt --uavs "$uavs" --seed 7 \
    --export "$out" --geo-lat 47.3977 --geo-lon 8.5456 --cell-size "$cell_size" \
    --rotation 15 --altitude 25 --speed 4 >"$out/plan.json" 2>"$out/stderr.txt" ||
    { cat "$out/stderr.txt" >&2; echo "0 passed, 1 failed"; exit 1; }

# The GA seldom makes a UAV wait on map 6, so also export a copy of the plan in which UAV 0
# waits two epochs at its third cell (the others wait at their ends), through `gaswarm export`.
mkdir "$out/ga" "$out/waits"
mv "$out"/plan.* "$out"/uav-* "$out/ga/"
"$venv/bin/python" - "$out/ga/plan.json" "$out/waits/plan.json" <<'PY'
import json, sys
plan = json.load(open(sys.argv[1]))
cells = plan["paths"][0]["cells"]
plan["paths"][0]["cells"] = cells[:3] + [cells[2]] * 2 + cells[3:]
plan["epochs"] += 2
for path in plan["paths"][1:]:
    path["cells"] += [path["cells"][-1]] * 2
json.dump(plan, open(sys.argv[2], "w"))
PY
"$bin" export "$out/waits/plan.json" --map maps/map6.txt \
    --export "$out/waits" --geo-lat 47.3977 --geo-lon 8.5456 --cell-size "$cell_size" \
    --rotation 15 --altitude 25 --speed 4 2>>"$out/stderr.txt" ||
    { cat "$out/stderr.txt" >&2; echo "0 passed, 1 failed"; exit 1; }

# A field with a pond (a hole) and a house (a no-go zone), three UAVs from one pad.
"$bin" plan --field "$here/field.geojson" --no-go "$here/house.geojson" --margin 1 \
    --cell-size "$cell_size" --field-rotation auto --launch 47.3915,8.5410 --uavs 3 \
    --export "$out/field" >"$out/field-plan.json" 2>>"$out/stderr.txt" ||
    { cat "$out/stderr.txt" >&2; echo "0 passed, 1 failed"; exit 1; }

status=0
"$venv/bin/python" "$here/check_exports.py" "$uavs" "$cell_size" "$out/ga" "$out/waits:holds" \
    --field "$here/field.geojson" "$here/house.geojson" "$out/field" || status=1

# The flight check: every UAV's exported mission flown through a kinematic model (fly.py).
# The paper maps with 4 UAVs, and seeded random fields with 8 and 16 UAVs, with the defaults;
# a common start on ArduPilot at 3 m/s (3.33 s epochs, so holds are rounded to whole
# seconds), PX4, and a UAV of speed 1/2; and one altitude for all (with and without a
# separation), where the drift report must warn of every pair that meets.
fly=()
geo_args=(--geo-lat 47.3977 --geo-lon 8.5456 --cell-size "$cell_size" --rotation 15)
plan_into() {
    local dir="$1"; shift
    "$bin" plan "$@" --seed 7 --export "$out/fly/$dir" "${geo_args[@]}" \
        >"$out/fly/$dir.json" 2>>"$out/stderr.txt" ||
        { cat "$out/stderr.txt" >&2; echo "0 passed, 1 failed"; exit 1; }
    fly+=("$out/fly/$dir")
}
mkdir -p "$out/fly"
for map in 1 2 3 4 5 6; do
    plan_into "map$map" "maps/map$map.txt" --uavs 4 --restarts 4
done
for seed in 8 16; do
    "$venv/bin/python" - "$seed" "$out/fly/random-$seed.txt" "$out/fly/random-$seed.starts" <<'PY'
import random, sys
from collections import deque
uavs, path, starts_path = int(sys.argv[1]), sys.argv[2], sys.argv[3]
rng = random.Random(uavs)
height, width = 24, 26
free = [[rng.random() > 0.2 for _ in range(width)] for _ in range(height)]
free[height // 2][0] = True
# Keep the part reachable from the pad at the west edge; the swarm starts there.
seen, queue, order = {(height // 2, 0)}, deque([(height // 2, 0)]), []
while queue:
    r, c = queue.popleft()
    order.append((r, c))
    for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
        if 0 <= nr < height and 0 <= nc < width and free[nr][nc] and (nr, nc) not in seen:
            seen.add((nr, nc))
            queue.append((nr, nc))
open(path, "w").write("\n".join("".join("." if (r, c) in seen else "#" for c in range(width)) for r in range(height)) + "\n")
open(starts_path, "w").write(" ".join(f"--start {r},{c}" for r, c in order[:uavs]))
PY
    # shellcheck disable=SC2046
    # A short search: the UAVs fly over each other's cells to get out of the pad.
    plan_into "random-$seed" "$out/fly/random-$seed.txt" --uavs "$seed" --restarts 1 --budget 2000 \
        $(cat "$out/fly/random-$seed.starts")
done
plan_into clock maps/map6.txt --uavs 4 --speed 3 --start-time 2026-12-15T07:30:00Z
plan_into px4 maps/map4.txt --uavs 3 --firmware px4 --end-action rtl
plan_into slow maps/map3.txt --uavs 3 --uav-speed 1 --uav-speed 1/2
# shellcheck disable=SC2046
plan_into one-layer "$out/fly/random-8.txt" --uavs 8 --restarts 1 --budget 2000 --altitude-step 0 \
    $(cat "$out/fly/random-8.starts")
fly[-1]="$out/fly/one-layer:one-layer"
# One layer again, with a separation of 3 epochs: the report counts it in every margin.
plan_into separated maps/map6.txt --uavs 4 --restarts 4 --altitude-step 0 --separation-epochs 3
fly[-1]="$out/fly/separated:one-layer"
"$venv/bin/python" "$here/fly.py" "$cell_size" "${fly[@]}" || status=1
exit "$status"
