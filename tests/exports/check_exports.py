"""Checks gaswarm's exports with the tools' own parsers.

Usage: python check_exports.py UAVS CELL_SIZE_M DIR[:holds]... [--field FIELD NO_GO DIR]
Each DIR holds what `gaswarm plan|export ... --export DIR` wrote, plus the plan JSON as
plan.json; `:holds` says the plan has waits, so some waypoint must carry a hold time.
`--field` checks the exports of `gaswarm plan --field FIELD --no-go NO_GO` in DIR: with
shapely, every waypoint of every file lies inside the field and outside its holes and the
no-go zone.

- uav-N.waypoints: pymavlink's MAVWPLoader reads it (and QGC's stricter rule holds:
  exactly 12 tab-separated fields per line);
- plan.geojson: the `geojson` package's validator accepts it, shapely finds every geometry
  valid and every exterior ring counter-clockwise, positions are [lon, lat];
- uav-N.plan: a re-implementation of QGroundControl's required-key rules
  (MissionController::_loadJsonMissionFileV2, MissionItem::load) and of Mission Planner's
  declared types (MissionFile.cs: integer speeds, params without null for ArduPilot);
- the item sequence: take-off first, then the speed, waypoints, the end action last; each UAV
  at its own altitude; a geofence with an inclusion polygon around every waypoint;
- plan.svg: parses as XML with an <svg> root;
- plan.kml: fastkml reads a gx:Track per UAV at its altitude, with the GeoJSON's positions
  and the plan's time at each; the GeoJSON tracks carry a time per position and start and
  end points;
- and the formats agree: same waypoints in .plan and .waypoints, and flying each route at
  the cruise speed with its hold times takes the plan's epochs.

Prints one line per check and finally "N passed, M failed"; exits 1 on any failure.
"""

import json
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import geojson
import shapely.geometry
from fastkml import kml as fastkml
import shapely.ops
import shapely.validation
from pymavlink import mavutil, mavwp

UAVS = int(sys.argv[1])
CELL_SIZE_M = float(sys.argv[2])
results = []
label = ""  # the folder being checked, before each check's name


def check(name):
    """Runs the decorated function as a named check and records the outcome."""

    def run(fn):
        try:
            fn()
        except Exception as err:  # noqa: BLE001 - any failure is a failed check
            results.append(False)
            print(f"FAIL {label}/{name}: {type(err).__name__}: {err}")
        else:
            results.append(True)
            print(f"ok   {label}/{name}")
        return fn

    return run


def require(condition, message):
    if not condition:
        raise AssertionError(message)


def metres(a, b):
    """Haversine distance in metres; plenty for 10 m legs."""
    lat1, lon1, lat2, lon2 = map(math.radians, (a[0], a[1], b[0], b[1]))
    h = math.sin((lat2 - lat1) / 2) ** 2 + math.cos(lat1) * math.cos(lat2) * math.sin((lon2 - lon1) / 2) ** 2
    return 2 * 6371008.8 * math.asin(math.sqrt(h))


