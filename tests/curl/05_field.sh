#!/usr/bin/env bash
# A field on the Earth: preview a GeoJSON field with a pond (a hole) and a house (a no-go
# zone), plan it with three UAVs launched from one pad, and download the missions; every
# waypoint must lie inside the field and outside the pond and the house.
source "$(dirname "$0")/lib.sh"

start_server --workers 2

FIELD='{
  "boundary": {"type": "Polygon", "coordinates": [
    [[8.540, 47.390], [8.544, 47.390], [8.544, 47.391], [8.542, 47.391], [8.542, 47.392], [8.540, 47.392], [8.540, 47.390]],
    [[8.5405, 47.3903], [8.5405, 47.3907], [8.5412, 47.3907], [8.5412, 47.3903], [8.5405, 47.3903]]
  ]},
  "no_go": [{"type": "Polygon", "coordinates": [[[8.5425, 47.3903], [8.5432, 47.3903], [8.5432, 47.3907], [8.5425, 47.3907], [8.5425, 47.3903]]]}],
  "margin_m": 2,
  "cell_size_m": 10,
  "rotation_deg": "auto"
}'
LAUNCH='[{"lat": 47.3915, "lon": 8.5410}]'

step "preview the field: its grid, rotation and cell counts"
request POST /v1/fields/preview -H 'content-type: application/json' \
  -d "{\"field\": $FIELD, \"launch\": $LAUNCH, \"uavs\": 3}" > /dev/null
expect_status 200
expect_json 'len(j["starts"])' 3
expect_json 'j["dropped"]["count"]' 0
expect_json 'j["free_cells"] > 250' True
echo "rotation $(json 'j["rotation_deg"]'), $(json 'j["free_cells"]') free cells"

step "a launch point in the house is refused, naming it"
request POST /v1/jobs -H 'content-type: application/json' \
  -d "{\"field\": $FIELD, \"launch\": [{\"lat\": 47.3905, \"lon\": 8.5428}], \"uavs\": 3}" > /dev/null
expect_status 422
expect_json 'j["field"]' 'launch[0]'

step "plan the field with 3 UAVs"
ID="$(submit "{\"field\": $FIELD, \"launch\": $LAUNCH, \"uavs\": 3, \"revisit\": {\"restarts\": 2, \"generations\": 10}, \"label\": \"L field\"}")"
echo "job $ID"
expect_json 'len(j["request"]["map"]["rows"]) > 0' True
expect_json 'len(j["request"]["starts"])' 3
wait_status "$ID" succeeded failed cancelled
expect_json 'j["status"]' succeeded
expect_json 'j["result"]["covered"]' True
check_plan

step "download the missions"
request GET "/v1/jobs/$ID/plan.geojson" > "$WORK/plan.geojson"
expect_status 200
for uav in 0 1 2; do
  request GET "/v1/jobs/$ID/uavs/$uav/mission.plan" > "$WORK/uav-$uav.plan"
  expect_status 200
  request GET "/v1/jobs/$ID/uavs/$uav/mission.waypoints" > "$WORK/uav-$uav.waypoints"
  expect_status 200
done

step "or all of them in one ZIP, with the KML and a manifest"
request GET "/v1/jobs/$ID/missions.zip" >/dev/null
expect_status 200
[[ "$(header content-type)" == "application/zip" ]] || fail "missions.zip is $(header content-type)"
python3 - "$WORK/body" <<'PY' || fail "missions.zip does not hold every UAV's files"
import json, sys, zipfile

archive = zipfile.ZipFile(sys.argv[1])
names = set(archive.namelist())
expected = {"manifest.json", "plan.geojson", "plan.kml"} | {f"uav-{u}.{ext}" for u in range(3) for ext in ("plan", "waypoints")}
assert names == expected, sorted(names)
manifest = json.loads(archive.read("manifest.json"))
assert [u["uav"] for u in manifest["uavs"]] == [0, 1, 2], manifest
assert len({u["altitude_m"] for u in manifest["uavs"]}) == 3, "each UAV on its own layer"
print(f"{len(names)} files, flight times {[u['flight_time_s'] for u in manifest['uavs']]} s")
PY

step "every waypoint lies inside the field and outside the pond and the house"
python3 - "$WORK" <<'PY' || fail "a waypoint lies outside the field or in a no-go zone"
import json, sys, pathlib

work = pathlib.Path(sys.argv[1])
field = [(8.540, 47.390), (8.544, 47.390), (8.544, 47.391), (8.542, 47.391), (8.542, 47.392), (8.540, 47.392)]
pond = [(8.5405, 47.3903), (8.5405, 47.3907), (8.5412, 47.3907), (8.5412, 47.3903)]
house = [(8.5425, 47.3903), (8.5432, 47.3903), (8.5432, 47.3907), (8.5425, 47.3907)]

def inside(ring, lon, lat):
    odd = False
    for (x1, y1), (x2, y2) in zip(ring, ring[1:] + ring[:1]):
        if (y1 > lat) != (y2 > lat) and lon < x1 + (lat - y1) * (x2 - x1) / (y2 - y1):
            odd = not odd
    return odd

points = []
for feature in json.load(open(work / "plan.geojson"))["features"]:
    geometry = feature["geometry"]
    if geometry["type"] == "Point":
        points.append(tuple(geometry["coordinates"][:2]))
    elif geometry["type"] == "LineString":
        points.extend(tuple(p[:2]) for p in geometry["coordinates"])
for uav in range(3):
    plan = json.load(open(work / f"uav-{uav}.plan"))
    for item in plan["mission"]["items"]:
        lat, lon = item["params"][4], item["params"][5]
        if lat or lon:
            points.append((lon, lat))
    for line in (work / f"uav-{uav}.waypoints").read_text().splitlines()[1:]:
        columns = line.split("\t")
        lat, lon = float(columns[8]), float(columns[9])
        if lat or lon:
            points.append((lon, lat))
bad = [p for p in points if not inside(field, *p) or inside(pond, *p) or inside(house, *p)]
print(f"{len(points)} waypoints checked, {len(bad)} misplaced")
sys.exit(1 if bad or len(points) < 10 else 0)
PY

stop_server
echo "field walkthrough ok"
