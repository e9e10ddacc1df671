"""The vehicle's requests (pure): what commands, plan transfers, scripted flights and flight tasks ask of the vehicle,
each answered at once with a ``CommandResult`` (MAV_RESULT and the reason a person can act on).

``VehicleRequests`` is composed into the vehicle (``vehicle.requests``) with its collaborators declared in its
constructor: the commander and the navigator (changed only through their named calls), the land detector, the
ground service, the parameters, home and the plans, the event queue, and a narrow view of the vehicle itself
(time, pre-arm checks, mode requirements, whether the cycle is running).

Result rule (docs/mavlink.md §6): bad parameters → DENIED; valid but not now (checks, state) →
TEMPORARILY_REJECTED; FAILED where PX4 uses it (a mission item that does not exist). Positions arrive as WGS84 and
are mapped into the local frame here; altitudes are AMSL unless a name says otherwise. A request made by the cycle
itself (a scripted flight, a mission's DO_SET_HOME) leaves its events and its state change to the cycle's
StepResult.
"""
from __future__ import annotations

import math
from typing import Protocol

from autopilot.commander.commander import Commander
from autopilot.commander.failsafe_policy import geofence_cont_restricts, geofence_restricts
from autopilot.commander.land_detector import LandDetector
from autopilot.commander.modes import ModeInputs
from autopilot.commander.service import GroundService
from autopilot.core.events import EventQueue
from autopilot.core.params import ParamStore
from autopilot.core.rotation import euler_from_quat, wrap_pi
from autopilot.core.topics import CommandResult, MissionItem, Mode, Plan
from autopilot.core.types import Result, Severity
from autopilot.navigation.navigator import Navigator, OrbitRequest
from autopilot.navigation.params import NavParams
from autopilot.navigation.plan import item_position
from autopilot.vehicle.home import HomeFrame
from autopilot.vehicle.plans import PlanBook


class VehicleView(Protocol):
    """What the requests read of the vehicle that composes them."""

    @property
    def time_us(self) -> int: ...

    @property
    def in_cycle(self) -> bool: ...

    @property
    def nav(self) -> NavParams: ...

    def prearm_failures(self) -> list[str]: ...

    def mode_inputs(self) -> ModeInputs: ...

    def take_state_change(self) -> bool: ...