def load_qgc_plan(path):
    """QGC's loader rules, raising on the first key it would reject."""
    plan = json.loads(path.read_text())
    require(plan.get("fileType") == "Plan", "fileType must be Plan")
    require(isinstance(plan.get("version"), int) and plan["version"] == 1, "version must be 1")
    require(isinstance(plan.get("groundStation"), str), "groundStation is a string")
    mission = plan.get("mission")
    require(isinstance(mission, dict), "mission object is required")
    require(mission.get("version") in (1, 2), "mission.version must be 1 or 2")
    require(isinstance(mission.get("firmwareType"), int), "mission.firmwareType is required")
    require(mission.get("firmwareType") in (0, 3, 12), "firmwareType is a MAV_AUTOPILOT")
    for key in ("cruiseSpeed", "hoverSpeed"):
        require(isinstance(mission.get(key), (int, float)) and mission[key] > 0, f"{key} > 0")
        # Mission Planner declares them int: a fraction would fail its Newtonsoft.Json reader.
        require(isinstance(mission[key], int), f"{key} is an integer for Mission Planner")
    home = mission.get("plannedHomePosition")
    require(isinstance(home, list) and len(home) == 3, "plannedHomePosition is [lat, lon, alt]")
    require(all(isinstance(x, (int, float)) for x in home), "plannedHomePosition holds numbers")
    items = mission.get("items")
    require(isinstance(items, list) and items, "mission.items is a non-empty array")
    for idx, item in enumerate(items):
        where = f"items[{idx}]"
        require(item.get("type") == "SimpleItem", f"{where}.type")
        for key in ("frame", "command"):
            require(isinstance(item.get(key), int), f"{where}.{key} is an integer")
        require(isinstance(item.get("autoContinue"), bool), f"{where}.autoContinue is a bool")
        params = item.get("params")
        require(isinstance(params, list) and len(params) == 7, f"{where}.params has 7 entries")
        require(all(p is None or isinstance(p, (int, float)) for p in params), f"{where}.params are numbers or null")
        require(item.get("doJumpId") == idx + 1, f"{where}.doJumpId counts from 1")
        if mission["firmwareType"] == 3:
            require(all(p is not None for p in params), f"{where}.params: Mission Planner reads no null")
        if item["frame"] == 3 and item["command"] != 20:
            require(-90 <= params[4] <= 90 and -180 <= params[5] <= 180, f"{where} lat/lon in range")
    fence = plan.get("geoFence")
    require(isinstance(fence, dict) and fence.get("version") == 2, "geoFence.version is 2")
    require(fence.get("circles") == [], "no fence circles")
    for idx, polygon in enumerate(fence.get("polygons", [])):
        require(isinstance(polygon.get("inclusion"), bool) and polygon.get("version") == 1, f"fence polygon {idx} keys")
        ring = polygon.get("polygon")
        require(isinstance(ring, list) and len(ring) >= 3, f"fence polygon {idx} has 3 or more vertices")
        require(all(len(p) == 2 and -90 <= p[0] <= 90 for p in ring), f"fence polygon {idx} is [lat, lon] pairs")
    rally = plan.get("rallyPoints")
    require(isinstance(rally, dict) and rally.get("version") == 2 and rally.get("points") == [], "rallyPoints")
    return plan


def waypoint_items(plan):
    """The NAV_WAYPOINT items of a .plan."""
    return [item for item in plan["mission"]["items"] if item["command"] == 16]


def check_sequence(plan):
    """Take-off first, the speed next, then waypoints, the end action last."""
    items = plan["mission"]["items"]
    commands = [item["command"] for item in items]
    require(commands[0] == 22, f"take-off first: {commands}")
    require(commands[1] == 178 and items[1]["params"][1] > 0, f"then DO_CHANGE_SPEED: {commands}")
    require(commands[-1] in (20, 21, 17), f"an end action last: {commands}")
    require(16 in commands, "waypoints")
    first_wp, last_wp = commands.index(16), len(commands) - 1 - commands[::-1].index(16)
    require(all(c in (16, 206) for c in commands[first_wp:last_wp + 1]), f"only waypoints and camera between: {commands}")
    require(all(c in (178, 205, 93) for c in commands[1:first_wp]), f"only set-up before the waypoints: {commands}")
    altitude = items[0]["params"][6]
    require(all(abs(it["params"][6] - altitude) < 1e-6 for it in waypoint_items(plan)), "waypoints at the take-off altitude")
    return altitude


