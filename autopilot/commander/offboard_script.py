"""An offboard script on vehicle time (pure): the setpoints a MAVSDK offboard script would stream, scheduled on
the autopilot's clock instead of a ground station's wall clock, so that the flight is deterministic in lockstep
(``trirotor-autopilot --auto-takeoff 2 --offboard-script FILE.json``; docs/mavlink.md §8).

The file (JSON)::

    {"setpoints": [
        {"t_s": 0,  "pos_ned": [0, 0, -2], "yaw_deg": 0},
        {"t_s": 4,  "vel_ned": [1, 0, 0], "yaw_deg": 0},
        {"t_s": 8,  "pos_ned": [4, 3, -3], "vel_ned": [0, 0, 0], "yaw_deg": 90}
     ],
     "end_s": 14, "then": "land"}

``t_s`` [s] counts from the moment the script takes over (the takeoff complete, the vehicle holding); each entry
holds until the next one's time, the last until ``end_s``; then the vehicle switches to ``then`` (land, rtl or
hold). An entry sets any combination of ``pos_ned`` [m], ``vel_ned`` [m/s] and ``accel_ned`` [m/s²] (local NED,
as SET_POSITION_TARGET_LOCAL_NED), with ``yaw_deg`` or ``yaw_rate_deg_s``; what it leaves out is not controlled
(NaN), as in PX4's offboard mode.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import bisect
import math
from typing import Any, Final, NamedTuple

from autopilot.core.topics import OffboardSetpoint
from autopilot.core.types import Vec3

NAN = math.nan
THEN = ("land", "rtl", "hold")
_KEYS = {"t_s", "pos_ned", "vel_ned", "accel_ned", "yaw_deg", "yaw_rate_deg_s"}
MAX_ENTRIES: Final = 10_000


class ScriptEntry(NamedTuple):
    t_s: float  # [s] from the script's start
    pos_ned: Vec3  # [m] (NaN: not controlled)
    vel_ned: Vec3  # [m/s]
    accel_ned: Vec3  # [m/s²]
    yaw: float  # [rad]
    yaw_rate: float  # [rad/s]


def _vec(v: Any, where: str) -> Vec3:
    if not isinstance(v, list) or len(v) != 3 or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v):
        raise ValueError(f"{where}: must be three finite numbers")
    return (float(v[0]), float(v[1]), float(v[2]))


def _num(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{where}: {v!r} must be a finite number")
    return float(v)


class OffboardScript:
    """The parsed script; :meth:`setpoint` gives the entry in force at a time."""

    def __init__(self, entries: list[ScriptEntry], end_s: float, then: str) -> None:
        self.entries, self.end_s, self.then = entries, end_s, then
        self._times = [e.t_s for e in entries]

    @classmethod
    def parse(cls, doc: Any) -> OffboardScript:
        """From the file's JSON object; ValueError naming the entry and field for anything wrong."""
        if not isinstance(doc, dict):
            raise ValueError("the script must be a JSON object with 'setpoints', 'end_s' and 'then'")
        unknown = set(doc) - {"setpoints", "end_s", "then"}
        if unknown:
            raise ValueError(f"unknown keys {sorted(unknown)} (known: setpoints, end_s, then)")
        raw = doc.get("setpoints")
        if not isinstance(raw, list) or not raw or len(raw) > MAX_ENTRIES:
            raise ValueError(f"setpoints: must be a list of 1 to {MAX_ENTRIES} entries")
        entries: list[ScriptEntry] = []
        for k, e in enumerate(raw):
            where = f"setpoints[{k}]"
            if not isinstance(e, dict):
                raise ValueError(f"{where}: not an object")
            bad = set(e) - _KEYS
            if bad:
                raise ValueError(f"{where}: unknown keys {sorted(bad)} (known: {', '.join(sorted(_KEYS))})")
            t = _num(e.get("t_s"), f"{where}.t_s")
            if (k == 0 and t != 0.0) or (entries and t <= entries[-1].t_s):
                raise ValueError(f"{where}.t_s: {t:g} s; the first entry starts at 0 and times must increase")
            nan3 = (NAN, NAN, NAN)
            pos, vel, acc = (_vec(e[n], f"{where}.{n}") if n in e else nan3
                             for n in ("pos_ned", "vel_ned", "accel_ned"))
            if not any(n in e for n in ("pos_ned", "vel_ned", "accel_ned")):
                raise ValueError(f"{where}: sets none of pos_ned, vel_ned, accel_ned")
            if "yaw_deg" in e and "yaw_rate_deg_s" in e:
                raise ValueError(f"{where}: yaw_deg and yaw_rate_deg_s both given (PX4 takes one)")
            yaw = math.radians(_num(e["yaw_deg"], f"{where}.yaw_deg")) if "yaw_deg" in e else NAN
            rate = math.radians(_num(e["yaw_rate_deg_s"], f"{where}.yaw_rate_deg_s")) \
                if "yaw_rate_deg_s" in e else NAN
            entries.append(ScriptEntry(t, pos, vel, acc, yaw, rate))
        end = _num(doc.get("end_s"), "end_s")
        if end <= entries[-1].t_s:
            raise ValueError(f"end_s: {end:g} s must come after the last entry's t_s ({entries[-1].t_s:g} s)")
        then = doc.get("then", "land")
        if then not in THEN:
            raise ValueError(f"then: {then!r} is not one of {', '.join(THEN)}")
        return cls(entries, end, then)

    def setpoint(self, t_s: float, time_us: int) -> OffboardSetpoint:
        """The setpoint in force t_s [s] after the start, stamped time_us [µs] (the stream's proof of life)."""
        e = self.entries[max(bisect.bisect_right(self._times, t_s) - 1, 0)]
        return OffboardSetpoint(time_us, e.pos_ned, e.vel_ned, e.accel_ned, e.yaw, e.yaw_rate)
