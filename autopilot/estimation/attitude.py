"""Mahony-style complementary attitude filter with gyro-bias estimation (Mahony, Hamel & Pflimlin, IEEE TAC 2008).

State: q_ned_frd (Hamilton [w, x, y, z], FRD → NED) and the gyro bias b [rad/s, FRD]. At every IMU sample::

    e_acc = f̂_meas × f̂_pred,   f_pred = Rᵀ (a_ned − g e3)          (unit vectors, body FRD)
    ω     = ω_gyro − b + k_p,acc e_acc
    q    ← q ⊗ exp(½ ω dt)  (exact quaternion exponential, then renormalised)
    b    ← sat(b − k_i,acc e_acc dt, ±b_max)

``a_ned`` is the kinematic acceleration [m/s², NED] supplied by the caller (0 when unknown), so the filter compares
the measured specific-force direction with the one the attitude and the known acceleration predict. The accelerometer
term is skipped when | |f| − g | > accel_gate·g (large manoeuvres, impacts, free fall). At every magnetometer sample
the heading of the field rotated into NED is compared with the declination and the error is applied as a rotation
about the NED down axis only (left-multiplication by q_z), so the magnetometer can never tilt roll or pitch; its
body-frame image Rᵀ e3 feeds the bias integrator (that is how the body z bias becomes observable).

Initialisation: roll and pitch from the (averaged) accelerometer, yaw from the tilt-compensated (averaged)
magnetometer plus the declination, the bias from the mean gyro over the same still period.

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
by default: a double pole at −0.5 rad/s), then switch to the nominal gains; the caller ends the alignment early
(:meth:`AttitudeFilter.end_alignment`) as soon as the vehicle moves. In flight a large k_p,acc is harmful: the
accelerometer direction departs from gravity during every manoeuvre the a_ned input does not capture, and in
closed loop with a position controller k_p,acc = 1 let the tilt error and the controller's oscillation feed each
other (1.4° RMS roll error in a 10 s hover), while 0.3 keeps it at ~0.2°.
"""
from __future__ import annotations

import math

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def _wrap_pi(a: float) -> float:
    """Wrap an angle [rad] to (−π, π]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def quat_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    """q_ned_frd from ZYX Euler angles [rad]: q = q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def attitude_from_accel_mag(accel_frd: Vec3, mag_frd: Vec3, declination_rad: float) -> Quat | None:
    """Initial q_ned_frd from one specific force [m/s², FRD] (vehicle not accelerating) and one field [any unit, FRD].

    Roll and pitch come from the accelerometer (f = −g Rᵀ e3 at rest); yaw from the tilt-compensated field:
    with m_l the field in the level frame, ψ = atan2(−m_l,y, m_l,x) + declination. None if either vector is
    degenerate (zero, non-finite, or the field vertical).
    """
    fx, fy, fz = accel_frd
    if not (fx * fx + fy * fy + fz * fz > 1e-6):
        return None
    roll = math.atan2(-fy, -fz)
    pitch = math.atan2(fx, math.sqrt(fy * fy + fz * fz))
    mx, my, mz = mag_frd
    sr, cr, sp, cp = math.sin(roll), math.cos(roll), math.sin(pitch), math.cos(pitch)
    # level-frame field: m_l = R_y(θ) R_x(φ) m_b
    mlx = cp * mx + sp * (sr * my + cr * mz)
    mly = cr * my - sr * mz
    if not (mlx * mlx + mly * mly > 1e-12) or not math.isfinite(mlx + mly):
        return None
    yaw = _wrap_pi(math.atan2(-mly, mlx) + declination_rad)
    return quat_from_euler(roll, pitch, yaw)


