"""A scripted flight on vehicle time (pure): arm and take off once the vehicle may arm and land some seconds later,
or start the uploaded mission, or fly an offboard script after the takeoff.

This is how the two-process tests and campaigns fly without a ground station (``trirotor-autopilot --auto-takeoff 1
--auto-land-after 10``, ``--mission FILE.plan --auto-mission``, ``--auto-takeoff 2 --offboard-script FILE.json``):
the requests it makes are the ones a ground station would send, timed on the autopilot's clock, so a scripted
flight in lockstep is deterministic at any speed factor.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from collections.abc import Callable
from enum import Enum
from typing import Final

from autopilot.commander.offboard_script import OffboardScript
from autopilot.core.topics import Mode, OffboardSetpoint


RETRY_US: Final = 1_000_000  # [µs] between tries of a refused OFFBOARD switch


class ScriptRequest(str, Enum):
    ARM_AND_TAKEOFF = "arm_and_takeoff"
    ARM_AND_MISSION = "arm_and_mission"  # MAV_CMD_MISSION_START from the first item (arms, as PX4)
    OFFBOARD = "offboard"  # the offboard script takes over (its first setpoint is already streaming)
    LAND = "land"
    RTL = "rtl"
    HOLD = "hold"


class FlightScript:
    """Take off to ``takeoff_alt_m`` (or, with ``mission``, start the uploaded mission) when arming is possible;
    land ``land_after_s`` after the takeoff (0 = never) if the vehicle is holding by then (a mission that ends in
    HOLD rather than with RTL or a landing). With an ``offboard`` script: once the takeoff is complete (holding),
    stream its setpoints and switch to OFFBOARD; at its end switch to its ``then`` mode (if still in OFFBOARD)."""

    def __init__(self, takeoff_alt_m: float = 0.0, land_after_s: float = 0.0, mission: bool = False,
                 offboard: OffboardScript | None = None) -> None:
        if offboard is not None and (mission or land_after_s > 0.0):
            raise ValueError("an offboard script ends with its own 'then'; not with a mission or a land-after")
        if not (takeoff_alt_m > 0.0 or (mission and takeoff_alt_m == 0.0)):
            raise ValueError(f"takeoff altitude {takeoff_alt_m} m must be > 0" if not mission else
                             "a mission script takes its altitudes from the mission, not a takeoff altitude")
        if not land_after_s >= 0.0:
            raise ValueError(f"land-after {land_after_s} s must be >= 0")
        self.takeoff_alt_m = takeoff_alt_m
        self.land_after_s = land_after_s
        self.mission = mission
        self.offboard = offboard
        self.offboard_start_us: int | None = None
        self._offboard_done = False
        self._retry_us = -1
        self.takeoff_at_us: int | None = None
        self._landing = False

    def next_request(self, now_us: int, can_arm: Callable[[], bool], mode: Mode) -> ScriptRequest | None:
        """What the script asks for now, given the current mode and ``can_arm()``, whether the pre-arm checks
        pass (asked only while the script waits to take off: the checks cost more than the rest of the step)."""
        if self.takeoff_at_us is None:
            if not can_arm():
                return None
            return ScriptRequest.ARM_AND_MISSION if self.mission else ScriptRequest.ARM_AND_TAKEOFF
        ob = self.offboard
        if ob is not None:
            if self.offboard_start_us is None:
                if mode is not Mode.HOLD or now_us < self._retry_us:
                    return None
                self._retry_us = now_us + RETRY_US  # a refused switch (it says why) is asked again, not every step
                return ScriptRequest.OFFBOARD
            if not self._offboard_done and now_us - self.offboard_start_us >= ob.end_s * 1e6:
                self._offboard_done = True
                return {"land": ScriptRequest.LAND, "rtl": ScriptRequest.RTL}.get(ob.then, ScriptRequest.HOLD) \
                    if mode is Mode.OFFBOARD else None
            return None
        if (self.land_after_s > 0.0 and not self._landing and mode is Mode.HOLD
                and now_us - self.takeoff_at_us > self.land_after_s * 1e6):
            return ScriptRequest.LAND
        return None

    def done(self, request: ScriptRequest, now_us: int, accepted: bool) -> None:
        """The vehicle's answer to the last request."""
        if request in (ScriptRequest.ARM_AND_TAKEOFF, ScriptRequest.ARM_AND_MISSION) and accepted:
            self.takeoff_at_us = now_us
        elif request is ScriptRequest.LAND and accepted:
            self._landing = True
        elif request is ScriptRequest.OFFBOARD and accepted:
            self.offboard_start_us = now_us

    def offboard_setpoint(self, now_us: int) -> OffboardSetpoint | None:
        """The script's setpoint to stream now: from the takeoff on, before the switch to OFFBOARD too (PX4 wants
        the stream first), until the script's end; None outside that."""
        ob = self.offboard
        if ob is None or self.takeoff_at_us is None or self._offboard_done:
            return None
        start = self.offboard_start_us if self.offboard_start_us is not None else now_us
        return ob.setpoint((now_us - start) * 1e-6, now_us)
