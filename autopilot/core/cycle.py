"""The records every control cycle builds on its way from the estimator to the actuators (topics like those of
``core/topics.py``, which this module never imports). Plain classes on ``Record`` rather than NamedTuples, because the compiled
build builds and reads them natively (autopilot/core/record.py); their meaning and fields are those they had as
NamedTuples. Units and frames as everywhere: in the name or the comment.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import ClassVar

from autopilot.core.record import Record

from autopilot.core.types import Event, FailsafeAction, Quat, Vec3

_ZERO3 = (0.0, 0.0, 0.0)


class ImuSample(Record):
    """One IMU sample, as the HIL codec decoded it."""

    _fields: ClassVar[tuple[str, ...]] = ("time_us", "accel_frd", "gyro_frd")

    def __init__(self, time_us: int, accel_frd: Vec3, gyro_frd: Vec3) -> None:
        self.time_us = time_us  # [µs] sample time
        self.accel_frd = accel_frd  # [m/s²] specific force, body FRD
        self.gyro_frd = gyro_frd  # [rad/s] angular rate, body FRD (not bias-corrected)


class MagSample(Record):
    _fields: ClassVar[tuple[str, ...]] = ("time_us", "field_frd_gauss")

    def __init__(self, time_us: int, field_frd_gauss: Vec3) -> None:
        self.time_us = time_us  # [µs]
        self.field_frd_gauss = field_frd_gauss  # [gauss] magnetic field, body FRD


class BaroSample(Record):
    _fields: ClassVar[tuple[str, ...]] = ("time_us", "pressure_pa", "temperature_degc")

    def __init__(self, time_us: int, pressure_pa: float, temperature_degc: float) -> None:
        self.time_us = time_us  # [µs]
        self.pressure_pa = pressure_pa  # [Pa] static pressure
        self.temperature_degc = temperature_degc  # [°C]


class EstimatorHealth(Record):
    """The estimator's verdict per sensor and per state (built every cycle)."""

    _fields: ClassVar[tuple[str, ...]] = ("imu_ok", "mag_ok", "baro_ok", "gps_ok", "attitude_ok", "height_ok",
                                          "position_ok")

    def __init__(self, imu_ok: bool, mag_ok: bool, baro_ok: bool, gps_ok: bool, attitude_ok: bool, height_ok: bool,
                 position_ok: bool) -> None:
        self.imu_ok = imu_ok  # IMU samples fresh
        self.mag_ok = mag_ok  # magnetometer fresh and consistent
        self.baro_ok = baro_ok  # barometer fresh, innovations within the gate
        self.gps_ok = gps_ok  # 3D fix, fresh, accurate enough, innovations within the gate
        self.attitude_ok = attitude_ok  # attitude converged
        self.height_ok = height_ok  # vertical position/velocity valid
        self.position_ok = position_ok  # horizontal position/velocity valid (needs GPS)

    @property
    def all_ok(self) -> bool:
        return (self.imu_ok and self.mag_ok and self.baro_ok and self.gps_ok and self.attitude_ok
                and self.height_ok and self.position_ok)


HEALTH_ALL_OK = EstimatorHealth(True, True, True, True, True, True, True)


class VehicleEstimate(Record):
    """The one state estimate every consumer flies or reports on (the estimator's output; in the in-process paper
    loop it is built from truth with ``HEALTH_ALL_OK``)."""

    _fields: ClassVar[tuple[str, ...]] = ("time_us", "pos_ned", "vel_ned", "q_ned_frd", "omega_frd", "gyro_bias_frd",
                                          "accel_ned", "origin_lat_deg", "origin_lon_deg", "origin_alt_m", "health")

    def __init__(self, time_us: int, pos_ned: Vec3, vel_ned: Vec3, q_ned_frd: Quat, omega_frd: Vec3,
                 gyro_bias_frd: Vec3, accel_ned: Vec3, origin_lat_deg: float, origin_lon_deg: float,
                 origin_alt_m: float, health: EstimatorHealth) -> None:
        self.time_us = time_us  # [µs]
        self.pos_ned = pos_ned  # [m] relative to the local origin (where the estimator started, on the ground), NED
        self.vel_ned = vel_ned  # [m/s] NED
        self.q_ned_frd = q_ned_frd  # attitude [w, x, y, z], FRD → NED
        self.omega_frd = omega_frd  # [rad/s] bias-corrected body rate, FRD
        self.gyro_bias_frd = gyro_bias_frd  # [rad/s] estimated gyro bias
        self.accel_ned = accel_ned  # [m/s²] estimated kinematic acceleration, NED
        self.origin_lat_deg = origin_lat_deg  # [deg] local origin (NaN until the first good GPS fix)
        self.origin_lon_deg = origin_lon_deg  # [deg]
        self.origin_alt_m = origin_alt_m  # [m] AMSL of the origin (NaN until known)
        self.health = health


