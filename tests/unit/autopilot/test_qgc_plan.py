"""QGroundControl .plan files (GIVEN / WHEN / THEN): mission, geofence and rally items as a QGC upload of the same
file carries them; every malformed part refused with the item named."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from autopilot.navigation.plan import make_plan, validate_plan
from autopilot.navigation.qgc_plan import PlanFileError, parse_plan, plan_waypoints

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "plans" / "square_20m.plan"


def _plan(items=(), polygons=(), circles=(), rally=()) -> str:
    return json.dumps({"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
                       "mission": {"version": 2, "items": list(items)},
                       "geoFence": {"version": 2, "polygons": list(polygons), "circles": list(circles)},
                       "rallyPoints": {"version": 2, "points": list(rally)}})


def _wp(cmd=16, params=(0, 2, 0, None, 47.4, 8.5, 10), frame=3, **kw):
    return {"type": "SimpleItem", "command": cmd, "frame": frame, "params": list(params), "autoContinue": True, **kw}


def test_the_example_mission_is_a_plan_the_vehicle_takes():
    # GIVEN the square in examples/plans; WHEN it is read
    by_type = parse_plan(EXAMPLE.read_text())
    items = by_type[0]
    # THEN takeoff, four corners and RTL, in order, each valid as an upload, and nothing else
    assert [it.command for it in items] == [22, 16, 16, 16, 16, 20]
    assert [it.seq for it in items] == list(range(6)) and items[0].current == 1
    assert validate_plan(make_plan(0, items)) == (0, "") and by_type[1] == [] and by_type[2] == []
    # AND the corners are 20 m apart with a 2 m acceptance radius
    wps = plan_waypoints(items)
    assert len(wps) == 5 and all(w[3] == 2.0 for w in wps[1:])
    dn = (wps[2][0] - wps[1][0]) * math.pi / 180 * 6371000.0
    de = (wps[2][1] - wps[1][1]) * math.pi / 180 * 6371000.0 * math.cos(math.radians(wps[1][0]))
    assert math.hypot(dn, de) == pytest.approx(20.0, abs=0.05)


def test_fields_map_to_mission_item_int_as_qgc_sends_them():
    items = parse_plan(_plan([_wp(params=(1.5, 2.0, 0.0, None, 47.3977419, 8.5455938, 12.5))]))[0]
    it = items[0]
    # null is NaN, coordinates are degE7, the altitude keeps its frame
    assert math.isnan(it.param4) and it.param1 == 1.5 and it.param2 == 2.0
    assert (it.x, it.y, it.z, it.frame, it.autocontinue, it.mission_type) == (473977419, 85455938, 12.5, 3, 1, 0)


def test_fence_polygons_circles_and_rally_points():
    square = [[47.39, 8.54], [47.40, 8.54], [47.40, 8.55], [47.39, 8.55]]
    by_type = parse_plan(_plan(
        [_wp()], polygons=[{"inclusion": True, "polygon": square, "version": 1}],
        circles=[{"inclusion": False, "circle": {"center": [47.395, 8.545], "radius": 15.0}, "version": 1}],
        rally=[[47.398, 8.546, 20.0]]))
    fence = by_type[1]
    assert [it.command for it in fence] == [5001] * 4 + [5004]
    assert [it.seq for it in fence] == list(range(5)) and all(it.mission_type == 1 for it in fence)
    assert fence[0].param1 == 4 and fence[4].param1 == 15.0
    assert validate_plan(make_plan(1, fence)) == (0, "")
    rally = by_type[2]
    assert len(rally) == 1 and rally[0].command == 5100 and rally[0].z == 20.0 and rally[0].mission_type == 2


@pytest.mark.parametrize("text, where", [
    ("{not json", "not JSON"),
    (json.dumps({"fileType": "Mission"}), "fileType"),
    (json.dumps({"fileType": "Plan"}), "mission.items"),
    (_plan([{"type": "ComplexItem", "complexItemType": "survey"}]), "mission item 1: ComplexItem"),
    (_plan([_wp(), _wp(params=(0, 0, 0))]), "mission item 2: 'params'"),
    (_plan([{"type": "SimpleItem", "params": [0] * 7}]), "mission item 1: needs an integer 'command'"),
    (_plan([_wp(params=(0, 0, 0, 0, 95.0, 8.5, 10))]), "mission item 1 latitude"),
    (_plan([_wp(params=(0, "x", 0, 0, 47.0, 8.5, 10))]), "mission item 1 param2"),
    (_plan([_wp()], polygons=[{"polygon": [[47.0, 8.0], [47.1, 8.0]]}]), "geofence polygon 1"),
    (_plan([_wp()], circles=[{"circle": {"center": [47.0, 8.0], "radius": 0}}]), "geofence circle 1: radius"),
    (_plan([_wp()], rally=[[47.0, 8.0]]), "rally point 1"),
])
def test_a_malformed_plan_is_refused_naming_the_part(text, where):
    with pytest.raises(PlanFileError, match=where.replace("(", r"\(").replace("'", "'")):
        parse_plan(text)
