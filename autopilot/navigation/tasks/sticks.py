"""PX4's stick shaping and the stick → setpoint maps of the manual modes (pure).

Formulas from PX4 ``lib/mathlib/math/Functions.hpp``: ``deadzone(v, dz) = (v − sign(v)·dz)/(1 − dz)`` for
|v| > dz, else 0; ``expo(v, e) = (1 − e)·v + e·v³``; ``expo_deadzone = expo(deadzone(v, dz), e)``, each on v
limited to [−1, 1]. Inputs are ``ManualInput`` (pitch/roll/yaw in −1..1, throttle 0..1 with 0.5 = centre); PX4 works
on a zero-centred throttle ``2·throttle − 1``.

* POSCTL: pitch/roll → horizontal velocity in the heading frame (forward, right), expo + deadzone, limited to the unit
  circle, × MPC_VEL_MANUAL; throttle → climb rate (× MPC_Z_VEL_MAX_UP above centre, MPC_Z_VEL_MAX_DN below); yaw →
  heading rate × MPC_MAN_Y_MAX (all with expo + deadzone: centred sticks hold exactly).
* ALTCTL: sticks → tilt (PX4's axis-angle construction: the tilt vector has length |stick|·MPC_MAN_TILT_MAX,
  limited to it; raw sticks, no deadzone, as PX4), throttle → climb rate and yaw → heading rate as in POSCTL.
* STABILIZED: tilt as ALTCTL; throttle → collective thrust on PX4's MPC_THR_CURVE 0 curve: piecewise linear through
  (0, MPC_MANTHR_MIN), (0.5, MPC_THR_HOVER), (1, MPC_THR_MAX), with 0 instead of MPC_MANTHR_MIN when landed.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import NamedTuple

from autopilot.core.rotation import euler_from_quat
from autopilot.core.topics import ManualInput


class StickParams(NamedTuple):
    """Stick shaping and manual-mode limits (PX4 names and defaults)."""

    deadzone: float = 0.1  # [-] MAN_DEADZONE (MPC_HOLD_DZ in older PX4)
    xy_expo: float = 0.6  # [-] MPC_XY_MAN_EXPO
    z_expo: float = 0.6  # [-] MPC_Z_MAN_EXPO
    yaw_expo: float = 0.6  # [-] MPC_YAW_EXPO
    vel_manual_m_s: float = 10.0  # [m/s] MPC_VEL_MANUAL: full-stick horizontal speed in POSCTL
    z_vel_max_up_m_s: float = 3.0  # [m/s] MPC_Z_VEL_MAX_UP: full-stick climb
    z_vel_max_dn_m_s: float = 1.5  # [m/s] MPC_Z_VEL_MAX_DN: full-stick descent
    man_y_max_deg_s: float = 150.0  # [deg/s] MPC_MAN_Y_MAX: full-stick heading rate
    man_tilt_max_deg: float = 35.0  # [deg] MPC_MAN_TILT_MAX: full-stick tilt in ALTCTL / STABILIZED
    manthr_min: float = 0.08  # [-] MPC_MANTHR_MIN: thrust at zero throttle in STABILIZED (airborne)
    thr_hover: float = 0.5  # [-] MPC_THR_HOVER: thrust at centre throttle
    thr_max: float = 1.0  # [-] MPC_THR_MAX: thrust at full throttle


PX4_STICKS = StickParams()


class PosctlTarget(NamedTuple):
    vel_forward_m_s: float  # [m/s] horizontal velocity along the heading (+ forward)
    vel_right_m_s: float  # [m/s] horizontal velocity across the heading (+ right)
    climb_rate_m_s: float  # [m/s] + up
    yaw_rate_rad_s: float  # [rad/s] heading rate, + clockwise seen from above


class TiltTarget(NamedTuple):
    roll_rad: float  # [rad] ZYX Euler roll of the tilt setpoint (+ right wing down)
    pitch_rad: float  # [rad] ZYX Euler pitch (+ nose up; forward stick gives a negative pitch)
    yaw_offset_rad: float  # [rad] the small heading change the axis-angle tilt implies (PX4 adds it to the yaw sp)


class AltctlTarget(NamedTuple):
    roll_rad: float  # [rad]
    pitch_rad: float  # [rad]
    yaw_offset_rad: float  # [rad]
    climb_rate_m_s: float  # [m/s] + up
    yaw_rate_rad_s: float  # [rad/s]


class StabilizedTarget(NamedTuple):
    roll_rad: float  # [rad]
    pitch_rad: float  # [rad]
    yaw_offset_rad: float  # [rad]
    thrust: float  # [0, 1] collective thrust fraction
    yaw_rate_rad_s: float  # [rad/s]


def _unit(v: float) -> float:
    return -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)


def deadzone(v: float, dz: float) -> float:
    """PX4 ``math::deadzone``: 0 inside ±dz, then rescaled so that ±1 stays ±1 (v limited to [−1, 1])."""
    v, dz = _unit(v), min(max(dz, 0.0), 0.99)
    if abs(v) <= dz:
        return 0.0
    return (v - math.copysign(dz, v)) / (1.0 - dz)


def expo(v: float, e: float) -> float:
    """PX4 ``math::expo``: (1 − e)·v + e·v³ (v limited to [−1, 1], e to [0, 1])."""
    v, e = _unit(v), min(max(e, 0.0), 1.0)
    return (1.0 - e) * v + e * v * v * v


def expo_deadzone(v: float, e: float, dz: float) -> float:
    """PX4 ``math::expo_deadzone``: expo of the deadzoned stick."""
    return expo(deadzone(v, dz), e)


def throttle_centred(throttle: float) -> float:
    """Throttle 0..1 (0.5 = centre) → PX4's zero-centred −1..1."""
    return _unit(2.0 * throttle - 1.0)


