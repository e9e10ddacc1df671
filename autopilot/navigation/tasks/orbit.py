"""ORBIT (MAV_CMD_DO_ORBIT, PX4's FlightTaskOrbit) and follow-me (AUTO.FOLLOW_TARGET).

Orbit: fly to the nearest point of the circle first (at the cruise speed), then circle the centre at the signed
speed (> 0 clockwise seen from above), its centripetal acceleration limited to MPC_ACC_HOR (the speed drops to
√(a r) on a tight circle). Heading per ORBIT_YAW_BEHAVIOUR: 0 front to the centre (the default), 1 hold the
initial heading, 2 uncontrolled (kept), 3 front tangent to the circle, 4 as 0 (no RC here).

Follow-me: hold FLW_TGT_DST from the target at FLW_TGT_FA from its course (0 in front, clockwise) and FLW_TGT_HT
above home (FLW_TGT_ALT_M 0) or above the target (2), the target position low-passed with a time constant
of 10·FLW_TGT_RS seconds (0.1 → 1 s: lower is more responsive) and moved with its velocity (so a steady walk
leaves no lag), the velocity as feed-forward; the heading points at the target.
"""
from __future__ import annotations

import math

from autopilot.core.cycle import FlightSetpoint
from autopilot.core.topics import FollowTarget
from autopilot.core.types import Vec3
from autopilot.navigation.tasks.auto import Leg
from autopilot.navigation.tasks.base import TaskCommand, TaskContext, TaskOutput, YawSlew, auto_limits, point_setpoint
from autopilot.navigation.trajectory import CircleTrajectory

APPROACH_DONE_M = 0.5  # [m] the circle is joined within this of its entry point
FOLLOW_TIMEOUT_S = 5.0  # [s] a follow-me target silent this long is lost: hold


class OrbitTask:
    def __init__(self, centre_ned: Vec3, radius_m: float, speed_mps: float, yaw_behaviour: int) -> None:
        """centre_ned [m] (its D is the orbit's altitude), radius_m [m] > 0, speed_mps [m/s] signed (> 0
        clockwise seen from above), yaw_behaviour: ORBIT_YAW_BEHAVIOUR."""
        self.centre, self.radius, self.speed = centre_ned, radius_m, speed_mps
        self.yaw_behaviour = yaw_behaviour
        self.leg: Leg | None = None

    def apply(self, command: TaskCommand) -> bool:
        return False

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None:
        centre_ned, radius_m, speed_mps = self.centre, self.radius, self.speed
        self.slew = YawSlew(ctx.yaw, ctx.nav.yaw_rate_max)
        self.initial_yaw = ctx.yaw
        lim = auto_limits(ctx.nav)
        self.circle = CircleTrajectory(centre_ned, radius_m, speed_mps, lim, angle_rad=0.0)
        self.circle.angle_rad = self.circle.angle_of(ctx.est.pos_ned)
        entry = self.circle.approach(ctx.est.pos_ned)
        p = ctx.est.pos_ned
        far = math.dist(p, entry) > APPROACH_DONE_M
        self.leg = Leg(ctx, p, entry, yaw_slew=self.slew) if far else None

    def update(self, ctx: TaskContext) -> TaskOutput:
        if self.leg is not None:
            sp = self.leg.update(ctx)
            if self.leg.done:
                self.leg = None
                self.circle.angle_rad = self.circle.angle_of(ctx.est.pos_ned)
            return TaskOutput(sp, wants_air=False)
        p = self.circle.step(ctx.dt_s)
        b = self.yaw_behaviour
        if b == 1:
            target, rate = self.initial_yaw, 0.0
        elif b == 2:
            target, rate = self.slew.yaw, 0.0
        else:
            target = self.circle.yaw(3 if b == 3 else 0, ctx.est.pos_ned)
            rate = self.circle.yaw_rate
        yaw, slew_rate = self.slew.update(target, ctx.dt_s)
        return TaskOutput(point_setpoint(p, yaw, rate if abs(slew_rate - rate) < 1e-6 else slew_rate),
                          wants_air=False)


def predicted_target(target: FollowTarget | None, now_us: int) -> tuple[Vec3 | None, Vec3]:
    """The follow-me target where its last report and velocity put it now (it reports at 1 Hz): (position [m]
    NED, velocity [m/s] NED); the position is None once the target has been silent for FOLLOW_TIMEOUT_S (the
    vehicle then holds)."""
    if target is None or now_us - target.time_us > FOLLOW_TIMEOUT_S * 1e6:
        return None, (0.0, 0.0, 0.0)
    p, v = target.pos_ned, target.vel_ned
    dt = (now_us - target.time_us) * 1e-6
    return (p[0] + v[0] * dt, p[1] + v[1] * dt, p[2] + v[2] * dt), v


class FollowTask:
    def __init__(self) -> None:
        self.filtered: list[float] | None = None  # low-passed target (n, e, d)
        self.course = 0.0  # [rad] the target's course

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None:
        self.slew = YawSlew(ctx.yaw, ctx.nav.yaw_rate_max)
        self.filtered = None
        self.course = 0.0

    def apply(self, command: TaskCommand) -> bool:
        return False

    def update(self, ctx: TaskContext) -> TaskOutput:
        nav = ctx.nav
        target_ned, target_vel_ned = predicted_target(ctx.follow, ctx.now_us)
        if target_ned is None:  # no target (yet, or it went silent): hold
            p = ctx.est.pos_ned if self.filtered is None else self._setpoint_point(ctx)
            return TaskOutput(FlightSetpoint(pos_ned=p, yaw=self.slew.yaw), wants_air=False)
        if self.filtered is None:
            self.filtered = list(target_ned)
        tau = max(10.0 * nav.follow_resp, 1e-3)
        k = ctx.dt_s / (tau + ctx.dt_s)
        f = self.filtered
        for i in range(3):  # moves with the target's velocity, converges on its reports (no lag on a steady walk)
            f[i] += target_vel_ned[i] * ctx.dt_s + k * (target_ned[i] - f[i])
        if math.hypot(target_vel_ned[0], target_vel_ned[1]) > 0.5:
            self.course = math.atan2(target_vel_ned[1], target_vel_ned[0])
        sp = self._setpoint_point(ctx)
        yaw_target = math.atan2(f[1] - ctx.est.pos_ned[1], f[0] - ctx.est.pos_ned[0])
        yaw, rate = self.slew.update(yaw_target, ctx.dt_s)
        return TaskOutput(FlightSetpoint(pos_ned=sp, yaw=yaw, vel_ned=(target_vel_ned[0], target_vel_ned[1], 0.0),
                                         yaw_rate=rate), wants_air=False)

    def _setpoint_point(self, ctx: TaskContext) -> Vec3:
        nav, f = ctx.nav, self.filtered
        a = self.course + nav.follow_angle
        n, e = f[0] + nav.follow_dist * math.cos(a), f[1] + nav.follow_dist * math.sin(a)
        z = (f[2] if nav.follow_alt_mode == 2 else ctx.home_ned[2]) - nav.follow_height
        return (n, e, z)
