"""The manual modes (PX4's ManualPosition / ManualAltitude / Stabilized flight tasks), from the pilot's sticks.

* POSCTL: sticks → horizontal velocity in the heading frame (up to MPC_VEL_MANUAL) and climb rate, smoothed with
  MPC_ACC_HOR and PX4's stick jerk MPC_JERK_MAX; centred sticks brake and hold the position; yaw stick → heading
  rate.
* ALTCTL: sticks → tilt (up to MPC_MAN_TILT_MAX) about the hover trim, throttle → climb rate (altitude held
  with a centred throttle); no position hold, so the vehicle drifts with the wind.
* STABILIZED: sticks → tilt, throttle → collective thrust (MPC_THR_HOVER at centre, of the zero-moment maximum).
On the ground a throttle above 62.5 % of its travel takes off (POSCTL, ALTCTL); in STABILIZED the thrust itself
does. The tilt of these modes is about the trim roll φ* (this vehicle hovers rolled): a centred stick hovers.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import Final

from autopilot.core.cycle import FlightSetpoint
from autopilot.core.rotation import wrap_pi
from autopilot.core.topics import ManualInput
from autopilot.core.types import NAN, Vec3
from autopilot.navigation.tasks import sticks
from autopilot.navigation.tasks.base import TaskCommand, TaskContext, TaskOutput
from autopilot.navigation.trajectory import BrakeTrajectory, Limits, VelocityTrajectory

TAKEOFF_THROTTLE: Final = 0.625  # PX4: on the ground, a throttle above 62.5 % of its travel takes off
CENTRED = ManualInput(0, 0.0, 0.0, 0.5, 0.0, 0, (0, 0))


def stick_params(ctx: TaskContext) -> sticks.StickParams:
    n = ctx.nav
    return sticks.StickParams(deadzone=n.deadzone, vel_manual_m_s=n.vel_manual, z_vel_max_up_m_s=n.v_up_max,
                              z_vel_max_dn_m_s=n.v_down_max, man_y_max_deg_s=math.degrees(n.man_yaw_rate_max),
                              man_tilt_max_deg=math.degrees(n.man_tilt_max), manthr_min=n.thr_min,
                              thr_hover=n.thr_hover)


class _Heading:
    """The heading setpoint integrated from the yaw stick's rate."""

    def __init__(self, yaw: float) -> None:
        self.yaw = yaw

    def step(self, rate: float, dt_s: float) -> float:
        self.yaw = wrap_pi(self.yaw + rate * dt_s)
        return self.yaw


class PosctlTask:
    limits: Limits  # set by activate (so are vel, heading and hold_point)
    vel: VelocityTrajectory
    heading: _Heading
    hold_point: Vec3

    def __init__(self) -> None:  # (POSCTL flies velocities: the velocity loop finds the tilt, trim included)
        self.hold: BrakeTrajectory | None = None

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None:
        n = ctx.nav
        self.limits = Limits(v_xy=n.vel_manual, v_up=n.v_up_max, v_down=n.v_down_max, a_xy=n.acc_xy,
                             a_z=min(n.acc_up, n.acc_down), j=n.jerk_manual)
        e = ctx.est
        self.vel = VelocityTrajectory(self.limits, e.pos_ned, e.vel_ned, e.accel_ned)
        self.heading = _Heading(ctx.yaw)
        self.hold = None
        self.hold_point = e.pos_ned

    def apply(self, command: TaskCommand) -> bool:
        return False

    def update(self, ctx: TaskContext) -> TaskOutput:
        inp = ctx.manual or CENTRED
        p = stick_params(ctx)
        t = sticks.posctl_target(inp, p)
        yaw = self.heading.step(t.yaw_rate_rad_s, ctx.dt_s)
        wants_air = inp.throttle > TAKEOFF_THROTTLE
        c, s = math.cos(yaw), math.sin(yaw)
        vn, ve = c * t.vel_forward_m_s - s * t.vel_right_m_s, s * t.vel_forward_m_s + c * t.vel_right_m_s
        vz = -t.climb_rate_m_s
        if ctx.landed and not wants_air:
            e = ctx.est
            self.vel.reset(e.pos_ned)
            return TaskOutput(FlightSetpoint(pos_ned=e.pos_ned, yaw=yaw), wants_air=False)
        if sticks.is_centred(inp, p.deadzone):  # brake, then hold the 3-D position where it stopped
            if self.hold is None:
                e = ctx.est
                self.hold = BrakeTrajectory(e.pos_ned, e.vel_ned, e.accel_ned, self.limits)
            pt = self.hold.step(ctx.dt_s)
            self.vel.reset(pt.pos_ned, pt.vel_ned, pt.accel_ned)
            return TaskOutput(FlightSetpoint(pos_ned=pt.pos_ned, yaw=yaw, vel_ned=pt.vel_ned, accel_ned=pt.accel_ned,
                                             yaw_rate=t.yaw_rate_rad_s), wants_air=wants_air)
        self.hold = None
        self.vel.set_target((vn, ve, vz))
        pt = self.vel.step(ctx.dt_s)
        return TaskOutput(FlightSetpoint(pos_ned=pt.pos_ned, yaw=yaw, vel_ned=pt.vel_ned, accel_ned=pt.accel_ned,
                                         yaw_rate=t.yaw_rate_rad_s), wants_air=wants_air)


