"""Smooth reference trajectories (navigation/trajectory.py): limits, minimum time, geometry, braking, orbit,
velocity smoothing, robustness (GIVEN / WHEN / THEN).

Limits are checked on the samples by finite differences: the mean acceleration over a step is the velocity
difference over dt, the mean jerk the acceleration difference over dt, and (the motion being a cubic within each
step) the position difference over dt equals the mean of the two velocity samples to within j dt² / 12.
"""
from __future__ import annotations

import math
import random

import pytest

from autopilot.core.topics import TrajectoryPoint
from autopilot.navigation.trajectory import (BrakeTrajectory, CircleTrajectory, JerkLimited1D, Limits,
                                             LineTrajectory, VelocityTrajectory, stopping_distance)

DT = 0.004  # [s] the control step
REL = 1e-9  # rounding allowance on a limit


def run(traj, t_max: float, dts=None) -> tuple[list[float], list[TrajectoryPoint]]:
    """Step traj until done (and one more second) or t_max; returns the sample times and points."""
    rng = random.Random(5)
    ts, ps, t, t_done = [0.0], [traj.point()], 0.0, None
    while t < t_max:
        dt = DT if dts is None else rng.uniform(*dts)
        p = traj.step(dt)
        t += dt
        ts.append(t)
        ps.append(p)
        if p.done and t_done is None:
            t_done = t
        if t_done is not None and t > t_done + 1.0:
            break
    return ts, ps


def first_done(ts, ps) -> float:
    return next(t for t, p in zip(ts, ps) if p.done)


def norm(v) -> float:
    return math.sqrt(sum(x * x for x in v))


def check_limits(ts, ps, lim: Limits, jerk_per_axis: bool = False, speed: bool = True) -> None:
    """Speed (unless it started beyond), acceleration and jerk (its 3-D norm, or horizontal and vertical apart)
    of every sample and step within the limits, and the position consistent with the velocity."""
    for k in range(len(ps) - 1):
        p0, p1, dt = ps[k], ps[k + 1], ts[k + 1] - ts[k]
        vh, vd = math.hypot(*p1.vel_ned[:2]), p1.vel_ned[2]
        assert not speed or vh <= lim.v_xy * (1 + REL) and -lim.v_up * (1 + REL) <= vd <= lim.v_down * (1 + REL)
        acc = [(p1.vel_ned[i] - p0.vel_ned[i]) / dt for i in range(3)]
        for a in (acc, p1.accel_ned):
            assert math.hypot(a[0], a[1]) <= lim.a_xy * (1 + REL) and abs(a[2]) <= lim.a_z * (1 + REL)
        jerk = [(p1.accel_ned[i] - p0.accel_ned[i]) / dt for i in range(3)]
        if jerk_per_axis:
            assert math.hypot(jerk[0], jerk[1]) <= lim.j * (1 + REL) and abs(jerk[2]) <= lim.j * (1 + REL)
        else:
            assert norm(jerk) <= lim.j * (1 + REL)
        for i in range(3):
            mean_v = 0.5 * (p0.vel_ned[i] + p1.vel_ned[i])
            assert (p1.pos_ned[i] - p0.pos_ned[i]) / dt == pytest.approx(mean_v, abs=lim.j * dt * dt / 12 + 1e-9)


def t_accel(v: float, a: float, j: float) -> float:
    """[s] jerk-limited time from rest to v (a = 0 at both ends): trapezoid v/a + a/j, or triangle 2√(v/j)."""
    return v / a + a / j if v >= a * a / j else 2.0 * math.sqrt(v / j)


# ---------------------------------------------------------------------------------------------------- limits
def test_limits_default_to_px4s_auto_values_and_scale_along_a_direction():
    # GIVEN PX4's defaults (MPC_XY_CRUISE, MPC_Z_V_AUTO_UP/DN, MPC_ACC_HOR, a_z, MPC_JERK_AUTO)
    lim = Limits()
    assert tuple(lim) == (5.0, 3.0, 1.5, 3.0, 3.0, 4.0)
    # WHEN the limits are taken along a 45° descent and a 45° climb in the north-down plane
    c = math.sqrt(0.5)
    v_dn, a_dn = lim.along(c, 0.0, c)
    v_up, _ = lim.along(c, 0.0, -c)
    # THEN the vertical part binds: v √½ ≤ 1.5 down, ≤ 3 up; the acceleration √½ a ≤ 3 on both parts
    assert v_dn == pytest.approx(1.5 / c) and v_up == pytest.approx(3.0 / c) and a_dn == pytest.approx(3.0 / c)
    assert lim.along(1.0, 0.0, 0.0) == (5.0, 3.0)


