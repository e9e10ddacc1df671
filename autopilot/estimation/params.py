"""Every gain, gate and timeout of the estimator (:class:`EstimatorParams`), and the keys of its counters.

Times in integer µs where they are compared with sample times (``*_us``), seconds elsewhere; angles in rad.
``validate()`` refuses an impossible set with the field's name. Pure data.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from mypy_extensions import mypyc_attr

from autopilot.core.params import INT32, ParamDef

# Keys of Estimator.rejected: "<sensor>_time" non-increasing time, "<sensor>_nan" non-finite values, "imu_gap" an
# IMU gap longer than imu_timeout_us (integrated over the timeout only), "accel_gate" an accelerometer correction
# skipped (|f| too far from g), "accel_clip" a GPS-aided tilt comparison skipped (a clipped accelerometer), "mag_norm" a field whose norm left the tolerance, "mag_heading" a field too close to
# vertical, "gps_fix" a fix of insufficient quality, "*_gate" an innovation outside its gate, "mag_stuck" and
# "baro_stuck" a bit-identical sample although the vehicle moved, "baro_gps" a barometer the GPS height found at
# fault. Keys of Estimator.resets: the channel reset to its measurement ("gps_hgt": the height to the GPS height).
REJECT_REASONS = ("imu_time", "imu_nan", "imu_gap", "accel_gate", "accel_clip", "mag_time", "mag_nan", "mag_norm",
                  "mag_heading", "baro_time", "baro_nan", "baro_gate", "gps_time", "gps_nan", "gps_fix", "gps_pos_gate",
                  "gps_vel_gate", "gps_vd_gate", "gps_hgt_gate", "baro_gps", "mag_stuck", "baro_stuck")
RESET_REASONS = ("gps_origin", "gps_pos", "gps_vel", "baro_init", "baro", "gps_hgt")

PARAMS = [
    ParamDef("EKF2_HGT_REF", 0, 0, 1, "", "Height reference: 0 barometer (GPS height only while the barometer is "
             "lost, without a jump), 1 GPS (the barometer then only checks); PX4's default is 1, this estimator's "
             "barometer is its tuned reference; read when the estimator starts (a reboot), as PX4", INT32),
]


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class EstimatorParams:
    """Every gain, gate and timeout of the estimator. Units in the comments; rates [rad/s], times [s] or [µs]."""

    gravity: float = 9.8  # [m/s²]
    mag_declination_deg: float = 0.0  # [deg] east positive; supplied by the caller for the flying site
    # --- attitude filter (Mahony); loops s² + kp s + ki per axis
    kp_acc: float = 0.3  # [rad/s] accelerometer (tilt) proportional gain (in flight; see attitude.py)
    kp_mag: float = 0.5  # [rad/s] magnetometer (heading) proportional gain
    ki_acc: float = 0.05  # [rad/s² per rad] bias integral gain on the accelerometer error
    ki_mag: float = 0.05  # [rad/s² per rad] bias integral gain on the heading error
    gyro_bias_limit: float = 0.1  # [rad/s] clamp of each bias component
    accel_gate: float = 0.2  # [-] accelerometer correction only when | |f| − g | ≤ accel_gate · g
    accel_clip_m_s2: float = 15.5 * 9.80665  # [m/s²] a sample with an axis beyond this is clipped (±16 g sensor)
    tilt_err_max_rad: float = 0.1  # [rad] bound on one GPS-aided tilt error (a bad interval cannot kick far)
    align_s: float = 10.0  # [s] after initialisation both loops use the alignment gains below (vehicle still)
    #                        unless it ends earlier because the vehicle moves (any of the three limits below)
    align_max_rate: float = 0.2  # [rad/s] |ω − b| (gyro noise is ~0.014 rad/s per sample)
    align_max_accel: float = 1.0  # [m/s²] | |f| − g | (accelerometer noise is ~0.1 m/s² per sample)
    align_max_vz: float = 0.25  # [m/s] |v_z| (take-off)
    align_kp: float = 1.0  # [rad/s] alignment proportional gain (accelerometer and magnetometer)
    align_ki: float = 0.25  # [rad/s² per rad] alignment integral gain (k_p²/4: critically damped)
    att_init_samples: int = 100  # [-] IMU samples (and the mag samples meanwhile) averaged for initialisation;
    #                              the mean gyro over them is the initial bias (the vehicle is still at start-up)
    accel_comp: bool = True  # use the GPS-velocity-derived acceleration in the specific-force prediction
    accel_comp_tau_s: float = 0.25  # [s] low-pass time constant of that acceleration (0.25 s halves the tilt
    #                                 error of a 7 m position step against no compensation; 1 s loses half of that)
    # --- attitude convergence (attitude_ok)
    att_converge_s: float = 3.0  # [s] of valid accel + mag corrections with small residuals; 3 s rather than 1 s
    #                              so that the alignment learns the gyro bias before anyone arms on attitude_ok
    att_residual_ok_rad: float = 0.03  # [rad] low-passed tilt and heading residual for convergence
    att_residual_fail_rad: float = 0.35  # [rad] residual held for att_converge_s that clears attitude_ok
    att_residual_tau_s: float = 0.5  # [s] low-pass of the residuals (averages the accelerometer noise out)
    # --- position filters (third-order complementary, per axis)
    tau_xy: float = 3.0  # [s] horizontal position time constant (k1 = 3/τ, k2 = 3/τ², k3 = 1/τ³)
    tau_z: float = 1.0  # [s] vertical (1 s: the 1 Pa baro noise is cheaper than the IMU's vertical drift)
    kv_xy: float = 1.0  # [1/s] GPS horizontal velocity error → velocity (Doppler velocity is unbiased: lean on it)
    kvb_xy: float = 0.1  # [1/s²] GPS horizontal velocity error → accel-bias correction
    kv_z: float = 0.1  # [1/s] GPS vertical velocity error → velocity (weak: 0.1 m/s GPS v_d noise is worse than
    #                    baro + IMU; 0.5 doubled the hover height spread in closed loop)
    kvb_z: float = 0.01  # [1/s²] GPS vertical velocity error → accel-bias correction
    accel_bias_limit: float = 1.0  # [m/s²] clamp of each accel-bias correction
    history_s: float = 0.5  # [s] depth of the estimate history for delayed measurements
    history_len: int = 512  # [-] bound of that history (0.5 s at up to 1 kHz)
    max_fusion_dt_s: float = 0.25  # [s] bound on the time one measurement's correction covers
    # --- GPS
    gps_delay_s: float = 0.12  # [s] receiver latency: measurement time = arrival − delay (cf. PX4 EKF2_GPS_DELAY)
    gps_min_fix_type: int = 3  # [-] 3D fix
    gps_min_satellites: int = 6  # [-]
    gps_max_eph_m: float = 5.0  # [m] fixes with a worse reported accuracy are not used
    gps_min_sigma_m: float = 0.5  # [m] floor on σ = eph for the position gate
    gps_vel_sigma_mps: float = 0.5  # [m/s] σ of the velocity gate
    gps_hgt_offset_tau_s: float = 10.0  # [s] low-pass of the GPS altitude's offset from the barometric height,
    #                                     learnt while the barometer is the height reference (no jump on fallback)
    hgt_ref: int = 0  # EKF2_HGT_REF: 0 barometer (GPS height only while the barometer is lost), 1 GPS
    hgt_disagree_m: float = 1.0  # [m] GPS and barometric heights further apart than this (offset removed) for
    #                              hgt_disagree_s: the barometer is at fault (stuck, drifting) and the GPS height
    #                              takes over until they agree again for reject_reset_s
    hgt_disagree_s: float = 1.0  # [s]
    # --- barometer
    baro_sigma_m: float = 0.5  # [m] σ of the height gate
    baro_init_samples: int = 25  # [-] samples averaged into the height reference (0.5 s at 50 Hz)
    baro_stuck_m: float = 0.5  # [m] ∫v_z dt reached this while the pressure stayed bit-identical:
    #                            the barometer is stuck, and its samples are rejected until the pressure moves
    # --- magnetometer
    mag_stuck_rad: float = 0.17  # [rad] (10°) the attitude turned this far while the field stayed bit-identical:
    #                              the magnetometer is stuck, and its samples are rejected until the field moves
    mag_norm_tolerance: float = 0.5  # [-] field norm must stay within ±50 % of the norm at initialisation
    # --- gates, resets, timeouts
    gate_sigma: float = 5.0  # [σ] innovation gate
    reject_reset_s: float = 5.0  # [s] of continuous rejection after which a channel is reset to the measurement
    imu_timeout_us: int = 50_000
    mag_timeout_us: int = 500_000
    baro_timeout_us: int = 500_000
    gps_timeout_us: int = 1_000_000

    def validate(self) -> "EstimatorParams":
        """Raise ValueError naming the first impossible field; return self when valid."""
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool):
                continue
            if not math.isfinite(v):
                raise ValueError(f"estimator params: {f.name} = {v} must be finite")
        positive = ("gravity", "kp_acc", "accel_clip_m_s2", "tilt_err_max_rad", "kp_mag", "gyro_bias_limit", "align_max_rate", "align_max_accel",
                    "align_max_vz", "accel_gate", "align_kp", "att_init_samples", "accel_comp_tau_s", "tau_xy",
                    "tau_z", "history_s", "history_len", "max_fusion_dt_s",
                    "gps_min_sigma_m", "gps_vel_sigma_mps", "baro_sigma_m", "baro_init_samples",
                    "mag_norm_tolerance", "gate_sigma", "imu_timeout_us", "mag_timeout_us", "baro_timeout_us",
                    "gps_timeout_us", "att_residual_ok_rad", "att_residual_fail_rad", "att_residual_tau_s",
                    "gps_hgt_offset_tau_s", "hgt_disagree_m", "hgt_disagree_s", "mag_stuck_rad", "baro_stuck_m")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"estimator params: {name} = {getattr(self, name)} must be > 0")
        if self.hgt_ref not in (0, 1):
            raise ValueError(f"estimator params: hgt_ref = {self.hgt_ref} must be 0 (barometer) or 1 (GPS)")
        for name in ("ki_acc", "ki_mag", "align_s", "align_ki", "att_converge_s", "kv_xy", "kvb_xy", "kv_z",
                     "kvb_z", "accel_bias_limit", "gps_delay_s", "reject_reset_s", "gps_max_eph_m"):
            if getattr(self, name) < 0:
                raise ValueError(f"estimator params: {name} = {getattr(self, name)} must be >= 0")
        if self.gps_delay_s >= self.history_s:
            raise ValueError(f"estimator params: gps_delay_s = {self.gps_delay_s} must be < history_s = "
                             f"{self.history_s}")
        if not 0.0 < self.accel_gate < 1.0:
            raise ValueError(f"estimator params: accel_gate = {self.accel_gate} must be in (0, 1)")
        return self
