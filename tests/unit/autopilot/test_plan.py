"""Plan items and plans: validation codes table by table, the plan id, position helpers (GIVEN / WHEN / THEN).

The builders at the top (``mavsdk_mission``, ``mavsdk_geofence``, ``mavsdk_rally``) encode exactly what MAVSDK
sends (its ``convert_to_int_items``, geofence and MissionRaw rally encodings); the protocol and plan-file tests
reuse them."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import development as m

from autopilot.core.topics import MissionItem, Plan
from autopilot.navigation import plan as pl

NAN = math.nan
LAT, LON = 473977419, 85455945  # [degE7] Zürich, PX4's SITL home


def item(command: int, frame: int = 6, p=(0.0, 0.0, 0.0, NAN), x: int = LAT, y: int = LON, z: float = 10.0,
         seq: int = 0, current: int = 0, autocontinue: int = 1, mission_type: int = 0) -> MissionItem:
    return MissionItem(seq, frame, command, current, autocontinue, *p, x, y, z, mission_type)


def numbered(items: list[MissionItem]) -> list[MissionItem]:
    return [it._replace(seq=i) for i, it in enumerate(items)]


def mavsdk_mission() -> list[MissionItem]:
    """A MAVSDK mission: takeoff, a stop-at waypoint with a speed, a fly-through one with gimbal, a delay and a
    photo, a landing, and the RTL that ``set_return_to_launch_after_mission(true)`` appends."""
    lock = m.GIMBAL_MANAGER_FLAGS_ROLL_LOCK | m.GIMBAL_MANAGER_FLAGS_PITCH_LOCK
    return numbered([
        item(22, 6, (NAN, NAN, NAN, NAN), z=10.0, current=1),
        item(16, 6, (0.5, 1.0, 0.0, NAN), LAT + 1000, LON + 1000, 12.0),
        item(178, 2, (1.0, 5.0, -1.0, 0.0), 0, 0, NAN),
        item(16, 6, (0.0, 3.0, 0.0, 90.0), LAT + 2000, LON, 12.5),
        item(1001, 2, (-2.0, -2.0, -1.0, -1.0), 0, 0, NAN),
        item(1000, 2, (-45.0, 0.0, NAN, NAN), lock, 0, 0.0),
        item(93, 2, (2.0, -1.0, -1.0, -1.0), 0, 0, NAN),
        item(2000, 2, (0.0, 0.0, 1.0, 0.0), 0, 0, NAN),
        item(2000, 2, (0.0, 2.0, 0.0, 0.0), 0, 0, NAN),
        item(2001, 2, (0.0, 0.0, 0.0, 0.0), 0, 0, NAN),
        item(2500, 2, (0.0, 0.0, 0.0, 0.0), 0, 0, NAN),
        item(2501, 2, (0.0, 0.0, 0.0, 0.0), 0, 0, NAN),
        item(206, 2, (5.0, 0.0, 1.0, 0.0), 0, 0, NAN),
        item(1001, 2, (-3.0, -3.0, -1.0, -1.0), 0, 0, NAN),
        item(21, 6, (NAN, NAN, NAN, NAN), LAT, LON, 0.0),
        item(20, 2, (NAN, NAN, NAN, NAN), 0, 0, 0.0),
    ])


def mavsdk_geofence() -> list[MissionItem]:
    """A MAVSDK geofence: a 4-vertex inclusion polygon, a 3-vertex exclusion polygon, then two circles; frame 5,
    autocontinue 0, param1 = the vertex count on every vertex (or the radius), the first item current."""
    def fence(cmd, p1, dx, dy):
        return item(cmd, 5, (p1, 0.0, 0.0, 0.0), LAT + dx, LON + dy, 0.0, autocontinue=0, mission_type=1)
    square = [fence(5001, 4.0, dx, dy) for dx, dy in ((-5000, -5000), (-5000, 5000), (5000, 5000), (5000, -5000))]
    hole = [fence(5002, 3.0, dx, dy) for dx, dy in ((0, 0), (0, 500), (500, 0))]
    items = numbered(square + hole + [fence(5003, 200.0, 0, 0), fence(5004, 20.0, -1000, 0)])
    return [items[0]._replace(current=1)] + items[1:]


def mavsdk_rally() -> list[MissionItem]:
    """Rally points as MissionRaw's QGC-plan import builds them: 5100, frame 3, the first current."""
    return numbered([item(5100, 3, (0.0, 0.0, 0.0, 0.0), LAT + 3000, LON, 15.0, current=1, mission_type=2),
                     item(5100, 3, (0.0, 0.0, 0.0, 0.0), LAT, LON + 3000, 20.0, mission_type=2)])