def test_stopping_distance_is_the_closed_form_of_the_symmetric_profile():
    # GIVEN a = 3 m/s², j = 4 m/s³ (A²/J = 2.25 m/s)
    a, j = 3.0, 4.0
    # THEN from 10 m/s (trapezoid): v²/(2A) + vA/(2J); from 2 m/s (triangle): v √(v/J)
    assert stopping_distance(10.0, 0.0, a, j) == pytest.approx(100 / 6 + 30 / 8, rel=1e-12)
    assert stopping_distance(2.0, 0.0, a, j) == pytest.approx(2.0 * math.sqrt(0.5), rel=1e-12)
    # AND down to an exit speed: (v² − v_e²)/(2A) + (v + v_e) A/(2J)
    assert stopping_distance(10.0, 0.0, a, j, 4.0) == pytest.approx(84 / 6 + 14 * 3 / 8, rel=1e-12)


# ---------------------------------------------------------------------------------------------------- line
def test_200m_leg_takes_the_analytic_minimum_time_and_ends_at_rest():
    # GIVEN a 200 m leg at v_xy = 10, a 3, j 4 from rest: v ≥ A²/J and the ramps take 2 × 20.4 m < 200 m, so
    # T_min = L/v + v/a + a/j = 24.083 s (accelerate, cruise, brake)
    lim = Limits(v_xy=10.0, a_xy=3.0, j=4.0)
    t_min = 200 / 10 + 10 / 3 + 3 / 4
    # WHEN the trajectory is stepped at 4 ms
    ts, ps = run(LineTrajectory((0, 0, -5), (200, 0, -5), lim), 40.0)
    # THEN it is done within 1 % of T_min (in fact within one step), at rest on the end point within 1 mm
    t_done = first_done(ts, ps)
    assert t_done == pytest.approx(t_min, rel=0.01) and abs(t_done - t_min) <= DT
    end = ps[-1]
    assert norm([end.pos_ned[0] - 200.0, end.pos_ned[1], end.pos_ned[2] + 5.0]) <= 1e-3
    assert end.vel_ned == (0.0, 0.0, 0.0) and end.accel_ned == (0.0, 0.0, 0.0)
    # AND it never passes the end point, and cruises at exactly v
    assert max(p.pos_ned[0] for p in ps) <= 200.0 + 1e-9
    assert max(p.vel_ned[0] for p in ps) == pytest.approx(10.0, rel=1e-12)
    check_limits(ts, ps, lim)


@pytest.mark.parametrize("dts", [None, (0.002, 0.006)], ids=["dt=4ms", "jittered-dt"])
def test_a_climbing_diagonal_leg_respects_every_limit_and_has_zero_cross_track(dts):
    # GIVEN a 3-D leg climbing 100 m over 30 m north and 40 m east, with the default limits
    start, end, lim = (0.0, 0.0, -2.0), (30.0, 40.0, -102.0), Limits()
    traj = LineTrajectory(start, end, lim)
    u = [(end[i] - start[i]) / norm([end[k] - start[k] for k in range(3)]) for i in range(3)]
    # WHEN it is stepped at a fixed or a jittered dt
    ts, ps = run(traj, 60.0, dts)
    # THEN speed, acceleration and jerk stay within the limits (the climb rate binds: v_line = 3 / sin γ)
    check_limits(ts, ps, lim)
    assert max(-p.vel_ned[2] for p in ps) == pytest.approx(lim.v_up, rel=1e-9)
    # AND the reference, its velocity and its acceleration lie exactly on the line
    for p in ps:
        r = [p.pos_ned[i] - start[i] for i in range(3)]
        for w in (r, p.vel_ned, p.accel_ned):
            cross = (w[1] * u[2] - w[2] * u[1], w[2] * u[0] - w[0] * u[2], w[0] * u[1] - w[1] * u[0])
            assert norm(cross) <= 1e-9
    assert ps[-1].done and ps[-1].pos_ned == end


