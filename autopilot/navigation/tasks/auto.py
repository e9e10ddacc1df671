"""The basic auto tasks: fly a straight leg, take off, hold (with a reposition), goto, land (PX4's AutoLineSmoothVel,
takeoff, loiter, Goto and land flight tasks). Heights are above home; positions local NED."""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import Final

from autopilot.core.cycle import FlightSetpoint
from autopilot.core.topics import Mode
from autopilot.core.types import Vec3
from autopilot.navigation.tasks.base import (NAN, SetCruise, SetYaw, TaskCommand, TaskContext, TaskOutput, YawSlew,
                                             auto_limits, heading_to, hold_setpoint, point_setpoint)
from autopilot.navigation.trajectory import BrakeTrajectory, LineTrajectory

_HOLD: Final = Mode.HOLD  # compared and returned every cycle: a static (docs/performance.md)
LAND_ALT1, LAND_ALT2 = 10.0, 5.0  # [m] PX4's MPC_LAND_ALT1/2: above ALT1 descend at the auto speed, below ALT2 slow


class Leg:
    """One straight leg to ``end`` with the auto limits, heading per MPC_YAW_MODE (or a fixed yaw)."""

    def __init__(self, ctx: TaskContext, start: Vec3, end: Vec3, cruise: float | None = None, yaw: float = NAN,
                 exit_speed: float = 0.0, yaw_slew: YawSlew | None = None, from_ned: Vec3 | None = None) -> None:
        """``from_ned``: where the reference is now, when the leg's line begins elsewhere (``start``: a fly-through
        waypoint); the reference merges onto the line from there."""
        self.start, self.end = start, end
        e = ctx.est  # the leg starts from the vehicle's motion projected on it (braking and reversing if needed)
        self.traj = LineTrajectory.from_motion(start, end, auto_limits(ctx.nav, cruise), e.vel_ned, e.accel_ned,
                                               exit_speed=exit_speed, from_ned=from_ned)
        self.yaw_target = yaw if math.isfinite(yaw) else self._mode_yaw(ctx, start, end)
        self.slew = yaw_slew or YawSlew(ctx.yaw, ctx.nav.yaw_rate_max)
        self.done = False

    @staticmethod
    def _mode_yaw(ctx: TaskContext, start: Vec3, end: Vec3) -> float:
        m = ctx.nav.yaw_mode
        home = ctx.home_ned
        if m in (0, 3, 4):  # towards the waypoint / along the trajectory
            return heading_to(start, end)
        if m == 1:
            return heading_to(ctx.est.pos_ned, home)
        if m == 2:
            h = heading_to(ctx.est.pos_ned, home)
            return h + math.pi if math.isfinite(h) else NAN
        return NAN  # 5: fixed heading

    def update(self, ctx: TaskContext) -> FlightSetpoint:
        p = self.traj.step(ctx.dt_s)
        self.done = p.done
        yaw, rate = self.slew.update(self.yaw_target, ctx.dt_s)
        return point_setpoint(p, yaw, rate)


