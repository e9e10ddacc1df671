"""The commander: arm state, mode, takeoff / hold / land setpoints, land detector, auto-disarm. Pure.

Stepped once per control cycle with the estimate and the time; it reads no clock. Its output says whether the
motors may turn, what the flight controller should fly, and whether the controller should treat the vehicle as
on the ground (integrators and the NDO held at zero, as PX4 does while landed).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from autopilot.commander.modes import AIRBORNE, Mode, transition
from autopilot.control.attitude_model import euler_from_quat
from autopilot.control.flight import FlightSetpoint
from autopilot.core.messages import StateEstimate


@dataclass(frozen=True, slots=True)
class CommanderParams:
    climb_rate: float = 0.8  # [m/s] takeoff setpoint ramp
    descent_rate: float = 0.5  # [m/s] landing setpoint ramp
    takeoff_alt: float = 1.0  # [m] default takeoff altitude (MIS_TAKEOFF_ALT)
    takeoff_done_band: float = 0.05  # [m] |h − target| below which the takeoff is complete
    land_alt: float = 0.10  # [m] land detector: altitude below this ...
    land_speed: float = 0.15  # [m/s] ... and |climb rate| below this ...
    land_time_s: float = 1.0  # [s] ... for this long means landed
    disarm_after_land_s: float = 1.5  # [s] auto-disarm delay after touchdown (low and slow began)
    disarm_no_takeoff_s: float = 10.0  # [s] auto-disarm if armed and no takeoff within this
    idle_fraction: float = 0.15  # rotor idle speed when armed on the ground, fraction of ω_max


class CommanderOutput(NamedTuple):
    armed: bool
    mode: Mode
    setpoint: FlightSetpoint
    on_ground: bool  # the controller should hold its integrators / observer at zero
    idle: bool  # armed on the ground: spin at idle, no control


class Commander:
    def __init__(self, params: CommanderParams = CommanderParams()) -> None:
        self.p = params
        self.armed = False
        self.mode = Mode.IDLE
        self.landed = True
        self.events: list[str] = []  # human-readable events since the caller last drained them
        self._sp = FlightSetpoint(pos_ned=(0.0, 0.0, 0.0))
        self._target_h = params.takeoff_alt
        self._h_sp = 0.0
        self._armed_at_us = 0
        self._low_since_us: int | None = None
        self._landed_at_us: int | None = None
        self._last_us: int | None = None
        self.home_ne: tuple[float, float] = (0.0, 0.0)  # [m] home in the local NED frame (RTL target)
        self.rtl_alt = 1.0  # [m] altitude RTL flies home at (at least the current one)
        self.offboard_sp: FlightSetpoint | None = None
        self.offboard_us: int | None = None  # [µs] time of the last offboard setpoint
        self.offboard_timeout_us = 1_000_000
        self.offboard_vel_only = False

    # --------------------------------------------------------------- requests (return "" or a refusal reason)
    def arm(self, now_us: int, checks_failed: list[str], force: bool = False) -> str:
        if self.armed:
            return ""
        if checks_failed and not force:
            return "arming refused: " + "; ".join(checks_failed)
        self.armed, self.mode, self._armed_at_us = True, Mode.IDLE, now_us
        self._landed_at_us = None
        self.events.append("armed")
        return ""

    def disarm(self, force: bool = False) -> str:
        if not self.armed:
            return ""
        if not self.landed and not force:
            return "disarm refused: vehicle is in the air (use force to kill the motors)"
        self.armed, self.mode = False, Mode.IDLE
        self.events.append("disarmed")
        return ""

    def request_mode(self, mode: Mode, est: StateEstimate, altitude: float | None = None) -> str:
        new, why = transition(self.mode, mode, self.armed, self.landed)
        if why:
            return why
        h = -est.pos_ned[2]
        if new is Mode.TAKEOFF:
            self._target_h = altitude if altitude is not None else self.p.takeoff_alt
            if self.mode is not Mode.TAKEOFF:
                self._h_sp = h
                yaw = euler_from_quat(est.q_ned_frd)[2]
                self._sp = FlightSetpoint(pos_ned=(est.pos_ned[0], est.pos_ned[1], -h), yaw=yaw)
        elif new in (Mode.HOLD, Mode.POSCTL) and self.mode is not new and not self.landed:
            self._sp = FlightSetpoint(pos_ned=est.pos_ned, yaw=euler_from_quat(est.q_ned_frd)[2])
        elif new is Mode.LAND and self.mode is not Mode.LAND:
            self._h_sp = min(h, -self._sp.pos_ned[2])
        elif new is Mode.RTL and self.mode is not Mode.RTL:
            self._sp = FlightSetpoint(pos_ned=(self.home_ne[0], self.home_ne[1], -max(h, self.rtl_alt)),
                                      yaw=euler_from_quat(est.q_ned_frd)[2])
        elif new is Mode.OFFBOARD:
            if self.offboard_sp is None or self.offboard_us is None or \
                    est.time_us - self.offboard_us > self.offboard_timeout_us // 2:
                return "offboard refused: no setpoint stream (send setpoints at >= 2 Hz first)"
            if self.offboard_vel_only:
                self._sp = FlightSetpoint(pos_ned=est.pos_ned, yaw=self.offboard_sp.yaw,
                                          vel_ff_ned=self.offboard_sp.vel_ff_ned)
            else:
                self._sp = self.offboard_sp
        if new is not self.mode:
            self.events.append(f"mode {self.mode.value} -> {new.value}")
        self.mode = new
        return ""

    # --------------------------------------------------------------- step
    def update(self, now_us: int, est: StateEstimate) -> CommanderOutput:
        dt = 0.0 if self._last_us is None else max(0.0, (now_us - self._last_us) * 1e-6)
        self._last_us = now_us
        p = self.p
        h, climb = -est.pos_ned[2], -est.vel_ned[2]
        # land detector: low, slow, for land_time_s (in IDLE the vehicle is on the ground by definition)
        if h < p.land_alt and abs(climb) < p.land_speed and self.mode in (Mode.LAND, Mode.IDLE):
            if self._low_since_us is None:
                self._low_since_us = now_us
            if not self.landed and now_us - self._low_since_us >= p.land_time_s * 1e6:
                # the touchdown is when the vehicle became low and slow; auto-disarm counts from it
                self.landed, self._landed_at_us = True, self._low_since_us
                self.events.append("landed")
        else:
            self._low_since_us = None
        if self.mode is Mode.TAKEOFF and self.landed and h > 2 * p.land_alt:
            self.landed = False
            self.events.append("airborne")
        # tasks
        if self.mode is Mode.TAKEOFF:
            self._h_sp = min(self._target_h, self._h_sp + p.climb_rate * dt)
            self._sp = FlightSetpoint(pos_ned=(self._sp.pos_ned[0], self._sp.pos_ned[1], -self._h_sp),
                                      yaw=self._sp.yaw)
            if self._h_sp >= self._target_h and abs(h - self._target_h) < p.takeoff_done_band:
                self.mode = Mode.HOLD
                self.events.append("takeoff complete: mode takeoff -> hold")
        elif self.mode is Mode.LAND:
            self._h_sp -= p.descent_rate * dt
            self._h_sp = max(self._h_sp, -1.0)
            self._sp = FlightSetpoint(pos_ned=(self._sp.pos_ned[0], self._sp.pos_ned[1], -self._h_sp),
                                      yaw=self._sp.yaw)
            if self.landed:
                self.mode = Mode.IDLE
                self.events.append("mode land -> idle")
        elif self.mode is Mode.RTL:
            n, e = est.pos_ned[0], est.pos_ned[1]
            if math.hypot(n - self.home_ne[0], e - self.home_ne[1]) < 0.3 and abs(climb) < 0.3:
                self._h_sp = min(h, -self._sp.pos_ned[2])
                self.mode = Mode.LAND
                self.events.append("rtl: home reached, landing")
        elif self.mode is Mode.OFFBOARD:
            if self.offboard_us is None or now_us - self.offboard_us > self.offboard_timeout_us:
                self._sp = FlightSetpoint(pos_ned=est.pos_ned, yaw=euler_from_quat(est.q_ned_frd)[2])
                self.mode = Mode.HOLD
                self.events.append("offboard setpoints lost: mode offboard -> hold")
            elif self.offboard_sp is not None:
                v = self.offboard_sp.vel_ff_ned
                if self.offboard_vel_only:  # a velocity setpoint: the position reference moves with it
                    p0 = self._sp.pos_ned
                    self._sp = FlightSetpoint(pos_ned=(p0[0] + v[0] * dt, p0[1] + v[1] * dt, p0[2] + v[2] * dt),
                                              yaw=self.offboard_sp.yaw, vel_ff_ned=v)
                else:
                    self._sp = self.offboard_sp
        # auto-disarm
        if self.armed and self.mode is Mode.IDLE:
            if self._landed_at_us is not None and now_us - self._landed_at_us >= p.disarm_after_land_s * 1e6:
                self.armed = False
                self.events.append("auto-disarmed after landing")
            elif self._landed_at_us is None and now_us - self._armed_at_us >= p.disarm_no_takeoff_s * 1e6:
                self.armed = False
                self.events.append("auto-disarmed: no takeoff")
        on_ground = self.mode not in AIRBORNE or (self.mode is Mode.TAKEOFF and h < p.land_alt / 2 and self.landed) \
            or (self.mode is Mode.LAND and self._low_since_us is not None)
        idle = self.armed and self.mode is Mode.IDLE
        return CommanderOutput(armed=self.armed, mode=self.mode, setpoint=self._sp, on_ground=on_ground, idle=idle)

    def offboard_setpoint(self, sp: FlightSetpoint, now_us: int, velocity_only: bool = False) -> None:
        """A setpoint of the offboard stream (flown in OFFBOARD; its arrival times are the proof of life).
        With velocity_only the position part of ``sp`` is ignored and the reference integrates the velocity."""
        self.offboard_sp, self.offboard_us, self.offboard_vel_only = sp, now_us, velocity_only
        if self.mode is Mode.POSCTL:
            self._sp = sp

