"""Navigation telemetry (pure): MISSION_CURRENT, MISSION_ITEM_REACHED, CURRENT_MODE, POSITION_TARGET_LOCAL_NED,
POSITION_TARGET_GLOBAL_INT, as PX4 streams them (docs/mavlink.md §5). Builders read one VehicleSnapshot."""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import development as m

from autopilot.core.geo import FlatEarth
from autopilot.mavlink import modes
from autopilot.vehicle.snapshot import VehicleSnapshot

# POSITION_TARGET_GLOBAL_INT type_mask: the position and the yaw are set; velocity, acceleration, yaw rate ignored
GLOBAL_TARGET_MASK = (0b111 << 3) | (0b111 << 6) | (1 << 11)
NO_TOTAL = 65535  # MISSION_CURRENT.total when there is no mission
REACHED_REPEATS = 10  # PX4 repeats MISSION_ITEM_REACHED at its 1 s tick up to 10 more times


def _boot_ms(v: VehicleSnapshot) -> int:
    return max(v.time_us, 0) // 1000 & 0xFFFFFFFF


def mission_current(v: VehicleSnapshot):
    s = v.mission
    if s is None or s.total == 0:
        return m.MAVLink_mission_current_message(0, NO_TOTAL, 1, 0)  # MISSION_STATE_NO_MISSION
    return m.MAVLink_mission_current_message(min(s.current_seq, s.total - 1), s.total, s.state, 0)


def current_mode(v: VehicleSnapshot):
    """CURRENT_MODE in the PX4 encoding (``telemetry.build`` passes the link's identity)."""
    return modes.current_mode(v.mode)


def position_target_local_ned(v: VehicleSnapshot):
    sp = v.setpoint
    if sp is None:
        return None
    mask = 0
    p = list(sp.pos_ned)
    for k in range(3):
        if not math.isfinite(p[k]):
            p[k], mask = 0.0, mask | (1 << k)
    return m.MAVLink_position_target_local_ned_message(
        _boot_ms(v), m.MAV_FRAME_LOCAL_NED, mask, p[0], p[1], p[2], *sp.vel_ned, *sp.accel_ned, sp.yaw, sp.yaw_rate)


def position_target_global_int(v: VehicleSnapshot):
    """The navigator's target (a Hold's centre, a Goto's target) as PX4 reports its position setpoint triplet's
    current: WGS84 degE7 and AMSL altitude [m]. None while disarmed or before the estimator has an origin."""
    t, est = v.target_ned, v.estimate
    if t is None or est is None or not math.isfinite(est.origin_lat_deg) or not all(math.isfinite(x) for x in t):
        return None
    lat, lon = FlatEarth(est.origin_lat_deg, est.origin_lon_deg).to_geodetic(t[0], t[1])
    yaw = v.setpoint.yaw if v.setpoint is not None and math.isfinite(v.setpoint.yaw) else 0.0
    return m.MAVLink_position_target_global_int_message(
        _boot_ms(v), m.MAV_FRAME_GLOBAL_INT, GLOBAL_TARGET_MASK, round(lat * 1e7), round(lon * 1e7),
        est.origin_alt_m - t[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, yaw, 0.0)


BUILDERS = {
    m.MAVLINK_MSG_ID_MISSION_CURRENT: mission_current,
    m.MAVLINK_MSG_ID_CURRENT_MODE: current_mode,
    m.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: position_target_local_ned,
    m.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT: position_target_global_int,
}


class MissionReporter:
    """What to send when mission progress changes: MISSION_CURRENT at once when the item changes, and
    MISSION_ITEM_REACHED when an item is reached, repeated ``REACHED_REPEATS`` times at the 1 s tick (PX4)."""

    def __init__(self) -> None:
        self._seq: int | None = None
        self._count = 0
        self._reached_seq = -1
        self._repeats_left = 0

    def changes(self, v: VehicleSnapshot) -> list:
        """Messages due because something changed since the last call."""
        s = v.mission
        if s is None:
            return []
        out = []
        if s.reached_count != self._count:
            self._count = s.reached_count
            self._reached_seq = s.reached_seq
            self._repeats_left = REACHED_REPEATS
            out.append(m.MAVLink_mission_item_reached_message(s.reached_seq))
        if s.current_seq != self._seq:
            self._seq = s.current_seq
            out.append(mission_current(v))
        return out

    def tick(self) -> list:
        """At the 1 s tick: the repeat of the last MISSION_ITEM_REACHED, if any is left."""
        if self._repeats_left <= 0 or self._reached_seq < 0:
            return []
        self._repeats_left -= 1
        return [m.MAVLink_mission_item_reached_message(self._reached_seq)]