def is_centred(inp: ManualInput, dz: float = PX4_STICKS.deadzone) -> bool:
    """All four sticks inside the deadzone (throttle about its centre 0.5; the edge counts as inside, to 1e-9 so
    that a stick exactly at the edge is not lost to rounding): PX4 holds position / altitude."""
    lim = dz + 1e-9
    return (abs(inp.roll) <= lim and abs(inp.pitch) <= lim and abs(inp.yaw) <= lim
            and abs(throttle_centred(inp.throttle)) <= lim)


def climb_rate(throttle: float, p: StickParams = PX4_STICKS) -> float:
    """[m/s] + up: throttle about 0.5 with deadzone and expo, × MPC_Z_VEL_MAX_UP above / _DN below the centre."""
    s = expo_deadzone(throttle_centred(throttle), p.z_expo, p.deadzone)
    return s * (p.z_vel_max_up_m_s if s > 0.0 else p.z_vel_max_dn_m_s)


def yaw_rate(yaw_stick: float, p: StickParams = PX4_STICKS) -> float:
    """[rad/s] heading rate from the yaw stick (deadzone, expo, × MPC_MAN_Y_MAX)."""
    return expo_deadzone(yaw_stick, p.yaw_expo, p.deadzone) * math.radians(p.man_y_max_deg_s)


def posctl_target(inp: ManualInput, p: StickParams = PX4_STICKS) -> PosctlTarget:
    """POSCTL: velocity in the heading frame (PX4 ``Sticks``: expo + deadzone per axis, then the unit circle)."""
    fwd = expo_deadzone(inp.pitch, p.xy_expo, p.deadzone)
    right = expo_deadzone(inp.roll, p.xy_expo, p.deadzone)
    n = math.hypot(fwd, right)
    if n > 1.0:
        fwd, right = fwd / n, right / n
    return PosctlTarget(fwd * p.vel_manual_m_s, right * p.vel_manual_m_s, climb_rate(inp.throttle, p),
                        yaw_rate(inp.yaw, p))


def heading_to_ned(forward: float, right: float, yaw: float) -> tuple[float, float]:
    """A horizontal (forward, right) vector in the heading frame → (north, east) at heading ``yaw`` [rad]."""
    c, s = math.cos(yaw), math.sin(yaw)
    return (c * forward - s * right, s * forward + c * right)


def tilt_target(inp: ManualInput, p: StickParams = PX4_STICKS) -> TiltTarget:
    """Sticks → tilt as PX4's stabilized attitude (mc_att_control): the axis-angle vector
    v = (roll·θmax, −pitch·θmax) in body axes, |v| limited to θmax = MPC_MAN_TILT_MAX, as ZYX Euler angles.
    Raw sticks (no deadzone, no expo), as PX4."""
    tmax = math.radians(p.man_tilt_max_deg)
    vx, vy = _unit(inp.roll) * tmax, -_unit(inp.pitch) * tmax
    a = math.hypot(vx, vy)
    if a > tmax:
        vx, vy, a = vx * tmax / a, vy * tmax / a, tmax
    if a < 1e-12:
        return TiltTarget(0.0, 0.0, 0.0)
    s = math.sin(0.5 * a) / a
    roll, pitch, yaw = euler_from_quat((math.cos(0.5 * a), vx * s, vy * s, 0.0))
    return TiltTarget(roll, pitch, yaw)


def altctl_target(inp: ManualInput, p: StickParams = PX4_STICKS) -> AltctlTarget:
    """ALTCTL: tilt from the sticks, climb rate from the throttle, heading rate from the yaw stick."""
    t = tilt_target(inp, p)
    return AltctlTarget(t.roll_rad, t.pitch_rad, t.yaw_offset_rad, climb_rate(inp.throttle, p), yaw_rate(inp.yaw, p))


def stabilized_thrust(throttle: float, p: StickParams = PX4_STICKS, landed: bool = False) -> float:
    """[0, 1] collective thrust from throttle 0..1 (PX4 ``throttle_curve``, MPC_THR_CURVE 0: 0.5 → MPC_THR_HOVER)."""
    s = throttle_centred(throttle)
    lo = 0.0 if landed else p.manthr_min
    if s <= 0.0:
        return lo + (s + 1.0) * (p.thr_hover - lo)
    return p.thr_hover + s * (p.thr_max - p.thr_hover)


def stabilized_target(inp: ManualInput, p: StickParams = PX4_STICKS, landed: bool = False) -> StabilizedTarget:
    """STABILIZED: tilt from the sticks, thrust from the throttle curve, heading rate from the yaw stick."""
    t = tilt_target(inp, p)
    return StabilizedTarget(t.roll_rad, t.pitch_rad, t.yaw_offset_rad, stabilized_thrust(inp.throttle, p, landed),
                            yaw_rate(inp.yaw, p))
