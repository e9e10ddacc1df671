"""Topics: the records that cross a module boundary inside the autopilot, declared once (PX4's ``msg/*.msg``).

Three modules hold them, and they never import each other: this one (immutable NamedTuples: GPS and battery
readings, modes, plans, mission progress, pilot and offboard input, command results), ``core/cycle.py`` (the
records built every control cycle, from the IMU sample to the actuator command: plain classes on
``core/record.py``'s ``Record``, which the compiled build builds natively) and ``core/types.py`` (the vocabulary
both use: vector aliases, MAV_SEVERITY, MAV_RESULT, the failsafe action scale, ``Event``). The snapshot that
telemetry and logging read is the vehicle's (``autopilot/vehicle/snapshot.py``). Every field carries its unit and
frame in its name or its comment; times are integer microseconds of the autopilot clock, which in lockstep is
HIL_SENSOR ``time_usec``.

Flow per control cycle (docs/architecture.md §3.1): HIL codec → ImuSample / MagSample / BaroSample, GpsSample,
BatteryState → estimator → VehicleEstimate → failsafe monitor (FailsafeInputs → FailsafeDecision) and commander
→ navigator (a FlightSetpoint) → flight controller → FlightOutput → ActuatorCommand → HIL codec.
``Vehicle.step`` takes VehicleInputs and returns a StepResult.
"""
from __future__ import annotations

from enum import Enum
from typing import NamedTuple

from autopilot.core.types import NAN, Event, Quat, Vec3


# ---------------------------------------------------------------------------------------------------- sensors
class GpsSample(NamedTuple):
    time_us: int  # [µs] autopilot time of arrival (the measurement is older by the receiver latency)
    lat_deg: float  # [deg] WGS84
    lon_deg: float  # [deg]
    alt_m: float  # [m] AMSL
    vel_ned: Vec3  # [m/s] NED
    eph_m: float  # [m] horizontal accuracy
    epv_m: float  # [m] vertical accuracy
    fix_type: int  # 0-1 none, 2 2D, 3 3D
    satellites: int


class BatteryState(NamedTuple):
    """The power monitor's reading (voltage, current) with the state of charge it reports."""

    voltage_v: float  # [V] pack voltage
    current_a: float  # [A] discharge current
    remaining: float  # [-] state of charge 0..1
    time_us: int  # [µs] when measured


# ---------------------------------------------------------------------------------------------------- commander
class Mode(str, Enum):
    """Flight modes: PX4's multicopter nav states (their MAVLink encoding is in ``mavlink.identity``)."""

    STABILIZED = "stabilized"  # sticks → attitude, throttle → thrust
    ALTCTL = "altctl"  # sticks → attitude, throttle → climb rate, altitude held
    POSCTL = "posctl"  # sticks → horizontal velocity and climb rate, position held with centred sticks
    TAKEOFF = "takeoff"  # AUTO.TAKEOFF
    HOLD = "hold"  # AUTO.LOITER: hold position and altitude
    MISSION = "mission"  # AUTO.MISSION
    RTL = "rtl"  # AUTO.RTL
    LAND = "land"  # AUTO.LAND
    FOLLOW = "follow"  # AUTO.FOLLOW_TARGET
    ORBIT = "orbit"  # POSCTL sub-mode ORBIT (MAV_CMD_DO_ORBIT)
    GOTO = "goto"  # AUTO sub-mode GOTO: fly to a point and hold there (DO_REPOSITION with the change-mode flag)
    OFFBOARD = "offboard"
    TERMINATION = "termination"  # flight terminated: motors off, final until a reboot


class TrajectoryPoint(NamedTuple):
    """One sample of a smooth reference trajectory (navigation/trajectory.py), local NED."""

    pos_ned: Vec3  # [m]
    vel_ned: Vec3  # [m/s]
    accel_ned: Vec3  # [m/s²]
    done: bool = False  # the trajectory reached its end (and, for a stop, is at rest)


