"""Rotation helpers of the autopilot (pure, plain floats: they run every control step).

Quaternions are Hamilton, scalar first ``[w, x, y, z]``, and ``q_ned_frd`` rotates body FRD vectors into NED
(``v_ned = R(q) v_frd``). Euler angles are ZYX (yaw ψ, pitch θ, roll φ) and appear only in references, control
laws and displays. The simulator keeps its own copy of these formulas (the two processes share only the wire);
``tests/contract`` checks that both agree.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import Final

# math functions mypyc has no native form for, as module constants: compiled, a Final is a C static, where
# ``math.atan2`` would be an attribute lookup on the module every call (docs/performance.md §2)
_atan2: Final = math.atan2
_asin: Final = math.asin

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def finite(x: float) -> bool:
    """True unless x is NaN or ±inf (x − x is NaN for both). ``math.isfinite`` does the same, but compiled
    it is a module attribute lookup and a generic call; this is two float operations (docs/performance.md
    §2)."""
    return x - x == 0.0


def wrap_pi(a: float) -> float:
    """Wrap an angle [rad] to (−π, π]."""
    b = a + math.pi
    if 0.0 < b < 2.0 * math.pi:  # fmod would return b itself: the same bits, without the call
        return b - math.pi
    a = math.fmod(b, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def clamp(v: float, lo: float, hi: float) -> float:
    """v limited to [lo, hi] (NaN passes through: callers guard finiteness first)."""
    return lo if v < lo else (hi if v > hi else v)


def clamp_abs(v: float, lim: float) -> float:
    """v limited to [−lim, lim]."""
    return lim if v > lim else (-lim if v < -lim else v)


def euler_from_quat(q: Quat) -> Vec3:
    """ZYX Euler angles (φ, θ, ψ) [rad] of q_ned_frd = [w, x, y, z]."""
    w, x, y, z = q
    s = 2.0 * (w * y - z * x)
    s = 1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)
    return (_atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)), _asin(s),
            _atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def yaw_from_quat(q: Quat) -> float:
    """Heading ψ [rad] of q_ned_frd (the third ZYX Euler angle)."""
    w, x, y, z = q
    return _atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    """q_ned_frd from ZYX Euler angles [rad]: q = q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def rotate_ned_to_frd(q: Quat, v_ned: Vec3) -> Vec3:
    """R(q)ᵀ v: a NED vector expressed in body FRD."""
    w, x, y, z = q
    return rotate_frd_to_ned((w, -x, -y, -z), v_ned)


def rotate_frd_to_ned(q: Quat, v_frd: Vec3) -> Vec3:
    """R(q) v: a body FRD vector expressed in NED."""
    w, x, y, z = q
    vx, vy, vz = v_frd
    return ((1 - 2 * (y * y + z * z)) * vx + 2 * (x * y - w * z) * vy + 2 * (x * z + w * y) * vz,
            2 * (x * y + w * z) * vx + (1 - 2 * (x * x + z * z)) * vy + 2 * (y * z - w * x) * vz,
            2 * (x * z - w * y) * vx + 2 * (y * z + w * x) * vy + (1 - 2 * (x * x + y * y)) * vz)