def check_dir(DIR, expect_holds):
    """Runs every check on one export folder."""
    plan_json = json.loads((DIR / "plan.json").read_text())
    qgc_plans = {}
    wpl_loaders = {}

    for uav in range(UAVS):

        @check(f"uav-{uav}.plan passes QGC's required-key rules")
        def _():
            qgc_plans[uav] = load_qgc_plan(DIR / f"uav-{uav}.plan")

        @check(f"uav-{uav}.waypoints loads in pymavlink and keeps QGC's 12 tab fields")
        def _():
            path = DIR / f"uav-{uav}.waypoints"
            lines = path.read_text().splitlines()
            require(lines[0] == "QGC WPL 110", "header line")
            for number, line in enumerate(lines[1:], start=2):
                require(len(line.split("\t")) == 12, f"line {number} has {len(line.split(chr(9)))} tab fields")
            loader = mavwp.MAVWPLoader()
            count = loader.load(str(path))
            require(count == len(lines) - 1, f"pymavlink read {count} of {len(lines) - 1} rows")
            home = loader.wp(0)
            require(home.seq == 0 and home.current == 1 and home.frame == 0, "row 0 is home")
            require(loader.wp(1).command == mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, "row 1 is the take-off")
            require(loader.wp(2).command == mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED, "row 2 sets the speed")
            for seq in range(1, count):
                wp = loader.wp(seq)
                require(wp.seq == seq, f"row {seq} sequence")
                require(wp.autocontinue == 1, f"row {seq} autocontinue")
                if wp.command == mavutil.mavlink.MAV_CMD_NAV_WAYPOINT:
                    require(wp.frame == mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT and wp.z > 0, f"row {seq} frame 3, above home")
            wpl_loaders[uav] = loader

        @check(f"uav-{uav}: .plan and .waypoints carry the same waypoints and home")
        def _():
            plan, loader = qgc_plans[uav], wpl_loaders[uav]
            items = plan["mission"]["items"]
            require(len(items) == loader.count() - 1, f"{len(items)} items vs {loader.count() - 1} rows")
            for item, seq in zip(items, range(1, loader.count())):
                wp = loader.wp(seq)
                p = item["params"]
                require(item["command"] == wp.command and item["frame"] == wp.frame, f"row {seq} command and frame")
                require(abs(p[4] - wp.x) < 2e-7 and abs(p[5] - wp.y) < 2e-7, f"row {seq} position")
                require(abs(p[0] - wp.param1) < 1e-6 and abs(p[6] - wp.z) < 1e-6, f"row {seq} hold/alt")
            home = plan["mission"]["plannedHomePosition"]
            require(abs(home[0] - loader.wp(0).x) < 2e-7 and abs(home[1] - loader.wp(0).y) < 2e-7, "home")

        @check(f"uav-{uav}: take-off first, speed set, end action last, geofence around it")
        def _():
            plan = qgc_plans[uav]
            check_sequence(plan)
            fences = [shapely.geometry.Polygon([(lon, lat) for lat, lon in p["polygon"]]) for p in plan["geoFence"]["polygons"] if p["inclusion"]]
            exclusions = [shapely.geometry.Polygon([(lon, lat) for lat, lon in p["polygon"]]) for p in plan["geoFence"]["polygons"] if not p["inclusion"]]
            require(len(fences) == 1 and fences[0].is_valid, "one valid inclusion polygon")
            for item in waypoint_items(plan):
                point = shapely.geometry.Point(item["params"][5], item["params"][4])
                require(fences[0].contains(point), f"waypoint {item['params'][4:6]} inside the fence")
                require(not any(e.contains(point) for e in exclusions), "waypoint outside the exclusions")

        @check(f"uav-{uav}: flying the route with its holds takes the plan's epochs")
        def _():
            mission = qgc_plans[uav]["mission"]
            # The UAV's own ground speed, from DO_CHANGE_SPEED (the plan's speed 1).
            speed = mission["items"][1]["params"][1]
            items = waypoint_items(qgc_plans[uav])
            cells = next(p for p in plan_json["paths"] if p["uav"] == uav)["cells"]
            moves = [i for i in range(1, len(cells)) if cells[i] != cells[i - 1]]
            last_move_epoch = moves[-1] if moves else 0
            epoch_s = CELL_SIZE_M / speed
            positions = [(it["params"][4], it["params"][5]) for it in items]
            legs_m = sum(metres(a, b) for a, b in zip(positions, positions[1:]))
            # Each move is one cell; the spherical distance is within 0.5 % of the ellipsoid's.
            require(abs(legs_m - len(moves) * CELL_SIZE_M) <= 0.005 * max(legs_m, 1), f"legs {legs_m:.1f} m for {len(moves)} moves")
            # The first waypoint may also hold for the climb of the UAVs beside it (the
            # `gaswarm` member says how long); the rest follows the plan's waits.
            climb_s = qgc_plans[uav]["gaswarm"]["climb_hold_s"]
            require(climb_s >= 0 and items[0]["params"][0] >= climb_s, f"climb hold {climb_s} s")
            holds_s = sum(it["params"][0] for it in items) - climb_s
            waits_s = (last_move_epoch - len(moves)) * epoch_s
            # ArduPilot's whole-second holds are rounded up from what is still owed: never early,
            # late by under a second.
            late_s = holds_s - waits_s
            require(-1e-6 < late_s < 1.0, f"holds {holds_s} s, waits before the last move {waits_s} s")
            flown_s = len(moves) * epoch_s + holds_s
            require(-1e-6 < flown_s - last_move_epoch * epoch_s < 1.0, "in step with the plan")

    @check("every UAV flies at its own altitude")
    def _():
        altitudes = [check_sequence(plan) for plan in qgc_plans.values()]
        require(len(set(altitudes)) == len(altitudes), f"altitudes {altitudes}")


    @check("plan.geojson is valid GeoJSON (geojson package)")
    def _():
        collection = geojson.loads((DIR / "plan.geojson").read_text())
        require(collection.type == "FeatureCollection", "a FeatureCollection")
        require(collection.is_valid, f"errors: {collection.errors()}")
        require(not collection.errors(), f"errors: {collection.errors()}")


    @check("plan.geojson geometries are valid (shapely), rings CCW, UAV lines lon/lat")
    def _():
        data = json.loads((DIR / "plan.geojson").read_text())
        uav_features = [f for f in data["features"] if f["properties"].get("role") == "track"]
        require(len(uav_features) == UAVS, f"{len(uav_features)} UAV features")
        require(all(f["geometry"]["type"] in ("LineString", "Point") for f in uav_features), "lines or points")
        polygons = []
        for feature in data["features"]:
            shape = shapely.geometry.shape(feature["geometry"])
            require(shape.is_valid, f"{feature['id']} is invalid: {shapely.validation.explain_validity(shape)}")
            if feature["geometry"]["type"] == "Polygon":
                require(shape.exterior.is_ccw, f"{feature['id']} exterior ring is clockwise")
                polygons.append(shape)
        # The rectangles tile the grid without overlap. Positions are rounded to 1e-7 degrees
        # (about 1 cm), so where a corner meets the middle of another rectangle's edge they may
        # overlap by a sliver of about 0.1 % of a 10 m cell; anything bigger is a real overlap.
        smallest = min(p.area for p in polygons)
        worst = max(
            (a.intersection(b).area for i, a in enumerate(polygons) for b in polygons[i + 1 :]),
            default=0.0,
        )
        require(worst < 0.01 * smallest, f"rectangles overlap by {worst / smallest:.1%} of a cell")
        total = sum(p.area for p in polygons)
        union = shapely.union_all(polygons)
        require(abs(union.area - total) < 1e-3 * total, "the rectangles' union is their sum")
        cells = sum(f["properties"]["cells"] for f in data["features"] if f["geometry"]["type"] == "Polygon")
        require(cells == 81, f"map 6 has 81 cells, polygons hold {cells}")
        west, south, east, north = data["bbox"]
        for feature in uav_features:
            coords = feature["geometry"]["coordinates"]
            coords = [coords] if feature["geometry"]["type"] == "Point" else coords
            for lon, lat in coords:
                require(west <= lon <= east and south <= lat <= north, "inside the bbox")
            # Longitude first: the script places map 6 near (47.398 N, 8.546 E).
            require(all(abs(lon - 8.546) < 0.01 and abs(lat - 47.398) < 0.01 for lon, lat in coords), "lon/lat order")

    @check("plan.geojson tracks carry a time per position, and start and end points")
    def _():
        data = json.loads((DIR / "plan.geojson").read_text())
        tracks = [f for f in data["features"] if f["properties"].get("role") == "track"]
        for track in tracks:
            coords = track["geometry"]["coordinates"]
            coords = [coords] if track["geometry"]["type"] == "Point" else coords
            seconds = track["properties"]["coord_seconds"]
            require(len(seconds) == len(coords), f"{len(seconds)} times for {len(coords)} positions")
            require(all(a <= b for a, b in zip(seconds, seconds[1:])), "times never go back")
        for role in ("start", "end"):
            require(sum(f["properties"].get("role") == role for f in data["features"]) == UAVS, f"{role} points")
        require(isinstance(data.get("flight", {}).get("warnings"), list), "the drift report's warnings")

    @check("plan.kml: fastkml reads a gx:Track per UAV with the GeoJSON's positions, times and the UAV's altitude")
    def _():
        document = fastkml.KML.parse(str(DIR / "plan.kml")).features[0]
        placemarks = list(document.features)
        require(len(placemarks) == UAVS, f"{len(placemarks)} placemarks")
        data = json.loads((DIR / "plan.geojson").read_text())
        tracks = {f["properties"]["uav"]: f for f in data["features"] if f["properties"].get("role") == "track"}
        for uav, placemark in enumerate(placemarks):
            items = placemark.kml_geometry.track_items
            feature = tracks[uav]
            coords = feature["geometry"]["coordinates"]
            coords = [coords] if feature["geometry"]["type"] == "Point" else coords
            require(len(items) == len(coords), f"UAV {uav}: {len(items)} track points for {len(coords)}")
            first = items[0].when.dt
            for item, (lon, lat), second in zip(items, coords, feature["properties"]["coord_seconds"]):
                require(abs(item.coord.x - lon) < 1e-9 and abs(item.coord.y - lat) < 1e-9, f"UAV {uav} position")
                require(abs(item.coord.z - feature["properties"]["altitude_m"]) < 1e-9, f"UAV {uav} altitude")
                require(abs((item.when.dt - first).total_seconds() - second) < 1e-3, f"UAV {uav} time")
            if uav in qgc_plans:
                takeoff = qgc_plans[uav]["mission"]["items"][0]["params"][6]
                require(abs(takeoff - feature["properties"]["altitude_m"]) < 1e-9, "the .plan's altitude")

    @check("plan.svg parses as XML with an <svg> root")
    def _():
        root = ET.parse(DIR / "plan.svg").getroot()
        require(root.tag == "{http://www.w3.org/2000/svg}svg", f"root is {root.tag}")
        starts = [e for e in root.iter() if e.get("class") == "start"]
        require(len(starts) == UAVS, f"{len(starts)} start markers")

    if expect_holds:

        @check("some waypoint holds, in both formats")
        def _():
            holds = [it["params"][0] for plan in qgc_plans.values() for it in waypoint_items(plan)]
            rows = [loader.wp(seq).param1 for loader in wpl_loaders.values() for seq in range(1, loader.count()) if loader.wp(seq).command == 16]
            require(any(h > 0 for h in holds) and any(h > 0 for h in rows), "no hold time anywhere")


