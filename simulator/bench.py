"""Bench mode: the vehicle in a person's hands, props off (pure; simulated time). The person holds it still at
an attitude, turns it to another at a hand's pace, or spins it about a body axis (for the magnetometer); the
physics is suspended and the sensors read what the held attitude and motion make them read.

The six sides of PX4's accelerometer calibration, as its ``detect_orientation`` names them (which body axis
points down): "down" level (z down), "up" upside down, "left" on its left side (−y down... the left side down),
"right", "front" nose down, "back" tail down.
"""
from __future__ import annotations

import math

from simulator.rotation import Quat, Vec3, quat_from_euler, quat_multiply

SIDES: dict[str, tuple[float, float]] = {  # (roll, pitch) [rad] of each side
    "down": (0.0, 0.0), "up": (math.pi, 0.0), "left": (-math.pi / 2, 0.0), "right": (math.pi / 2, 0.0),
    "front": (0.0, -math.pi / 2), "back": (0.0, math.pi / 2)}
TURN_RATE_RAD_S = math.radians(120.0)  # a hand's pace between two attitudes


def _qnorm(q: Quat) -> Quat:
    n = math.sqrt(sum(c * c for c in q))
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def _conj(q: Quat) -> Quat:
    return (q[0], -q[1], -q[2], -q[3])


class BenchHold:
    """The held attitude, moving toward a target at TURN_RATE_RAD_S, or spinning at a body rate."""

    def __init__(self, q_ned_frd: Quat) -> None:
        self.q = _qnorm(q_ned_frd)
        self.target: Quat | None = None
        self.spin_frd: Vec3 = (0.0, 0.0, 0.0)  # [rad/s]
        self.omega_frd: Vec3 = (0.0, 0.0, 0.0)  # [rad/s] the body rate over the last advance

    def hold_side(self, side: str, yaw: float = 0.0) -> None:
        if side not in SIDES:
            raise ValueError(f"side {side!r} is not one of {sorted(SIDES)}")
        self.hold(*SIDES[side], yaw)

    def hold(self, roll: float, pitch: float, yaw: float) -> None:
        """Turn to this attitude [rad] at a hand's pace and hold it there."""
        self.target = quat_from_euler(roll, pitch, yaw)
        self.spin_frd = (0.0, 0.0, 0.0)

    def spin(self, rate_frd: Vec3) -> None:
        """Spin about the body axes at rate_frd [rad/s] until told otherwise."""
        self.target = None
        self.spin_frd = rate_frd

    def advance(self, dt_s: float) -> Quat:
        q = self.q
        if self.target is not None:
            d = quat_multiply(_conj(q), self.target)  # body-frame rotation from q to the target
            if d[0] < 0.0:
                d = (-d[0], -d[1], -d[2], -d[3])
            angle = 2.0 * math.atan2(math.sqrt(d[1] ** 2 + d[2] ** 2 + d[3] ** 2), d[0])
            if angle < 1e-9:
                self.omega_frd = (0.0, 0.0, 0.0)
                return q
            step = min(angle, TURN_RATE_RAD_S * dt_s)
            s = math.sqrt(d[1] ** 2 + d[2] ** 2 + d[3] ** 2)
            axis = (d[1] / s, d[2] / s, d[3] / s)
            rate = step / dt_s if dt_s > 0 else 0.0
            self.omega_frd = (axis[0] * rate, axis[1] * rate, axis[2] * rate)
        else:
            self.omega_frd = self.spin_frd
        w = self.omega_frd
        n = math.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2) * dt_s
        if n > 0.0:
            h = 0.5 * n
            k = math.sin(h) / (n / dt_s) if n > 0 else 0.0
            q = _qnorm(quat_multiply(q, (math.cos(h), w[0] * k, w[1] * k, w[2] * k)))
        self.q = q
        return q
