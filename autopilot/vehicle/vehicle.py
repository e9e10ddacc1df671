"""The vehicle (pure composition): estimator, commander, failsafe monitor, navigator, land detector, flight
controller, home, plans and the requests they answer. No I/O and no clock.

The I/O shell (``autopilot/app``) drives it through three kinds of entry points, and reads it only through
``snapshot()``:

* the control cycle: ``step(VehicleInputs) -> StepResult`` once per HIL_SENSOR; ``sensors_silent(age_s)`` when
  HIL_SENSOR stops;
* inputs that arrive between cycles: ``on_gps``, ``on_battery``, ``on_simulator_reset``, ``offboard_setpoint``,
  ``manual_input``, ``rc_input``, ``follow_target``;
* requests, each answered at once with a ``CommandResult`` (MAV_RESULT and the reason): ``vehicle.requests``
  (``requests.py``: arm, takeoff, modes, goto, orbit, plans, home, …).

Per cycle (docs/architecture.md §3.1): estimator → home → scripted flight → failsafe monitor (every 5th cycle,
50 Hz) → commander (once: failsafe decision, the mode a task asked for, auto-disarm) → navigator (the mode's
flight task, and the requests it makes, applied before it goes on) → land detector → flight controller →
actuator command. Everything it has to say goes through one event queue, in the order it happened.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import Final

from autopilot.commander import params as cparams
from autopilot.commander import calibration as cal
from autopilot.commander.checks import prearm_failures
from autopilot.commander.commander import Commander
from autopilot.commander.failsafe import FailsafeMonitor
from autopilot.commander.failsafe_policy import (geofence_cont_restricts, geofence_restricts, manual_control_lost,
                                                 offboard_loss_mode)
from autopilot.commander.stick_override import OverrideBits, StickMovement, overrides
from autopilot.commander.land_detector import LandDetector, LandDetectorParams
from autopilot.commander.modes import ModeInputs, cannot_run
from autopilot.commander.radio import RcFrame, SwitchAction
from autopilot.commander.radio import check_params as check_radio
from autopilot.commander.script import FlightScript, ScriptRequest
from autopilot.commander.service import GroundService
from autopilot.control import params as ctlparams
from autopilot.control import registry
from autopilot.control.model import VehicleModel
from autopilot.core.cycle import (
    ActuatorCommand,
    BaroSample,
    FailsafeInputs,
    FlightOutput,
    FlightSetpoint,
    ImuSample,
    MagSample,
    StepResult,
    VehicleEstimate,
    VehicleInputs,
)
from autopilot.core.events import EventQueue
from autopilot.core.params import ParamError, ParamStore
from autopilot.core.rotation import euler_from_quat, quat_from_euler, rotate_frd_to_ned
from autopilot.core.topics import (
    ActuatorLimits,
    BatteryState,
    CommandResult,
    GpsSample,
    ManualInput,
    Mode,
    OffboardSetpoint,
)
from autopilot.core.types import Event, Severity, Vec3
from autopilot.estimation import EstimatorParams
from autopilot.estimation.battery import NO_ESTIMATE, BatteryEstimator, battery_params, check_values
from autopilot.estimation.geomag import declination_deg
from autopilot.estimation.registry import StateEstimator, make_estimator
from autopilot.estimation.vibration import VibrationMonitor
from autopilot.navigation.follow_target import TargetEstimator, valid_global
from autopilot.navigation.navigator import Navigator, NavOutput
from autopilot.navigation.params import NavParams, check_rtl_type, nav_params
from autopilot.navigation.plan import ARM_DISARM_FORCE
from autopilot.navigation.tasks.base import ArmDisarm, SetHome, TaskContext, TaskRequest
from autopilot.vehicle.home import HomeFrame
from autopilot.vehicle.plans import PlanBook
from autopilot.vehicle.radio_input import RadioInput
from autopilot.vehicle.requests import VehicleRequests
from autopilot.vehicle.snapshot import VehicleSnapshot

FAILSAFE_DECIMATION: Final = 5  # failsafe monitor every 5th 250 Hz control step (50 Hz): +20 ms worst-case latency
ESTIMATOR: Final = "complementary"  # the estimator flown (autopilot.estimation.registry)
GF_SOURCE_GNSS: Final = 1  # GF_SOURCE: the breach check on the GNSS receiver's position, not the estimate
GNSS_FRESH_US: Final = 1_000_000  # [µs] with GF_SOURCE GNSS, an older (or no 3D) fix falls back to the estimate
MAX_TASK_PASSES: Final = 16  # a task's requests applied and the task updated again at most this often a cycle
_OFFBOARD: Final = Mode.OFFBOARD  # compared every cycle: a static, no enum lookup (docs/performance.md §2)
ZERO3 = (0.0, 0.0, 0.0)
BATTERY_SEEN_S: Final = 1.5  # [s] a battery is connected while its readings are this recent
REALIGN_STILL_RAD_S: Final = 0.05  # [rad/s] a calibrated vehicle is realigned once its rate is below this


class Vehicle:
    def __init__(self, model: VehicleModel, params: ParamStore, script: FlightScript | None = None) -> None:
        self.model = model
        self._params = params
        self._estimator: StateEstimator | None = None
        self._est: VehicleEstimate | None = None
        self._battery: BatteryState | None = None
        self._gps: GpsSample | None = None
        self._events = EventQueue()  # everything the vehicle will tell people, in order
        self._home = HomeFrame()
        self._commander = Commander(events=self._events)
        self._landed = LandDetector()
        self._controller = registry.entry(int(params["ATT_CTRL"])).name
        self._fc = registry.make_flight_controller(self._controller, model, params.values)
        self._navigator = Navigator(self._fc.trim_roll, self._fc.allocator.t_max0, params["MPC_XY_VEL_MAX"],
                                    params["POS_K"], params["POS_V_MAX"])
        self._plans = PlanBook(self._home, self._navigator, params, self._events)
        self._fence_reason = ""
        self._setpoint: FlightSetpoint | None = None
        self._flight: FlightOutput | None = None
        self._offboard: OffboardSetpoint | None = None
        self._offboard_needs_position = False
        self._manual: ManualInput | None = None
        self._sticks = StickMovement()
        self._radio = RadioInput()
        self._sensor_cal = cal.sensor_cal(params.values)
        self._realign = False  # a sensor calibration finished: the attitude starts over once the vehicle is still
        self._gcs_age_s: float | None = None  # [s, wall] since the last ground-station heartbeat (None: never)
        self._loop_p99_us: float | None = None  # [µs] --realtime: wake-up latency p99 (None: not judged)
        self._rt_refused = ""  # --realtime: the requests Linux refused
        self._board_failures: tuple[str, ...] = ()  # --board: the unhealthy chips, by name
        self._battery_seen_us: int | None = None  # [µs] the last power-monitor reading (a battery is connected)
        self._follow = TargetEstimator()  # the follow-me target
        self._imu: ImuSample | None = None
        self._mag: MagSample | None = None
        self._baro: BaroSample | None = None
        self._vibration = VibrationMonitor()
        self._service = GroundService(events=self._events)
        self._battery_est = BatteryEstimator(battery_params(params.values))
        self.battery_estimate = NO_ESTIMATE
        self._limits = ActuatorLimits(model.omega_max, model.tilt_max, self._fc.allocator.t_max0)
        self._time_us = -1
        self._failsafe = FailsafeMonitor(params.values)
        self._script = script
        self._n_steps = 0
        self._task_request: tuple[Mode, str] | None = None
        self._wants_air = False
        self._state = (False, self._commander.mode)  # (armed, mode) last reported
        self._in_cycle = False
        self._script_refusal = ""  # the last refusal of a scripted request said (not repeated)
        self._nav: NavParams = nav_params(params.values)
        self.requests = VehicleRequests(self, commander=self._commander, navigator=self._navigator,
                                        landed=self._landed, service=self._service, params=params, home=self._home,
                                        plans=self._plans, events=self._events)
        self._apply_params()
        params.on_change(self._param_changed)

    # ------------------------------------------------------------------ views
    @property
    def time_us(self) -> int:
        """[µs] time of the last control cycle (−1 before the first)."""
        return self._time_us

    @property
    def params(self) -> ParamStore:
        return self._params

    @property
    def in_cycle(self) -> bool:
        """Inside ``step``: a request made now is the cycle's own."""
        return self._in_cycle

    @property
    def nav(self) -> NavParams:
        """The navigation parameters in force (MIS_*, MPC_*, NAV_*, RTL_*, …)."""
        return self._nav

    def prearm_failures(self) -> list[str]:
        v = self._params.values
        require_gps = not v["COM_ARM_WO_GPS"]
        out = prearm_failures(self._est, self._battery, self._time_us, bat_min=v["COM_ARM_BAT_MIN"],
                              require_gps=require_gps, crashed=self._commander.terminated)
        if self._est is not None:  # the selected mode must be able to fly (PX4's mode check)
            covered = ("attitude", "height", "position") if require_gps else ("attitude", "height")
            lacking = cannot_run(self._commander.mode, self.mode_inputs(), covered)
            if lacking:
                out.append(f"{self._commander.mode.value} mode cannot fly: " + ", ".join(lacking))
        fence = self._plans.fence
        if fence is not None and fence.enabled and self._est is not None:
            ok, why = fence.home_inside()
            if not ok:
                out.append(f"home is outside the geofence ({why})")
            why = self._fence_check(self._est)
            if why:  # PX4: "Emergency geofence breach" denies arming (e.g. after a Land action outside)
                out.append(f"emergency geofence breach ({why})")
            if self._commander.mode is Mode.MISSION and geofence_restricts(v["GF_ACTION"]):
                why = self._plans.mission_fence_problem()
                if why:
                    out.append(f"mission leads outside the geofence ({why})")
        out.extend(self._cont_geofence_prearm())
        if int(v["NAV_DLL_ACT"]) and (self._gcs_age_s is None or self._gcs_age_s > v["COM_DL_LOSS_T"]):
            out.append(f"no connection to the ground station (NAV_DLL_ACT {int(v['NAV_DLL_ACT'])} needs one)")
        if self._rt_refused:
            out.append(f"real time not granted ({self._rt_refused})")
        out.extend(self._board_failures)
        jit = self._loop_p99_us
        if jit is not None and v["COM_JITTER_MAX"] > 0 and jit > v["COM_JITTER_MAX"]:
            out.append(f"control loop jitter: wake-up p99 {jit:.0f} us over COM_JITTER_MAX {v['COM_JITTER_MAX']:.0f} us")
        return out + cal.uncalibrated(v) + self._radio.prearm_failures()

    def _cont_geofence_prearm(self) -> list[str]:
        """PX4's contingency geofence at arming (GF_CONT_ACTION hold, return or land): denied within the margin,
        and in Mission mode for a mission that leads into it."""
        fence = self._plans.fence
        if fence is None or not fence.contingency_enabled or self._est is None \
                or not geofence_cont_restricts(self._params["GF_CONT_ACTION"]):
            return []
        out: list[str] = []
        p = self._est.pos_ned
        why = fence.contingency_breach(p[0], p[1])
        if why:
            out.append(f"vehicle is outside the contingency geofence ({why})")
        if self._commander.mode is Mode.MISSION:
            why = self._plans.mission_cont_problem()
            if why:
                out.append(f"mission leads outside the contingency geofence ({why})")
        return out

    def set_board_failures(self, failures: tuple[str, ...]) -> None:
        """--board: each unhealthy chip by name ("imu icm42688p: no answer"), for the arming check."""
        self._board_failures = failures

    def set_loop_timing(self, latency_p99_us: float | None, refused: str) -> None:
        """With --realtime: the loop's wake-up latency p99 [µs] over the last 10 s (None: no cycle yet) and what
        of the real-time requests was refused ("" none), for the arming check (docs/hardware.md §4)."""
        self._loop_p99_us = latency_p99_us
        self._rt_refused = refused

    def home_ned(self) -> Vec3:
        """[m] home in the local frame (the origin until home is known)."""
        return self._home.home_ned()

    def snapshot(self) -> VehicleSnapshot:
        c, clip, fence = self._commander, self._vibration.clipping, self._plans.fence
        return VehicleSnapshot(
            time_us=self._time_us, estimate=self._est, armed=c.armed, mode=c.mode, landed=self._landed.landed,
            crashed=c.terminated, home=self._home.home, battery=self._battery, gps=self._gps,
            setpoint=self._setpoint, flight=self._flight if c.armed else None, controller=self._controller,
            controller_faults=self._fc.faults, prearm_failures=tuple(self.prearm_failures()), failsafe=c.failsafe,
            mission=self._navigator.mission_status(c.mode), manual=self._manual, home_ned=self.home_ned(),
            fence_enabled=fence is not None and fence.enabled, fence_breach=self._fence_reason,
            maybe_landed=self._landed.maybe_landed, wants_air=self._wants_air, imu=self._imu, mag=self._mag,
            baro=self._baro, vibration=self._vibration.levels, clipping=(clip[0], clip[1], clip[2]),
            wind_ned=self._wind_ned(), limits=self._limits, battery_est=self.battery_estimate,
            battery_cells=int(self._params["BAT1_N_CELLS"]), rc=self._radio.last,
            target_ned=self._navigator.target_ned() if c.armed else None)

    def _wind_ned(self) -> Vec3 | None:
        """[m/s] wind from the velocity loop's integral: in steady flight the integral a_i [m/s², NED] holds the
        drag −k (v − w) off, so w = v − a_i / k with k = EKF2_MCOEF (the airframe's linear drag per unit mass).
        None while landed, disarmed or without a velocity estimate (the integral then means nothing)."""
        e, k = self._est, self._params["EKF2_MCOEF"]
        if e is None or self._landed.landed or not self._commander.armed or not e.health.position_ok or k <= 0.0:
            return None
        a = self._fc.position.integral_ned
        return (e.vel_ned[0] - a[0] / k, e.vel_ned[1] - a[1] / k, 0.0)

    def take_state_change(self) -> bool:
        """Whether arming or the mode changed since the last call (a HEARTBEAT is then due at once)."""
        now = (self._commander.armed, self._commander.mode)
        changed, self._state = now != self._state, now
        return changed

    # ------------------------------------------------------------------ parameters
    def check_param(self, name: str, value: float) -> float:
        """Validate one PARAM_SET against its range and the cross-parameter stability rules (ParamError)."""
        v = self._params.check(name, value, armed=self._commander.armed)
        trial = dict(self._params.values)
        trial[name] = v
        try:
            ctlparams.check(trial, self.model.tau_motor)
            check_values(trial["BAT1_N_CELLS"], trial["BAT1_V_EMPTY"], trial["BAT1_V_CHARGED"])
            if name == "RTL_TYPE":
                check_rtl_type(v)
            if name.startswith(("RC", "COM_FLTMODE")):
                check_radio(trial)
        except ValueError as e:
            raise ParamError(f"{name}={value:g}: {e}") from None
        return v

    def set_param(self, name: str, value: float) -> float:
        """Validate and store one parameter (ParamError with the reason when refused); returns the stored value."""
        return self._params.set(name, self.check_param(name, value))

    def _apply_params(self) -> None:
        v = self._params.values
        self._battery_est.configure(battery_params(v))
        self._commander.configure(cparams.commander_params(v))
        self._landed.configure(LandDetectorParams(z_vel_max=v["LNDMC_Z_VEL_MAX"], trig_time_s=v["LNDMC_TRIG_TIME"]))
        self._failsafe.configure(v)
        self._radio.configure(v)
        self._sensor_cal = cal.sensor_cal(v)
        self._nav = nav_params(v)
        self._navigator.set_limits(v["MPC_XY_VEL_MAX"], v["POS_K"], v["POS_V_MAX"])

    def _param_changed(self, name: str, value: float) -> None:
        self._apply_params()
        if name == "ATT_CTRL":  # another law (only while disarmed): a new controller
            self._controller = registry.entry(int(value)).name
            self._fc = registry.make_flight_controller(self._controller, self.model, self._params.values)
        elif name in ctlparams.NAMES:
            registry.retune(self._fc, self._controller, self._params.values)  # in flight: state carries over
        if name.startswith("GF_"):
            self._plans.rebuild_fence()

    # ------------------------------------------------------------------ inputs between cycles
    def on_gps(self, s: GpsSample) -> tuple[Event, ...]:
        self._gps = s
        out: tuple[Event, ...] = ()
        if self._estimator is None and s.fix_type >= 3:
            decl = declination_deg(s.lat_deg, s.lon_deg)
            self._estimator = make_estimator(ESTIMATOR, EstimatorParams(
                mag_declination_deg=decl, gravity=self.model.gravity, hgt_ref=int(self._params["EKF2_HGT_REF"])))
            out = (Event(s.time_us, Severity.INFO, f"estimator started, declination {decl:.1f} deg"),)
        if self._estimator is not None:
            self._estimator.push_gps(s)
        return out

    def on_battery(self, b: BatteryState) -> None:
        """A power-monitor reading: the onboard estimator turns voltage and current into the state of charge (the
        reading's own ``remaining``, the simulator's truth, is never used)."""
        self._battery_seen_us = b.time_us
        e = self._battery_est.update(b.voltage_v, b.current_a, b.time_us, armed=self._commander.armed)
        self.battery_estimate = e
        self._navigator.set_battery_time(e.time_remaining_s)
        if e.remaining == e.remaining:
            self._battery = BatteryState(e.voltage_v, e.current_a, e.remaining, e.time_us)

    def on_simulator_reset(self) -> tuple[Event, ...]:
        """The simulator reset its world (HIL_SENSOR bit 31): restart the estimator and disarm; arming needs the
        estimator healthy again."""
        if self._estimator is not None:
            self._estimator.reset()
        self._est = None
        self._home.reset()
        self._plans.reset()
        self._commander.reset()
        self._landed.reset()
        self._battery_est.reset()
        return (Event(max(self._time_us, 0), Severity.WARNING, "simulator reset: estimator restarted, disarmed"),)

    def offboard_setpoint(self, sp: OffboardSetpoint, needs_position: bool) -> None:
        """One setpoint of an offboard stream, resolved to local NED, stamped with vehicle time (its arrivals are the
        proof of life); ``needs_position``: a trajectory setpoint (it needs a position estimate)."""
        self._offboard = sp
        self._offboard_needs_position = needs_position

    def manual_input(self, inp: ManualInput) -> None:
        """The pilot's sticks (MAVLink senders already arbitrated among themselves), flown if COM_RC_IN_MODE
        selects their source."""
        if self._radio.select(inp):
            self._manual = inp

    def rc_input(self, frame: RcFrame) -> None:
        """One RC receiver frame: its sticks offered as manual input, its switches acted on (commander/radio.py)."""
        inp, actions = self._radio.frame(frame)
        if inp is not None:
            self.manual_input(inp)
        self._in_cycle = True  # what the switches ask is said, and the state change sent, by the next cycle
        try:
            for a in actions:
                self._switch(a)
        finally:
            self._in_cycle = False

    @property
    def radio(self) -> RadioInput:
        return self._radio

    def _switch(self, a: SwitchAction) -> None:
        c, rq, say = self._commander, self.requests, self._events.say
        airborne = c.armed and not self._landed.landed
        if a.kind == "kill":
            say("Kill-switch engaged", Severity.CRITICAL if airborne else Severity.INFO)
        elif a.kind == "unkill":
            say("Kill-switch disengaged")
        elif a.kind == "arm" or (a.kind == "toggle_arm" and not c.armed):
            r = rq.arm(False)
            if r.result != 0:
                say(f"arm switch: {r.reason}", Severity.WARNING)
        elif a.kind in ("disarm", "toggle_arm"):
            if airborne and c.mode is not Mode.STABILIZED:  # PX4: in the air only in a manual-thrust mode
                say("arm switch: disarm refused: vehicle is in the air", Severity.WARNING)
            else:
                rq.disarm(force=airborne)
        elif a.mode is not None:
            r = rq.set_mode(a.mode)
            if r.result != 0:
                say(f"mode switch (slot {a.slot}): {r.reason}", Severity.WARNING)

    def follow_target(self, lat_deg: float, lon_deg: float, alt_amsl_m: float, vel_ned: Vec3) -> None:
        """A FOLLOW_TARGET report (position [deg, deg, m AMSL], velocity [m/s] NED, NaN: unknown) into the target
        estimator; a report without a valid position or a jump is refused with a warning (navigation/
        follow_target.py)."""
        p = self._home.to_ned(lat_deg, lon_deg, alt_amsl_m) if valid_global(lat_deg, lon_deg, alt_amsl_m) else None
        why = self._follow.report(p, vel_ned, max(self._time_us, 0))
        if why and self._follow.refused == 1:  # once per run of refusals
            self._events.say(why, Severity.WARNING)

    def battery_connected(self) -> bool:
        """A power-monitor reading within the last BATTERY_SEEN_S (BATTERY_STATUS comes at 2 Hz)."""
        return self._fresh(self._battery_seen_us, BATTERY_SEEN_S)

    def _fresh(self, t_us: int | None, timeout_s: float) -> bool:
        return t_us is not None and self._time_us - t_us <= timeout_s * 1e6

    # ------------------------------------------------------------------ the control cycle
    def step(self, inp: VehicleInputs) -> StepResult:
        """One control cycle at inp.imu.time_us."""
        self._in_cycle = True
        try:
            return self._cycle(inp)
        finally:
            self._in_cycle = False

    def _cycle(self, inp: VehicleInputs) -> StepResult:
        t_us = inp.imu.time_us
        self._time_us = t_us
        e = self._estimator
        if e is None:
            return StepResult(ActuatorCommand(t_us, ZERO3, 0.0, False), self._events.take(t_us),
                              self.take_state_change())
        imu, mag = self._corrected(inp.imu, inp.mag)  # CAL_*: the sensors' own calibration
        self._gcs_age_s = inp.gcs_age_s
        self._service.on_battery(t_us, self.battery_connected())
        self._service.on_imu(inp.imu, imu.accel_frd)  # calibrations average the raw sensor
        self._service.on_six_side(inp.imu, inp.mag, inp.dt_s)
        self._apply_calibration()
        if self._realign and max(abs(w) for w in imu.gyro_frd) < REALIGN_STILL_RAD_S and not self._service.busy:
            self._realign = False
            e.realign()
            self._events.say("estimator: attitude realigned after the calibration")
        imu, mag = self._on_board(imu, mag)
        e.push_imu(imu)
        self._imu = imu
        self._vibration.update(imu.accel_frd, inp.dt_s)
        if mag is not None:
            e.push_mag(mag)
            self._mag = mag
        if inp.baro is not None:
            e.push_baro(inp.baro)
            self._baro = inp.baro
        est = self._est = e.estimate(t_us)
        if self._home.update(est):
            self._plans.on_home_changed()
        self._run_script(t_us)
        cmdr = self._commander
        if self._radio.kill_disarm_due(t_us, cmdr.armed):
            cmdr.disarm(True, force=True)
            self._events.say(f"disarmed: kill switch engaged for {self._params['COM_KILL_DISARM']:g} s")
        self._n_steps += 1
        decision = None
        if self._n_steps % FAILSAFE_DECIMATION == 0:  # the monitor runs at 50 Hz, like PX4's commander
            decision = self._failsafe.update(self._failsafe_inputs(t_us, est, inp.gcs_age_s))
        manual = self._manual if self._fresh(self._manual and self._manual.time_us,
                                             self._params["COM_RC_LOSS_T"]) else None
        request = self._task_request or self._offboard_fallback() or self._stick_override(manual, est)
        self._task_request = None
        cmdr.update(t_us, self.mode_inputs(), decision, request, self._landed.touchdown_us)
        home = self.home_ned()
        ctx = TaskContext(t_us, max(inp.dt_s, 1e-4), est, self._landed.landed, home, self._nav, manual,
                          self._offboard if self._offboard_fresh() else None,
                          self._follow.target(self._time_us))
        nav = self._fly_task(ctx)
        self._task_request = nav.next_mode
        for text in nav.events:
            self._events.say(text)
        self._wants_air = nav.wants_air
        nsp = nav.setpoint  # a descent by velocity (no height target) tells the land detector to look for contact
        descent = nsp.vel_ned[2] if nsp is not None and nsp.pos_ned[2] != nsp.pos_ned[2] else 0.0
        verdict = self._landed.update(t_us, est, home[2] - est.pos_ned[2], nav.wants_air and cmdr.armed, descent)
        if verdict:
            self._events.say(verdict)
        sp = nav.setpoint if nav.setpoint is not None else FlightSetpoint(pos_ned=est.pos_ned, yaw=ctx.yaw)
        self._setpoint = sp
        act = self._control(t_us, est, sp, nav.wants_air, inp.dt_s)
        return StepResult(act, self._events.take(t_us), self.take_state_change())

    def _fly_task(self, ctx: TaskContext) -> NavOutput:
        """The navigator's cycle; a task's requests are applied and the task updated again, in this cycle."""
        cmdr = self._commander
        nav = self._navigator.update(ctx, cmdr.mode, cmdr.armed)
        passes = 1
        while nav.requests and passes < MAX_TASK_PASSES:
            for text in nav.events:
                self._events.say(text)
            for r in nav.requests:
                self._apply_task_request(r)
            nav = self._navigator.update(ctx, cmdr.mode, cmdr.armed)
            passes += 1
        if nav.requests:  # a task that only asks: held here this cycle, said once a cycle
            self._events.say("navigation: a flight task keeps asking without flying; holding", Severity.WARNING)
        return nav

    def _apply_task_request(self, r: TaskRequest) -> None:
        if isinstance(r, SetHome):
            res = self.requests.set_home_from_item(r.item)
            self._events.say("mission: home set" if res.result == 0 else f"mission: {res.reason}")
        elif isinstance(r, ArmDisarm):
            force = r.item.param2 == ARM_DISARM_FORCE
            res = self.requests.arm(force) if r.item.param1 == 1.0 else self.requests.disarm(force)
            if res.result != 0:
                self._events.say(f"mission item {r.item.seq}: {res.reason}", Severity.WARNING)

    def _corrected(self, imu: ImuSample, mag: MagSample | None) -> tuple[ImuSample, MagSample | None]:
        """The sensors' calibration (CAL_ACC0_*, CAL_GYRO0_*, CAL_MAG0_*) applied to raw samples."""
        c = self._sensor_cal
        if c.identity:
            return imu, mag
        a, g = cal.correct_imu(c, imu.accel_frd, imu.gyro_frd)
        return ImuSample(imu.time_us, a, g), (MagSample(mag.time_us, cal.correct_mag(c, mag.field_frd_gauss))
                                             if mag is not None else None)

    def _on_board(self, imu: ImuSample, mag: MagSample | None) -> tuple[ImuSample, MagSample | None]:
        """Take the board's mounting (SENS_BOARD_X_OFF / _Y_OFF) out of the IMU and magnetometer samples."""
        v = self._params.values
        r, p = v["SENS_BOARD_X_OFF"], v["SENS_BOARD_Y_OFF"]
        if r == 0.0 and p == 0.0:
            return imu, mag
        q = quat_from_euler(math.radians(r), math.radians(p), 0.0)  # body → board
        imu = ImuSample(imu.time_us, rotate_frd_to_ned(q, imu.accel_frd), rotate_frd_to_ned(q, imu.gyro_frd))
        if mag is not None:
            mag = MagSample(mag.time_us, rotate_frd_to_ned(q, mag.field_frd_gauss))
        return imu, mag

    def _apply_calibration(self) -> None:
        """A calibration the ground service finished: the gyro bias to the estimator, the level offsets to the
        board parameters."""
        r = self._service.take_result()
        if r is None:
            return
        p = self._params
        if r.kind == "gyro":
            for axis, b in zip("XYZ", r.gyro_bias_frd):
                p.set(f"CAL_GYRO0_{axis}OFF", b)
            p.set("CAL_GYRO0_ID", cal.GYRO_DEVICE_ID)
            if self._estimator is not None:  # the offsets now come out of every sample: the estimate starts at 0
                self._estimator.set_gyro_bias((0.0, 0.0, 0.0))
            self._events.say("[cal] gyro bias {:+.4f} {:+.4f} {:+.4f} rad/s".format(*r.gyro_bias_frd))
        elif r.kind == "accel" and r.accel is not None:
            for axis, o, k in zip("XYZ", r.accel.offset, r.accel.scale):
                p.set(f"CAL_ACC0_{axis}OFF", o)
                p.set(f"CAL_ACC0_{axis}SCALE", k)
            p.set("CAL_ACC0_ID", cal.ACCEL_DEVICE_ID)
            self._events.say("[cal] accel offsets {:+.3f} {:+.3f} {:+.3f} m/s^2".format(*r.accel.offset))
        elif r.kind == "mag" and r.mag is not None:
            w = r.mag.matrix
            for axis, o in zip("XYZ", r.mag.offset):
                p.set(f"CAL_MAG0_{axis}OFF", o)
            for name, val in (("XSCALE", w[0][0]), ("YSCALE", w[1][1]), ("ZSCALE", w[2][2]), ("XODIAG", w[0][1]),
                              ("YODIAG", w[0][2]), ("ZODIAG", w[1][2])):
                p.set(f"CAL_MAG0_{name}", val)
            p.set("CAL_MAG0_ID", cal.MAG_DEVICE_ID)
            self._events.say(f"[cal] mag offsets {r.mag.offset[0]:+.3f} {r.mag.offset[1]:+.3f} "
                             f"{r.mag.offset[2]:+.3f} gauss, fit residual {100 * r.mag.residual:.1f} %")

        elif r.kind == "level":
            roll, pitch = (math.degrees(a) for a in r.board_roll_pitch)
            self._params.set("SENS_BOARD_X_OFF", max(-45.0, min(45.0, roll)))
            self._params.set("SENS_BOARD_Y_OFF", max(-45.0, min(45.0, pitch)))
            self._events.say(f"[cal] level: board offsets roll {roll:+.2f} deg, pitch {pitch:+.2f} deg")
        if r.kind in ("accel", "mag", "level"):
            self._realign = True

    def _control(self, t_us: int, est: VehicleEstimate, sp: FlightSetpoint, wants_air: bool,
                 dt_s: float) -> ActuatorCommand:
        c = self._commander
        if self._radio.killed:  # the kill switch: every output at its disarmed value, this cycle (PX4's lockdown)
            self._fc.reset()
            self._flight = None
            self._service.stop_outputs()  # a motor or servo test too
            return ActuatorCommand(t_us, ZERO3, 0.0, c.armed)
        if not c.armed:
            self._fc.reset()
            self._flight = None
            out = self._service.output(t_us)
            if out is not None:  # a motor or servo test: outputs live, the vehicle stays disarmed
                f0, f1, f2 = (0.0 if math.isnan(f) else f * self.model.omega_max for f in out.rotor_fraction)
                return ActuatorCommand(t_us, (f0, f1, f2), out.servo * self.model.tilt_max, True)
            return ActuatorCommand(t_us, ZERO3, 0.0, False)
        self._service.cancel()
        landed = self._landed.landed
        if landed and not wants_air:  # armed on the ground: spin at idle, no control
            self._fc.reset()
            self._flight = None
            idle = self.model.omega_max * c.p.idle_fraction
            return ActuatorCommand(t_us, (idle, idle, idle), 0.0, True)
        if landed or self._landed.maybe_landed:
            self._fc.hold_on_ground()  # lifting off or touching down: nothing winds up against the ground
        fo = self._flight = self._fc.update(est, sp, max(dt_s, 1e-4))
        return ActuatorCommand(t_us, fo.rotor_speed_cmd, fo.tilt_cmd, True)

    def mode_inputs(self) -> ModeInputs:
        e = self._est
        h = e.health if e is not None else None
        sticks = self._manual
        manual = sticks is not None and self._fresh(sticks.time_us, self._params["COM_RC_LOSS_T"])
        # PX4's throttle stick runs -1 (down) .. 1 (up); MANUAL_CONTROL's z here 0 .. 1
        throttle_low = (sticks is not None and manual
                        and 2.0 * sticks.throttle - 1.0 < self._params["COM_MAN_THR_MIN"])
        return ModeInputs(
            armed=self._commander.armed, landed=self._landed.landed, attitude_ok=bool(h and h.attitude_ok),
            height_ok=bool(h and h.height_ok), position_ok=bool(h and h.position_ok),
            home=self._home.home is not None, mission=bool(self._plans.plan(0).items),
            offboard=self._offboard_fresh(), offboard_position=self._offboard_needs_position,
            manual=manual, terminated=self._commander.terminated,
            throttle_low=throttle_low)

    def _offboard_fresh(self) -> bool:
        o = self._offboard
        return o is not None and self._fresh(o.time_us, self._params["COM_OF_LOSS_T"])

    def _offboard_fallback(self) -> tuple[Mode, str] | None:
        """OFFBOARD with the stream silent for COM_OF_LOSS_T → COM_OBL_RC_ACT (manual fallbacks need sticks,
        else Hold, as PX4 degrades them)."""
        if self._commander.mode is not _OFFBOARD or self._offboard_fresh():
            return None
        mode = offboard_loss_mode(int(self._params["COM_OBL_RC_ACT"]), self.mode_inputs().manual)
        if mode is None:
            self._commander.terminate("offboard lost")
            return None
        return mode, "offboard setpoints lost"

    def _stick_override(self, manual: ManualInput | None, est: VehicleEstimate) -> tuple[Mode, str] | None:
        """Sticks moved in an automatic mode (or offboard) while airborne: Position mode, or Altitude mode without
        a position (COM_RC_OVERRIDE, COM_RC_STICK_OV; commander/stick_override.py)."""
        p = self._params
        bits = int(p["COM_RC_OVERRIDE"])
        moved = self._sticks.update(manual, 0.01 * p["COM_RC_STICK_OV"], not bits & OverrideBits.IGNORE_THROTTLE)
        cmdr = self._commander
        if not overrides(cmdr.mode, cmdr.armed and not self._landed.landed, moved, bits):
            return None
        return (Mode.POSCTL if est.health.position_ok else Mode.ALTCTL), "pilot took over using sticks"

    def _failsafe_inputs(self, t_us: int, est: VehicleEstimate, gcs_age_s: float | None) -> FailsafeInputs:
        cmdr = self._commander
        roll, pitch, _ = euler_from_quat(est.q_ned_frd)
        w = est.omega_frd
        b = self._battery
        airborne = cmdr.armed and not self._landed.landed
        self._fence_reason = self._fence_check(est) if airborne else ""
        fence = self._plans.fence
        cont = fence.contingency_breach(est.pos_ned[0], est.pos_ned[1]) if airborne and fence is not None else ""
        manual_lost = manual_control_lost(cmdr.mode, self.mode_inputs().manual, self._manual is not None,
                                          int(self._params["COM_RCL_EXCEPT"]))
        h = est.health
        return FailsafeInputs(
            t_s=t_us * 1e-6, armed=cmdr.armed, airborne=airborne, position_invalid=not h.position_ok,
            estimator_invalid=not (h.attitude_ok and h.height_ok), gcs_age_s=gcs_age_s,
            battery_remaining=b.remaining if b is not None else None, tilt_rad=max(abs(roll), abs(pitch)),
            rate_rad_s=math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]), geofence_breach=self._fence_reason,
            manual_control_lost=manual_lost, geofence_cont_breach=cont)

    def _fence_check(self, est: VehicleEstimate) -> str:
        """The emergency geofence reason when the vehicle is outside the fence now, "" otherwise. As PX4 (2026, whose
        pre-emptive GF_PREDICT is gone): the breach is of the position itself, the estimate's or (GF_SOURCE 1) the
        GNSS receiver's while it has a fresh 3D fix; GF_ACTION then acts where the vehicle is, past the fence by
        its braking distance. Stopping before the fence is the contingency geofence's job (GF_CONT_H_MARGIN)."""
        f = self._plans.fence
        if f is None or not f.enabled:
            return ""
        home = self.home_ned()
        n, e, d = est.pos_ned
        g = self._gps
        if int(self._params["GF_SOURCE"]) == GF_SOURCE_GNSS and g is not None and g.fix_type >= 3 \
                and self._time_us - g.time_us <= GNSS_FRESH_US:
            n, e, d = self._home.to_ned(g.lat_deg, g.lon_deg, g.alt_m)
        ok, why = f.contains(n, e, home[2] - d)
        return "" if ok else why

    def _run_script(self, t_us: int) -> None:
        s = self._script
        if s is None or self._est is None:
            return
        req = s.next_request(t_us, lambda: not self.prearm_failures(), self._commander.mode)
        sp = s.offboard_setpoint(t_us) if s.offboard is not None else None
        if sp is not None:  # streamed every step, as a ground station's offboard script would (before the switch too)
            self.offboard_setpoint(sp, needs_position=True)
        rq = self.requests
        if req is ScriptRequest.ARM_AND_TAKEOFF:
            r = rq.arm(False)
            if r.result == 0:
                r = rq.takeoff(s.takeoff_alt_m)
            s.done(req, t_us, self._script_said(r))
        elif req is ScriptRequest.ARM_AND_MISSION:
            s.done(req, t_us, self._script_said(rq.mission_start(0)))
        elif req in (ScriptRequest.LAND, ScriptRequest.RTL, ScriptRequest.HOLD, ScriptRequest.OFFBOARD):
            mode = {ScriptRequest.LAND: Mode.LAND, ScriptRequest.RTL: Mode.RTL, ScriptRequest.HOLD: Mode.HOLD,
                    ScriptRequest.OFFBOARD: Mode.OFFBOARD}[req]
            s.done(req, t_us, self._script_said(rq.set_mode(mode)))

    def _script_said(self, r: CommandResult) -> bool:
        """Whether the scripted flight's request was accepted; a refusal is said (once while it repeats), as a
        ground station would be told."""
        if r.result != 0 and r.reason and r.reason != self._script_refusal:
            self._events.say(f"scripted flight: {r.reason}", Severity.WARNING)
        self._script_refusal = r.reason if r.result != 0 else ""
        return r.result == 0

    def sensors_silent(self, age_s: float) -> StepResult | None:
        """HIL_SENSOR (the loop's clock) has been silent for age_s [s] of wall time: after COM_SENS_LOSS_T while
        armed, cut the motors (disarm) and return the command to send at once; None when nothing is to be done."""
        c = self._commander
        if not c.armed or age_s < self._params["COM_SENS_LOSS_T"]:
            return None
        c.cut_motors()
        self._events.say("failsafe: sensor stream lost, motors cut", Severity.CRITICAL)
        t = max(self._time_us, 0)
        return StepResult(ActuatorCommand(t, ZERO3, 0.0, False), self._events.take(t), self.take_state_change())
