"""The flight-task contract (PX4's FlightTask) and what every task reads and returns, with the helpers tasks share
(heading slew, auto-mode limits).

A flight task flies one mode. The navigator makes it from the mode table (``navigator.TASKS``) when the mode is
entered or the vehicle arms, then:

* ``activate(ctx, last)`` once, with the cycle's context and the last setpoint flown (None after arming): the
  task takes its start from the vehicle's state;
* ``update(ctx) -> TaskOutput`` every cycle: the setpoint, whether it wants to be in the air, and what it asks
  of the vehicle — the next mode (a takeoff complete → HOLD), where that mode should hold (``hold_ned``), and
  requests the vehicle applies before the task goes on (``requests``: set home, …; the task returns them with no
  setpoint, and is updated again in the same cycle once they are applied);
* ``apply(command) -> bool`` between cycles: a command for the running task (PX4's applyCommandParameters, e.g.
  CONDITION_YAW's new heading for HOLD); False when the task has no use for it.

Everything a task reads comes in the context: the estimate, home, parameters, and the inputs of people and
programs (sticks, offboard setpoints, the follow-me target). Tasks read no clock and call nothing above them.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import ClassVar, NamedTuple, Protocol

from autopilot.core.cycle import FlightSetpoint, VehicleEstimate
from autopilot.core.record import Record
from autopilot.core.rotation import wrap_pi, yaw_from_quat
from autopilot.core.topics import FollowTarget, ManualInput, MissionItem, Mode, OffboardSetpoint, TrajectoryPoint
from autopilot.core.types import Vec3
from autopilot.navigation.params import NavParams
from autopilot.navigation.trajectory import Limits

NAN = math.nan


class TaskContext(Record):
    """One control cycle's view of the vehicle for a task (local NED; heights are above home). A compiled Record
    (core/record.py), as it is built every cycle."""

    _fields: ClassVar[tuple[str, ...]] = ("now_us", "dt_s", "est", "landed", "home_ned", "nav", "manual", "offboard",
                                          "follow")

    def __init__(self, now_us: int, dt_s: float, est: VehicleEstimate, landed: bool, home_ned: Vec3, nav: NavParams,
                 manual: ManualInput | None = None, offboard: OffboardSetpoint | None = None,
                 follow: FollowTarget | None = None) -> None:
        self.now_us = now_us  # [µs]
        self.dt_s = dt_s  # [s] since the last cycle
        self.est = est
        self.landed = landed  # the land detector's verdict
        self.home_ned = home_ned  # [m] home in the local frame (its z is −(home height above the local origin))
        self.nav = nav
        self.manual = manual  # fresh sticks (None: none, or stale)
        self.offboard = offboard  # the latest fresh offboard setpoint
        self.follow = follow  # the follow-me target's last report (None: never reported)

    @property
    def yaw(self) -> float:
        """[rad] current heading."""
        return yaw_from_quat(self.est.q_ned_frd)

    @property
    def height(self) -> float:
        """[m] above home."""
        return self.home_ned[2] - self.est.pos_ned[2]


class SetHome(NamedTuple):
    """A task's request: make ``item``'s location home (a mission's DO_SET_HOME; param1 = 1: where the vehicle
    is)."""

    item: MissionItem


class ArmDisarm(NamedTuple):
    """A task's request: a mission's COMPONENT_ARM_DISARM item (param1 1 arm, 0 disarm; param2 21196 force), handed
    to the commander as the command would be (a disarm in the air is refused unless forced)."""

    item: MissionItem


TaskRequest = SetHome | ArmDisarm


class SetYaw(NamedTuple):
    """A command for the running task: turn to ``yaw`` [rad] and hold it (CONDITION_YAW while holding)."""

    yaw: float


class SetCruise(NamedTuple):
    """A command for the running task: the horizontal cruise speed from now on (DO_CHANGE_SPEED; None:
    MPC_XY_CRUISE)."""

    speed: float | None  # [m/s]


TaskCommand = SetYaw | SetCruise


class TaskOutput(Record):
    """A flight task's answer for one cycle (a compiled Record)."""

    _fields: ClassVar[tuple[str, ...]] = ("setpoint", "wants_air", "done", "events", "next_mode", "hold_ned",
                                          "requests")

    def __init__(self, setpoint: FlightSetpoint | None, wants_air: bool, done: bool = False,
                 events: tuple[str, ...] = (), next_mode: tuple[Mode, str] | None = None,
                 hold_ned: Vec3 | None = None, requests: tuple[TaskRequest, ...] = ()) -> None:
        self.setpoint = setpoint  # None only together with requests: the task goes on once they are applied
        self.wants_air = wants_air  # on the ground: lift off now (False: stay at idle on the ground)
        self.done = done  # the task finished (takeoff reached, landed, mission complete, …)
        self.events = events  # for people
        self.next_mode = next_mode  # (mode, why) the task asks the commander for
        self.hold_ned = hold_ned  # [m] where that next mode should hold (a takeoff's target), None: where it stops
        self.requests = requests  # for the vehicle to apply before the task goes on


class FlightTask(Protocol):
    """What the navigator needs of every flight task (the module docstring)."""

    def activate(self, ctx: TaskContext, last: FlightSetpoint | None) -> None: ...

    def update(self, ctx: TaskContext) -> TaskOutput: ...

    def apply(self, command: TaskCommand) -> bool: ...


def auto_limits(nav: NavParams, cruise: float | None = None) -> Limits:
    """The trajectory limits of the auto modes (cruise speed overridable: DO_CHANGE_SPEED, a goto's speed)."""
    return Limits(v_xy=nav.cruise if cruise is None or not cruise > 0.0 else cruise, v_up=nav.v_up,
                  v_down=nav.v_down, a_xy=nav.acc_xy, a_z=min(nav.acc_up, nav.acc_down), j=nav.jerk)


def point_setpoint(p: TrajectoryPoint, yaw: float, yaw_rate: float = 0.0) -> FlightSetpoint:
    return FlightSetpoint(pos_ned=p.pos_ned, yaw=yaw, vel_ned=p.vel_ned, accel_ned=p.accel_ned, yaw_rate=yaw_rate)


def hold_setpoint(pos_ned: Vec3, yaw: float) -> FlightSetpoint:
    return FlightSetpoint(pos_ned=pos_ned, yaw=yaw)


class YawSlew:
    """The heading setpoint moving toward a target at most ``rate_max`` [rad/s] (MPC_YAWRAUTO_MAX), with the rate
    as feed-forward; ``update`` returns (ψ_sp, ψ̇_sp)."""

    def __init__(self, yaw: float, rate_max: float) -> None:
        self.yaw = yaw
        self.rate_max = rate_max

    def update(self, target: float, dt_s: float) -> tuple[float, float]:
        if not math.isfinite(target):
            return self.yaw, 0.0
        err = wrap_pi(target - self.yaw)
        step = self.rate_max * dt_s
        if abs(err) <= step:
            rate = err / dt_s if dt_s > 0.0 else 0.0
            self.yaw = wrap_pi(target)
            return self.yaw, 0.0 if abs(err) < 1e-9 else rate
        d = step if err > 0.0 else -step
        self.yaw = wrap_pi(self.yaw + d)
        return self.yaw, d / dt_s


def heading_to(from_ned: Vec3, to_ned: Vec3, min_dist_m: float = 2.0) -> float:
    """Heading [rad] from one point to another, NaN when they are closer than min_dist_m horizontally."""
    dn, de = to_ned[0] - from_ned[0], to_ned[1] - from_ned[1]
    if math.hypot(dn, de) < min_dist_m:
        return NAN
    return math.atan2(de, dn)
