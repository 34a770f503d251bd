#!/usr/bin/env bash
# Exports map 6 with 4 UAVs and checks every file with the tools' own parsers
# (pymavlink, the geojson package, shapely, a re-implementation of QGroundControl's
# plan-loader rules, an XML parser); see check_exports.py beside this file.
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

if [[ ! -x "$venv/bin/python" ]] || ! "$venv/bin/python" -c 'import pymavlink, geojson, shapely' 2>/dev/null; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check \
        'pymavlink==2.4.50' 'geojson==3.3.0' 'shapely==2.2.0'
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

"$venv/bin/python" "$here/check_exports.py" "$uavs" "$cell_size" "$out/ga" "$out/waits:holds" \
    --field "$here/field.geojson" "$here/house.geojson" "$out/field"
