"""Offboard setpoint messages → ``OffboardSetpoint`` in local NED (pure): SET_POSITION_TARGET_LOCAL_NED (84),
SET_POSITION_TARGET_GLOBAL_INT (86) and SET_ATTITUDE_TARGET (82), read the way PX4 reads them, with the frames this
vehicle adds.

Output: every field fully resolved to the local NED frame of the estimator (origin = where it started), NaN = not
controlled (PX4's ``trajectory_setpoint`` semantics). Anything the vehicle cannot fly exactly as asked is refused with
a reason, never silently reinterpreted. Reasons name the message, the field or the frame, never a value, so that a
20 Hz stream of the same mistake gives the same text (the shell reports each kind once).

Position-target ``type_mask`` bits are "ignore" flags: 1 X, 2 Y, 4 Z, 8 VX, 16 VY, 32 VZ, 64 AX, 128 AY, 256 AZ,
512 FORCE_SET, 1024 YAW, 2048 YAW_RATE (higher, fixed-wing-only bits are ignored, as a PX4 multicopter does).

* Any per-axis combination of position, velocity and acceleration is accepted (PX4's ``PositionControl`` input
  rules): every axis needs at least one of the three, and x and y must come in pairs. That covers every MAVSDK
  Offboard call (position, velocity NED, velocity body, position + velocity, position + velocity + acceleration,
  acceleration only), with yaw, yaw rate, both or neither.
* Refused: a mask that asks for no position, velocity or acceleration; FORCE_SET with acceleration (PX4 refuses it
  too); NaN or ±inf in a used field; an unknown frame.

Frames of 84 (yaw and yaw rate are earth-frame headings in every frame except BODY_OFFSET_NED):

* ``LOCAL_NED`` (1): as given.
* ``LOCAL_OFFSET_NED`` (7): position = the vehicle's current position + (x, y, z), NED-aligned; velocity and
  acceleration NED as given. (PX4 drops this frame; this vehicle supports it.)
* ``BODY_NED`` (8): velocity and acceleration are rotated from the body-heading frame (forward, right, down; yaw
  only, no tilt) into NED. A position is refused (PX4 silently drops it; use BODY_OFFSET_NED).
* ``BODY_OFFSET_NED`` (9): position = current position + (forward, right, down) offset rotated by the current
  heading; velocity and acceleration rotated likewise; yaw is relative to the current heading (ArduPilot's reading
  of this frame; PX4 drops the frame).

Frames of 86 (lat/lon degE7, alt [m]): ``GLOBAL_INT`` (5, and its current spec name ``GLOBAL`` 0) = AMSL;
``GLOBAL_RELATIVE_ALT_INT`` (6, and ``GLOBAL_RELATIVE_ALT`` 3) = above home, needs the home altitude. Terrain frames
(10, 11) are refused: there is no terrain estimate. Latitude/longitude go through the estimator's flat-earth map.

SET_ATTITUDE_TARGET ``type_mask``: 1/2/4 roll/pitch/yaw-rate ignore, 32 THRUST_BODY_SET, 64 THROTTLE_IGNORE,
128 ATTITUDE_IGNORE.

* Attitude (bit 128 clear): ``q`` (w, x, y, z; NED → body FRD, the same quaternion as ``q_ned_frd``). A norm outside
  [0.9, 1.1] (zero, NaN, garbage) is refused; inside that band it is normalised. ``body_yaw_rate`` is a heading-rate
  feed-forward unless bit 4 is set; the roll/pitch rate fields are not used (PX4 does the same).
* Body rates (bit 128 set): all three rates are required (mask 128, what MAVSDK ``set_attitude_rate`` sends); a
  partial set is refused (PX4 would fly roll/pitch rates with an unspecified yaw rate).
* Thrust (collective, 0..1) unless bit 64 (then NaN: not controlled). **Decision:** a thrust outside [0, 1] is
  refused, not clamped as PX4 does; such a value means the client speaks another convention (newtons, −1..1), and
  flying it clamped would hide the bug. THRUST_BODY_SET (bit 32) is refused: send the collective in ``thrust``.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from pymavlink.dialects.v20 import development as m

from autopilot.core.cycle import FlightSetpoint
from autopilot.core.geo import FlatEarth
from autopilot.core.rotation import wrap_pi
from autopilot.core.topics import OffboardSetpoint
from autopilot.core.types import Quat, Vec3

NAN = math.nan
NAN3: Vec3 = (NAN, NAN, NAN)

# SET_POSITION_TARGET_* type_mask ("ignore" bits)
IGNORE_X, IGNORE_Y, IGNORE_Z = 1, 2, 4
IGNORE_VX, IGNORE_VY, IGNORE_VZ = 8, 16, 32
IGNORE_AX, IGNORE_AY, IGNORE_AZ = 64, 128, 256
FORCE_SET, IGNORE_YAW, IGNORE_YAW_RATE = 512, 1024, 2048
IGNORE_POS, IGNORE_VEL, IGNORE_ACC = 0b111, 0b111000, 0b111000000
# SET_ATTITUDE_TARGET type_mask
ATT_IGNORE_ROLL_RATE, ATT_IGNORE_PITCH_RATE, ATT_IGNORE_YAW_RATE = 1, 2, 4
ATT_THRUST_BODY_SET, ATT_IGNORE_THROTTLE, ATT_IGNORE_ATTITUDE = 32, 64, 128
ATT_IGNORE_RATES = 0b111

FRAME_LOCAL_NED, FRAME_LOCAL_OFFSET_NED = m.MAV_FRAME_LOCAL_NED, m.MAV_FRAME_LOCAL_OFFSET_NED  # 1, 7
FRAME_BODY_NED, FRAME_BODY_OFFSET_NED = m.MAV_FRAME_BODY_NED, m.MAV_FRAME_BODY_OFFSET_NED  # 8, 9
GLOBAL_AMSL_FRAMES = frozenset({m.MAV_FRAME_GLOBAL, m.MAV_FRAME_GLOBAL_INT})  # 0, 5
GLOBAL_RELATIVE_FRAMES = frozenset({m.MAV_FRAME_GLOBAL_RELATIVE_ALT, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})  # 3, 6
GLOBAL_TERRAIN_FRAMES = frozenset({m.MAV_FRAME_GLOBAL_TERRAIN_ALT, m.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT})  # 10, 11

Q_NORM_MIN, Q_NORM_MAX = 0.9, 1.1  # [-] accepted quaternion norm band (normalised inside it)


class FrameContext(NamedTuple):
    """What frame resolution needs to know about the vehicle at arrival (the vehicle builds it from its estimate)."""

    time_us: int  # [µs] vehicle time of arrival (stamped on the setpoint: the stream's proof of life)
    pos_ned: Vec3  # [m] current position estimate, local NED (offset frames add to it)
    yaw: float  # [rad] current heading (body frames rotate by it)
    origin: FlatEarth | None  # flat-earth map around the local origin (None until the origin is known)
    origin_alt_m: float  # [m] AMSL of the local origin (NaN until known)
    home_alt_m: float  # [m] AMSL of home (NaN until home is set)


class Decoded(NamedTuple):
    setpoint: OffboardSetpoint | None  # None when refused
    reason: str  # why it was refused ("" when accepted)


def _refuse(reason: str) -> Decoded:
    return Decoded(None, reason)


def _finite(*vals: float) -> bool:
    return all(math.isfinite(v) for v in vals)


def _heading_to_ned(v: Vec3, yaw: float) -> Vec3:
    """(forward, right, down) in the body-heading frame → NED, rotating by the heading only [any unit]."""
    c, s = math.cos(yaw), math.sin(yaw)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


def _add(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


class _Target(NamedTuple):
    """The used parts of a position-target message, NaN where ignored, before frame resolution."""

    pos: Vec3
    vel: Vec3
    acc: Vec3
    yaw: float
    yaw_rate: float


def _pick(tm: int, bits: tuple[int, int, int], vals: tuple[float, float, float]) -> Vec3:
    return tuple(NAN if tm & b else float(v) for b, v in zip(bits, vals))  # type: ignore[return-value]


def _target(name: str, tm: int, pos_raw: Vec3, msg) -> tuple[_Target | None, str]:
    """Apply the type mask and check PX4's input rules; (target, "") or (None, reason)."""
    pos = _pick(tm, (IGNORE_X, IGNORE_Y, IGNORE_Z), pos_raw)
    vel = _pick(tm, (IGNORE_VX, IGNORE_VY, IGNORE_VZ), (msg.vx, msg.vy, msg.vz))
    acc = _pick(tm, (IGNORE_AX, IGNORE_AY, IGNORE_AZ), (msg.afx, msg.afy, msg.afz))
    yaw = NAN if tm & IGNORE_YAW else float(msg.yaw)
    yaw_rate = NAN if tm & IGNORE_YAW_RATE else float(msg.yaw_rate)
    if (tm & IGNORE_POS) == IGNORE_POS and (tm & IGNORE_VEL) == IGNORE_VEL and (tm & IGNORE_ACC) == IGNORE_ACC:
        return None, f"{name}: type mask asks for no position, velocity or acceleration"
    if tm & FORCE_SET and (tm & IGNORE_ACC) != IGNORE_ACC:
        return None, f"{name}: FORCE_SET with acceleration is not supported (send accelerations without bit 512)"
    used = [(bit, raw) for bit, raw in ((IGNORE_X, pos_raw[0]), (IGNORE_Y, pos_raw[1]), (IGNORE_Z, pos_raw[2]),
                                        (IGNORE_VX, msg.vx), (IGNORE_VY, msg.vy), (IGNORE_VZ, msg.vz),
                                        (IGNORE_AX, msg.afx), (IGNORE_AY, msg.afy), (IGNORE_AZ, msg.afz),
                                        (IGNORE_YAW, msg.yaw), (IGNORE_YAW_RATE, msg.yaw_rate)) if not tm & bit]
    if not _finite(*(float(v) for _, v in used)):
        return None, f"{name}: NaN or inf in a field the type mask uses"
    for i, axis in enumerate("xyz"):
        if not _finite(pos[i]) and not _finite(vel[i]) and not _finite(acc[i]):
            return None, f"{name}: axis {axis} has no position, velocity or acceleration (type mask)"
    for what, v in (("position", pos), ("velocity", vel), ("acceleration", acc)):
        if _finite(v[0]) != _finite(v[1]):
            return None, f"{name}: {what} x and y must be given together (type mask)"
    return _Target(pos, vel, acc, yaw, yaw_rate), ""


