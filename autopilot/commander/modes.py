"""Flight modes: what each one needs before it may be entered, as a table, and the pure check (PX4's mode
requirements). A refused request returns the reason, which goes to COMMAND_ACK and STATUSTEXT."""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from typing import ClassVar

from autopilot.core.record import Record
from autopilot.core.topics import Mode

__all__ = ["AUTO_MODES", "MANUAL_MODES", "Mode", "ModeInputs", "REQUIREMENTS", "cannot_run", "refusal"]


class ModeInputs(Record):
    """What the mode requirements are checked against (built every cycle: a compiled Record, core/record.py)."""

    _fields: ClassVar[tuple[str, ...]] = ("armed", "landed", "attitude_ok", "height_ok", "position_ok", "home",
                                          "mission", "offboard", "offboard_position", "manual", "terminated",
                                          "throttle_low")

    def __init__(self, armed: bool, landed: bool, attitude_ok: bool, height_ok: bool, position_ok: bool, home: bool,
                 mission: bool, offboard: bool, offboard_position: bool, manual: bool, terminated: bool,
                 throttle_low: bool = False) -> None:
        self.armed = armed
        self.landed = landed
        self.attitude_ok = attitude_ok
        self.height_ok = height_ok
        self.position_ok = position_ok
        self.home = home  # a home position exists
        self.mission = mission  # a mission plan with items exists
        self.offboard = offboard  # an offboard setpoint stream is alive (within COM_OF_LOSS_T)
        self.offboard_position = offboard_position  # ... and it needs a position estimate (pos / vel / acc setpoints)
        self.manual = manual  # manual control (sticks) is alive (within COM_RC_LOSS_T)
        self.terminated = terminated
        self.throttle_low = throttle_low  # the fresh throttle stick is below COM_MAN_THR_MIN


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
    Mode.GOTO: _POS,
    Mode.OFFBOARD: ("attitude", "offboard"),
    Mode.TERMINATION: (),
}
MANUAL_MODES = frozenset({Mode.STABILIZED, Mode.ALTCTL, Mode.POSCTL})
AUTO_MODES = frozenset({Mode.TAKEOFF, Mode.HOLD, Mode.MISSION, Mode.RTL, Mode.LAND, Mode.FOLLOW, Mode.ORBIT,
                        Mode.GOTO})

_WHY = {
    "attitude": "no attitude estimate", "height": "no height estimate", "position": "no position estimate",
    "armed": "vehicle is disarmed", "home": "no home position", "mission": "no mission uploaded",
    "offboard": "no offboard setpoint stream (send setpoints at >= 2 Hz first)",
    "manual": "no manual control input (send MANUAL_CONTROL first)",
}


def _ok(need: str, i: ModeInputs) -> bool:
    return bool(getattr(i, {"attitude": "attitude_ok", "height": "height_ok", "position": "position_ok"}.get(need, need)))


def _missing(mode: Mode, i: ModeInputs) -> list[str]:
    if mode in (Mode.LAND, Mode.TERMINATION):
        return []  # LAND: always allowed (PX4: an emergency mode); without an estimate it descends as it can
    needs = REQUIREMENTS[mode]
    if mode is Mode.OFFBOARD and i.offboard_position:  # a trajectory stream needs a position estimate
        needs = (*needs, "position")
    return [n for n in needs if not _ok(n, i)]


def refusal(current: Mode, requested: Mode, i: ModeInputs) -> str:
    """"" when ``requested`` may be entered now, else the reason (a pilot can act on it). As PX4's
    UserModeIntention: while disarmed every mode may be selected ("always allow mode change while disarmed");
    arming is then refused until it can run (``cannot_run``, a pre-arm check)."""
    if i.terminated:
        return f"{requested.value} refused: flight terminated (reboot required)"
    if requested is Mode.TERMINATION:
        return "termination is entered with MAV_CMD_DO_FLIGHTTERMINATION"
    if not i.armed and requested is not Mode.TAKEOFF:
        return ""
    missing = _missing(requested, i)
    if missing:
        return f"{requested.value} refused: " + ", ".join(_WHY[n] for n in missing)
    if requested is Mode.STABILIZED and i.throttle_low and not i.landed:
        # a takeover into manual thrust with the stick low would drop the vehicle (PX4's COM_MAN_THR_MIN)
        return f"{requested.value} refused: throttle stick below COM_MAN_THR_MIN (raise it first)"
    return ""


def cannot_run(mode: Mode, i: ModeInputs, covered: tuple[str, ...] = ()) -> list[str]:
    """Why ``mode`` could not fly now (PX4's canRun as an arming check), leaving out being armed and the needs in
    ``covered`` (those other pre-arm checks already name: the estimates)."""
    return [_WHY[n] for n in _missing(mode, i) if n != "armed" and n not in covered]
