"""The commander: arm state, mode, takeoff / hold / land / RTL / offboard setpoints, land detector, auto-disarm,
failsafe actions and flight termination. Pure.

Stepped once per control cycle (``update``) with the estimate, the time and the failsafe monitor's latest
decision; it reads no clock. Its output says whether the motors may turn, what the flight controller should fly,
and whether the controller should treat the vehicle as on the ground (integrators and the NDO held at zero, as
PX4 does while landed). Requests (arm, disarm, mode) return "" or the reason for a refusal; events for people
collect in ``events`` as (severity, text) until the vehicle takes them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.commander.modes import AIRBORNE, transition
from autopilot.core.rotation import yaw_from_quat
from autopilot.core.topics import (CommanderOutput, FailsafeAction, FailsafeDecision, FlightSetpoint, Mode, Severity,
                                   VehicleEstimate)

FAILSAFE_MODES = {FailsafeAction.HOLD: Mode.HOLD, FailsafeAction.RTL: Mode.RTL, FailsafeAction.LAND: Mode.LAND}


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
    offboard_loss_s: float = 1.0  # [s] offboard stream silence that ends OFFBOARD (COM_OF_LOSS_T)


class Commander:
    def __init__(self, params: CommanderParams = CommanderParams()) -> None:
        self.p = params
        self.armed = False
        self.mode = Mode.IDLE
        self.landed = True
        self.terminated = False  # flight termination happened: final until a reboot
        self.events: list[tuple[int, str]] = []  # (MAV_SEVERITY, text) since the vehicle last took them
        self._sp = FlightSetpoint(pos_ned=(0.0, 0.0, 0.0))
        self._target_h = params.takeoff_alt
        self._h_sp = 0.0
        self._armed_at_us = 0
        self._low_since_us: int | None = None
        self._landed_at_us: int | None = None
        self._last_us: int | None = None
        self._failsafe = FailsafeAction.NONE  # the action applied for the current failsafe condition
        self.home_ne: tuple[float, float] = (0.0, 0.0)  # [m] home in the local NED frame (RTL target)
        self.rtl_alt = 1.0  # [m] altitude RTL flies home at (at least the current one)
        self.offboard_sp: FlightSetpoint | None = None
        self.offboard_us: int | None = None  # [µs] time of the last offboard setpoint
        self.offboard_vel_only = False

    @property
    def failsafe(self) -> FailsafeAction:
        return self._failsafe

    def _event(self, text: str, severity: int = Severity.INFO) -> None:
        self.events.append((severity, text))

    # --------------------------------------------------------------- requests (return "" or a refusal reason)
    def arm(self, now_us: int, checks_failed: list[str], force: bool = False) -> str:
        if self.armed:
            return ""
        if checks_failed and not force:
            return "arming refused: " + "; ".join(checks_failed)
        self.armed, self.mode, self._armed_at_us = True, Mode.IDLE, now_us
        self._landed_at_us = None
        self._event("armed")
        return ""

    def disarm(self, force: bool = False) -> str:
        if not self.armed:
            return ""
        if not self.landed and not force:
            return "disarm refused: vehicle is in the air (use force to kill the motors)"
        self.armed, self.mode = False, Mode.IDLE
        self._event("disarmed")
        return ""

    def request_mode(self, mode: Mode, est: VehicleEstimate, altitude: float | None = None) -> str:
        new, why = transition(self.mode, mode, self.armed, self.landed)
        if why:
            return why
        h = -est.pos_ned[2]
        if new is Mode.TAKEOFF:
            self._target_h = altitude if altitude is not None else self.p.takeoff_alt
            if self.mode is not Mode.TAKEOFF:
                self._h_sp = h
                self._sp = FlightSetpoint(pos_ned=(est.pos_ned[0], est.pos_ned[1], -h), yaw=yaw_from_quat(est.q_ned_frd))
        elif new in (Mode.HOLD, Mode.POSCTL) and self.mode is not new and not self.landed:
            self._sp = FlightSetpoint(pos_ned=est.pos_ned, yaw=yaw_from_quat(est.q_ned_frd))
        elif new is Mode.LAND and self.mode is not Mode.LAND:
            self._h_sp = min(h, -self._sp.pos_ned[2])
        elif new is Mode.RTL and self.mode is not Mode.RTL:
            self._sp = FlightSetpoint(pos_ned=(self.home_ne[0], self.home_ne[1], -max(h, self.rtl_alt)),
                                      yaw=yaw_from_quat(est.q_ned_frd))
        elif new is Mode.OFFBOARD:
            if self.offboard_sp is None or self.offboard_us is None or \
                    est.time_us - self.offboard_us > self.p.offboard_loss_s * 1e6 / 2:
                return "offboard refused: no setpoint stream (send setpoints at >= 2 Hz first)"
            if self.offboard_vel_only:
                self._sp = FlightSetpoint(pos_ned=est.pos_ned, yaw=self.offboard_sp.yaw,
                                          vel_ned=self.offboard_sp.vel_ned)
            else:
                self._sp = self.offboard_sp
        if new is not self.mode:
            what = f" (takeoff to {self._target_h:g} m)" if new is Mode.TAKEOFF else ""
            self._event(f"mode {self.mode.value} -> {new.value}{what}")
        self.mode = new
        return ""

    def offboard_setpoint(self, sp: FlightSetpoint, now_us: int, velocity_only: bool = False) -> None:
        """A setpoint of the offboard stream (flown in OFFBOARD; its arrival times are the proof of life).
        With velocity_only the position part of ``sp`` is ignored and the reference integrates the velocity."""
        self.offboard_sp, self.offboard_us, self.offboard_vel_only = sp, now_us, velocity_only
        if self.mode is Mode.POSCTL:
            self._sp = sp

    # --------------------------------------------------------------- failsafes
    def _apply_failsafe(self, d: FailsafeDecision, est: VehicleEstimate, rtl_possible: bool) -> None:
        """Announce the monitor's events and apply a new, more severe action once (termination is final)."""
        for ev in d.events:
            self._event(ev, Severity.NOTICE if "cleared" in ev else Severity.CRITICAL)
        if d.action <= self._failsafe:
            if d.action is FailsafeAction.NONE:
                self._failsafe = FailsafeAction.NONE
            return
        self._failsafe = d.action
        why = d.reasons[0] if d.reasons else ""
        if d.action is FailsafeAction.TERMINATE:
            self.terminated = True
            if self.armed:
                self.disarm(force=True)
                self._event(f"flight terminated ({why}): motors cut", Severity.CRITICAL)
        elif d.action in FAILSAFE_MODES and self.armed and not self.landed:
            mode = FAILSAFE_MODES[d.action]
            if mode is Mode.RTL and not rtl_possible:
                mode = Mode.LAND
            if self.mode is not mode and self.request_mode(mode, est) and mode is not Mode.LAND:
                self.request_mode(Mode.LAND, est)
            self._event(f"failsafe action: {mode.value} ({why})", Severity.CRITICAL)

    # --------------------------------------------------------------- step
    def update(self, now_us: int, est: VehicleEstimate, failsafe: FailsafeDecision | None = None,
               rtl_possible: bool = True) -> CommanderOutput:
        """One cycle: apply a failsafe decision (if the monitor ran this cycle), detect landing, run the task of
        the current mode and auto-disarm; returns what the flight controller flies."""
        if failsafe is not None:
            self._apply_failsafe(failsafe, est, rtl_possible)
        dt = 0.0 if self._last_us is None else max(0.0, (now_us - self._last_us) * 1e-6)
        self._last_us = now_us
        p = self.p
        h, climb = -est.pos_ned[2], -est.vel_ned[2]
        # land detector (only while landing or idle; a vehicle that was never airborne is on the ground by definition)
        if h < p.land_alt and abs(climb) < p.land_speed and self.mode in (Mode.LAND, Mode.IDLE):
            if self._low_since_us is None:
                self._low_since_us = now_us
            if not self.landed and now_us - self._low_since_us >= p.land_time_s * 1e6:
                # the touchdown is when the vehicle became low and slow; auto-disarm counts from it
                self.landed, self._landed_at_us = True, self._low_since_us
                self._event("landed")
        else:
            self._low_since_us = None
        if self.mode is Mode.TAKEOFF and self.landed and h > 2 * p.land_alt:
            self.landed = False
            self._event("airborne")
        self._run_task(now_us, est, dt, h, climb)
        # auto-disarm
        if self.armed and self.mode is Mode.IDLE:
            if self._landed_at_us is not None and now_us - self._landed_at_us >= p.disarm_after_land_s * 1e6:
                self.armed = False
                self._event("auto-disarmed after landing")
            elif self._landed_at_us is None and now_us - self._armed_at_us >= p.disarm_no_takeoff_s * 1e6:
                self.armed = False
                self._event("auto-disarmed: no takeoff")
        on_ground = self.mode not in AIRBORNE or (self.mode is Mode.TAKEOFF and h < p.land_alt / 2 and self.landed) \
            or (self.mode is Mode.LAND and self._low_since_us is not None)
        idle = self.armed and self.mode is Mode.IDLE
        return CommanderOutput(armed=self.armed, mode=self.mode, landed=self.landed, setpoint=self._sp,
                               on_ground=on_ground, idle=idle)

    def _run_task(self, now_us: int, est: VehicleEstimate, dt: float, h: float, climb: float) -> None:
        p = self.p
        if self.mode is Mode.TAKEOFF:
            self._h_sp = min(self._target_h, self._h_sp + p.climb_rate * dt)
            self._sp = FlightSetpoint(pos_ned=(self._sp.pos_ned[0], self._sp.pos_ned[1], -self._h_sp),
                                      yaw=self._sp.yaw)
            if self._h_sp >= self._target_h and abs(h - self._target_h) < p.takeoff_done_band:
                self.mode = Mode.HOLD
                self._event("takeoff complete: mode takeoff -> hold")
        elif self.mode is Mode.LAND:
            self._h_sp -= p.descent_rate * dt
            self._h_sp = max(self._h_sp, -1.0)
            self._sp = FlightSetpoint(pos_ned=(self._sp.pos_ned[0], self._sp.pos_ned[1], -self._h_sp),
                                      yaw=self._sp.yaw)
            if self.landed:
                self.mode = Mode.IDLE
                self._event("mode land -> idle")
        elif self.mode is Mode.RTL:
            n, e = est.pos_ned[0], est.pos_ned[1]
            if math.hypot(n - self.home_ne[0], e - self.home_ne[1]) < 0.3 and abs(climb) < 0.3:
                self._h_sp = min(h, -self._sp.pos_ned[2])
                self.mode = Mode.LAND
                self._event("rtl: home reached, landing")
        elif self.mode is Mode.OFFBOARD:
            if self.offboard_us is None or now_us - self.offboard_us > p.offboard_loss_s * 1e6:
                self._sp = FlightSetpoint(pos_ned=est.pos_ned, yaw=yaw_from_quat(est.q_ned_frd))
                self.mode = Mode.HOLD
                self._event("offboard setpoints lost: mode offboard -> hold")
            elif self.offboard_sp is not None:
                v = self.offboard_sp.vel_ned
                if self.offboard_vel_only:  # a velocity setpoint: the position reference moves with it
                    p0 = self._sp.pos_ned
                    self._sp = FlightSetpoint(pos_ned=(p0[0] + v[0] * dt, p0[1] + v[1] * dt, p0[2] + v[2] * dt),
                                              yaw=self.offboard_sp.yaw, vel_ned=v)
                else:
                    self._sp = self.offboard_sp
