"""The vehicle's flight modes on MAVLink (pure): PX4 custom modes, HEARTBEAT base_mode flags, MAVLink standard modes
(AVAILABLE_MODES 435, CURRENT_MODE 436, MAV_CMD_DO_SET_STANDARD_MODE 262) and the names MAVProxy uses.

PX4 custom mode: ``custom_mode = main << 16 | sub << 24`` (``px4_custom_mode.h``); DO_SET_MODE carries main in
param2 and sub in param3. The encoding per mode, and how DO_SET_MODE is read back (``mode_from_custom``), follow
PX4's ``get_mavlink_navigation_mode`` and Commander's DO_SET_MODE decoding, with these decisions for this vehicle:

* ``TERMINATION`` reports as PX4 ≤ 1.15 does: main MANUAL (1) with only MANUAL_INPUT in base_mode (PX4 ≥ 1.16 has
  main 10, which MAVSDK, QGroundControl stable and pymavlink 2.4 do not know). It is never selectable by a mode
  command (MAV_CMD_DO_FLIGHTTERMINATION enters it).
* DO_SET_MODE main MANUAL (1, what MAVProxy's "MANUAL" sends) selects STABILIZED: this multicopter has no
  unstabilised mode, and PX4's multicopter Manual is itself a stabilised attitude mode.
* POSCTL with any sub-mode but 2 (POSITION_SLOW, which this vehicle lacks) selects POSCTL: PX4 never selects ORBIT
  through DO_SET_MODE (sub 1 falls to POSCTL); ORBIT is entered with MAV_CMD_DO_ORBIT only.
* AUTO sub 0 → MISSION (PX4); AUTO READY (1), the retired RTGS (7), PRECLAND (9) and others → None (PX4 rejects
  "unsupported auto mode"); ACRO (5), RATTITUDE (8) → None.
* GOTO (AUTO sub 21, PX4's multicopter Goto mode of 2026) is entered by MAV_CMD_DO_REPOSITION with the change-mode
  flag and a position, and is not user-selectable: DO_SET_MODE 4/21 decodes to it and is denied with the way in.
  Clients older than it (MAVSDK 3/4, pymavlink 2.4's MAVProxy names) show it as Unknown / "UNKNOWN", as they do for
  PX4 itself.

Standard modes (PX4's multicopter mapping): POSCTL → POSITION_HOLD 1, ORBIT → 2, ALTCTL → ALTITUDE_HOLD 4,
RTL → SAFE_RECOVERY 5, MISSION → 6, LAND → 7, TAKEOFF → 8, the others NON_STANDARD 0 with PX4's name.
AVAILABLE_MODES lists the modes in PX4's nav_state order, one message per mode with a 1-based index;
NOT_USER_SELECTABLE marks ORBIT, TERMINATION and GOTO; AUTO_MODE (4, newer than this pymavlink's dialect) marks the modes
that need no pilot (the AUTO modes and OFFBOARD); GOTO is NON_STANDARD with PX4's name "Goto".

GENERIC identity (MAV_IDENTITY 0): a ground station that does not know PX4 decodes a GENERIC vehicle's custom_mode
by its MAV_TYPE, with ArduPilot's numbers (pymavlink's ``mode_mapping_acm`` for a TRICOPTER, which MAVProxy and
DroneKit use), so in that identity custom_mode is the ArduCopter number of the nearest mode (``ACM`` below) and
DO_SET_MODE param2 / SET_MODE custom_mode are read the same way. ArduCopter GUIDED (4) is OFFBOARD while a setpoint
stream exists and HOLD otherwise; GOTO (where DO_REPOSITION targets are flown, as in ArduPilot's GUIDED) and
TAKEOFF (ArduCopter takes off in GUIDED) show as GUIDED; CIRCLE (7) starts an orbit about the current position; TERMINATION shows as 255,
which no ArduCopter mode has.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from pymavlink.dialects.v20 import development as m

from autopilot.core.topics import Mode
from autopilot.core.types import Result

# PX4 custom main modes and sub-modes (px4_custom_mode.h)
MAIN_MANUAL, MAIN_ALTCTL, MAIN_POSCTL, MAIN_AUTO, MAIN_ACRO, MAIN_OFFBOARD, MAIN_STABILIZED = 1, 2, 3, 4, 5, 6, 7
MAIN_RATTITUDE, MAIN_TERMINATION_PX4_1_16 = 8, 10  # not used here (see the module doc)
SUB_AUTO_READY, SUB_AUTO_TAKEOFF, SUB_AUTO_LOITER, SUB_AUTO_MISSION = 1, 2, 3, 4
SUB_AUTO_RTL, SUB_AUTO_LAND, SUB_AUTO_RTGS, SUB_AUTO_FOLLOW_TARGET, SUB_AUTO_PRECLAND = 5, 6, 7, 8, 9
SUB_AUTO_GOTO = 21  # PX4's multicopter Goto mode (2026)
SUB_POSCTL_POSCTL, SUB_POSCTL_ORBIT, SUB_POSCTL_SLOW = 0, 1, 2

# HEARTBEAT base_mode flags (MAV_MODE_FLAG)
FLAG_CUSTOM_MODE_ENABLED, FLAG_AUTO, FLAG_GUIDED, FLAG_STABILIZE = 1, 4, 8, 16
FLAG_MANUAL_INPUT, FLAG_SAFETY_ARMED = 64, 128
AUTO_FLAGS = FLAG_AUTO | FLAG_GUIDED | FLAG_STABILIZE  # PX4's "auto_mode_flags"

# MAV_MODE_PROPERTY (AUTO_MODE is newer than pymavlink 2.4's dialects)
PROPERTY_ADVANCED, PROPERTY_NOT_USER_SELECTABLE, PROPERTY_AUTO_MODE = 1, 2, 4

_MANUAL_FLAGS = FLAG_MANUAL_INPUT | FLAG_STABILIZE
_POSCTL_FLAGS = FLAG_MANUAL_INPUT | FLAG_STABILIZE | FLAG_GUIDED


class ModeInfo(NamedTuple):
    """How one mode of ours looks on MAVLink."""

    main: int  # PX4 custom main mode
    sub: int  # PX4 custom sub-mode
    flags: int  # base_mode flags PX4 adds for it (without CUSTOM_MODE_ENABLED and SAFETY_ARMED)
    standard: int  # MAV_STANDARD_MODE (0 = non-standard)
    name: str  # PX4's mode name (mode_util nav_state_names), sent in AVAILABLE_MODES for non-standard modes
    properties: int  # MAV_MODE_PROPERTY bits
    mavproxy: str  # the name MAVProxy shows for it (pymavlink ``interpret_px4_mode``)


MODES: dict[Mode, ModeInfo] = {
    Mode.STABILIZED: ModeInfo(MAIN_STABILIZED, 0, _MANUAL_FLAGS, 0, "Stabilized", 0, "STABILIZED"),
    Mode.ALTCTL: ModeInfo(MAIN_ALTCTL, 0, _MANUAL_FLAGS, m.MAV_STANDARD_MODE_ALTITUDE_HOLD, "Altitude", 0, "ALTCTL"),
    Mode.POSCTL: ModeInfo(MAIN_POSCTL, SUB_POSCTL_POSCTL, _POSCTL_FLAGS, m.MAV_STANDARD_MODE_POSITION_HOLD,
                          "Position", 0, "POSCTL"),
    Mode.ORBIT: ModeInfo(MAIN_POSCTL, SUB_POSCTL_ORBIT, _POSCTL_FLAGS, m.MAV_STANDARD_MODE_ORBIT, "Orbit",
                         PROPERTY_NOT_USER_SELECTABLE, "POSCTL"),
    Mode.TAKEOFF: ModeInfo(MAIN_AUTO, SUB_AUTO_TAKEOFF, AUTO_FLAGS, m.MAV_STANDARD_MODE_TAKEOFF, "Takeoff",
                           PROPERTY_AUTO_MODE, "TAKEOFF"),
    Mode.HOLD: ModeInfo(MAIN_AUTO, SUB_AUTO_LOITER, AUTO_FLAGS, 0, "Hold", PROPERTY_AUTO_MODE, "LOITER"),
    Mode.MISSION: ModeInfo(MAIN_AUTO, SUB_AUTO_MISSION, AUTO_FLAGS, m.MAV_STANDARD_MODE_MISSION, "Mission",
                           PROPERTY_AUTO_MODE, "MISSION"),
    Mode.RTL: ModeInfo(MAIN_AUTO, SUB_AUTO_RTL, AUTO_FLAGS, m.MAV_STANDARD_MODE_SAFE_RECOVERY, "Return",
                       PROPERTY_AUTO_MODE, "RTL"),
    Mode.LAND: ModeInfo(MAIN_AUTO, SUB_AUTO_LAND, AUTO_FLAGS, m.MAV_STANDARD_MODE_LAND, "Land", PROPERTY_AUTO_MODE,
                        "LAND"),
    Mode.FOLLOW: ModeInfo(MAIN_AUTO, SUB_AUTO_FOLLOW_TARGET, AUTO_FLAGS, 0, "Follow Target", PROPERTY_AUTO_MODE,
                          "FOLLOWME"),
    Mode.OFFBOARD: ModeInfo(MAIN_OFFBOARD, 0, AUTO_FLAGS, 0, "Offboard", PROPERTY_AUTO_MODE, "OFFBOARD"),
    Mode.TERMINATION: ModeInfo(MAIN_MANUAL, 0, FLAG_MANUAL_INPUT, 0, "Termination", PROPERTY_NOT_USER_SELECTABLE,
                               "MANUAL"),
    Mode.GOTO: ModeInfo(MAIN_AUTO, SUB_AUTO_GOTO, AUTO_FLAGS, 0, "Goto",
                        PROPERTY_AUTO_MODE | PROPERTY_NOT_USER_SELECTABLE, "UNKNOWN"),
}

# AVAILABLE_MODES order: PX4's nav_state order (ALTCTL 1, POSCTL 2, MISSION 3, LOITER 4, RTL 5, TERMINATION 13,
# OFFBOARD 14, STAB 15, TAKEOFF 17, LAND 18, FOLLOW_TARGET 19, ORBIT 21, then GOTO); IDLE is not a mode of its own.
AVAILABLE: tuple[Mode, ...] = (Mode.ALTCTL, Mode.POSCTL, Mode.MISSION, Mode.HOLD, Mode.RTL, Mode.TERMINATION,
                               Mode.OFFBOARD, Mode.STABILIZED, Mode.TAKEOFF, Mode.LAND, Mode.FOLLOW, Mode.ORBIT,
                               Mode.GOTO)

# MAVProxy's PX4 mode names (pymavlink ``mavutil.px4_map``) → the mode a DO_SET_MODE of that name selects here
MAVPROXY_NAMES: dict[str, Mode | None] = {
    "MANUAL": Mode.STABILIZED, "STABILIZED": Mode.STABILIZED, "ACRO": None, "RATTITUDE": None,
    "ALTCTL": Mode.ALTCTL, "POSCTL": Mode.POSCTL, "LOITER": Mode.HOLD, "MISSION": Mode.MISSION, "RTL": Mode.RTL,
    "LAND": Mode.LAND, "RTGS": None, "FOLLOWME": Mode.FOLLOW, "OFFBOARD": Mode.OFFBOARD, "TAKEOFF": Mode.TAKEOFF,
}

# ArduCopter mode numbers (GENERIC identity, module doc)
ACM_STABILIZE, ACM_ALT_HOLD, ACM_AUTO, ACM_GUIDED, ACM_LOITER, ACM_RTL, ACM_CIRCLE = 0, 2, 3, 4, 5, 6, 7
ACM_LAND, ACM_POSHOLD, ACM_FOLLOW, ACM_NONE = 9, 16, 23, 255
ACM: dict[Mode, int] = {Mode.STABILIZED: ACM_STABILIZE, Mode.ALTCTL: ACM_ALT_HOLD, Mode.MISSION: ACM_AUTO,
                        Mode.OFFBOARD: ACM_GUIDED, Mode.TAKEOFF: ACM_GUIDED, Mode.HOLD: ACM_LOITER,
                        Mode.RTL: ACM_RTL, Mode.ORBIT: ACM_CIRCLE, Mode.LAND: ACM_LAND, Mode.POSCTL: ACM_POSHOLD,
                        Mode.FOLLOW: ACM_FOLLOW, Mode.TERMINATION: ACM_NONE, Mode.GOTO: ACM_GUIDED}
_BY_ACM: dict[int, Mode] = {ACM_STABILIZE: Mode.STABILIZED, ACM_ALT_HOLD: Mode.ALTCTL, ACM_AUTO: Mode.MISSION,
                            ACM_GUIDED: Mode.OFFBOARD, ACM_LOITER: Mode.HOLD, ACM_RTL: Mode.RTL,
                            ACM_CIRCLE: Mode.ORBIT, ACM_LAND: Mode.LAND, ACM_POSHOLD: Mode.POSCTL,
                            ACM_FOLLOW: Mode.FOLLOW}

_AUTO_SUBS: dict[int, Mode] = {0: Mode.MISSION, SUB_AUTO_TAKEOFF: Mode.TAKEOFF, SUB_AUTO_LOITER: Mode.HOLD,
                               SUB_AUTO_MISSION: Mode.MISSION, SUB_AUTO_RTL: Mode.RTL, SUB_AUTO_LAND: Mode.LAND,
                               SUB_AUTO_FOLLOW_TARGET: Mode.FOLLOW, SUB_AUTO_GOTO: Mode.GOTO}
_BY_STANDARD: dict[int, Mode] = {i.standard: mode for mode, i in MODES.items() if i.standard}


def custom_mode(mode: Mode, px4: bool = True) -> int:
    """HEARTBEAT / CURRENT_MODE custom_mode of a mode: PX4's main << 16 | sub << 24, or the ArduCopter number in the
    GENERIC identity (module doc)."""
    if not px4:
        return ACM[mode]
    i = MODES[mode]
    return (i.main << 16) | (i.sub << 24)


def mode_from_acm(number: int) -> Mode | None:
    """The mode an ArduCopter mode number selects in the GENERIC identity (GUIDED → OFFBOARD, which the caller
    turns into HOLD without a setpoint stream; None: no such mode here)."""
    return _BY_ACM.get(number)


def mode_from_set_mode(param2: float, param3: float, px4: bool = True) -> Mode | None:
    """The mode a DO_SET_MODE selects (param2 main / param3 sub for PX4, param2 the ArduCopter number for GENERIC);
    None when this vehicle has none or the numbers are not integers."""
    if not (math.isfinite(param2) and math.isfinite(param3)) or param2 != int(param2) or param3 != int(param3):
        return None
    return mode_from_custom(int(param2), int(param3)) if px4 else mode_from_acm(int(param2))


def mode_from_custom_word(custom: int, px4: bool = True) -> Mode | None:
    """The mode a SET_MODE message's custom_mode word selects (PX4 layout, or the ArduCopter number for GENERIC)."""
    if px4:
        return mode_from_custom(*split_custom_mode(custom))
    return mode_from_acm(custom)


