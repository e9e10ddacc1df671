"""Accelerometer vibration and clipping, for the VIBRATION message (pure).

Per axis, as ArduPilot's ``AP_InertialSensor`` computes its vibration levels: the accelerometer is low-passed at
5 Hz (the "floor", what the vehicle really does), and the vibration is √(low-pass at 2 Hz of (a − floor)²), the RMS
of what remains [m/s², FRD]. PX4 sends VIBRATION with its own metric; the units and the meaning (larger = worse,
below ~30 m/s² fine) are the same. A clip is a sample with an axis at or beyond the accelerometer's range; the
counts only grow (uint32 on the wire).
"""
from __future__ import annotations

import math
from typing import Final

from autopilot.core.rotation import Vec3

FLOOR_HZ: Final = 5.0  # [Hz] the low-pass that separates motion from vibration
VIBE_HZ: Final = 2.0  # [Hz] the low-pass of the squared residual
RANGE_M_S2 = 16.0 * 9.80665  # [m/s²] accelerometer range (±16 g, the simulated IMU's)


class VibrationMonitor:
    """Feed every IMU sample with ``update``; read ``levels`` [m/s²] and ``clipping`` (counts per axis)."""

    def __init__(self, range_m_s2: float = RANGE_M_S2) -> None:
        self.range = range_m_s2 * 0.999
        self.reset()

    def reset(self) -> None:
        self._floor: list[float] | None = None
        self._sq = [0.0, 0.0, 0.0]
        self.clipping = [0, 0, 0]

    def update(self, accel_frd: Vec3, dt_s: float) -> None:
        """One accelerometer sample [m/s², FRD] after dt_s [s]; non-finite samples and dt_s ≤ 0 are ignored."""
        if not (dt_s > 0.0 and math.isfinite(accel_frd[0] + accel_frd[1] + accel_frd[2])):
            return
        for k in range(3):
            if abs(accel_frd[k]) >= self.range:
                self.clipping[k] += 1
        if self._floor is None:
            self._floor = list(accel_frd)
            return
        a_f = dt_s / (dt_s + 1.0 / (2.0 * math.pi * FLOOR_HZ))
        a_v = dt_s / (dt_s + 1.0 / (2.0 * math.pi * VIBE_HZ))
        f, sq = self._floor, self._sq
        for k in range(3):
            f[k] += a_f * (accel_frd[k] - f[k])
            r = accel_frd[k] - f[k]
            sq[k] += a_v * (r * r - sq[k])

    @property
    def levels(self) -> Vec3:
        """[m/s²] vibration per body axis (FRD)."""
        s = self._sq
        return (math.sqrt(s[0]), math.sqrt(s[1]), math.sqrt(s[2]))
