"""The vehicle (pure composition): parameters, estimator, commander, failsafe monitor, flight controller, home.

No I/O and no clock. The I/O shell (``autopilot.app``) drives it through three kinds of entry points, and reads it
only through ``snapshot()``:

* the control cycle: ``step(VehicleInputs) -> StepResult`` once per HIL_SENSOR (actuator command, events for
  people, whether a HEARTBEAT is due); ``sensors_silent(age_s)`` when HIL_SENSOR stops;
* samples that arrive between cycles: ``on_gps``, ``on_battery``, ``on_simulator_reset``, ``offboard_setpoint``;
* requests, each answered at once with a ``CommandResult`` (MAV_RESULT and the reason): ``arm``, ``disarm``,
  ``takeoff``, ``set_mode``, ``set_home``, ``set_param``.

Per cycle (docs/architecture.md): estimator → failsafe monitor (every 5th cycle, 50 Hz) → scripted flight →
commander (once, with the failsafe decision) → flight controller → actuator command.
"""
from __future__ import annotations

import math

from autopilot.commander import params as cparams
from autopilot.commander.checks import prearm_failures
from autopilot.commander.commander import Commander
from autopilot.commander.failsafe import FailsafeMonitor
from autopilot.commander.modes import AIRBORNE
from autopilot.commander.script import FlightScript, ScriptRequest
from autopilot.control import params as ctlparams
from autopilot.control import registry
from autopilot.control.model import VehicleModel
from autopilot.core.params import ParamError, ParamStore
from autopilot.core.rotation import euler_from_quat, yaw_from_quat
from autopilot.core.topics import (ActuatorCommand, BatteryState, CommandResult, Event, FailsafeInputs, FlightOutput,
                                   FlightSetpoint, GpsSample, Mode, Result, Severity, StepResult, VehicleEstimate,
                                   VehicleInputs, VehicleSnapshot)
from autopilot.estimation import EstimatorParams
from autopilot.estimation.geomag import declination_deg
from autopilot.core.geo import FlatEarth
from autopilot.estimation.registry import make_estimator

FAILSAFE_DECIMATION = 5  # failsafe monitor every 5th 250 Hz control step (50 Hz): +20 ms worst-case latency
ESTIMATOR = "complementary"  # the estimator flown (autopilot.estimation.registry)
ZERO3 = (0.0, 0.0, 0.0)


