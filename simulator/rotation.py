"""Rotation helpers on plain floats (a 3-vector is a tuple; numpy costs ~1 µs per call on 3-vectors).

Quaternions are Hamilton, scalar first ``q = (w, x, y, z)``, and rotate body FRD to world NED:
``v_ned = R_ned_frd(q) @ v_frd``. Euler angles are ZYX (yaw ψ, pitch θ, roll φ), used for set-up and logs only.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


def quat_normalize(q: Quat) -> Quat:
    """Return q / |q| (raises ValueError on a zero quaternion)."""
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n == 0.0 or not math.isfinite(n):
        raise ValueError(f"cannot normalise quaternion {q!r}")
    return (w / n, x / n, y / n, z / n)


def quat_multiply(a: Quat, b: Quat) -> Quat:
    """Hamilton product a ⊗ b."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    """Quaternion q_ned_frd from ZYX Euler angles [rad]: q = q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_from_quat(q: Quat) -> Vec3:
    """ZYX Euler angles (roll φ, pitch θ, yaw ψ) [rad] of q_ned_frd (docs/model.md §1 formulas)."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    pitch = math.asin(s)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


def dcm_from_quat(q: Quat) -> Mat3:
    """R_ned_frd, the body→NED direction cosine matrix of a unit quaternion (rows are NED axes)."""
    w, x, y, z = q
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def c_be_from_euler(roll: float, pitch: float, yaw: float) -> Mat3:
    """The paper's eq. 01 as corrected (docs/model.md §8, #1): C_be = R_x(φ) R_y(θ) R_z(ψ), earth→body.

    Its transpose is R_ned_frd; tests check this against :func:`dcm_from_quat`.
    """
    sf, cf = math.sin(roll), math.cos(roll)
    st, ct = math.sin(pitch), math.cos(pitch)
    sp, cp = math.sin(yaw), math.cos(yaw)
    return (
        (ct * cp, ct * sp, -st),
        (sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct),
        (cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct),
    )


def rotate(r: Mat3, v: Vec3) -> Vec3:
    """r @ v."""
    return (
        r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
        r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
        r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
    )


def rotate_transposed(r: Mat3, v: Vec3) -> Vec3:
    """r.T @ v (for R_ned_frd: NED → FRD)."""
    return (
        r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2],
        r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
        r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2],
    )


def rotation_vector_between(q0: Quat, q1: Quat) -> Vec3:
    """The body-frame rotation vector [rad] taking attitude q0 to q1 (q1 = q0 ⊗ exp(θ/2)): what an ideal
    gyro's delta angle integrates to between two samples."""
    w0, x0, y0, z0 = q0
    dw, dx, dy, dz = quat_multiply((w0, -x0, -y0, -z0), q1)
    if dw < 0.0:  # the short way round
        dw, dx, dy, dz = -dw, -dx, -dy, -dz
    s = math.sqrt(dx * dx + dy * dy + dz * dz)
    if s < 1e-12:
        return (2.0 * dx, 2.0 * dy, 2.0 * dz)
    k = 2.0 * math.atan2(s, dw) / s
    return (dx * k, dy * k, dz * k)