class HoldTask:
    """Hold position (PX4 AUTO.LOITER): brake smoothly and hold where the vehicle stops, or hold a given point;
    ``reposition`` flies a leg to a new point first (DO_REPOSITION, MAVSDK goto_location)."""

    slew: YawSlew  # set by activate (so are point and yaw)
    point: Vec3  # [m] NED

    def __init__(self, point: Vec3 | None = None, yaw: float = NAN) -> None:
        """point [m, NED]: hold exactly there (None: brake and hold where the vehicle stops); yaw [rad] (NaN: the
        heading at activation)."""
        self._given = point
        self._given_yaw = yaw
        self.yaw = yaw
        self.leg: Leg | None = None
        self.brake: BrakeTrajectory | None = None

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None:
        self.slew = YawSlew(ctx.yaw, ctx.nav.yaw_rate_max)
        self.yaw = self._given_yaw if math.isfinite(self._given_yaw) else ctx.yaw
        self.leg = None
        self.brake = None
        if self._given is not None:
            self.point = self._given
        else:
            e = ctx.est
            self.brake = BrakeTrajectory(e.pos_ned, e.vel_ned, e.accel_ned, auto_limits(ctx.nav))
            self.point = self.brake.stop_point_ned

    def apply(self, command: TaskCommand) -> bool:
        if isinstance(command, SetYaw):
            self.yaw = command.yaw
            return True
        return False

    def reposition(self, ctx: TaskContext, target: Vec3, cruise: float | None = None, yaw: float = NAN) -> None:
        start = self._current(ctx)
        self.leg = Leg(ctx, start, target, cruise, yaw, yaw_slew=self.slew)
        self.point = target
        self.brake = None
        self.yaw = yaw if math.isfinite(yaw) else (self.leg.yaw_target if math.isfinite(self.leg.yaw_target)
                                                   else self.slew.yaw)

    def _current(self, ctx: TaskContext) -> Vec3:
        return ctx.est.pos_ned if self.brake is None and self.leg is None else self.point

    def update(self, ctx: TaskContext) -> TaskOutput:
        return TaskOutput(self.setpoint(ctx), wants_air=False)

    def setpoint(self, ctx: TaskContext) -> FlightSetpoint:
        """This cycle's setpoint: the goto leg, the braking, or the hold point."""
        if self.leg is not None:
            sp = self.leg.update(ctx)
            if self.leg.done:
                self.leg = None
            return sp
        if self.brake is not None:
            p = self.brake.step(ctx.dt_s)
            yaw, rate = self.slew.update(self.yaw, ctx.dt_s)
            if p.done:
                self.brake = None
            return point_setpoint(p, yaw, rate)
        yaw, rate = self.slew.update(self.yaw, ctx.dt_s)
        return FlightSetpoint(pos_ned=self.point, yaw=yaw, yaw_rate=rate)


class GotoTask:
    """PX4's multicopter Goto mode (AUTO sub-mode 21, DO_REPOSITION with the change-mode flag): a straight leg from
    the vehicle's position and motion to ``target`` at the auto limits, then hold there. Its cruise speed is the
    command's (None: MPC_XY_CRUISE; PX4 resets the cruise speed when Goto starts); a DO_CHANGE_SPEED while flying
    re-plans the leg from the reference's state at the new speed. Without a target it brakes and holds where it
    stops (PX4's setTargetToStopPoint)."""

    slew: YawSlew  # set by activate

    def __init__(self, target: Vec3 | None, cruise: float | None = None, yaw: float = NAN) -> None:
        """target [m, NED]; cruise [m/s] (None: MPC_XY_CRUISE); yaw [rad] (NaN: per MPC_YAW_MODE)."""
        self.target, self.cruise, self.yaw = target, cruise, yaw
        self.leg: Leg | None = None
        self.stop: HoldTask | None = None  # no target: brake and hold
        self.hold_yaw = yaw
        self._replan = False

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None:
        self.slew = YawSlew(ctx.yaw, ctx.nav.yaw_rate_max)
        if self.target is None:
            self.stop = HoldTask()
            self.stop.activate(ctx, last)
            return
        self.leg = Leg(ctx, ctx.est.pos_ned, self.target, self.cruise, self.yaw, yaw_slew=self.slew)
        self.hold_yaw = self.leg.yaw_target  # (NaN: keep the heading)

    def apply(self, command: TaskCommand) -> bool:
        if isinstance(command, SetCruise):
            self.cruise = command.speed
            self._replan = self.leg is not None
            return True
        if self.stop is not None:
            return self.stop.apply(command)
        self.hold_yaw = command.yaw
        if self.leg is not None:
            self.leg.yaw_target = command.yaw
        return True

    def update(self, ctx: TaskContext) -> TaskOutput:
        if self.stop is not None or self.target is None:
            return TaskOutput(self.stop.setpoint(ctx) if self.stop is not None else
                              hold_setpoint(ctx.est.pos_ned, ctx.yaw), wants_air=False)
        leg = self.leg
        if leg is not None and self._replan:
            self._replan = False
            here = leg.traj.step(0.0).pos_ned  # the reference now: the new leg starts where the old one is
            leg = self.leg = Leg(ctx, here, self.target, self.cruise, leg.yaw_target, yaw_slew=self.slew)
        if leg is not None:
            sp = leg.update(ctx)
            if leg.done:
                self.leg = None
            return TaskOutput(sp, wants_air=False)
        yaw, rate = self.slew.update(self.hold_yaw, ctx.dt_s)
        return TaskOutput(FlightSetpoint(pos_ned=self.target, yaw=yaw, yaw_rate=rate), wants_air=False)


