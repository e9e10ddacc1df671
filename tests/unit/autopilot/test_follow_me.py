"""Follow-me: the target estimator (autopilot/navigation/follow_target.py) and the follow task's geometry and stick
adjustment (autopilot/navigation/tasks/follow.py), GIVEN / WHEN / THEN."""
from __future__ import annotations

import math

import pytest

from autopilot.core.cycle import HEALTH_ALL_OK, VehicleEstimate
from autopilot.core.topics import ManualInput
from autopilot.navigation import follow_target as ft
from autopilot.navigation.params import NavParams
from autopilot.navigation.tasks.base import TaskContext
from autopilot.navigation.tasks.follow import (ANGLE_ADJUST_RAD_S, DIST_ADJUST_MPS, HEIGHT_ADJUST_MPS,
                                               FollowTask)

NAN = math.nan
S = 1_000_000


def test_positions_alone_teach_the_estimator_the_velocity():
    # GIVEN a target reporting only positions (MAVSDK sends NaN velocity), walking north at 2 m/s, at 1 Hz
    e = ft.TargetEstimator()
    for k in range(30):
        assert e.report((2.0 * k, 0.0, 0.0), (NAN, NAN, NAN), k * S) == ""
    # THEN the estimate converges on its position and velocity (no lag on a steady walk)
    t = e.target(29 * S)
    assert t is not None and t.vel_ned[0] == pytest.approx(2.0, abs=0.05) and t.pos_ned[0] == pytest.approx(58.0,
                                                                                                             abs=0.1)


def test_a_burst_of_reports_does_not_teach_a_speed_no_target_has():
    # GIVEN MAVSDK's follow_me_example: positions only, the target standing 2 s at one place, then two reports
    # 10 ms apart 24 m apart (MAVSDK resends the last one as it sends a new one)
    e = ft.TargetEstimator()
    for k in range(3):
        assert e.report((33.0, -43.0, 0.0), (NAN, NAN, NAN), k * S) == ""
    assert e.report((9.6, -43.0, 0.0), (NAN, NAN, NAN), 2 * S + 10_000) == ""
    # THEN the velocity learnt is what a 24 m step in MIN_DT_S can teach at most, never more than MAX_TARGET_SPEED
    # (before: 0.2 · 24 m / 0.01 s = 480 m/s, and the follow point ran 470 m away in a second)
    t = e.target(2 * S + 10_000)
    assert t is not None
    speed = math.hypot(t.vel_ned[0], t.vel_ned[1])
    assert speed <= min(ft.BETA * 24.0 / ft.MIN_DT_S, ft.MAX_TARGET_SPEED) + 1e-9, t.vel_ned


def test_a_first_report_with_a_speed_no_target_has_is_limited_too():
    # GIVEN no target yet WHEN the first report says 100 m/s north (a bad app) THEN the estimate starts at the
    # fastest target followed, not at 100 m/s (before: taken as it was, only later reports were limited)
    e = ft.TargetEstimator()
    assert e.report((0.0, 0.0, 0.0), (100.0, 0.0, 0.0), S) == ""
    t = e.target(S)
    assert t is not None and math.hypot(t.vel_ned[0], t.vel_ned[1]) == pytest.approx(ft.MAX_TARGET_SPEED)


@pytest.mark.parametrize("lat,lon", [(NAN, NAN), (-214.7483648, -214.7483648), (0.0, 0.0), (91.0, 8.0)])
def test_a_report_without_a_valid_position_is_refused(lat, lon):
    # GIVEN MAVSDK's velocity-only report (NaN latitude, sent as INT32_MIN · 1e-7), or no fix at all
    # THEN it is not a valid fix, and the estimator refuses it: no target to follow
    assert not ft.valid_global(lat, lon, 500.0)
    e = ft.TargetEstimator()
    assert e.report(None, (2.0, 1.0, 0.5), S) != "" and e.target(S) is None