class AltctlTask:
    heading: _Heading  # set by activate

    def __init__(self, trim_roll: float) -> None:
        self.trim_roll = trim_roll  # [rad] the tilt of centred sticks
        self.h_hold: float | None = None  # [m NED z] the altitude held with a centred throttle

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None:
        self.heading = _Heading(ctx.yaw)
        self.h_hold = None

    def apply(self, command: TaskCommand) -> bool:
        return False

    def update(self, ctx: TaskContext) -> TaskOutput:
        inp = ctx.manual or CENTRED
        p = stick_params(ctx)
        t = sticks.altctl_target(inp, p)
        yaw = self.heading.step(t.yaw_rate_rad_s, ctx.dt_s)
        wants_air = inp.throttle > TAKEOFF_THROTTLE
        tilt = (self.trim_roll + t.roll_rad, t.pitch_rad)
        z = ctx.est.pos_ned[2]
        if t.climb_rate_m_s == 0.0 and not ctx.landed:
            if self.h_hold is None:
                self.h_hold = z
            pos_z, vz = self.h_hold, 0.0
        else:
            self.h_hold = None
            pos_z, vz = NAN, -t.climb_rate_m_s
        return TaskOutput(FlightSetpoint(pos_ned=(NAN, NAN, pos_z), yaw=yaw, vel_ned=(0.0, 0.0, vz),
                                         yaw_rate=t.yaw_rate_rad_s, tilt=tilt), wants_air=wants_air)


class StabilizedTask:
    heading: _Heading  # set by activate

    def __init__(self, trim_roll: float, max_thrust_n: float) -> None:
        self.trim_roll = trim_roll  # [rad] the tilt of centred sticks
        self.max_thrust_n = max_thrust_n  # [N] the zero-moment maximum (thrust 1.0)

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None:
        self.heading = _Heading(ctx.yaw)

    def apply(self, command: TaskCommand) -> bool:
        return False

    def update(self, ctx: TaskContext) -> TaskOutput:
        inp = ctx.manual or CENTRED
        p = stick_params(ctx)
        t = sticks.stabilized_target(inp, p, landed=ctx.landed)
        yaw = self.heading.step(t.yaw_rate_rad_s, ctx.dt_s)
        wants_air = inp.throttle > 0.1  # thrust above the bottom of the stick spins up and lifts off
        return TaskOutput(FlightSetpoint(pos_ned=(NAN, NAN, NAN), yaw=yaw, yaw_rate=t.yaw_rate_rad_s,
                                         tilt=(self.trim_roll + t.roll_rad, t.pitch_rad),
                                         thrust=t.thrust * self.max_thrust_n), wants_air=wants_air)

