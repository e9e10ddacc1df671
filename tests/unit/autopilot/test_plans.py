"""The vehicle's plans (autopilot/vehicle/plans.py): one validation for every way a plan arrives, the old plan kept
on a refusal, the fence and rally points rebuilt in the local frame (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

from autopilot.core.events import EventQueue
from autopilot.core.params import ParamStore
from autopilot.core.topics import MissionItem
from autopilot.navigation import plan as pl
from autopilot.navigation.navigator import Navigator
from autopilot.vehicle.home import HomeFrame
from autopilot.vehicle.parameters import all_params
from autopilot.vehicle.plans import PlanBook

NAN = math.nan
LAT, LON = 47.397742, 8.545594


def item(seq: int, cmd: int, lat: float = LAT, lon: float = LON, alt: float = 5.0, p1: float = 0.0, frame: int = 6,
         mtype: int = 0) -> MissionItem:
    return MissionItem(seq, frame, cmd, int(seq == 0), 1, p1, 0.0, 0.0, NAN, round(lat * 1e7), round(lon * 1e7), alt,
                       mtype)


def book() -> tuple[PlanBook, Navigator, EventQueue]:
    nav, events = Navigator(0.0, 10.0, 12.0), EventQueue()
    return PlanBook(HomeFrame(), nav, ParamStore(all_params()), events), nav, events


def test_a_valid_mission_is_committed_and_handed_to_the_navigator():
    b, nav, _ = book()
    plan = pl.make_plan(pl.MISSION, [item(0, pl.NAV_TAKEOFF), item(1, pl.NAV_WAYPOINT)])
    # WHEN committed THEN it is the vehicle's, and the navigator has a mission task of its items
    assert b.commit(plan) == (pl.ACCEPTED, "")
    assert b.plan(pl.MISSION) == plan and nav.mission is not None and nav.mission.items == plan.items


def test_a_refused_plan_keeps_the_old_one_and_says_why_with_the_mission_result():
    b, nav, _ = book()
    good = pl.make_plan(pl.MISSION, [item(0, pl.NAV_TAKEOFF)])
    assert b.commit(good)[0] == pl.ACCEPTED
    task = nav.mission
    # GIVEN a plan whose items are out of sequence (what a stored file or an upload could bring)
    bad = pl.make_plan(pl.MISSION, [item(1, pl.NAV_WAYPOINT), item(0, pl.NAV_TAKEOFF)])
    # WHEN committed THEN it is refused with validate_plan's MAV_MISSION_RESULT and reason, and nothing changed
    code, why = b.commit(bad)
    assert (code, why) == pl.validate_plan(bad) and code != pl.ACCEPTED and why
    assert b.plan(pl.MISSION) == good and nav.mission is task


def test_a_fence_is_built_once_the_local_frame_exists():
    # GIVEN a square inclusion fence committed before any position estimate
    b, _, _ = book()
    d = 30.0 / 111_000.0
    corners = [(LAT - d, LON - d), (LAT + d, LON - d), (LAT + d, LON + d), (LAT - d, LON + d)]
    fence = pl.make_plan(pl.FENCE, [item(i, pl.FENCE_POLYGON_INCLUSION, la, lo, 0.0, 4.0, 0, 1)
                                    for i, (la, lo) in enumerate(corners)])
    assert b.commit(fence) == (pl.ACCEPTED, "")
    # THEN no fence applies yet (no origin), and a rebuild without an origin does nothing
    assert b.fence is None
    b.rebuild_fence()
    assert b.fence is None
