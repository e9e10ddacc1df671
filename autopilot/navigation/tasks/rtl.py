"""Return to launch (PX4 AUTO.RTL): climb to the return altitude, fly to the destination RTL_TYPE chooses, descend
to RTL_DESCEND_ALT, wait RTL_LAND_DELAY, land.

Destination (PX4's navigator/rtl.cpp, direct-path types; this vehicle has no mission landing patterns, since it
does not take DO_LAND_START, so those are never a candidate): 0 and 3, the closest of home and the rally points
(a rally point must be ``MIN_DIST_THRESHOLD`` closer than home to win); 1, the closest rally point, home only
without one; 5, the closest rally point, or where the vehicle is without one; 6, home if the return's time
estimate (climb, cruise, descent and landing at the auto speeds, × RTL_TIME_FACTOR + RTL_TIME_MARGIN) is shorter
than the battery's remaining time, otherwise the closest rally point (home without one) — and when the battery
gives no time (capacity unknown), as 0. Types 2 and 4 (mission paths) are refused at PARAM_SET.

Return altitude above the destination (PX4's cone rule): within RTL_MIN_DIST horizontally, the current altitude;
otherwise the lower of RTL_RETURN_ALT and the height of the RTL_CONE_ANG cone at the vehicle's distance (a cone of
half-angle α about the vertical through the destination reaches d / tan α at distance d; 0° = always
RTL_RETURN_ALT), never below the current altitude.

Route (PX4's 2026 RTL_DIRECT geofence avoidance, navigation/fence_route.py): with a geofence, when the straight
line to the destination leaves it, the return flies through the corner points of the shortest route round it,
one straight leg after another at the return altitude; without a route, straight (and says so).
"""
from __future__ import annotations

import math

from typing import Callable

from autopilot.core.cycle import FlightSetpoint
from autopilot.core.types import Vec3
from autopilot.navigation.tasks.auto import LandTask, Leg
from autopilot.navigation.params import NavParams
from autopilot.navigation.tasks.base import TaskCommand, TaskContext, TaskOutput, YawSlew

CLIMB, RETURN, DESCEND, LOITER, LAND = "climb", "return", "descend", "loiter", "land"
# (start NE, destination NE) [m] → the corner points between them ([] straight, None: no route found)
Router = Callable[[tuple[float, float], tuple[float, float]], "list[tuple[float, float]] | None"]
MIN_DIST_THRESHOLD = 2.0  # [m] a rally point must be this much closer than home to be chosen (PX4's)


def return_height(dist_m: float, height_m: float, return_alt: float, cone: float, min_dist: float) -> float:
    """[m] above the destination to fly home at, from the horizontal distance and height above it [m]."""
    if dist_m < min_dist:
        return height_m
    cone_h = return_alt if cone <= 0.0 or cone >= math.pi / 2 else dist_m / math.tan(cone)
    return max(height_m, min(return_alt, cone_h))


def return_time_s(pos_ned: Vec3, dest_ned: Vec3, nav: NavParams) -> float:
    """[s] PX4's direct-return time estimate with its safety factor and margin: climb to the return altitude,
    cruise, descend to RTL_DESCEND_ALT, then land at MPC_LAND_SPEED (RTL_LAND_DELAY waited if ≥ 0)."""
    dist = math.hypot(dest_ned[0] - pos_ned[0], dest_ned[1] - pos_ned[1])
    above = dest_ned[2] - pos_ned[2]
    cruise_h = return_height(dist, above, nav.rtl_return_alt, nav.rtl_cone, nav.rtl_min_dist)
    descend_h = min(nav.rtl_descend_alt, cruise_h)
    t = ((cruise_h - above) / max(nav.v_up, 0.1) + dist / max(nav.cruise, 0.1)
         + (cruise_h - descend_h) / max(nav.v_down, 0.1) + descend_h / max(nav.land_speed, 0.1)
         + max(nav.rtl_land_delay, 0.0))
    return t * nav.rtl_time_factor + nav.rtl_time_margin