class Vehicle:
    def __init__(self, model: VehicleModel, params: ParamStore, script: FlightScript | None = None) -> None:
        self.model = model
        self._params = params
        self._estimator = None
        self._est: VehicleEstimate | None = None
        self._battery: BatteryState | None = None
        self._gps: GpsSample | None = None
        self._home: tuple[float, float, float] | None = None  # (lat [deg], lon [deg], alt AMSL [m])
        self._commander = Commander(cparams.commander_params(params.values))
        self._controller = registry.entry(int(params["ATT_CTRL"])).name
        self._fc = registry.make_flight_controller(self._controller, model, params.values)
        self._setpoint: FlightSetpoint | None = None
        self._flight: FlightOutput | None = None
        self._time_us = -1
        self._failsafe = FailsafeMonitor(params.values)
        self._script = script
        self._n_steps = 0
        self._state = (False, Mode.IDLE)  # (armed, mode) last reported
        params.on_change(self._param_changed)

    # ------------------------------------------------------------------ views
    @property
    def time_us(self) -> int:
        """[µs] time of the last control cycle (−1 before the first)."""
        return self._time_us

    @property
    def params(self) -> ParamStore:
        return self._params

    def prearm_failures(self) -> list[str]:
        v = self._params.values
        return prearm_failures(self._est, self._battery, self._time_us, bat_min=v["COM_ARM_BAT_MIN"],
                               require_gps=not v["COM_ARM_WO_GPS"], crashed=self._commander.terminated)

    def snapshot(self) -> VehicleSnapshot:
        c = self._commander
        return VehicleSnapshot(
            time_us=self._time_us, estimate=self._est, armed=c.armed, mode=c.mode, landed=c.landed,
            crashed=c.terminated, home=self._home, battery=self._battery, gps=self._gps, setpoint=self._setpoint,
            flight=self._flight if c.armed else None, controller=self._controller, controller_faults=self._fc.faults,
            prearm_failures=tuple(self.prearm_failures()), failsafe=c.failsafe)

    # ------------------------------------------------------------------ parameters
    def check_param(self, name: str, value: float) -> float:
        """Validate one PARAM_SET against its range and the cross-parameter stability rules (ParamError)."""
        v = self._params.check(name, value, armed=self._commander.armed)
        trial = dict(self._params.values)
        trial[name] = v
        try:
            ctlparams.check(trial, self.model.tau_motor)
        except ValueError as e:
            raise ParamError(f"{name}={value:g}: {e}") from None
        return v

    def set_param(self, name: str, value: float) -> float:
        """Validate and store one parameter (ParamError with the reason when refused); returns the stored value."""
        return self._params.set(name, self.check_param(name, value))

    def _param_changed(self, name: str, value: float) -> None:
        self._commander.p = cparams.commander_params(self._params.values)
        self._failsafe.p = dict(self._params.values)
        if name == "ATT_CTRL":  # another law (only while disarmed): a new controller
            self._controller = registry.entry(int(value)).name
            self._fc = registry.make_flight_controller(self._controller, self.model, self._params.values)
        elif name in ctlparams.NAMES:
            registry.retune(self._fc, self._controller, self._params.values)  # in flight: state carries over

    # ------------------------------------------------------------------ samples between cycles
    def on_gps(self, s: GpsSample) -> tuple[Event, ...]:
        self._gps = s
        out: tuple[Event, ...] = ()
        if self._estimator is None and s.fix_type >= 3:
            decl = declination_deg(s.lat_deg, s.lon_deg)
            self._estimator = make_estimator(ESTIMATOR, EstimatorParams(mag_declination_deg=decl,
                                                                        gravity=self.model.gravity))
            out = (Event(s.time_us, Severity.INFO, f"estimator started, declination {decl:.1f} deg"),)
        if self._estimator is not None:
            self._estimator.push_gps(s)
        return out

    def on_battery(self, b: BatteryState) -> None:
        self._battery = b

    def on_simulator_reset(self) -> tuple[Event, ...]:
        """The simulator reset its world (HIL_SENSOR bit 31): restart the estimator and disarm; arming needs the
        estimator healthy again."""
        if self._estimator is not None:
            self._estimator.reset()
        self._est = None
        self._home = None
        c = self._commander
        if c.armed:
            c.disarm(force=True)
        c.landed = True
        c.mode = Mode.IDLE
        c.events.clear()
        return (Event(max(self._time_us, 0), Severity.WARNING, "simulator reset: estimator restarted, disarmed"),)

    def offboard_setpoint(self, sp: FlightSetpoint, velocity_only: bool) -> None:
        """One setpoint of an offboard stream, stamped with vehicle time (its arrivals are the proof of life).
        A NaN yaw means "keep the heading": the current estimated heading is used."""
        if math.isnan(sp.yaw):
            sp = sp._replace(yaw=yaw_from_quat(self._est.q_ned_frd) if self._est is not None else 0.0)
        self._commander.offboard_setpoint(sp, max(self._time_us, 0), velocity_only=velocity_only)

    # ------------------------------------------------------------------ the control cycle
    def step(self, inp: VehicleInputs) -> StepResult:
        """One control cycle at inp.imu.time_us."""
        t_us = inp.imu.time_us
        self._time_us = t_us
        e = self._estimator
        if e is None:
            return StepResult(ActuatorCommand(t_us, ZERO3, 0.0, False), self._take_events(), self._state_changed())
        e.push_imu(inp.imu)
        if inp.mag is not None:
            e.push_mag(inp.mag)
        if inp.baro is not None:
            e.push_baro(inp.baro)
        est = self._est = e.estimate(t_us)
        if self._home is None and est.health.position_ok and math.isfinite(est.origin_lat_deg):
            self._home = (est.origin_lat_deg, est.origin_lon_deg, est.origin_alt_m)
        self._run_script(t_us)
        cmdr = self._commander
        self._n_steps += 1
        decision = None
        if self._n_steps % FAILSAFE_DECIMATION == 0:  # the monitor runs at 50 Hz, like PX4's commander
            decision = self._failsafe.update(self._failsafe_inputs(t_us, est, inp.gcs_age_s))
        out = cmdr.update(t_us, est, decision, rtl_possible=self._home is not None)
        self._setpoint = out.setpoint
        act = self._control(t_us, est, out, inp.dt_s)
        return StepResult(act, self._take_events(), self._state_changed())

    def _control(self, t_us: int, est: VehicleEstimate, out, dt_s: float) -> ActuatorCommand:
        if not out.armed:
            self._fc.reset()
            self._flight = None
            return ActuatorCommand(t_us, ZERO3, 0.0, False)
        if out.idle:
            self._fc.reset()
            self._flight = None
            w = self.model.omega_max * self._commander.p.idle_fraction
            return ActuatorCommand(t_us, (w, w, w), 0.0, True)
        if out.on_ground:
            self._fc.hold_on_ground()
        fo = self._flight = self._fc.update(est, out.setpoint, max(dt_s, 1e-4))
        return ActuatorCommand(t_us, fo.rotor_speed_cmd, fo.tilt_cmd, True)

    def _failsafe_inputs(self, t_us: int, est: VehicleEstimate, gcs_age_s: float | None) -> FailsafeInputs:
        cmdr = self._commander
        roll, pitch, _ = euler_from_quat(est.q_ned_frd)
        n, e = est.pos_ned[0] - cmdr.home_ne[0], est.pos_ned[1] - cmdr.home_ne[1]
        b = self._battery
        return FailsafeInputs(
            t_s=t_us * 1e-6, armed=cmdr.armed, airborne=cmdr.armed and not cmdr.landed,
            position_ok=est.health.position_ok, estimator_ok=est.health.attitude_ok and est.health.height_ok,
            gcs_age_s=gcs_age_s, battery_remaining=b.remaining if b is not None else None,
            tilt_rad=max(abs(roll), abs(pitch)), rate_rad_s=math.sqrt(sum(w * w for w in est.omega_frd)),
            dist_home_m=math.hypot(n, e), height_m=-est.pos_ned[2])

    def _run_script(self, t_us: int) -> None:
        s = self._script
        if s is None or self._est is None:
            return
        req = s.next_request(t_us, not self.prearm_failures(), self._commander.mode)
        if req is ScriptRequest.ARM_AND_TAKEOFF:
            ok = self.arm(False).result == Result.ACCEPTED and self.takeoff(s.takeoff_alt_m).result == Result.ACCEPTED
            s.done(req, t_us, ok)
        elif req is ScriptRequest.LAND:
            s.done(req, t_us, self.set_mode(Mode.LAND).result == Result.ACCEPTED)

    def sensors_silent(self, age_s: float) -> StepResult | None:
        """HIL_SENSOR (the loop's clock) has been silent for age_s [s] of wall time: after COM_SENS_LOSS_T while
        armed, cut the motors (disarm) and return the command to send at once; None when nothing is to be done."""
        c = self._commander
        if not c.armed or age_s < self._params["COM_SENS_LOSS_T"]:
            return None
        c.disarm(force=True)
        c.events.clear()
        t = max(self._time_us, 0)
        ev = (Event(t, Severity.CRITICAL, "failsafe: sensor stream lost, motors cut"),)
        return StepResult(ActuatorCommand(t, ZERO3, 0.0, False), ev, self._state_changed())

    def _take_events(self) -> tuple[Event, ...]:
        """The commander's events since the last call, stamped with vehicle time."""
        c = self._commander
        if not c.events:
            return ()
        t = max(self._time_us, 0)
        out = tuple(Event(t, sev, text) for sev, text in c.events)
        c.events.clear()
        return out

    def _state_changed(self) -> bool:
        now = (self._commander.armed, self._commander.mode)
        changed, self._state = now != self._state, now
        return changed

    # ------------------------------------------------------------------ requests → CommandResult
    def _result(self, why: str, refused: int = Result.TEMPORARILY_REJECTED) -> CommandResult:
        return CommandResult(refused if why else Result.ACCEPTED, why, self._take_events(), self._state_changed())

    def arm(self, force: bool) -> CommandResult:
        if self._commander.armed:
            return self._result("")
        if self._est is None:
            return self._result("arming refused: no sensor data yet")
        return self._result(self._commander.arm(self._time_us, [] if force else self.prearm_failures(), force=force))

    def disarm(self, force: bool) -> CommandResult:
        return self._result(self._commander.disarm(force=force))

    def takeoff(self, altitude: float | None) -> CommandResult:
        alt = self._params["MIS_TAKEOFF_ALT"] if altitude is None else altitude
        limit = self._params["GF_MAX_VER_DIST"]
        c = self._commander
        if not math.isfinite(alt) or alt <= 0.0 or alt > limit:
            return self._result(f"takeoff refused: altitude {alt:g} m outside (0, {limit:g}] m", Result.DENIED)
        if not c.armed:
            return self._result("takeoff refused: vehicle is disarmed")
        if c.mode in AIRBORNE - {Mode.TAKEOFF} and not c.landed:
            return self._result(f"takeoff refused: already flying in {c.mode.value}")
        return self.set_mode(Mode.TAKEOFF, altitude=alt)

    def set_mode(self, mode: Mode, altitude: float | None = None) -> CommandResult:
        if self._est is None:
            return self._result(f"{mode.value} refused: no estimate yet")
        if mode is Mode.RTL and self._home is None:
            return self._result("rtl refused: no home position")
        return self._result(self._commander.request_mode(mode, self._est, altitude=altitude))

    def set_home(self, lat_deg: float, lon_deg: float, alt_m: float) -> CommandResult:
        """DO_SET_HOME with a location (validated by the caller's protocol layer)."""
        self._home = (lat_deg, lon_deg, alt_m)
        return self._result("")

    def set_home_here(self) -> CommandResult:
        """DO_SET_HOME param1 = 1: home where the vehicle is now."""
        e = self._est
        if e is None or not math.isfinite(e.origin_lat_deg):
            return self._result("set home: no position yet")
        lat, lon = FlatEarth(e.origin_lat_deg, e.origin_lon_deg).to_geodetic(e.pos_ned[0], e.pos_ned[1])
        return self.set_home(lat, lon, e.origin_alt_m - e.pos_ned[2])
