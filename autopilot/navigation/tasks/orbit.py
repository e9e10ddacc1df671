"""ORBIT (MAV_CMD_DO_ORBIT, PX4's FlightTaskOrbit); follow-me is in follow.py.

Orbit: fly to the nearest point of the circle first (at the cruise speed), then circle the centre at the signed
speed (> 0 clockwise seen from above), its centripetal acceleration limited to MPC_ACC_HOR (the speed drops to
√(a r) on a tight circle). Heading per ORBIT_YAW_BEHAVIOUR: 0 front to the centre (the default), 1 hold the
initial heading, 2 uncontrolled (kept), 3 front tangent to the circle, 4 as 0 (no RC here).
"""
from __future__ import annotations

import math

from autopilot.core.cycle import FlightSetpoint
from autopilot.core.types import Vec3
from autopilot.navigation.tasks.auto import Leg
from autopilot.navigation.tasks.base import TaskCommand, TaskContext, TaskOutput, YawSlew, auto_limits, point_setpoint
from autopilot.navigation.trajectory import CircleTrajectory

APPROACH_DONE_M = 0.5  # [m] the circle is joined within this of its entry point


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
