"""A fly-through waypoint missed and recovered, in one process (PX4's test_multicopter_missed_waypoint.cpp
scenario, judged on truth): a mission north at 10 m/s whose home altitude drops 5 m while the vehicle is 6–12 m
short of waypoint 2, 20 m above home. The waypoint moves down with home (PX4 re-resolves it); the vehicle, held to
MPC_Z_V_AUTO_DN 1 m/s, cannot get down in time, passes it out of its acceptance, and must come back and take it —
not take it 5 m too high, and not fly on along the line (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

from autopilot.core.topics import Mode
from autopilot.navigation.plan import make_plan
from tests.integration.test_navigation_inprocess import LAND, TAKEOFF, WAYPOINT, at, item, ready


def test_a_waypoint_moved_down_under_the_vehicle_is_missed_then_flown_back_to_and_taken():
    s = ready(seed=3, NAV_ACC_RAD=2.0, NAV_MC_ALT_RAD=0.8, MPC_XY_VEL_MAX=12.0, MPC_XY_CRUISE=10.0,
              MPC_Z_V_AUTO_DN=1.0)
    v = s.vehicle
    wps = [(0.0, 20.0), (60.0, 20.0), (100.0, 20.0), (140.0, 20.0), (140.0, 5.0)]
    items = []
    for k, (north, alt) in enumerate(wps):
        lat, lon = at(s, north, 0.0)
        cmd = TAKEOFF if k == 0 else LAND if k == 4 else WAYPOINT
        items.append(item(k, cmd, 0.0, 2.0 if cmd == WAYPOINT else 0.0, 0.0, 0.0, lat, lon, alt, frame=6))
    assert v.requests.commit_plan(make_plan(0, items)) == (0, "")
    assert v.requests.arm(False).result == 0 and v.requests.set_mode(Mode.MISSION).result == 0
    home = v.snapshot().home
    # WHEN the vehicle is 6–12 m short of waypoint 2 at speed, home is lowered by 5 m
    assert s.run_until(lambda s: s.vehicle.snapshot().mission.current_seq == 2 and 88.0 <= s.core.truth().pos_ned[0] <= 94.0
                       and s.core.truth().vel_ned[0] > 5.0, 120.0)
    assert v.requests.set_home(home[0], home[1], home[2] - 5.0).result == 0
    wp2_d = -(20.0 - 5.0)  # [m] NED down of waypoint 2 now (home 5 m lower than the origin)
    # THEN it is not taken until the vehicle has been within its acceptance (2 m, 0.8 m) of where it now is
    taken_near, farthest = None, 0.0
    for _ in range(round(60.0 / 0.004)):
        s.step()
        p = s.core.truth().pos_ned
        d = math.hypot(p[0] - 100.0, p[1])
        farthest = max(farthest, d if p[0] > 100.0 else 0.0)
        if s.vehicle.snapshot().mission.current_seq > 2:
            taken_near = (d, p[2] - wp2_d)
            break
    assert taken_near is not None, "waypoint 2 never taken"
    # (the GPS error of the run: 0.5 m between the estimate that takes it and truth)
    assert taken_near[0] < 2.0 + 0.5 and abs(taken_near[1]) < 0.8 + 0.5, taken_near
    # AND the miss stays a miss: the vehicle brakes and comes back, no more than a braking distance past it
    # (10 m/s at MPC_ACC_HOR 3 m/s² is 17 m; PX4's test fails a flight 10 m further out over 10 s)
    assert farthest < 17.0, farthest
    assert s.run_until(lambda s: not s.vehicle.snapshot().armed, 120.0)