def test_a_leg_started_while_moving_backwards_brakes_reverses_and_arrives():
    # GIVEN a 20 m leg north started while moving south at 3 m/s (v0_along = −3), a_xy 3, j 4
    lim = Limits()
    traj = LineTrajectory((0, 0, 0), (20, 0, 0), lim, v0_along=-3.0)
    # WHEN it is stepped
    ts, ps = run(traj, 40.0)
    # THEN the first step continues the motion (its velocity changes by at most j dt² / 2: no jump)
    assert ps[1].vel_ned[0] == pytest.approx(-3.0, abs=lim.j * DT * DT / 2 + 1e-12)
    # AND it reverses where the jerk-limited reversal says: ramp to A in A/J, hold A until v = 0, so the
    # farthest point back is v²/(2A) + vA/(2J) − A³/(24J²) = 2.5547 m (sampled: within A dt²/8 of the vertex)
    v, a, j = 3.0, lim.a_xy, lim.j
    back = v * v / (2 * a) + v * a / (2 * j) - a ** 3 / (24 * j * j)
    assert -min(p.pos_ned[0] for p in ps) == pytest.approx(back, abs=a * DT * DT / 8 + 1e-12)
    # AND it arrives at rest on the end, every limit kept
    assert ps[-1].done and ps[-1].pos_ned == (20.0, 0.0, 0.0)
    check_limits(ts, ps, lim)


def test_from_motion_projects_the_vehicle_motion_on_the_leg():
    # GIVEN a vehicle moving (3, 4, 0) m/s, accelerating (1, 0, 0) m/s², starting a leg due east
    traj = LineTrajectory.from_motion((0, 0, 0), (0, 50, 0), Limits(), (3.0, 4.0, 0.0), (1.0, 0.0, 0.0))
    # THEN the leg starts at the along-track speed 4 m/s and acceleration 0, on the line
    p = traj.point()
    assert traj.speed == 4.0 and p.vel_ned == (0.0, 4.0, 0.0) and p.accel_ned == (0.0, 0.0, 0.0)


def test_fly_through_meets_the_exit_speed_at_the_end_and_coasts_on():
    # GIVEN a 60 m leg east at 5 m/s that flies through its end at 2 m/s
    lim = Limits()
    traj = LineTrajectory((0, 0, 0), (0, 60, 0), lim, exit_speed=2.0)
    # WHEN it is stepped until done
    ts, ps = run(traj, 40.0)
    k = next(i for i, p in enumerate(ps) if p.done)
    # THEN it passes the end point within the step it is done, at exactly 2 m/s with no acceleration left
    assert ps[k - 1].pos_ned[1] < 60.0 <= ps[k].pos_ned[1] <= 60.0 + 2.0 * DT
    assert ps[k].vel_ned[1] == pytest.approx(2.0, rel=1e-12) and ps[k].accel_ned == (0.0, 0.0, 0.0)
    # AND it took the analytic time: accelerate to 5 (t_accel), cruise, brake 5 → 2 (Δv/A + A/J, Δv ≥ A²/J)
    d_acc = 5.0 * t_accel(5.0, 3.0, 4.0) / 2
    d_dec = stopping_distance(5.0, 0.0, 3.0, 4.0, 2.0)
    t_min = t_accel(5.0, 3.0, 4.0) + (60.0 - d_acc - d_dec) / 5.0 + 3.0 / 3.0 + 3.0 / 4.0
    assert first_done(ts, ps) == pytest.approx(t_min, abs=DT)
    # AND afterwards it coasts on along the line at the exit speed (done stays True)
    assert all(p.done and p.vel_ned == (0.0, 2.0, 0.0) for p in ps[k:])
    check_limits(ts, ps, lim)


