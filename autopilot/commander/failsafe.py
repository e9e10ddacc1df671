"""Failsafe decisions (pure): a function of the inputs and the time, unit-tested table by table with injected time.

Each monitored condition proposes an action; the most severe wins (NONE < WARN < HOLD < RTL < LAND < TERMINATE),
and termination is final (PX4 failsafe engine rules, docs/mavlink.md §4). Levels latch: once a battery level
or a loss of control has been reached it does not clear on noise (battery hysteresis). Thresholds and actions are
parameters (``FAILSAFE_PARAMS``); times are seconds of whichever clock the input comes from: vehicle time for
the vehicle's own signals, wall time for the link to people (the caller computes the GCS heartbeat age).
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math

from autopilot.core.cycle import FailsafeDecision, FailsafeInputs
from autopilot.core.params import INT32, ParamDef
from autopilot.core.types import FailsafeAction as Action


# PX4's enums → action: NAV_DLL_ACT / NAV_RCL_ACT (1 hold, 2 return, 3 land, 5 terminate) and GF_ACTION
# (0 none, 1 warning, 2 hold, 3 return, 4 terminate, 5 land)
GCS_ACTIONS = {0: Action.NONE, 1: Action.HOLD, 2: Action.RTL, 3: Action.LAND, 5: Action.TERMINATE}
RC_ACTIONS = {1: Action.HOLD, 2: Action.RTL, 3: Action.LAND, 5: Action.TERMINATE}
FENCE_ACTIONS = {0: Action.NONE, 1: Action.WARN, 2: Action.HOLD, 3: Action.RTL, 4: Action.TERMINATE, 5: Action.LAND}

FAILSAFE_PARAMS = [
    ParamDef("COM_SENS_LOSS_T", 0.5, 0.1, 5.0, "s", "HIL_SENSOR silence (wall time) that cuts the motors"),
    ParamDef("SYS_FAILURE_EN", 0, 0, 1, "", "Accept MAV_CMD_INJECT_FAILURE (forwarded to the simulator)", INT32),
    ParamDef("COM_DL_LOSS_T", 10.0, 5.0, 300.0, "s", "GCS heartbeat loss time before the GCS failsafe"),
    ParamDef("NAV_DLL_ACT", 0, 0, 5, "", "GCS loss action: 0 none, 1 hold, 2 return, 3 land, 5 terminate (4 is "
             "unused, as in PX4)", INT32),
    ParamDef("COM_RC_LOSS_T", 0.5, 0.1, 35.0, "s", "Manual control (MANUAL_CONTROL) loss time in a manual mode"),
    ParamDef("NAV_RCL_ACT", 2, 1, 5, "", "Manual control loss action: 1 hold, 2 return, 3 land, 5 terminate",
             INT32),
    ParamDef("BAT_LOW_THR", 0.15, 0.05, 0.6, "", "Battery remaining (the onboard estimate): warn below this"),
    ParamDef("BAT_CRIT_THR", 0.07, 0.03, 0.5, "", "Battery remaining: land (COM_LOW_BAT_ACT) below this"),
    ParamDef("BAT_EMERGEN_THR", 0.05, 0.01, 0.3, "", "Battery remaining: land now below this"),
    ParamDef("FD_FAIL_ANGLE", 60.0, 20.0, 180.0, "deg", "Loss of control: roll or pitch beyond this ..."),
    ParamDef("FD_FAIL_RATE", 8.0, 2.0, 40.0, "rad/s", "Loss of control: body rate beyond this (a rotor-out spin) ..."),
    ParamDef("FD_FAIL_TIME", 0.3, 0.02, 5.0, "s", "... or the angle limit, for this long terminates the flight"),
    ParamDef("GF_MAX_HOR_DIST", 0.0, 0.0, 10000.0, "m", "Geofence: horizontal distance from home (0 = off)"),
    ParamDef("GF_MAX_VER_DIST", 0.0, 0.0, 10000.0, "m", "Geofence: height above home (0 = off)"),
    ParamDef("GF_ACTION", 2, 0, 5, "", "Geofence action, taken before the breach: 0 none, 1 warning, 2 hold, "
             "3 return, 4 terminate, 5 land", INT32),
    ParamDef("COM_POS_FS_ACT", 4, 2, 5, "", "Position (GPS) loss action in position modes: 4 land, 5 terminate",
             INT32),
]


class FailsafeMonitor:
    def __init__(self, values: dict[str, float]) -> None:
        self.p = dict(values)
        self.terminated = False
        self._battery_level = Action.NONE  # latched
        self._battery_emergency = False  # latched
        self._tilt_since: float | None = None
        self._active: set[str] = set()

    def update(self, i: FailsafeInputs) -> FailsafeDecision:
        p = self.p
        cands: list[tuple[Action, str]] = []
        if i.armed and i.airborne:
            # loss of control → termination (final)
            if i.tilt_rad > math.radians(p["FD_FAIL_ANGLE"]) or i.rate_rad_s > p["FD_FAIL_RATE"]:
                if self._tilt_since is None:
                    self._tilt_since = i.t_s
                if i.t_s - self._tilt_since >= p["FD_FAIL_TIME"] - 1e-9:
                    self.terminated = True
            else:
                self._tilt_since = None
            if not i.estimator_ok:
                cands.append((Action.LAND, "estimator unhealthy"))
            if not i.position_ok:
                cands.append((Action(int(p["COM_POS_FS_ACT"])), "position lost (no GPS)"))
            if i.gcs_age_s is not None and i.gcs_age_s >= p["COM_DL_LOSS_T"]:
                act = GCS_ACTIONS.get(int(p["NAV_DLL_ACT"]), Action.NONE)
                cands.append((act if act is not Action.NONE else Action.WARN, "GCS link lost"))
            if i.manual_lost:
                cands.append((RC_ACTIONS.get(int(p["NAV_RCL_ACT"]), Action.RTL), "manual control lost"))
            if i.fence:
                act = FENCE_ACTIONS.get(int(p["GF_ACTION"]), Action.HOLD)
                if act is not Action.NONE:
                    cands.append((act, f"geofence: {i.fence}"))
        if i.battery_remaining is not None:
            level = (Action.LAND if i.battery_remaining < p["BAT_CRIT_THR"] else
                     Action.WARN if i.battery_remaining < p["BAT_LOW_THR"] else Action.NONE)
            emergency = i.battery_remaining < p["BAT_EMERGEN_THR"]
            self._battery_level = max(self._battery_level, level)  # latched: no flapping on noise
            if emergency:
                self._battery_level = Action.LAND
                self._battery_emergency = True
            if self._battery_level is Action.LAND:
                name = "battery emergency" if self._battery_emergency else "battery critical"
                cands.append((Action.LAND if i.airborne else Action.WARN, name))
            elif self._battery_level is Action.WARN:
                cands.append((Action.WARN, "battery low"))
        if self.terminated:
            cands.append((Action.TERMINATE, "loss of control"))
        cands.sort(key=lambda c: -c[0])
        names = {n for _, n in cands}
        events = [f"failsafe: {n}" for n in sorted(names - self._active)]
        events += [f"failsafe cleared: {n}" for n in sorted(self._active - names)]
        self._active = names
        return FailsafeDecision(cands[0][0] if cands else Action.NONE, tuple(n for _, n in cands), tuple(events))
