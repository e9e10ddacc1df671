"""The vehicle (pure composition): parameters, estimator, commander, flight controller, battery, home.

No I/O and no clock: the app feeds it samples with their times and asks it for actuator outputs; commands return
``(MAV_RESULT, reason)``. Events meant for a person (refusals, mode changes, failsafes) collect in
``statustexts`` as (severity, text) for the MAVLink layer to send and the log to record.
"""
from __future__ import annotations

import math

from autopilot.commander import params as cparams
from autopilot.commander.checks import BatteryState, prearm_failures
from autopilot.commander.commander import Commander, CommanderOutput
from autopilot.commander.failsafe import FAILSAFE_PARAMS, Action, FailsafeInputs, FailsafeMonitor
from autopilot.commander.modes import AIRBORNE, Mode
from autopilot.control import params as ctlparams
from autopilot.control.attitude import make_attitude_controller
from autopilot.control.attitude_model import euler_from_quat
from autopilot.control.flight import FlightController, FlightOutput, FlightSetpoint, VehicleStateEstimate
from autopilot.control.model import VehicleModel
from autopilot.core.messages import BaroSample, GpsSample, ImuSample, MagSample, StateEstimate
from autopilot.core.params import ParamDef, ParamError, ParamStore
from autopilot.estimation import Estimator, EstimatorParams
from autopilot.estimation.geomag import declination_deg

FAILSAFE_DECIMATION = 5  # failsafe monitor every 5th 250 Hz control step (50 Hz): +20 ms worst-case latency

# MAV_RESULT values (common.xml)
ACCEPTED, TEMPORARILY_REJECTED, DENIED, UNSUPPORTED, FAILED = 0, 1, 2, 3, 4
# MAV_SEVERITY
SEV_CRITICAL, SEV_WARNING, SEV_NOTICE, SEV_INFO = 2, 4, 5, 6


def vehicle_params() -> list[ParamDef]:
    from autopilot.mavlink.identity import PARAMS as LINK_PARAMS
    return [*ctlparams.PARAMS, *cparams.PARAMS, *FAILSAFE_PARAMS, *LINK_PARAMS]


