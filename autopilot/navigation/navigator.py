"""The navigator (pure; PX4's navigator and flight-mode manager): runs the flight task of the current mode and keeps
what outlives a task — the mission's progress, the rally points, a pending goto, orbit and follow-me settings.

Every cycle ``update`` gets the mode the commander decided and returns the setpoint, whether the task wants to lift
off, the mode it asks for next (a takeoff that is complete → HOLD at the takeoff point; a mission's return item →
RTL; a mission complete in the air → HOLD) and events for people. Tasks are created when their mode is entered
and when the vehicle is armed (a task never "flies" while disarmed).
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from typing import Any, ClassVar, Final, NamedTuple

from autopilot.core.cycle import FlightSetpoint
from autopilot.core.record import Record
from autopilot.core.topics import MissionStatus, Mode, Plan
from autopilot.core.types import Vec3
from autopilot.navigation.tasks.auto import HoldTask, LandTask, TakeoffTask
from autopilot.navigation.tasks.base import TaskContext, TaskOutput
from autopilot.navigation.tasks.manual import AltctlTask, PosctlTask, StabilizedTask
from autopilot.navigation.tasks.mission import STATE_NONE, MissionTask
from autopilot.navigation.tasks.offboard import OffboardTask
from autopilot.navigation.tasks.orbit import FollowTask, OrbitTask
from autopilot.navigation.tasks.rtl import RtlTask

NAV_RALLY_POINT: Final = 5100
FOLLOW_TIMEOUT_S: Final = 5.0  # [s] a follow-me target silent this long is lost: hold
# the modes the per-cycle path compares with, as module constants: compiled, ``Mode.X`` is a lookup on the
# enum class (~400 instructions), a Final a static (docs/architecture.md §7.1)
_FOLLOW: Final = Mode.FOLLOW
_MISSION: Final = Mode.MISSION
_TAKEOFF: Final = Mode.TAKEOFF


class NavOutput(Record):
    """The navigator's answer for one cycle (a compiled Record, core/record.py)."""

    _fields: ClassVar[tuple[str, ...]] = ("setpoint", "wants_air", "next_mode", "events")

    def __init__(self, setpoint: FlightSetpoint, wants_air: bool, next_mode: tuple[Mode, str] | None,
                 events: tuple[str, ...]) -> None:
        self.setpoint = setpoint
        self.wants_air = wants_air
        self.next_mode = next_mode  # (mode, why) the task asks for
        self.events = events


class OrbitRequest(NamedTuple):
    centre_ned: Vec3  # [m] (its D is the orbit's altitude)
    radius_m: float  # [m] > 0
    speed_mps: float  # [m/s] signed: > 0 clockwise seen from above
    yaw_behaviour: int  # ORBIT_YAW_BEHAVIOUR


