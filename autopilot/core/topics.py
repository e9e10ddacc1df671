"""Topics: every record that crosses a module boundary inside the autopilot, declared once (PX4's ``msg/*.msg``).

Records are immutable NamedTuples, except the few built every control cycle, which are plain classes with the
same value semantics (``core/cycle.py``, ``core/record.py``: compiled, they cost a tenth of a NamedTuple). Every field carries its unit and frame in
its name or its comment; times are integer microseconds of the autopilot clock, which in lockstep is HIL_SENSOR
``time_usec``. No module imports another module's internals to get a type: it imports it from here.

Flow per control cycle (docs/architecture.md):
``mavlink.hil`` → ImuSample / MagSample / BaroSample / GpsSample / BatterySample → ``estimation`` → VehicleEstimate →
``commander`` (FailsafeInputs → FailsafeDecision) → CommanderOutput (with a FlightSetpoint) → ``control`` →
FlightOutput → ActuatorCommand → ``mavlink.hil``. ``Vehicle.step`` takes VehicleInputs and returns a StepResult;
``Vehicle.snapshot`` gives a VehicleSnapshot, which is all that telemetry and logging read.
"""
from __future__ import annotations

import math
from enum import Enum, IntEnum
from typing import NamedTuple

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)
NAN = math.nan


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


class CommanderOutput(NamedTuple):
    armed: bool
    mode: Mode
    landed: bool  # the land detector's verdict
    setpoint: FlightSetpoint
    on_ground: bool  # the controller should hold its integrators / observer at zero
    idle: bool  # armed on the ground: spin at idle, no control


class FailsafeAction(IntEnum):
    """Failsafe actions, least to most severe (the most severe active one wins)."""

    NONE = 0
    WARN = 1
    HOLD = 2
    RTL = 3
    LAND = 4
    TERMINATE = 5


# ---------------------------------------------------------------------------------------------------- control
class ActuatorLimits(NamedTuple):
    """The ranges that normalise actuator telemetry (SERVO_OUTPUT_RAW, ATTITUDE_TARGET thrust, logs)."""

    omega_max: float  # [rad/s] rotor speed at full command
    tilt_max: float  # [rad] tail servo travel each way
    thrust_max_n: float  # [N] collective thrust at full command with zero moment


# ---------------------------------------------------------------------------------------------------- vehicle
class Severity(IntEnum):
    """MAV_SEVERITY (common.xml)."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


class Result(IntEnum):
    """MAV_RESULT (common.xml), the codes MAVSDK can take (0-6). Rule: a refusal that may succeed later (checks,
    state) is TEMPORARILY_REJECTED; bad parameters are DENIED; an unknown request is UNSUPPORTED."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5
    CANCELLED = 6


class Event(NamedTuple):
    """Something a person should be told (STATUSTEXT, flight-log event)."""

    time_us: int  # [µs] vehicle time
    severity: int  # MAV_SEVERITY: 0 emergency … 2 critical, 4 warning, 5 notice, 6 info
    text: str


class CommandResult(NamedTuple):
    """The outcome of one request to the vehicle (arm, takeoff, mode, home, …): a MAV_RESULT and why."""

    result: int  # MAV_RESULT (0 accepted, 1 temporarily rejected, 2 denied, 3 unsupported, 4 failed)
    reason: str = ""  # for a refusal: what the person can do about it
    events: tuple[Event, ...] = ()
    heartbeat_due: bool = False


class VehicleSnapshot(NamedTuple):
    """Everything telemetry and logging read about the vehicle at one instant (immutable)."""

    time_us: int  # [µs] of the last control cycle (−1 before the first)
    estimate: VehicleEstimate | None
    armed: bool
    mode: Mode
    landed: bool
    crashed: bool  # flight terminated: a reboot is required
    home: tuple[float, float, float] | None  # (lat [deg], lon [deg], alt AMSL [m])
    battery: BatteryState | None
    gps: GpsSample | None  # last GPS sample received
    setpoint: FlightSetpoint | None
    flight: FlightOutput | None  # last flight-controller output (None on the ground or disarmed)
    controller: str  # registered name of the attitude law flying
    controller_faults: int  # steps the flight controller refused for non-finite input
    prearm_failures: tuple[str, ...]
    failsafe: FailsafeAction  # the action in force
    mission: MissionStatus | None = None
    manual: ManualInput | None = None  # the last sticks received
    home_ned: Vec3 = ZERO3  # [m] home in the local frame
    fence_enabled: bool = False
    fence_breach: str = ""  # the geofence reason in force ("" = none)
    maybe_landed: bool = False  # low and slow: a landing is being confirmed
    wants_air: bool = False  # the flight task wants to be (or get) in the air
    imu: ImuSample | None = None  # the last raw samples (HIGHRES_IMU, SCALED_PRESSURE, logs)
    mag: MagSample | None = None
    baro: BaroSample | None = None
    vibration: Vec3 = ZERO3  # [m/s²] accelerometer vibration per body axis (estimation/vibration.py)
    clipping: tuple[int, int, int] = (0, 0, 0)  # accelerometer samples at the range limit, per axis
    wind_ned: Vec3 | None = None  # [m/s] wind estimate (from the velocity loop's integral; None when unknown)
    limits: "ActuatorLimits | None" = None  # the airframe's actuator ranges (for normalised telemetry)
    battery_est: object = None  # the onboard battery estimate (estimation.battery.BatteryEstimate) or None
    battery_cells: int = 3  # BAT1_N_CELLS


# The per-cycle records (ImuSample, MagSample, BaroSample, EstimatorHealth, VehicleEstimate, FlightSetpoint,
# AllocationResult, FlightOutput, ActuatorCommand, VehicleInputs, StepResult, FailsafeInputs,
# FailsafeDecision) are declared in core/cycle.py as compiled plain classes; they are topics like the others
# and are imported from here.
from autopilot.core.cycle import BaroSample, ImuSample, MagSample  # noqa: E402, F401 (re-exported)
from autopilot.core.cycle import HEALTH_ALL_OK, EstimatorHealth, FlightSetpoint, VehicleEstimate  # noqa: E402, F401
from autopilot.core.cycle import ActuatorCommand, AllocationResult, FlightOutput  # noqa: E402, F401 (re-export)
from autopilot.core.cycle import StepResult, VehicleInputs  # noqa: E402, F401 (re-exported)
from autopilot.core.cycle import FailsafeDecision, FailsafeInputs  # noqa: E402, F401 (re-exported)