# ------------------------------------------------------------------------------------------------------ constants
def test_the_local_constants_are_the_mavlink_ones():
    names = {"NAV_WAYPOINT": pl.NAV_WAYPOINT, "NAV_LOITER_UNLIM": pl.NAV_LOITER_UNLIM, "NAV_LAND": pl.NAV_LAND,
             "NAV_LOITER_TIME": pl.NAV_LOITER_TIME, "NAV_RETURN_TO_LAUNCH": pl.NAV_RETURN_TO_LAUNCH,
             "NAV_TAKEOFF": pl.NAV_TAKEOFF, "NAV_DELAY": pl.NAV_DELAY, "CONDITION_DELAY": pl.CONDITION_DELAY,
             "CONDITION_YAW": pl.CONDITION_YAW, "DO_JUMP": pl.DO_JUMP, "DO_CHANGE_SPEED": pl.DO_CHANGE_SPEED,
             "DO_SET_HOME": pl.DO_SET_HOME, "DO_SET_ROI_LOCATION": pl.DO_SET_ROI_LOCATION,
             "DO_SET_ROI_NONE": pl.DO_SET_ROI_NONE, "DO_SET_CAM_TRIGG_DIST": pl.DO_SET_CAM_TRIGG_DIST,
             "DO_GIMBAL_MANAGER_PITCHYAW": pl.DO_GIMBAL_MANAGER_PITCHYAW,
             "DO_GIMBAL_MANAGER_CONFIGURE": pl.DO_GIMBAL_MANAGER_CONFIGURE,
             "IMAGE_START_CAPTURE": pl.IMAGE_START_CAPTURE, "IMAGE_STOP_CAPTURE": pl.IMAGE_STOP_CAPTURE,
             "VIDEO_START_CAPTURE": pl.VIDEO_START_CAPTURE, "VIDEO_STOP_CAPTURE": pl.VIDEO_STOP_CAPTURE,
             "NAV_FENCE_POLYGON_VERTEX_INCLUSION": pl.FENCE_POLYGON_INCLUSION,
             "NAV_FENCE_POLYGON_VERTEX_EXCLUSION": pl.FENCE_POLYGON_EXCLUSION,
             "NAV_FENCE_CIRCLE_INCLUSION": pl.FENCE_CIRCLE_INCLUSION,
             "NAV_FENCE_CIRCLE_EXCLUSION": pl.FENCE_CIRCLE_EXCLUSION, "NAV_RALLY_POINT": pl.NAV_RALLY_POINT,
             "COMPONENT_ARM_DISARM": pl.COMPONENT_ARM_DISARM}
    assert {n: getattr(m, "MAV_CMD_" + n) for n in names} == names
    assert {c: s.name for c, s in pl.SPECS.items()} == {c: m.enums["MAV_CMD"][c].name[8:] for c in pl.SPECS}
    assert (pl.OPERATION_CANCELLED, pl.INVALID_PARAM7, pl.NO_SPACE) == (
        m.MAV_MISSION_OPERATION_CANCELLED, m.MAV_MISSION_INVALID_PARAM7, m.MAV_MISSION_NO_SPACE)
    assert pl.MAX_ITEMS == {0: 500, 1: 128, 2: 32} and pl.FENCE_POINTS_PER_LEVEL == 64


