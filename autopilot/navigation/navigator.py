"""The navigator (pure; PX4's navigator and flight-mode manager): runs the flight task of the current mode and keeps
what outlives a task — the mission's progress, the rally points, a pending goto, orbit and takeoff settings.

Every cycle ``update`` gets the mode the commander decided and returns the setpoint, whether the task wants to lift
off, the mode it asks for next (a takeoff that is complete → HOLD at the takeoff point; a mission's return item →
RTL; a mission complete in the air → HOLD), the requests the vehicle must apply before the task goes on and events
for people. Tasks are made from the mode table ``TASKS`` (``tasks/base.py`` has their contract) when their mode is
entered and when the vehicle is armed (a task never "flies" while disarmed). Nothing outside writes its fields: the
vehicle changes it through the named calls below.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math

from typing import Callable, ClassVar, Final, NamedTuple

from autopilot.core.cycle import FlightSetpoint
from autopilot.core.record import Record
from autopilot.core.topics import MissionStatus, Mode, Plan
from autopilot.core.types import Vec3
from autopilot.navigation.plan import MISSION_STATE_NONE
from autopilot.navigation.tasks.auto import GotoTask, HoldTask, LandTask, TakeoffTask
from autopilot.navigation.tasks.base import FlightTask, SetCruise, SetYaw, TaskContext, TaskRequest
from autopilot.navigation.tasks.manual import AltctlTask, PosctlTask, StabilizedTask
from autopilot.navigation.tasks.mission import MissionTask
from autopilot.navigation.tasks.offboard import OffboardTask
from autopilot.navigation.tasks.follow import FollowTask
from autopilot.navigation.tasks.orbit import OrbitTask
from autopilot.navigation.tasks.rtl import Router, RtlTask

# the modes the per-cycle path compares with, as module constants: compiled, ``Mode.X`` is a lookup on the
# enum class (~400 instructions), a Final a static (docs/performance.md)
_HOLD: Final = Mode.HOLD
_MISSION: Final = Mode.MISSION


class NavOutput(Record):
    """The navigator's answer for one cycle (a compiled Record, core/record.py)."""

    _fields: ClassVar[tuple[str, ...]] = ("setpoint", "wants_air", "next_mode", "events", "requests")

    def __init__(self, setpoint: FlightSetpoint | None, wants_air: bool, next_mode: tuple[Mode, str] | None,
                 events: tuple[str, ...], requests: tuple[TaskRequest, ...] = ()) -> None:
        self.setpoint = setpoint  # None only with requests: apply them, then update again this cycle
        self.wants_air = wants_air
        self.next_mode = next_mode  # (mode, why) the task asks for
        self.events = events
        self.requests = requests  # for the vehicle to apply before the task goes on


class OrbitRequest(NamedTuple):
    centre_ned: Vec3  # [m] (its D is the orbit's altitude)
    radius_m: float  # [m] > 0
    speed_mps: float  # [m/s] signed: > 0 clockwise seen from above
    yaw_behaviour: int  # ORBIT_YAW_BEHAVIOUR


TaskFactory = Callable[["Navigator", TaskContext], "FlightTask | None"]


def _takeoff(n: Navigator, ctx: TaskContext) -> FlightTask | None:
    return TakeoffTask(n.takeoff_alt if n.takeoff_alt is not None else ctx.nav.takeoff_alt)


def _mission(n: Navigator, ctx: TaskContext) -> FlightTask | None:
    return n.mission if n.mission is not None and n.mission.items else None  # (none uploaded: hold)


def _rtl(n: Navigator, ctx: TaskContext) -> FlightTask | None:
    return RtlTask(ctx.home_ned, list(n.rally), n.battery_time_s, n.return_router)


def _land(n: Navigator, ctx: TaskContext) -> FlightTask | None:
    return LandTask()


def _orbit(n: Navigator, ctx: TaskContext) -> FlightTask | None:
    o = n.orbit
    return None if o is None else OrbitTask(o.centre_ned, o.radius_m, o.speed_mps, o.yaw_behaviour)


def _goto(n: Navigator, ctx: TaskContext) -> FlightTask | None:
    g, n.goto_target = n.goto_target, None  # taken once: re-entering GOTO without a new target holds
    return GotoTask(*g) if g is not None else GotoTask(None)


def _follow(n: Navigator, ctx: TaskContext) -> FlightTask | None:
    return FollowTask()


def _posctl(n: Navigator, ctx: TaskContext) -> FlightTask | None:
    return PosctlTask()


def _altctl(n: Navigator, ctx: TaskContext) -> FlightTask | None:
    return AltctlTask(n.trim_roll)


