"""Stick override of the automatic modes (PX4's COM_RC_OVERRIDE / COM_RC_STICK_OV), pure.

A pilot who moves the sticks during a mission, a hold, a return, a landing, a take-off or a Goto takes over: the vehicle switches to Position mode (Altitude mode when there is no position), as PX4's commander does
("Pilot took over using sticks"). What counts as moving follows PX4's manual_control module: a stick whose value
changed by more than COM_RC_STICK_OV percent of full deflection (roll, pitch, yaw on [−1, 1]; the throttle, on
[0, 1], counts double, as PX4 scales it) within the last ``WINDOW_US`` — a deliberate movement, not a hand resting
on a stick nor a slow trim. A stick that is merely held off centre is not a movement; switching back to an
automatic mode with the stick held does not override again until it moves.

COM_RC_OVERRIDE is PX4's bitmask: bit 0 the automatic modes (PX4's default 1), bit 1 offboard, bit 2 ignore the
throttle. The override acts only while armed and airborne, and never in Termination. Follow-me and Orbit are not
overridden: PX4 clears their "auto" flag because there the sticks adjust the mode (the follow distance, height and
angle: navigation/tasks/follow.py; the orbit's radius and speed, not built: the sticks are ignored in Orbit).
Times are vehicle time [µs].
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from collections import deque
from enum import IntFlag
from typing import Final

from autopilot.core.params import INT32, ParamDef
from autopilot.core.topics import ManualInput, Mode

WINDOW_US: Final = 1_000_000  # [µs] a movement is a change within this window (PX4: a rate of COM_RC_STICK_OV %/s)

PARAMS = [
    ParamDef("COM_RC_OVERRIDE", 1, 0, 7, "", "Stick override: moving the sticks switches to Position mode (bits: "
             "1 in the automatic modes, 2 in offboard, 4 ignore the throttle)", INT32),
    ParamDef("COM_RC_STICK_OV", 30.0, 5.0, 80.0, "%", "Stick override: a movement of this much of full deflection "
             "within a second"),
]


class OverrideBits(IntFlag):
    """COM_RC_OVERRIDE (PX4's bits)."""

    AUTO = 1
    OFFBOARD = 2
    IGNORE_THROTTLE = 4


AUTO_MODES: Final = frozenset({Mode.MISSION, Mode.HOLD, Mode.RTL, Mode.LAND, Mode.TAKEOFF, Mode.GOTO})


class StickMovement:
    """Whether the sticks moved deliberately: the range of each axis over the last WINDOW_US of samples."""

    __slots__ = ("_hist",)

    def __init__(self) -> None:
        self._hist: deque[tuple[int, float, float, float, float]] = deque()

    def reset(self) -> None:
        """Forget the history (the sticks went stale)."""
        self._hist.clear()

    def update(self, inp: ManualInput | None, threshold: float, use_throttle: bool) -> bool:
        """Add a fresh sample (None: no fresh sticks, the history is forgotten); True when, within the window, an
        axis has moved by more than ``threshold`` (a fraction of full deflection; the throttle doubled)."""
        h = self._hist
        if inp is None:
            h.clear()
            return False
        if h and inp.time_us <= h[-1][0]:
            return False  # no new sample: already judged
        h.append((inp.time_us, inp.roll, inp.pitch, inp.yaw, inp.throttle * 2.0))
        while h and h[0][0] < inp.time_us - WINDOW_US:
            h.popleft()
        last = h[-1]
        for i in (1, 2, 3, 4) if use_throttle else (1, 2, 3):
            v = last[i]
            for s in h:
                if abs(v - s[i]) > threshold:
                    h.clear()  # once taken over, the same movement does not count again
                    return True
        return False


def overrides(mode: Mode, airborne: bool, moved: bool, bits: int) -> bool:
    """Whether a movement of the sticks (``moved``) takes the vehicle out of ``mode`` (COM_RC_OVERRIDE ``bits``)."""
    if not (moved and airborne):
        return False
    if mode in AUTO_MODES:
        return bool(bits & OverrideBits.AUTO)
    if mode is Mode.OFFBOARD:
        return bool(bits & OverrideBits.OFFBOARD)
    return False
