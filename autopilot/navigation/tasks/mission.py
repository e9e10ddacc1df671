"""AUTO.MISSION (pure): fly the uploaded plan item by item, as PX4's navigator does.

Positional items (NAV_WAYPOINT, NAV_TAKEOFF, NAV_LAND, NAV_LOITER_*) are flown as straight legs from where the
vehicle is; a waypoint is reached inside its acceptance radius (param2, 0 = NAV_ACC_RAD) horizontally and
NAV_MC_ALT_RAD vertically, then held for param1 seconds. A waypoint with no hold time and a successor waypoint is
flown through: its leg ends at cruise speed and the next leg starts inside the acceptance radius, on the line from
the waypoint just passed to the next (as PX4): the reference turns from where it is and merges onto that line. DO_* and
CONDITION_* items act at once. Camera, gimbal and video items are accepted (they round-trip on download) and have
no effect: this vehicle carries neither. The output tells the navigator what comes next: RTL at a return item, HOLD
once complete in the air, and a DO_SET_HOME as a request the vehicle applies before the mission goes on.
"""
from __future__ import annotations

import math
from typing import Callable

from autopilot.core.cycle import FlightSetpoint
from autopilot.core.rotation import wrap_pi
from autopilot.core.topics import MissionItem, MissionStatus, Mode
from autopilot.core.types import Vec3
from autopilot.navigation.params import NavParams
from autopilot.navigation.plan import (COMPONENT_ARM_DISARM, CONDITION_DELAY, CONDITION_YAW, DO_CHANGE_SPEED, DO_JUMP,
                                       DO_SET_HOME,
                                       DO_SET_ROI_LOCATION, DO_SET_ROI_NONE, MISSION_STATE_ACTIVE,
                                       MISSION_STATE_COMPLETE, MISSION_STATE_NONE, MISSION_STATE_NOT_STARTED,
                                       MISSION_STATE_PAUSED, NAV_DELAY, NAV_LAND, NAV_LOITER_TIME, NAV_LOITER_UNLIM,
                                       NAV_RETURN_TO_LAUNCH, NAV_TAKEOFF, NAV_WAYPOINT)
from autopilot.navigation.tasks.auto import LandTask, Leg
from autopilot.navigation.tasks.base import (NAN, ArmDisarm, SetHome, TaskCommand, TaskContext, TaskOutput, TaskRequest, YawSlew,
                                             heading_to)

WAYPOINT, LOITER_UNLIM, LOITER_TIME, RTL, LAND, TAKEOFF, DELAY = (NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME,
                                                                   NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF,
                                                                   NAV_DELAY)  # short names in this module
POSITIONAL = {WAYPOINT, LOITER_UNLIM, LOITER_TIME, LAND, TAKEOFF}
RETARGET = {WAYPOINT, LOITER_UNLIM, LOITER_TIME}  # flown to again from where the vehicle is when home moves


def max_speed_to_stop(distance_m: float, accel: float, jerk: float) -> float:
    """[m/s] the highest speed from which a stop within ``distance_m`` [m] is possible at ``accel`` [m/s²] with
    the jerk [m/s³] delay of building it up (PX4's computeMaxSpeedFromDistance, final speed 0):
    0 = v² − 2 a (d − v · 2a / j)."""
    b = 4.0 * accel * accel / jerk
    c = -2.0 * accel * max(distance_m, 0.0)
    return 0.5 * (-b + math.sqrt(b * b - 4.0 * c))


