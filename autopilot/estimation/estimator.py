"""The state estimator: attitude filter + position filters + sensor bookkeeping and health.

Samples are pushed as they arrive (any order between sensors, each sensor's time strictly increasing);
:meth:`Estimator.estimate` returns the state after the last IMU sample and the health at the caller's time.

* IMU (every sample): attitude correction from the accelerometer and propagation with the gyro
  (:class:`~autopilot.estimation.attitude.AttitudeFilter`), then the kinematic acceleration a = R f + g e3
  drives the position filters (:class:`~autopilot.estimation.position.PositionFilter`).
* Magnetometer: heading correction about NED down (never tilts roll/pitch). The attitude is initialised at the
  first magnetometer sample after att_init_samples IMU samples, from the means of the accelerometer and
  magnetometer samples so far (the gyro mean is the initial bias): the vehicle is assumed still at start-up.
* Barometer: ISA altitude; the mean of the first ``baro_init_samples`` samples is the height reference (the
  vehicle starts on the ground: local z = 0 there), refined with every sample while the vehicle is still
  aligning on the ground (1 Pa noise ≈ 8 cm per sample: 25 samples leave a 1.7 cm reference error, 150 samples
  0.7 cm); then the height innovation corrects the vertical filter.
* GPS: only fixes with fix_type ≥ gps_min_fix_type, satellites ≥ gps_min_satellites and eph ≤ gps_max_eph_m
  are used. The first one sets the local origin; later ones correct horizontal position and velocity and the
  vertical velocity against the estimate at arrival − gps_delay_s. GPS altitude is not fused (its bias drifts;
  the barometer is the height reference). Consecutive GPS velocities also give a low-passed kinematic
  acceleration that the attitude filter uses to predict the specific force (it is independent of the attitude
  estimate, unlike R f, which would make the accelerometer correction vanish).

Innovations beyond gate_sigma σ are rejected and counted in :attr:`Estimator.rejected` (by reason). A channel
whose innovations stay rejected for reject_reset_s, or whose aiding resumes after a timeout, is reset to the
measurement (counted in :attr:`Estimator.resets`). Samples with non-increasing time or non-finite values are
ignored and counted. Pure: no I/O, no clock (the caller passes times), no globals.
"""
from __future__ import annotations

import math

from autopilot.core.messages import (BaroSample, EstimatorHealth, GpsSample, ImuSample, MagSample, StateEstimate,
                                     Vec3)
from autopilot.estimation.attitude import AttitudeFilter
from autopilot.estimation.params import REJECT_REASONS, RESET_REASONS, EstimatorParams
from autopilot.estimation.position import FlatEarth, PositionFilter, baro_altitude_m