class MissionItem(NamedTuple):
    """One plan item exactly as MISSION_ITEM_INT carries it (a download returns it bit for bit)."""

    seq: int
    frame: int  # MAV_FRAME
    command: int  # MAV_CMD
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int  # latitude [degE7] in global frames, else param5 as an int
    y: int  # longitude [degE7] in global frames, else param6 as an int
    z: float  # altitude [m] (frame decides AMSL or relative to home), else param7
    mission_type: int  # MAV_MISSION_TYPE: 0 mission, 1 fence, 2 rally


class Plan(NamedTuple):
    """A complete plan of one type, as uploaded (never partly replaced)."""

    mission_type: int  # 0 mission, 1 fence, 2 rally
    items: tuple[MissionItem, ...] = ()
    opaque_id: int = 0  # CRC32 of the items (PX4's plan id; 0 for an empty plan)


class MissionStatus(NamedTuple):
    """Mission progress, for MISSION_CURRENT / MISSION_ITEM_REACHED and the log."""

    current_seq: int  # the item being flown (or next to fly)
    total: int  # items in the plan (0 = none)
    state: int  # MISSION_STATE: 1 no mission, 2 not started, 3 active, 4 paused, 5 complete
    reached_seq: int  # the last item reached (−1 = none yet)
    reached_count: int  # increments at every item reached (so a repeat of the same seq is seen)


class ManualInput(NamedTuple):
    """Pilot sticks (MANUAL_CONTROL or RC), normalised."""

    time_us: int  # [µs] vehicle time of arrival
    pitch: float  # [-1, 1] forward (+) / back stick (MANUAL_CONTROL x)
    roll: float  # [-1, 1] right (+) / left (y)
    throttle: float  # [0, 1] (z / 1000 from MANUAL_CONTROL's 0..1000; 0.5 = centre)
    yaw: float  # [-1, 1] clockwise (+) (r)
    buttons: int
    source: tuple[int, int]  # (sysid, compid) of the sender


class FollowTarget(NamedTuple):
    """The follow-me target's last report (FOLLOW_TARGET), resolved to local NED by the vehicle."""

    pos_ned: Vec3  # [m]
    vel_ned: Vec3  # [m/s]
    time_us: int  # [µs] vehicle time of arrival


class OffboardSetpoint(NamedTuple):
    """One offboard setpoint, decoded and already resolved to local NED by the vehicle (PX4 semantics: NaN = not
    controlled). Either a trajectory (position / velocity / acceleration, any combination that PX4 accepts) or an
    attitude (quaternion or body rates, with a collective thrust)."""

    time_us: int  # [µs] vehicle time of arrival (the stream's proof of life)
    pos_ned: Vec3 = (NAN, NAN, NAN)  # [m]
    vel_ned: Vec3 = (NAN, NAN, NAN)  # [m/s]
    accel_ned: Vec3 = (NAN, NAN, NAN)  # [m/s²]
    yaw: float = NAN  # [rad]
    yaw_rate: float = NAN  # [rad/s]
    q_ned_frd: Quat | None = None  # attitude setpoint (None = not an attitude setpoint)
    body_rates_frd: Vec3 | None = None  # [rad/s] body-rate setpoint (None = not a rate setpoint)
    thrust: float = NAN  # [0, 1] collective thrust of an attitude or rate setpoint


# ---------------------------------------------------------------------------------------------------- control
class ActuatorLimits(NamedTuple):
    """The ranges that normalise actuator telemetry (SERVO_OUTPUT_RAW, ATTITUDE_TARGET thrust, logs)."""

    omega_max: float  # [rad/s] rotor speed at full command
    tilt_max: float  # [rad] tail servo travel each way
    thrust_max_n: float  # [N] collective thrust at full command with zero moment


# ---------------------------------------------------------------------------------------------------- vehicle


class CommandResult(NamedTuple):
    """The outcome of one request to the vehicle (arm, takeoff, mode, home, …): a MAV_RESULT and why."""

    result: int  # MAV_RESULT (0 accepted, 1 temporarily rejected, 2 denied, 3 unsupported, 4 failed)
    reason: str = ""  # for a refusal: what the person can do about it
    events: tuple[Event, ...] = ()
    heartbeat_due: bool = False