# ----------------------------------------------------------------------------------------------- validate_item
WP = item(16, p=(0.5, 1.0, 0.0, NAN))
FENCE_V = item(5001, 5, (3.0, 0.0, 0.0, 0.0), z=0.0, mission_type=1)
CIRCLE = item(5003, 5, (50.0, 0.0, 0.0, 0.0), z=0.0, mission_type=1)
RALLY = item(5100, 3, (0.0, 0.0, 0.0, 0.0), mission_type=2)


@pytest.mark.parametrize("it,code,needle", [
    # accepted forms
    (WP, pl.ACCEPTED, ""),
    (WP._replace(frame=0), pl.ACCEPTED, ""),
    (WP._replace(frame=3), pl.ACCEPTED, ""),
    (WP._replace(frame=5), pl.ACCEPTED, ""),
    (item(22, p=(NAN, NAN, NAN, NAN)), pl.ACCEPTED, ""),  # takeoff pitch and yaw NaN = default
    (item(22, p=(NAN,) * 4, x=pl.UNSET_INT, y=pl.UNSET_INT), pl.ACCEPTED, ""),  # here
    (item(21, p=(NAN,) * 4, z=NAN), pl.ACCEPTED, ""),  # landing altitude unused
    (item(17), pl.ACCEPTED, ""),
    (item(19, p=(10.0, 0.0, 0.0, NAN)), pl.ACCEPTED, ""),
    (item(20, 2, (NAN,) * 4, 0, 0, 0.0), pl.ACCEPTED, ""),
    (item(20, 3, (0.0,) * 4, 0, 0, 0.0), pl.ACCEPTED, ""),
    (item(93, 2, (2.0, -1.0, -1.0, -1.0), 0, 0, NAN), pl.ACCEPTED, ""),
    (item(112, 2, (3.0, 0, 0, 0), 0, 0, NAN), pl.ACCEPTED, ""),
    (item(115, 2, (90.0, 20.0, 1.0, 0.0), 0, 0, NAN), pl.ACCEPTED, ""),
    (item(177, 2, (0.0, 2.0, 0.0, 0.0), 0, 0, NAN), pl.ACCEPTED, ""),
    (item(178, 2, (1.0, 5.0, -1.0, 0.0), 0, 0, NAN), pl.ACCEPTED, ""),
    (item(179, 2, (1.0, 0.0, 0.0, 0.0), 0, 0, NAN), pl.ACCEPTED, ""),  # home here
    (item(179, 5, (0.0, 0.0, 0.0, 0.0), z=400.0), pl.ACCEPTED, ""),  # home there
    (item(195, 6), pl.ACCEPTED, ""),
    (item(197, 2, (0.0,) * 4, 0, 0, 0.0), pl.ACCEPTED, ""),
    (item(1000, 2, (NAN,) * 4, 0, 0, NAN), pl.ACCEPTED, ""),  # camera/gimbal: unchecked
    (FENCE_V, pl.ACCEPTED, ""),
    (FENCE_V._replace(frame=6), pl.ACCEPTED, ""),
    (CIRCLE, pl.ACCEPTED, ""),
    (RALLY, pl.ACCEPTED, ""),
    # commands
    (item(31000), pl.UNSUPPORTED, "command 31000"),
    (item(31), pl.UNSUPPORTED, "command 31"),  # LOITER_TO_ALT: PX4 has it, this vehicle does not
    (item(201), pl.UNSUPPORTED, "command 201"),
    (item(5001, 5, (3.0, 0, 0, 0)), pl.UNSUPPORTED, "fence plan"),  # fence vertex in a mission
    (item(5100, 3), pl.UNSUPPORTED, "rally plan"),
    (WP._replace(mission_type=1), pl.UNSUPPORTED, "mission plan"),
    (WP._replace(mission_type=2), pl.UNSUPPORTED, "mission plan"),
    (WP._replace(mission_type=7), pl.INVALID, "mission type 7"),
    # frames
    (WP._replace(frame=2), pl.UNSUPPORTED_FRAME, "frame 2"),
    (WP._replace(frame=1), pl.UNSUPPORTED_FRAME, "frame 1"),
    (WP._replace(frame=10), pl.UNSUPPORTED_FRAME, "frame 10"),
    (item(178, 1, (1.0, 5.0, -1.0, 0.0)), pl.UNSUPPORTED_FRAME, "frame 1"),
    (item(179, 2, (0.0, 0.0, 0.0, 0.0)), pl.UNSUPPORTED_FRAME, "frame 2"),  # a location needs a global frame
    (FENCE_V._replace(frame=2), pl.UNSUPPORTED_FRAME, "frame 2"),
    (RALLY._replace(frame=4), pl.UNSUPPORTED_FRAME, "frame 4"),
    # required numbers
    (WP._replace(param1=NAN), pl.INVALID_PARAM1, "param1"),
    (WP._replace(param2=NAN), pl.INVALID_PARAM2, "param2"),
    (WP._replace(param3=math.inf), pl.INVALID_PARAM3, "param3"),
    (WP._replace(param4=-math.inf), pl.INVALID_PARAM4, "param4"),
    (WP._replace(x=pl.UNSET_INT, y=pl.UNSET_INT), pl.INVALID_PARAM5_X, "latitude missing"),
    (WP._replace(z=NAN), pl.INVALID_PARAM7, "altitude"),
    (item(22, z=NAN), pl.INVALID_PARAM7, "altitude"),
    (item(19, p=(NAN, 0, 0, NAN)), pl.INVALID_PARAM1, "param1"),
    (item(93, 2, (NAN, -1, -1, -1)), pl.INVALID_PARAM1, "param1"),
    (item(112, 2, (NAN, 0, 0, 0)), pl.INVALID_PARAM1, "param1"),
    (item(177, 2, (NAN, 1, 0, 0)), pl.INVALID_PARAM1, "param1"),
    (item(177, 2, (1, NAN, 0, 0)), pl.INVALID_PARAM2, "param2"),
    (item(178, 2, (1, NAN, -1, 0)), pl.INVALID_PARAM2, "param2"),
    (item(179, 2, (NAN, 0, 0, 0)), pl.UNSUPPORTED_FRAME, "frame 2"),
    (item(179, 5, (NAN, 0, 0, 0)), pl.INVALID_PARAM1, "param1"),
    (item(179, 5, (0.0, 0, 0, 0), z=NAN), pl.INVALID_PARAM7, "altitude"),
    (item(115, 2, (NAN, 0, 0, 0)), pl.INVALID_PARAM1, "param1"),
    (item(195, z=NAN), pl.INVALID_PARAM7, "altitude"),
    (FENCE_V._replace(param1=NAN), pl.INVALID_PARAM1, "param1"),
    (CIRCLE._replace(param1=NAN), pl.INVALID_PARAM1, "param1"),
    (RALLY._replace(z=NAN), pl.INVALID_PARAM7, "altitude"),
    (RALLY._replace(x=pl.UNSET_INT, y=pl.UNSET_INT), pl.INVALID_PARAM5_X, "latitude missing"),
    # ranges
    (WP._replace(x=900_000_001), pl.INVALID_PARAM5_X, "latitude 90.0000001"),
    (WP._replace(x=-900_000_001), pl.INVALID_PARAM5_X, "latitude"),
    (WP._replace(y=1_800_000_001), pl.INVALID_PARAM6_Y, "longitude"),
    (WP._replace(y=-(2**31)), pl.INVALID_PARAM6_Y, "longitude"),
    (item(21, x=pl.UNSET_INT), pl.INVALID_PARAM5_X, "only one"),
    (WP._replace(param1=-1.0), pl.INVALID_PARAM1, "hold time"),
    (WP._replace(param2=-1.0), pl.INVALID_PARAM2, "acceptance radius"),
    (item(93, 2, (-1.0, 12.0, 0.0, 0.0)), pl.INVALID_PARAM1, "time-of-day"),
    (item(115, 2, (361.0, 0, 0, 0)), pl.INVALID_PARAM1, "angle"),
    (item(115, 2, (90.0, -1, 0, 0)), pl.INVALID_PARAM2, "rate"),
    (item(115, 2, (90.0, 0, 2, 0)), pl.INVALID_PARAM3, "direction"),
    (item(115, 2, (90.0, 0, 0, 0.5)), pl.INVALID_PARAM4, "relative"),
    (item(177, 2, (1.5, 1, 0, 0)), pl.INVALID_PARAM1, "jump target"),
    (item(177, 2, (1, -1, 0, 0)), pl.INVALID_PARAM2, "repeat"),
    (item(179, 5, (2.0, 0, 0, 0)), pl.INVALID_PARAM1, "use-current"),
    (FENCE_V._replace(param1=2.0), pl.INVALID_PARAM1, "vertex count"),
    (FENCE_V._replace(param1=2.4), pl.INVALID_PARAM1, "vertex count"),  # rounds to 2
    (FENCE_V._replace(param1=2.5), pl.ACCEPTED, ""),  # rounds to 3, as PX4
    (FENCE_V._replace(param1=64.5), pl.INVALID_PARAM1, "not 3..64"),
    (FENCE_V._replace(param1=-1.0), pl.INVALID_PARAM1, "vertex count"),
    (CIRCLE._replace(param1=-5.0), pl.INVALID_PARAM1, "radius"),
    (CIRCLE._replace(param1=math.nan), pl.INVALID_PARAM1, "param1 nan"),
    (CIRCLE._replace(y=-1_800_000_001), pl.INVALID_PARAM6_Y, "longitude"),
    # a value in a slot the command does not use (PX4's test_mavlink_param_validation.py): refused, slot named
    (WP._replace(param3=1.0), pl.INVALID_PARAM3, "param3 = 1 is not used"),
    (WP._replace(param3=0.0), pl.ACCEPTED, ""),
    (item(pl.NAV_RETURN_TO_LAUNCH, 5, (1.0, NAN, NAN, NAN)), pl.INVALID_PARAM1, "param1 = 1 is not used"),
    (item(pl.NAV_RETURN_TO_LAUNCH, 5, (NAN, NAN, NAN, NAN)), pl.ACCEPTED, ""),  # global frame: x/y/z not looked at
    (item(pl.NAV_DELAY, 2, (10.0, NAN, NAN, NAN), x=42, y=0, z=0.0), pl.INVALID_PARAM5_X, "param5 = 42"),
    (item(pl.NAV_DELAY, 2, (10.0, NAN, NAN, NAN), x=0, y=0, z=0.0), pl.ACCEPTED, ""),
    (item(pl.NAV_DELAY, 2, (10.0, NAN, NAN, NAN), x=pl.UNSET_INT, y=0, z=NAN), pl.ACCEPTED, ""),
    (item(pl.DO_JUMP, 2, (0.0, 1.0, NAN, NAN), x=0, y=0, z=3.0), pl.INVALID_PARAM7, "param7 = 3"),
    (item(pl.NAV_TAKEOFF, 5, (NAN, 5.0, NAN, NAN)), pl.INVALID_PARAM2, "param2 = 5 is not used"),
    (item(pl.NAV_TAKEOFF, 5, (15.0, 0.0, 0.0, NAN)), pl.INVALID_PARAM1, "param1 = 15"),  # a plane's pitch
    # COMPONENT_ARM_DISARM in a global frame, x/y unset, z NaN (PX4's test_mission_global_frame_arm_disarm)
    (item(pl.COMPONENT_ARM_DISARM, 6, (1.0, NAN, NAN, NAN), x=pl.UNSET_INT, y=pl.UNSET_INT, z=NAN), pl.ACCEPTED, ""),
    (item(pl.COMPONENT_ARM_DISARM, 2, (0.0, 21196.0, NAN, NAN), x=0, y=0, z=0.0), pl.ACCEPTED, ""),
    (item(pl.COMPONENT_ARM_DISARM, 2, (2.0, NAN, NAN, NAN), x=0, y=0, z=0.0), pl.INVALID_PARAM1, "arm 2"),
    (item(pl.COMPONENT_ARM_DISARM, 2, (1.0, 5.0, NAN, NAN), x=0, y=0, z=0.0), pl.INVALID_PARAM2, "force 5"),
    (item(pl.COMPONENT_ARM_DISARM, 2, (NAN, NAN, NAN, NAN), x=0, y=0, z=0.0), pl.INVALID_PARAM1, "param1 nan"),
])
def test_validate_item_answers_the_mav_mission_result_of_the_first_problem(it, code, needle):
    # GIVEN one item WHEN it is validated THEN the code is the one for its problem, and the reason names it
    got, why = pl.validate_item(it)
    assert got == code, why
    assert needle in why
    assert (why == "") == (code == pl.ACCEPTED)


