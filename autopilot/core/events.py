"""What the vehicle will tell people (STATUSTEXT, the flight log), in the order it happened (pure).

One ``EventQueue`` per vehicle is shared by everything that has something to say — the commander (arming, modes,
failsafes), the ground service (``[cal]`` and test messages), the vehicle's requests and its cycle — so that the
texts reach people in the order they happened. The vehicle takes them once per cycle and once per request, and
stamps them with vehicle time then (nothing here reads a clock).
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from autopilot.core.types import Event, Severity


class EventQueue:
    def __init__(self) -> None:
        self._pending: list[tuple[int, str]] = []  # (MAV_SEVERITY, text) since the last take

    def say(self, text: str, severity: int = Severity.INFO) -> None:
        """Queue ``text`` for people at ``severity`` (MAV_SEVERITY: 2 critical, 4 warning, 6 info, …)."""
        self._pending.append((severity, text))

    def pending(self) -> list[tuple[int, str]]:
        """A copy of what is queued, as (severity, text), oldest first (for tests and decisions on it)."""
        return list(self._pending)

    def take(self, time_us: int) -> tuple[Event, ...]:
        """Everything queued, oldest first, stamped with vehicle time ``time_us`` [µs] (before the first cycle, 0);
        the queue is empty afterwards."""
        if not self._pending:
            return ()
        t = max(time_us, 0)
        out = tuple(Event(t, sev, text) for sev, text in self._pending)
        self._pending = []
        return out
