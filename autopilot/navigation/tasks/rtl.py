"""Return to launch (PX4 AUTO.RTL, RTL_TYPE 0): climb to the return altitude, fly to the closest of home and the
rally points, descend to RTL_DESCEND_ALT, wait RTL_LAND_DELAY, land.

Return altitude above the destination (PX4's cone rule): within RTL_MIN_DIST horizontally, the current altitude;
otherwise the lower of RTL_RETURN_ALT and the height of the RTL_CONE_ANG cone at the vehicle's distance (a cone of
half-angle α about the vertical through the destination reaches d / tan α at distance d; 0° = always
RTL_RETURN_ALT), never below the current altitude.
"""
from __future__ import annotations

import math

from autopilot.core.cycle import FlightSetpoint
from autopilot.core.types import Vec3
from autopilot.navigation.tasks.auto import LandTask, Leg
from autopilot.navigation.tasks.base import TaskCommand, TaskContext, TaskOutput, YawSlew

CLIMB, RETURN, DESCEND, LOITER, LAND = "climb", "return", "descend", "loiter", "land"


def return_height(dist_m: float, height_m: float, return_alt: float, cone: float, min_dist: float) -> float:
    """[m] above the destination to fly home at, from the horizontal distance and height above it [m]."""
    if dist_m < min_dist:
        return height_m
    cone_h = return_alt if cone <= 0.0 or cone >= math.pi / 2 else dist_m / math.tan(cone)
    return max(height_m, min(return_alt, cone_h))


class RtlTask:
    def __init__(self, destinations: list[tuple[Vec3, str]]) -> None:
        """destinations: (point NED [m], name) candidates, home first; the closest horizontally when the return
        begins is flown to."""
        self.destinations = destinations
        self.phase = CLIMB
        self._leg: Leg | None = None
        self._land: LandTask | None = None
        self._loiter_until_us: int | None = None
        self.events: list[str] = []

    def apply(self, command: TaskCommand) -> bool:
        return False

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None:
        destinations = self.destinations
        p = ctx.est.pos_ned
        self.dest, self.dest_name = min(destinations, key=lambda d: math.hypot(d[0][0] - p[0], d[0][1] - p[1]))
        dist = math.hypot(self.dest[0] - p[0], self.dest[1] - p[1])
        above = self.dest[2] - p[2]  # [m] height above the destination
        nav = ctx.nav
        self.cruise_h = return_height(dist, above, nav.rtl_return_alt, nav.rtl_cone, nav.rtl_min_dist)
        self.slew = YawSlew(ctx.yaw, nav.yaw_rate_max)
        self.phase = CLIMB
        self._leg = None
        self._land = None
        self._loiter_until_us = None
        self.events = [f"returning to {self.dest_name} at {self.cruise_h:.1f} m"]
        self._start_phase(ctx, CLIMB)

    def _start_phase(self, ctx: TaskContext, phase: str) -> None:
        self.phase = phase
        p, d = ctx.est.pos_ned, self.dest
        if phase == CLIMB:
            z = min(p[2], d[2] - self.cruise_h)  # never descend to "climb"
            self._leg = Leg(ctx, p, (p[0], p[1], z), yaw=ctx.yaw, yaw_slew=self.slew)
        elif phase == RETURN:
            self._leg = Leg(ctx, p, (d[0], d[1], p[2]), yaw_slew=self.slew)
        elif phase == DESCEND:
            z = max(p[2], d[2] - ctx.nav.rtl_descend_alt)  # descend only, to RTL_DESCEND_ALT
            self._leg = Leg(ctx, p, (d[0], d[1], z), yaw=self.slew.yaw, yaw_slew=self.slew)
        elif phase == LOITER:
            self._leg = None
            delay = ctx.nav.rtl_land_delay
            self._loiter_until_us = None if delay < 0 else ctx.now_us + round(delay * 1e6)
            self._hold = (d[0], d[1], p[2])
        elif phase == LAND:
            self._leg = None
            self._land = LandTask((d[0], d[1]))
            self._land.activate(ctx, None)
            self.events.append(f"{self.dest_name} reached, landing")

    def update(self, ctx: TaskContext) -> TaskOutput:
        if self.phase == LAND:
            out = self._land.update(ctx)
            return out._replace(events=self._take())
        if self.phase == LOITER:
            if self._loiter_until_us is not None and ctx.now_us >= self._loiter_until_us:
                self._start_phase(ctx, LAND)
                return self.update(ctx)
            yaw, rate = self.slew.update(self.slew.yaw, ctx.dt_s)
            return TaskOutput(FlightSetpoint(pos_ned=self._hold, yaw=yaw, yaw_rate=rate), wants_air=False,
                              events=self._take())
        sp = self._leg.update(ctx)
        if self._leg.done:
            self._start_phase(ctx, {CLIMB: RETURN, RETURN: DESCEND, DESCEND: LOITER}[self.phase])
        return TaskOutput(sp, wants_air=False, events=self._take())

    def _take(self) -> tuple[str, ...]:
        out, self.events = tuple(self.events), []
        return out