@pytest.mark.parametrize("items", [mavsdk_mission(), mavsdk_geofence(), mavsdk_rally()],
                         ids=["mission", "geofence", "rally"])
def test_what_mavsdk_sends_validates(items):
    # GIVEN the exact items MAVSDK generates WHEN the plan is validated THEN it is accepted
    assert pl.validate_plan(pl.make_plan(items[0].mission_type, items)) == (pl.ACCEPTED, "")


# ----------------------------------------------------------------------------------------------- validate_plan
def _fence(*groups: tuple[int, float, int]) -> list[MissionItem]:
    """Fence items from (command, param1, how many)."""
    return numbered([FENCE_V._replace(command=c, param1=p1) for c, p1, n in groups for _ in range(n)])


@pytest.mark.parametrize("plan,code,needle", [
    (Plan(0), pl.ACCEPTED, ""),
    (Plan(5), pl.INVALID, "mission type 5"),
    (Plan(0, tuple(numbered([WP] * 501))), pl.NO_SPACE, "at most 500"),
    (Plan(1, tuple(_fence((5001, 3.0, 66)))), pl.NO_SPACE, "66 points in the emergency geofence, at most 64"),
    (Plan(1, tuple(_fence((5004, 5.0, 129)))), pl.NO_SPACE, "at most 128"),
    (Plan(2, tuple(numbered([RALLY] * 33))), pl.NO_SPACE, "at most 32"),
    (Plan(0, (WP, WP)), pl.ERROR, "seq 0"),
    (Plan(0, (WP._replace(mission_type=1),)), pl.ERROR, "mission type 1"),
    (Plan(0, tuple(numbered([WP._replace(current=1), WP._replace(current=1)]))), pl.ERROR, "current"),
    (Plan(0, tuple(numbered([WP._replace(command=31000)]))), pl.UNSUPPORTED, "31000"),
    (Plan(1, tuple(_fence((5001, 3.0, 3), (5002, 4.0, 4), (5001, 3.0, 3)))), pl.ACCEPTED, ""),
    (Plan(1, tuple(_fence((5001, 3.0, 2)))), pl.INVALID, "incomplete"),  # cut off
    (Plan(1, tuple(_fence((5001, 4.0, 3), (5001, 3.0, 1)))), pl.INVALID, "incomplete"),  # counts disagree
    (Plan(1, tuple(_fence((5001, 3.0, 2), (5002, 3.0, 3)))), pl.INVALID, "incomplete"),  # mixed
    (Plan(1, tuple(numbered([FENCE_V, FENCE_V, CIRCLE, FENCE_V]))), pl.INVALID, "incomplete"),
    (Plan(1, tuple(_fence((5001, 3.4, 3)))), pl.ACCEPTED, ""),  # 3.4 rounds to 3 on every vertex
    (Plan(0, tuple(numbered([WP, item(177, 2, (0, 1, 0, 0), 0, 0, NAN)]))), pl.ACCEPTED, ""),
    (Plan(0, tuple(numbered([WP, item(177, 2, (1, 1, 0, 0), 0, 0, NAN)]))), pl.INVALID_PARAM1, "DO_JUMP to 1"),
    (Plan(0, tuple(numbered([WP, item(177, 2, (2, 1, 0, 0), 0, 0, NAN)]))), pl.INVALID_PARAM1, "DO_JUMP to 2"),
])
def test_validate_plan_checks_the_whole_plan(plan, code, needle):
    got, why = pl.validate_plan(plan)
    assert got == code, why
    assert needle in why


