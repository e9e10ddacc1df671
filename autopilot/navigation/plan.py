"""Plans (pure): validation of mission, fence and rally items, the plan id, and position helpers for the navigator.

A plan item is a :class:`~autopilot.core.topics.MissionItem`, exactly as MISSION_ITEM_INT carries it: params 1–4
as floats, ``x``/``y`` as degE7 latitude/longitude in the global frames (raw param5/param6 in MAV_FRAME_MISSION),
``z`` as the altitude [m] or param7. ``x == y == UNSET_INT`` (INT32_MAX, the MAVLink "no value" for an integer
field, NaN in the float messages) places an item at the vehicle's current position where that is allowed.

What this vehicle accepts (results are MAV_MISSION_RESULT codes):

* mission (type 0): NAV_WAYPOINT 16, NAV_LOITER_UNLIM 17, NAV_LOITER_TIME 19, NAV_RETURN_TO_LAUNCH 20, NAV_LAND 21,
  NAV_TAKEOFF 22, NAV_DELAY 93, CONDITION_DELAY 112, CONDITION_YAW 115 (PX4 rejects it; this vehicle flies it),
  DO_JUMP 177, DO_CHANGE_SPEED 178, DO_SET_HOME 179, DO_SET_ROI_LOCATION 195 and DO_SET_ROI_NONE 197 (the vehicle
  yaws toward the ROI). The camera and gimbal items that MAVSDK generates (IMAGE_START/STOP_CAPTURE 2000/2001,
  VIDEO_START/STOP_CAPTURE 2500/2501, DO_SET_CAM_TRIGG_DIST 206, DO_GIMBAL_MANAGER_PITCHYAW 1000,
  DO_GIMBAL_MANAGER_CONFIGURE 1001) are accepted unchecked, stored and returned on download, and **ignored in
  flight**: this vehicle has no camera and no gimbal.
* fence (type 1): polygon vertices 5001 (inclusion) / 5002 (exclusion) with param1 = the polygon's vertex count
  (3..64 once rounded to the nearest integer, the same on each of its consecutive vertices; stored rounded; a
  malformed polygon is MAV_MISSION_INVALID, as PX4), circles 5003 / 5004 with param1 = radius [m] ≥ 0 (0 is
  MAVSDK's "no circle" placeholder, which PX4 accepts: stored and returned, it fences nothing), the return point
  5000. param3 of a fence item is its **fence level** (docs/geofence-contingency.md §3): 0 the emergency geofence,
  1 a contingency geofence area, NaN (not set) 0, stored as 0; any other value is INVALID_PARAM3, and the vertices
  of one polygon share one level (else INVALID). Each level holds 64 points (a polygon vertex, a circle; the return
  point is an emergency point): more is NO_SPACE, as is a plan of more than 128 items.
* rally (type 2): NAV_RALLY_POINT 5100.

Anything else is UNSUPPORTED (3); a fence or rally command in a mission (or a mission command in a fence or rally
plan) is ERROR (1); a positional item needs a global frame (GLOBAL 0, GLOBAL_RELATIVE_ALT 3, GLOBAL_INT 5,
GLOBAL_RELATIVE_ALT_INT 6), a non-positional one may also use MISSION 2 (else UNSUPPORTED_FRAME 2); a missing (NaN)
or out-of-range value is INVALID_PARAM1..4 / INVALID_PARAM5_X / INVALID_PARAM6_Y / INVALID_PARAM7 for its field.
NaN is a value where PX4 and MAVSDK use it to mean "keep" or "default": waypoint, loiter, land and takeoff yaw
(param4), takeoff pitch (param1), the unused params of RTL and the camera items, DO_CHANGE_SPEED's throttle.
"""
from __future__ import annotations

import math
import struct
import zlib
from typing import Iterable, NamedTuple

from autopilot.core.topics import MissionItem, Plan