def _stabilized(n: Navigator, ctx: TaskContext) -> FlightTask | None:
    return StabilizedTask(n.trim_roll, n.max_thrust_n)


def _offboard(n: Navigator, ctx: TaskContext) -> FlightTask | None:
    return OffboardTask(n.max_thrust_n, n.v_xy_max, n.pos_k, n.pos_v_max)


# The flight task of each mode (PX4's FlightModeManager table). A mode without an entry, or whose factory has
# nothing to fly (MISSION without a mission, ORBIT without an orbit), holds: HOLD's task is the navigator's own,
# since it takes the pending goto and the takeoff's hold point.
TASKS: dict[Mode, TaskFactory] = {
    Mode.TAKEOFF: _takeoff, Mode.MISSION: _mission, Mode.RTL: _rtl, Mode.LAND: _land, Mode.ORBIT: _orbit,
    Mode.FOLLOW: _follow, Mode.POSCTL: _posctl, Mode.ALTCTL: _altctl, Mode.STABILIZED: _stabilized,
    Mode.OFFBOARD: _offboard, Mode.GOTO: _goto,
}


class Navigator:
    def __init__(self, trim_roll: float, max_thrust_n: float, v_xy_max: float, pos_k: float = 1.0,
                 pos_v_max: float = 2.0) -> None:
        """trim_roll [rad]: the airframe's hover roll (manual tilt is about it); max_thrust_n [N]: the zero-moment
        maximum collective thrust (thrust 1.0 of offboard attitude and stabilized); v_xy_max [m/s]: the
        offboard speed limit (MPC_XY_VEL_MAX); pos_k [1/s], pos_v_max [m/s]: the position loop's gain and the
        limit of its own velocity demand (POS_K, POS_V_MAX), which an offboard position far away flies beyond."""
        self.trim_roll, self.max_thrust_n, self.v_xy_max = trim_roll, max_thrust_n, v_xy_max
        self.pos_k, self.pos_v_max = pos_k, pos_v_max
        self.orbit: OrbitRequest | None = None
        self.mission: MissionTask | None = None
        self.mission_plan = Plan(0)
        self.rally: tuple[Vec3, ...] = ()  # rally points, local NED
        self.battery_time_s = math.nan  # [s] the battery's remaining time (NaN: unknown), for RTL_TYPE 6
        self.return_router: Router | None = None  # the return's route round the geofence (None: no fence)
        self._task: FlightTask | None = None  # the flight task of the mode (TASKS)
        self._task_mode: Mode | None = None
        self._armed = False
        self._last: FlightSetpoint | None = None  # the last setpoint flown (a new task is activated with it)
        self._hold_point: Vec3 | None = None  # where the next HOLD holds (the takeoff target), else it brakes
        self._reposition: tuple[Vec3, float | None, float] | None = None  # (target, cruise, yaw) for HOLD
        self.goto_target: tuple[Vec3, float | None, float] | None = None  # (target, cruise, yaw) for GOTO
        self.takeoff_alt: float | None = None  # [m above home] the altitude the next TAKEOFF climbs to
        self.cruise: float | None = None  # [m/s] DO_CHANGE_SPEED for gotos (None: MPC_XY_CRUISE)

    # ------------------------------------------------------------------ plans and requests (named calls)
    def set_limits(self, v_xy_max: float, pos_k: float = 1.0, pos_v_max: float = 2.0) -> None:
        """MPC_XY_VEL_MAX [m/s], POS_K [1/s] or POS_V_MAX [m/s] changed: the limits of the next offboard task."""
        self.v_xy_max, self.pos_k, self.pos_v_max = v_xy_max, pos_k, pos_v_max

    def set_mission(self, plan: Plan, mission: MissionTask | None) -> None:
        self.mission_plan, self.mission = plan, mission
        if self._task_mode is _MISSION:
            self._task = None  # restart with the new plan

    def set_mission_current(self, seq: int, reset_jumps: bool) -> str:
        """Continue the mission from item ``seq`` (restarting a running mission from here); "" or why not."""
        m = self.mission
        if m is None:
            return "set current: no mission"
        why = m.set_current(seq)
        if why:
            return why
        if reset_jumps:
            m.reset_jumps()
        if self._task_mode is _MISSION:
            self._task = None  # fly the new current item from here
        return ""

    def set_rally(self, points: tuple[Vec3, ...]) -> None:
        self.rally = points

    def set_battery_time(self, seconds: float) -> None:
        """[s] the battery's remaining time (NaN: unknown), which RTL_TYPE 6 weighs the return against."""
        self.battery_time_s = seconds

    def set_cruise(self, speed: float | None) -> None:
        """DO_CHANGE_SPEED [m/s] for the auto legs from now on (None: back to MPC_XY_CRUISE), the mission's too."""
        self.cruise = speed
        if self.mission is not None:
            self.mission.cruise = speed
        if self._task is not None and self._task_mode is Mode.GOTO:
            self._task.apply(SetCruise(speed))

    def request_takeoff(self, altitude: float) -> None:
        """The altitude [m above home] TAKEOFF climbs to; a takeoff under way climbs to it from where it is."""
        self.takeoff_alt = altitude
        if self._task_mode is Mode.TAKEOFF:
            self._task = None

    def mission_status(self, mode: Mode) -> MissionStatus:
        if self.mission is None:
            return MissionStatus(0, 0, MISSION_STATE_NONE, -1, 0)
        return self.mission.status(active=mode is Mode.MISSION)

    def set_yaw(self, yaw: float) -> bool:
        """Turn the running task's heading to ``yaw`` [rad] (CONDITION_YAW); False if it has no use for it."""
        return self._task is not None and self._task.apply(SetYaw(yaw))

    def restart(self) -> None:
        """Start the current mode's task again from where the vehicle is (a new target)."""
        self._task = None

    def set_orbit(self, orbit: OrbitRequest) -> None:
        """The orbit the ORBIT mode flies (a new one while orbiting restarts the task)."""
        self.orbit = orbit
        if self._task_mode is Mode.ORBIT:
            self._task = None

    def set_return_router(self, router: Router | None) -> None:
        """How the next return routes round the geofence (``fence_route.FenceRouter.route`` of the fence in force,
        built when the fence is; None: no fence, straight)."""
        self.return_router = router

    def reposition(self, target: Vec3, cruise: float | None, yaw: float) -> None:
        """Fly to ``target`` and hold there (in HOLD); applied at once if HOLD is flying."""
        self._reposition = (target, cruise, yaw)
        if self._task_mode is _HOLD:
            self._task = None  # rebuilt next cycle with the goto

    def goto(self, target: Vec3, cruise: float | None, yaw: float) -> None:
        """Fly to ``target`` [m, NED] at ``cruise`` [m/s] (None: MPC_XY_CRUISE) and hold there (in GOTO); a new
        target while in GOTO replaces the old one from where the vehicle is."""
        self.goto_target = (target, cruise, yaw)
        if self._task_mode is Mode.GOTO:
            self._task = None

    def target_ned(self) -> Vec3 | None:
        """[m, NED] where the flight task is going or holds (PX4's position setpoint triplet's current, which
        POSITION_TARGET_GLOBAL_INT reports): a Hold's centre (its goto target while it flies one), a Goto's or a
        takeoff's target; else the last setpoint's position; None while disarmed."""
        task = self._task
        if isinstance(task, HoldTask):
            return task.point
        if isinstance(task, GotoTask) and task.target is not None:
            return task.target
        if isinstance(task, TakeoffTask):
            return task.target
        return self._last.pos_ned if self._last is not None and task is not None else None

    # ------------------------------------------------------------------ the cycle
    def update(self, ctx: TaskContext, mode: Mode, armed: bool) -> NavOutput:
        """One cycle (or, after the vehicle applied a task's requests, the rest of it)."""
        if not armed:
            self._armed = False
            self._task, self._task_mode, self._last = None, None, None
            return NavOutput(FlightSetpoint(pos_ned=ctx.est.pos_ned, yaw=ctx.yaw), False, None, ())
        task = self._task
        if not self._armed or mode is not self._task_mode or task is None:
            self._armed = True
            task = self._start(ctx, mode)
        out = task.update(ctx)
        if out.setpoint is not None:
            self._last = out.setpoint
        if out.hold_ned is not None:
            self._hold_point = out.hold_ned
        return NavOutput(out.setpoint, out.wants_air, out.next_mode, out.events, out.requests)

    def _start(self, ctx: TaskContext, mode: Mode) -> FlightTask:
        self._task_mode = mode
        make = TASKS.get(mode)
        task = make(self, ctx) if make is not None else None
        if task is not None:
            task.activate(ctx, self._last)
        else:  # HOLD (and what has nothing to fly: it holds)
            hold = HoldTask(self._hold_point)
            hold.activate(ctx, self._last)
            self._hold_point = None
            if self._reposition is not None and mode is _HOLD:
                target, cruise, yaw = self._reposition
                self._reposition = None
                hold.reposition(ctx, target, cruise or self.cruise, yaw)
            task = hold
        self._task = task
        return task