class TakeoffTask:
    """Climb vertically to ``altitude`` [m above home] at MPC_TKO_SPEED; once there, ask for HOLD at the takeoff
    point."""

    target: Vec3  # [m] NED, set by activate (so are traj and yaw)
    traj: LineTrajectory
    yaw: float

    def __init__(self, altitude: float) -> None:
        self.altitude = altitude

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None:
        e = ctx.est.pos_ned
        self.target = (e[0], e[1], ctx.home_ned[2] - self.altitude)
        lim = auto_limits(ctx.nav)._replace(v_up=ctx.nav.takeoff_speed)
        self.traj = LineTrajectory((e[0], e[1], e[2]), self.target, lim)
        self.yaw = ctx.yaw

    def apply(self, command: TaskCommand) -> bool:
        return False

    def update(self, ctx: TaskContext) -> TaskOutput:
        p = self.traj.step(ctx.dt_s)
        done = p.done and abs(ctx.est.pos_ned[2] - self.target[2]) < ctx.nav.alt_rad
        if done:
            return TaskOutput(point_setpoint(p, self.yaw), wants_air=True, done=True,
                              next_mode=(_HOLD, "takeoff complete"), hold_ned=self.target)
        return TaskOutput(point_setpoint(p, self.yaw), wants_air=True)


class LandTask:
    """Hold the horizontal position where the landing began and descend (PX4 AUTO.LAND): at the auto descent
    speed above MPC_LAND_ALT1 (10 m), blending to MPC_LAND_SPEED below MPC_LAND_ALT2 (5 m); done once landed.
    Without a valid horizontal position it descends level instead (PX4's Descend)."""

    def __init__(self, ne: tuple[float, float] | None = None) -> None:
        """ne [m]: land there (None: brake, and land where the vehicle stops)."""
        self._given = ne
        self.hold: HoldTask | None = None
        self.ne: tuple[float, float] = (0.0, 0.0)
        self.yaw = 0.0

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None:
        if self._given is None:
            self.hold = HoldTask()
            self.hold.activate(ctx, last)
            self.ne = (self.hold.point[0], self.hold.point[1])
        else:
            self.ne = self._given
        self.yaw = ctx.yaw

    def apply(self, command: TaskCommand) -> bool:
        return False

    def descent_speed(self, ctx: TaskContext) -> float:
        nav, h = ctx.nav, ctx.height
        if h >= LAND_ALT1:
            return max(nav.v_down, nav.land_speed)
        if h <= LAND_ALT2:
            return nav.land_speed
        k = (h - LAND_ALT2) / (LAND_ALT1 - LAND_ALT2)
        return nav.land_speed + k * (max(nav.v_down, nav.land_speed) - nav.land_speed)

    def update(self, ctx: TaskContext) -> TaskOutput:
        if ctx.landed:
            return TaskOutput(hold_setpoint(ctx.est.pos_ned, self.yaw), wants_air=False, done=True)
        v = self.descent_speed(ctx)
        if not ctx.est.health.position_ok:
            # PX4's Descend (FlightTaskDescend): without a horizontal position there is nothing to hold, and a
            # horizontal loop on a velocity estimate without aiding flies away (issue 22: 0.35 m/s² into a 5 m/s
            # drift, 40 m off). The horizontal loops are off and the vehicle stays level (the trim attitude,
            # heading kept), drifting with the air only, while the vertical loop descends at the landing speed.
            return TaskOutput(FlightSetpoint(pos_ned=(NAN, NAN, NAN), yaw=self.yaw, vel_ned=(0.0, 0.0, v),
                                             attitude_only=True), wants_air=False)
        if self.hold is not None and self.hold.brake is not None:  # still braking: descend while it stops
            sp = self.hold.setpoint(ctx)
            return TaskOutput(sp._replace(pos_ned=(sp.pos_ned[0], sp.pos_ned[1], NAN),
                                          vel_ned=(sp.vel_ned[0], sp.vel_ned[1], v)), wants_air=False)
        return TaskOutput(FlightSetpoint(pos_ned=(self.ne[0], self.ne[1], NAN), yaw=self.yaw, vel_ned=(0.0, 0.0, v)),
                          wants_air=False)
