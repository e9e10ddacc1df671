"""Which simulator the autopilot listens to (pure: times are passed in).

The first sender of a HIL_SENSOR or a HEARTBEAT on the simulator link is locked onto by address and
(sysid, compid); HIL traffic from anyone else is dropped and counted. The lock is released when the locked
simulator has been silent for ``relock_s`` of wall time (a restarted simulator comes back from a new port).
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from pymavlink.dialects.v20 import common as m

LOCK_ON = frozenset({m.MAVLINK_MSG_ID_HIL_SENSOR, m.MAVLINK_MSG_ID_HEARTBEAT})


class PeerLock:
    def __init__(self, relock_s: float = 1.0) -> None:
        self.relock_s = relock_s
        self.key: tuple[int, int] | None = None  # (sysid, compid) of the simulator
        self.source: object = None  # its address (None on a serial line)
        self._heard_s = 0.0  # [s] wall time it was last heard

    def admit(self, msg_id: int, key: tuple[int, int], source: object, now_s: float) -> str:
        """"locked" (a new or renewed lock: answer this source from now on), "ok", "early" (before any
        simulator) or "stranger" (another sender while locked)."""
        verdict = "ok"
        if self.key is None or now_s - self._heard_s > self.relock_s:
            if msg_id not in LOCK_ON:
                return "early"
            verdict = "relocked" if self.key is not None else "locked"
            self.key, self.source = key, source
        if key != self.key or (source is not None and source != self.source):
            return "stranger"
        self._heard_s = now_s
        return verdict