class Estimator:
    """Attitude, velocity and position of the vehicle from IMU, magnetometer, barometer and GPS samples."""

    def __init__(self, params: EstimatorParams | None = None) -> None:
        p = (params or EstimatorParams()).validate()
        self.params = p
        self._att = AttitudeFilter(kp_acc=p.kp_acc, kp_mag=p.kp_mag, ki_acc=p.ki_acc, ki_mag=p.ki_mag,
                                   bias_limit=p.gyro_bias_limit, accel_gate=p.accel_gate, gravity=p.gravity,
                                   declination_rad=math.radians(p.mag_declination_deg),
                                   align_s=p.align_s, align_kp=p.align_kp, align_ki=p.align_ki,
                                   residual_tau_s=p.att_residual_tau_s)
        self._pos = PositionFilter(tau_xy=p.tau_xy, tau_z=p.tau_z, kv_xy=p.kv_xy, kvb_xy=p.kvb_xy, kv_z=p.kv_z,
                                   kvb_z=p.kvb_z, accel_bias_limit=p.accel_bias_limit, history_s=p.history_s,
                                   history_len=p.history_len)
        self._gps_delay_us = round(p.gps_delay_s * 1e6)
        self._reject_reset_us = round(p.reject_reset_s * 1e6)
        self.reset()

    def reset(self) -> None:
        """Forget everything (states, origin, references, counters): as freshly constructed."""
        self._att.reset()
        self._pos.reset()
        self._rejected = dict.fromkeys(REJECT_REASONS, 0)
        self._resets = dict.fromkeys(RESET_REASONS, 0)
        # IMU
        self._imu_us: int | None = None
        self._init_acc = [0.0, 0.0, 0.0, 0]  # accelerometer sum and count before initialisation
        self._init_gyro = [0.0, 0.0, 0.0]  # gyro sum before initialisation
        self._init_mag = [0.0, 0.0, 0.0, 0]  # magnetometer sum and count before initialisation
        self._omega: Vec3 = (0.0, 0.0, 0.0)
        self._conv_s = 0.0
        self._bad_s = 0.0
        self._converged = False
        # magnetometer
        self._mag_us: int | None = None
        self._mag_used_us: int | None = None  # last sample that corrected the heading
        self._mag_norm_ref = 0.0
        self._mag_consistent = False
        # barometer
        self._baro_us: int | None = None
        self._baro_sum = 0.0
        self._baro_n = 0
        self._baro_ref_m: float | None = None  # [m] AMSL (ISA) at local z = 0
        self._baro_ok_last = False
        self._baro_accept_us: int | None = None
        self._baro_reject_since: int | None = None
        # GPS
        self._gps_us: int | None = None  # last sample of any quality
        self._gps_good_us: int | None = None  # last fix of sufficient quality
        self._gps_pos_us: int | None = None  # last accepted horizontal position
        self._gps_vel_us: int | None = None  # last accepted velocity
        self._gps_innov_ok = False
        self._gps_pos_reject_since: int | None = None
        self._gps_vel_reject_since: int | None = None
        self._origin: FlatEarth | None = None
        self._origin_alt = math.nan
        self._vel_prev: tuple[int, float, float, float] | None = None  # (time, vn, ve, vd) of the last velocity
        self._acomp: Vec3 = (0.0, 0.0, 0.0)  # [m/s²] GPS-derived kinematic acceleration, NED

    @property
    def aligning(self) -> bool:
        """True while the attitude filter runs on its still-vehicle alignment gains."""
        return self._att.initialised and self._att.aligning

    # ------------------------------------------------------------------ counters
    @property
    def rejected(self) -> dict[str, int]:
        """Ignored samples and rejected measurements by reason (a copy)."""
        return dict(self._rejected)

    @property
    def resets(self) -> dict[str, int]:
        """State resets by reason (a copy)."""
        return dict(self._resets)

    # ------------------------------------------------------------------ IMU
    def push_imu(self, s: ImuSample) -> None:
        """One IMU sample: accelerometer correction, gyro propagation, position prediction."""
        t = s.time_us
        last = self._imu_us
        if last is not None and t <= last:
            self._rejected["imu_time"] += 1
            return
        a, w = s.accel_frd, s.gyro_frd
        if not math.isfinite(a[0] + a[1] + a[2] + w[0] + w[1] + w[2]):
            self._rejected["imu_nan"] += 1
            return
        self._imu_us = t
        att = self._att
        if not att.initialised:
            acc = self._init_acc
            acc[0] += a[0]
            acc[1] += a[1]
            acc[2] += a[2]
            acc[3] += 1
            gs = self._init_gyro
            gs[0] += w[0]
            gs[1] += w[1]
            gs[2] += w[2]
            return
        p = self.params
        dt_us = t - last
        if dt_us > p.imu_timeout_us:
            self._rejected["imu_gap"] += 1
            dt_us = p.imu_timeout_us
        dt = dt_us * 1e-6
        acomp = self._acomp if (self._gps_vel_us is not None and t - self._gps_vel_us <= p.gps_timeout_us) \
            else (0.0, 0.0, 0.0)
        n_rej = att.acc_rejected
        rf = att.update_imu(w, a, acomp, dt)
        if att.acc_rejected != n_rej:
            self._rejected["accel_gate"] += 1
        self._pos.propagate(t, rf[0], rf[1], rf[2] + p.gravity, dt)
        b = att.bias
        ox, oy, oz = w[0] - b[0], w[1] - b[1], w[2] - b[2]
        self._omega = (ox, oy, oz)
        if att.aligning:  # the vehicle moves: alignment (still-vehicle gains) is over
            vz = self._pos.v[2]
            if (ox * ox + oy * oy + oz * oz > p.align_max_rate * p.align_max_rate or abs(vz) > p.align_max_vz
                    or abs(math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) - p.gravity) > p.align_max_accel):
                att.end_alignment()
        # convergence bookkeeping
        if att.acc_used:
            r = att.acc_residual
            mag_fresh = self._mag_used_us is not None and t - self._mag_used_us <= p.mag_timeout_us
            if r < p.att_residual_ok_rad and mag_fresh and abs(att.mag_residual) < p.att_residual_ok_rad:
                self._conv_s += dt
                if self._conv_s >= p.att_converge_s:
                    self._converged = True
            elif not self._converged:
                self._conv_s = 0.0
            if r > p.att_residual_fail_rad:
                self._bad_s += dt
                if self._bad_s >= p.att_converge_s:
                    self._converged = False
                    self._conv_s = 0.0
            else:
                self._bad_s = 0.0

    # ------------------------------------------------------------------ magnetometer
    def push_mag(self, s: MagSample) -> None:
        """One magnetometer sample: initialises the attitude (see the module docstring) or corrects the heading."""
        t = s.time_us
        last = self._mag_us
        if last is not None and t <= last:
            self._rejected["mag_time"] += 1
            return
        m = s.field_frd_gauss
        if not math.isfinite(m[0] + m[1] + m[2]):
            self._rejected["mag_nan"] += 1
            return
        self._mag_us = t
        n = math.sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2])
        att = self._att
        if not att.initialised:
            self._try_initialise(t, m)
            return
        if abs(n - self._mag_norm_ref) > self.params.mag_norm_tolerance * self._mag_norm_ref:
            self._rejected["mag_norm"] += 1
            self._mag_consistent = False
            return
        dt = 0.0 if self._mag_used_us is None else min((t - self._mag_used_us) * 1e-6,
                                                       self.params.max_fusion_dt_s)
        if att.update_mag(m, dt):
            self._mag_used_us = t
            self._mag_consistent = True
        else:
            self._rejected["mag_heading"] += 1
            self._mag_consistent = False

    def _try_initialise(self, t: int, m: Vec3) -> None:
        """Average the samples so far; initialise the attitude once att_init_samples IMU samples are in."""
        ms, acc = self._init_mag, self._init_acc
        ms[0] += m[0]
        ms[1] += m[1]
        ms[2] += m[2]
        ms[3] += 1
        na = acc[3]
        if na < self.params.att_init_samples:
            return
        a = (acc[0] / na, acc[1] / na, acc[2] / na)
        gs = self._init_gyro
        b = (gs[0] / na, gs[1] / na, gs[2] / na)
        nm = ms[3]
        mm = (ms[0] / nm, ms[1] / nm, ms[2] / nm)
        norm = math.sqrt(mm[0] * mm[0] + mm[1] * mm[1] + mm[2] * mm[2])
        if norm > 0.0 and self._att.initialise(a, mm, b):
            self._mag_norm_ref = norm
            self._mag_used_us = t
            self._mag_consistent = True
        else:  # not still or field unusable: start averaging again
            self._init_acc = [0.0, 0.0, 0.0, 0]
            self._init_gyro = [0.0, 0.0, 0.0]
            self._init_mag = [0.0, 0.0, 0.0, 0]

    # ------------------------------------------------------------------ barometer
    def push_baro(self, s: BaroSample) -> None:
        """One barometer sample: builds the height reference, then corrects the vertical filter."""
        t = s.time_us
        if self._baro_us is not None and t <= self._baro_us:
            self._rejected["baro_time"] += 1
            return
        pa = s.pressure_pa
        if not (math.isfinite(pa) and pa > 0.0):
            self._rejected["baro_nan"] += 1
            return
        prev = self._baro_us
        self._baro_us = t
        h = baro_altitude_m(pa)
        p = self.params
        pos = self._pos
        if self._baro_ref_m is None:
            self._baro_sum += h
            self._baro_n += 1
            if self._baro_n >= p.baro_init_samples:
                self._baro_ref_m = self._baro_sum / self._baro_n
                pos.reset_axis(2, 0.0, 0.0)  # starts at rest on the ground: z = 0, v_z = 0
                self._resets["baro_init"] += 1
                self._baro_ok_last = True
                self._baro_accept_us = t
            return
        if self.aligning:  # still on the ground: keep averaging the reference (σ of the mean ∝ 1/√n), z stays 0
            self._baro_sum += h
            self._baro_n += 1
            self._baro_ref_m = self._baro_sum / self._baro_n
            pos.reset_axis(2, 0.0, 0.0)
            self._accept_baro(t)
            return
        z_meas = self._baro_ref_m - h
        err = z_meas - pos.delayed(t)[2]
        if prev is None or t - prev > p.baro_timeout_us:
            pos.shift(2, err)  # aiding resumes after an outage: jump to the measurement
            self._resets["baro"] += 1
            self._accept_baro(t)
            return
        if abs(err) <= p.gate_sigma * p.baro_sigma_m:
            pos.correct_position(2, err, min((t - prev) * 1e-6, p.max_fusion_dt_s))
            self._accept_baro(t)
            return
        self._rejected["baro_gate"] += 1
        self._baro_ok_last = False
        if self._baro_reject_since is None:
            self._baro_reject_since = t
        elif t - self._baro_reject_since >= self._reject_reset_us:
            pos.shift(2, err)
            self._resets["baro"] += 1
            self._accept_baro(t)

    def _accept_baro(self, t: int) -> None:
        self._baro_ok_last = True
        self._baro_accept_us = t
        self._baro_reject_since = None

    # ------------------------------------------------------------------ GPS
    def push_gps(self, s: GpsSample) -> None:
        """One GPS fix (arrival time s.time_us; it measures the vehicle gps_delay_s earlier)."""
        t = s.time_us
        prev_any = self._gps_us
        if prev_any is not None and t <= prev_any:
            self._rejected["gps_time"] += 1
            return
        vel = s.vel_ned
        if not math.isfinite(s.lat_deg + s.lon_deg + s.alt_m + vel[0] + vel[1] + vel[2] + s.eph_m + s.epv_m):
            self._rejected["gps_nan"] += 1
            return
        self._gps_us = t
        p = self.params
        if s.fix_type < p.gps_min_fix_type or s.satellites < p.gps_min_satellites or s.eph_m > p.gps_max_eph_m:
            self._rejected["gps_fix"] += 1
            self._gps_innov_ok = False
            return
        prev_good = self._gps_good_us
        self._gps_good_us = t
        pos = self._pos
        t_m = t - self._gps_delay_us
        d = pos.delayed(t_m)
        if self._origin is None:
            self._origin = FlatEarth(s.lat_deg, s.lon_deg)
            self._origin_alt = s.alt_m + d[2]  # AMSL of local z = 0 (the GPS altitude is used only here)
            for i in (0, 1):  # local N, E = 0 at the measurement time; velocity from the GPS
                pos.reset_axis(i, pos.p[i] - d[i], vel[i] + (pos.v[i] - d[3 + i]))
            self._resets["gps_origin"] += 1
            self._accept_gps_pos(t)
            self._accept_gps_vel(t, vel)
            self._gps_innov_ok = True
            return
        dt = min((t - prev_good) * 1e-6, p.max_fusion_dt_s) if prev_good is not None else p.max_fusion_dt_s
        north, east = self._origin.to_ne(s.lat_deg, s.lon_deg)
        en, ee = north - d[0], east - d[1]
        evn, eve, evd = vel[0] - d[3], vel[1] - d[4], vel[2] - d[5]
        outage = prev_good is None or t - prev_good > p.gps_timeout_us  # no usable fix for a while
        ok_pos = self._fuse_gps_pos(t, en, ee, dt, max(s.eph_m, p.gps_min_sigma_m), outage)
        ok_vel = self._fuse_gps_vel(t, vel, evn, eve, evd, dt, outage)
        self._gps_innov_ok = ok_pos and ok_vel

    def _fuse_gps_pos(self, t: int, en: float, ee: float, dt: float, sigma: float, outage: bool) -> bool:
        p, pos = self.params, self._pos
        if outage:
            pos.shift(0, en)  # aiding resumes after an outage: jump to the measurement
            pos.shift(1, ee)
            self._resets["gps_pos"] += 1
            self._accept_gps_pos(t)
            return True
        if en * en + ee * ee <= (p.gate_sigma * sigma) ** 2:
            pos.correct_position(0, en, dt)
            pos.correct_position(1, ee, dt)
            self._accept_gps_pos(t)
            return True
        self._rejected["gps_pos_gate"] += 1
        if self._gps_pos_reject_since is None:
            self._gps_pos_reject_since = t
        elif t - self._gps_pos_reject_since >= self._reject_reset_us:
            pos.shift(0, en)
            pos.shift(1, ee)
            self._resets["gps_pos"] += 1
            self._accept_gps_pos(t)
        return False

    def _fuse_gps_vel(self, t: int, vel: Vec3, evn: float, eve: float, evd: float, dt: float,
                      outage: bool) -> bool:
        p, pos = self.params, self._pos
        gate = p.gate_sigma * p.gps_vel_sigma_mps
        if outage:
            pos.shift(0, 0.0, evn)
            pos.shift(1, 0.0, eve)
            self._resets["gps_vel"] += 1
            self._vel_prev = None
            self._accept_gps_vel(t, vel)
            return True
        ok = True
        if evn * evn + eve * eve <= gate * gate:
            pos.correct_velocity(0, evn, dt)
            pos.correct_velocity(1, eve, dt)
        else:
            self._rejected["gps_vel_gate"] += 1
            ok = False
        if abs(evd) <= gate:
            if self._baro_ref_m is not None:
                pos.correct_velocity(2, evd, dt)
        else:
            self._rejected["gps_vd_gate"] += 1
            ok = False
        if ok:
            self._accept_gps_vel(t, vel)
        elif self._gps_vel_reject_since is None:
            self._gps_vel_reject_since = t
        elif t - self._gps_vel_reject_since >= self._reject_reset_us:
            pos.shift(0, 0.0, evn)
            pos.shift(1, 0.0, eve)
            self._resets["gps_vel"] += 1
            self._vel_prev = None
            self._accept_gps_vel(t, vel)
        return ok

    def _accept_gps_pos(self, t: int) -> None:
        self._gps_pos_us = t
        self._gps_pos_reject_since = None

    def _accept_gps_vel(self, t: int, vel: Vec3) -> None:
        self._gps_vel_us = t
        self._gps_vel_reject_since = None
        prev = self._vel_prev
        self._vel_prev = (t, vel[0], vel[1], vel[2])
        if prev is None:
            return
        dt = (t - prev[0]) * 1e-6
        if not 0.0 < dt <= 0.5:
            self._acomp = (0.0, 0.0, 0.0)
            return
        if not self.params.accel_comp:
            return
        k = dt / (self.params.accel_comp_tau_s + dt)
        lim = 2.0 * self.params.gravity
        a = self._acomp
        out = []
        for i in range(3):
            raw = (vel[i] - prev[i + 1]) / dt
            raw = lim if raw > lim else (-lim if raw < -lim else raw)
            out.append(a[i] + k * (raw - a[i]))
        self._acomp = (out[0], out[1], out[2])

    # ------------------------------------------------------------------ output
    def estimate(self, now_us: int) -> StateEstimate:
        """The state after the last IMU sample (time_us is that sample's time) and the health at now_us [µs]."""
        p = self.params
        att, pos = self._att, self._pos

        def fresh(t: int | None, timeout: int) -> bool:
            return t is not None and now_us - t <= timeout

        imu_ok = fresh(self._imu_us, p.imu_timeout_us)
        mag_ok = att.initialised and self._mag_consistent and fresh(self._mag_used_us, p.mag_timeout_us)
        baro_ok = self._baro_ref_m is not None and self._baro_ok_last and fresh(self._baro_us, p.baro_timeout_us)
        gps_ok = self._gps_innov_ok and fresh(self._gps_good_us, p.gps_timeout_us)
        attitude_ok = att.initialised and self._converged and imu_ok
        height_ok = (self._baro_ref_m is not None and att.initialised and imu_ok
                     and fresh(self._baro_accept_us, p.baro_timeout_us))
        position_ok = (self._origin is not None and att.initialised and imu_ok
                       and fresh(self._gps_pos_us, p.gps_timeout_us))
        health = EstimatorHealth(imu_ok=imu_ok, mag_ok=mag_ok, baro_ok=baro_ok, gps_ok=gps_ok,
                                 attitude_ok=attitude_ok, height_ok=height_ok, position_ok=position_ok)
        o = self._origin
        pp, vv = pos.p, pos.v
        return StateEstimate(time_us=self._imu_us if self._imu_us is not None else now_us,
                             pos_ned=(pp[0], pp[1], pp[2]), vel_ned=(vv[0], vv[1], vv[2]), q_ned_frd=att.q,
                             omega_frd=self._omega, gyro_bias_frd=att.bias, accel_ned=pos.accel_ned,
                             origin_lat_deg=o.lat0_deg if o is not None else math.nan,
                             origin_lon_deg=o.lon0_deg if o is not None else math.nan,
                             origin_alt_m=self._origin_alt if o is not None else math.nan, health=health)
