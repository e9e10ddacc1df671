"""The vehicle's requests (pure): what commands and plan transfers ask of it, each answered at once with a
``CommandResult`` (MAV_RESULT and the reason a person can act on). Mixed into ``autopilot.vehicle.Vehicle``.

Result rule (docs/mavlink.md §6): bad parameters → DENIED; valid but not now (checks, state) →
TEMPORARILY_REJECTED; FAILED where PX4 uses it (a mission item that does not exist). Positions arrive as WGS84 and
are mapped into the local frame here; altitudes are AMSL unless a name says otherwise.
"""
from __future__ import annotations

import math

from autopilot.core.rotation import euler_from_quat, wrap_pi
from autopilot.core.topics import CommandResult, MissionItem, Mode, Plan
from autopilot.core.types import Event, Result, Severity, Vec3
from autopilot.navigation.geofence import Geofence
from autopilot.navigation.navigator import OrbitRequest
from autopilot.navigation.plan import item_position, validate_plan
from autopilot.navigation.tasks.mission import MissionTask

NAV_RALLY_POINT = 5100


class Requests:
    """Requests on a Vehicle (the attributes used here are the Vehicle's)."""

    _home: tuple[float, float, float] | None  # (lat [deg], lon [deg], alt AMSL [m]); the Vehicle sets these
    _fence: Geofence | None
    _in_cycle: bool  # inside step(): requests leave their events and state change to the cycle's result

    # ------------------------------------------------------------------ helpers
    def _result(self, why: str, refused: int = Result.TEMPORARILY_REJECTED) -> CommandResult:
        code = refused if why else Result.ACCEPTED
        if self._in_cycle:  # asked by the cycle itself (a script, a mission item): its events and the state
            return CommandResult(code, why)  # change belong to the cycle's StepResult, which takes them
        return CommandResult(code, why, self._take_events(), self._state_changed())

    def _to_ned(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> Vec3:
        """A WGS84 point in the local frame (NaN components stay NaN)."""
        if self._origin is None or self._est is None:
            return (math.nan, math.nan, math.nan)
        n, e = self._origin.to_ne(lat_deg, lon_deg) if math.isfinite(lat_deg + lon_deg) else (math.nan, math.nan)
        return (n, e, -(alt_amsl_m - self._est.origin_alt_m))

    def _home_alt(self) -> float:
        return self._home[2] if self._home is not None else (self._est.origin_alt_m if self._est else 0.0)

    def _item_ned(self, it: MissionItem) -> Vec3:
        lat, lon, alt = item_position(it, self._home_alt())
        p = self._to_ned(lat, lon, alt if math.isfinite(alt) else math.nan)
        return p

    # ------------------------------------------------------------------ arming and modes
    def arm(self, force: bool) -> CommandResult:
        if self._commander.armed:
            return self._result("")
        if self._est is None:
            return self._result("arming refused: no sensor data yet")
        if self._service.busy:
            return self._result(f"arming refused: {self._service.busy} in progress")
        return self._result(self._commander.arm(self._time_us, [] if force else self.prearm_failures(), force=force))

    def disarm(self, force: bool) -> CommandResult:
        return self._result(self._commander.disarm(self._landed.landed, force=force))

    def takeoff(self, altitude: float | None) -> CommandResult:
        """NAV_TAKEOFF to ``altitude`` [m above home] (None: MIS_TAKEOFF_ALT)."""
        alt = self._params["MIS_TAKEOFF_ALT"] if altitude is None else altitude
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
        self._navigator.takeoff_alt = alt
        if c.mode is Mode.TAKEOFF:
            self._navigator.restart()  # a new target: climb to it from here
        return self.set_mode(Mode.TAKEOFF)

    def set_mode(self, mode: Mode) -> CommandResult:
        if mode is Mode.ORBIT and self._navigator.orbit is None:
            return self._result("orbit refused: start it with MAV_CMD_DO_ORBIT", Result.DENIED)
        return self._result(self._commander.request_mode(mode, self.mode_inputs()))

    def terminate(self) -> CommandResult:
        """DO_FLIGHTTERMINATION: motors off now, final (PX4 denies it while disarmed)."""
        if not self._commander.armed:
            return self._result("flight termination refused: vehicle is disarmed", Result.DENIED)
        self._commander.terminate("MAV_CMD_DO_FLIGHTTERMINATION")
        return self._result("")

    # ------------------------------------------------------------------ home
    def set_home(self, lat_deg: float, lon_deg: float, alt_m: float) -> CommandResult:
        """DO_SET_HOME with a location (validated by the protocol layer): RTL and the geofence follow it."""
        self._home = (lat_deg, lon_deg, alt_m)
        self._on_home_changed()
        self._events.append(self._event(f"home set to {lat_deg:.7f}, {lon_deg:.7f}, {alt_m:.1f} m"))
        return self._result("")

    def set_home_here(self) -> CommandResult:
        """DO_SET_HOME param1 = 1: home where the vehicle is now."""
        e = self._est
        if e is None or self._origin is None:
            return self._result("set home: no position yet")
        lat, lon = self._origin.to_geodetic(e.pos_ned[0], e.pos_ned[1])
        return self.set_home(lat, lon, e.origin_alt_m - e.pos_ned[2])

    def _event(self, text: str, severity: int = Severity.INFO) -> Event:
        return Event(max(self._time_us, 0), severity, text)

    def _on_home_changed(self) -> None:
        self._rebuild_fence()
        self._rebuild_rally()

    # ------------------------------------------------------------------ navigation commands
    def reposition(self, lat_deg: float, lon_deg: float, alt_amsl_m: float, speed: float, yaw_rad: float,
                   change_mode: bool) -> CommandResult:
        """DO_REPOSITION (MAVSDK goto_location): NaN lat/lon/alt keep the current ones; the target is clipped at the
        geofence (the vehicle stops before it); with ``change_mode`` the vehicle switches to HOLD to fly there."""
        e = self._est
        if e is None or self._origin is None or not e.health.position_ok:
            return self._result("reposition refused: no position estimate")
        if not self._commander.armed or self._landed.landed:
            return self._result("reposition refused: not flying (take off first)")
        t = self._to_ned(lat_deg, lon_deg, alt_amsl_m)
        here = e.pos_ned
        target = (t[0] if math.isfinite(t[0]) else here[0], t[1] if math.isfinite(t[1]) else here[1],
                  t[2] if math.isfinite(t[2]) else here[2])
        target = self._clip(here, target, "reposition")
        if change_mode or self._commander.mode is Mode.HOLD:
            r = self._commander.request_mode(Mode.HOLD, self.mode_inputs())
            if r:
                return self._result(r)
            self._navigator.reposition(target, speed if speed > 0.0 else None, yaw_rad)
            return self._result("")
        return self._result("reposition refused: switch to hold or set the change-mode flag", Result.UNSUPPORTED)

    def _clip(self, start: Vec3, target: Vec3, what: str) -> Vec3:
        f = self._fence
        if f is None or not f.enabled:
            return target
        home = self.home_ned()
        p, clipped = f.clip_segment((start[0], start[1], home[2] - start[2]),
                                    (target[0], target[1], home[2] - target[2]), 2.0)
        if clipped:
            self._events.append(self._event(f"{what} stops at the geofence", Severity.WARNING))
            return (p[0], p[1], home[2] - p[2])
        return target

    def orbit(self, radius_m: float, speed: float, yaw_behaviour: float, lat_deg: float, lon_deg: float,
              alt_amsl_m: float) -> CommandResult:
        """DO_ORBIT: NaN keeps the current value (radius 1 m, speed 1 m/s and behaviour MC_ORBIT_YAW_MOD at first,
        the centre where the vehicle is); the sign of the radius is the direction (> 0 clockwise)."""
        e = self._est
        if e is None or self._origin is None or not e.health.position_ok:
            return self._result("orbit refused: no position estimate")
        if not self._commander.armed or self._landed.landed:
            return self._result("orbit refused: not flying (take off first)")
        old = self._navigator.orbit
        r_old = abs(old.radius_m) if old else 1.0
        v_old = old.speed_mps if old else 1.0
        r = abs(radius_m) if math.isfinite(radius_m) else r_old
        direction = (1.0 if radius_m > 0 else -1.0) if math.isfinite(radius_m) and radius_m != 0.0 else \
            (1.0 if v_old >= 0 else -1.0)
        v = abs(speed) if math.isfinite(speed) else abs(v_old)
        yb = int(yaw_behaviour) if math.isfinite(yaw_behaviour) else (old.yaw_behaviour if old else
                                                                         self._nav.orbit_yaw_mode)
        if not 0.5 <= r <= self._nav.orbit_r_max:
            return self._result(f"orbit refused: radius {r:g} m outside [0.5, MC_ORBIT_RAD_MAX "
                                f"{self._nav.orbit_r_max:g}] m", Result.DENIED)
        c = self._to_ned(lat_deg, lon_deg, alt_amsl_m)
        base = old.centre_ned if old and self._commander.mode is Mode.ORBIT else e.pos_ned
        centre = (c[0] if math.isfinite(c[0]) else base[0], c[1] if math.isfinite(c[1]) else base[1],
                  c[2] if math.isfinite(c[2]) else e.pos_ned[2])
        self._navigator.set_orbit(OrbitRequest(centre, r, direction * min(v, 10.0), yb))
        return self._result(self._commander.request_mode(Mode.ORBIT, self.mode_inputs(), "MAV_CMD_DO_ORBIT"))

    def condition_yaw(self, angle_rad: float, direction: float, relative: bool) -> CommandResult:
        """CONDITION_YAW as a command (PX4 has none; ArduPilot's meaning): turn to a heading while holding."""
        if self._commander.mode is not Mode.HOLD or not self._commander.armed or self._landed.landed:
            return self._result("condition yaw refused: only while holding in the air")
        yaw = euler_from_quat(self._est.q_ned_frd)[2]
        target = yaw + (-angle_rad if direction < 0 else angle_rad) if relative else angle_rad
        self._navigator.set_yaw(wrap_pi(target))
        return self._result("")

    def pause(self) -> CommandResult:
        """DO_REPOSITION with no position (QGroundControl's Pause): brake and hold here."""
        r = self._commander.request_mode(Mode.HOLD, self.mode_inputs())
        if not r:
            self._navigator.restart()
        return self._result(r)

    def set_speed(self, speed: float) -> CommandResult:
        """DO_CHANGE_SPEED: the cruise speed of the auto legs from now on (≤ 0: back to MPC_XY_CRUISE)."""
        self._navigator.cruise = speed if speed > 0.0 else None
        if self._navigator.mission is not None:
            self._navigator.mission.cruise = self._navigator.cruise
        return self._result("")

    def follow_target(self, lat_deg: float, lon_deg: float, alt_amsl_m: float, vel_ned: Vec3) -> None:
        """A FOLLOW_TARGET report (position and velocity of the target)."""
        p = self._to_ned(lat_deg, lon_deg, alt_amsl_m)
        if all(math.isfinite(x) for x in p):
            v = tuple(x if math.isfinite(x) else 0.0 for x in vel_ned)
            self._navigator.follow_target = (p, v, max(self._time_us, 0))

    # ------------------------------------------------------------------ plans
    def plan(self, mission_type: int) -> Plan:
        return self._plans[mission_type]

    def commit_plan(self, plan: Plan) -> str:
        """A complete upload (or a clear): "" when the vehicle takes it, else why not (the old plan stays)."""
        code, why = validate_plan(plan)
        if code:
            return why
        if plan.mission_type == 1 and self._origin is not None:
            try:
                Geofence(plan, self._origin)
            except ValueError as e:
                return f"fence refused: {e}"
        self._plans[plan.mission_type] = plan
        if plan.mission_type == 0:
            self._navigator.set_mission(plan, MissionTask(plan.items, self._item_ned, self._mission_set_home)
                                        if plan.items else None)
        elif plan.mission_type == 1:
            self._rebuild_fence()
        else:
            self._rebuild_rally()
        return ""

    def _mission_set_home(self, it: MissionItem) -> str:
        if it.param1 == 1:
            r = self.set_home_here()
        else:
            lat, lon, alt = item_position(it, self._home_alt())
            r = self.set_home(lat, lon, alt)
        return "mission: home set" if r.result == 0 else f"mission: {r.reason}"

    def set_mission_current(self, seq: int, reset_jumps: bool = False) -> CommandResult:
        m = self._navigator.mission
        if m is None:
            return self._result("set current: no mission", Result.FAILED)
        why = m.set_current(seq)
        if why:
            return self._result(why, Result.FAILED)
        if reset_jumps:
            m.reset_jumps()
        if self._commander.mode is Mode.MISSION:
            self._navigator.restart()  # fly the new current item from here
        return self._result("")

    def mission_start(self, first: int) -> CommandResult:
        """MAV_CMD_MISSION_START: from item ``first`` (−1: the current one), arming if needed (as PX4)."""
        if not self._plans[0].items:
            return self._result("mission start refused: no mission uploaded", Result.DENIED)
        if first >= 0:
            r = self.set_mission_current(first)
            if r.result:
                return r
        if not self._commander.armed:
            r = self.arm(False)
            if r.result:
                return r
        return self.set_mode(Mode.MISSION)

    def _rebuild_fence(self) -> None:
        if self._origin is None:
            return
        home = self.home_ned()
        try:
            self._fence = Geofence(self._plans[1], self._origin, (home[0], home[1]), self._home_alt(),
                                   self._params["GF_MAX_HOR_DIST"], self._params["GF_MAX_VER_DIST"])
        except ValueError as e:
            self._fence = None
            self._events.append(self._event(f"geofence not applied: {e}", Severity.WARNING))

    def _rebuild_rally(self) -> None:
        if self._origin is None:
            return
        pts = []
        for it in self._plans[2].items:
            if it.command == NAV_RALLY_POINT:
                p = self._item_ned(it)
                if all(math.isfinite(x) for x in p):
                    pts.append(p)
        self._navigator.set_rally(tuple(pts))

    # ------------------------------------------------------------------ ground service (disarmed only)
    def _service_refusal(self, what: str) -> str:
        if self._commander.armed:
            return f"{what} refused: the vehicle is armed"
        if not self._landed.landed:
            return f"{what} refused: not on the ground"
        return ""

    def motor_test(self, motor: int, fraction: float, timeout_s: float) -> CommandResult:
        """DO_MOTOR_TEST: one rotor (1-based) at a fraction of its range for timeout_s (≤ 3 s), disarmed only."""
        why = self._service_refusal("motor test")
        if why:
            return self._result(why)
        why = self._service.motor_test(motor, fraction, timeout_s, max(self._time_us, 0))
        self._take_service_result()
        return self._result(why, Result.DENIED)

    def set_actuator(self, value: float) -> CommandResult:
        """DO_SET_ACTUATOR set 1: the tail servo at value −1..1 of its travel (NaN releases it), disarmed only."""
        why = self._service_refusal("actuator test")
        if why:
            return self._result(why)
        return self._result(self._service.set_servo(value), Result.DENIED)

    def calibrate(self, kind: str) -> CommandResult:
        """PREFLIGHT_CALIBRATION of the gyro or the level horizon: on the ground, disarmed, kept still for 1 s."""
        why = self._service_refusal(f"{kind} calibration") or (
            "calibration refused: no IMU data yet" if self._est is None else "")
        if why:
            return self._result(why)
        why = self._service.start_calibration(kind, max(self._time_us, 0))
        self._take_service_result()
        return self._result(why, Result.DENIED)

    def reboot_refusal(self, force: bool) -> str:
        """Why a reboot or shutdown must not happen now ('' = it may): never while armed unless forced."""
        if self._commander.armed and not force:
            return "reboot refused: the vehicle is armed (disarm first, or force)"
        return ""