def _setpoint(ctx: FrameContext, t: _Target) -> OffboardSetpoint:
    yaw = wrap_pi(t.yaw) if _finite(t.yaw) else NAN
    return OffboardSetpoint(time_us=ctx.time_us, pos_ned=t.pos, vel_ned=t.vel, accel_ned=t.acc, yaw=yaw,
                            yaw_rate=t.yaw_rate)


def decode_local_ned_target(msg, ctx: FrameContext) -> Decoded:
    """SET_POSITION_TARGET_LOCAL_NED → a setpoint in local NED (frames 1, 7, 8, 9; see the module doc)."""
    name = "SET_POSITION_TARGET_LOCAL_NED"
    frame = msg.coordinate_frame
    if frame not in (FRAME_LOCAL_NED, FRAME_LOCAL_OFFSET_NED, FRAME_BODY_NED, FRAME_BODY_OFFSET_NED):
        return _refuse(f"{name}: frame {frame} not supported (LOCAL_NED 1, LOCAL_OFFSET_NED 7, BODY_NED 8, "
                       "BODY_OFFSET_NED 9)")
    t, why = _target(name, msg.type_mask, (msg.x, msg.y, msg.z), msg)
    if t is None:
        return _refuse(why)
    if frame == FRAME_LOCAL_NED:
        return Decoded(_setpoint(ctx, t), "")
    has_pos = any(_finite(v) for v in t.pos)
    if frame == FRAME_BODY_NED and has_pos:
        return _refuse(f"{name}: BODY_NED carries no position (ignore x, y, z, or use BODY_OFFSET_NED 9)")
    if has_pos and not _finite(*ctx.pos_ned):
        return _refuse(f"{name}: no position estimate to offset from (frame {frame})")
    if frame == FRAME_LOCAL_OFFSET_NED:
        return Decoded(_setpoint(ctx, t._replace(pos=_add(ctx.pos_ned, t.pos))), "")
    if not _finite(ctx.yaw):
        return _refuse(f"{name}: no heading estimate to rotate a body frame by (frame {frame})")
    vel, acc = _heading_to_ned(t.vel, ctx.yaw), _heading_to_ned(t.acc, ctx.yaw)
    if frame == FRAME_BODY_NED:
        return Decoded(_setpoint(ctx, t._replace(vel=vel, acc=acc)), "")
    pos = _add(ctx.pos_ned, _heading_to_ned(t.pos, ctx.yaw))  # BODY_OFFSET_NED
    yaw = ctx.yaw + t.yaw if _finite(t.yaw) else NAN  # relative to the current heading
    return Decoded(_setpoint(ctx, t._replace(pos=pos, vel=vel, acc=acc, yaw=yaw)), "")