def test_a_far_jump_is_refused_and_a_lost_target_is_taken_afresh():
    # GIVEN a target standing at the origin
    e = ft.TargetEstimator()
    e.report((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0)
    # WHEN it reports 500 m away a second later THEN the report is refused and the estimate stays
    assert "jump" in e.report((500.0, 0.0, 0.0), (NAN, NAN, NAN), S)
    assert e.target(S).pos_ned == (0.0, 0.0, 0.0)
    # AND a move a walker can make is taken
    assert e.report((1.5, 0.0, 0.0), (NAN, NAN, NAN), 2 * S) == ""
    # AND after LOST_S with nothing but jumps the target is lost, and the next valid report starts it again
    assert e.target(2 * S + round(ft.LOST_S * 1e6) + 1) is None
    assert e.report((500.0, 0.0, 0.0), (NAN, NAN, NAN), 8 * S) == "" and e.target(8 * S).pos_ned[0] == 500.0


def _ctx(now_us: int, pos_ned, target, manual=None, nav=None) -> TaskContext:
    est = VehicleEstimate(time_us=now_us, pos_ned=pos_ned, vel_ned=(0.0, 0.0, 0.0), q_ned_frd=(1.0, 0.0, 0.0, 0.0),
                          omega_frd=(0.0, 0.0, 0.0), gyro_bias_frd=(0.0, 0.0, 0.0), accel_ned=(0.0, 0.0, 0.0),
                          origin_lat_deg=47.0, origin_lon_deg=8.0, origin_alt_m=488.0, health=HEALTH_ALL_OK)
    return TaskContext(now_us=now_us, dt_s=0.004, est=est, landed=False, home_ned=(0.0, 0.0, 0.0),
                       nav=nav or NavParams(), manual=manual, follow=target)


def _sticks(pitch=0.0, roll=0.0, throttle=0.5) -> ManualInput:
    return ManualInput(0, pitch, roll, throttle, 0.0, 0, (255, 190))


def _run(task, seconds, pos_ned, target, manual=None, nav=None, t0_us=0):
    out = None
    for k in range(round(seconds / 0.004)):
        out = task.update(_ctx(t0_us + k * 4000, pos_ned, target, manual, nav))
    return out


def test_a_new_follow_angle_is_reached_by_orbiting_at_the_tangential_speed_limit():
    # GIVEN a standing target at the origin and the vehicle 8 m behind it (south), follow angle 180°
    from autopilot.core.topics import FollowTarget
    nav = NavParams(follow_dist=8.0, follow_angle=math.pi, follow_max_vel=4.0, follow_height=10.0)
    tgt = FollowTarget((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0)
    task = FollowTask()
    task.activate(_ctx(0, (-8.0, 0.0, -10.0), tgt, nav=nav), None)
    sp = _run(task, 0.1, (-8.0, 0.0, -10.0), tgt, nav=nav).setpoint
    assert sp.pos_ned == pytest.approx((-8.0, 0.0, -10.0), abs=1e-6)
    # WHEN the angle changes to 90° (east of it)
    nav2 = NavParams(follow_dist=8.0, follow_angle=math.pi / 2, follow_max_vel=4.0, follow_height=10.0)
    sp = _run(task, 1.0, (-8.0, 0.0, -10.0), tgt, nav=nav2, t0_us=100_000).setpoint
    # THEN after 1 s the setpoint has moved round the circle by 4/8 rad (the shorter way), not across it, with the
    # orbit's tangential speed (4 m/s) as feed-forward
    a = math.atan2(sp.pos_ned[1], sp.pos_ned[0])
    assert math.hypot(sp.pos_ned[0], sp.pos_ned[1]) == pytest.approx(8.0, abs=1e-6)
    assert abs(a) == pytest.approx(math.pi - 0.5, abs=0.01)
    assert math.hypot(sp.vel_ned[0], sp.vel_ned[1]) == pytest.approx(4.0, abs=0.01)
    # AND it arrives at 90° in (π/2)/(4/8) = 3.1 s
    sp = _run(task, 2.5, (-8.0, 0.0, -10.0), tgt, nav=nav2, t0_us=1_100_000).setpoint
    assert sp.pos_ned[:2] == pytest.approx((0.0, 8.0), abs=0.01)


def test_sticks_adjust_distance_height_and_angle_at_pxs_rates():
    from autopilot.core.topics import FollowTarget
    nav = NavParams(follow_dist=10.0, follow_angle=0.0, follow_max_vel=100.0, follow_height=10.0)
    tgt = FollowTarget((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0)
    task = FollowTask()
    task.activate(_ctx(0, (10.0, 0.0, -10.0), tgt, nav=nav), None)
    # WHEN the throttle is full for 1 s THEN the height rises by HEIGHT_ADJUST_MPS (less the deadzone's ramp: none at
    # full deflection)
    sp = _run(task, 1.0, (10.0, 0.0, -10.0), tgt, _sticks(throttle=1.0), nav).setpoint
    assert -sp.pos_ned[2] == pytest.approx(10.0 + HEIGHT_ADJUST_MPS, abs=0.01)
    # AND full pitch forward for 1 s lengthens the distance by DIST_ADJUST_MPS
    sp = _run(task, 1.0, (10.0, 0.0, -10.0), tgt, _sticks(pitch=1.0), nav, 1_000_000).setpoint
    assert math.hypot(sp.pos_ned[0], sp.pos_ned[1]) == pytest.approx(10.0 + DIST_ADJUST_MPS, abs=0.01)
    # AND full roll right for 0.5 s turns the follow angle clockwise by ANGLE_ADJUST_RAD_S · 0.5
    sp = _run(task, 0.5, (10.0, 0.0, -10.0), tgt, _sticks(roll=1.0), nav, 2_000_000).setpoint
    assert math.atan2(sp.pos_ned[1], sp.pos_ned[0]) == pytest.approx(ANGLE_ADJUST_RAD_S * 0.5, abs=0.01)
    # AND centred sticks (within the deadzone) change nothing
    before = sp.pos_ned
    sp = _run(task, 1.0, (10.0, 0.0, -10.0), tgt, _sticks(pitch=0.05, roll=-0.05, throttle=0.52), nav,
              2_500_000).setpoint
    assert sp.pos_ned == pytest.approx(before, abs=1e-6)


def test_a_target_reporting_a_low_gps_altitude_never_brings_the_vehicle_below_the_floor():
    # GIVEN FLW_TGT_ALT_M 2 (height above the target's GPS altitude), 8 m, and a target 8 m below home (MAVSDK's
    # follow_me_example: 480 m AMSL, home at 488 m)
    from autopilot.core.topics import FollowTarget
    from autopilot.navigation.tasks.follow import MIN_HEIGHT_M
    nav = NavParams(follow_dist=2.0, follow_angle=0.0, follow_height=8.0, follow_alt_mode=2)
    tgt = FollowTarget((30.0, 0.0, 8.0), (0.0, 0.0, 0.0), 0)
    task = FollowTask()
    task.activate(_ctx(0, (0.0, 0.0, -2.5), tgt, nav=nav), None)
    sp = _run(task, 0.5, (0.0, 0.0, -2.5), tgt, nav=nav).setpoint
    # THEN the place is MIN_HEIGHT_M above home, not on the ground
    assert sp.pos_ned[2] == pytest.approx(-MIN_HEIGHT_M)


def test_a_slow_drift_of_a_standing_target_does_not_turn_the_follow_point():
    # GIVEN a standing target whose position-only estimate drifts at 0.7 m/s (1 m of report noise at 1 Hz does
    # that), and the vehicle 8 m behind it (south, follow angle 180°)
    from autopilot.core.topics import FollowTarget
    nav = NavParams(follow_dist=8.0, follow_angle=math.pi, follow_max_vel=8.0, follow_height=10.0)
    tgt = FollowTarget((0.0, 0.0, 0.0), (0.0, 0.7, 0.0), 0)
    task = FollowTask()
    task.activate(_ctx(0, (-8.0, 0.0, -10.0), tgt, nav=nav), None)
    sp = _run(task, 0.5, (-8.0, 0.0, -10.0), tgt, nav=nav).setpoint
    # THEN the course is not taken from it (under COURSE_MIN_SPEED, 1 m/s): the point stays south of the target
    assert math.atan2(sp.pos_ned[1], sp.pos_ned[0]) == pytest.approx(math.pi, abs=0.1) or \
        math.atan2(sp.pos_ned[1], sp.pos_ned[0]) == pytest.approx(-math.pi + 0.35 * 0.5 / 8.0, abs=0.1)