def shape_of(path):
    """The union of the polygons of a GeoJSON file (a geometry, Feature or FeatureCollection)."""
    data = json.loads(Path(path).read_text())
    features = data["features"] if data["type"] == "FeatureCollection" else [data]
    geometries = [f["geometry"] if f["type"] == "Feature" else f for f in features]
    return shapely.ops.unary_union([shapely.geometry.shape(g) for g in geometries])


def check_field(field_path, no_go_path, DIR):
    """Every waypoint of every export in DIR lies inside the field and outside every no-go zone."""
    field = shape_of(field_path)
    no_go = shape_of(no_go_path)
    points = {}

    @check("the field's exports load")
    def _():
        for feature in json.loads((DIR / "plan.geojson").read_text())["features"]:
            geometry = feature["geometry"]
            if geometry["type"] == "Point":
                points.setdefault("plan.geojson", []).append(tuple(geometry["coordinates"][:2]))
            elif geometry["type"] == "LineString":
                points.setdefault("plan.geojson", []).extend(tuple(p[:2]) for p in geometry["coordinates"])
        for path in sorted(DIR.glob("uav-*.plan")):
            plan = json.loads(path.read_text())
            for item in plan["mission"]["items"]:
                lat, lon = item["params"][4], item["params"][5]
                if item["frame"] == 3 and (lat or lon):
                    points.setdefault(path.name, []).append((lon, lat))
        for path in sorted(DIR.glob("uav-*.waypoints")):
            loader = mavwp.MAVWPLoader()
            for seq in range(loader.load(str(path))):
                wp = loader.wp(seq)
                if wp.frame in (0, 3) and (wp.x or wp.y):
                    points.setdefault(path.name, []).append((wp.y, wp.x))
        require(len(points) >= 3, f"exports found: {sorted(points)}")

    @check("every waypoint lies inside the field and outside its holes and the no-go zone")
    def _():
        for name, coords in points.items():
            for lon, lat in coords:
                point = shapely.geometry.Point(lon, lat)
                require(field.contains(point), f"{name}: [{lon}, {lat}] is outside the field")
                require(not no_go.intersects(point), f"{name}: [{lon}, {lat}] is in the no-go zone")


args = sys.argv[3:]
fields = []
while "--field" in args:
    at = args.index("--field")
    fields.append(args[at + 1 : at + 4])
    del args[at : at + 4]
for arg in args:
    folder, _, flag = arg.partition(":")
    label = Path(folder).name
    check_dir(Path(folder), flag == "holds")
for field_path, no_go_path, folder in fields:
    label = Path(folder).name
    check_field(field_path, no_go_path, Path(folder))

passed = sum(results)
failed = len(results) - passed
print(f"{passed} passed, {failed} failed")
sys.exit(1 if failed else 0)