def decode_global_int_target(msg, ctx: FrameContext) -> Decoded:
    """SET_POSITION_TARGET_GLOBAL_INT → a setpoint in local NED (AMSL or relative-to-home altitude)."""
    name = "SET_POSITION_TARGET_GLOBAL_INT"
    frame = msg.coordinate_frame
    if frame in GLOBAL_TERRAIN_FRAMES:
        return _refuse(f"{name}: terrain frame {frame} refused: this vehicle has no terrain estimate")
    if frame not in GLOBAL_AMSL_FRAMES and frame not in GLOBAL_RELATIVE_FRAMES:
        return _refuse(f"{name}: frame {frame} not supported (GLOBAL_INT 5 AMSL, GLOBAL_RELATIVE_ALT_INT 6)")
    lat, lon = msg.lat_int * 1e-7, msg.lon_int * 1e-7
    t, why = _target(name, msg.type_mask, (lat, lon, msg.alt), msg)
    if t is None:
        return _refuse(why)
    north = east = down = NAN
    if _finite(t.pos[0]):
        if not (abs(lat) <= 90.0 and abs(lon) <= 180.0):
            return _refuse(f"{name}: latitude/longitude out of range")
        if ctx.origin is None:
            return _refuse(f"{name}: no global position origin yet (wait for a GPS fix)")
        north, east = ctx.origin.to_ne(lat, lon)
    if _finite(t.pos[2]):
        if not _finite(ctx.origin_alt_m):
            return _refuse(f"{name}: origin altitude unknown yet (wait for a GPS fix)")
        amsl = t.pos[2]
        if frame in GLOBAL_RELATIVE_FRAMES:
            if not _finite(ctx.home_alt_m):
                return _refuse(f"{name}: relative altitude needs a home position (none set yet)")
            amsl += ctx.home_alt_m
        down = -(amsl - ctx.origin_alt_m)
    return Decoded(_setpoint(ctx, t._replace(pos=(north, east, down))), "")


