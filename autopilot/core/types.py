"""The vocabulary every topic is written in: vector and quaternion aliases, MAV_SEVERITY and MAV_RESULT, the
failsafe action scale, and the event a person is told. Imported by both ``core/topics.py`` and ``core/cycle.py``,
which never import each other."""
from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)
NAN = math.nan


class Severity(IntEnum):
    """MAV_SEVERITY (common.xml)."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


class Result(IntEnum):
    """MAV_RESULT (common.xml), the codes MAVSDK can take (0-6). Rule: a refusal that may succeed later (checks,
    state) is TEMPORARILY_REJECTED; bad parameters are DENIED; an unknown request is UNSUPPORTED."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5
    CANCELLED = 6


class Event(NamedTuple):
    """Something a person should be told (STATUSTEXT, flight-log event)."""

    time_us: int  # [µs] vehicle time
    severity: int  # MAV_SEVERITY: 0 emergency … 2 critical, 4 warning, 5 notice, 6 info
    text: str


class FailsafeAction(IntEnum):
    """Failsafe actions, least to most severe (the most severe active one wins)."""

    NONE = 0
    WARN = 1
    HOLD = 2
    RTL = 3
    LAND = 4
    TERMINATE = 5
