"""Flight modes and the pure transition function (PX4 style: a table of allowed transitions, a reason when not)."""
from __future__ import annotations

from autopilot.core.topics import Mode

__all__ = ["AIRBORNE", "TRANSITIONS", "Mode", "transition"]


AIRBORNE = {Mode.TAKEOFF, Mode.HOLD, Mode.POSCTL, Mode.OFFBOARD, Mode.LAND, Mode.RTL}

# TRANSITIONS[current] = modes that may be requested from it while armed (IDLE ↔ TAKEOFF is the only way up).
TRANSITIONS: dict[Mode, frozenset[Mode]] = {
    Mode.IDLE: frozenset({Mode.TAKEOFF, Mode.HOLD, Mode.IDLE}),
    Mode.TAKEOFF: frozenset({Mode.HOLD, Mode.LAND, Mode.RTL, Mode.POSCTL, Mode.OFFBOARD, Mode.TAKEOFF}),
    Mode.HOLD: frozenset({Mode.HOLD, Mode.LAND, Mode.RTL, Mode.POSCTL, Mode.OFFBOARD, Mode.TAKEOFF}),
    Mode.POSCTL: frozenset({Mode.HOLD, Mode.LAND, Mode.RTL, Mode.POSCTL, Mode.OFFBOARD}),
    Mode.OFFBOARD: frozenset({Mode.HOLD, Mode.LAND, Mode.RTL, Mode.POSCTL, Mode.OFFBOARD}),
    Mode.LAND: frozenset({Mode.HOLD, Mode.LAND, Mode.RTL, Mode.POSCTL, Mode.TAKEOFF}),
    Mode.RTL: frozenset({Mode.HOLD, Mode.LAND, Mode.RTL, Mode.POSCTL}),
}


def transition(current: Mode, requested: Mode, armed: bool, landed: bool) -> tuple[Mode, str]:
    """(new mode, "" if accepted else the reason). Pure.

    On the ground (landed) only IDLE, TAKEOFF and HOLD may be requested; HOLD on the ground stays IDLE (MAVSDK
    sends HOLD before arming, and PX4 accepts it). Airborne modes need the vehicle armed.
    """
    if landed or not armed:
        if requested in (Mode.IDLE, Mode.HOLD):
            return Mode.IDLE, ""
        if requested is Mode.TAKEOFF:
            return (Mode.TAKEOFF, "") if armed else (current, "takeoff refused: vehicle is disarmed")
        if requested in (Mode.LAND, Mode.POSCTL, Mode.RTL, Mode.OFFBOARD) and not armed:
            return current, f"{requested.value} refused: vehicle is disarmed"
        if requested is Mode.LAND:
            return Mode.IDLE, ""
        return current, f"{requested.value} refused: vehicle is on the ground (take off first)"
    if requested in TRANSITIONS[current]:
        return requested, ""
    return current, f"{requested.value} refused from {current.value}"