# MAV_MISSION_RESULT
ACCEPTED, ERROR, UNSUPPORTED_FRAME, UNSUPPORTED, NO_SPACE, INVALID = 0, 1, 2, 3, 4, 5
INVALID_PARAM1, INVALID_PARAM2, INVALID_PARAM3, INVALID_PARAM4 = 6, 7, 8, 9
INVALID_PARAM5_X, INVALID_PARAM6_Y, INVALID_PARAM7 = 10, 11, 12
INVALID_SEQUENCE, DENIED, OPERATION_CANCELLED = 13, 14, 15
_INVALID_PARAM = {1: INVALID_PARAM1, 2: INVALID_PARAM2, 3: INVALID_PARAM3, 4: INVALID_PARAM4, 5: INVALID_PARAM5_X,
                  6: INVALID_PARAM6_Y, 7: INVALID_PARAM7}

# MAV_MISSION_TYPE
MISSION, FENCE, RALLY = 0, 1, 2
TYPE_NAMES = {MISSION: "mission", FENCE: "fence", RALLY: "rally"}
# capacity per plan type [items] (PX4 dataman: rally 32; fence 64 points at each of its two levels)
FENCE_POINTS_PER_LEVEL = 64
FENCE_LEVEL_EMERGENCY, FENCE_LEVEL_CONTINGENCY = 0, 1  # a fence item's param3
MAX_ITEMS = {MISSION: 500, FENCE: 2 * FENCE_POINTS_PER_LEVEL, RALLY: 32}

# MAV_FRAME
FRAME_GLOBAL, FRAME_MISSION, FRAME_GLOBAL_RELATIVE_ALT = 0, 2, 3
FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT_INT = 5, 6
FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT = 10, 11
GLOBAL_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT_INT})
RELATIVE_FRAMES = frozenset({FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT})

UNSET_INT = 2**31 - 1  # INT32_MAX in x/y: no value (NaN in the float messages) = the current position
_LAT_MAX_E7, _LON_MAX_E7 = 900_000_000, 1_800_000_000

# MAV_CMD: the one home of the command numbers plans use (the mission task, the fence, the plan files)
NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH = 16, 17, 19, 20
NAV_LAND, NAV_TAKEOFF, NAV_DELAY, CONDITION_DELAY, CONDITION_YAW = 21, 22, 93, 112, 115
DO_JUMP, DO_CHANGE_SPEED, DO_SET_HOME, DO_SET_ROI_LOCATION, DO_SET_ROI_NONE = 177, 178, 179, 195, 197
DO_SET_CAM_TRIGG_DIST, DO_GIMBAL_MANAGER_PITCHYAW, DO_GIMBAL_MANAGER_CONFIGURE = 206, 1000, 1001
IMAGE_START_CAPTURE, IMAGE_STOP_CAPTURE, VIDEO_START_CAPTURE, VIDEO_STOP_CAPTURE = 2000, 2001, 2500, 2501
COMPONENT_ARM_DISARM = 400
ARM_DISARM_FORCE = 21196.0  # param2 of COMPONENT_ARM_DISARM: force (PX4's magic number)
NAV_FENCE_RETURN_POINT = 5000
FENCE_POLYGON_INCLUSION, FENCE_POLYGON_EXCLUSION = 5001, 5002
FENCE_CIRCLE_INCLUSION, FENCE_CIRCLE_EXCLUSION = 5003, 5004
NAV_RALLY_POINT = 5100
FENCE_POLYGONS = frozenset({FENCE_POLYGON_INCLUSION, FENCE_POLYGON_EXCLUSION})
FENCE_CIRCLES = frozenset({FENCE_CIRCLE_INCLUSION, FENCE_CIRCLE_EXCLUSION})

# MISSION_STATE (MISSION_CURRENT.mission_state)
MISSION_STATE_NONE, MISSION_STATE_NOT_STARTED, MISSION_STATE_ACTIVE = 1, 2, 3
MISSION_STATE_PAUSED, MISSION_STATE_COMPLETE = 4, 5