def split_custom_mode(custom: int) -> tuple[int, int]:
    """(main, sub) of a PX4 custom_mode word."""
    return (custom >> 16) & 0xFF, (custom >> 24) & 0xFF


def mode_from_custom(main: int, sub: int) -> Mode | None:
    """The mode a DO_SET_MODE (param2 main, param3 sub) selects, or None when this vehicle has none (module doc)."""
    if main == MAIN_AUTO:
        return _AUTO_SUBS.get(sub)
    if main == MAIN_POSCTL:
        return None if sub == SUB_POSCTL_SLOW else Mode.POSCTL
    return {MAIN_MANUAL: Mode.STABILIZED, MAIN_STABILIZED: Mode.STABILIZED, MAIN_ALTCTL: Mode.ALTCTL,
            MAIN_OFFBOARD: Mode.OFFBOARD}.get(main)


def base_mode(mode: Mode, armed: bool) -> int:
    """HEARTBEAT base_mode as PX4 sends it: CUSTOM_MODE_ENABLED, the mode's flags, SAFETY_ARMED when armed."""
    return FLAG_CUSTOM_MODE_ENABLED | MODES[mode].flags | (FLAG_SAFETY_ARMED if armed else 0)


def standard_mode(mode: Mode) -> int:
    """MAV_STANDARD_MODE of a mode (0 = non-standard)."""
    return MODES[mode].standard