def test_a_leg_begun_off_its_line_starts_where_the_reference_was_and_merges_onto_the_line():
    # GIVEN the leg (20, 0) → (20, 30) east, begun from a reference 0.6 m past the corner still moving north at
    # 2 m/s (a fly-through of the corner waypoint)
    lim = Limits()
    traj = LineTrajectory.from_motion((20, 0, -5), (20, 30, -5), lim, (2.0, 1.0, 0.0), (0.0, 0.0, 0.0),
                                      from_ned=(20.6, 0.2, -5.0))
    # THEN its first point is that reference, with that velocity (no jump)
    p0 = traj.point()
    assert p0.pos_ned == pytest.approx((20.6, 0.2, -5.0), abs=1e-12)
    assert p0.vel_ned == pytest.approx((2.0, 1.0, 0.0), abs=1e-12)
    # WHEN it runs to its end
    ts, ps = run(traj, 20.0)
    # THEN the offset turns back within the jerk-limited stopping distance (time-optimal: it reverses at full
    # deceleration rather than stopping first), is exactly zero well before the end, and the leg ends at rest there
    north = [p.pos_ned[0] for p in ps]
    k = next(i for i, n in enumerate(north) if n == 20.0)
    assert 20.6 + 1.0 < max(north) <= 20.6 + stopping_distance(2.0, 0.0, lim.a_xy, lim.j)
    assert all(n == 20.0 for n in north[k:])
    assert ps[k].pos_ned[1] < 15.0 and ps[-1].done and ps[-1].pos_ned == (20.0, 30.0, -5.0)
    # AND each axis stays within the horizontal limits while merging (acceleration ≤ a_xy per direction)
    assert all(abs(p.accel_ned[0]) <= lim.a_xy + 1e-9 and abs(p.accel_ned[1]) <= lim.a_xy + 1e-9 for p in ps)
    assert all(math.hypot(p.vel_ned[0], p.vel_ned[1]) <= math.hypot(lim.v_xy, lim.v_xy) + 1e-9 for p in ps)


# ---------------------------------------------------------------------------------------------------- brake
@pytest.mark.parametrize("vel,acc", [((4.0, 3.0, 0.0), (0.0, 0.0, 0.0)), ((3.0, -4.0, -1.0), (0.5, 0.2, 0.1)),
                                     ((0.0, 0.0, 2.0), (0.0, 0.0, 0.0)), ((0.0, 0.0, 0.0), (0.5, 0.0, 0.0))])
def test_brake_stops_where_it_predicted(vel, acc):
    # GIVEN a vehicle at (10, −5, −20) with some velocity and acceleration
    pos, lim = (10.0, -5.0, -20.0), Limits()
    traj = BrakeTrajectory(pos, vel, acc, lim)
    # WHEN it brakes
    ts, ps = run(traj, 20.0)
    k = next(i for i, p in enumerate(ps) if p.done)
    # THEN it comes to rest exactly on the predicted stop point, the step before within the snap window
    assert ps[-1].pos_ned == traj.stop_point_ned and ps[-1].vel_ned == (0.0, 0.0, 0.0)
    assert norm([ps[k - 1].pos_ned[i] - traj.stop_point_ned[i] for i in range(3)]) <= 1e-6
    check_limits(ts, ps, lim, speed=False)  # (it may start faster than the auto speeds)


def test_brake_from_cruise_stops_at_the_jerk_limited_distance():
    # GIVEN 5 m/s north, a 3, j 4: 5 ≥ A²/J, so D = v²/(2A) + vA/(2J) = 6.0417 m, in T = v/A + A/J
    traj = BrakeTrajectory((0, 0, 0), (5.0, 0, 0), (0, 0, 0), Limits())
    assert traj.stop_point_ned[0] == pytest.approx(25 / 6 + 15 / 8, rel=1e-12)
    ts, ps = run(traj, 10.0)
    assert first_done(ts, ps) == pytest.approx(5 / 3 + 3 / 4, abs=DT)


