"""Flight modes: what each one needs before it may be entered, as a table, and the pure check (PX4's mode
requirements). A refused request returns the reason, which goes to COMMAND_ACK and STATUSTEXT."""
from __future__ import annotations

from typing import NamedTuple

from autopilot.core.topics import Mode

__all__ = ["AUTO_MODES", "MANUAL_MODES", "Mode", "ModeInputs", "REQUIREMENTS", "refusal"]


class ModeInputs(NamedTuple):
    """What the mode requirements are checked against."""

    armed: bool
    landed: bool
    attitude_ok: bool
    height_ok: bool
    position_ok: bool
    home: bool  # a home position exists
    mission: bool  # a mission plan with items exists
    offboard: bool  # an offboard setpoint stream is alive (within COM_OF_LOSS_T)
    offboard_position: bool  # ... and it needs a position estimate (position / velocity / acceleration setpoints)
    manual: bool  # manual control (sticks) is alive (within COM_RC_LOSS_T)
    terminated: bool


_POS = ("attitude", "height", "position")
REQUIREMENTS: dict[Mode, tuple[str, ...]] = {
    Mode.STABILIZED: ("attitude", "manual"),
    Mode.ALTCTL: ("attitude", "height", "manual"),
    Mode.POSCTL: (*_POS, "manual"),
    Mode.TAKEOFF: (*_POS, "armed"),
    Mode.HOLD: _POS,
    Mode.MISSION: (*_POS, "mission"),
    Mode.RTL: (*_POS, "home"),
    Mode.LAND: ("attitude", "height"),
    Mode.FOLLOW: _POS,
    Mode.ORBIT: _POS,
    Mode.OFFBOARD: ("attitude", "offboard"),
    Mode.TERMINATION: (),
}
MANUAL_MODES = frozenset({Mode.STABILIZED, Mode.ALTCTL, Mode.POSCTL})
AUTO_MODES = frozenset({Mode.TAKEOFF, Mode.HOLD, Mode.MISSION, Mode.RTL, Mode.LAND, Mode.FOLLOW, Mode.ORBIT})

_WHY = {
    "attitude": "no attitude estimate", "height": "no height estimate", "position": "no position estimate",
    "armed": "vehicle is disarmed", "home": "no home position", "mission": "no mission uploaded",
    "offboard": "no offboard setpoint stream (send setpoints at >= 2 Hz first)",
    "manual": "no manual control input (send MANUAL_CONTROL first)",
}


def _ok(need: str, i: ModeInputs) -> bool:
    return bool(getattr(i, {"attitude": "attitude_ok", "height": "height_ok", "position": "position_ok"}.get(need, need)))


def refusal(current: Mode, requested: Mode, i: ModeInputs) -> str:
    """"" when ``requested`` may be entered now, else the reason (a pilot can act on it)."""
    if i.terminated:
        return f"{requested.value} refused: flight terminated (reboot required)"
    if requested is Mode.TERMINATION:
        return "termination is entered with MAV_CMD_DO_FLIGHTTERMINATION"
    needs = REQUIREMENTS[requested]
    if requested is Mode.OFFBOARD and i.offboard_position:  # a trajectory stream needs a position estimate
        needs = (*needs, "position")
    missing = [n for n in needs if not _ok(n, i)]
    if requested is Mode.LAND:
        return ""  # always allowed (PX4: an emergency mode); without an estimate it descends as it can
    if missing:
        return f"{requested.value} refused: " + ", ".join(_WHY[n] for n in missing)
    return ""