def fly_through_speed(prev: Vec3, wp: Vec3, nxt: Vec3, cruise: float, nav: NavParams, acc_rad_m: float) -> float:
    """[m/s] the speed through a fly-through waypoint ``wp`` between legs from ``prev`` and to ``nxt`` (local NED),
    as PX4's FlightTaskAuto: the turn's limit √(a_c · r · tan(α/2)) with α the angle at the waypoint between the
    two legs (π on a straight line: no limit), a_c = MPC_XY_TRAJ_P · MPC_ACC_HOR and r the acceptance radius; no
    more than a stop within the next leg allows, nor the cruise speed."""
    u = (prev[0] - wp[0], prev[1] - wp[1])
    w = (nxt[0] - wp[0], nxt[1] - wp[1])
    nu, nw = math.hypot(*u), math.hypot(*w)
    if nu < 1e-3 or nw < 1e-3:
        return 0.0
    alpha = math.acos(max(-1.0, min(1.0, (u[0] * w[0] + u[1] * w[1]) / (nu * nw))))
    t = math.tan(alpha / 2.0)
    turn = math.inf if t > 1e6 else math.sqrt(nav.traj_p * nav.acc_xy * acc_rad_m * t)
    return min(turn, max_speed_to_stop(nw, nav.acc_xy, nav.jerk), cruise)


