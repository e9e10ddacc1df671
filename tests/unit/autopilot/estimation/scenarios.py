"""Estimator end-to-end test fixtures: simulator frames converted to autopilot samples, and an analytic (exact,
noise-free) sensor stream for level constant-velocity flight. The simulator only generates sensor data; the estimator
sees the samples, never the truth."""
from __future__ import annotations

import math

from autopilot.core.cycle import BaroSample, ImuSample, MagSample, VehicleEstimate
from autopilot.core.topics import GpsSample
from autopilot.estimation import Estimator, EstimatorParams
from simulator.core import SensorFrame
from simulator.environment import Environment, isa_pressure_pa, magnetic_field_ned_gauss, ned_to_geodetic
from simulator.rotation import quat_multiply

IMU_DT_US = 4000  # 250 Hz, as in lockstep
G = 9.8


# ---------------------------------------------------------------------------------------------------- helpers
def params_for(env: Environment, **kw) -> EstimatorParams:
    """Estimator parameters with the declination of the simulator's Earth field at home."""
    b = magnetic_field_ned_gauss(env.home_lat_deg, env.home_lon_deg, env.home_alt_m)
    return EstimatorParams(gravity=env.gravity, mag_declination_deg=math.degrees(math.atan2(b[1], b[0])), **kw)


def feed(est: Estimator, frame: SensorFrame) -> None:
    """Convert one simulator frame into autopilot samples and push them (IMU first, as the autopilot does)."""
    i = frame.imu
    est.push_imu(ImuSample(time_us=i.time_us, accel_frd=i.accel_frd, gyro_frd=i.gyro_frd))
    if frame.mag is not None:
        est.push_mag(MagSample(time_us=frame.mag.time_us, field_frd_gauss=frame.mag.field_frd_gauss))
    if frame.baro is not None:
        b = frame.baro
        est.push_baro(BaroSample(time_us=b.time_us, pressure_pa=b.pressure_hpa * 100.0,
                                 temperature_degc=b.temperature_degc))
    if frame.gps is not None:
        g = frame.gps
        est.push_gps(GpsSample(time_us=g.time_us, lat_deg=g.lat_deg, lon_deg=g.lon_deg, alt_m=g.alt_m,
                               vel_ned=g.vel_ned, eph_m=g.eph_m, epv_m=g.epv_m, fix_type=g.fix_type,
                               satellites=g.satellites))


def attitude_error(q_est, q_true) -> tuple[float, float, float]:
    """Small-angle error vector [rad] of q_est relative to q_true, body FRD (≈ roll, pitch, yaw errors)."""
    d = quat_multiply((q_true[0], -q_true[1], -q_true[2], -q_true[3]), q_est)
    s = 2.0 if d[0] >= 0.0 else -2.0
    return (s * d[1], s * d[2], s * d[3])


def is_finite(st: VehicleEstimate) -> bool:
    vals = (*st.pos_ned, *st.vel_ned, *st.q_ned_frd, *st.omega_frd, *st.gyro_bias_frd, *st.accel_ned)
    return all(math.isfinite(v) for v in vals)


class Synthetic:
    """Analytic sensor data for constant-velocity, level, north-facing flight at a fixed altitude.

    IMU at 250 Hz reads f = (0, 0, −g), ω = 0; magnetometer 100 Hz; barometer 50 Hz; GPS fixes measured on a
    5 Hz grid and delivered latency_s later (exact, noise-free). The estimator's local origin is the first fix,
    so the local truth is p(t) − p(t_first_measurement).
    """

    FIELD = (0.2, 0.0, 0.44)  # [gauss] NED, declination 0

    def __init__(self, vel_ne: tuple[float, float], latency_s: float = 0.12) -> None:
        self.vel = (vel_ne[0], vel_ne[1], 0.0)
        self.latency_us = round(latency_s * 1e6)
        self.home = (47.0, 8.0, 500.0)
        self.t_us = 0
        self.next_fix_us = 0
        self.queue: list[int] = []  # measurement times waiting for delivery
        self.first_meas_us: int | None = None

    def pos(self, t_us: int) -> tuple[float, float, float]:
        t = t_us * 1e-6
        return (self.vel[0] * t, self.vel[1] * t, 0.0)

    def local_truth(self, t_us: int) -> tuple[float, float, float]:
        p, p0 = self.pos(t_us), self.pos(self.first_meas_us or 0)
        return (p[0] - p0[0], p[1] - p0[1], p[2] - p0[2])

    def step(self, est: Estimator, gps_override=None) -> None:
        """Advance 4 ms and push the samples due; gps_override(sample) may replace a fix."""
        self.t_us += IMU_DT_US
        t = self.t_us
        est.push_imu(ImuSample(time_us=t, accel_frd=(0.0, 0.0, -G), gyro_frd=(0.0, 0.0, 0.0)))
        if t % 10_000 == 0:
            est.push_mag(MagSample(time_us=t, field_frd_gauss=self.FIELD))
        if t % 20_000 == 0:
            est.push_baro(BaroSample(time_us=t, pressure_pa=isa_pressure_pa(self.home[2]), temperature_degc=11.0))
        if t >= self.next_fix_us:
            self.queue.append(t)
            self.next_fix_us += 200_000
        if self.queue and t >= self.queue[0] + self.latency_us:
            tm = self.queue.pop(0)
            if self.first_meas_us is None:
                self.first_meas_us = tm
            lat, lon, alt = ned_to_geodetic(self.pos(tm), *self.home)
            s = GpsSample(time_us=t, lat_deg=lat, lon_deg=lon, alt_m=alt, vel_ned=self.vel, eph_m=1.0, epv_m=1.5,
                          fix_type=3, satellites=10)
            if gps_override is not None:
                s = gps_override(s)
            if s is not None:
                est.push_gps(s)


def run_synthetic(est: Estimator, syn: Synthetic, seconds: float, gps_override=None) -> None:
    for _ in range(round(seconds * 1e6 / IMU_DT_US)):
        syn.step(est, gps_override)