class VehicleRequests:
    def __init__(self, vehicle: VehicleView, *, commander: Commander, navigator: Navigator, landed: LandDetector,
                 service: GroundService, params: ParamStore, home: HomeFrame, plans: PlanBook,
                 events: EventQueue) -> None:
        self._vehicle = vehicle
        self._commander = commander
        self._navigator = navigator
        self._landed = landed
        self._service = service
        self._params = params
        self._home = home
        self._plans = plans
        self._events = events

    # ------------------------------------------------------------------ helpers
    def _result(self, why: str, refused: int = Result.TEMPORARILY_REJECTED) -> CommandResult:
        code = refused if why else Result.ACCEPTED
        v = self._vehicle
        if v.in_cycle:  # asked by the cycle itself: its events and the state change belong to the cycle's result
            return CommandResult(code, why)
        return CommandResult(code, why, self._events.take(v.time_us), v.take_state_change())

    def _flying(self) -> bool:
        return self._commander.armed and not self._landed.landed

    # ------------------------------------------------------------------ arming and modes
    def arm(self, force: bool) -> CommandResult:
        if self._commander.armed:
            return self._result("")
        if self._home.est is None:  # what is missing, by name (a board's chip that does not answer, for one)
            return self._result("Arming denied: " + "; ".join(self._vehicle.prearm_failures()))
        if self._service.busy:
            return self._result(f"Arming denied: {self._service.busy} in progress")
        checks = [] if force else self._vehicle.prearm_failures()
        return self._result(self._commander.arm(self._vehicle.time_us, checks, force=force))

    def disarm(self, force: bool) -> CommandResult:
        return self._result(self._commander.disarm(self._landed.landed, force=force))

    def takeoff(self, altitude: float | None, at_least_minimum: bool = False) -> CommandResult:
        """NAV_TAKEOFF to ``altitude`` [m above home]: None takes MIS_TAKEOFF_ALT; with ``at_least_minimum`` (an
        AMSL request, as PX4 reads it) a lower one is raised to MIS_TAKEOFF_ALT, with a word."""
        nav = self._vehicle.nav
        alt = nav.takeoff_alt if altitude is None else altitude
        if at_least_minimum and alt < nav.takeoff_alt:
            self._events.say(f"takeoff: {alt:g} m above home is below MIS_TAKEOFF_ALT, using the minimum takeoff "
                             f"altitude {nav.takeoff_alt:g} m", Severity.WARNING)
            alt = nav.takeoff_alt
        c = self._commander
        if not math.isfinite(alt) or alt <= 0.0:
            return self._result(f"takeoff refused: altitude {alt:g} m must be above home", Result.DENIED)
        top = self._params["GF_MAX_VER_DIST"]
        if top > 0.0 and alt > top:
            return self._result(f"takeoff refused: {alt:g} m is above GF_MAX_VER_DIST {top:g} m", Result.DENIED)
        if not c.armed:
            return self._result("takeoff refused: vehicle is disarmed")
        if not self._landed.landed and c.mode is not Mode.TAKEOFF:
            return self._result(f"takeoff refused: already flying in {c.mode.value}")
        self._navigator.request_takeoff(alt)
        return self.set_mode(Mode.TAKEOFF)

    def set_mode(self, mode: Mode) -> CommandResult:
        if mode is Mode.ORBIT and self._navigator.orbit is None:
            return self._result("orbit refused: start it with MAV_CMD_DO_ORBIT", Result.DENIED)
        if mode is Mode.GOTO and self._commander.mode is not Mode.GOTO:
            return self._result("goto refused: start it with MAV_CMD_DO_REPOSITION (change-mode flag)",
                                Result.DENIED)
        if mode is Mode.MISSION and self._commander.armed and self._commander.mode is not Mode.MISSION:
            why = self._mission_cont_refusal()
            if why:
                return self._result(why)
        return self._result(self._commander.request_mode(mode, self._vehicle.mode_inputs()))

    def _cont_restricts(self) -> bool:
        """The contingency geofence is in force and GF_CONT_ACTION keeps missions and targets out of its margin."""
        f = self._plans.fence
        return f is not None and f.contingency_enabled and geofence_cont_restricts(self._params["GF_CONT_ACTION"])

    def _fence_restricts(self) -> bool:
        """A geofence is in force and GF_ACTION keeps missions and targets inside it (PX4: not none or warning)."""
        f = self._plans.fence
        return f is not None and f.enabled and geofence_restricts(self._params["GF_ACTION"])

    def _mission_cont_refusal(self) -> str:
        """Why the mission may not be started: it leaves the geofence or leads into the contingency geofence
        margin ("" = it may)."""
        why = self._plans.mission_fence_problem() if self._fence_restricts() else ""
        if why:
            return f"mission refused: it leads outside the geofence ({why})"
        why = self._plans.mission_cont_problem() if self._cont_restricts() else ""
        return f"mission refused: it leads outside the contingency geofence ({why})" if why else ""

    def terminate(self) -> CommandResult:
        """DO_FLIGHTTERMINATION: motors off now, final (PX4 denies it while disarmed)."""
        if not self._commander.armed:
            return self._result("flight termination refused: vehicle is disarmed", Result.DENIED)
        self._commander.terminate("MAV_CMD_DO_FLIGHTTERMINATION")
        return self._result("")

    # ------------------------------------------------------------------ home
    def set_home(self, lat_deg: float, lon_deg: float, alt_m: float) -> CommandResult:
        """DO_SET_HOME with a location (validated by the protocol layer): RTL and the geofence follow it."""
        self._home.set(lat_deg, lon_deg, alt_m)
        self._plans.on_home_changed()
        self._events.say(f"home set to {lat_deg:.7f}, {lon_deg:.7f}, {alt_m:.1f} m")
        return self._result("")

    def set_home_here(self) -> CommandResult:
        """DO_SET_HOME param1 = 1: home where the vehicle is now."""
        here = self._home.here()
        if here is None:
            return self._result("set home: no position yet")
        return self.set_home(*here)

    def set_home_from_item(self, it: MissionItem) -> CommandResult:
        """A mission's DO_SET_HOME item (param1 = 1: where the vehicle is, else the item's location)."""
        if it.param1 == 1:
            return self.set_home_here()
        lat, lon, alt = item_position(it, self._home.home_alt())
        return self.set_home(lat, lon, alt)

    # ------------------------------------------------------------------ navigation commands
    def reposition(self, lat_deg: float, lon_deg: float, alt_amsl_m: float, speed: float, yaw_rad: float,
                   change_mode: bool) -> CommandResult:
        """DO_REPOSITION (MAVSDK goto_location): NaN lat/lon/alt keep the current ones. A target outside the geofence
        (GF_ACTION hold, return, terminate or land) or within the contingency margin (GF_CONT_ACTION hold, return or
        land) is acknowledged and ignored with a STATUSTEXT, as PX4's Navigator does. As PX4's multicopter (docs/mavlink.md, Goto mode): with
        ``change_mode`` and a position the vehicle switches to GOTO, flies there at ``speed`` [m/s] (≤ 0:
        MPC_XY_CRUISE) and holds; in GOTO a new target replaces the old; in HOLD without ``change_mode`` (or with it
        and only an altitude) HOLD flies there itself and stays HOLD."""
        e = self._home.est
        if e is None or self._home.origin is None or not e.health.position_ok:
            return self._result("reposition refused: no position estimate")
        if not self._flying():
            return self._result("reposition refused: not flying (take off first)")
        t = self._home.to_ned(lat_deg, lon_deg, alt_amsl_m)
        here = e.pos_ned
        target = (t[0] if math.isfinite(t[0]) else here[0], t[1] if math.isfinite(t[1]) else here[1],
                  t[2] if math.isfinite(t[2]) else here[2])
        # PX4's Navigator: the Commander has accepted the Go-to; a target outside the geofence, or within the
        # contingency margin, is then ignored with a message (the vehicle keeps what it was doing)
        f = self._plans.fence
        if f is not None and self._fence_restricts():
            ok, why = f.contains(target[0], target[1], self._home.home_ned()[2] - target[2])
            if not ok:
                self._events.say(f"Reposition is outside geofence ({why})", Severity.CRITICAL)
                return self._result("")
        if f is not None and self._cont_restricts():
            why = f.contingency_breach(target[0], target[1])
            if why:
                self._events.say(f"Reposition is outside contingency geofence ({why})", Severity.CRITICAL)
                return self._result("")
        cruise = speed if speed > 0.0 else None
        mode = self._commander.mode
        if (change_mode and math.isfinite(lat_deg) and math.isfinite(lon_deg)) or mode is Mode.GOTO:
            r = self._commander.request_mode(Mode.GOTO, self._vehicle.mode_inputs())
            if r:
                return self._result(r)
            self._navigator.goto(target, cruise, yaw_rad)
            return self._result("")
        if change_mode or mode is Mode.HOLD:
            r = self._commander.request_mode(Mode.HOLD, self._vehicle.mode_inputs())
            if r:
                return self._result(r)
            self._navigator.reposition(target, cruise, yaw_rad)
            return self._result("")
        return self._result("reposition refused: switch to hold or set the change-mode flag", Result.UNSUPPORTED)

    def orbit(self, radius_m: float, speed: float, yaw_behaviour: float, lat_deg: float, lon_deg: float,
              alt_amsl_m: float) -> CommandResult:
        """DO_ORBIT: NaN keeps the current value (radius 1 m, speed 1 m/s and behaviour MC_ORBIT_YAW_MOD at first,
        the centre where the vehicle is); the sign of the radius is the direction (> 0 clockwise)."""
        e = self._home.est
        if e is None or self._home.origin is None or not e.health.position_ok:
            return self._result("orbit refused: no position estimate")
        if not self._flying():
            return self._result("orbit refused: not flying (take off first)")
        nav = self._vehicle.nav
        old = self._navigator.orbit
        r_old = abs(old.radius_m) if old else 1.0
        v_old = old.speed_mps if old else 1.0
        r = abs(radius_m) if math.isfinite(radius_m) else r_old
        direction = (1.0 if radius_m > 0 else -1.0) if math.isfinite(radius_m) and radius_m != 0.0 else \
            (1.0 if v_old >= 0 else -1.0)
        v = abs(speed) if math.isfinite(speed) else abs(v_old)
        yb = int(yaw_behaviour) if math.isfinite(yaw_behaviour) else (old.yaw_behaviour if old else
                                                                         nav.orbit_yaw_mode)
        if not 0.5 <= r <= nav.orbit_r_max:
            return self._result(f"orbit refused: radius {r:g} m outside [0.5, MC_ORBIT_RAD_MAX "
                                f"{nav.orbit_r_max:g}] m", Result.DENIED)
        c = self._home.to_ned(lat_deg, lon_deg, alt_amsl_m)
        base = old.centre_ned if old and self._commander.mode is Mode.ORBIT else e.pos_ned
        centre = (c[0] if math.isfinite(c[0]) else base[0], c[1] if math.isfinite(c[1]) else base[1],
                  c[2] if math.isfinite(c[2]) else e.pos_ned[2])
        self._navigator.set_orbit(OrbitRequest(centre, r, direction * min(v, 10.0), yb))
        return self._result(self._commander.request_mode(Mode.ORBIT, self._vehicle.mode_inputs(),
                                                         "MAV_CMD_DO_ORBIT"))

    def condition_yaw(self, angle_rad: float, direction: float, relative: bool) -> CommandResult:
        """CONDITION_YAW as a command (PX4 has none; ArduPilot's meaning): turn to a heading while holding."""
        e = self._home.est
        if self._commander.mode is not Mode.HOLD or not self._flying() or e is None:
            return self._result("condition yaw refused: only while holding in the air")
        yaw = euler_from_quat(e.q_ned_frd)[2]
        target = yaw + (-angle_rad if direction < 0 else angle_rad) if relative else angle_rad
        self._navigator.set_yaw(wrap_pi(target))
        return self._result("")

    def pause(self) -> CommandResult:
        """DO_REPOSITION with no position (QGroundControl's Pause): brake and hold here."""
        r = self._commander.request_mode(Mode.HOLD, self._vehicle.mode_inputs())
        if not r:
            self._navigator.restart()
        return self._result(r)

    def set_speed(self, speed: float) -> CommandResult:
        """DO_CHANGE_SPEED: the cruise speed of the auto legs from now on (≤ 0: back to MPC_XY_CRUISE); a goto under
        way slows or speeds up to it and stays in GOTO (PX4)."""
        self._navigator.set_cruise(speed if speed > 0.0 else None)
        return self._result("")

    # ------------------------------------------------------------------ plans
    def plan(self, mission_type: int) -> Plan:
        return self._plans.plan(mission_type)

    def commit_plan(self, plan: Plan) -> tuple[int, str]:
        """A complete upload (or a clear): (MAV_MISSION_RESULT, reason); refused, the old plan stays."""
        return self._plans.commit(plan)

    def set_mission_current(self, seq: int, reset_jumps: bool = False) -> CommandResult:
        why = self._navigator.set_mission_current(seq, reset_jumps)
        return self._result(why, Result.FAILED)

    def mission_start(self, first: int) -> CommandResult:
        """MAV_CMD_MISSION_START: from item ``first`` (−1: the current one), arming if needed (as PX4)."""
        if not self._plans.plan(0).items:
            return self._result("mission start refused: no mission uploaded", Result.DENIED)
        why = self._mission_cont_refusal()
        if why and self._commander.mode is not Mode.MISSION:
            return self._result(why)
        if first >= 0:
            r = self.set_mission_current(first)
            if r.result:
                return r
        if not self._commander.armed:
            r = self.arm(False)
            if r.result:
                return r
        return self.set_mode(Mode.MISSION)

    # ------------------------------------------------------------------ ground service (disarmed only)
    def _service_refusal(self, what: str) -> str:
        if self._commander.armed:
            return f"{what} refused: the vehicle is armed"
        if not self._landed.landed:
            return f"{what} refused: not on the ground"
        if self._vehicle.radio.killed and "calibration" not in what:
            return f"{what} refused: kill switch engaged"
        return ""

    def motor_test(self, motor: int, fraction: float, timeout_s: float) -> CommandResult:
        """DO_MOTOR_TEST: one rotor (1-based) at a fraction of its range for timeout_s (≤ 3 s), disarmed only."""
        if not int(self._params["COM_MOT_TEST_EN"]):
            return self._result("motor test refused: COM_MOT_TEST_EN is 0", Result.DENIED)
        why = self._service_refusal("motor test")
        if why:
            return self._result(why)
        why = self._service.motor_test(motor, fraction, timeout_s, max(self._vehicle.time_us, 0))
        return self._result(why, Result.DENIED)

    def actuator_test(self, actuator: int, value: float, timeout_s: float) -> CommandResult:
        """ACTUATOR_TEST: rotor 1..3 (0..1) or the tail servo 4 (−1..1) for timeout_s (≤ 3 s), NaN releases;
        disarmed and on the ground only, and COM_MOT_TEST_EN 1 (PX4 answers DENIED otherwise)."""
        if not int(self._params["COM_MOT_TEST_EN"]):
            return self._result("actuator test refused: COM_MOT_TEST_EN is 0", Result.DENIED)
        why = self._service_refusal("actuator test")
        if why:
            return self._result(why, Result.DENIED)
        why = self._service.actuator_test(actuator, value, timeout_s, max(self._vehicle.time_us, 0))
        return self._result(why, Result.DENIED)

    def set_actuator(self, value: float) -> CommandResult:
        """DO_SET_ACTUATOR set 1: the tail servo at value −1..1 of its travel (NaN releases it), disarmed only."""
        why = self._service_refusal("actuator test")
        if why:
            return self._result(why)
        return self._result(self._service.set_servo(value), Result.DENIED)

    def calibrate(self, kind: str) -> CommandResult:
        """PREFLIGHT_CALIBRATION of a sensor ("gyro", "level": still for 1 s; "accel", "mag": six sides held by a
        person, commander/calibration.py), on the ground and disarmed."""
        why = self._service_refusal(f"{kind} calibration") or (
            "calibration refused: no IMU data yet" if self._home.est is None else "")
        if why:
            return self._result(why)
        why = self._service.start_calibration(kind, max(self._vehicle.time_us, 0))
        return self._result(why, Result.DENIED)

    def esc_calibration(self) -> CommandResult:
        """PREFLIGHT_CALIBRATION param7 = 1: PX4's ESC calibration, props off and the battery disconnected."""
        why = self._service_refusal("ESC calibration")
        if why:
            return self._result(why, Result.DENIED)
        why = self._service.start_esc_calibration(max(self._vehicle.time_us, 0), self._vehicle.battery_connected())
        return self._result(why, Result.DENIED)

    def cancel_calibration(self) -> None:
        """An all-zero PREFLIGHT_CALIBRATION: a sensor calibration in progress is cancelled, old values kept."""
        self._service.cancel_calibration()

    def rc_calibration(self, start: bool) -> CommandResult:
        """PREFLIGHT_CALIBRATION param4 = 1 starts RC calibration, as PX4: the ground station reads RC_CHANNELS while
        the person moves every stick and switch, then writes RCn_* and RC_MAP_*; the sticks and switches (but the
        kill switch) are ignored and arming is refused until an all-zero PREFLIGHT_CALIBRATION ends it."""
        radio = self._vehicle.radio
        if start:
            if self._commander.armed:
                return self._result("RC calibration refused: the vehicle is armed", Result.DENIED)
            if not radio.calibrating:
                radio.calibrating = True
                self._events.say("RC calibration started: sticks and switches ignored until it ends")
        elif radio.calibrating:
            radio.calibrating = False
            self._events.say("RC calibration ended")
        return self._result("")

    def reboot_refusal(self, force: bool) -> str:
        """Why a reboot or shutdown must not happen now ('' = it may): never while armed unless forced."""
        if self._commander.armed and not force:
            return "reboot refused: the vehicle is armed (disarm first, or force)"
        return ""