class MissionTask:
    """The mission executor: its position in the plan survives a pause (HOLD) and a resume."""

    def __init__(self, items: tuple[MissionItem, ...], to_ned: Callable[[MissionItem], Vec3]) -> None:
        """``to_ned``: an item's position in the local frame (NaN components: keep the current one), as home is
        when the item begins."""
        self.items = items
        self.to_ned = to_ned
        self.seq = next((i.seq for i in items if i.current), 0) if items else 0
        self.reached_seq = -1
        self.reached_count = 0
        self.started = False
        self.finished = False
        self.rtl_requested = False
        self.cruise: float | None = None  # DO_CHANGE_SPEED
        self.roi: Vec3 | None = None
        self._jumps: dict[int, int] = {}  # DO_JUMP seq → jumps done
        self._item_started = False
        self._leg: Leg | None = None
        self._leg_home: Vec3 | None = None  # home (local NED) when the current item's leg was planned
        self._leg_yaw, self._leg_exit = NAN, 0.0  # the current leg's fixed heading and exit speed
        self._ref: Vec3 | None = None  # [m] where the leg's reference was last cycle
        self._missed = False  # the current fly-through waypoint was passed outside its acceptance
        self._land: LandTask | None = None
        self._hold_until_us: int | None = None
        self._reached = False
        self._slew: YawSlew | None = None
        self._hold_point: Vec3 | None = None
        self._climb_first: Vec3 | None = None  # the item's own target while an implicit takeoff climbs
        self._through: tuple[Vec3, Vec3] | None = None  # (the waypoint flown through, the reference there)
        self._events: list[str] = []
        self._requests: list[TaskRequest] = []
        self._cycle_us = -1  # the cycle the item loop's bound counts in (a cycle may update the task twice)
        self._passes = 0

    # ------------------------------------------------------------------ progress
    def status(self, active: bool) -> MissionStatus:
        if not self.items:
            state = MISSION_STATE_NONE
        elif self.finished:
            state = MISSION_STATE_COMPLETE
        elif not self.started:
            state = MISSION_STATE_NOT_STARTED
        else:
            state = MISSION_STATE_ACTIVE if active else MISSION_STATE_PAUSED
        return MissionStatus(self.seq, len(self.items), state, self.reached_seq, self.reached_count)

    def set_current(self, seq: int) -> str:
        """Continue from item ``seq`` (MISSION_SET_CURRENT, DO_SET_MISSION_CURRENT); "" or why not."""
        if not 0 <= seq < len(self.items):
            return f"mission item {seq} does not exist (0..{len(self.items) - 1})"
        self.seq, self.finished, self._item_started = seq, False, False
        self._through = None
        return ""

    def reset_jumps(self) -> None:
        self._jumps.clear()

    def resume(self) -> None:
        """Fly the current item again from where the vehicle is (after a pause)."""
        self._item_started = False
        self._through = None

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None:
        """MISSION entered (or re-armed in it): go on from the current item, from where the vehicle is."""
        self.resume()

    def apply(self, command: TaskCommand) -> bool:
        return False

    # ------------------------------------------------------------------ flying
    def update(self, ctx: TaskContext) -> TaskOutput:
        self.started = True
        if self._slew is None:
            self._slew = YawSlew(ctx.yaw, ctx.nav.yaw_rate_max)
        if ctx.now_us != self._cycle_us:
            self._cycle_us, self._passes = ctx.now_us, 0
        while self._passes <= len(self.items):  # non-positional items act at once; a DO_JUMP loop is bounded
            self._passes += 1
            if self.finished or self.rtl_requested:
                return self._hold(ctx)
            if not self._item_started and not self._start_item(ctx):
                if self._requests:  # the vehicle applies them, then updates the mission again this cycle
                    requests, self._requests = tuple(self._requests), []
                    return TaskOutput(None, wants_air=False, events=self._take(), requests=requests)
                continue  # the item completed at once: go on with the next
            return self._fly(ctx)
        self._events.append("mission: DO_JUMP loop without a positional item, holding")
        self.finished = True
        return self._hold(ctx)

    def _advance(self, ctx: TaskContext) -> None:
        self._item_started = False
        if self.seq + 1 >= len(self.items):
            self.finished = True
            self._hold_point = ctx.est.pos_ned
            self._events.append("mission complete")
        else:
            self.seq += 1

    def _mark_reached(self) -> None:
        self.reached_seq = self.seq
        self.reached_count += 1

    def _start_item(self, ctx: TaskContext) -> bool:
        """Begin the current item; False when it completed at once (the caller goes on)."""
        it = self.items[self.seq]
        c = it.command
        self._item_started = True
        self._leg_home = ctx.home_ned
        self._missed = False
        self._reached = False
        self._hold_until_us = None
        self._land = None
        self._leg = None
        if c in POSITIONAL:
            target = self._target(ctx, it)
            if c == TAKEOFF:
                target = (ctx.est.pos_ned[0], ctx.est.pos_ned[1], target[2])
            yaw = math.radians(it.param4) if c in (WAYPOINT,) and math.isfinite(it.param4) else NAN
            if self.roi is not None:
                yaw = heading_to(target, self.roi, 0.5)
            start, from_ned = ctx.est.pos_ned, None
            if self._through is not None and not ctx.landed:  # after a fly-through: the line between waypoints
                start, from_ned = self._through
            self._through = None
            exit_speed = 0.0
            if c == WAYPOINT and not it.param1 > 0.0 and self._next_is_waypoint():
                nxt = self._target(ctx, self.items[self.seq + 1])
                rad = it.param2 if it.param2 > 0.0 else ctx.nav.acc_rad
                exit_speed = fly_through_speed(start, target, nxt, self.cruise or ctx.nav.cruise, ctx.nav, rad)
            if c == LAND:
                target = (target[0], target[1], start[2])  # fly there at the current altitude, then land
            self._climb_first = None
            if ctx.landed and c != TAKEOFF:  # on the ground: take off vertically first (PX4 inserts a takeoff)
                z = min(target[2], ctx.home_ned[2] - ctx.nav.takeoff_alt)
                self._climb_first = target
                target = (start[0], start[1], z)
                exit_speed, yaw = 0.0, ctx.yaw
            self._leg = Leg(ctx, start, target, self.cruise, yaw, exit_speed, yaw_slew=self._slew,
                            from_ned=from_ned)
            self._leg_yaw, self._leg_exit = yaw, exit_speed
            return True
        if c == RTL:
            self._mark_reached()
            self.rtl_requested = True
            return False  # the navigator switches to RTL; meanwhile hold
        if c in (DELAY, CONDITION_DELAY):
            self._hold_point = ctx.est.pos_ned if self._hold_point is None else self._hold_point
            self._hold_until_us = ctx.now_us + round(max(it.param1, 0.0) * 1e6)
            return True
        if c == CONDITION_YAW:
            self._yaw_target = self._condition_yaw(ctx, it)
            self._hold_point = ctx.est.pos_ned if self._hold_point is None else self._hold_point
            return True
        if c == DO_JUMP:
            done = self._jumps.get(it.seq, 0)
            target, repeat = int(it.param1), int(it.param2)
            self._mark_reached()
            if repeat < 0 or done < repeat:
                self._jumps[it.seq] = done + 1
                self._item_started = False
                self.seq = target
                return False
            self._advance(ctx)
            return False
        if c == DO_CHANGE_SPEED:
            self.cruise = it.param2 if it.param2 > 0.0 else None
        elif c == DO_SET_HOME:
            self._requests.append(SetHome(it))
        elif c == DO_SET_ROI_LOCATION:
            self.roi = self.to_ned(it)
        elif c == DO_SET_ROI_NONE:
            self.roi = None
        elif c == COMPONENT_ARM_DISARM:
            self._requests.append(ArmDisarm(it))
        self._mark_reached()
        self._advance(ctx)
        return False

    def _next_is_waypoint(self) -> bool:
        return self.seq + 1 < len(self.items) and self.items[self.seq + 1].command == WAYPOINT

    def _target(self, ctx: TaskContext, it: MissionItem) -> Vec3:
        t = self.to_ned(it)
        p = ctx.est.pos_ned
        return (t[0] if math.isfinite(t[0]) else p[0], t[1] if math.isfinite(t[1]) else p[1],
                t[2] if math.isfinite(t[2]) else p[2])

    @staticmethod
    def _condition_yaw(ctx: TaskContext, it: MissionItem) -> float:
        a = math.radians(it.param1)
        if it.param4:  # relative: param3 −1 counter-clockwise, 1 (or 0) clockwise
            return wrap_pi(ctx.yaw + (-a if it.param3 < 0 else a))
        return wrap_pi(a)

    def _fly(self, ctx: TaskContext) -> TaskOutput:
        it = self.items[self.seq]
        c = it.command
        if self._hold_until_us is not None and c in (DELAY, CONDITION_DELAY):
            if ctx.now_us >= self._hold_until_us:
                self._mark_reached()
                self._advance(ctx)
            return self._hold(ctx)
        if c == CONDITION_YAW:
            yaw, rate = self._slew.update(self._yaw_target, ctx.dt_s)
            if abs(wrap_pi(ctx.yaw - self._yaw_target)) < math.radians(3.0):
                self._mark_reached()
                self._advance(ctx)
            return TaskOutput(FlightSetpoint(pos_ned=self._hold_point, yaw=yaw, yaw_rate=rate), wants_air=True,
                              events=self._take())
        if self._land is not None:
            out = self._land.update(ctx)
            if out.done:
                self.finished = True
                self._events.append("mission complete: landed")
            return out._replace(events=self._take(), done=self.finished, next_mode=self._after(ctx))
        if (ctx.home_ned != self._leg_home and c in RETARGET and not self._reached and self._climb_first is None
                and self._ref is not None):
            # home moved (DO_SET_HOME): an item above home moved with it (PX4 re-resolves it); the leg now ends
            # there, and the reference merges onto the new line from where it is, at the auto limits
            self._leg_home = ctx.home_ned
            target = self._target(ctx, it)
            if math.dist(target, self._leg.end) > 0.01:
                self._leg = Leg(ctx, self._leg.start, target, self.cruise, self._leg_yaw, self._leg_exit,
                                yaw_slew=self._slew, from_ned=self._ref)
        through = c == WAYPOINT and not it.param1 > 0.0 and self._next_is_waypoint()
        if (through and not self._missed and not self._reached and self._leg.traj.remaining_m <= 0.0
                and self._passed(ctx)):
            # flown past a fly-through waypoint outside its acceptance (the reference coasts on beyond it): brake,
            # come back and take it (PX4's missed-waypoint recovery), never fly on along the line
            self._missed = True
            self._events.append(f"mission item {it.seq} missed: flying back to it")
            self._leg = Leg(ctx, ctx.est.pos_ned, self._leg.end, self.cruise, self._leg_yaw, 0.0,
                            yaw_slew=self._slew)
        sp = self._leg.update(ctx)
        self._ref = sp.pos_ned
        self._hold_point = self._leg.end
        if self._climb_first is not None:  # the implicit takeoff's climb is done: now the item's own leg
            if self._leg.done:
                target, self._climb_first = self._climb_first, None
                self._leg = Leg(ctx, ctx.est.pos_ned, target, self.cruise, yaw_slew=self._slew)
            return TaskOutput(sp, wants_air=True, events=self._take())
        # a stop item is reached inside its acceptance radius once the leg has brought the vehicle to rest there
        # (PX4's NAV_ACC_RAD default of 10 m would otherwise start a loiter's time 10 m early); a fly-through
        # waypoint inside its radius
        if not self._reached and self._within_acceptance(ctx, it) and (through or self._leg.done):
            self._reached = True
            self._mark_reached()
            hold_s = it.param1 if c in (WAYPOINT, LOITER_TIME) and it.param1 > 0.0 else 0.0
            self._hold_until_us = ctx.now_us + round(hold_s * 1e6)
        if self._reached:
            if c == LOITER_UNLIM or (self._climb_first is not None):
                pass
            elif c == LAND and self._leg.done:
                self._land = LandTask((self._leg.end[0], self._leg.end[1]))
                self._land.activate(ctx, None)
            elif c != LAND and (through or self._leg.done and ctx.now_us >= self._hold_until_us):
                self._advance(ctx)
                if through and not self.finished:
                    self._through = (self._leg.end, sp.pos_ned)
        return TaskOutput(sp, wants_air=True, events=self._take())

    def _passed(self, ctx: TaskContext) -> bool:
        """Whether the vehicle is beyond the leg's end, along the leg (horizontally)."""
        a, b, p = self._leg.start, self._leg.end, ctx.est.pos_ned
        return (p[0] - b[0]) * (b[0] - a[0]) + (p[1] - b[1]) * (b[1] - a[1]) > 0.0

    def _within_acceptance(self, ctx: TaskContext, it: MissionItem) -> bool:
        end, p = self._leg.end, ctx.est.pos_ned
        rad = it.param2 if it.command == WAYPOINT and it.param2 > 0.0 else ctx.nav.acc_rad
        if it.command == TAKEOFF:
            return abs(p[2] - end[2]) < ctx.nav.alt_rad
        return math.hypot(p[0] - end[0], p[1] - end[1]) < rad and abs(p[2] - end[2]) < ctx.nav.alt_rad

    def _hold(self, ctx: TaskContext) -> TaskOutput:
        if self._hold_point is None:
            self._hold_point = ctx.est.pos_ned
        yaw, rate = self._slew.update(self._slew.yaw, ctx.dt_s)
        if self.rtl_requested:  # a return item: the mission ends here, RTL takes over
            self.rtl_requested = False
            self.finished = True
            after: tuple[Mode, str] | None = (Mode.RTL, "mission: return to launch")
        else:
            after = self._after(ctx)
        return TaskOutput(FlightSetpoint(pos_ned=self._hold_point, yaw=yaw, yaw_rate=rate), wants_air=False,
                          done=self.finished, events=self._take(), next_mode=after)

    def _after(self, ctx: TaskContext) -> tuple[Mode, str] | None:
        """The mode to ask for once the mission is complete: HOLD in the air (on the ground it is over)."""
        return (Mode.HOLD, "mission complete") if self.finished and not ctx.landed else None

    def _take(self) -> tuple[str, ...]:
        out, self._events = tuple(self._events), []
        return out
