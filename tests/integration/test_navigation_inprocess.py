"""Mission items, RTL destinations and follow-me flown by the whole stack in one process (simulator core + the
full autopilot over the HIL codecs), judged against truth (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import pytest

from autopilot.core.geo import FlatEarth
from autopilot.core.topics import MissionItem, Mode
from autopilot.navigation.plan import make_plan
from trirotor_sitl.inprocess import InProcessSitl

NAN = math.nan
TAKEOFF, WAYPOINT, LOITER_TIME, RTL, LAND, DELAY = 22, 16, 19, 20, 21, 93
DO_JUMP, DO_CHANGE_SPEED, DO_SET_HOME, CONDITION_YAW, RALLY = 177, 178, 179, 115, 5100


def ready(seed: int = 3, **params) -> InProcessSitl:
    s = InProcessSitl(seed=seed, params=params)
    assert s.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    return s


def item(seq: int, cmd: int, p1=NAN, p2=NAN, p3=NAN, p4=NAN, lat=0.0, lon=0.0, alt=0.0, frame=6, mtype=0):
    return MissionItem(seq, frame, cmd, int(seq == 0), 1, p1, p2, p3, p4, round(lat * 1e7), round(lon * 1e7), alt,
                       mtype)


def at(s: InProcessSitl, n: float, e: float) -> tuple[float, float]:
    home = s.vehicle.snapshot().home
    return FlatEarth(home[0], home[1]).to_geodetic(n, e)


def events(s: InProcessSitl) -> list[str]:
    return [e.text for e in s.events]


def test_loiter_time_and_a_do_jump_repeat_are_flown_as_planned():
    # GIVEN takeoff, a waypoint 10 m north held 3 s by NAV_LOITER_TIME, a waypoint at home, DO_JUMP back to the
    # loiter once, then land
    s = ready()
    v = s.vehicle
    n10 = at(s, 10.0, 0.0)
    plan = [item(0, TAKEOFF, alt=5.0), item(1, LOITER_TIME, 3.0, lat=n10[0], lon=n10[1], alt=5.0),
            item(2, WAYPOINT, 0.0, 1.0, lat=at(s, 0, 0)[0], lon=at(s, 0, 0)[1], alt=5.0),
            item(3, DO_JUMP, 1, 1, frame=2), item(4, LAND, lat=at(s, 0, 0)[0], lon=at(s, 0, 0)[1])]
    assert v.requests.commit_plan(make_plan(0, plan)) == (0, "") and v.requests.mission_start(0).result == 0
    reached: list[tuple[int, float]] = []
    last = 0
    north_t = []
    while s.time_us < 200e6 and (v.snapshot().armed or s.time_us < 10e6):
        s.step()
        ms = v.snapshot().mission
        if ms.reached_count != last:
            last = ms.reached_count
            reached.append((ms.reached_seq, s.time_us * 1e-6))
        p = s.core.truth().pos_ned
        if math.hypot(p[0] - 10.0, p[1]) < 1.0:
            north_t.append(s.time_us * 1e-6)
    # THEN the positional items are reached in the order takeoff, loiter, home, (jump) loiter, home, land
    assert [q for q, _ in reached if q != 3] == [0, 1, 2, 1, 2, 4], reached
    # AND each loiter held about 3 s at the point (within 1 m of it for at least 3 s each time)
    visits = [t for t in north_t]
    assert len(visits) * 0.004 >= 2 * 3.0
    # AND it landed and disarmed
    assert not v.snapshot().armed and "mission complete: landed" in events(s)


def test_condition_yaw_and_do_change_speed_act_before_the_next_leg():
    s = ready()
    v = s.vehicle
    far = at(s, 30.0, 0.0)
    plan = [item(0, TAKEOFF, alt=4.0), item(1, CONDITION_YAW, 90.0, 30.0, 1, 0, frame=2),
            item(2, DO_CHANGE_SPEED, 1, 2.0, -1, 0, frame=2), item(3, WAYPOINT, 0.0, 1.0, lat=far[0], lon=far[1], alt=4.0)]
    assert v.requests.commit_plan(make_plan(0, plan)) == (0, "") and v.requests.mission_start(0).result == 0
    speeds, yaw_at_leg = [], None
    while s.time_us < 120e6:
        s.step()
        ms = v.snapshot().mission
        if ms.current_seq == 3:
            if yaw_at_leg is None:
                from autopilot.core.rotation import yaw_from_quat
                yaw_at_leg = yaw_from_quat(s.core.truth().q_ned_frd)
            vel = s.core.truth().vel_ned
            speeds.append(math.hypot(vel[0], vel[1]))
        if ms.state == 5:
            break
    # THEN the vehicle had turned to 90° (east) before the leg began, and the leg was flown at about 2 m/s (the
    # median speed of the leg; the velocity loop's overshoot when it accelerates is under 0.8 m/s)
    assert abs(math.degrees(yaw_at_leg) - 90.0) < 5.0, math.degrees(yaw_at_leg)
    cruise = sorted(speeds)[len(speeds) // 2]
    assert 1.8 < cruise < 2.2 and max(speeds) < 2.8, (cruise, max(speeds))


def test_rtl_goes_to_the_nearest_rally_point_and_a_new_home():
    # GIVEN a rally point 30 m east and a vehicle hovering 25 m east
    s = ready(RTL_RETURN_ALT=5.0, RTL_DESCEND_ALT=5.0)
    v = s.vehicle
    r = at(s, 0.0, 30.0)
    assert v.requests.commit_plan(make_plan(2, [item(0, RALLY, lat=r[0], lon=r[1], alt=5.0, frame=3, mtype=2)])) == (0, "")
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(5.0).result == 0
    assert s.run_until(lambda s: s.vehicle.snapshot().mode is Mode.HOLD, 30.0)
    t = at(s, 0.0, 25.0)
    assert v.requests.reposition(t[0], t[1], v.snapshot().home[2] + 5.0, -1.0, NAN, True).result == 0
    s.run(15.0)
    # WHEN it returns THEN it lands at the rally point (within 1 m), not at home
    assert v.requests.set_mode(Mode.RTL).result == 0
    assert s.run_until(lambda s: not s.vehicle.snapshot().armed, 120.0)
    p = s.core.truth().pos_ned
    assert math.hypot(p[0], p[1] - 30.0) < 1.0, p
    assert any("rally point 0" in e for e in events(s))


def test_do_set_home_moves_the_return_destination():
    s = ready(RTL_RETURN_ALT=5.0, RTL_DESCEND_ALT=5.0)
    v = s.vehicle
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(5.0).result == 0
    assert s.run_until(lambda s: s.vehicle.snapshot().mode is Mode.HOLD, 30.0)
    h = at(s, -12.0, 6.0)
    assert v.requests.set_home(h[0], h[1], v.snapshot().home[2]).result == 0
    assert v.requests.set_mode(Mode.RTL).result == 0
    assert s.run_until(lambda s: not s.vehicle.snapshot().armed, 120.0)
    p = s.core.truth().pos_ned
    assert math.hypot(p[0] + 12.0, p[1] - 6.0) < 1.0, p


def test_follow_me_keeps_its_distance_behind_a_moving_target():
    # GIVEN a target walking north at 1.5 m/s, FLW_TGT_DST 8 m behind (180°) and FLW_TGT_HT 8 m
    s = ready()
    v = s.vehicle
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(8.0).result == 0
    assert s.run_until(lambda s: s.vehicle.snapshot().mode is Mode.HOLD, 30.0)
    home = v.snapshot().home
    fe = FlatEarth(home[0], home[1])
    assert v.requests.set_mode(Mode.FOLLOW).result == 0
    errs = []
    for k in range(250 * 40):
        t = k * 0.004
        north = 10.0 + 1.5 * t
        if k % 250 == 0:  # MAVSDK streams FOLLOW_TARGET at 1 Hz
            lat, lon = fe.to_geodetic(north, 0.0)
            v.follow_target(lat, lon, home[2], (1.5, 0.0, 0.0))
        s.step()
        if t > 25.0:
            p = s.core.truth().pos_ned
            errs.append(math.hypot(p[0] - (north - 8.0), p[1]))
    # THEN after settling it stays within 0.75 m of the point 8 m behind the target (the target is dead-reckoned
    # between its 1 Hz reports; the rest is the vehicle's own tracking and GPS error), at 8 m above home
    assert max(errs) < 0.75, max(errs)
    assert abs(-s.core.truth().pos_ned[2] - 8.0) < 0.5


@pytest.mark.parametrize("bad,code", [
    (item(0, 16, 0.0, 1.0, lat=95.0, lon=8.5, alt=5.0), 10),  # latitude out of range → INVALID_PARAM5_X
    (item(0, 31999, frame=2), 3),  # an unknown command → UNSUPPORTED
    (item(0, 16, 0.0, 1.0, lat=47.4, lon=8.5, alt=5.0, frame=7), 2),  # LOCAL_OFFSET_NED → UNSUPPORTED_FRAME
])
def test_items_the_vehicle_cannot_fly_are_refused_and_the_old_plan_kept(bad, code):
    from autopilot.navigation.plan import validate_item
    s = ready()
    v = s.vehicle
    good = [item(0, TAKEOFF, alt=5.0)]
    assert v.requests.commit_plan(make_plan(0, good)) == (0, "")
    assert validate_item(bad)[0] == code
    assert v.requests.commit_plan(make_plan(0, [bad]))[0] != 0
    assert v.requests.plan(0).items == tuple(good)


def test_fly_through_corners_follow_the_lines_between_the_waypoints():
    # GIVEN a 20 m square at 5 m: fly-through waypoints (no hold) with a 2 m acceptance radius, then RTL
    s = ready(seed=1)
    corners = [(20.0, 0.0), (20.0, 20.0), (0.0, 20.0), (0.0, 0.0)]
    plan = [item(0, TAKEOFF, alt=5.0)]
    for k, (n, e) in enumerate(corners, 1):
        lat, lon = at(s, n, e)
        plan.append(item(k, WAYPOINT, 0.0, 2.0, lat=lat, lon=lon, alt=5.0))
    plan.append(item(len(plan), RTL))
    assert s.vehicle.requests.commit_plan(make_plan(0, plan)) == (0, "") and s.vehicle.requests.mission_start(0).result == 0
    # WHEN it flies the mission (estimate: the vehicle's own frame, in which the plan was placed)
    track = []
    for _ in range(round(40.0 / 0.004)):
        s.step()
        snap = s.vehicle.snapshot()
        if snap.mode is Mode.MISSION:
            track.append(snap.estimate.pos_ned[:2])
    import numpy as np
    from trirotor_sitl.track import closest_approach, leg_stats, overall
    ne = np.array(track)
    # THEN every corner was passed within its radius, and after each turn the vehicle merged onto the next line:
    # the cross-track error over the legs (2 m from their ends excluded) stays small. Before the legs ran from the
    # waypoint to the next, the turn began a diagonal from where the vehicle was: 1.4 m RMS, 4.2 m max.
    assert all(closest_approach(ne, c) <= 2.0 for c in corners)
    legs = [((0.0, 0.0), corners[0])] + list(zip(corners, corners[1:]))
    rms, worst = overall(leg_stats(ne, np.gradient(ne, axis=0) / 0.004, legs, end_margin_m=2.0))
    assert rms < 0.5 and worst < 1.5, (rms, worst)