class FlightSetpoint(Record):
    """What the flight controller flies (PX4 ``trajectory_setpoint`` + ``vehicle_attitude_setpoint``), local NED.

    A NaN position component leaves that axis to velocity control: ``vel_ned`` is then the target, otherwise
    the feed-forward. ``tilt`` replaces the horizontal loops by a roll/pitch reference, ``thrust`` the altitude
    loop by a collective thrust (manual and offboard attitude modes)."""

    _fields: ClassVar[tuple[str, ...]] = ("pos_ned", "yaw", "vel_ned", "accel_ned", "yaw_rate", "attitude_only",
                                          "tilt", "thrust")

    def __init__(self, pos_ned: Vec3, yaw: float = 0.0, vel_ned: Vec3 = _ZERO3, accel_ned: Vec3 = _ZERO3,
                 yaw_rate: float = 0.0, attitude_only: bool = False, tilt: tuple[float, float] | None = None,
                 thrust: float = math.nan) -> None:
        self.pos_ned = pos_ned  # [m] position reference; pos_ned[2] = −h_r; NaN per axis = not position-controlled
        self.yaw = yaw  # [rad] heading reference ψ_r
        self.vel_ned = vel_ned  # [m/s] velocity feed-forward, or the target of an axis without position
        self.accel_ned = accel_ned  # [m/s²] acceleration feed-forward
        self.yaw_rate = yaw_rate  # [rad/s] heading-rate feed-forward (ψ̇_r)
        self.attitude_only = attitude_only  # horizontal loops off: η_r = (φ*, 0, ψ_r) (the paper's attitude-only case)
        self.tilt = tilt  # [rad] (φ_r, θ_r) absolute, instead of the horizontal loops
        self.thrust = thrust  # [N] collective thrust instead of the altitude loop (NaN = altitude / climb-rate loop)


class AllocationResult(Record):
    """Actuator commands and the wrench they actually produce (body FRD); PX4's control_allocator_status."""

    _fields: ClassVar[tuple[str, ...]] = ("rotor_speed_cmd", "tilt_cmd", "thrust", "moment_frd", "side_force",
                                          "saturated", "yaw_scale", "rp_scale", "thrust_clamped")

    def __init__(self, rotor_speed_cmd: Vec3, tilt_cmd: float, thrust: float, moment_frd: Vec3, side_force: float,
                 saturated: bool, yaw_scale: float, rp_scale: float, thrust_clamped: bool) -> None:
        self.rotor_speed_cmd = rotor_speed_cmd  # [rad/s] ω1 (tail), ω2 (front-left), ω3 (front-right), in [ω_min, ω_max]
        self.tilt_cmd = tilt_cmd  # [rad] tail servo angle α about body x, within ±tilt_max
        self.thrust = thrust  # [N] achieved T (body −z force)
        self.moment_frd = moment_frd  # [N m] achieved (M_x, M_y, M_z)
        self.side_force = side_force  # [N] achieved Y (body +y force of the tilted tail rotor)
        self.saturated = saturated  # the demand was modified (limited, shed or non-finite)
        self.yaw_scale = yaw_scale  # λ applied to M_z (1.0 when none; 0.0 when yaw was dropped in step 3)
        self.rp_scale = rp_scale  # k applied to (M_x, M_y) (1.0 when none)
        self.thrust_clamped = thrust_clamped  # T was clamped to [T_min0, T_max0]


class FlightOutput(Record):
    """One flight-controller step: the commands, the demands behind them and the attitude they flew on."""

    _fields: ClassVar[tuple[str, ...]] = ("rotor_speed_cmd", "tilt_cmd", "thrust_demand", "moment_demand_frd",
                                          "allocation", "eta_ref", "eta", "d_hat")

    def __init__(self, rotor_speed_cmd: Vec3, tilt_cmd: float, thrust_demand: float, moment_demand_frd: Vec3,
                 allocation: AllocationResult, eta_ref: Vec3, eta: Vec3, d_hat: Vec3) -> None:
        self.rotor_speed_cmd = rotor_speed_cmd  # [rad/s] ω1 (tail), ω2 (front-left), ω3 (front-right)
        self.tilt_cmd = tilt_cmd  # [rad] tail servo α
        self.thrust_demand = thrust_demand  # [N] T from the altitude loop
        self.moment_demand_frd = moment_demand_frd  # [N m] M from the attitude law
        self.allocation = allocation  # achieved wrench and saturation
        self.eta_ref = eta_ref  # [rad] (φ_r, θ_r, ψ_r)
        self.eta = eta  # [rad] (φ, θ, ψ) flown on
        self.d_hat = d_hat  # [rad/s²] NDO estimate (zeros for controllers without one)


