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
    LAND = "land"


class FlightScript:
    """Take off to ``takeoff_alt_m`` when arming is possible; land ``land_after_s`` after the takeoff (0 = never)."""

    def __init__(self, takeoff_alt_m: float, land_after_s: float = 0.0) -> None:
        if not takeoff_alt_m > 0.0:
            raise ValueError(f"takeoff altitude {takeoff_alt_m} m must be > 0")
        if not land_after_s >= 0.0:
            raise ValueError(f"land-after {land_after_s} s must be >= 0")
        self.takeoff_alt_m = takeoff_alt_m
        self.land_after_s = land_after_s
        self.takeoff_at_us: int | None = None
        self._landing = False

    def next_request(self, now_us: int, can_arm: Callable[[], bool], mode: Mode) -> ScriptRequest | None:
        """What the script asks for now, given the current mode and ``can_arm()``, whether the pre-arm checks
        pass (asked only while the script waits to take off: the checks cost more than the rest of the step)."""
        if self.takeoff_at_us is None:
            return ScriptRequest.ARM_AND_TAKEOFF if can_arm() else None
        if (self.land_after_s > 0.0 and not self._landing and mode is Mode.HOLD
                and now_us - self.takeoff_at_us > self.land_after_s * 1e6):
            return ScriptRequest.LAND
        return None

    def done(self, request: ScriptRequest, now_us: int, accepted: bool) -> None:
        """The vehicle's answer to the last request."""
        if request is ScriptRequest.ARM_AND_TAKEOFF and accepted:
            self.takeoff_at_us = now_us
        elif request is ScriptRequest.LAND and accepted:
            self._landing = True