class Vehicle:
    def __init__(self, model: VehicleModel, params: ParamStore) -> None:
        self.model = model
        self.params = params
        self.estimator: Estimator | None = None
        self.est: StateEstimate | None = None
        self.battery: BatteryState | None = None
        self.last_gps: GpsSample | None = None
        self.home: tuple[float, float, float] | None = None  # (lat [deg], lon [deg], alt AMSL [m])
        self.crashed = False
        self.statustexts: list[tuple[int, str]] = []
        self.commander = Commander(cparams.commander_params(params.values))
        self.fc = self._make_controller()
        self.out: CommanderOutput | None = None
        self.flight: FlightOutput | None = None
        self.last_time_us = -1
        self.mode_changed = False  # set on any arm/mode change (the app sends a HEARTBEAT at once)
        self.failsafe = FailsafeMonitor(params.values)
        self.failsafe_action = Action.NONE  # the action applied for the current failsafe condition
        self.gcs_age_s: float | None = None  # [s] wall time since the last GCS heartbeat (set by the app)
        self._n_steps = 0
        params.on_change(self._param_changed)

    # ------------------------------------------------------------------ parameters
    def _make_controller(self) -> FlightController:
        v = self.params.values
        name = ctlparams.CONTROLLER_NAMES[int(v["ATT_CTRL"])]
        att = make_attitude_controller(name, self.model, ctlparams.pid_gains(v), ctlparams.ndo_gains(v),
                                       ctlparams.bks_gains(v), ctlparams.cascade_gains(v))
        return FlightController(self.model, att, ctlparams.altitude_gains(v), ctlparams.position_gains(v))

    def check_param(self, name: str, value: float) -> float:
        """Validate one PARAM_SET against its range and the cross-parameter stability rules (ParamError)."""
        v = self.params.check(name, value, armed=self.commander.armed)
        trial = dict(self.params.values)
        trial[name] = v
        try:
            ctlparams.check(trial, self.model.tau_motor)
        except ValueError as e:
            raise ParamError(f"{name}={value:g}: {e}") from None
        return v

    def _param_changed(self, name: str, value: float) -> None:
        self.commander.p = cparams.commander_params(self.params.values)
        self.failsafe.p = dict(self.params.values)
        if name in {d.name for d in ctlparams.PARAMS}:
            # gains are frozen dataclasses: rebuild the controller (its integrators restart; the NDO re-initialises)
            self.fc = self._make_controller()

    # ------------------------------------------------------------------ sensors
    def on_gps(self, s: GpsSample) -> None:
        self.last_gps = s
        if self.estimator is None and s.fix_type >= 3:
            decl = declination_deg(s.lat_deg, s.lon_deg)
            self.estimator = Estimator(EstimatorParams(mag_declination_deg=decl, gravity=self.model.gravity))
            self.statustexts.append((SEV_INFO, f"estimator started, declination {decl:.1f} deg"))
        if self.estimator is not None:
            self.estimator.push_gps(s)

    def on_battery(self, b: BatteryState) -> None:
        self.battery = b

    def reset_estimator(self) -> None:
        """The simulator reset its world (HIL_SENSOR bit 31): restart the estimator and disarm; arming needs the
        estimator healthy again."""
        if self.estimator is not None:
            self.estimator.reset()
        self.est = None
        self.home = None
        if self.commander.armed:
            self.commander.disarm(force=True)
            self.mode_changed = True
        self.commander.landed = True
        self.commander.mode = Mode.IDLE
        self.statustexts.append((SEV_WARNING, "simulator reset: estimator restarted, disarmed"))

    def step(self, imu: ImuSample, mag: MagSample | None, baro: BaroSample | None,
             dt_s: float) -> tuple[tuple[float, float, float], float, bool]:
        """One control cycle at imu.time_us: (rotor speed commands [rad/s], tilt [rad], armed)."""
        t_us = imu.time_us
        self.last_time_us = t_us
        e = self.estimator
        if e is None:
            return (0.0, 0.0, 0.0), 0.0, False
        e.push_imu(imu)
        if mag is not None:
            e.push_mag(mag)
        if baro is not None:
            e.push_baro(baro)
        est = self.est = e.estimate(t_us)
        if self.home is None and est.health.position_ok and math.isfinite(est.origin_lat_deg):
            self.home = (est.origin_lat_deg, est.origin_lon_deg, est.origin_alt_m)
        cmdr = self.commander
        was = (cmdr.armed, cmdr.mode)
        out = self.out = cmdr.update(t_us, est)
        self._drain_events()
        self._n_steps += 1
        if self._n_steps % FAILSAFE_DECIMATION == 0:  # the monitor runs at 50 Hz, like PX4's commander
            self._failsafes(t_us, est)
        out = self.out = cmdr.update(t_us, est) if (cmdr.armed, cmdr.mode) != (out.armed, out.mode) else out
        if (cmdr.armed, cmdr.mode) != was:
            self.mode_changed = True
        if not cmdr.armed:
            self.fc.reset()
            return (0.0, 0.0, 0.0), 0.0, False
        if out.idle:
            self.fc.reset()
            w = self.model.omega_max * cmdr.p.idle_fraction
            return (w, w, w), 0.0, True
        if out.on_ground:
            self.fc.attitude.reset()
            self.fc.position.reset()
        state = VehicleStateEstimate(est.pos_ned, est.vel_ned, est.q_ned_frd, est.omega_frd)
        fo = self.flight = self.fc.update(state, out.setpoint, max(dt_s, 1e-4))
        return fo.rotor_speed_cmd, fo.tilt_cmd, True

    def _failsafes(self, t_us: int, est: StateEstimate) -> None:
        """Evaluate the failsafe monitor and apply a new, more severe action once (termination is final)."""
        cmdr = self.commander
        roll, pitch, _ = euler_from_quat(est.q_ned_frd)
        n, e = est.pos_ned[0] - cmdr.home_ne[0], est.pos_ned[1] - cmdr.home_ne[1]
        b = self.battery
        d = self.failsafe.update(FailsafeInputs(
            t_s=t_us * 1e-6, armed=cmdr.armed, airborne=cmdr.armed and not cmdr.landed, position_ok=est.health.position_ok,
            estimator_ok=est.health.attitude_ok and est.health.height_ok, gcs_age_s=self.gcs_age_s,
            battery_remaining=b.remaining if b is not None else None, tilt_rad=max(abs(roll), abs(pitch)),
            rate_rad_s=math.sqrt(sum(w * w for w in est.omega_frd)),
            dist_home_m=math.hypot(n, e), height_m=-est.pos_ned[2]))
        for ev in d.events:
            self.statustexts.append((SEV_CRITICAL if "cleared" not in ev else SEV_NOTICE, ev))
        if d.action <= self.failsafe_action:
            if d.action is Action.NONE:
                self.failsafe_action = Action.NONE
            return
        self.failsafe_action = d.action
        why = d.reasons[0] if d.reasons else ""
        if d.action is Action.TERMINATE:
            self.crashed = True
            if cmdr.armed:
                cmdr.disarm(force=True)
                self.statustexts.append((SEV_CRITICAL, f"flight terminated ({why}): motors cut"))
            self.mode_changed = True
        elif d.action in (Action.HOLD, Action.RTL, Action.LAND) and cmdr.armed and not cmdr.landed:
            mode = {Action.HOLD: Mode.HOLD, Action.RTL: Mode.RTL, Action.LAND: Mode.LAND}[d.action]
            if cmdr.mode is not mode and self.set_mode(mode)[0] != ACCEPTED and mode is not Mode.LAND:
                self.set_mode(Mode.LAND)
            self.statustexts.append((SEV_CRITICAL, f"failsafe action: {mode.value} ({why})"))

    def sensor_stream_lost(self) -> None:
        """The HIL_SENSOR stream stopped while armed: cut the motors (disarm), once."""
        if self.commander.armed:
            self.commander.disarm(force=True)
            self.mode_changed = True
            self.statustexts.append((SEV_CRITICAL, "failsafe: sensor stream lost, motors cut"))

    def _drain_events(self) -> None:
        for ev in self.commander.events:
            self.statustexts.append((SEV_INFO, ev))
        self.commander.events.clear()

    # ------------------------------------------------------------------ commands → (MAV_RESULT, reason)
    def prearm_failures(self) -> list[str]:
        v = self.params.values
        return prearm_failures(self.est, self.battery, self.last_time_us, bat_min=v["COM_ARM_BAT_MIN"],
                               require_gps=not v["COM_ARM_WO_GPS"], crashed=self.crashed)

    def arm(self, force: bool) -> tuple[int, str]:
        if self.commander.armed:
            return ACCEPTED, ""
        if self.est is None:
            return TEMPORARILY_REJECTED, "arming refused: no sensor data yet"
        why = self.commander.arm(self.last_time_us, [] if force else self.prearm_failures(), force=force)
        return self._result(why)

    def disarm(self, force: bool) -> tuple[int, str]:
        return self._result(self.commander.disarm(force=force))

    def takeoff(self, altitude: float | None) -> tuple[int, str]:
        alt = self.params["MIS_TAKEOFF_ALT"] if altitude is None else altitude
        limit = self.params["GF_MAX_VER_DIST"]
        if not math.isfinite(alt) or alt <= 0.0 or alt > limit:
            return DENIED, f"takeoff refused: altitude {alt:g} m outside (0, {limit:g}] m"
        if not self.commander.armed:
            return TEMPORARILY_REJECTED, "takeoff refused: vehicle is disarmed"
        if self.commander.mode in AIRBORNE - {Mode.TAKEOFF} and not self.commander.landed:
            return TEMPORARILY_REJECTED, f"takeoff refused: already flying in {self.commander.mode.value}"
        return self.set_mode(Mode.TAKEOFF, altitude=alt)

    def set_mode(self, mode: Mode, altitude: float | None = None) -> tuple[int, str]:
        if self.est is None:
            return TEMPORARILY_REJECTED, f"{mode.value} refused: no estimate yet"
        if mode is Mode.RTL and self.home is None:
            return TEMPORARILY_REJECTED, "rtl refused: no home position"
        was = self.commander.mode
        r = self._result(self.commander.request_mode(mode, self.est, altitude=altitude))
        if self.commander.mode is not was:
            self.mode_changed = True
        return r

    def _result(self, why: str) -> tuple[int, str]:
        self._drain_events()
        self.mode_changed = True
        if why:
            return TEMPORARILY_REJECTED, why
        return ACCEPTED, ""

    def offboard_setpoint(self, sp: FlightSetpoint) -> None:
        self.commander.offboard_setpoint(sp, max(self.last_time_us, 0))

    def set_home(self, lat: float, lon: float, alt: float) -> None:
        self.home = (lat, lon, alt)
