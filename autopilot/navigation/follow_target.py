"""The follow-me target's estimator (pure; PX4's follow_target_estimator, in spirit): FOLLOW_TARGET reports in, the
target's position and velocity (local NED) out, with bad reports refused (docs/mavlink.md, follow-me).

A follow-me target is a phone or a ground station reporting its GNSS fix, typically at 1 Hz and with metres of
noise. What the follow task needs is where the target is *now* and how it moves, so the estimator is an alpha-beta
(constant-velocity) filter over the reports:

* a report's position corrects the prediction by ``ALPHA`` of the residual; when the report carries a finite
  velocity (MAVSDK sends one when the app fills it, whatever its estimation-capabilities bits say, and PX4 reads
  it the same way) the velocity moves ``VEL_GAIN`` of the way to it, otherwise the velocity learns from the
  position residual (``BETA`` / Δt, Δt no shorter than ``MIN_DT_S``), so a target streaming positions only is
  still followed without lag; the horizontal velocity is never more than ``MAX_TARGET_SPEED`` (from the first
  report on);
* a report without a valid position (NaN, or MAVSDK's INT32_MIN stand-in for NaN, latitude beyond ±90°) is
  refused: a velocity alone says nothing about where to go (PX4's test: the vehicle must not move);
* a report farther than ``JUMP_GATE_M`` + ``MAX_TARGET_SPEED`` · Δt from the prediction is a jump no walker or
  car makes: refused with a warning, never followed; once the target has been silent or jumping for
  ``LOST_S`` it is lost (the follow task holds) and the next valid report starts it afresh.

Times are vehicle time [µs]; positions [m] local NED, velocities [m/s] NED.
"""
from __future__ import annotations

import math
from typing import Final

from autopilot.core.topics import FollowTarget
from autopilot.core.types import Vec3

ALPHA: Final = 0.5  # position correction per report (1 m noise at 1 Hz: ~0.6 m of noise left)
BETA: Final = 0.2  # velocity learnt from the position residual per report (no velocity reported)
VEL_GAIN: Final = 0.5  # velocity correction per report with a velocity
JUMP_GATE_M: Final = 30.0  # [m] a residual beyond this (plus what MAX_TARGET_SPEED explains) is a jump
MAX_TARGET_SPEED: Final = 30.0  # [m/s] the fastest target followed (a car)
LOST_S: Final = 5.0  # [s] silent (or only jumping) this long: the target is lost
MAX_DT_S: Final = 5.0  # [s] the longest report interval the velocity is learnt over
MIN_DT_S: Final = 0.2  # [s] the shortest: reports closer together are a burst (MAVSDK resends, 10 ms apart), not
# a measure of speed (a 24 m step over 10 ms learnt 480 m/s and sent the vehicle 470 m away)


def valid_global(lat_deg: float, lon_deg: float, alt_m: float) -> bool:
    """A usable target fix: finite and on the globe (MAVSDK sends a NaN latitude as INT32_MIN · 1e-7 = −214.7°)."""
    return (math.isfinite(lat_deg) and math.isfinite(lon_deg) and math.isfinite(alt_m)
            and abs(lat_deg) <= 90.0 and abs(lon_deg) <= 180.0 and (lat_deg, lon_deg) != (0.0, 0.0))


class TargetEstimator:
    """One follow-me target's position and velocity from its reports."""

    def __init__(self) -> None:
        self.pos_ned: list[float] | None = None
        self.vel_ned = [0.0, 0.0, 0.0]
        self.time_us = 0  # [µs] of the last accepted report
        self.refused = 0  # reports refused since the last accepted one
        self.refused_total = 0
        self._estimate: FollowTarget | None = None  # the last accepted report's estimate (read every cycle)

    def reset(self) -> None:
        self.pos_ned, self.vel_ned, self.refused, self._estimate = None, [0.0, 0.0, 0.0], 0, None

    def lost(self, now_us: int) -> bool:
        return self.pos_ned is None or now_us - self.time_us > LOST_S * 1e6

    def report(self, pos_ned: Vec3 | None, vel_ned: Vec3, now_us: int) -> str:
        """One report (``pos_ned`` None: it had no valid position); '' if taken, else why it was refused."""
        if pos_ned is None or not all(math.isfinite(x) for x in pos_ned):
            return self._refuse("follow target: report without a valid position ignored")
        has_vel = all(math.isfinite(x) for x in vel_ned)
        if self.lost(now_us):
            self.pos_ned = list(pos_ned)
            self.vel_ned = list(vel_ned) if has_vel else [0.0, 0.0, 0.0]
            self._limit_speed()  # a first report's velocity too (100 m/s from a bad app is not followed)
            self._accept(now_us)
            return ""
        assert self.pos_ned is not None
        dt = max((now_us - self.time_us) * 1e-6, 1e-3)
        pred = [self.pos_ned[i] + self.vel_ned[i] * dt for i in range(3)]
        res = [pos_ned[i] - pred[i] for i in range(3)]
        if math.hypot(res[0], res[1]) > JUMP_GATE_M + MAX_TARGET_SPEED * dt:
            return self._refuse(f"follow target: jump of {math.hypot(res[0], res[1]):.0f} m ignored")
        for i in range(3):
            self.pos_ned[i] = pred[i] + ALPHA * res[i]
            if has_vel:
                self.vel_ned[i] += VEL_GAIN * (vel_ned[i] - self.vel_ned[i])
            else:
                self.vel_ned[i] += BETA * res[i] / min(max(dt, MIN_DT_S), MAX_DT_S)
        self._limit_speed()
        self._accept(now_us)
        return ""

    def _limit_speed(self) -> None:
        """No target followed is faster than MAX_TARGET_SPEED horizontally."""
        speed = math.hypot(self.vel_ned[0], self.vel_ned[1])
        if speed > MAX_TARGET_SPEED:
            for i in range(2):
                self.vel_ned[i] *= MAX_TARGET_SPEED / speed

    def _accept(self, now_us: int) -> None:
        assert self.pos_ned is not None
        p, v = self.pos_ned, self.vel_ned
        self.time_us, self.refused = now_us, 0
        self._estimate = FollowTarget((p[0], p[1], p[2]), (v[0], v[1], v[2]), now_us)

    def _refuse(self, why: str) -> str:
        self.refused += 1
        self.refused_total += 1
        return why

    def target(self, now_us: int) -> FollowTarget | None:
        """The estimate as of the last report (None: no target, or lost); the follow task predicts it forward."""
        return None if self.lost(now_us) else self._estimate
