"""A scripted flight on vehicle time (pure): arm and take off once the vehicle may arm, land some seconds later.

This is how the two-process tests fly without a ground station (``trirotor-autopilot --auto-takeoff 1
--auto-land-after 10``): the requests it makes are the ones a ground station would send, timed on the
autopilot's clock, so a scripted flight in lockstep is deterministic at any speed factor.
"""
from __future__ import annotations

from collections.abc import Callable
from enum import Enum

from autopilot.core.topics import Mode


class ScriptRequest(str, Enum):
    ARM_AND_TAKEOFF = "arm_and_takeoff"
    ARM_AND_MISSION = "arm_and_mission"  # MAV_CMD_MISSION_START from the first item (arms, as PX4)
    LAND = "land"


class FlightScript:
    """Take off to ``takeoff_alt_m`` (or, with ``mission``, start the uploaded mission) when arming is possible;
    land ``land_after_s`` after the takeoff (0 = never) if the vehicle is holding by then (a mission that ends in
    HOLD rather than with RTL or a landing)."""

    def __init__(self, takeoff_alt_m: float = 0.0, land_after_s: float = 0.0, mission: bool = False) -> None:
        if not (takeoff_alt_m > 0.0 or (mission and takeoff_alt_m == 0.0)):
            raise ValueError(f"takeoff altitude {takeoff_alt_m} m must be > 0" if not mission else
                             "a mission script takes its altitudes from the mission, not a takeoff altitude")
        if not land_after_s >= 0.0:
            raise ValueError(f"land-after {land_after_s} s must be >= 0")
        self.takeoff_alt_m = takeoff_alt_m
        self.land_after_s = land_after_s
        self.mission = mission
        self.takeoff_at_us: int | None = None
        self._landing = False

    def next_request(self, now_us: int, can_arm: Callable[[], bool], mode: Mode) -> ScriptRequest | None:
        """What the script asks for now, given the current mode and ``can_arm()``, whether the pre-arm checks
        pass (asked only while the script waits to take off: the checks cost more than the rest of the step)."""
        if self.takeoff_at_us is None:
            if not can_arm():
                return None
            return ScriptRequest.ARM_AND_MISSION if self.mission else ScriptRequest.ARM_AND_TAKEOFF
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