def _levelled(c: int, p1: float, n: int, level: float) -> list[MissionItem]:
    return [FENCE_V._replace(command=c, param1=p1, param3=level) for _ in range(n)]


@pytest.mark.parametrize("level", [math.inf, -math.inf, -1.0, 0.5, 1.5, 2.0, 256.0])
def test_a_fence_level_other_than_0_or_1_is_invalid_param3(level):
    # GIVEN a circle whose param3 (its fence level) is not 0, 1 or NaN WHEN the plan is checked THEN INVALID_PARAM3
    got, why = pl.validate_plan(Plan(1, tuple(numbered(_levelled(5004, 5.0, 1, level)))))
    assert got == pl.INVALID_PARAM3, why
    assert "fence level" in why or "not a number" in why


def test_the_vertices_of_a_polygon_share_one_fence_level():
    # GIVEN a triangle whose second vertex is of the other level WHEN checked THEN INVALID; one level each: accepted
    tri = _levelled(5001, 3.0, 3, 1.0)
    mixed = tri[:1] + [tri[1]._replace(param3=0.0)] + tri[2:]
    got, why = pl.validate_plan(Plan(1, tuple(numbered(mixed))))
    assert got == pl.INVALID and "fence level" in why
    assert pl.validate_plan(Plan(1, tuple(numbered(tri + _levelled(5001, 3.0, 3, 0.0)))))[0] == pl.ACCEPTED