def mode_name(mode: Mode) -> str:
    """PX4's display name of a mode ("Position", "Hold", "Follow Target", …)."""
    return MODES[mode].name


def properties(mode: Mode) -> int:
    """MAV_MODE_PROPERTY bits of a mode."""
    return MODES[mode].properties


def is_user_selectable(mode: Mode) -> bool:
    return not MODES[mode].properties & PROPERTY_NOT_USER_SELECTABLE


def mavproxy_name(mode: Mode) -> str:
    """The name MAVProxy shows for the mode in the HEARTBEAT (ORBIT shows as POSCTL, TERMINATION as MANUAL)."""
    return MODES[mode].mavproxy


class StandardModeRequest(NamedTuple):
    """MAV_CMD_DO_SET_STANDARD_MODE decoded: ``mode`` to hand to the vehicle (which answers ACCEPTED or
    TEMPORARILY_REJECTED), or None with the MAV_RESULT to answer and why."""

    mode: Mode | None
    result: int  # ACCEPTED when mode is set; FAILED (unsupported, as PX4) or DENIED (not selectable) otherwise
    reason: str


def mode_from_standard(standard: float) -> Mode | None:
    """The mode a MAV_STANDARD_MODE value stands for here (None: unsupported, including non-integers and NaN)."""
    if not math.isfinite(standard) or standard != int(standard):
        return None
    return _BY_STANDARD.get(int(standard))


