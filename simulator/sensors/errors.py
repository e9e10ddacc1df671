"""Sensor errors that calibration must remove (``--sensor-errors``; off by default, so today's figures stay
reproducible): the board mounted slightly tilted, gyro offsets, accelerometer offsets, scale factors and axis
misalignment, magnetometer hard and soft iron. Drawn once per seed from their own random stream; pure.

Measured sample = error model applied to the noisy sample of the board-aligned sensor (docs/calibration.md):

* board: ``v_board = R_board · v_body``, R_board a roll and pitch of up to ``BOARD_TILT_DEG``;
* gyro: ``g = R_board ω + b_g``;
* accelerometer: ``a = (I + M_a) · diag(s_a) · R_board f + b_a`` (M_a: small off-diagonal misalignment);
* magnetometer: ``m = A_m · R_board B + h`` (A_m symmetric soft iron near I, h the hard-iron offset).

Magnitudes (each uniform in ±range): typical of the MEMS parts on hobby flight boards, uncalibrated.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simulator.rotation import Vec3

BOARD_TILT_DEG = 2.0  # [deg] roll and pitch of the board on its mounts
GYRO_OFFSET_RAD_S = math.radians(2.0)  # [rad/s]
ACCEL_OFFSET_M_S2 = 0.4  # [m/s²] (~40 mg)
ACCEL_SCALE = 0.02  # [-] 1 ± 2 %
ACCEL_MISALIGN = 0.01  # [-] off-diagonal terms (~0.6°)
MAG_HARD_IRON_GAUSS = 0.2  # [gauss] (the Earth's field is ~0.5 gauss)
MAG_SOFT_IRON_DIAG = 0.08  # [-] 1 ± 8 %
MAG_SOFT_IRON_OFF = 0.04  # [-]

Mat3 = tuple[Vec3, Vec3, Vec3]


def _mul(m: Mat3, v: Vec3) -> Vec3:
    return (m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2])


def _add(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def board_rotation(roll: float, pitch: float) -> Mat3:
    """Body FRD → board frame for a board rolled then pitched by (roll, pitch) [rad]: R = (Ry(p) Rx(r))ᵀ."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    # Ry(p) Rx(r): the board's axes in the body frame (ZYX Euler, yaw 0); its transpose maps body vectors into the board
    r_body_board = ((cp, sr * sp, cr * sp), (0.0, cr, -sr), (-sp, sr * cp, cr * cp))
    return tuple(tuple(r_body_board[j][i] for j in range(3)) for i in range(3))  # type: ignore[return-value]


@dataclass(frozen=True)
class SensorErrors:
    board_roll_pitch: tuple[float, float]  # [rad]
    gyro_offset: Vec3  # [rad/s]
    accel_offset: Vec3  # [m/s²]
    accel_scale: Vec3  # [-]
    accel_misalign: Mat3  # [-] off-diagonal only
    mag_hard_iron: Vec3  # [gauss]
    mag_soft_iron: Mat3  # [-] symmetric, near I

    @classmethod
    def draw(cls, rng: np.random.Generator) -> "SensorErrors":
        def u(r: float) -> float:
            return float(rng.uniform(-r, r))

        def v3(r: float) -> Vec3:
            return (u(r), u(r), u(r))
        tilt = math.radians(BOARD_TILT_DEG)
        m = [[0.0 if i == j else u(ACCEL_MISALIGN) for j in range(3)] for i in range(3)]
        off = [u(MAG_SOFT_IRON_OFF) for _ in range(3)]
        d = [1.0 + u(MAG_SOFT_IRON_DIAG) for _ in range(3)]
        soft = ((d[0], off[0], off[1]), (off[0], d[1], off[2]), (off[1], off[2], d[2]))
        return cls((u(tilt), u(tilt)), v3(GYRO_OFFSET_RAD_S), v3(ACCEL_OFFSET_M_S2),
                   (1.0 + u(ACCEL_SCALE), 1.0 + u(ACCEL_SCALE), 1.0 + u(ACCEL_SCALE)),
                   ((m[0][0], m[0][1], m[0][2]), (m[1][0], m[1][1], m[1][2]), (m[2][0], m[2][1], m[2][2])),
                   v3(MAG_HARD_IRON_GAUSS), soft)

    def board(self) -> Mat3:
        return board_rotation(*self.board_roll_pitch)

    def imu(self, accel_frd: Vec3, gyro_frd: Vec3) -> tuple[Vec3, Vec3]:
        """(accel [m/s²], gyro [rad/s]) as the uncalibrated board reads them."""
        r = self.board()
        a = _mul(r, accel_frd)
        s = self.accel_scale
        a = (a[0] * s[0], a[1] * s[1], a[2] * s[2])
        a = _add(a, _mul(self.accel_misalign, a))
        return _add(a, self.accel_offset), _add(_mul(r, gyro_frd), self.gyro_offset)

    def mag(self, field_frd_gauss: Vec3) -> Vec3:
        """[gauss] as the uncalibrated magnetometer reads it."""
        return _add(_mul(self.mag_soft_iron, _mul(self.board(), field_frd_gauss)), self.mag_hard_iron)
