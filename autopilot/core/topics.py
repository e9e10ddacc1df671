"""Topics: every record that crosses a module boundary inside the autopilot, declared once (PX4's ``msg/*.msg``).

Records are immutable NamedTuples (cheap to build on the 250 Hz path). Every field carries its unit and frame in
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
class ImuSample(NamedTuple):
    time_us: int  # [µs] sample time
    accel_frd: Vec3  # [m/s²] specific force, body FRD
    gyro_frd: Vec3  # [rad/s] angular rate, body FRD (not bias-corrected)


class MagSample(NamedTuple):
    time_us: int  # [µs]
    field_frd_gauss: Vec3  # [gauss] magnetic field, body FRD


class BaroSample(NamedTuple):
    time_us: int  # [µs]
    pressure_pa: float  # [Pa] static pressure
    temperature_degc: float  # [°C]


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


# ---------------------------------------------------------------------------------------------------- estimation
class EstimatorHealth(NamedTuple):
    imu_ok: bool  # IMU samples fresh
    mag_ok: bool  # magnetometer fresh and consistent
    baro_ok: bool  # barometer fresh, innovations within the gate
    gps_ok: bool  # 3D fix, fresh, accurate enough, innovations within the gate
    attitude_ok: bool  # attitude converged
    height_ok: bool  # vertical position/velocity valid
    position_ok: bool  # horizontal position/velocity valid (needs GPS)

    @property
    def all_ok(self) -> bool:
        return (self.imu_ok and self.mag_ok and self.baro_ok and self.gps_ok and self.attitude_ok
                and self.height_ok and self.position_ok)


HEALTH_ALL_OK = EstimatorHealth(True, True, True, True, True, True, True)


class VehicleEstimate(NamedTuple):
    """The one state estimate every consumer flies or reports on (the estimator's output; in the in-process paper
    loop it is built from truth with ``HEALTH_ALL_OK``)."""

    time_us: int  # [µs]
    pos_ned: Vec3  # [m] relative to the local origin (where the estimator started, on the ground), NED
    vel_ned: Vec3  # [m/s] NED
    q_ned_frd: Quat  # attitude [w, x, y, z], FRD → NED
    omega_frd: Vec3  # [rad/s] bias-corrected body rate, FRD
    gyro_bias_frd: Vec3  # [rad/s] estimated gyro bias
    accel_ned: Vec3  # [m/s²] estimated kinematic acceleration, NED
    origin_lat_deg: float  # [deg] local origin (NaN until the first good GPS fix)
    origin_lon_deg: float  # [deg]
    origin_alt_m: float  # [m] AMSL of the origin (NaN until known)
    health: EstimatorHealth


# ---------------------------------------------------------------------------------------------------- commander
class Mode(str, Enum):
    """Flight modes (PX4 nav states; their MAVLink encoding is in ``mavlink.identity``)."""

    IDLE = "idle"  # disarmed (or armed on the ground, waiting for a takeoff)
    TAKEOFF = "takeoff"
    HOLD = "hold"  # hold position and altitude (PX4 AUTO.LOITER)
    POSCTL = "posctl"  # position control from setpoints (manual in PX4; here the same as hold without sticks)
    OFFBOARD = "offboard"
    LAND = "land"
    RTL = "rtl"


class FlightSetpoint(NamedTuple):
    """What the flight controller flies (PX4 ``trajectory_setpoint``), local NED."""

    pos_ned: Vec3  # [m] position reference; pos_ned[2] = −h_r
    yaw: float = 0.0  # [rad] heading reference ψ_r
    vel_ned: Vec3 = ZERO3  # [m/s] velocity feed-forward (horizontal components used)
    accel_ned: Vec3 = ZERO3  # [m/s²] acceleration feed-forward (reserved: not yet flown)
    yaw_rate: float = 0.0  # [rad/s] heading-rate feed-forward (reserved: not yet flown)
    attitude_only: bool = False  # horizontal loops off: η_r = (φ*, 0, ψ_r)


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


class FailsafeInputs(NamedTuple):
    t_s: float  # [s] vehicle time
    armed: bool
    airborne: bool
    position_ok: bool  # horizontal position valid (GPS)
    estimator_ok: bool  # attitude and height valid
    gcs_age_s: float | None  # [s] wall time since the last GCS heartbeat; None = never connected (no failsafe)
    battery_remaining: float | None  # [-] 0..1; None = unknown
    tilt_rad: float  # [rad] max(|roll|, |pitch|)
    rate_rad_s: float  # [rad/s] |ω| of the body
    dist_home_m: float  # [m] horizontal distance from home
    height_m: float  # [m] above home


class FailsafeDecision(NamedTuple):
    action: FailsafeAction
    reasons: tuple[str, ...] = ()  # the conditions behind the action, most severe first
    events: tuple[str, ...] = ()  # new conditions (and clearings) since the last update


# ---------------------------------------------------------------------------------------------------- control
class AllocationResult(NamedTuple):
    """Actuator commands and the wrench they actually produce (body FRD); PX4's control_allocator_status."""

    rotor_speed_cmd: Vec3  # [rad/s] ω1 (tail), ω2 (front-left), ω3 (front-right), within [ω_min, ω_max]
    tilt_cmd: float  # [rad] tail servo angle α about body x, within ±tilt_max
    thrust: float  # [N] achieved T (body −z force)
    moment_frd: Vec3  # [N m] achieved (M_x, M_y, M_z)
    side_force: float  # [N] achieved Y (body +y force of the tilted tail rotor)
    saturated: bool  # the demand was modified (limited, shed or non-finite)
    yaw_scale: float  # λ applied to M_z (1.0 when none; 0.0 when yaw was dropped in step 3)
    rp_scale: float  # k applied to (M_x, M_y) (1.0 when none)
    thrust_clamped: bool  # T was clamped to [T_min0, T_max0]


class FlightOutput(NamedTuple):
    rotor_speed_cmd: Vec3  # [rad/s] ω1 (tail), ω2 (front-left), ω3 (front-right)
    tilt_cmd: float  # [rad] tail servo α
    thrust_demand: float  # [N] T from the altitude loop
    moment_demand_frd: Vec3  # [N m] M from the attitude law
    allocation: AllocationResult  # achieved wrench and saturation
    eta_ref: Vec3  # [rad] (φ_r, θ_r, ψ_r)
    eta: Vec3  # [rad] (φ, θ, ψ) flown on
    d_hat: Vec3  # [rad/s²] NDO estimate (zeros for controllers without one)


class ActuatorCommand(NamedTuple):
    """What goes to the simulator (or the ESCs and the servo): HIL_ACTUATOR_CONTROLS for one cycle."""

    time_us: int  # [µs] the cycle (the HIL_SENSOR time it answers)
    rotor_speed_cmd: Vec3  # [rad/s] ω1 (tail), ω2, ω3
    tilt_cmd: float  # [rad] tail servo
    armed: bool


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


class VehicleInputs(NamedTuple):
    """Everything one control cycle reads; the I/O shell builds it."""

    imu: ImuSample
    mag: MagSample | None = None
    baro: BaroSample | None = None
    dt_s: float = 0.004  # [s] since the previous cycle
    gcs_age_s: float | None = None  # [s] wall time since the last ground-station heartbeat (None: never)


class StepResult(NamedTuple):
    actuators: ActuatorCommand
    events: tuple[Event, ...]  # for people, in order
    heartbeat_due: bool  # arming or mode changed: send a HEARTBEAT now, not at the next 1 Hz tick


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