def _unit_quaternion(q) -> Quat | None:
    """q normalised, or None when its norm is outside [0.9, 1.1] (or not finite)."""
    if len(q) != 4 or not _finite(*q):
        return None
    n = math.sqrt(sum(c * c for c in q))
    if not Q_NORM_MIN <= n <= Q_NORM_MAX:
        return None
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def decode_attitude_target(msg, ctx: FrameContext) -> Decoded:
    """SET_ATTITUDE_TARGET → an attitude (quaternion) or body-rate setpoint with a collective thrust 0..1."""
    name = "SET_ATTITUDE_TARGET"
    tm = msg.type_mask
    if tm & ATT_THRUST_BODY_SET:
        return _refuse(f"{name}: THRUST_BODY_SET not supported (send the collective thrust 0..1 in thrust)")
    thrust = NAN
    if not tm & ATT_IGNORE_THROTTLE:
        if not _finite(msg.thrust):
            return _refuse(f"{name}: NaN or inf in thrust")
        if not 0.0 <= msg.thrust <= 1.0:
            return _refuse(f"{name}: thrust outside [0, 1] (collective thrust fraction)")
        thrust = float(msg.thrust)
    if not tm & ATT_IGNORE_ATTITUDE:
        q = _unit_quaternion(tuple(float(c) for c in msg.q))
        if q is None:
            return _refuse(f"{name}: attitude quaternion is not a unit quaternion (norm outside [0.9, 1.1])")
        yaw_rate = NAN
        if not tm & ATT_IGNORE_YAW_RATE:
            if not _finite(msg.body_yaw_rate):
                return _refuse(f"{name}: NaN or inf in body_yaw_rate")
            yaw_rate = float(msg.body_yaw_rate)
        return Decoded(OffboardSetpoint(time_us=ctx.time_us, q_ned_frd=q, yaw_rate=yaw_rate, thrust=thrust), "")
    if tm & ATT_IGNORE_RATES == ATT_IGNORE_RATES:
        return _refuse(f"{name}: type mask asks for no attitude and no body rates")
    if tm & ATT_IGNORE_RATES:
        return _refuse(f"{name}: a body-rate setpoint needs all three rates (type mask 128)")
    rates = (float(msg.body_roll_rate), float(msg.body_pitch_rate), float(msg.body_yaw_rate))
    if not _finite(*rates):
        return _refuse(f"{name}: NaN or inf in a body rate")
    return Decoded(OffboardSetpoint(time_us=ctx.time_us, body_rates_frd=rates, thrust=thrust), "")