# ---------------------------------------------------------------------------------------------------- velocity
def test_velocity_trajectory_reaches_a_2mps_step_in_the_profile_time():
    # GIVEN a 2 m/s step north from rest, a 3, j 4: 2 < A²/J, a triangle with T = 2 √(Δv/J) = 1.414 s
    lim = Limits()
    traj = VelocityTrajectory(lim)
    traj.set_target((2.0, 0.0, 0.0))
    # WHEN it is stepped
    ts, ps = run(traj, 5.0)
    # THEN it reaches 2 m/s (a = 0) within one step of T, peaking at √(Δv J) = 2.83 m/s² ≤ A
    assert first_done(ts, ps) == pytest.approx(2 * math.sqrt(0.5), abs=DT)
    assert max(p.accel_ned[0] for p in ps) == pytest.approx(math.sqrt(8.0), abs=lim.j * DT)
    # AND the position integrates the velocity: the profile is point-symmetric, so x(T) = Δv T / 2
    k = next(i for i, p in enumerate(ps) if p.done)
    assert ps[k].pos_ned[0] - 2.0 * (ts[k] - 2 * math.sqrt(0.5)) == pytest.approx(math.sqrt(2.0), abs=1e-9)
    check_limits(ts, ps, lim)


def test_velocity_trajectory_changes_a_diagonal_velocity_along_a_straight_line():
    # GIVEN a change from rest to (3, −4, −1) m/s: limited to |v_xy| = 5 and a climb within v_up
    lim = Limits()
    traj = VelocityTrajectory(lim, (1.0, 2.0, -3.0))
    traj.set_target((6.0, -8.0, -1.0))
    assert traj.target == pytest.approx((3.0, -4.0, -1.0))
    # WHEN it is stepped, with a jittered dt
    ts, ps = run(traj, 10.0, (0.002, 0.006))
    # THEN the horizontal velocity keeps its direction (3, −4) and the horizontal acceleration stays ≤ a_xy
    for p in ps:
        assert p.vel_ned[0] * -4.0 - p.vel_ned[1] * 3.0 == pytest.approx(0.0, abs=1e-9)
    check_limits(ts, ps, lim, jerk_per_axis=True)
    assert ps[-1].vel_ned == (3.0, -4.0, -1.0)


def test_velocity_trajectory_vertical_target_is_limited_to_the_climb_and_descent_rates():
    traj = VelocityTrajectory(Limits())
    traj.set_target((0.0, 0.0, 9.0))
    assert traj.target == (0.0, 0.0, 1.5)
    traj.set_target((0.0, 0.0, -9.0))
    assert traj.target == (0.0, 0.0, -3.0)


# ---------------------------------------------------------------------------------------------------- circle
def test_circle_flies_clockwise_with_centripetal_acceleration_v2_over_r():
    # GIVEN an orbit of r = 20 m at +5 m/s (clockwise seen from above) about (10, 10) at 15 m height, from rest
    # at the north point; 5 ≥ A²/J, so the speed ramp takes v/A + A/J = 2.417 s
    lim, r, v = Limits(), 20.0, 5.0
    traj = CircleTrajectory((10.0, 10.0, -15.0), r, v, lim)
    # WHEN it is stepped until 1 s after the ramp
    ts, ps = run(traj, 10.0)
    assert first_done(ts, ps) == pytest.approx(5 / 3 + 3 / 4, abs=DT)
    # THEN it heads east first (clockwise: north → east), every point on the circle at the orbit's height
    assert ps[10].pos_ned[1] > 10.0 and ps[10].vel_ned[1] > 0.0
    for p in ps:
        assert math.hypot(p.pos_ned[0] - 10.0, p.pos_ned[1] - 10.0) == pytest.approx(r, rel=1e-12)
        assert p.pos_ned[2] == -15.0
    # AND at speed the acceleration is v²/r = 1.25 m/s², pointing to the centre
    p = ps[-1]
    radial = ((10.0 - p.pos_ned[0]) / r, (10.0 - p.pos_ned[1]) / r)
    assert math.hypot(*p.vel_ned[:2]) == pytest.approx(v, rel=1e-12)
    assert p.accel_ned[0] == pytest.approx(v * v / r * radial[0], abs=1e-12)
    assert p.accel_ned[1] == pytest.approx(v * v / r * radial[1], abs=1e-12)
    assert traj.yaw_rate == pytest.approx(v / r)


