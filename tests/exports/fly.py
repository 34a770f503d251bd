"""Flies every UAV's exported mission through a simple kinematic model and checks that no two
UAVs at the same altitude come within one cell of each other at the same time.

Usage: python fly.py CELL_SIZE_M DIR[:one-layer]...
Each DIR holds what `gaswarm plan ... --export DIR` wrote. The missions are read back from
the files, never from the plan: the `.plan` with json (items, firmware, the `gaswarm`
member's drift warning), the `.waypoints` with pymavlink, and the two must agree.

The model (ArduCopter's defaults): take-off straight up at 2.5 m/s (WPNAV_SPEED_UP); with a
NAV_DELAY, a wait until the common start, else the route starts at once; each leg flown
with 2.5 m/s^2 acceleration and braking (WPNAV_ACCEL) up to the DO_CHANGE_SPEED speed,
stopping at every waypoint (more drift than ArduCopter's rounded corners); the hold as the
firmware keeps it (ArduPilot: whole seconds, truncated as AP_Mission stores them; PX4: as
written); then the end action (NAV_LAND: straight down at 1.5 m/s, WPNAV_SPEED_DN; RTL: home
at the altitude, then down; loiter: hover). UAVs without a common start are started by hand
up to 5 s apart; with one, within a second, and they wait for it in the air.

With the defaults (`DIR`), the check is that no two UAVs within 1 m of altitude come closer
than one cell horizontally, at any time step of 0.1 s until the last one has landed.
With `DIR:one-layer` (every UAV at one altitude), meeting is possible, and the check is that
the drift report warned: every pair that meets in the model has a `drift_warning` on both.

Prints one line per check and finally "N passed, M failed"; exits 1 on any failure.
"""

import json
import math
import sys
from pathlib import Path

from pymavlink import mavwp

CELL_SIZE_M = float(sys.argv[1])
ACCEL = 2.5
CLIMB = 2.5
DESCENT = 1.5
DT = 0.1
SAME_ALTITUDE_M = 1.0
results = []


def check(name, fn):
    try:
        fn()
    except Exception as err:  # noqa: BLE001 - any failure is a failed check
        results.append(False)
        print(f"FAIL {name}: {type(err).__name__}: {err}")
    else:
        results.append(True)
        print(f"ok   {name}")


def require(condition, message):
    if not condition:
        raise AssertionError(message)


def local(lat, lon, lat0, lon0):
    """East and north metres from (lat0, lon0) with the WGS 84 radii of curvature there;
    over a few hundred metres its error is well under a millimetre per metre."""
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    s = math.sin(math.radians(lat0))
    w = 1 - e2 * s * s
    meridian = a * (1 - e2) / w**1.5
    prime = a / math.sqrt(w)
    return (math.radians(lon - lon0) * prime * math.cos(math.radians(lat0)), math.radians(lat - lat0) * meridian)


def read_mission(plan_path, wpl_path):
    """The items of a .plan, checked against the .waypoints rows read by pymavlink."""
    plan = json.loads(plan_path.read_text())
    items = plan["mission"]["items"]
    loader = mavwp.MAVWPLoader()
    count = loader.load(str(wpl_path))
    require(count == len(items) + 1, f"{wpl_path.name}: {count} rows for {len(items)} items")
    rows = []
    for seq, item in enumerate(items, start=1):
        wp = loader.wp(seq)
        params = [0.0 if p is None else p for p in item["params"]]
        require(wp.command == item["command"], f"{wpl_path.name} row {seq} command")
        require(abs(wp.param1 - params[0]) < 1e-6 and abs(wp.z - params[6]) < 1e-6, f"row {seq} hold/alt")
        require(abs(wp.x - params[4]) < 2e-7 and abs(wp.y - params[5]) < 2e-7, f"row {seq} position")
        rows.append((wp.command, wp.param1, wp.param2, wp.param3, wp.param4, wp.x, wp.y, wp.z))
    firmware = plan["mission"]["firmwareType"]
    home = plan["mission"]["plannedHomePosition"]
    return plan, rows, firmware, home


def leg_time(distance, speed):
    """Time to fly `distance` from rest to rest with acceleration ACCEL and top speed `speed`."""
    if distance <= 0:
        return 0.0
    ramp = speed * speed / ACCEL  # distance to reach full speed and stop again
    if distance >= ramp:
        return distance / speed + speed / ACCEL
    return 2 * math.sqrt(distance / ACCEL)


def leg_position(distance, speed, t):
    """Distance covered after `t` seconds of a rest-to-rest leg."""
    total = leg_time(distance, speed)
    if t >= total:
        return distance
    ramp = speed * speed / ACCEL
    top = speed if distance >= ramp else math.sqrt(distance * ACCEL)
    t_acc = top / ACCEL
    if t <= t_acc:
        return 0.5 * ACCEL * t * t
    cruise_t = total - 2 * t_acc
    if t <= t_acc + cruise_t:
        return 0.5 * top * t_acc + top * (t - t_acc)
    back = total - t
    return distance - 0.5 * ACCEL * back * back


