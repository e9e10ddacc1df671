"""Accelerometer vibration and clipping, for the VIBRATION message (pure).

Per axis, as ArduPilot's ``AP_InertialSensor`` computes its vibration levels: the accelerometer is low-passed at
5 Hz (the "floor", what the vehicle really does), and the vibration is √(low-pass at 2 Hz of (a − floor)²), the RMS
of what remains [m/s², FRD]. PX4 sends VIBRATION with its own metric; the units and the meaning (larger = worse,
below ~30 m/s² fine) are the same. A clip is a sample with an axis at or beyond the accelerometer's range; the
counts only grow (uint32 on the wire).
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import Final

from autopilot.core.rotation import Vec3, finite

FLOOR_HZ: Final = 5.0  # [Hz] the low-pass that separates motion from vibration
VIBE_HZ: Final = 2.0  # [Hz] the low-pass of the squared residual
RANGE_M_S2 = 16.0 * 9.80665  # [m/s²] accelerometer range (±16 g, the simulated IMU's)


class VibrationMonitor:
    """Feed every IMU sample with ``update``; read ``levels`` [m/s²] and ``clipping`` (counts per axis)."""

    def __init__(self, range_m_s2: float = RANGE_M_S2) -> None:
        self.range = range_m_s2 * 0.999
        self.reset()

    def reset(self) -> None:
        self._started = False
        self._fx = self._fy = self._fz = 0.0  # [m/s²] the floor per axis
        self._sx = self._sy = self._sz = 0.0  # [m²/s⁴] low-passed squared residual per axis
        self.clipping = [0, 0, 0]

    def update(self, accel_frd: Vec3, dt_s: float) -> None:
        """One accelerometer sample [m/s², FRD] after dt_s [s]; non-finite samples and dt_s ≤ 0 are ignored.

        Written per axis on scalars: the compiled build keeps them unboxed (docs/performance.md §2)."""
        ax, ay, az = accel_frd
        if not (dt_s > 0.0 and finite(ax + ay + az)):
            return
        lim = self.range
        if ax >= lim or ax <= -lim:
            self.clipping[0] += 1
        if ay >= lim or ay <= -lim:
            self.clipping[1] += 1
        if az >= lim or az <= -lim:
            self.clipping[2] += 1
        if not self._started:
            self._started = True
            self._fx, self._fy, self._fz = ax, ay, az
            return
        a_f = dt_s / (dt_s + 1.0 / (2.0 * math.pi * FLOOR_HZ))
        a_v = dt_s / (dt_s + 1.0 / (2.0 * math.pi * VIBE_HZ))
        self._fx += a_f * (ax - self._fx)
        self._fy += a_f * (ay - self._fy)
        self._fz += a_f * (az - self._fz)
        rx, ry, rz = ax - self._fx, ay - self._fy, az - self._fz
        self._sx += a_v * (rx * rx - self._sx)
        self._sy += a_v * (ry * ry - self._sy)
        self._sz += a_v * (rz * rz - self._sz)

    @property
    def levels(self) -> Vec3:
        """[m/s²] vibration per body axis (FRD)."""
        return (math.sqrt(self._sx), math.sqrt(self._sy), math.sqrt(self._sz))