class _Spec(NamedTuple):
    """How one command is checked."""

    name: str
    plan_type: int  # the plan type it belongs to
    positional: bool  # x/y are a location (needs a global frame)
    need: tuple[int, ...] = ()  # params 1–4 that must be numbers (NaN → INVALID_PARAMn)
    here_ok: bool = False  # lat/lon may be unset (UNSET_INT): the current position
    need_alt: bool = True  # z must be a number (positional items only)
    checked: bool = True  # False: accepted as sent (no camera/gimbal on this vehicle); only the frame is checked
    unused: tuple[int, ...] = ()  # params 1–7 the command does not use: 0 or NaN (x/y: 0 or INT32_MAX) only


SPECS: dict[int, _Spec] = {
    NAV_WAYPOINT: _Spec("NAV_WAYPOINT", MISSION, True, need=(1, 2), unused=(3,)),  # p3: pass radius
    NAV_LOITER_UNLIM: _Spec("NAV_LOITER_UNLIM", MISSION, True, here_ok=True, unused=(1, 2)),
    NAV_LOITER_TIME: _Spec("NAV_LOITER_TIME", MISSION, True, need=(1,), here_ok=True),
    NAV_RETURN_TO_LAUNCH: _Spec("NAV_RETURN_TO_LAUNCH", MISSION, False, unused=(1, 2, 3, 4, 5, 6, 7)),
    NAV_LAND: _Spec("NAV_LAND", MISSION, True, here_ok=True, need_alt=False, unused=(3,)),
    NAV_TAKEOFF: _Spec("NAV_TAKEOFF", MISSION, True, here_ok=True, unused=(1, 2, 3)),  # p1: a plane's pitch
    NAV_DELAY: _Spec("NAV_DELAY", MISSION, False, need=(1,), unused=(5, 6, 7)),
    CONDITION_DELAY: _Spec("CONDITION_DELAY", MISSION, False, need=(1,), unused=(2, 3, 4, 5, 6, 7)),
    CONDITION_YAW: _Spec("CONDITION_YAW", MISSION, False, need=(1, 2, 3, 4), unused=(5, 6, 7)),
    DO_JUMP: _Spec("DO_JUMP", MISSION, False, need=(1, 2), unused=(3, 4, 5, 6, 7)),
    DO_CHANGE_SPEED: _Spec("DO_CHANGE_SPEED", MISSION, False, need=(2,), unused=(5, 6, 7)),
    DO_SET_HOME: _Spec("DO_SET_HOME", MISSION, True, need=(1,), unused=(2, 3)),  # positional unless param1 = 1 (current position)
    DO_SET_ROI_LOCATION: _Spec("DO_SET_ROI_LOCATION", MISSION, True, unused=(2, 3, 4)),
    DO_SET_ROI_NONE: _Spec("DO_SET_ROI_NONE", MISSION, False, unused=(2, 3, 4, 5, 6, 7)),
    # PX4 takes it in MAV_FRAME_MISSION or a global frame (where x/y/z are a location it ignores)
    COMPONENT_ARM_DISARM: _Spec("COMPONENT_ARM_DISARM", MISSION, False, need=(1,), unused=(3, 4, 5, 6, 7)),
    DO_SET_CAM_TRIGG_DIST: _Spec("DO_SET_CAM_TRIGG_DIST", MISSION, False, checked=False),
    DO_GIMBAL_MANAGER_PITCHYAW: _Spec("DO_GIMBAL_MANAGER_PITCHYAW", MISSION, False, checked=False),
    DO_GIMBAL_MANAGER_CONFIGURE: _Spec("DO_GIMBAL_MANAGER_CONFIGURE", MISSION, False, checked=False),
    IMAGE_START_CAPTURE: _Spec("IMAGE_START_CAPTURE", MISSION, False, checked=False),
    IMAGE_STOP_CAPTURE: _Spec("IMAGE_STOP_CAPTURE", MISSION, False, checked=False),
    VIDEO_START_CAPTURE: _Spec("VIDEO_START_CAPTURE", MISSION, False, checked=False),
    VIDEO_STOP_CAPTURE: _Spec("VIDEO_STOP_CAPTURE", MISSION, False, checked=False),
    FENCE_POLYGON_INCLUSION: _Spec("NAV_FENCE_POLYGON_VERTEX_INCLUSION", FENCE, True, need=(1,), need_alt=False),
    FENCE_POLYGON_EXCLUSION: _Spec("NAV_FENCE_POLYGON_VERTEX_EXCLUSION", FENCE, True, need=(1,), need_alt=False),
    FENCE_CIRCLE_INCLUSION: _Spec("NAV_FENCE_CIRCLE_INCLUSION", FENCE, True, need=(1,), need_alt=False),
    FENCE_CIRCLE_EXCLUSION: _Spec("NAV_FENCE_CIRCLE_EXCLUSION", FENCE, True, need=(1,), need_alt=False),
    NAV_FENCE_RETURN_POINT: _Spec("NAV_FENCE_RETURN_POINT", FENCE, True, need_alt=False, unused=(1, 2, 4)),
    NAV_RALLY_POINT: _Spec("NAV_RALLY_POINT", RALLY, True),
}