def segments(rows, firmware, origin, start_clock, take_off_s):
    """The flight as (t0, t1, from xyz, to xyz, kind) pieces from its take-off at `take_off_s`;
    kind "leg" uses the leg profile. `start_clock` is the UTC second of the day at time 0."""
    pieces = []
    t = take_off_s
    pos = None
    speed = None
    for command, p1, p2, p3, p4, x, y, z in rows:
        if command == 22:  # take-off straight up at the start
            pos = (*local(x, y, *origin), 0.0)
            launch = pos
            pieces.append((0.0, t, pos, pos, "ground"))
            top = (pos[0], pos[1], z)
            climb = z / CLIMB
            pieces.append((t, t + climb, pos, top, "line"))
            t += climb
            pos = top
        elif command == 178:
            speed = p2
        elif command == 93:  # wait for the UTC time of day p2:p3:p4
            until = p2 * 3600 + p3 * 60 + p4 - start_clock
            if until > t:
                pieces.append((t, until, pos, pos, "line"))
                t = until
        elif command == 16:
            target = (*local(x, y, *origin), z)
            distance = math.dist(pos[:2], target[:2])
            duration = leg_time(distance, speed)
            pieces.append((t, t + duration, pos, target, "leg", distance, speed))
            t += duration
            pos = target
            hold = math.floor(p1 + 1e-9) if firmware == 3 else p1
            if hold > 0:
                pieces.append((t, t + hold, pos, pos, "line"))
                t += hold
        elif command == 21:  # land straight down
            down = (pos[0], pos[1], 0.0)
            duration = pos[2] / DESCENT
            pieces.append((t, t + duration, pos, down, "line"))
            t += duration
            pos = down
        elif command == 20:  # home at this altitude, then down
            home = (launch[0], launch[1], pos[2])
            distance = math.dist(pos[:2], home[:2])
            duration = leg_time(distance, speed)
            pieces.append((t, t + duration, pos, home, "leg", distance, speed))
            t += duration
            pieces.append((t, t + pos[2] / DESCENT, home, launch, "line"))
            t += pos[2] / DESCENT
            pos = launch
    return pieces, t, pos


def position_at(pieces, end_pos, t):
    for piece in pieces:
        t0, t1, a, b, kind = piece[:5]
        if t < t0:
            return a
        if t <= t1:
            if t1 <= t0:
                return b
            if kind == "leg":
                distance, speed = piece[5], piece[6]
                s = leg_position(distance, speed, t - t0) / distance if distance > 0 else 1.0
            else:
                s = (t - t0) / (t1 - t0)
            return tuple(a[i] + (b[i] - a[i]) * s for i in range(3))
    return end_pos


def fly_dir(DIR, one_layer):
    plans = sorted(DIR.glob("uav-*.plan"), key=lambda p: int(p.stem.split("-")[1]))
    missions = []

    def load():
        for plan_path in plans:
            missions.append(read_mission(plan_path, plan_path.with_suffix(".waypoints")))
        require(len(missions) >= 2, f"{len(missions)} missions")

    check(f"{DIR.name}: the missions read back from .plan (json) and .waypoints (pymavlink) agree", load)
    if not missions:
        return
    origin = tuple(missions[0][3][:2])
    # With NAV_DELAY, every UAV takes off within a second of time 0 and waits for the clock
    # time, which comes after the highest one's climb; without it, the operator starts them by
    # hand up to 5 s apart (deterministic offsets, so runs repeat).
    delays = [next((r for r in rows if r[0] == 93), None) for _, rows, _, _ in missions]
    start_clock = 0.0
    spread = 5.0
    if all(delays):
        first = min(d[2] * 3600 + d[3] * 60 + d[4] for d in delays)
        highest = max(rows[0][7] for _, rows, _, _ in missions)
        start_clock = first - highest / CLIMB - 2.0
        spread = 1.0
    flights = [
        segments(rows, firmware, origin, start_clock, (k * 0.618 % 1.0) * spread)
        for k, (_, rows, firmware, _) in enumerate(missions)
    ]
    horizon = max(end for _, end, _ in flights)
    meetings = {}
    closest = math.inf

    def fly():
        nonlocal closest
        steps = int(horizon / DT) + 2
        for step in range(steps):
            t = step * DT
            positions = [position_at(pieces, end_pos, t) for pieces, _, end_pos in flights]
            for i in range(len(positions)):
                for j in range(i + 1, len(positions)):
                    a, b = positions[i], positions[j]
                    if a[2] <= 0.0 or b[2] <= 0.0:
                        continue  # on the ground, at distinct cells
                    if abs(a[2] - b[2]) >= SAME_ALTITUDE_M:
                        continue
                    gap = math.dist(a[:2], b[:2])
                    closest = min(closest, gap)
                    # Positions are rounded to 1e-7 degrees (about 1 cm): UAVs in neighbouring
                    # cells are one cell apart to within 2 cm.
                    if gap < CELL_SIZE_M - 0.02:
                        meetings.setdefault((i, j), t)
        if not one_layer:
            require(not meetings, "within one cell at the same altitude: " + ", ".join(
                f"UAVs {i} and {j} at {t:.1f} s" for (i, j), t in sorted(meetings.items())[:5]))

    check(f"{DIR.name}: flown with acceleration and the firmware's holds, no two UAVs at one altitude within a cell ({len(missions)} UAVs, {horizon:.0f} s)", fly)
    print(f"     {DIR.name}: closest approach at one altitude {closest:.2f} m, {len(meetings)} pairs within a cell")
    if one_layer:

        def warned():
            for (i, j), t in meetings.items():
                for k in (i, j):
                    require(missions[k][0]["gaswarm"]["drift_warning"], f"UAVs {i} and {j} meet at {t:.1f} s, UAV {k} has no drift warning")

        check(f"{DIR.name}: every pair that meets on one layer was warned of by the drift report", warned)


for arg in sys.argv[2:]:
    folder, _, flag = arg.partition(":")
    fly_dir(Path(folder), flag == "one-layer")

passed = sum(results)
failed = len(results) - passed
print(f"{passed} passed, {failed} failed")
sys.exit(1 if failed else 0)