def decode_set_standard_mode(param1: float) -> StandardModeRequest:
    """DO_SET_STANDARD_MODE param1 → the mode to select, or the refusal (FAILED for a mode this vehicle does not
    have, as PX4; DENIED for ORBIT, which is entered with MAV_CMD_DO_ORBIT)."""
    mode = mode_from_standard(param1)
    if mode is None:
        return StandardModeRequest(None, int(Result.FAILED), f"standard mode {param1:g} is not supported "
                                   "(1 position, 4 altitude, 5 return, 6 mission, 7 land, 8 takeoff)")
    if not is_user_selectable(mode):
        return StandardModeRequest(None, int(Result.DENIED),
                                   f"{mode_name(mode).lower()} is not selectable as a mode: use MAV_CMD_DO_ORBIT")
    return StandardModeRequest(mode, int(Result.ACCEPTED), "")


def _available(index: int, px4: bool) -> m.MAVLink_available_modes_message:
    mode = AVAILABLE[index - 1]
    i = MODES[mode]
    name = b"" if i.standard else i.name.encode()
    props = i.properties | (PROPERTY_NOT_USER_SELECTABLE if not px4 and mode is Mode.TAKEOFF else 0)
    return m.MAVLink_available_modes_message(len(AVAILABLE), index, i.standard, custom_mode(mode, px4), props, name)