class Navigator:
    def __init__(self, trim_roll: float, max_thrust_n: float, v_xy_max: float) -> None:
        """trim_roll [rad]: the airframe's hover roll (manual tilt is about it); max_thrust_n [N]: the zero-moment
        maximum collective thrust (thrust 1.0 of offboard attitude and stabilized); v_xy_max [m/s]: the
        offboard speed limit (MPC_XY_VEL_MAX)."""
        self.trim_roll, self.max_thrust_n, self.v_xy_max = trim_roll, max_thrust_n, v_xy_max
        self.orbit: OrbitRequest | None = None
        # (position NED [m], velocity NED [m/s], vehicle time [µs] of the report) of the follow-me target
        self.follow_target: tuple[Vec3, Vec3, int] | None = None
        self.mission: MissionTask | None = None
        self.mission_plan = Plan(0)
        self.rally: tuple[Vec3, ...] = ()  # rally points, local NED
        self._task: Any = None  # the flight task of the mode (tasks/*.py; FOLLOW's update takes the target)
        self._task_mode: Mode | None = None
        self._armed = False
        self._hold_point: Vec3 | None = None  # where the next HOLD holds (the takeoff target), else it brakes
        self._reposition: tuple[Vec3, float | None, float] | None = None  # (target, cruise, yaw) for HOLD
        self.takeoff_alt: float | None = None  # [m above home] the altitude the next TAKEOFF climbs to
        self.cruise: float | None = None  # [m/s] DO_CHANGE_SPEED for gotos (None: MPC_XY_CRUISE)

    # ------------------------------------------------------------------ plans and requests
    def set_mission(self, plan: Plan, mission: MissionTask | None) -> None:
        self.mission_plan, self.mission = plan, mission
        if self._task_mode is Mode.MISSION:
            self._task = None  # restart with the new plan

    def set_rally(self, points: tuple[Vec3, ...]) -> None:
        self.rally = points

    def mission_status(self, mode: Mode) -> MissionStatus:
        if self.mission is None:
            return MissionStatus(0, 0, STATE_NONE, -1, 0)
        return self.mission.status(active=mode is Mode.MISSION)

    def set_yaw(self, yaw: float) -> None:
        """Turn the hold's heading to ``yaw`` [rad] (CONDITION_YAW)."""
        if isinstance(self._task, HoldTask):
            self._task.yaw = yaw

    def restart(self) -> None:
        """Start the current mode's task again from where the vehicle is (a new target)."""
        self._task = None

    def set_orbit(self, orbit: OrbitRequest) -> None:
        """The orbit the ORBIT mode flies (a new one while orbiting restarts the task)."""
        self.orbit = orbit
        if self._task_mode is Mode.ORBIT:
            self._task = None

    def reposition(self, target: Vec3, cruise: float | None, yaw: float) -> None:
        """Fly to ``target`` and hold there (in HOLD); applied at once if HOLD is flying."""
        self._reposition = (target, cruise, yaw)
        if self._task_mode is Mode.HOLD and isinstance(self._task, HoldTask):
            self._task = None  # rebuilt next cycle with the goto

    # ------------------------------------------------------------------ the cycle
    def update(self, ctx: TaskContext, mode: Mode, armed: bool) -> NavOutput:
        if not armed:
            self._armed = False
            self._task, self._task_mode = None, None
            return NavOutput(FlightSetpoint(pos_ned=ctx.est.pos_ned, yaw=ctx.yaw), False, None, ())
        if not self._armed or mode is not self._task_mode or self._task is None:
            self._armed = True
            self._start(ctx, mode)
        if mode is _FOLLOW:
            out: TaskOutput = self._task.update(ctx, *self._predicted_target(ctx.now_us))
        else:
            out = self._task.update(ctx)
        return NavOutput(out.setpoint, out.wants_air, self._next_mode(ctx, mode, out), out.events)

    def _predicted_target(self, now_us: int) -> tuple[Vec3 | None, Vec3]:
        """The follow-me target where its last report and velocity put it now (it reports at 1 Hz); None once it
        has been silent for FOLLOW_TIMEOUT_S (the vehicle then holds)."""
        t = self.follow_target
        if t is None or now_us - t[2] > FOLLOW_TIMEOUT_S * 1e6:
            return None, (0.0, 0.0, 0.0)
        p, v, t_us = t
        dt = (now_us - t_us) * 1e-6
        return (p[0] + v[0] * dt, p[1] + v[1] * dt, p[2] + v[2] * dt), v

    def _start(self, ctx: TaskContext, mode: Mode) -> None:
        self._task_mode = mode
        if mode is Mode.TAKEOFF:
            alt = self.takeoff_alt if self.takeoff_alt is not None else ctx.nav.takeoff_alt
            self._task = TakeoffTask(ctx, alt)
        elif mode is Mode.MISSION and self.mission is not None and self.mission.items:
            self.mission.resume()
            self._task = self.mission
        elif mode is Mode.RTL:
            self._task = RtlTask(ctx, [(ctx.home_ned, "home")] + [(p, f"rally point {i}")
                                                                 for i, p in enumerate(self.rally)])
        elif mode is Mode.LAND:
            self._task = LandTask(ctx)
        elif mode is Mode.ORBIT and self.orbit is not None:
            o = self.orbit
            self._task = OrbitTask(ctx, o.centre_ned, o.radius_m, o.speed_mps, o.yaw_behaviour)
        elif mode is Mode.FOLLOW:
            self._task = FollowTask(ctx)
        elif mode is Mode.POSCTL:
            self._task = PosctlTask(ctx, self.trim_roll)
        elif mode is Mode.ALTCTL:
            self._task = AltctlTask(ctx, self.trim_roll)
        elif mode is Mode.STABILIZED:
            self._task = StabilizedTask(ctx, self.trim_roll, self.max_thrust_n)
        elif mode is Mode.OFFBOARD:
            self._task = OffboardTask(ctx, self.max_thrust_n, self.v_xy_max)
        else:  # HOLD (and a TERMINATION that is never armed)
            self._task = HoldTask(ctx, self._hold_point)
            self._hold_point = None
            if self._reposition is not None and mode is Mode.HOLD:
                target, cruise, yaw = self._reposition
                self._reposition = None
                self._task.reposition(ctx, target, cruise or self.cruise, yaw)

    def _next_mode(self, ctx: TaskContext, mode: Mode, out: TaskOutput) -> tuple[Mode, str] | None:
        if mode is _TAKEOFF and out.done:
            self._hold_point = self._task.target
            return Mode.HOLD, "takeoff complete"
        if mode is _MISSION and self.mission is not None and self._task is self.mission:
            if self.mission.rtl_requested:
                self.mission.rtl_requested = False
                self.mission.finished = True
                return Mode.RTL, "mission: return to launch"
            if self.mission.finished and not ctx.landed and out.done:
                return Mode.HOLD, "mission complete"
        return None

