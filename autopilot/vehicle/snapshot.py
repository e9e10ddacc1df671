"""What telemetry and logging read about the vehicle: one immutable ``VehicleSnapshot`` per read, built by
``Vehicle.snapshot()`` (the vehicle's only output besides the control cycle's)."""
from __future__ import annotations

from typing import NamedTuple

from autopilot.commander.radio import RcFrame
from autopilot.core.cycle import (BaroSample, FlightOutput, FlightSetpoint, ImuSample, MagSample,
                                  VehicleEstimate)
from autopilot.core.topics import ActuatorLimits, BatteryState, GpsSample, ManualInput, MissionStatus, Mode
from autopilot.core.types import ZERO3, FailsafeAction, Vec3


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
    rc: "RcFrame | None" = None  # the RC receiver's last frame (commander/radio.py)
    target_ned: Vec3 | None = None  # [m] the navigator's target (a Hold's centre; POSITION_TARGET_GLOBAL_INT)