def test_each_fence_level_holds_64_points_and_the_return_point_is_an_emergency_point():
    # GIVEN 64 circles at each level (128 items) WHEN checked THEN accepted; one more point at either level (with one
    # fewer at the other) is NO_SPACE, and a return point takes an emergency geofence point
    both = _levelled(5004, 5.0, 64, 0.0) + _levelled(5004, 5.0, 64, 1.0)
    assert pl.validate_plan(Plan(1, tuple(numbered(both))))[0] == pl.ACCEPTED
    for level in (0.0, 1.0):
        plan = _levelled(5004, 5.0, 65, level) + _levelled(5004, 5.0, 63, 1.0 - level)
        got, why = pl.validate_plan(Plan(1, tuple(numbered(plan))))
        assert got == pl.NO_SPACE and "65 points" in why, why
    ret = FENCE_V._replace(command=5000, param1=0.0)
    assert pl.validate_plan(Plan(1, tuple(numbered(_levelled(5004, 5.0, 63, 0.0) + [ret]))))[0] == pl.ACCEPTED
    got, why = pl.validate_plan(Plan(1, tuple(numbered(_levelled(5004, 5.0, 64, 0.0) + [ret]))))
    assert got == pl.NO_SPACE and "emergency" in why


def test_a_fence_level_not_set_is_kept_as_the_emergency_level():
    # GIVEN a circle with param3 NaN WHEN the vehicle keeps the plan THEN its param3 is 0 (and 1 stays 1)
    kept = pl.normalised(pl.make_plan(1, numbered(_levelled(5004, 5.0, 1, NAN) + _levelled(5004, 5.0, 1, 1.0))))
    assert [it.param3 for it in kept.items] == [0.0, 1.0]