def _params(item: MissionItem) -> tuple[float, float, float, float]:
    return item.param1, item.param2, item.param3, item.param4


def is_positional(item: MissionItem) -> bool:
    """Whether the item's x/y/z are a location (DO_SET_HOME only when param1 ≠ 1, i.e. not "use current")."""
    spec = SPECS.get(item.command)
    if spec is None or not spec.positional:
        return False
    return not (item.command == DO_SET_HOME and item.param1 == 1.0)


def _is_int(v: float) -> bool:
    return math.isfinite(v) and v == int(v)


def _command_ranges(item: MissionItem) -> tuple[int, str]:
    """The per-command range checks on params 1–4 (after the NaN checks)."""
    c, (p1, p2, p3, p4) = item.command, _params(item)
    if c == NAV_WAYPOINT:
        if p1 < 0:
            return INVALID_PARAM1, f"hold time {p1} s < 0"
        if p2 < 0:
            return INVALID_PARAM2, f"acceptance radius {p2} m < 0"
    elif c in (NAV_LOITER_TIME, CONDITION_DELAY) and p1 < 0:
        return INVALID_PARAM1, f"time {p1} s < 0"
    elif c == NAV_DELAY and p1 < 0:
        return INVALID_PARAM1, f"delay {p1} s: time-of-day delays (param1 < 0) are not supported"
    elif c == CONDITION_YAW:
        if not 0.0 <= p1 <= 360.0:
            return INVALID_PARAM1, f"angle {p1}° outside 0..360"
        if p2 < 0:
            return INVALID_PARAM2, f"rate {p2} °/s < 0"
        if p3 not in (-1.0, 0.0, 1.0):
            return INVALID_PARAM3, f"direction {p3} not -1, 0 or 1"
        if p4 not in (0.0, 1.0):
            return INVALID_PARAM4, f"relative {p4} not 0 or 1"
    elif c == DO_JUMP:
        if not _is_int(p1) or p1 < 0:
            return INVALID_PARAM1, f"jump target {p1} is not a sequence number"
        if not _is_int(p2) or p2 < 0:
            return INVALID_PARAM2, f"repeat count {p2} is not a count ≥ 0"
    elif c == COMPONENT_ARM_DISARM:
        if p1 not in (0.0, 1.0):
            return INVALID_PARAM1, f"arm {p1:g} not 0 (disarm) or 1 (arm)"
        if p2 not in (0.0, ARM_DISARM_FORCE) and not math.isnan(p2):
            return INVALID_PARAM2, f"force {p2:g} not 0 or {ARM_DISARM_FORCE:g}"
    elif c == DO_SET_HOME and p1 not in (0.0, 1.0):
        return INVALID_PARAM1, f"use-current {p1} not 0 or 1"
    elif c in FENCE_POLYGONS and not 3 <= vertex_count(p1) <= FENCE_POINTS_PER_LEVEL:
        return INVALID_PARAM1, f"polygon vertex count {p1:g} not 3..{FENCE_POINTS_PER_LEVEL}"
    elif c in FENCE_CIRCLES and not p1 >= 0:  # 0: MAVSDK's placeholder when no circle is wanted (PX4 takes it)
        return INVALID_PARAM1, f"circle radius {p1} m not ≥ 0"
    if item.mission_type == FENCE and fence_level(p3) < 0:
        return INVALID_PARAM3, (f"fence level {p3:g} not {FENCE_LEVEL_EMERGENCY} (emergency geofence) or "
                                f"{FENCE_LEVEL_CONTINGENCY} (contingency geofence area)")
    return ACCEPTED, ""