def test_circle_speed_is_capped_so_the_centripetal_acceleration_stays_within_a_xy():
    # GIVEN a 2 m orbit asked for 8 m/s: the cap is √(a_xy r) = 2.449 m/s (v²/r = a_xy)
    traj = CircleTrajectory((0, 0, -5), 2.0, -8.0, Limits())
    assert traj.speed_cmd == pytest.approx(-math.sqrt(6.0))
    ts, ps = run(traj, 5.0)
    assert math.hypot(*ps[-1].accel_ned[:2]) == pytest.approx(3.0, rel=1e-9)


def test_circle_approach_point_and_yaw_behaviours():
    # GIVEN an orbit of r = 10 m about the origin, the vehicle 30 m east
    traj = CircleTrajectory((0.0, 0.0, -10.0), 10.0, 3.0, Limits(), angle_rad=math.pi / 2)
    # THEN the nearest entry point is 10 m east at the orbit's height, at azimuth 90°
    assert traj.approach((0.0, 30.0, -2.0)) == pytest.approx((0.0, 10.0, -10.0))
    assert traj.angle_of((0.0, 30.0, -2.0)) == pytest.approx(math.pi / 2)
    # AND behaviour 0 faces the centre (west), behaviour 3 the clockwise tangent (south)
    assert traj.yaw(0) == pytest.approx(-math.pi / 2)
    assert traj.yaw(0, (0.0, 30.0, -2.0)) == pytest.approx(-math.pi / 2)
    assert abs(traj.yaw(3)) == pytest.approx(math.pi)
    with pytest.raises(ValueError):
        traj.yaw(1)


# ---------------------------------------------------------------------------------------------------- 1-D core
def test_1d_any_initial_state_arrives_at_rest_without_overshoot_within_the_jerk_limit():
    # GIVEN random limits and initial states (within the limits), targets near and far, fixed or jittered dt
    rng = random.Random(1)
    for _ in range(300):
        vm, am, jm = rng.uniform(0.5, 12), rng.uniform(0.5, 6), rng.uniform(0.5, 40)
        v0, a0, xt = rng.uniform(-vm, vm), rng.uniform(-am, am), rng.uniform(-30.0, 30.0)
        g, t, jit = JerkLimited1D(0.0, v0, a0), 0.0, rng.random() < 0.5
        feasible = (stopping_distance(v0, a0, am, jm) - xt) * (1 if xt > 0 else -1) <= 0.0
        far = 0.0
        # WHEN it steps to the target
        while True:
            dt = rng.uniform(0.002, 0.006) if jit else DT
            a_prev = g.a
            reached = g.step_to_position(dt, xt, vm, am, jm)
            t += dt
            # THEN the jerk stays within the limit, and where it could stop in time it never passes the target
            assert abs(g.a - a_prev) <= jm * dt * (1 + REL) and abs(g.a) <= am * (1 + REL)
            far = max(far, (g.x - xt) * (1 if xt > 0 else -1))
            if reached:
                break
            assert t < 300.0
        assert (g.x, g.v, g.a) == (xt, 0.0, 0.0)
        if feasible:
            assert far <= 1e-9
        # AND it stays put, exactly, with no chatter
        for _ in range(50):
            assert g.step_to_position(DT, xt, vm, am, jm) and (g.x, g.v, g.a) == (xt, 0.0, 0.0)


def test_1d_follows_a_target_that_moves_every_step_then_settles():
    # GIVEN a target moving at 1 m/s with a 5 cm jitter every step for 5 s, then standing still
    rng, g, lim = random.Random(2), JerkLimited1D(), (3.0, 3.0, 4.0)
    xt = a_prev = 0.0
    for k in range(3000):
        if k < 1250:
            xt = k * DT + rng.uniform(-0.05, 0.05)
        a_prev = g.a
        reached = g.step_to_position(DT, xt, *lim)
        # THEN the jerk and acceleration limits hold throughout
        assert abs(g.a - a_prev) <= lim[2] * DT * (1 + REL) and abs(g.a) <= lim[1] * (1 + REL)
    # AND once the target stops the profile settles exactly on it
    assert reached and (g.x, g.v, g.a) == (xt, 0.0, 0.0)