def choose_destination(rtl_type: int, pos_ned: Vec3, home_ned: Vec3, rally: list[Vec3], battery_time_s: float,
                       nav: NavParams) -> tuple[Vec3, str]:
    """Where RTL_TYPE sends the vehicle from ``pos_ned``: (point NED [m], name); see the module's docstring."""
    def dist(p: Vec3) -> float:
        return math.hypot(p[0] - pos_ned[0], p[1] - pos_ned[1])

    def closest_rally(limit: float) -> tuple[Vec3, str] | None:
        best, best_d = None, limit
        for i, p in enumerate(rally):
            if dist(p) + MIN_DIST_THRESHOLD < best_d:
                best, best_d = (p, f"rally point {i}"), dist(p)
        return best

    home = (home_ned, "home")
    if rtl_type == 6:
        if math.isfinite(battery_time_s) and return_time_s(pos_ned, home_ned, nav) < battery_time_s:
            return home
        limit = math.inf if math.isfinite(battery_time_s) else dist(home_ned)
        return closest_rally(limit) or home
    if rtl_type == 5:
        return closest_rally(math.inf) or (pos_ned, "here (no rally point)")
    if rtl_type == 1:
        return closest_rally(math.inf) or home
    return closest_rally(dist(home_ned)) or home


class RtlTask:
    def __init__(self, home_ned: Vec3, rally: list[Vec3], battery_time_s: float = math.nan,
                 router: Router | None = None) -> None:
        """home_ned and the rally points [m] local NED, the battery's remaining time [s] (NaN: unknown); the
        destination is chosen by RTL_TYPE when the return begins; ``router`` plans the route round the geofence
        (None: straight)."""
        self.home_ned, self.rally, self.battery_time_s = home_ned, rally, battery_time_s
        self.router = router
        self.route: list[tuple[float, float]] = []  # [m] NE: the corner points still to fly through
        self.phase = CLIMB
        self._leg: Leg | None = None
        self._land: LandTask | None = None
        self._loiter_until_us: int | None = None
        self._to_dest = True  # the RETURN leg flown ends at the destination (not at a corner point)
        self.events: list[str] = []

    def apply(self, command: TaskCommand) -> bool:
        return False

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None:
        p = ctx.est.pos_ned
        self.dest, self.dest_name = choose_destination(ctx.nav.rtl_type, p, self.home_ned, self.rally,
                                                       self.battery_time_s, ctx.nav)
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
        self.route = []
        if self.router is not None:
            r = self.router((p[0], p[1]), (self.dest[0], self.dest[1]))
            if r is None:
                self.events.append("no return route round the geofence found: returning straight")
            elif r:
                self.route = list(r)
                self.events.append(f"return route round the geofence: {len(r)} corner point(s)")
        self._start_phase(ctx, CLIMB)

    def _start_phase(self, ctx: TaskContext, phase: str) -> None:
        self.phase = phase
        p, d = ctx.est.pos_ned, self.dest
        if phase == CLIMB:
            z = min(p[2], d[2] - self.cruise_h)  # never descend to "climb"
            self._leg = Leg(ctx, p, (p[0], p[1], z), yaw=ctx.yaw, yaw_slew=self.slew)
        elif phase == RETURN:  # to the next corner point of the route, else to the destination
            n, e = self.route.pop(0) if self.route else (d[0], d[1])
            self._leg = Leg(ctx, p, (n, e, p[2]), yaw_slew=self.slew)
            self._to_dest = (n, e) == (d[0], d[1])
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
            at_corner = self.phase == RETURN and not self._to_dest
            nxt = RETURN if at_corner else {CLIMB: RETURN, RETURN: DESCEND, DESCEND: LOITER}[self.phase]
            self._start_phase(ctx, nxt)
        return TaskOutput(sp, wants_air=False, events=self._take())

    def _take(self) -> tuple[str, ...]:
        out, self.events = tuple(self.events), []
        return out