def available_modes(index: int = 0, px4: bool = True) -> tuple[m.MAVLink_available_modes_message, ...]:
    """AVAILABLE_MODES for MAV_CMD_REQUEST_MESSAGE 435: ``index`` (param2) 0 = every mode, one message each, else
    the 1-based mode; empty when the index is out of range (answer DENIED). In the GENERIC identity TAKEOFF shares
    GUIDED's number, so it is listed as not selectable (MAV_CMD_NAV_TAKEOFF enters it)."""
    if index == 0:
        return tuple(_available(k, px4) for k in range(1, len(AVAILABLE) + 1))
    if 1 <= index <= len(AVAILABLE):
        return (_available(index, px4),)
    return ()


def current_mode(mode: Mode, intended: Mode | None = None, px4: bool = True) -> m.MAVLink_current_mode_message:
    """CURRENT_MODE (436): the mode flown and the one the user asked for (``intended``; None = the same, e.g. no
    failsafe overriding the user's choice)."""
    return m.MAVLink_current_mode_message(standard_mode(mode), custom_mode(mode, px4),
                                          custom_mode(intended if intended is not None else mode, px4))


MODES_SEQ = 1  # AVAILABLE_MODES_MONITOR's sequence: the modes above never change while the vehicle runs


def available_modes_monitor() -> m.MAVLink_available_modes_monitor_message:
    """AVAILABLE_MODES_MONITOR (437), streamed at PX4's 0.3 Hz: a ground station that sees its ``seq`` change asks
    for AVAILABLE_MODES again (QGroundControl's StandardModes). This vehicle's modes are fixed, so it never
    changes (PX4 sends it only after its first change, e.g. an external mode registering)."""
    return m.MAVLink_available_modes_monitor_message(MODES_SEQ)

