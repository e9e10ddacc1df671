"""OFFBOARD (PX4's offboard mode): fly the latest setpoint of the stream, already resolved to local NED.

* Trajectory setpoints (NaN = not controlled, as PX4): a position axis flies to its position with the velocity
  and acceleration as feed-forward; an axis with velocity and no position is velocity-controlled; with neither,
  acceleration only (the velocity loop then follows the vehicle's own velocity). An axis with nothing holds where
  it was (an altitude with no vertical setpoint is held). Speeds are limited to MPC_XY_VEL_MAX and
  MPC_Z_VEL_MAX_UP / _DN; setpoints are not smoothed (PX4 flies offboard setpoints as they come).
* A horizontal position far away is flown at up to MPC_XY_VEL_MAX, as PX4's position loop does (its velocity
  demand is limited by MPC_XY_VEL_MAX alone), not at POS_V_MAX, the limit of this position loop's own demand:
  the task adds the difference as a velocity feed-forward toward the target, v = min(POS_K d, √(2 a d),
  MPC_XY_VEL_MAX) for a distance d and a = MPC_ACC_HOR (a braking distance, so the vehicle arrives without
  overshoot); within POS_V_MAX / POS_K of the target the feed-forward is zero and the position loop alone flies.
* Attitude setpoints: the quaternion's roll and pitch (absolute) and heading, with a collective thrust 0..1 of the
  zero-moment maximum thrust (0.5 hovers this airframe); body rates are integrated into the attitude reference.
* A NaN heading holds the heading the vehicle had when the stream began; a yaw rate turns it.
* On the ground it lifts off when the setpoint is above it, climbs, or asks for thrust above a quarter.
"""
from __future__ import annotations

import math

from autopilot.core.cycle import FlightSetpoint
from autopilot.core.rotation import euler_from_quat, wrap_pi
from autopilot.core.topics import OffboardSetpoint
from autopilot.core.types import Vec3
from autopilot.core.types import NAN
from autopilot.navigation.tasks.base import TaskCommand, TaskContext, TaskOutput

LIFTOFF_MARGIN_M = 0.1  # [m] a position setpoint this far above the vehicle asks for a takeoff


def _f(x: float) -> bool:
    return x == x


class OffboardTask:
    yaw: float  # [rad] set by activate (so is hold)
    hold: Vec3  # [m] NED: where uncontrolled axes are held

    def __init__(self, max_thrust_n: float, v_xy_max: float, pos_k: float = 1.0, pos_v_max: float = 2.0) -> None:
        """max_thrust_n [N]: thrust 1.0 (the zero-moment maximum); v_xy_max [m/s]: MPC_XY_VEL_MAX; pos_k [1/s]
        and pos_v_max [m/s]: POS_K and POS_V_MAX of the position loop."""
        self.max_thrust_n = max_thrust_n
        self.v_xy_max = v_xy_max
        self.pos_k, self.pos_v_max = pos_k, pos_v_max
        self.att: list[float] | None = None  # integrated (roll, pitch, yaw) of a rate stream

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None:
        self.yaw = ctx.yaw
        self.hold = ctx.est.pos_ned
        self.att = None

    def apply(self, command: TaskCommand) -> bool:
        return False

    def update(self, ctx: TaskContext) -> TaskOutput:
        sp = ctx.offboard
        if sp is None:  # the stream paused (the commander's fallback takes over after COM_OF_LOSS_T): hold
            return TaskOutput(FlightSetpoint(pos_ned=self.hold, yaw=self.yaw), wants_air=False)
        if sp.q_ned_frd is not None or sp.body_rates_frd is not None:
            return self._attitude(ctx, sp)
        self.att = None
        return self._trajectory(ctx, sp)

    def _trajectory(self, ctx: TaskContext, sp: OffboardSetpoint) -> TaskOutput:
        e, nav = ctx.est, ctx.nav
        pos, vel, acc = list(sp.pos_ned), list(sp.vel_ned), list(sp.accel_ned)
        for k in range(3):
            if not _f(pos[k]) and not _f(vel[k]):
                if _f(acc[k]):
                    vel[k] = e.vel_ned[k]  # acceleration only: no velocity feedback on this axis
                else:
                    pos[k] = self.hold[k]  # nothing for this axis: hold it
            if _f(pos[k]):
                self.hold = (*self.hold[:k], pos[k], *self.hold[k + 1:])
        vel = [v if _f(v) else 0.0 for v in vel]
        acc = [a if _f(a) else 0.0 for a in acc]
        if _f(pos[0]) and _f(pos[1]):
            self._far_feed_forward(pos, e.pos_ned, vel, nav.acc_xy)
        h = math.hypot(vel[0], vel[1])
        if h > self.v_xy_max:
            vel[0], vel[1] = vel[0] * self.v_xy_max / h, vel[1] * self.v_xy_max / h
        vel[2] = min(max(vel[2], -nav.v_up_max), nav.v_down_max)
        rate = sp.yaw_rate if _f(sp.yaw_rate) else 0.0
        if _f(sp.yaw):
            self.yaw = sp.yaw
        elif rate:
            self.yaw = wrap_pi(self.yaw + rate * ctx.dt_s)
        up = (_f(pos[2]) and pos[2] < e.pos_ned[2] - LIFTOFF_MARGIN_M) or vel[2] < 0.0 or acc[2] < 0.0
        return TaskOutput(FlightSetpoint(pos_ned=(pos[0], pos[1], pos[2]), yaw=self.yaw, vel_ned=(vel[0], vel[1], vel[2]),
                                         accel_ned=(acc[0], acc[1], acc[2]), yaw_rate=rate), wants_air=up)

    def _far_feed_forward(self, pos: list[float], here: Vec3, vel: list[float], acc_xy: float) -> None:
        """Add to vel [m/s] what a far horizontal position needs beyond the position loop's POS_V_MAX (see the
        module docstring); pos, here [m] NED."""
        dn, de = pos[0] - here[0], pos[1] - here[1]
        d = math.hypot(dn, de)
        if self.pos_k * d <= self.pos_v_max:
            return
        extra = min(self.pos_k * d, math.sqrt(2.0 * acc_xy * d), self.v_xy_max) - self.pos_v_max
        if extra > 0.0:
            vel[0] += extra * dn / d
            vel[1] += extra * de / d

    def _attitude(self, ctx: TaskContext, sp: OffboardSetpoint) -> TaskOutput:
        if sp.q_ned_frd is not None:
            roll, pitch, yaw = euler_from_quat(sp.q_ned_frd)
            self.att = None
            rate = sp.yaw_rate if _f(sp.yaw_rate) else 0.0
        else:
            if self.att is None:
                self.att = list(euler_from_quat(ctx.est.q_ned_frd))
            p, q, r = sp.body_rates_frd
            a = self.att
            sf, cf, ct = math.sin(a[0]), math.cos(a[0]), max(math.cos(a[1]), 0.05)
            # Euler rates η̇ = E(η) ω integrated into the reference
            a[0] += (p + math.tan(a[1]) * (sf * q + cf * r)) * ctx.dt_s
            a[1] += (cf * q - sf * r) * ctx.dt_s
            rate = (sf * q + cf * r) / ct
            a[2] = wrap_pi(a[2] + rate * ctx.dt_s)
            roll, pitch, yaw = a
        thrust = sp.thrust if _f(sp.thrust) else 0.5
        self.yaw = yaw
        return TaskOutput(FlightSetpoint(pos_ned=(NAN, NAN, NAN), yaw=yaw, yaw_rate=rate, tilt=(roll, pitch),
                                         thrust=thrust * self.max_thrust_n), wants_air=thrust > 0.25)