def _unused_params(item: MissionItem, spec: _Spec, slots: tuple[int, ...]) -> tuple[int, str]:
    """PX4's check of the slots a command leaves unused: a value there (not 0 or NaN; x/y not 0 or INT32_MAX) is
    refused with the slot named, since a client that puts one there means something the vehicle would not do.
    x/y/z are checked only in MAV_FRAME_MISSION: in a global frame they are a location, which a non-positional
    item ignores (PX4 takes an RTL item carrying coordinates)."""
    for i in spec.unused:
        if i not in slots:
            continue
        if i <= 4:
            v = _params(item)[i - 1]
            if v != 0.0 and not math.isnan(v):
                return _INVALID_PARAM[i], f"param{i} = {v:g} is not used by this command (send 0 or NaN)"
        elif item.frame == FRAME_MISSION:
            v = (item.x, item.y, item.z)[i - 5]
            unset = v in (0, UNSET_INT) if i < 7 else (v == 0.0 or math.isnan(v))
            if not unset:
                return _INVALID_PARAM[i], f"param{i} = {v:g} is not used by this command (send 0)"
    return ACCEPTED, ""


def _position(item: MissionItem, spec: _Spec) -> tuple[int, str]:
    """Latitude, longitude and altitude of a positional item."""
    for value, limit, code, what in ((item.x, _LAT_MAX_E7, INVALID_PARAM5_X, "latitude"),
                                     (item.y, _LON_MAX_E7, INVALID_PARAM6_Y, "longitude")):
        if value == UNSET_INT:
            if not spec.here_ok:
                return code, f"{what} missing"
        elif not -limit <= value <= limit:
            return code, f"{what} {value * 1e-7:.7f}° out of range"
    if (item.x == UNSET_INT) != (item.y == UNSET_INT):
        return (INVALID_PARAM5_X if item.x == UNSET_INT else INVALID_PARAM6_Y), "only one of latitude, longitude set"
    if spec.need_alt and not math.isfinite(item.z):
        return INVALID_PARAM7, f"altitude {item.z} is not a number"
    if not spec.need_alt and math.isinf(item.z):
        return INVALID_PARAM7, f"altitude {item.z} is not a number"
    return ACCEPTED, ""


