"""Builders shared by the estimation unit tests (synthetic inputs only: no simulator)."""
from __future__ import annotations

from autopilot.core.rotation import Quat, Vec3
from autopilot.estimation.core import EstimatorCore
from autopilot.estimation.params import EstimatorParams

G = 9.8  # [m/s²]
IMU_DT_US = 4000  # 250 Hz


def make_core(**kw) -> EstimatorCore:
    """A core on default parameters (gravity G) with the overrides kw."""
    return EstimatorCore(EstimatorParams(gravity=G, **kw).validate())


def initialised_core(q: Quat = (1.0, 0.0, 0.0, 0.0), bias: Vec3 = (0.0, 0.0, 0.0), aligning: bool = True,
                     **kw) -> EstimatorCore:
    """A core whose attitude is initialised to q, bias; on its alignment gains or (aligning=False) flight gains."""
    core = make_core(**kw)
    core.att.initialise(q, bias)
    if not aligning:
        core.att.end_alignment()
    return core


def specific_force_frd(q: Quat, accel_ned: Vec3 = (0.0, 0.0, 0.0), g: float = G) -> Vec3:
    """What an ideal accelerometer reads at attitude q: Rᵀ (a − g e3) [m/s², FRD]."""
    return rotate_ned_to_frd(q, (accel_ned[0], accel_ned[1], accel_ned[2] - g))


def rotate_ned_to_frd(q: Quat, v: Vec3) -> Vec3:
    """Rᵀ(q) v."""
    w, x, y, z = q
    return ((1 - 2 * (y * y + z * z)) * v[0] + 2 * (x * y + w * z) * v[1] + 2 * (x * z - w * y) * v[2],
            2 * (x * y - w * z) * v[0] + (1 - 2 * (x * x + z * z)) * v[1] + 2 * (y * z + w * x) * v[2],
            2 * (x * z + w * y) * v[0] + 2 * (y * z - w * x) * v[1] + (1 - 2 * (x * x + y * y)) * v[2])


def quat_mul(a: Quat, b: Quat) -> Quat:
    """Hamilton product a ⊗ b."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def same_rotation(a: Quat, b: Quat, tol: float) -> bool:
    """a and b are the same rotation (q and −q alike) to within tol per component."""
    s = 1.0 if sum(x * y for x, y in zip(a, b)) >= 0.0 else -1.0
    return all(abs(x - s * y) <= tol for x, y in zip(a, b))

