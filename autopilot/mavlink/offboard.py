"""Offboard setpoint messages → FlightSetpoint (pure): SET_POSITION_TARGET_LOCAL_NED as PX4 reads it.

``type_mask`` bits are "ignore" flags (1 X, 2 Y, 4 Z, 8 VX, 16 VY, 32 VZ, 64-256 acceleration, 1024 yaw,
2048 yaw rate). Accepted today: LOCAL_NED position, velocity or position + velocity (velocity as feed-forward),
with or without yaw (an ignored yaw is NaN: the vehicle keeps its heading). Anything else is refused with the
reason, never silently reinterpreted.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from pymavlink.dialects.v20 import common as m

from autopilot.core.topics import FlightSetpoint

IGNORE_POS, IGNORE_VEL, IGNORE_YAW = 0b111, 0b111000, 0x400


class OffboardDecoded(NamedTuple):
    setpoint: FlightSetpoint | None  # None when refused
    velocity_only: bool
    reason: str  # why it was refused ("" when accepted)


def decode_local_ned(msg) -> OffboardDecoded:
    """The setpoint in a SET_POSITION_TARGET_LOCAL_NED (yaw NaN when the mask ignores it), or the refusal."""
    if msg.coordinate_frame != m.MAV_FRAME_LOCAL_NED:
        return OffboardDecoded(None, False, f"offboard setpoint: frame {msg.coordinate_frame} not supported "
                                            "(LOCAL_NED only)")
    tm = msg.type_mask
    pos_ok, vel_ok = not (tm & IGNORE_POS), not (tm & IGNORE_VEL)
    if not (pos_ok or vel_ok):
        return OffboardDecoded(None, False, "offboard setpoint: type mask asks for no position and no velocity")
    yaw = msg.yaw if not (tm & IGNORE_YAW) else math.nan
    used = ([msg.x, msg.y, msg.z] if pos_ok else []) + ([msg.vx, msg.vy, msg.vz] if vel_ok else [])
    if not (tm & IGNORE_YAW):
        used.append(yaw)
    if not all(math.isfinite(x) for x in used):
        return OffboardDecoded(None, False, "offboard setpoint: NaN or inf in a used field")
    pos = (msg.x, msg.y, msg.z) if pos_ok else (0.0, 0.0, 0.0)
    vel = (msg.vx, msg.vy, msg.vz) if vel_ok else (0.0, 0.0, 0.0)
    return OffboardDecoded(FlightSetpoint(pos_ned=pos, yaw=yaw, vel_ned=vel), not pos_ok, "")
