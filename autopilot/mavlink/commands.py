"""The MAVLink command protocol (COMMAND_LONG / COMMAND_INT → exactly one COMMAND_ACK). Pure.

Results follow one rule (docs/mavlink.md §6; only codes MAVSDK can take, 0–6):
* unknown command → UNSUPPORTED;
* bad parameters (NaN where a number is needed, ARM param1 not 0/1, a mode the vehicle does not have, an
  altitude ≤ 0 or above GF_MAX_VER_DIST, an unknown message id) → DENIED;
* valid but not now (arming with failed checks, takeoff while disarmed, disarm in the air) →
  TEMPORARILY_REJECTED, with a STATUSTEXT giving the reason.
Commands for another system or component get no ACK and have no effect. A repeat of a command already answered
(MAVSDK resends when an ACK is lost; ``confirmation`` counts up) is answered again from a 1 s cache and not
executed twice.
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as m

from autopilot.core.topics import CommandResult, Event, Mode, Result, Severity
from autopilot.mavlink.identity import mode_from_px4
from autopilot.vehicle import Vehicle

ACCEPTED, DENIED, UNSUPPORTED = Result.ACCEPTED, Result.DENIED, Result.UNSUPPORTED

INJECTABLE_UNITS = {0, 1, 2, 3, 4, 100, 101, 102, 105}  # see simulator/faults.py
FORCE_MAGIC = 21196  # ARM_DISARM param2 for force (PX4, ArduPilot)
DUPLICATE_WINDOW_S = 1.0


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


def _outcome(r: CommandResult) -> CommandOutcome:
    return CommandOutcome(int(r.result), r.reason, events=r.events, heartbeat_due=r.heartbeat_due)


def from_command_long(msg) -> Command:
    return Command(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7),
                   (msg.get_srcSystem(), msg.get_srcComponent()))


def from_command_int(msg) -> Command:
    # x, y are lat/lon in degE7 for global frames; z is a float (altitude)
    return Command(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7, msg.y * 1e-7, msg.z),
                   (msg.get_srcSystem(), msg.get_srcComponent()), is_int=True, frame=msg.frame)


class CommandHandler:
    def __init__(self, vehicle: Vehicle, scheduler) -> None:
        self.v = vehicle
        self.scheduler = scheduler
        self._recent: dict[tuple, tuple[float, CommandOutcome]] = {}
        self.counts = {"commands": 0, "duplicates": 0}

    def handle(self, cmd: Command, now_s: float) -> CommandOutcome:
        """Execute (or recognise as a repeat) and return the ACK outcome. now_s: wall time [s] (duplicate window)."""
        self.counts["commands"] += 1
        # NaN ≠ NaN (and hashes by identity): key the parameters by their bit patterns, so a resend whose unused
        # parameters are NaN (MAVSDK's default) is recognised as the same command
        key = (cmd.source, cmd.command, struct.pack("<7d", *cmd.params), cmd.is_int)
        hit = self._recent.get(key)
        if hit is not None and now_s - hit[0] <= DUPLICATE_WINDOW_S:
            self.counts["duplicates"] += 1
            return CommandOutcome(hit[1].result, hit[1].reason, hit[1].send_messages, duplicate=True)
        out = self._execute(cmd)
        if out.result != ACCEPTED and out.reason:  # every refusal tells the person why
            out.events = (*out.events, Event(max(self.v.time_us, 0), Severity.WARNING, out.reason))
        if len(self._recent) > 64:  # bounded memory
            self._recent = {k: t for k, t in self._recent.items() if now_s - t[0] <= DUPLICATE_WINDOW_S}
        self._recent[key] = (now_s, out)
        return out

    def _execute(self, c: Command) -> CommandOutcome:
        p = c.params
        v = self.v
        cmd = c.command
        if cmd == m.MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] not in (0.0, 1.0):
                return self._deny(f"ARM_DISARM param1 = {p[0]} must be 0 (disarm) or 1 (arm)")
            force = p[1] == FORCE_MAGIC
            return _outcome(v.arm(force) if p[0] == 1.0 else v.disarm(force))
        if cmd == m.MAV_CMD_NAV_TAKEOFF:
            alt = p[6]
            if c.is_int and c.frame not in (m.MAV_FRAME_GLOBAL_RELATIVE_ALT, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                            m.MAV_FRAME_LOCAL_NED):
                return CommandOutcome(m.MAV_RESULT_UNSUPPORTED, f"takeoff: frame {c.frame} not supported")
            return _outcome(v.takeoff(None if math.isnan(alt) else alt))
        if cmd == m.MAV_CMD_NAV_LAND:
            return _outcome(v.set_mode(Mode.LAND))
        if cmd == m.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return _outcome(v.set_mode(Mode.RTL))
        if cmd == m.MAV_CMD_DO_SET_MODE:
            if not math.isfinite(p[0]) or not (int(p[0]) & m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
                return self._deny(f"DO_SET_MODE: base mode {p[0]} lacks CUSTOM_MODE_ENABLED (only custom modes)")
            if not (math.isfinite(p[1]) and math.isfinite(p[2])):
                return self._deny("DO_SET_MODE: custom mode is not a number")
            mode = mode_from_px4(int(p[1]), int(p[2]))
            if mode is None:
                return self._deny(f"DO_SET_MODE: this vehicle has no mode {int(p[1])}/{int(p[2])} "
                                  "(modes: hold, takeoff, land, rtl, posctl, offboard)")
            return _outcome(v.set_mode(mode))
        if cmd in (m.MAV_CMD_REQUEST_MESSAGE, m.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES):
            mid = m.MAVLINK_MSG_ID_AUTOPILOT_VERSION if cmd == m.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES else p[0]
            if not math.isfinite(mid) or not self.scheduler.supported(int(mid)):
                return self._deny(f"REQUEST_MESSAGE: message {mid} not available")
            if int(mid) == m.MAVLINK_MSG_ID_HOME_POSITION and v.snapshot().home is None:
                return CommandOutcome(m.MAV_RESULT_TEMPORARILY_REJECTED, "home position not set yet")
            return CommandOutcome(ACCEPTED, "", (int(mid),))
        if cmd == m.MAV_CMD_SET_MESSAGE_INTERVAL:
            if not (math.isfinite(p[0]) and math.isfinite(p[1])) or not self.scheduler.supported(int(p[0])):
                return self._deny(f"SET_MESSAGE_INTERVAL: message {p[0]} / interval {p[1]} not supported")
            self.scheduler.set_interval_us(int(p[0]), p[1])
            return CommandOutcome(ACCEPTED)
        if cmd == m.MAV_CMD_DO_SET_HOME:
            if p[0] == 1.0:
                return _outcome(v.set_home_here())
            lat, lon, alt = p[4], p[5], p[6]
            if not all(math.isfinite(x) for x in (lat, lon, alt)) or not (-90 <= lat <= 90 and -180 <= lon <= 180):
                return self._deny(f"DO_SET_HOME: location ({lat}, {lon}, {alt}) is not valid")
            return _outcome(v.set_home(lat, lon, alt))
        if cmd == m.MAV_CMD_INJECT_FAILURE:
            if not v.params["SYS_FAILURE_EN"]:
                return self._deny("failure injection disabled (set SYS_FAILURE_EN=1)")
            if not all(math.isfinite(x) for x in p[:3]) or int(p[0]) not in INJECTABLE_UNITS \
                    or not 0 <= int(p[1]) <= 7:
                return self._deny(f"INJECT_FAILURE: unit {p[0]} / type {p[1]} not supported")
            return CommandOutcome(ACCEPTED, f"failure injected: unit {int(p[0])} type {int(p[1])}")
        return CommandOutcome(UNSUPPORTED, f"command {cmd} not supported")

    def _deny(self, reason: str) -> CommandOutcome:
        return CommandOutcome(DENIED, reason)