def validate_item(item: MissionItem) -> tuple[int, str]:
    """Check one item in the context of its ``mission_type``: (MAV_MISSION_RESULT, reason; "" when accepted)."""
    where = f"{TYPE_NAMES.get(item.mission_type, 'plan')} item {item.seq}"
    if item.mission_type not in MAX_ITEMS:
        return INVALID, f"{where}: unknown mission type {item.mission_type}"
    spec = SPECS.get(item.command)
    if spec is None:
        return UNSUPPORTED, f"{where}: command {item.command} is not supported"
    if spec.plan_type != item.mission_type:  # PX4 (2026): UNSUPPORTED, a command its plan type does not take
        return UNSUPPORTED, (f"{where}: {spec.name} ({item.command}) belongs in a {TYPE_NAMES[spec.plan_type]} plan, "
                       f"not a {TYPE_NAMES[item.mission_type]} plan")
    positional = is_positional(item)
    frames = GLOBAL_FRAMES if positional else GLOBAL_FRAMES | {FRAME_MISSION}
    if item.frame not in frames:
        return UNSUPPORTED_FRAME, f"{where}: frame {item.frame} is not supported for {spec.name}"
    if not spec.checked:
        return ACCEPTED, ""
    code, why = _unused_params(item, spec, (1, 2, 3, 4))
    if code != ACCEPTED:
        return code, f"{where}: {spec.name} {why}"
    for i, v in enumerate(_params(item), start=1):
        if math.isinf(v) or (i in spec.need and math.isnan(v)):
            return _INVALID_PARAM[i], f"{where}: {spec.name} param{i} {v} is not a number"
    code, why = _command_ranges(item)
    if code == ACCEPTED:
        code, why = _unused_params(item, spec, (5, 6, 7))
    if code == ACCEPTED and positional:
        code, why = _position(item, spec)
    return code, (f"{where}: {spec.name} {why}" if code != ACCEPTED else "")


def fence_level(param3: float) -> int:
    """A fence item's param3 as its fence level: 0 (emergency geofence; also NaN, not set) or 1 (a contingency
    geofence area); −1 for any other value, which the vehicle refuses."""
    if math.isnan(param3):
        return FENCE_LEVEL_EMERGENCY
    return int(param3) if param3 in (FENCE_LEVEL_EMERGENCY, FENCE_LEVEL_CONTINGENCY) else -1


def vertex_count(param1: float) -> int:
    """A fence polygon vertex's param1 as a vertex count, rounded to the nearest integer as PX4 does (2.5 → 3);
    −1 when it is not a finite number."""
    return math.floor(param1 + 0.5) if math.isfinite(param1) and abs(param1) < 1e9 else -1


def _check_polygons(items: tuple[MissionItem, ...]) -> tuple[int, str]:
    """Each polygon's vertices are consecutive, of one command and one fence level, and as many as each of them
    declares (MAV_MISSION_INVALID otherwise, as PX4); then each level's points (a polygon vertex, a circle, the return
    point at the emergency level) fit its 64 (NO_SPACE otherwise)."""
    i = 0
    points = {FENCE_LEVEL_EMERGENCY: 0, FENCE_LEVEL_CONTINGENCY: 0}
    while i < len(items):
        first = items[i]
        level = FENCE_LEVEL_EMERGENCY if first.command == NAV_FENCE_RETURN_POINT else fence_level(first.param3)
        if first.command not in FENCE_POLYGONS:
            if first.mission_type == FENCE:
                points[level] += 1
            i += 1
            continue
        n = vertex_count(first.param1)
        group = items[i:i + n]
        if len(group) < n or any(v.command != first.command or vertex_count(v.param1) != n for v in group):
            return INVALID, f"fence polygon at item {i}: {n} vertices declared, the group is incomplete or mixed"
        if any(fence_level(v.param3) != level for v in group):
            return INVALID, f"fence polygon at item {i}: its vertices are not all of fence level {level}"
        points[level] += n
        i += n
    for level, used in points.items():
        if used > FENCE_POINTS_PER_LEVEL:
            what = "emergency geofence" if level == FENCE_LEVEL_EMERGENCY else "contingency geofence areas"
            return NO_SPACE, f"fence: {used} points in the {what}, at most {FENCE_POINTS_PER_LEVEL}"
    return ACCEPTED, ""


def _kept(it: MissionItem) -> MissionItem:
    if it.command in FENCE_POLYGONS and it.param1 != vertex_count(it.param1):
        it = it._replace(param1=float(vertex_count(it.param1)))
    return it._replace(param3=0.0) if math.isnan(it.param3) else it


