"""IMU fusion: the accelerometer tilt correction, the gyro propagation and the position prediction (Crazyflie's
``kalman_core`` predict step with the accelerometer update of a complementary filter).

At every IMU sample, with q the attitude and b the gyro bias of the core::

    e_acc = f̂_meas × f̂_pred,   f_pred = Rᵀ (a_ned − g e3)          (unit vectors, body FRD)
    ω     = ω_gyro − b + k_p,acc e_acc
    q    ← q ⊗ exp(½ ω dt)  (exact quaternion exponential, then renormalised)
    b    ← sat(b − k_i,acc e_acc dt, ±b_max)

then the kinematic acceleration a = R f + g e3 [m/s², NED] drives the position filters, and R̂ f is integrated
into the core's history. While GPS velocity is fresh, e_acc is instead the GPS-aided tilt error Rᵀ e_ned that
:mod:`~autopilot.estimation.fuse_gps` computes at the GPS measurement time (the IMU's mean R̂ f against the GPS
velocity change over the same interval), so sustained accelerations do not tilt the estimate. Without GPS,
a_ned = 0 (gravity alone), and the accelerometer term is skipped when | |f| − g | > accel_gate·g (large
manoeuvres, impacts, free fall).
The gains are the alignment gains while the core is aligning (see :mod:`~autopilot.estimation.attitude`), and the
alignment ends as soon as the vehicle moves: |ω − b| > align_max_rate, |v_z| > align_max_vz or
| |f| − g | > align_max_accel.

Before the attitude is initialised the samples only feed the still-vehicle averages of the core (the mean gyro is
the initial bias; :mod:`~autopilot.estimation.fuse_mag` initialises). An IMU gap longer than imu_timeout_us is
integrated over the timeout only. Pure: no I/O, no clock, no globals.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math

from autopilot.core.cycle import ImuSample
from autopilot.core.rotation import Quat, Vec3, finite, rotate_frd_to_ned, rotate_ned_to_frd
from autopilot.estimation.core import EstimatorCore, norm3
from autopilot.estimation.health import fresh


def accel_error_frd(q_ned_frd: Quat, accel_frd: Vec3, accel_ned: Vec3, gravity: float) -> Vec3 | None:
    """e = f̂_meas × f̂_pred [rad, body FRD]: the small-angle rotation that turns the predicted specific force
    Rᵀ (a_ned − g e3) onto the measured one (|e| = sin of the angle between them).

    accel_frd [m/s², FRD] the measured specific force (non-zero), accel_ned [m/s², NED] the known kinematic
    acceleration, gravity [m/s²]. None when the prediction is degenerate (|f_pred| ≤ 1e-3 m/s²: free fall).
    """
    qw, qx, qy, qz = q_ned_frd
    fx, fy, fz = accel_frd
    fn = math.sqrt(fx * fx + fy * fy + fz * fz)
    an, ae, ad = accel_ned[0], accel_ned[1], accel_ned[2] - gravity
    # predicted specific force Rᵀ (a − g e3)
    px = ((1.0 - 2.0 * (qy * qy + qz * qz)) * an + 2.0 * (qx * qy + qw * qz) * ae
          + 2.0 * (qx * qz - qw * qy) * ad)
    py = (2.0 * (qx * qy - qw * qz) * an + (1.0 - 2.0 * (qx * qx + qz * qz)) * ae
          + 2.0 * (qy * qz + qw * qx) * ad)
    pz = (2.0 * (qx * qz + qw * qy) * an + 2.0 * (qy * qz - qw * qx) * ae
          + (1.0 - 2.0 * (qx * qx + qy * qy)) * ad)
    pn = math.sqrt(px * px + py * py + pz * pz)
    if not pn > 1e-3:
        return None
    s = 1.0 / (fn * pn)
    return ((fy * pz - fz * py) * s, (fz * px - fx * pz) * s, (fx * py - fy * px) * s)


class ImuFusion:
    """The IMU model: propagates the core's attitude and position with every accepted IMU sample.

    After :meth:`fuse`: ``imu_us`` [µs] the last accepted sample, ``omega_frd`` [rad/s] its bias-corrected rate,
    ``acc_used`` whether the accelerometer correction was applied, :attr:`acc_residual` the low-passed tilt residual.
    """

    __slots__ = ("core", "imu_us", "omega_frd", "acc_err_lp", "acc_used")

    def __init__(self, core: EstimatorCore) -> None:
        self.core = core
        self.reset()

    def reset(self) -> None:
        """Forget the sample time, the rate and the residual."""
        self.imu_us: int | None = None
        self.omega_frd: Vec3 = (0.0, 0.0, 0.0)
        self.acc_err_lp: Vec3 = (0.0, 0.0, 0.0)  # [rad] low-passed accelerometer error vector, FRD
        self.acc_used = False  # the accelerometer correction was applied at the last propagated sample

    @property
    def acc_residual(self) -> float:
        """[rad] low-passed angle between measured and predicted specific force (noise averaged out)."""
        return norm3(self.acc_err_lp)

    def ok(self, now_us: int) -> bool:
        """IMU samples fresh at now_us [µs] (within imu_timeout_us)."""
        return fresh(self.imu_us, now_us, self.core.params.imu_timeout_us)

    def fuse(self, s: ImuSample) -> float | None:
        """One IMU sample; returns the time step dt [s] it propagated, or None when it only fed the start-up
        averages or was ignored (time not increasing, non-finite values: counted in the core)."""
        core = self.core
        t = s.time_us
        last = self.imu_us
        if last is not None and t <= last:
            core.rejected["imu_time"] += 1
            return None
        a, w = s.accel_frd, s.gyro_frd
        if not finite(a[0] + a[1] + a[2] + w[0] + w[1] + w[2]):
            core.rejected["imu_nan"] += 1
            return None
        self.imu_us = t
        att = core.att
        if not att.initialised:
            core.still.add_imu(a, w)
            return None
        if last is None:  # first sample after an initialisation from outside: no interval to integrate yet
            return None
        p = core.params
        dt_us = t - last
        if dt_us > p.imu_timeout_us:
            core.rejected["imu_gap"] += 1
            dt_us = p.imu_timeout_us
        dt = dt_us * 1e-6
        # accelerometer correction, then propagation with the corrected rate
        g = p.gravity
        bx, by, bz = att.bias
        wx, wy, wz = w[0] - bx, w[1] - by, w[2] - bz
        fn = norm3(a)
        self.acc_used = False
        aided = None if att.aligning else core.gps_tilt_error_ned(t)
        if aided is not None or abs(fn - g) <= p.accel_gate * g:
            e = rotate_ned_to_frd(att.q, aided) if aided is not None else \
                accel_error_frd(att.q, a, (0.0, 0.0, 0.0), g)
            if e is not None:
                ex, ey, ez = e
                lx, ly, lz = self.acc_err_lp
                k = dt / (p.att_residual_tau_s + dt)
                self.acc_err_lp = (lx + k * (ex - lx), ly + k * (ey - ly), lz + k * (ez - lz))
                kp, ki = (p.align_kp, p.align_ki) if att.aligning else (p.kp_acc, p.ki_acc)
                ki_dt = ki * dt
                wx += kp * ex
                wy += kp * ey
                wz += kp * ez
                att.set_bias(bx - ki_dt * ex, by - ki_dt * ey, bz - ki_dt * ez)
                self.acc_used = True
        else:
            core.rejected["accel_gate"] += 1
        att.propagate(wx, wy, wz, dt)
        # position prediction with a = R f + g e3
        rf = rotate_frd_to_ned(att.q, a)
        core.pos.propagate(t, rf[0], rf[1], rf[2] + g, dt)
        core.add_specific_force(t, rf, dt)
        lim = p.accel_clip_m_s2
        if abs(a[0]) >= lim or abs(a[1]) >= lim or abs(a[2]) >= lim:  # the integral of this interval is wrong
            core.clip_us = t
        b = att.bias
        ox, oy, oz = w[0] - b[0], w[1] - b[1], w[2] - b[2]
        self.omega_frd = (ox, oy, oz)
        if att.aligning:  # the vehicle moves: alignment (still-vehicle gains) is over
            if (ox * ox + oy * oy + oz * oz > p.align_max_rate * p.align_max_rate
                    or abs(core.pos.v[2]) > p.align_max_vz or abs(fn - g) > p.align_max_accel):
                att.end_alignment()
        return dt
