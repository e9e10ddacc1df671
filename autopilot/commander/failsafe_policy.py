"""Failsafe policy (pure; PX4's commander/failsafe/failsafe.cpp): which condition asks for which action, with the
parameters that choose it.

Every monitored condition that holds proposes an (action, reason); the engine (``failsafe.py``) decides among them.
Each PX4 parameter that selects an action has its own enum here with PX4's numbers, and an explicit table from it
to the action scale (``core.types.FailsafeAction``): nothing relies on two numberings happening to coincide. A
value inside the parameter's range that names no action (NAV_DLL_ACT 4, unused in PX4 too) takes the table's
stated fallback.
Levels latch: once a battery level or a loss of control has been reached it does not clear on noise. Times are
seconds of whichever clock the input comes from: vehicle time for the vehicle's own signals, wall time for the
link to people (the caller computes the GCS heartbeat age).
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from enum import IntEnum, IntFlag
from typing import Final

from autopilot.core.cycle import FailsafeInputs
from autopilot.core.params import INT32, ParamDef
from autopilot.core.topics import Mode
from autopilot.core.types import FailsafeAction as Action


class DllAct(IntEnum):
    """NAV_DLL_ACT: the ground-station link loss action (PX4's values; 4 is unused)."""

    DISABLED = 0
    HOLD = 1
    RETURN = 2
    LAND = 3
    TERMINATE = 5


class RclAct(IntEnum):
    """NAV_RCL_ACT: the manual-control loss action in a manual mode (PX4's values)."""

    HOLD = 1
    RETURN = 2
    LAND = 3
    TERMINATE = 5


class GfAction(IntEnum):
    """GF_ACTION: the geofence action (PX4's values)."""

    NONE = 0
    WARNING = 1
    HOLD = 2
    RETURN = 3
    TERMINATE = 4
    LAND = 5


class GfContAction(IntEnum):
    """GF_CONT_ACTION: the contingency geofence action (PX4's GF_ACTION numbers; no termination: 4 is unused)."""

    NONE = 0
    WARNING = 1
    HOLD = 2
    RETURN = 3
    LAND = 5


class PosFsAct(IntEnum):
    """COM_POS_FS_ACT: the position (GPS) loss action in the position modes (this vehicle's parameter; hold and
    return need the position that is lost, so the commander lands instead)."""

    HOLD = 2
    RETURN = 3
    LAND = 4
    TERMINATE = 5


class OblRcAct(IntEnum):
    """COM_OBL_RC_ACT: the mode after the offboard stream is lost (PX4's values)."""

    POSITION = 0
    ALTITUDE = 1
    MANUAL = 2
    RETURN = 3
    LAND = 4
    HOLD = 5
    TERMINATE = 6


DLL_ACTIONS: Final[dict[int, Action]] = {DllAct.DISABLED: Action.WARN, DllAct.HOLD: Action.HOLD, DllAct.RETURN: Action.RTL,
                      DllAct.LAND: Action.LAND, DllAct.TERMINATE: Action.TERMINATE}  # disabled still warns
RCL_ACTIONS: Final[dict[int, Action]] = {RclAct.HOLD: Action.HOLD, RclAct.RETURN: Action.RTL, RclAct.LAND: Action.LAND,
                      RclAct.TERMINATE: Action.TERMINATE}
GF_ACTIONS: Final[dict[int, Action]] = {GfAction.NONE: Action.NONE, GfAction.WARNING: Action.WARN, GfAction.HOLD: Action.HOLD,
                     GfAction.RETURN: Action.RTL, GfAction.TERMINATE: Action.TERMINATE, GfAction.LAND: Action.LAND}
# GF_CONT_ACTION 4 (terminate in GF_ACTION) names no action here: it holds
GF_CONT_ACTIONS: Final[dict[int, Action]] = {GfContAction.NONE: Action.NONE, GfContAction.WARNING: Action.WARN,
                                             GfContAction.HOLD: Action.HOLD, GfContAction.RETURN: Action.RTL,
                                             GfContAction.LAND: Action.LAND}
POS_FS_ACTIONS: Final[dict[int, Action]] = {PosFsAct.HOLD: Action.HOLD, PosFsAct.RETURN: Action.RTL, PosFsAct.LAND: Action.LAND,
                         PosFsAct.TERMINATE: Action.TERMINATE}
# the mode of each COM_OBL_RC_ACT (TERMINATE has none: the flight is terminated)
OBL_RC_MODES: Final[dict[int, Mode]] = {OblRcAct.POSITION: Mode.POSCTL, OblRcAct.ALTITUDE: Mode.ALTCTL,
                       OblRcAct.MANUAL: Mode.STABILIZED, OblRcAct.RETURN: Mode.RTL, OblRcAct.LAND: Mode.LAND,
                       OblRcAct.HOLD: Mode.HOLD}
_MANUAL_MODES: Final = frozenset({Mode.POSCTL, Mode.ALTCTL, Mode.STABILIZED})

FAILSAFE_PARAMS = [
    ParamDef("COM_SENS_LOSS_T", 0.5, 0.1, 5.0, "s", "HIL_SENSOR silence (wall time) that cuts the motors"),
    ParamDef("SYS_FAILURE_EN", 0, 0, 1, "", "Accept MAV_CMD_INJECT_FAILURE (forwarded to the simulator)", INT32),
    ParamDef("COM_DL_LOSS_T", 10.0, 5.0, 300.0, "s", "GCS heartbeat loss time before the GCS failsafe"),
    ParamDef("NAV_DLL_ACT", 0, 0, 5, "", "GCS loss action: 0 none, 1 hold, 2 return, 3 land, 5 terminate (4 is "
             "unused, as in PX4)", INT32),
    ParamDef("COM_RC_LOSS_T", 0.5, 0.1, 35.0, "s", "Manual control (MANUAL_CONTROL) loss time in a manual mode"),
    ParamDef("NAV_RCL_ACT", 2, 1, 5, "", "Manual control loss action: 1 hold, 2 return, 3 land, 5 terminate",
             INT32),
    ParamDef("COM_RCL_EXCEPT", 0, 0, 31, "", "Modes where a lost pilot (manual control) is ignored, a bitmask: "
             "1 mission, 2 hold and takeoff, 4 offboard (8 external and 16 altitude cruise: no such modes here)",
             INT32),
    ParamDef("BAT_LOW_THR", 0.15, 0.05, 0.6, "", "Battery remaining (the onboard estimate): warn below this"),
    ParamDef("BAT_CRIT_THR", 0.07, 0.03, 0.5, "", "Battery remaining: land (COM_LOW_BAT_ACT) below this"),
    ParamDef("BAT_EMERGEN_THR", 0.05, 0.01, 0.3, "", "Battery remaining: land now below this"),
    ParamDef("FD_FAIL_ANGLE", 60.0, 20.0, 180.0, "deg", "Loss of control: roll or pitch beyond this ..."),
    ParamDef("FD_FAIL_RATE", 8.0, 2.0, 40.0, "rad/s", "Loss of control: body rate beyond this (a rotor-out spin) ..."),
    ParamDef("FD_FAIL_TIME", 0.3, 0.02, 5.0, "s", "... or the angle limit, for this long terminates the flight"),
    ParamDef("GF_MAX_HOR_DIST", 0.0, 0.0, 10000.0, "m", "Geofence: horizontal distance from home (0 = off)"),
    ParamDef("GF_MAX_VER_DIST", 0.0, 0.0, 10000.0, "m", "Geofence: height above home (0 = off)"),
    ParamDef("GF_ACTION", 2, 0, 5, "", "Geofence action, taken at the breach: 0 none, 1 warning, 2 hold, "
             "3 return, 4 terminate, 5 land", INT32),
    ParamDef("GF_SOURCE", 0, 0, 1, "", "Geofence breach checked on: 0 the position estimate, 1 the GNSS receiver "
             "(the estimate while it has no fresh 3D fix)", INT32),
    ParamDef("GF_CONT_H_MARGIN", 0.0, 0.0, 10000.0, "m", "Contingency geofence: GF_CONT_ACTION within this "
             "horizontal distance of GF_MAX_HOR_DIST or of a fence polygon or circle (0 = off); contingency "
             "geofence areas of the fence plan replace it for the polygons and circles"),
    ParamDef("GF_CONT_ACTION", 2, 0, 5, "", "Contingency geofence action: 0 none, 1 warning, 2 hold, 3 return, "
             "5 land (4 is unused: hold)", INT32),
    ParamDef("COM_POS_FS_ACT", 4, 2, 5, "", "Position (GPS) loss action in position modes: 4 land, 5 terminate "
             "(2 hold and 3 return need the lost position: they land)", INT32),
]


class RclExcept(IntFlag):
    """COM_RCL_EXCEPT: the modes where the manual-control loss failsafe does not act (PX4's bits)."""

    MISSION = 1
    HOLD = 2  # hold and takeoff (PX4's AUTO.LOITER and AUTO.TAKEOFF)
    OFFBOARD = 4
    EXTERNAL = 8  # an external (ROS 2) mode: none here
    ALTITUDE_CRUISE = 16  # none here


_RCL_EXCEPTED: Final[dict[Mode, int]] = {Mode.MISSION: RclExcept.MISSION, Mode.HOLD: RclExcept.HOLD, Mode.TAKEOFF: RclExcept.HOLD,
                        Mode.OFFBOARD: RclExcept.OFFBOARD}
_RCL_NEVER: Final = frozenset({Mode.RTL, Mode.LAND, Mode.TERMINATION})


def manual_control_lost(mode: Mode, alive: bool, seen: bool, rcl_except: int) -> bool:
    """Whether the manual-control loss failsafe (NAV_RCL_ACT) acts now, as PX4's: in a manual mode whenever the
    sticks are not alive (within COM_RC_LOSS_T); in any other mode once a pilot has been seen (``seen``: manual
    control received since start-up) and has gone quiet, unless COM_RCL_EXCEPT (``rcl_except``) excepts the mode.
    Never in RTL or LAND: the loss action could only bring the vehicle to where it is already going."""
    if alive:
        return False
    if mode in _MANUAL_MODES:
        return True
    if not seen or mode in _RCL_NEVER:
        return False
    bit = _RCL_EXCEPTED.get(mode)
    return bit is None or not (rcl_except & bit)


def geofence_cont_action(value: float) -> Action:
    """The action of a GF_CONT_ACTION value (``GfContAction``; 4, unused, holds)."""
    return GF_CONT_ACTIONS.get(int(value), Action.HOLD)


def geofence_restricts(value: float) -> bool:
    """Whether GF_ACTION ``value`` keeps missions and commanded targets inside the fence, as PX4's Navigator
    (geofence_allows_position): every action but none and warning."""
    return GF_ACTIONS.get(int(value), Action.HOLD) > Action.WARN


def geofence_cont_restricts(value: float) -> bool:
    """Whether GF_CONT_ACTION ``value`` keeps arming, missions and commanded targets out of the margin, as PX4's:
    hold, return and land do; warning and none only report."""
    return geofence_cont_action(value) > Action.WARN


def offboard_loss_mode(act: int, manual_alive: bool) -> Mode | None:
    """The mode COM_OBL_RC_ACT (``act``, an ``OblRcAct``) asks for once the offboard stream is lost; None:
    terminate. A manual mode without sticks degrades to HOLD, as PX4 does."""
    if act == OblRcAct.TERMINATE:
        return None
    mode = OBL_RC_MODES.get(act)
    if mode is None or (mode in _MANUAL_MODES and not manual_alive):
        return Mode.HOLD
    return mode


class FailsafePolicy:
    """The conditions and their actions; ``propose`` returns every (action, reason) that holds now."""

    def __init__(self, values: dict[str, float]) -> None:
        self.p = dict(values)
        self.terminated = False  # loss of control happened: final
        self._battery_level = Action.NONE  # latched
        self._battery_emergency = False  # latched
        self._tilt_since: float | None = None  # [s] when the loss-of-control condition began

    def propose(self, i: FailsafeInputs) -> list[tuple[Action, str]]:
        p = self.p
        out: list[tuple[Action, str]] = []
        if i.armed and i.airborne:
            # loss of control → termination (final)
            if i.tilt_rad > math.radians(p["FD_FAIL_ANGLE"]) or i.rate_rad_s > p["FD_FAIL_RATE"]:
                if self._tilt_since is None:
                    self._tilt_since = i.t_s
                if i.t_s - self._tilt_since >= p["FD_FAIL_TIME"] - 1e-9:
                    self.terminated = True
            else:
                self._tilt_since = None
            if i.estimator_invalid:
                out.append((Action.LAND, "estimator unhealthy"))
            if i.position_invalid:
                out.append((POS_FS_ACTIONS.get(int(p["COM_POS_FS_ACT"]), Action.LAND), "position lost (no GPS)"))
            if i.gcs_age_s is not None and i.gcs_age_s >= p["COM_DL_LOSS_T"]:
                out.append((DLL_ACTIONS.get(int(p["NAV_DLL_ACT"]), Action.WARN), "GCS link lost"))
            if i.manual_control_lost:
                out.append((RCL_ACTIONS.get(int(p["NAV_RCL_ACT"]), Action.RTL), "manual control lost"))
            if i.geofence_breach:
                act = GF_ACTIONS.get(int(p["GF_ACTION"]), Action.HOLD)
                if act is not Action.NONE:
                    out.append((act, f"emergency geofence breach ({i.geofence_breach})"))
            if i.geofence_cont_breach:  # within the margin: applied once as it begins, as every condition
                act = geofence_cont_action(p["GF_CONT_ACTION"])
                if act is not Action.NONE:
                    out.append((act, f"contingency geofence ({i.geofence_cont_breach})"))
        if i.battery_remaining is not None:
            level = (Action.LAND if i.battery_remaining < p["BAT_CRIT_THR"] else
                     Action.WARN if i.battery_remaining < p["BAT_LOW_THR"] else Action.NONE)
            self._battery_level = max(self._battery_level, level)  # latched: no flapping on noise
            if i.battery_remaining < p["BAT_EMERGEN_THR"]:
                self._battery_level = Action.LAND
                self._battery_emergency = True
            if self._battery_level is Action.LAND:
                name = "battery emergency" if self._battery_emergency else "battery critical"
                out.append((Action.LAND if i.airborne else Action.WARN, name))
            elif self._battery_level is Action.WARN:
                out.append((Action.WARN, "battery low"))
        if self.terminated:
            out.append((Action.TERMINATE, "loss of control"))
        return out