_DECODERS = {
    "SET_POSITION_TARGET_LOCAL_NED": decode_local_ned_target,
    "SET_POSITION_TARGET_GLOBAL_INT": decode_global_int_target,
    "SET_ATTITUDE_TARGET": decode_attitude_target,
}
OFFBOARD_MESSAGES = frozenset(_DECODERS)  # the message types ``decode`` takes


def decode(msg, ctx: FrameContext) -> Decoded:
    """Any offboard setpoint message (84, 86, 82) → ``Decoded`` (the setpoint in local NED, or the refusal)."""
    fn = _DECODERS.get(msg.get_type())
    if fn is None:
        return _refuse(f"{msg.get_type()}: not an offboard setpoint message")
    return fn(msg, ctx)


# ------------------------------------------------------------------------------------------ legacy (app.py today)
class OffboardDecoded(NamedTuple):
    """Legacy result of ``decode_local_ned`` (remove with it once the shell calls ``decode``)."""

    setpoint: FlightSetpoint | None  # None when refused
    velocity_only: bool
    reason: str


def decode_local_ned(msg) -> OffboardDecoded:
    """Legacy adapter for the current shell: LOCAL_NED position and/or velocity (± yaw) as a ``FlightSetpoint``.

    Deprecated: call ``decode(msg, ctx)``, which takes every frame and form. Kept only so that ``autopilot/app/process.py``
    keeps working until it moves over.
    """
    if msg.coordinate_frame != FRAME_LOCAL_NED:
        return OffboardDecoded(None, False, f"offboard setpoint: frame {msg.coordinate_frame} not supported "
                                            "(LOCAL_NED only)")
    d = decode_local_ned_target(msg, FrameContext(0, (0.0, 0.0, 0.0), 0.0, None, NAN, NAN))
    if d.setpoint is None:
        return OffboardDecoded(None, False, d.reason)
    sp = d.setpoint
    has_pos, has_vel = _finite(*sp.pos_ned), _finite(*sp.vel_ned)
    partial = (not has_pos and any(_finite(p) for p in sp.pos_ned)) or \
        (not has_vel and any(_finite(v) for v in sp.vel_ned))
    if any(_finite(a) for a in sp.accel_ned) or not (has_pos or has_vel) or partial:
        return OffboardDecoded(None, False, "offboard setpoint: only position and/or velocity (all axes) supported")
    pos = sp.pos_ned if has_pos else (0.0, 0.0, 0.0)
    vel = sp.vel_ned if has_vel else (0.0, 0.0, 0.0)
    return OffboardDecoded(FlightSetpoint(pos_ned=pos, yaw=sp.yaw, vel_ned=vel), not has_pos, "")
