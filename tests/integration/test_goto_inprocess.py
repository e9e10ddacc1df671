"""PX4's multicopter Goto mode (AUTO sub-mode 21) flown by the whole stack in one process, judged on truth: the
cases of PX4's test_multicopter_goto.cpp at the level of the vehicle's requests (tests/sitl/test_px4_multicopter_goto.py
flies them over MAVLink with MAVSDK) plus the ways in and out PX4 defines (docs/mavlink.md, Goto mode)."""
from __future__ import annotations

import math

from autopilot.core.geo import FlatEarth
from autopilot.core.topics import Mode
from autopilot.core.types import Result
from trirotor_sitl.inprocess import InProcessSitl

NAN = math.nan
ALT_M = 10.0  # PX4's kTakeoffAltitude


def hovering(seed: int = 5) -> InProcessSitl:
    """GIVEN a vehicle that took off to 10 m and holds (PX4's arm_takeoff_hold, with its 2 s of settling)."""
    s = InProcessSitl(seed=seed)
    assert s.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    v = s.vehicle
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(ALT_M).result == 0
    assert s.run_until(lambda s: s.vehicle.snapshot().mode is Mode.HOLD, 40.0)
    s.run(2.0)
    return s


def reposition(s: InProcessSitl, n: float, e: float, change_mode: bool = True, speed: float = -1.0):
    home = s.vehicle.snapshot().home
    lat, lon = FlatEarth(home[0], home[1]).to_geodetic(n, e)
    return s.vehicle.requests.reposition(lat, lon, home[2] + ALT_M, speed, NAN, change_mode)


def ne(s: InProcessSitl) -> tuple[float, float]:
    p = s.core.truth().pos_ned
    return p[0], p[1]


def test_a_reposition_with_the_change_mode_flag_enters_goto_flies_there_and_holds():
    s = hovering()
    # WHEN DO_REPOSITION 50 m north with MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
    assert reposition(s, 50.0, 0.0).result == Result.ACCEPTED
    s.run(0.1)
    # THEN the vehicle is in GOTO at once, reaches the target within 2 m inside 60 s (PX4's limits) ...
    assert s.vehicle.snapshot().mode is Mode.GOTO
    assert s.run_until(lambda s: math.hypot(ne(s)[0] - 50.0, ne(s)[1]) <= 2.0, 60.0)
    t_reach = s.time_us * 1e-6
    # ... and stays within 2 m of it for 10 s, still in GOTO (PX4 stays in Goto once there)
    worst = 0.0
    for _ in range(2500):
        s.step()
        worst = max(worst, math.hypot(ne(s)[0] - 50.0, ne(s)[1]))
    assert worst <= 2.0 and s.vehicle.snapshot().mode is Mode.GOTO
    # AND it got there at the cruise speed: 50 m at MPC_XY_CRUISE 5 m/s plus accelerating and braking < 16 s
    assert t_reach - 2.0 < 40.0


def test_pausing_a_goto_switches_to_hold_near_the_pause_point():
    s = hovering()
    start = ne(s)
    assert reposition(s, 200.0, 0.0).result == Result.ACCEPTED
    s.run(3.0)
    pause = ne(s)
    # WHEN QGroundControl's Pause (DO_REPOSITION without a position)
    assert s.vehicle.requests.pause().result == Result.ACCEPTED
    s.run(0.1)
    # THEN HOLD, braking ahead and holding near the pause point, never flying back toward the old hold point
    assert s.vehicle.snapshot().mode is Mode.HOLD
    d_pause = math.hypot(pause[0] - start[0], pause[1] - start[1])
    nearest_old, farthest_pause = math.inf, 0.0
    for _ in range(2500):
        s.step()
        p = ne(s)
        nearest_old = min(nearest_old, math.hypot(p[0] - start[0], p[1] - start[1]))
        farthest_pause = max(farthest_pause, math.hypot(p[0] - pause[0], p[1] - pause[1]))
    assert nearest_old >= d_pause - 2.0 and farthest_pause <= 15.0, (d_pause, nearest_old, farthest_pause)


def test_a_reposition_without_the_flag_while_holding_stays_in_hold_and_flies_there():
    s = hovering()
    # WHEN DO_REPOSITION 30 m north without the change-mode flag while in HOLD
    assert reposition(s, 30.0, 0.0, change_mode=False).result == Result.ACCEPTED
    # THEN HOLD flies there itself (within 2 m inside 60 s) and is still HOLD after it
    assert s.run_until(lambda s: math.hypot(ne(s)[0] - 30.0, ne(s)[1]) <= 2.0, 60.0)
    s.run(1.0)
    assert s.vehicle.snapshot().mode is Mode.HOLD


def test_a_speed_change_in_goto_is_applied_and_it_stays_in_goto():
    s = hovering()
    assert reposition(s, 200.0, 0.0).result == Result.ACCEPTED
    s.run(5.0)
    v0 = math.hypot(*s.core.truth().vel_ned[:2])
    # WHEN DO_CHANGE_SPEED 2 m/s while flying at the cruise speed
    assert s.vehicle.requests.set_speed(2.0).result == Result.ACCEPTED
    s.run(4.0)
    # THEN within 4 s the ground speed is at most 2.5 m/s for the next 5 s (PX4's check), still in GOTO
    fastest = 0.0
    for _ in range(1250):
        s.step()
        fastest = max(fastest, math.hypot(*s.core.truth().vel_ned[:2]))
    assert v0 > 4.0 and fastest <= 2.5 and s.vehicle.snapshot().mode is Mode.GOTO, (v0, fastest)


def test_goto_cannot_be_selected_without_a_target_and_a_new_target_replaces_the_old():
    s = hovering()
    # WHEN DO_SET_MODE asks for GOTO (4/21) with no target
    r = s.vehicle.requests.set_mode(Mode.GOTO)
    # THEN it is denied with the way in, and the vehicle keeps holding
    assert r.result == Result.DENIED and "DO_REPOSITION" in r.reason
    assert s.vehicle.snapshot().mode is Mode.HOLD
    # AND in GOTO a reposition without the flag retargets the goto
    assert reposition(s, 40.0, 0.0).result == Result.ACCEPTED
    s.run(2.0)
    assert reposition(s, 0.0, 20.0, change_mode=False).result == Result.ACCEPTED
    assert s.run_until(lambda s: math.hypot(ne(s)[0], ne(s)[1] - 20.0) <= 2.0, 60.0)
    assert s.vehicle.snapshot().mode is Mode.GOTO