def normalised(plan: Plan) -> Plan:
    """The plan as the vehicle keeps it: a polygon vertex's count rounded to an integer (PX4 stores it so), a fence
    level not set (NaN) stored as the emergency level 0."""
    if plan.mission_type != FENCE or all(_kept(it) == it for it in plan.items):
        return plan
    return make_plan(plan.mission_type, (_kept(it) for it in plan.items))


def validate_plan(plan: Plan) -> tuple[int, str]:
    """Check a whole plan: its type and size, every item, sequence numbers, at most one ``current``, complete fence
    polygons and DO_JUMP targets. (MAV_MISSION_RESULT, reason; "" when accepted)."""
    t = plan.mission_type
    if t not in MAX_ITEMS:
        return INVALID, f"unknown mission type {t}"
    name = TYPE_NAMES[t]
    if len(plan.items) > MAX_ITEMS[t]:
        return NO_SPACE, f"{name}: {len(plan.items)} items, at most {MAX_ITEMS[t]}"
    for i, item in enumerate(plan.items):
        if item.seq != i:
            return ERROR, f"{name} item {i} has seq {item.seq}"
        if item.mission_type != t:
            return ERROR, f"{name} item {i} has mission type {item.mission_type}"
        code, why = validate_item(item)
        if code != ACCEPTED:
            return code, why
    currents = [it.seq for it in plan.items if it.current]
    if len(currents) > 1:
        return ERROR, f"{name}: {len(currents)} items are marked current ({currents}), at most one may be"
    code, why = _check_polygons(plan.items)
    if code != ACCEPTED:
        return code, why
    for it in plan.items:
        if it.command == DO_JUMP:
            target = int(it.param1)
            if target >= len(plan.items) or target == it.seq:
                return INVALID_PARAM1, f"{name} item {it.seq}: DO_JUMP to {target}, not another item of the plan"
    return ACCEPTED, ""


_CRC_ITEM = struct.Struct("<BHBBddddqqdB")


def plan_crc(items: Iterable[MissionItem]) -> int:
    """The plan's opaque id: CRC32 over every field of every item but seq (their order is in the CRC); 0 for an
    empty plan, never 0 otherwise."""
    crc, n = 0, 0
    for it in items:
        crc = zlib.crc32(_CRC_ITEM.pack(it.frame, it.command, it.current, it.autocontinue, it.param1, it.param2,
                                        it.param3, it.param4, it.x, it.y, it.z, it.mission_type), crc)
        n += 1
    return (crc or 1) if n else 0


def make_plan(mission_type: int, items: Iterable[MissionItem]) -> Plan:
    """A Plan of these items (as they are) with its opaque id."""
    items = tuple(items)
    return Plan(mission_type, items, plan_crc(items))


def start_index(plan: Plan) -> int:
    """The item flagged ``current`` (the start of the mission), else 0."""
    return next((it.seq for it in plan.items if it.current), 0)


def item_position(item: MissionItem, home_alt_amsl_m: float) -> tuple[float, float, float]:
    """(latitude [deg], longitude [deg], altitude AMSL [m]) of a positional item. Latitude and longitude are NaN for
    an item at the current position; the altitude is NaN when the item has none (a landing). Relative frames add
    ``home_alt_amsl_m`` [m AMSL]. Raises ValueError for an item that is not positional."""
    if not is_positional(item) or item.frame not in GLOBAL_FRAMES:
        raise ValueError(f"item {item.seq} (command {item.command}, frame {item.frame}) has no position")
    lat = math.nan if item.x == UNSET_INT else item.x * 1e-7
    lon = math.nan if item.y == UNSET_INT else item.y * 1e-7
    alt = item.z + home_alt_amsl_m if item.frame in RELATIVE_FRAMES else item.z
    return lat, lon, alt
