"""How the vehicle presents itself on MAVLink: ids, autopilot identity, PX4 custom-mode encoding of the modes."""
from __future__ import annotations

from autopilot.commander.modes import Mode
from autopilot.core.params import INT32, ParamDef

PARAMS = [
    ParamDef("MAV_SYS_ID", 1, 1, 250, "", "MAVLink system id of this vehicle", INT32, in_flight=False),
    ParamDef("MAV_COMP_ID", 1, 1, 254, "", "MAVLink component id of the autopilot", INT32, in_flight=False),
    ParamDef("MAV_IDENTITY", 0, 0, 1, "", "HEARTBEAT autopilot: 0 GENERIC (PX4 mode encoding), 1 PX4", INT32,
             in_flight=False),
]

# PX4 custom_mode = main << 16 | sub << 24 (px4_custom_mode.h); MAVSDK decodes GENERIC the same way.
MAIN_MANUAL, MAIN_ALTCTL, MAIN_POSCTL, MAIN_AUTO, MAIN_ACRO, MAIN_OFFBOARD = 1, 2, 3, 4, 5, 6
SUB_READY, SUB_TAKEOFF, SUB_LOITER, SUB_MISSION, SUB_RTL, SUB_LAND = 1, 2, 3, 4, 5, 6

MODE_TO_PX4: dict[Mode, tuple[int, int]] = {
    Mode.IDLE: (MAIN_AUTO, SUB_LOITER),  # on the ground PX4 reports the selected mode; HOLD is the default
    Mode.HOLD: (MAIN_AUTO, SUB_LOITER),
    Mode.TAKEOFF: (MAIN_AUTO, SUB_TAKEOFF),
    Mode.LAND: (MAIN_AUTO, SUB_LAND),
    Mode.RTL: (MAIN_AUTO, SUB_RTL),
    Mode.POSCTL: (MAIN_POSCTL, 0),
    Mode.OFFBOARD: (MAIN_OFFBOARD, 0),
}


def custom_mode(mode: Mode) -> int:
    main, sub = MODE_TO_PX4[mode]
    return (main << 16) | (sub << 24)


def mode_from_px4(main: int, sub: int) -> Mode | None:
    """The mode a DO_SET_MODE (main, sub) asks for, or None when the vehicle has no such mode."""
    if main == MAIN_AUTO:
        return {SUB_LOITER: Mode.HOLD, SUB_TAKEOFF: Mode.TAKEOFF, SUB_LAND: Mode.LAND, SUB_RTL: Mode.RTL}.get(sub)
    if main == MAIN_POSCTL:
        return Mode.POSCTL
    if main == MAIN_OFFBOARD:
        return Mode.OFFBOARD
    return None
