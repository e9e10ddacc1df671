"""Follow-me (AUTO.FOLLOW_TARGET, PX4's FlightTaskAutoFollowTarget): hold a place relative to a moving target.

The place is FLW_TGT_DST from the target at FLW_TGT_FA from its course (0 in front, 180 behind, positive
clockwise seen from above) and FLW_TGT_HT above home (FLW_TGT_ALT_M 0) or above the target (2), never less than
``MIN_HEIGHT_M`` above home (a target reporting a GPS altitude below home's would otherwise bring the vehicle down
to the ground: MAVSDK's follow_me_example sends 480 m AMSL with home at 488 m):

* the target: the estimator's position and velocity (navigation/follow_target.py) predicted to now, low-passed
  with a time constant of 10·FLW_TGT_RS seconds (0.1 → 1 s; lower is more responsive) while moving with the
  target's velocity, so a steady walk leaves no lag; its course is the velocity's direction once it moves faster
  than ``COURSE_MIN_SPEED`` (kept while it stands still);
* the follow angle is an orbit around the target: the vehicle's bearing from the target moves toward the asked-for
  angle at no more than FLW_TGT_MAX_VEL / distance [rad/s] (the shorter way round; the distance is the follow
  distance, or the vehicle's own from the target when that is larger), so a new angle, or a target
  that turns, is reached by flying around the target, not through it; on entry the orbit starts where the vehicle
  is;
* the setpoint is that point, with the target's velocity plus the orbit's tangential (and the distance's radial)
  speed as feed-forward; the heading points at the target.

The sticks adjust the mode, as PX4's (its stick override leaves follow-me alone): pitch forward lengthens the
distance (``DIST_ADJUST_MPS`` at full deflection), the throttle above centre raises the height
(``HEIGHT_ADJUST_MPS``), roll right turns the follow angle clockwise (``ANGLE_ADJUST_RAD_S``, no faster than the
orbit limit). The adjustments last until the mode is left (the parameters are not changed).
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import Final

from autopilot.core.cycle import FlightSetpoint
from autopilot.core.rotation import wrap_pi
from autopilot.core.topics import FollowTarget
from autopilot.core.types import Vec3
from autopilot.navigation.tasks.base import TaskCommand, TaskContext, TaskOutput, YawSlew

FOLLOW_TIMEOUT_S: Final = 5.0  # [s] a follow-me target silent this long is lost: hold
COURSE_MIN_SPEED: Final = 1.0  # [m/s] course from the velocity above this (a standing target drifts ~0.7 m/s)
DIST_ADJUST_MPS: Final = 2.0  # [m/s] follow distance change at full pitch stick (PX4's value)
HEIGHT_ADJUST_MPS: Final = 1.5  # [m/s] follow height change at full throttle stick (PX4's value)
ANGLE_ADJUST_RAD_S: Final = 1.5  # [rad/s] follow angle change at full roll stick (PX4's value)
STICK_DEADZONE: Final = 0.1  # of full deflection
MIN_DIST_M: Final = 1.0  # [m] the sticks shorten the distance no further
MIN_HEIGHT_M: Final = 1.0  # [m] nor lower the height below this; and the place is never lower above home


def predicted_target(target: FollowTarget | None, now_us: int) -> tuple[Vec3 | None, Vec3]:
    """The follow-me target where its last estimate and velocity put it now (it reports at about 1 Hz):
    (position [m] NED, velocity [m/s] NED); the position is None once it has been silent for FOLLOW_TIMEOUT_S
    (the vehicle then holds)."""
    if target is None or now_us - target.time_us > FOLLOW_TIMEOUT_S * 1e6:
        return None, (0.0, 0.0, 0.0)
    p, v = target.pos_ned, target.vel_ned
    dt = (now_us - target.time_us) * 1e-6
    return (p[0] + v[0] * dt, p[1] + v[1] * dt, p[2] + v[2] * dt), v


def _deadzone(x: float) -> float:
    """A stick value −1..1 with STICK_DEADZONE removed and the rest rescaled to −1..1."""
    if abs(x) <= STICK_DEADZONE:
        return 0.0
    return math.copysign((abs(x) - STICK_DEADZONE) / (1.0 - STICK_DEADZONE), x)


class FollowTask:
    def __init__(self) -> None:
        self.filtered: list[float] | None = None  # low-passed target (n, e, d) [m]
        self.course = 0.0  # [rad] the target's course
        self.angle: float | None = None  # [rad] the vehicle's bearing from the target now asked for (the orbit)
        self.dist_adj = 0.0  # [m] the sticks' change of the follow distance
        self.height_adj = 0.0  # [m] of the follow height
        self.angle_adj = 0.0  # [rad] of the follow angle
        self.slew = YawSlew(0.0, 1.0)

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None:
        self.slew = YawSlew(ctx.yaw, ctx.nav.yaw_rate_max)
        self.filtered, self.course, self.angle = None, 0.0, None
        self.dist_adj = self.height_adj = self.angle_adj = 0.0

    def apply(self, command: TaskCommand) -> bool:
        return False

    def update(self, ctx: TaskContext) -> TaskOutput:
        nav, dt = ctx.nav, ctx.dt_s
        target_ned, tv = predicted_target(ctx.follow, ctx.now_us)
        if target_ned is None:  # no target (yet, or it went silent): hold
            p = ctx.est.pos_ned if self.filtered is None else self._point(ctx, self._dist(ctx))
            return TaskOutput(FlightSetpoint(pos_ned=p, yaw=self.slew.yaw), wants_air=False)
        f = self.filtered
        if f is None:
            f = self.filtered = list(target_ned)
        k = dt / (max(10.0 * nav.follow_resp, 1e-3) + dt)
        for i in range(3):  # moves with the target's velocity, converges on its estimate (no lag on a steady walk)
            f[i] += tv[i] * dt + k * (target_ned[i] - f[i])
        if math.hypot(tv[0], tv[1]) > COURSE_MIN_SPEED:
            self.course = math.atan2(tv[1], tv[0])
        dist_before = self._dist(ctx)
        pn, pe = ctx.est.pos_ned[0] - f[0], ctx.est.pos_ned[1] - f[1]
        # the bearing turns no faster than the vehicle can follow it at FLW_TGT_MAX_VEL from where it is: a vehicle
        # still far out (just entered, the target jumped) is not sent a 10 m/s feed-forward spinning round a
        # 2 m circle, which tilted it past FD_FAIL_ANGLE at 1 m height (MAVSDK's follow_me_example)
        reach = max(dist_before, math.hypot(pn, pe))
        omega_max = nav.follow_max_vel / reach if nav.follow_max_vel > 0.0 else math.inf
        self._sticks(ctx, min(ANGLE_ADJUST_RAD_S, omega_max))
        dist = self._dist(ctx)
        dist_rate = (dist - dist_before) / dt
        desired = self.course + nav.follow_angle + self.angle_adj
        if self.angle is None:  # the orbit starts where the vehicle is (or at the asked angle, on the target)
            self.angle = math.atan2(pe, pn) if math.hypot(pn, pe) > 1.0 else desired
        step = wrap_pi(desired - self.angle)
        if omega_max * dt < abs(step):
            step = math.copysign(omega_max * dt, step)
        self.angle = wrap_pi(self.angle + step)
        omega = step / dt
        c, s = math.cos(self.angle), math.sin(self.angle)
        sp = self._point(ctx, dist)
        vel = (tv[0] + dist_rate * c - omega * dist * s, tv[1] + dist_rate * s + omega * dist * c, 0.0)
        yaw_target = math.atan2(f[1] - ctx.est.pos_ned[1], f[0] - ctx.est.pos_ned[0])
        yaw, rate = self.slew.update(yaw_target, dt)
        return TaskOutput(FlightSetpoint(pos_ned=sp, yaw=yaw, vel_ned=vel, yaw_rate=rate), wants_air=False)

    def _sticks(self, ctx: TaskContext, angle_rate_max: float) -> None:
        """The pilot's adjustments of distance, height and angle (fresh sticks only)."""
        m, nav, dt = ctx.manual, ctx.nav, ctx.dt_s
        if m is None:
            return
        self.dist_adj = max(self.dist_adj + DIST_ADJUST_MPS * _deadzone(m.pitch) * dt, MIN_DIST_M - nav.follow_dist)
        self.height_adj = max(self.height_adj + HEIGHT_ADJUST_MPS * _deadzone(2.0 * m.throttle - 1.0) * dt,
                              MIN_HEIGHT_M - nav.follow_height)
        self.angle_adj = wrap_pi(self.angle_adj + angle_rate_max * _deadzone(m.roll) * dt)

    def _dist(self, ctx: TaskContext) -> float:
        return max(ctx.nav.follow_dist + self.dist_adj, MIN_DIST_M)

    def _point(self, ctx: TaskContext, dist: float) -> Vec3:
        """The place to be: ``dist`` from the filtered target on the orbit's bearing, at the follow height."""
        nav, f = ctx.nav, self.filtered
        assert f is not None
        a = self.angle if self.angle is not None else self.course + nav.follow_angle
        z = (f[2] if nav.follow_alt_mode == 2 else ctx.home_ned[2]) - max(nav.follow_height + self.height_adj,
                                                                          MIN_HEIGHT_M)
        z = min(z, ctx.home_ned[2] - MIN_HEIGHT_M)  # never below MIN_HEIGHT_M above home (a target GPS low)
        return (f[0] + dist * math.cos(a), f[1] + dist * math.sin(a), z)
