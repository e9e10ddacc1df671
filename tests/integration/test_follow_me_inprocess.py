"""Follow-me flown by the whole stack in one process, PX4's straight-line case (test_multicopter_follow_me.py) with
its target simulator: a target walking north at 2 m/s in 2 m steps at 1 Hz, 1 m of noise on each report, the
follow angle changed behind → front → front right → front left; judged on truth (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math
import random

import pytest

from autopilot.core.geo import FlatEarth
from autopilot.core.topics import Mode
from tests.integration.test_navigation_inprocess import ready

NAN = math.nan
CHANGES = {5: 180.0, 20: 0.0, 35: 45.0, 55: -45.0}  # report index → FLW_TGT_FA (PX4's case)
DIST_M = 8.0


def _fly_straight_line(stream_velocity: bool, seed: int) -> dict[float, float]:
    s = ready(seed=seed, FLW_TGT_HT=10.0, FLW_TGT_DST=DIST_M, FLW_TGT_FA=0.0, FLW_TGT_MAX_VEL=15.0)
    v = s.vehicle
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(10.0).result == 0
    assert s.run_until(lambda s: s.vehicle.snapshot().mode is Mode.HOLD, 30.0)
    home = v.snapshot().home
    fe = FlatEarth(home[0], home[1])
    p0 = s.core.truth().pos_ned
    target = [p0[0], p0[1]]
    assert v.requests.set_mode(Mode.FOLLOW).result == 0
    worst: dict[float, float] = {}
    angle, check_from = 0.0, 15
    for i in range(75):
        if i in CHANGES:
            angle = CHANGES[i]
            v.set_param("FLW_TGT_FA", angle)
            check_from = i + 10  # PX4 gives the vehicle 10 reports to settle
        if i > 5:
            target[0] += 2.0
        p = s.core.truth().pos_ned
        if i >= check_from:
            a = math.radians(angle)
            err = math.hypot(p[0] - target[0] - DIST_M * math.cos(a), p[1] - target[1] - DIST_M * math.sin(a))
            worst[angle] = max(worst.get(angle, 0.0), err)
            assert abs(-p[2] - 10.0) < 1.5, p  # PX4: relative altitude within 1.5 m
        rng = random.Random(i)  # PX4's deterministic noise: 1 m on the position, 0.1 m/s on the velocity
        lat, lon = fe.to_geodetic(target[0] + rng.gauss(0.0, 1.0), target[1] + rng.gauss(0.0, 1.0))
        vel = (2.0 + rng.gauss(0.0, 0.1), rng.gauss(0.0, 0.1), 0.0) if stream_velocity and i > 5 else (NAN,) * 3
        v.follow_target(lat, lon, home[2], vel)
        assert s.run_until(lambda s: False, 1.0) is False
    return worst


@pytest.mark.parametrize("stream_velocity", [False, True], ids=["position", "position_and_velocity"])
def test_follow_me_holds_each_follow_angle_around_a_walking_target(stream_velocity):
    # GIVEN PX4's straight-line case WHEN the target walks north and the follow angle changes
    worst = _fly_straight_line(stream_velocity, seed=3)
    # THEN after PX4's 10 s to settle the vehicle is within 3 m of the point FLW_TGT_DST from the target at the
    # asked angle, for every angle (PX4's test allows 11 m per axis). The budget: the reports' 1 m noise halved by
    # the estimator, the target's 2 m steps between reports, the vehicle's own tracking and GPS error.
    assert set(worst) == {180.0, 0.0, 45.0, -45.0}
    assert max(worst.values()) < 3.0, worst


def test_velocity_only_reports_are_ignored_with_a_warning_and_the_vehicle_stays():
    # GIVEN follow-me at 10 m WHEN only velocities arrive for 15 s, as MAVSDK sends them (NaN position: INT32_MIN
    # latitude and longitude, NaN altitude; PX4's "velocity streaming only" case)
    s = ready(seed=4)
    v = s.vehicle
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(10.0).result == 0
    assert s.run_until(lambda s: s.vehicle.snapshot().mode is Mode.HOLD, 30.0)
    p0 = s.core.truth().pos_ned
    assert v.requests.set_mode(Mode.FOLLOW).result == 0
    for _ in range(15):
        v.follow_target(-214.7483648, -214.7483648, NAN, (2.0, 1.0, 0.5))
        s.run_until(lambda s: False, 1.0)
    # THEN the vehicle has not moved (PX4 allows 4 m; the hold's own wander is decimetres) and said why once
    p = s.core.truth().pos_ned
    assert math.dist(p, p0) < 1.0, (p, p0)
    texts = [e.text for e in s.events if "follow target" in e.text]
    assert texts == ["follow target: report without a valid position ignored"], texts


def test_mavsdks_example_target_far_from_the_vehicle_is_flown_to_within_the_tilt_limit():
    # GIVEN MAVSDK's follow_me_example: follow-me entered at 2.5 m with FLW_TGT_DST 2 m, FLW_TGT_MAX_VEL 10 m/s,
    # FLW_TGT_RS 0.02 and a target reporting 480 m AMSL (below home: the vehicle flies at the 1 m floor), its first
    # location 33 m north of the vehicle, then 43 m west of that
    s = ready(seed=2, FLW_TGT_DST=2.0, FLW_TGT_FA=0.0, FLW_TGT_RS=0.02, FLW_TGT_ALT_M=2, FLW_TGT_MAX_VEL=10.0)
    v = s.vehicle
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(2.5).result == 0
    s.run(8.0)
    assert v.requests.set_mode(Mode.FOLLOW).result == 0
    s.run(8.0)
    worst_tilt = 0.0
    for lat, lon in [(47.398039859999997, 8.5455725400000002)] * 2 + [(47.398036222362471, 8.5450146439425509)] * 3:
        v.follow_target(lat, lon, 480.0, (0.0, 0.0, 0.0))
        for _ in range(250):
            s.step()
            q = s.core.truth().q_ned_frd
            cos_tilt = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])  # R_ned_frd[2][2]
            worst_tilt = max(worst_tilt, math.degrees(math.acos(max(-1.0, min(1.0, cos_tilt)))))
    # THEN it flies there within the position controller's tilt limit (MPC_TILTMAX_AIR 45°), never near
    # FD_FAIL_ANGLE; before, the orbit's 10 m/s feed-forward spun round a 2 m circle while the vehicle was 33 m
    # out, the tilt reached ~60° and in SITL the flight was terminated for loss of control
    assert worst_tilt < 45.0, worst_tilt
    assert not v.snapshot().crashed and v.snapshot().mode is Mode.FOLLOW
    p = s.core.truth().pos_ned
    assert math.hypot(p[0], p[1]) > 5.0, p  # and it is on its way
