"""Magnetometer fusion: the heading correction and the initial alignment.

Heading correction: at every magnetometer sample the heading of the field rotated into NED is compared with the
declination, and the error e = wrap(declination − heading of R m) [rad] is applied as a rotation k_p,mag e dt about
the NED down axis only (left-multiplication by q_z), so the magnetometer can never tilt roll or pitch; its
body-frame image Rᵀ e3 feeds the bias integrator, b ← sat(b − k_i,mag e dt Rᵀ e3) (that is how the body z bias
becomes observable). dt is the time since the last sample that corrected the heading, bounded by max_fusion_dt_s.
A field whose norm leaves ±mag_norm_tolerance of the norm at initialisation (a magnetic disturbance) is rejected,
as is a field too close to vertical for a heading, and a stuck one: a field bit-identical to the previous
sample although the attitude has turned by mag_stuck_rad since the field last changed (a real sensor's noise never
repeats; a vehicle at rest, even noise-free, never turns), until the field moves again.

Initial alignment: the attitude is initialised at the first magnetometer sample after att_init_samples IMU samples,
from the means of the accelerometer and magnetometer samples so far (the vehicle is assumed still at start-up):
roll and pitch from the averaged accelerometer, yaw from the tilt-compensated averaged magnetometer plus the
declination, the bias from the mean gyro over the same still period. If the vehicle was not still (|f| not within
the accelerometer gate of g) or the field is unusable, averaging starts again. Pure: no I/O, no clock, no globals.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math

from autopilot.core.cycle import MagSample
from autopilot.core.rotation import Quat, Vec3, finite, quat_from_euler, rotate_frd_to_ned, wrap_pi
from autopilot.estimation.core import EstimatorCore, norm3
from autopilot.estimation.health import fresh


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
    if not (mlx * mlx + mly * mly > 1e-12) or not finite(mlx + mly):
        return None
    yaw = wrap_pi(math.atan2(-mly, mlx) + declination_rad)
    return quat_from_euler(roll, pitch, yaw)


def heading_error_rad(q_ned_frd: Quat, mag_frd: Vec3, declination_rad: float) -> float | None:
    """wrap(declination − heading of R m) [rad]: how far to turn the attitude about NED down so that the field
    [any unit, FRD] points to magnetic north. None when the field is (nearly) vertical: heading undefined."""
    mn, me, _ = rotate_frd_to_ned(q_ned_frd, mag_frd)
    mx, my, mz = mag_frd
    h2 = mn * mn + me * me
    if not (h2 > 1e-3 * (mx * mx + my * my + mz * mz)) or not finite(h2):
        return None
    return wrap_pi(declination_rad - math.atan2(me, mn))


class MagFusion:
    """The magnetometer model: initialises the core's attitude, then corrects its heading.

    ``used_us`` [µs] is the last sample that corrected the heading (or initialised), ``consistent`` whether the last
    sample was usable, :attr:`heading_residual` the low-passed heading error.
    """

    __slots__ = ("core", "declination_rad", "mag_us", "used_us", "norm_ref", "consistent", "heading_err_lp",
                 "_last_field", "_q_changed")

    def __init__(self, core: EstimatorCore) -> None:
        self.core = core
        self.declination_rad = math.radians(core.params.mag_declination_deg)
        self.reset()

    def reset(self) -> None:
        """Forget the sample times, the norm reference and the residual."""
        self.mag_us: int | None = None
        self.used_us: int | None = None
        self.norm_ref = 0.0  # [gauss] field norm at initialisation
        self.consistent = False
        self.heading_err_lp = 0.0  # [rad] low-passed heading error
        self._last_field: Vec3 | None = None  # the previous sample's field
        self._q_changed: Quat | None = None  # the attitude when the field last changed

    @property
    def heading_residual(self) -> float:
        """[rad] low-passed heading error (signed)."""
        return self.heading_err_lp

    def heading_fresh(self, now_us: int) -> bool:
        """The heading was corrected within mag_timeout_us before now_us [µs]."""
        return fresh(self.used_us, now_us, self.core.params.mag_timeout_us)

    def ok(self, now_us: int) -> bool:
        """mag_ok: attitude initialised, last sample consistent, heading fresh."""
        return self.core.att.initialised and self.consistent and self.heading_fresh(now_us)

    def fuse(self, s: MagSample) -> None:
        """One magnetometer sample: initialises the attitude (see the module docstring) or corrects the heading.
        Samples with non-increasing time or non-finite values are ignored and counted in the core."""
        core = self.core
        t = s.time_us
        last = self.mag_us
        if last is not None and t <= last:
            core.rejected["mag_time"] += 1
            return
        m = s.field_frd_gauss
        if not finite(m[0] + m[1] + m[2]):
            core.rejected["mag_nan"] += 1
            return
        self.mag_us = t
        att = core.att
        if not att.initialised:
            self._try_initialise(t, m)
            return
        p = core.params
        if m != self._last_field or self._q_changed is None:
            self._last_field, self._q_changed = m, att.q
        else:
            a, b = att.q, self._q_changed
            dot = abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])
            if 2.0 * math.acos(min(dot, 1.0)) > p.mag_stuck_rad:
                core.rejected["mag_stuck"] += 1
                self.consistent = False
                return
        if abs(norm3(m) - self.norm_ref) > p.mag_norm_tolerance * self.norm_ref:
            core.rejected["mag_norm"] += 1
            self.consistent = False
            return
        dt = 0.0 if self.used_us is None else min((t - self.used_us) * 1e-6, p.max_fusion_dt_s)
        q = att.q
        err = heading_error_rad(q, m, self.declination_rad)
        if err is None:
            core.rejected["mag_heading"] += 1
            self.consistent = False
            return
        self.heading_err_lp += dt / (p.att_residual_tau_s + dt) * (err - self.heading_err_lp)
        kp, ki = (p.align_kp, p.align_ki) if att.aligning else (p.kp_mag, p.ki_mag)
        ki_e = ki * err * dt
        # body image of the NED down axis (third row of R), unchanged by the rotation about it
        qw, qx, qy, qz = q
        dbx, dby, dbz = 2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)
        att.rotate_heading(kp * err * dt)
        bx, by, bz = att.bias
        att.set_bias(bx - ki_e * dbx, by - ki_e * dby, bz - ki_e * dbz)
        self.used_us = t
        self.consistent = True

    def _try_initialise(self, t: int, m: Vec3) -> None:
        """Average the samples so far; initialise the attitude once att_init_samples IMU samples are in."""
        core = self.core
        p = core.params
        still = core.still
        still.add_mag(m)
        acc = still.acc
        na = acc[3]
        if na < p.att_init_samples:
            return
        a = (acc[0] / na, acc[1] / na, acc[2] / na)
        gs = still.gyro
        b = (gs[0] / na, gs[1] / na, gs[2] / na)
        ms = still.mag
        nm = ms[3]
        mm = (ms[0] / nm, ms[1] / nm, ms[2] / nm)
        norm = norm3(mm)
        g = p.gravity
        q = None
        if norm > 0.0 and abs(norm3(a) - g) <= p.accel_gate * g:  # still: |f| ≈ g
            q = attitude_from_accel_mag(a, mm, self.declination_rad)
        if q is None:  # not still or field unusable: start averaging again
            still.clear()
            return
        lim = p.gyro_bias_limit  # a larger mean rate means the vehicle was turning: no bias learnt from it
        ok = finite(b[0] + b[1] + b[2]) and max(abs(b[0]), abs(b[1]), abs(b[2])) <= lim
        core.att.initialise(q, (b[0], b[1], b[2]) if ok else (0.0, 0.0, 0.0))
        self.norm_ref = norm
        self.used_us = t
        self.consistent = True