# --------------------------------------------------------------------------------------------- crc, make_plan
def test_the_plan_id_is_zero_only_for_an_empty_plan_and_changes_with_any_field():
    items = mavsdk_mission()
    base = pl.plan_crc(items)
    assert pl.plan_crc([]) == 0 and base != 0 and pl.plan_crc(list(items)) == base
    for field in MissionItem._fields:
        if field == "seq":
            continue
        old = getattr(items[1], field)
        new = old + 1 if not isinstance(old, float) or not math.isnan(old) else 1.0
        changed = [items[0], items[1]._replace(**{field: new})] + items[2:]
        assert pl.plan_crc(changed) != base, field
    assert pl.plan_crc(items[::-1]) != base  # order matters
    plan = pl.make_plan(0, items)
    assert plan == Plan(0, tuple(items), base)
    assert pl.make_plan(1, []) == Plan(1, (), 0)


def test_the_start_index_is_the_current_item():
    assert pl.start_index(pl.make_plan(0, mavsdk_mission())) == 0
    items = numbered([WP, WP._replace(current=1), WP])
    assert pl.start_index(pl.make_plan(0, items)) == 1
    assert pl.start_index(Plan(0)) == 0


# --------------------------------------------------------------------------------------------- positions
@pytest.mark.parametrize("it,expected", [
    (item(16, 6, z=10.0), (47.3977419, 8.5455945, 498.0)),  # relative to home at 488 m AMSL
    (item(16, 3, z=10.0), (47.3977419, 8.5455945, 498.0)),
    (item(16, 5, z=510.0), (47.3977419, 8.5455945, 510.0)),  # AMSL
    (item(16, 0, z=510.0), (47.3977419, 8.5455945, 510.0)),
    (item(22, 6, x=pl.UNSET_INT, y=pl.UNSET_INT, z=5.0), (NAN, NAN, 493.0)),  # take off here
    (item(21, 6, z=NAN), (47.3977419, 8.5455945, NAN)),
    (item(179, 5, (0.0, 0, 0, 0), z=400.0), (47.3977419, 8.5455945, 400.0)),
    (item(5100, 3, z=15.0, mission_type=2), (47.3977419, 8.5455945, 503.0)),
    (item(5003, 5, (50.0, 0, 0, 0), z=0.0, mission_type=1), (47.3977419, 8.5455945, 0.0)),
])
def test_item_position_honours_the_frame(it, expected):
    # GIVEN a positional item and home at 488 m AMSL WHEN its position is asked THEN lat/lon in degrees, alt AMSL
    assert pl.is_positional(it)
    got = pl.item_position(it, 488.0)
    for g, e in zip(got, expected):
        assert (math.isnan(g) and math.isnan(e)) or g == pytest.approx(e, abs=1e-9)