class ActuatorCommand(Record):
    """What goes to the simulator (or the ESCs and the servo): HIL_ACTUATOR_CONTROLS for one cycle."""

    _fields: ClassVar[tuple[str, ...]] = ("time_us", "rotor_speed_cmd", "tilt_cmd", "armed")

    def __init__(self, time_us: int, rotor_speed_cmd: Vec3, tilt_cmd: float, armed: bool) -> None:
        self.time_us = time_us  # [µs] the cycle (the HIL_SENSOR time it answers)
        self.rotor_speed_cmd = rotor_speed_cmd  # [rad/s] ω1 (tail), ω2, ω3
        self.tilt_cmd = tilt_cmd  # [rad] tail servo
        self.armed = armed


class VehicleInputs(Record):
    """Everything one control cycle reads; the I/O shell builds it."""

    _fields: ClassVar[tuple[str, ...]] = ("imu", "mag", "baro", "dt_s", "gcs_age_s")

    def __init__(self, imu: ImuSample, mag: MagSample | None = None, baro: BaroSample | None = None,
                 dt_s: float = 0.004, gcs_age_s: float | None = None) -> None:
        self.imu = imu
        self.mag = mag
        self.baro = baro
        self.dt_s = dt_s  # [s] since the previous cycle
        self.gcs_age_s = gcs_age_s  # [s] wall time since the last ground-station heartbeat (None: never)


class StepResult(Record):
    """What one control cycle gives the I/O shell."""

    _fields: ClassVar[tuple[str, ...]] = ("actuators", "events", "heartbeat_due")

    def __init__(self, actuators: ActuatorCommand, events: tuple[Event, ...], heartbeat_due: bool) -> None:
        self.actuators = actuators
        self.events = events  # for people, in order
        self.heartbeat_due = heartbeat_due  # arming or mode changed: send a HEARTBEAT now, not at the next 1 Hz tick


class FailsafeInputs(Record):
    """What the failsafe policy judges, every failsafe cycle (commander/failsafe_policy.py): the vehicle's state and
    measurements, and flags of one polarity — each False (or "") when all is well, as PX4's FailsafeFlags."""

    _fields: ClassVar[tuple[str, ...]] = ("t_s", "armed", "airborne", "position_invalid", "estimator_invalid",
                                          "gcs_age_s", "battery_remaining", "tilt_rad", "rate_rad_s",
                                          "geofence_breach", "manual_control_lost", "geofence_cont_breach")

    def __init__(self, t_s: float, armed: bool, airborne: bool, position_invalid: bool, estimator_invalid: bool,
                 gcs_age_s: float | None, battery_remaining: float | None, tilt_rad: float, rate_rad_s: float,
                 geofence_breach: str = "", manual_control_lost: bool = False,
                 geofence_cont_breach: str = "") -> None:
        self.t_s = t_s  # [s] vehicle time
        self.armed = armed
        self.airborne = airborne
        self.position_invalid = position_invalid  # no valid horizontal position (GPS)
        self.estimator_invalid = estimator_invalid  # no valid attitude or height
        # [s] wall time since the last GCS heartbeat; None = never connected (no failsafe)
        self.gcs_age_s = gcs_age_s
        self.battery_remaining = battery_remaining  # [-] 0..1; None = unknown
        self.tilt_rad = tilt_rad  # [rad] max(|roll|, |pitch|)
        self.rate_rad_s = rate_rad_s  # [rad/s] |ω| of the body
        # a geofence breach (the estimate, or with GF_SOURCE the GNSS fix, outside): its reason ("" = none)
        self.geofence_breach = geofence_breach
        self.manual_control_lost = manual_control_lost  # a pilot lost (failsafe_policy.manual_control_lost)
        # within GF_CONT_H_MARGIN of the geofence (the contingency geofence, navigation/geofence.py): its reason
        self.geofence_cont_breach = geofence_cont_breach


class FailsafeDecision(Record):
    _fields: ClassVar[tuple[str, ...]] = ("action", "reasons", "events")

    def __init__(self, action: FailsafeAction, reasons: tuple[str, ...] = (),
                 events: tuple[str, ...] = ()) -> None:
        self.action = action
        self.reasons = reasons  # the conditions behind the action, most severe first
        self.events = events  # new conditions (and clearings) since the last update
