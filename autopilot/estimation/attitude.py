"""The attitude half of the estimator's state: a Mahony-style complementary filter's q and gyro bias (Mahony, Hamel &
Pflimlin, IEEE TAC 2008), with the alignment clock that schedules its gains.

State: q_ned_frd (Hamilton [w, x, y, z], FRD → NED) and the gyro bias b [rad/s, FRD]. This module holds the state
and its primitive updates only; the measurement models that compute the corrections are
:mod:`~autopilot.estimation.fuse_imu` (accelerometer tilt correction, gyro propagation) and
:mod:`~autopilot.estimation.fuse_mag` (heading correction, initial alignment). Per IMU sample, with ω the
bias-corrected and error-corrected rate::

    q    ← q ⊗ exp(½ ω dt)  (exact quaternion exponential, then renormalised)

and a heading correction is a left-multiplication by q_z (a rotation about the NED down axis).

Why a complementary filter and not an EKF: it is cheap (a few µs of plain float arithmetic per IMU sample in
Python, inside a lockstep budget of ~100-300 µs per step), it is robust (no covariance to lose positive
definiteness, nothing to diverge, a handful of gains) and it is well understood: per axis its error dynamics are
the linear loop s² + k_p s + k_i, analysable by hand. The sensors' noise statistics are stationary, so fixed gains
lose little against an EKF's time-varying ones. What it gives up, honestly: the gains are not adapted to the
actual observability (e.g. the yaw bias during long straight flight, or tilt during sustained accelerations that
the a_ned input does not capture), there is no consistent uncertainty to gate innovations with (the gates use
fixed or reported sigmas), the accelerometer bias is not estimated (a bias b_a reads as a tilt error of ~|b_a|/g,
which the magnetometer heading inherits ×tan(inclination)), and the attitude and position solutions are coupled
only through a_ned instead of one joint optimal update.

Gain choice (defaults in :class:`autopilot.estimation.EstimatorParams`): the slow pole of s² + k_p s + k_i,
≈ k_i/k_p when k_i ≪ k_p², sets how fast the gyro bias is learnt. The nominal flight gains (k_p,acc 0.3, k_p,mag 0.5,
k_i 0.05) keep the bias estimate stiff against the unmodelled accelerations of flight but would take ~20-60 s to
learn what the start-up gyro mean leaves over. So for the first align_s after initialisation (the vehicle is
still on the ground) both loops run on critically damped alignment gains (k_p = align_kp, k_i = align_ki = k_p²/4
by default: a double pole at −0.5 rad/s), then switch to the nominal gains; the IMU model ends the alignment early
(:meth:`AttitudeState.end_alignment`) as soon as the vehicle moves. In flight a large k_p,acc is harmful: the
accelerometer direction departs from gravity during every manoeuvre the a_ned input does not capture, and in
closed loop with a position controller k_p,acc = 1 let the tilt error and the controller's oscillation feed each
other (1.4° RMS roll error in a 10 s hover), while 0.3 keeps it at ~0.2°.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math

from autopilot.core.rotation import Quat, Vec3, clamp_abs


class AttitudeState:
    """q_ned_frd and the gyro bias [rad/s, FRD], with the alignment clock. Pure: stepped by the caller with explicit
    dt; no clock, no I/O.

    bias_limit [rad/s]: clamp of each bias component; align_s [s]: how long after initialisation the alignment gains
    are in use (unless :meth:`end_alignment` ends it earlier).
    """

    __slots__ = ("bias_limit", "align_s", "q", "bias", "initialised", "age_s", "align_until_s")

    def __init__(self, *, bias_limit: float, align_s: float) -> None:
        self.bias_limit, self.align_s = bias_limit, align_s
        self.reset()

    def reset(self) -> None:
        """Forget the attitude and the bias (the next :meth:`initialise` starts over)."""
        self.q: Quat = (1.0, 0.0, 0.0, 0.0)
        self.bias: Vec3 = (0.0, 0.0, 0.0)
        self.initialised = False
        self.age_s = 0.0  # [s] time propagated since initialisation
        self.align_until_s = self.align_s  # [s] age at which the alignment gains end

    def initialise(self, q_ned_frd: Quat, gyro_bias_frd: Vec3) -> None:
        """Start from q_ned_frd and gyro_bias_frd [rad/s] (taken as given: the caller checked them); the alignment
        clock starts now."""
        self.q = q_ned_frd
        self.bias = gyro_bias_frd
        self.initialised = True
        self.age_s = 0.0
        self.align_until_s = self.align_s

    @property
    def aligning(self) -> bool:
        """True during the first align_s after initialisation (alignment gains in use)."""
        return self.age_s < self.align_until_s

    def end_alignment(self) -> None:
        """Switch to the nominal gains now (the vehicle has been seen to move), until the next initialisation."""
        if self.age_s < self.align_until_s:
            self.align_until_s = self.age_s

    def propagate(self, wx: float, wy: float, wz: float, dt: float) -> None:
        """q ← q ⊗ exp(½ ω dt) for a body rate ω = (wx, wy, wz) [rad/s, FRD] held over dt [s]; the age grows by dt."""
        qw, qx, qy, qz = self.q
        wn = math.sqrt(wx * wx + wy * wy + wz * wz)
        half = 0.5 * wn * dt
        if half > 1e-9:
            c = math.cos(half)
            s = math.sin(half) / wn
        else:
            c = 1.0
            s = 0.5 * dt
        dx, dy, dz = s * wx, s * wy, s * wz
        nw = qw * c - qx * dx - qy * dy - qz * dz
        nx = qw * dx + qx * c + qy * dz - qz * dy
        ny = qw * dy - qx * dz + qy * c + qz * dx
        nz = qw * dz + qx * dy - qy * dx + qz * c
        inv = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        self.q = (nw * inv, nx * inv, ny * inv, nz * inv)
        self.age_s += dt

    def rotate_heading(self, angle_rad: float) -> None:
        """q ← q_z(angle) ⊗ q: turn the attitude by angle_rad [rad] about the NED down axis (roll, pitch untouched)."""
        qw, qx, qy, qz = self.q
        half = 0.5 * angle_rad
        c, s = math.cos(half), math.sin(half)
        nw, nx, ny, nz = c * qw - s * qz, c * qx - s * qy, c * qy + s * qx, c * qz + s * qw
        inv = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        self.q = (nw * inv, nx * inv, ny * inv, nz * inv)

    def set_bias(self, bx: float, by: float, bz: float) -> None:
        """Set the gyro bias [rad/s, FRD], each component clamped to ±bias_limit."""
        lim = self.bias_limit
        self.bias = (clamp_abs(bx, lim), clamp_abs(by, lim), clamp_abs(bz, lim))