@pytest.mark.parametrize("it", [item(20, 2, x=0, y=0), item(178, 2, (1, 5, -1, 0)), item(179, 2, (1.0, 0, 0, 0)),
                                item(2000, 2), item(31000)])
def test_non_positional_items_have_no_position(it):
    assert not pl.is_positional(it)
    with pytest.raises(ValueError):
        pl.item_position(it, 0.0)


def test_a_zero_radius_circle_is_accepted_as_mavsdks_no_circle_placeholder():
    # GIVEN MAVSDK's geofence example's placeholder: an inclusion circle of radius 0 at latitude/longitude 0, 0
    placeholder = CIRCLE._replace(param1=0.0, x=0, y=0)
    # WHEN validated THEN accepted, as PX4 accepts it
    assert pl.validate_item(placeholder) == (pl.ACCEPTED, "")


def test_a_fence_vertex_count_is_kept_rounded_as_px4_stores_it():
    # GIVEN a triangle whose vertices declare 2.5 vertices (PX4's test_fence_upload.py) WHEN normalised for storage
    # THEN each vertex keeps 3.0, and the plan's id follows its items; a plan already integral is kept as it is
    p = pl.make_plan(1, _fence((5001, 2.5, 3)))
    n = pl.normalised(p)
    assert [it.param1 for it in n.items] == [3.0, 3.0, 3.0] and n.opaque_id == pl.plan_crc(n.items) != p.opaque_id
    q = pl.make_plan(1, _fence((5001, 3.0, 3)))
    assert pl.normalised(q) is q