class AttitudeFilter:
    """Complementary attitude + gyro-bias filter. Pure: stepped by the caller with explicit dt; no clock, no I/O.

    Gains: kp_acc, kp_mag [rad/s]; ki_acc, ki_mag [rad/s²] per rad of error; bias_limit [rad/s];
    accel_gate [fraction of g]; declination_rad [rad] (east positive); align_s [s], align_kp [rad/s], align_ki
    [rad/s²]: the gains of both loops for the first align_s after initialisation; residual_tau_s [s]: time
    constant of the low-passed residuals (:attr:`acc_residual`, :attr:`mag_residual`) used for health.
    """

    __slots__ = ("kp_acc", "kp_mag", "ki_acc", "ki_mag", "bias_limit", "accel_gate", "gravity", "declination",
                 "align_s", "align_kp", "align_ki", "residual_tau_s", "q", "bias", "initialised", "age_s",
                 "align_until_s", "acc_err_lp", "mag_err_lp", "acc_used", "acc_rejected")

    def __init__(self, *, kp_acc: float, kp_mag: float, ki_acc: float, ki_mag: float, bias_limit: float,
                 accel_gate: float, gravity: float, declination_rad: float, align_s: float,
                 align_kp: float, align_ki: float, residual_tau_s: float = 0.5) -> None:
        self.kp_acc, self.kp_mag, self.ki_acc, self.ki_mag = kp_acc, kp_mag, ki_acc, ki_mag
        self.bias_limit, self.accel_gate, self.gravity = bias_limit, accel_gate, gravity
        self.declination = declination_rad
        self.align_s, self.align_kp, self.align_ki = align_s, align_kp, align_ki
        self.residual_tau_s = residual_tau_s
        self.reset()

    def reset(self) -> None:
        """Forget the attitude and the bias (the next :meth:`initialise` starts over)."""
        self.q: Quat = (1.0, 0.0, 0.0, 0.0)
        self.bias: Vec3 = (0.0, 0.0, 0.0)
        self.initialised = False
        self.age_s = 0.0  # [s] time propagated since initialisation
        self.align_until_s = self.align_s  # [s] age at which the alignment gains end
        self.acc_err_lp: Vec3 = (0.0, 0.0, 0.0)  # [rad] low-passed accelerometer error vector, FRD
        self.mag_err_lp = 0.0  # [rad] low-passed heading error
        self.acc_used = False  # the accelerometer correction was applied at the last IMU sample
        self.acc_rejected = 0  # IMU samples whose accelerometer magnitude failed the gate

    def initialise(self, accel_frd: Vec3, mag_frd: Vec3, gyro_bias_frd: Vec3 = (0.0, 0.0, 0.0)) -> bool:
        """Set q from an accelerometer [m/s², FRD] and a magnetometer [any unit, FRD] sample (or averages of a
        few taken at rest) and the bias from gyro_bias_frd [rad/s] (the mean gyro at rest; ignored if any
        component exceeds the bias limit, i.e. the vehicle was turning). False if the samples are unusable."""
        g = self.gravity
        fx, fy, fz = accel_frd
        n = math.sqrt(fx * fx + fy * fy + fz * fz)
        if not (abs(n - g) <= self.accel_gate * g):
            return False
        q = attitude_from_accel_mag(accel_frd, mag_frd, self.declination)
        if q is None:
            return False
        self.q = q
        lim = self.bias_limit
        b = gyro_bias_frd
        ok = math.isfinite(b[0] + b[1] + b[2]) and max(abs(b[0]), abs(b[1]), abs(b[2])) <= lim
        self.bias = (b[0], b[1], b[2]) if ok else (0.0, 0.0, 0.0)
        self.initialised = True
        self.age_s = 0.0
        self.align_until_s = self.align_s
        self.acc_err_lp = (0.0, 0.0, 0.0)
        self.mag_err_lp = 0.0
        return True

    @property
    def acc_residual(self) -> float:
        """[rad] low-passed angle between measured and predicted specific force (noise averaged out)."""
        ex, ey, ez = self.acc_err_lp
        return math.sqrt(ex * ex + ey * ey + ez * ez)

    @property
    def mag_residual(self) -> float:
        """[rad] low-passed heading error (signed)."""
        return self.mag_err_lp

    @property
    def aligning(self) -> bool:
        """True during the first align_s after initialisation (alignment gains in use)."""
        return self.age_s < self.align_until_s

    def end_alignment(self) -> None:
        """Switch to the nominal gains now (the caller has seen the vehicle move), until the next initialisation."""
        if self.age_s < self.align_until_s:
            self.align_until_s = self.age_s

    def update_imu(self, gyro_frd: Vec3, accel_frd: Vec3, accel_ned: Vec3, dt: float) -> Vec3:
        """Correct with the accelerometer and propagate over dt [s] with the gyro; return R(q) f [m/s², NED].

        gyro_frd [rad/s] raw (bias included), accel_frd [m/s²] specific force, accel_ned [m/s²] kinematic
        acceleration estimate (0 if unknown). The returned vector is the specific force rotated into NED with
        the propagated attitude (add g e3 for the kinematic acceleration).
        """
        qw, qx, qy, qz = self.q
        bx, by, bz = self.bias
        fx, fy, fz = accel_frd
        g = self.gravity
        wx, wy, wz = gyro_frd[0] - bx, gyro_frd[1] - by, gyro_frd[2] - bz
        fn = math.sqrt(fx * fx + fy * fy + fz * fz)
        if abs(fn - g) <= self.accel_gate * g:
            # predicted specific force Rᵀ (a − g e3)
            an, ae, ad = accel_ned[0], accel_ned[1], accel_ned[2] - g
            px = ((1.0 - 2.0 * (qy * qy + qz * qz)) * an + 2.0 * (qx * qy + qw * qz) * ae
                  + 2.0 * (qx * qz - qw * qy) * ad)
            py = (2.0 * (qx * qy - qw * qz) * an + (1.0 - 2.0 * (qx * qx + qz * qz)) * ae
                  + 2.0 * (qy * qz + qw * qx) * ad)
            pz = (2.0 * (qx * qz + qw * qy) * an + 2.0 * (qy * qz - qw * qx) * ae
                  + (1.0 - 2.0 * (qx * qx + qy * qy)) * ad)
            pn = math.sqrt(px * px + py * py + pz * pz)
            if pn > 1e-3:
                s = 1.0 / (fn * pn)
                ex = (fy * pz - fz * py) * s
                ey = (fz * px - fx * pz) * s
                ez = (fx * py - fy * px) * s
                lx, ly, lz = self.acc_err_lp
                a = dt / (self.residual_tau_s + dt)
                self.acc_err_lp = (lx + a * (ex - lx), ly + a * (ey - ly), lz + a * (ez - lz))
                if self.age_s < self.align_until_s:
                    kp, ki = self.align_kp, self.align_ki * dt
                else:
                    kp, ki = self.kp_acc, self.ki_acc * dt
                wx += kp * ex
                wy += kp * ey
                wz += kp * ez
                self._set_bias(bx - ki * ex, by - ki * ey, bz - ki * ez)
                self.acc_used = True
            else:
                self.acc_used = False
        else:
            self.acc_used = False
            self.acc_rejected += 1
        # q ← q ⊗ exp(½ ω dt)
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
        qw, qx, qy, qz = nw * inv, nx * inv, ny * inv, nz * inv
        self.q = (qw, qx, qy, qz)
        self.age_s += dt
        # R(q) f
        return ((1.0 - 2.0 * (qy * qy + qz * qz)) * fx + 2.0 * (qx * qy - qw * qz) * fy
                + 2.0 * (qx * qz + qw * qy) * fz,
                2.0 * (qx * qy + qw * qz) * fx + (1.0 - 2.0 * (qx * qx + qz * qz)) * fy
                + 2.0 * (qy * qz - qw * qx) * fz,
                2.0 * (qx * qz - qw * qy) * fx + 2.0 * (qy * qz + qw * qx) * fy
                + (1.0 - 2.0 * (qx * qx + qy * qy)) * fz)

    def update_mag(self, mag_frd: Vec3, dt: float) -> bool:
        """Heading correction from one field sample [any unit, FRD] covering dt [s]; False if unusable.

        The error e = wrap(declination − heading of R m) [rad] is applied as a rotation k_p,mag e dt about the
        NED down axis (roll and pitch untouched) and integrated into the bias along the body image of that axis.
        """
        qw, qx, qy, qz = self.q
        mx, my, mz = mag_frd
        # R m, north and east components only
        mn = (1.0 - 2.0 * (qy * qy + qz * qz)) * mx + 2.0 * (qx * qy - qw * qz) * my + 2.0 * (qx * qz + qw * qy) * mz
        me = 2.0 * (qx * qy + qw * qz) * mx + (1.0 - 2.0 * (qx * qx + qz * qz)) * my + 2.0 * (qy * qz - qw * qx) * mz
        h2 = mn * mn + me * me
        if not (h2 > 1e-3 * (mx * mx + my * my + mz * mz)) or not math.isfinite(h2):
            return False  # field (nearly) vertical: heading undefined
        err = _wrap_pi(self.declination - math.atan2(me, mn))
        self.mag_err_lp += dt / (self.residual_tau_s + dt) * (err - self.mag_err_lp)
        if self.age_s < self.align_until_s:
            kp, ki = self.align_kp, self.align_ki * err * dt
        else:
            kp, ki = self.kp_mag, self.ki_mag * err * dt
        half = 0.5 * kp * err * dt
        c, s = math.cos(half), math.sin(half)
        # q ← q_z(angle) ⊗ q
        nw, nx, ny, nz = c * qw - s * qz, c * qx - s * qy, c * qy + s * qx, c * qz + s * qw
        inv = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        self.q = (nw * inv, nx * inv, ny * inv, nz * inv)
        # body image of the NED down axis: third row of R
        dbx, dby, dbz = 2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)
        bx, by, bz = self.bias
        self._set_bias(bx - ki * dbx, by - ki * dby, bz - ki * dbz)
        return True

    def _set_bias(self, bx: float, by: float, bz: float) -> None:
        lim = self.bias_limit
        self.bias = (lim if bx > lim else (-lim if bx < -lim else bx),
                     lim if by > lim else (-lim if by < -lim else by),
                     lim if bz > lim else (-lim if bz < -lim else bz))