def test_1d_velocity_change_is_time_optimal_from_a_moving_start():
    # GIVEN v = 1 m/s, a = −2 m/s² (decelerating), asked for 8 m/s with A = 3, J = 4:
    # ramp −2 → +3 (1.25 s, Δv = 1.25·0.5 = 0.625), hold, ramp 3 → 0 (0.75 s, Δv = 1.125): hold 5.25/3 = 1.75 s
    g, t = JerkLimited1D(0.0, 1.0, -2.0), 0.0
    while not g.step_to_velocity(DT, 8.0, 3.0, 4.0):
        t += DT
    assert t + DT == pytest.approx(1.25 + 1.75 + 0.75, abs=DT)
    assert (g.v, g.a) == (8.0, 0.0)


# ---------------------------------------------------------------------------------------------------- inputs
def test_every_output_is_finite_for_any_finite_input():
    # GIVEN random finite states, limits and dt (including dt = 0, negative, and long steps)
    rng = random.Random(3)

    def big(scale: float) -> float:
        return rng.choice([rng.uniform(-scale, scale), 0.0, 1e6 * rng.uniform(-1, 1)])

    for _ in range(200):
        lim = Limits(*(10 ** rng.uniform(-1, 1.5) for _ in range(6)))
        p, v, a = [big(100) for _ in range(3)], [big(30) for _ in range(3)], [big(20) for _ in range(3)]
        trajs = [LineTrajectory(p, [big(100) for _ in range(3)], lim, big(30), big(20), rng.uniform(0, 10)),
                 LineTrajectory.from_motion(p, p, lim, v, a), BrakeTrajectory(p, v, a, lim),
                 VelocityTrajectory(lim, p, v, a), CircleTrajectory(p, rng.uniform(0.1, 100), big(30), lim, big(9),
                                                                    big(30))]
        trajs[3].set_target([big(30) for _ in range(3)])
        for traj in trajs:
            for _ in range(60):
                out = traj.step(rng.choice([DT, 0.0, -DT, rng.uniform(0, 0.1), 10.0]))
                # THEN every output is finite
                assert all(math.isfinite(x) for x in out.pos_ned + out.vel_ned + out.accel_ned)


NAN = math.nan


@pytest.mark.parametrize("make", [
    lambda: LineTrajectory((0, 0, NAN), (1, 0, 0)),
    lambda: LineTrajectory((0, 0, 0), (1, 0, 0), v0_along=NAN),
    lambda: LineTrajectory((0, 0, 0), (1, 0, 0), Limits(v_xy=NAN)),
    lambda: LineTrajectory((0, 0, 0), (1, 0, 0), exit_speed=NAN),
    lambda: LineTrajectory.from_motion((0, 0, 0), (1, 0, 0), vel_ned=(NAN, 0, 0)),
    lambda: BrakeTrajectory((0, 0, 0), (1, NAN, 0)),
    lambda: BrakeTrajectory((0, 0, 0), (1, 0, 0), limits=Limits(j=NAN)),
    lambda: VelocityTrajectory(Limits(), (0, 0, 0), (0, 0, 0), (0, NAN, 0)),
    lambda: VelocityTrajectory().set_target((NAN, 0, 0)),
    lambda: CircleTrajectory((0, 0, 0), NAN, 1.0),
    lambda: CircleTrajectory((0, 0, 0), 5.0, NAN),
    lambda: CircleTrajectory((0, 0, 0), 5.0, 1.0).set_speed(NAN),
    lambda: JerkLimited1D(0.0, NAN),
    lambda: JerkLimited1D().step_to_position(DT, NAN, 1.0, 1.0, 1.0),
    lambda: JerkLimited1D().step_to_velocity(DT, 1.0, NAN, 1.0),
    lambda: LineTrajectory((0, 0, 0), (1, 0, 0)).step(NAN),
    lambda: VelocityTrajectory().step(NAN),
])
def test_nan_input_raises_value_error(make):
    with pytest.raises(ValueError):
        make()
