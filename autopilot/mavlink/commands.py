"""The MAVLink command protocol (COMMAND_LONG / COMMAND_INT → exactly one COMMAND_ACK). Pure.

Results follow one rule (docs/mavlink.md §6; only codes MAVSDK can take, 0–6):
* unknown command → UNSUPPORTED;
* bad parameters (NaN where a number is needed, a value out of range, a mode the vehicle does not have, an
  unknown message id) → DENIED;
* valid but not now (arming with failed checks, takeoff while disarmed, disarm in the air) →
  TEMPORARILY_REJECTED; FAILED where PX4 uses it (a mission item that does not exist).
Every refusal carries a reason, sent as a STATUSTEXT. Commands for another system or component get no ACK and have
no effect. A repeat of a command already executed (MAVSDK resends when an ACK is lost) is answered again from a
1 s cache and not executed twice; a repeat of a refused command is judged again (it changed nothing, and what
refused it may have changed: a client asking again a moment later gets the current answer, as PX4 gives it). COMMAND_INT's x/y are degE7 (INT32_MAX, or INT32_MIN as a cast NaN gives, mean
"not set" = NaN) and its z goes to param7 unchanged, as PX4 does.
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from pymavlink.dialects.v20 import development as m

from autopilot.core.geo import FlatEarth
from autopilot.core.topics import CommandResult, Mode
from autopilot.core.types import Event, Result, Severity
from autopilot.mavlink import commands_maint as maint
from autopilot.mavlink import modes
from autopilot.mavlink.component_metadata import MSG_ID_COMPONENT_METADATA, MetadataFiles
from autopilot.vehicle import Vehicle

ACCEPTED, DENIED, UNSUPPORTED = Result.ACCEPTED, Result.DENIED, Result.UNSUPPORTED
IN_PROGRESS = Result.IN_PROGRESS
INJECTABLE_UNITS = {0, 1, 2, 3, 4, 100, 101, 102, 105}  # see simulator/faults.py
FORCE_MAGIC = maint.FORCE_MAGIC  # ARM_DISARM param2 for force (PX4, ArduPilot)
DUPLICATE_WINDOW_S = 1.0
INT32_MAX, INT32_MIN = 2 ** 31 - 1, -2 ** 31
CIRCLE_RADIUS_M = 10.0  # [m] ArduCopter CIRCLE_RADIUS default (GENERIC identity's CIRCLE, mavlink/modes.py)
MAX_GOTO_M = 50_000.0  # [m] a goto / orbit farther than this from home is refused as absurd (no GF_MAX_HOR_DIST)


@dataclass(frozen=True, slots=True)
class Command:
    command: int
    params: tuple[float, float, float, float, float, float, float]  # p1..p7 (COMMAND_INT x, y scaled to deg)
    source: tuple[int, int]  # (sysid, compid) of the sender
    is_int: bool = False
    frame: int = 0


@dataclass
class CommandOutcome:
    result: int
    reason: str = ""
    send_messages: tuple[int, ...] = ()  # message ids to send right away (REQUEST_MESSAGE)
    duplicate: bool = False
    events: tuple[Event, ...] = ()  # for people: the vehicle's events and, for a refusal, its reason
    heartbeat_due: bool = False  # arming or the mode changed
    messages: tuple = ()  # ready-built messages to send right away (AVAILABLE_MODES)
    action: str = ""  # what the I/O shell does after the ACK: "reboot", "shutdown", "forward" (to the simulator)


def _outcome(r: CommandResult) -> CommandOutcome:
    return CommandOutcome(int(r.result), r.reason, events=r.events, heartbeat_due=r.heartbeat_due)


def from_command_long(msg) -> Command:
    return Command(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7),
                   (msg.get_srcSystem(), msg.get_srcComponent()))


def from_set_mode(msg, px4: bool) -> Command:
    """The legacy SET_MODE message as the DO_SET_MODE it stands for (PX4 answers it with that command's ACK): the
    custom_mode word split into main/sub for PX4, the ArduCopter number whole for GENERIC (mavlink/modes.py)."""
    main, sub = modes.split_custom_mode(msg.custom_mode) if px4 else (msg.custom_mode, 0)
    return Command(m.MAV_CMD_DO_SET_MODE, (float(msg.base_mode), float(main), float(sub), 0.0, 0.0, 0.0, 0.0),
                   (msg.get_srcSystem(), msg.get_srcComponent()))


def guided_waypoint(msg) -> Command:
    """A MISSION_ITEM(_INT) with current = 2 (ArduPilot's "guided mode" waypoint, MAVProxy's ``guided LAT LON
    ALT``) as the DO_REPOSITION it means: fly there and hold, switching to HOLD."""
    is_int = msg.get_type() == "MISSION_ITEM_INT"
    lat, lon = (_deg(msg.x), _deg(msg.y)) if is_int else (msg.x, msg.y)
    return Command(m.MAV_CMD_DO_REPOSITION, (-1.0, float(m.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE), 0.0, math.nan,
                                             lat, lon, msg.z), (msg.get_srcSystem(), msg.get_srcComponent()),
                   is_int=True, frame=msg.frame)


def _deg(v: int) -> float:
    return math.nan if v in (INT32_MAX, INT32_MIN) else v * 1e-7


def from_command_int(msg) -> Command:
    return Command(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, _deg(msg.x), _deg(msg.y), msg.z),
                   (msg.get_srcSystem(), msg.get_srcComponent()), is_int=True, frame=msg.frame)


# Slots (1–7) the MAVLink definition of a command leaves unused, checked before the command runs, as PX4 does: a
# value there (not 0 or NaN) is DENIED with the slot named. Only for commands whose every client is known to send
# 0 or NaN there (MAVSDK, QGroundControl, MAVProxy, pymavlink's helpers).
UNUSED_PARAMS: dict[int, tuple[int, ...]] = {
    m.MAV_CMD_COMPONENT_ARM_DISARM: (3, 4, 5, 6, 7),
    m.MAV_CMD_NAV_RETURN_TO_LAUNCH: (1, 2, 3, 4, 5, 6, 7),
    m.MAV_CMD_NAV_WAYPOINT: (3,),  # not a command here (UNSUPPORTED) but checked first, as PX4
}


def unused_param(cmd: Command) -> str:
    """Why a command is refused for a value in a slot it does not use ('' when there is none)."""
    for i in UNUSED_PARAMS.get(cmd.command, ()):
        v = cmd.params[i - 1]
        if v == 0.0 or math.isnan(v):
            continue
        return f"command {cmd.command}: param{i} = {v:g} is not used by this command (send 0 or NaN)"
    return ""


def _lat_lon_ok(lat: float, lon: float) -> bool:
    """NaN (keep) or a valid WGS84 coordinate."""
    return (math.isnan(lat) or -90.0 <= lat <= 90.0) and (math.isnan(lon) or -180.0 <= lon <= 180.0)


class CommandHandler:
    def __init__(self, vehicle: Vehicle, scheduler, px4_identity: bool = True) -> None:
        self.v = vehicle
        self.scheduler = scheduler
        self.px4 = px4_identity  # NAV_TAKEOFF param7 is AMSL for PX4, relative to home for GENERIC clients
        self.metadata: MetadataFiles | None = None  # what COMPONENT_METADATA points to (None: not served)
        self._recent: dict[tuple, tuple[float, CommandOutcome]] = {}
        self.counts = {"commands": 0, "duplicates": 0}
        self._table = {
            m.MAV_CMD_COMPONENT_ARM_DISARM: self._arm, m.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            m.MAV_CMD_NAV_LAND: lambda c: _outcome(self.v.requests.set_mode(Mode.LAND)),
            m.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda c: _outcome(self.v.requests.set_mode(Mode.RTL)),
            m.MAV_CMD_DO_SET_MODE: self._set_mode, m.MAV_CMD_DO_SET_STANDARD_MODE: self._set_standard_mode,
            m.MAV_CMD_REQUEST_MESSAGE: self._request_message,
            m.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._request_message,
            m.MAV_CMD_GET_HOME_POSITION: self._request_message,
            m.MAV_CMD_SET_MESSAGE_INTERVAL: self._set_interval, m.MAV_CMD_DO_SET_HOME: self._set_home,
            m.MAV_CMD_INJECT_FAILURE: self._inject, m.MAV_CMD_DO_REPOSITION: self._reposition,
            m.MAV_CMD_DO_ORBIT: self._orbit, m.MAV_CMD_DO_CHANGE_SPEED: self._change_speed,
            m.MAV_CMD_DO_FLIGHTTERMINATION: self._terminate, m.MAV_CMD_MISSION_START: self._mission_start,
            m.MAV_CMD_DO_SET_MISSION_CURRENT: self._set_current, m.MAV_CMD_DO_PAUSE_CONTINUE: self._pause_continue,
            m.MAV_CMD_CONDITION_YAW: self._condition_yaw,
            m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: lambda c: self._maint(maint.reboot, c),
            m.MAV_CMD_PREFLIGHT_CALIBRATION: lambda c: self._maint(maint.calibration, c),
            m.MAV_CMD_DO_MOTOR_TEST: lambda c: self._maint(maint.motor_test, c),
            m.MAV_CMD_ACTUATOR_TEST: lambda c: self._maint(maint.actuator_test, c),
            m.MAV_CMD_DO_SET_ACTUATOR: lambda c: self._maint(maint.set_actuator, c),
        }

    def handle(self, cmd: Command, now_s: float) -> CommandOutcome:
        """Execute (or recognise as a repeat) and return the ACK outcome. now_s: wall time [s] (duplicate window)."""
        self.counts["commands"] += 1
        # NaN ≠ NaN (and hashes by identity): key the parameters by their bit patterns, so a resend whose unused
        # parameters are NaN (MAVSDK's default) is recognised as the same command
        key = (cmd.source, cmd.command, struct.pack("<7d", *cmd.params), cmd.is_int)
        hit = self._recent.get(key)
        if hit is not None and now_s - hit[0] <= DUPLICATE_WINDOW_S and hit[1].result in (ACCEPTED, IN_PROGRESS):
            self.counts["duplicates"] += 1
            h = hit[1]
            return CommandOutcome(h.result, h.reason, h.send_messages, duplicate=True, messages=h.messages)
        fn = self._table.get(cmd.command)
        unused = unused_param(cmd)
        if unused:
            out = CommandOutcome(DENIED, unused)
        else:
            out = fn(cmd) if fn is not None else CommandOutcome(UNSUPPORTED, f"command {cmd.command} not supported")
        if out.result != ACCEPTED and out.reason:  # every refusal tells the person why
            out.events = (*out.events, Event(max(self.v.time_us, 0), Severity.WARNING, out.reason))
        if len(self._recent) > 64:  # bounded memory
            self._recent = {k: t for k, t in self._recent.items() if now_s - t[0] <= DUPLICATE_WINDOW_S}
        self._recent[key] = (now_s, out)
        return out

    def _maint(self, fn, c: Command) -> CommandOutcome:
        r, reason, action = fn(self.v, c.params)
        if isinstance(r, CommandResult):
            return _outcome(r)
        return CommandOutcome(int(r), reason, action=action, events=(
            (Event(max(self.v.time_us, 0), Severity.WARNING, reason),) if action and reason else ()))

    @staticmethod
    def _deny(reason: str) -> CommandOutcome:
        return CommandOutcome(DENIED, reason)

    # ------------------------------------------------------------------ arming, modes
    def _arm(self, c: Command) -> CommandOutcome:
        p = c.params
        if p[0] not in (0.0, 1.0):
            return self._deny(f"ARM_DISARM param1 = {p[0]} must be 0 (disarm) or 1 (arm)")
        force = p[1] == FORCE_MAGIC
        return _outcome(self.v.requests.arm(force) if p[0] == 1.0 else self.v.requests.disarm(force))

    def _takeoff(self, c: Command) -> CommandOutcome:
        alt = c.params[6]
        if math.isnan(alt):
            return _outcome(self.v.requests.takeoff(None))
        relative = (c.frame in (m.MAV_FRAME_GLOBAL_RELATIVE_ALT, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
                    if c.is_int else not self.px4)
        if c.is_int and c.frame not in (m.MAV_FRAME_GLOBAL, m.MAV_FRAME_GLOBAL_INT, m.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                        m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
            return CommandOutcome(UNSUPPORTED, f"takeoff: frame {c.frame} not supported")
        if not math.isfinite(alt):
            return self._deny(f"takeoff: altitude {alt} is not a number")
        if relative:
            return _outcome(self.v.requests.takeoff(alt))
        home = self.v.snapshot().home
        if home is None:
            return CommandOutcome(Result.TEMPORARILY_REJECTED, "takeoff refused: no home position yet")
        # PX4: an AMSL altitude below home + MIS_TAKEOFF_ALT is raised to it (the vehicle says so)
        return _outcome(self.v.requests.takeoff(alt - home[2], at_least_minimum=True))

    def _set_mode(self, c: Command) -> CommandOutcome:
        p = c.params
        if not math.isfinite(p[0]) or not (int(p[0]) & m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
            return self._deny(f"DO_SET_MODE: base mode {p[0]} lacks CUSTOM_MODE_ENABLED (only custom modes)")
        if not (math.isfinite(p[1]) and math.isfinite(p[2])):
            return self._deny("DO_SET_MODE: custom mode is not a number")
        mode = modes.mode_from_set_mode(p[1], p[2], self.px4)
        if mode is None:
            what = f"{p[1]:g}/{p[2]:g}" if self.px4 else f"{p[1]:g} (ArduCopter numbering: GENERIC identity)"
            return self._deny(f"DO_SET_MODE: this vehicle has no mode {what}")
        return self.select_mode(mode)

    def select_mode(self, mode: Mode) -> CommandOutcome:
        """Enter a mode decoded from DO_SET_MODE or SET_MODE. GENERIC identity: ArduCopter's GUIDED is OFFBOARD
        with a setpoint stream and HOLD without one, CIRCLE an orbit about the current position (mavlink/modes.py)."""
        if not self.px4 and mode is Mode.OFFBOARD and not self.v.mode_inputs().offboard:
            mode = Mode.HOLD
        if not self.px4 and mode is Mode.ORBIT:
            nan = math.nan
            return _outcome(self.v.requests.orbit(CIRCLE_RADIUS_M, nan, nan, nan, nan, nan))
        return _outcome(self.v.requests.set_mode(mode))

    def _set_standard_mode(self, c: Command) -> CommandOutcome:
        r = modes.decode_set_standard_mode(c.params[0])
        if r.mode is None:
            return CommandOutcome(int(r.result), r.reason)
        return _outcome(self.v.requests.set_mode(r.mode))

    def _terminate(self, c: Command) -> CommandOutcome:
        if not (c.params[0] > 0.5):
            return self._deny("DO_FLIGHTTERMINATION: param1 must be > 0.5 to terminate")
        return _outcome(self.v.requests.terminate())

    # ------------------------------------------------------------------ messages
    def _request_message(self, c: Command) -> CommandOutcome:
        if c.command == m.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            mid: float = m.MAVLINK_MSG_ID_AUTOPILOT_VERSION
        elif c.command == m.MAV_CMD_GET_HOME_POSITION:
            mid = m.MAVLINK_MSG_ID_HOME_POSITION
        else:
            mid = c.params[0]
        if not math.isfinite(mid):
            return self._deny(f"REQUEST_MESSAGE: message {mid} not available")
        if int(mid) == m.MAVLINK_MSG_ID_AVAILABLE_MODES:
            index = c.params[1]
            idx = int(index) if math.isfinite(index) else 0
            msgs = modes.available_modes(idx, self.px4)
            if not msgs:
                return self._deny(f"AVAILABLE_MODES: no mode with index {index} (1..{len(modes.AVAILABLE)})")
            return CommandOutcome(ACCEPTED, messages=msgs)
        if int(mid) == MSG_ID_COMPONENT_METADATA and self.metadata is not None:
            boot_ms = max(self.v.snapshot().time_us, 0) // 1000
            return CommandOutcome(ACCEPTED, messages=(self.metadata.message(boot_ms),))
        if int(mid) == m.MAVLINK_MSG_ID_CURRENT_MODE:
            return CommandOutcome(ACCEPTED, messages=(modes.current_mode(self.v.snapshot().mode, px4=self.px4),))
        if not self.scheduler.supported(int(mid)):
            return self._deny(f"REQUEST_MESSAGE: message {mid} not available")
        if int(mid) == m.MAVLINK_MSG_ID_HOME_POSITION and self.v.snapshot().home is None:
            return CommandOutcome(m.MAV_RESULT_TEMPORARILY_REJECTED, "home position not set yet")
        return CommandOutcome(ACCEPTED, "", (int(mid),))

    def _set_interval(self, c: Command) -> CommandOutcome:
        p = c.params
        if not (math.isfinite(p[0]) and math.isfinite(p[1])) or not self.scheduler.supported(int(p[0])):
            return self._deny(f"SET_MESSAGE_INTERVAL: message {p[0]} / interval {p[1]} not supported")
        self.scheduler.set_interval_us(int(p[0]), p[1])
        return CommandOutcome(ACCEPTED)

    def _set_home(self, c: Command) -> CommandOutcome:
        p = c.params
        if p[0] == 1.0:
            return _outcome(self.v.requests.set_home_here())
        lat, lon, alt = p[4], p[5], p[6]
        if not all(math.isfinite(x) for x in (lat, lon, alt)) or not (-90 <= lat <= 90 and -180 <= lon <= 180):
            return self._deny(f"DO_SET_HOME: location ({lat}, {lon}, {alt}) is not valid")
        return _outcome(self.v.requests.set_home(lat, lon, alt))

    def _inject(self, c: Command) -> CommandOutcome:
        p = c.params
        if not self.v.params["SYS_FAILURE_EN"]:
            return self._deny("failure injection disabled (set SYS_FAILURE_EN=1)")
        if not all(math.isfinite(x) for x in p[:3]) or int(p[0]) not in INJECTABLE_UNITS or not 0 <= int(p[1]) <= 7:
            return self._deny(f"INJECT_FAILURE: unit {p[0]} / type {p[1]} not supported")
        # the simulator owns the failures: IN_PROGRESS now, the final result once it has answered (the I/O shell)
        return CommandOutcome(m.MAV_RESULT_IN_PROGRESS, "", action="forward")

    # ------------------------------------------------------------------ navigation
    def _too_far(self, lat: float, lon: float) -> str:
        """A reason when a target is absurdly far (beyond GF_MAX_HOR_DIST when set, else MAX_GOTO_M)."""
        s = self.v.snapshot()
        if s.home is None or math.isnan(lat) or math.isnan(lon):
            return ""
        n, e = FlatEarth(s.home[0], s.home[1]).to_ne(lat, lon)
        limit = self.v.params["GF_MAX_HOR_DIST"] or MAX_GOTO_M
        d = math.hypot(n, e)
        return f"target {d:.0f} m from home is beyond {limit:g} m" if d > limit else ""

    def _amsl(self, c: Command, alt: float) -> float:
        """A COMMAND_INT altitude in a home-relative frame as AMSL, for GENERIC clients (MAVProxy's "guided").

        PX4 ignores the frame of DO_REPOSITION / DO_ORBIT and reads param7 as AMSL; MAVSDK relies on that (it
        sends AMSL altitudes in its default frame, GLOBAL_RELATIVE_ALT), so the PX4 identity does the same.
        """
        home = self.v.snapshot().home
        if not self.px4 and c.is_int and c.frame in (m.MAV_FRAME_GLOBAL_RELATIVE_ALT, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) \
                and home is not None and math.isfinite(alt):
            return alt + home[2]
        return alt

    def _reposition(self, c: Command) -> CommandOutcome:
        speed, flags, _, yaw, lat, lon, alt = c.params
        alt = self._amsl(c, alt)
        if not _lat_lon_ok(lat, lon) or math.isinf(alt) or math.isinf(yaw):
            return self._deny(f"DO_REPOSITION: position ({lat}, {lon}, {alt}) / yaw {yaw} not valid")
        if math.isfinite(speed) and speed < 0.0 and speed != -1.0:
            return self._deny(f"DO_REPOSITION: speed {speed:g} m/s is negative (-1 means the default)")
        far = self._too_far(lat, lon)
        if far:
            return self._deny(f"DO_REPOSITION refused: {far}")
        if all(math.isnan(x) for x in (yaw, lat, lon, alt)):  # QGroundControl's Pause: brake and hold here
            return _outcome(self.v.requests.pause())
        change_mode = math.isfinite(flags) and int(flags) & m.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
        return _outcome(self.v.requests.reposition(lat, lon, alt, speed if math.isfinite(speed) else -1.0, yaw,
                                          bool(change_mode)))

    def _orbit(self, c: Command) -> CommandOutcome:
        radius, speed, yaw_b, _, lat, lon, alt = c.params
        alt = self._amsl(c, alt)
        if radius == 0.0 or math.isinf(radius) or math.isinf(speed) or not _lat_lon_ok(lat, lon) or math.isinf(alt):
            return self._deny(f"DO_ORBIT: radius {radius} / speed {speed} / centre ({lat}, {lon}, {alt}) not valid")
        if math.isfinite(speed) and speed < 0.0:
            return self._deny(f"DO_ORBIT: speed {speed:g} m/s is negative (the sign of the radius is the direction)")
        if math.isfinite(yaw_b) and int(yaw_b) not in range(6):
            return self._deny(f"DO_ORBIT: yaw behaviour {yaw_b:g} is not an ORBIT_YAW_BEHAVIOUR (0..5)")
        far = self._too_far(lat, lon)
        if far:
            return self._deny(f"DO_ORBIT refused: {far}")
        return _outcome(self.v.requests.orbit(radius, speed, yaw_b, lat, lon, alt))

    def _change_speed(self, c: Command) -> CommandOutcome:
        speed = c.params[1]
        if not math.isfinite(speed):
            return self._deny(f"DO_CHANGE_SPEED: speed {speed} is not a number")
        if speed > 20.0:
            return self._deny(f"DO_CHANGE_SPEED: {speed:g} m/s is above MPC_XY_VEL_MAX's range (20 m/s)")
        return _outcome(self.v.requests.set_speed(speed))

    def _mission_start(self, c: Command) -> CommandOutcome:
        first = -1.0 if math.isnan(c.params[0]) else c.params[0]
        if not (math.isfinite(first) and first == int(first) and first >= -1):
            return self._deny(f"MISSION_START: first item {c.params[0]} is not an item number")
        return _outcome(self.v.requests.mission_start(int(first)))

    def _set_current(self, c: Command) -> CommandOutcome:
        seq, reset = c.params[0], c.params[1]
        if not math.isfinite(seq) or seq != int(seq) or seq < -1 or (math.isfinite(reset) and reset not in (0, 1)):
            return self._deny(f"DO_SET_MISSION_CURRENT: item {seq} / reset {reset} not valid")
        if seq == -1:
            seq = self.v.snapshot().mission.current_seq if self.v.snapshot().mission else 0
        return _outcome(self.v.requests.set_mission_current(int(seq), reset == 1))

    def _pause_continue(self, c: Command) -> CommandOutcome:
        p = c.params[0]
        if p not in (0.0, 1.0):
            return self._deny(f"DO_PAUSE_CONTINUE: param1 = {p} must be 0 (pause) or 1 (continue)")
        return _outcome(self.v.requests.set_mode(Mode.HOLD if p == 0.0 else Mode.MISSION))

    def _condition_yaw(self, c: Command) -> CommandOutcome:
        angle, rate, direction, relative = c.params[:4]
        if not (math.isfinite(angle) and 0.0 <= angle <= 360.0) or (math.isfinite(direction) and
                                                                      direction not in (-1.0, 0.0, 1.0)):
            return self._deny(f"CONDITION_YAW: angle {angle} (0..360 deg) / direction {direction} not valid")
        return _outcome(self.v.requests.condition_yaw(math.radians(angle), direction, bool(relative == 1.0)))
