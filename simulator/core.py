"""The simulator's pure core: vehicle physics, wind and sensors stepped together on integer-µs simulation time.

``SimCore.step(command, dt_us)`` holds the actuator command for ``dt_us``, integrates the physics in RK4 steps of
at most ``physics_dt_us`` (250 Hz by default), then samples the sensors: the IMU on every call, the magnetometer and
barometer on their own rates, the GPS on its rate with its latency. All noise comes from generators spawned from
one seed, one per noise source, so a seed reproduces a run bit for bit and switching one sensor off does not change
the noise of the others.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from typing import ClassVar

import numpy as np
from mypy_extensions import mypyc_attr

from simulator.bench import BenchHold
from simulator.sensors.errors import SensorErrors
from simulator.airframe import Airframe, table1
from simulator.battery import Battery, BatteryConfig
from simulator.dynamics import PHYSICS_DT_US, Trirotor, TruthState
from simulator.environment import Environment, WindField, disturbance_torque_frd, magnetic_field_ned_gauss
from simulator.faults import FaultState
from simulator.record import Sample
from simulator.rotation import Quat, Vec3, quat_from_euler, rotation_vector_between
from simulator.sensors import (BaroNoise, Barometer, BaroSample, Gps, GpsNoise, GpsSample, Imu, ImuNoise,
                               ImuSample, Magnetometer, MagNoise, MagSample)
from simulator.trim import HoverTrim, hover_trim

Command = tuple[float, float, float, float]  # (ω1, ω2, ω3 [rad/s], α [rad])


@mypyc_attr(native_class=False)  # a value that is copied and pickled: a plain class
@dataclass(frozen=True, slots=True)
class SensorConfig:
    imu: ImuNoise = field(default_factory=ImuNoise)
    mag: MagNoise = field(default_factory=MagNoise)
    baro: BaroNoise = field(default_factory=BaroNoise)
    gps: GpsNoise = field(default_factory=GpsNoise)
    mag_rate_hz: float = 100.0  # Gazebo magnetometer plugin
    baro_rate_hz: float = 50.0  # Gazebo barometer plugin

    def scaled(self, k: float) -> "SensorConfig":
        """Every noise, walk, bias and drift magnitude times ``k`` >= 0 (rates, latencies, time constants and
        the reported GPS accuracies unchanged): the noise-scale factor of campaigns."""
        if not (k >= 0.0 and k < float("inf")):
            raise ValueError(f"noise scale {k} must be a finite number >= 0")
        return SensorConfig(_scaled(self.imu, k), _scaled(self.mag, k), _scaled(self.baro, k),
                            _scaled(self.gps, k), self.mag_rate_hz, self.baro_rate_hz)

    @classmethod
    def noise_free(cls) -> "SensorConfig":
        """Ideal sensors (same rates and GPS latency), for tests."""
        return cls(imu=ImuNoise.zero(), mag=MagNoise.zero(), baro=BaroNoise.zero(), gps=GpsNoise.zero())


def _scaled(noise, k: float):  # noqa: ANN001 (any of the noise dataclasses)
    """A copy of a noise dataclass with every density, walk, sigma and drift field times k."""
    keys = [f.name for f in fields(noise) if any(w in f.name for w in ("density", "walk", "sigma", "drift"))]
    return replace(noise, **{n: getattr(noise, n) * k for n in keys})


class SensorFrame(Sample):
    """What the sensors produced at the end of one step; None where a sensor had no new sample. A plain class, not
    a NamedTuple: it is built every step, and compiled a plain class costs a tenth (docs/performance.md §2)."""

    _fields: ClassVar[tuple[str, ...]] = ("imu", "mag", "baro", "gps")

    def __init__(self, imu: ImuSample, mag: MagSample | None, baro: BaroSample | None, gps: GpsSample | None) -> None:
        self.imu = imu
        self.mag = mag
        self.baro = baro
        self.gps = gps


class SimCore:
    """Physics + environment + sensors. Pure: no sockets, no clock, randomness only from the seed."""

    def __init__(self, airframe: Airframe | None = None, env: Environment | None = None, seed: int = 0,
                 sensors: SensorConfig | None = None, physics_dt_us: int = PHYSICS_DT_US,
                 sensor_errors: bool = False) -> None:
        """sensor_errors: the board's uncalibrated errors (simulator/sensors/errors.py), drawn from the seed."""
        self.airframe = (airframe or table1()).validate()
        self.env = (env or Environment()).validate()
        self.sensor_config = sensors or SensorConfig()
        if physics_dt_us <= 0:
            raise ValueError(f"physics_dt_us = {physics_dt_us} must be > 0")
        # RK4 on a first-order lag diverges for h/τ > 2.785 and is inaccurate well before: keep h ≤ τ/2
        af = self.airframe
        for name in ("tau_motor_up", "tau_motor_down", "tau_servo"):
            tau = getattr(af, name)
            if physics_dt_us * 1e-6 > 0.5 * tau:
                raise ValueError(f"physics step {physics_dt_us} µs is too long for airframe {af.name!r}: "
                                 f"{name} = {tau} s needs a step of at most {0.5 * tau * 1e6:.0f} µs "
                                 f"(a higher --physics-rate)")
        self.physics_dt_us = physics_dt_us
        self.seed = seed
        rngs = np.random.default_rng(seed).spawn(5)
        self.plant = Trirotor(self.airframe, self.env)
        self.wind = WindField(self.env.wind, rngs[0])
        sc = self.sensor_config
        e = self.env
        self.imu = Imu(sc.imu, rngs[1])
        self.mag = Magnetometer(sc.mag, magnetic_field_ned_gauss(e.home_lat_deg, e.home_lon_deg, e.home_alt_m),
                                rngs[2])
        self.baro = Barometer(sc.baro, e.home_alt_m, rngs[3])
        self.gps = Gps(sc.gps, e.home_lat_deg, e.home_lon_deg, e.home_alt_m, rngs[4])
        self.battery = Battery(BatteryConfig(), self.trim.rotor_thrust)
        # its own stream, so that turning the errors on changes no other random number
        self.errors = SensorErrors.draw(np.random.default_rng([seed, 0xCA1])) if sensor_errors else None
        self.bench: BenchHold | None = None  # bench mode: held in a person's hands (simulator/bench.py)
        self.battery_connected = True  # a person can unplug it on the bench: no power, no readings
        self.faults = FaultState()
        self.time_us = 0
        self.command: Command = (0.0, 0.0, 0.0, 0.0)
        self._last_imu_us = 0
        self._mean_accel_ned: Vec3 | None = None  # [m/s²] over the last advance() interval
        self._mean_omega_frd: Vec3 | None = None  # [rad/s] mean body rate over it (the delta angle / dt)
        self._last_imu: ImuSample | None = None
        self._last_mag: MagSample | None = None  # the last sample sent (what a stuck sensor repeats)
        self._last_baro: BaroSample | None = None
        self._mag_period_us = round(1e6 / sc.mag_rate_hz)
        self._baro_period_us = round(1e6 / sc.baro_rate_hz)
        self._next_mag_us = 0
        self._next_baro_us = 0
        self._last_mag_us = 0
        self._last_baro_us = 0

    @property
    def trim(self) -> HoverTrim:
        return hover_trim(self.airframe, self.env.gravity)

    def reset_hover(self, altitude_m: float, roll: float | None = None, pitch: float = 0.0, yaw: float = 0.0) -> None:
        """Start airborne at altitude_m [m] with actuators at hover trim (roll defaults to the trim roll φ*)."""
        t = self.trim
        self.plant.reset(pos_ned=(0.0, 0.0, -altitude_m),
                         q_ned_frd=quat_from_euler(t.roll if roll is None else roll, pitch, yaw),
                         rotor_speed=t.rotor_speed, tilt=t.tilt)
        self.plant.on_ground = altitude_m <= 0.0
        self.command = (*t.rotor_speed, t.tilt)

    def reset_state(self, pos_ned: Vec3, vel_ned: Vec3, q_ned_frd: Quat, omega_frd: Vec3,
                    rotor_speed: Vec3, tilt: float, airborne: bool = True) -> None:
        """Place the vehicle anywhere (for tests and scenarios)."""
        self.plant.reset(pos_ned=pos_ned, vel_ned=vel_ned, q_ned_frd=q_ned_frd, omega_frd=omega_frd,
                         rotor_speed=rotor_speed, tilt=tilt)
        if airborne:
            self.plant.on_ground = False

    # ------------------------------------------------------------------ what the I/O shell may ask for
    def reset_to_ground(self) -> None:
        """The vehicle back at rest on the ground at home (time runs on); the next HIL_SENSOR says so."""
        self.plant.reset()
        self.command = (0.0, 0.0, 0.0, 0.0)

    def set_battery_soc(self, soc: float) -> None:
        """Start the pack at state of charge soc (0..1)."""
        if not 0.0 <= soc <= 1.0:
            raise ValueError(f"battery state of charge {soc} must be in [0, 1]")
        self.battery.soc = soc

    def inject_fault(self, unit: int, ftype: int, instance: int = 0) -> str:
        """Set or clear a fault (simulator/faults.py); a description, or ValueError for an unsupported pair."""
        return self.faults.apply(unit, ftype, instance)

    @property
    def imu_failed(self) -> bool:
        """The IMU is off: no HIL_SENSOR goes out (the HIL link's clock stops)."""
        return self.faults.imu_off

    @property
    def link_loss(self) -> float:
        """Share of HIL traffic a link fault drops (0 when none)."""
        return self.faults.hil_drop

    @property
    def home(self) -> tuple[float, float, float]:
        """(lat [deg], lon [deg], alt AMSL [m]) of the local origin."""
        e = self.env
        return (e.home_lat_deg, e.home_lon_deg, e.home_alt_m)

    def start_bench(self) -> BenchHold:
        """Bench mode from now on: the physics is suspended, the attitude is a person's (simulator/bench.py)."""
        x = self.plant.x
        self.bench = BenchHold((x[6], x[7], x[8], x[9]))
        return self.bench

    def release_bench(self) -> None:
        """Put the held vehicle down, level on the ground at its heading: the physics takes over again."""
        if self.bench is None:
            return
        x = self.plant.x
        q = (x[6], x[7], x[8], x[9])
        yaw = math.atan2(2.0 * (q[0] * q[3] + q[1] * q[2]), 1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]))
        self.bench = None
        self.plant.reset(pos_ned=(x[0], x[1], 0.0), q_ned_frd=quat_from_euler(0.0, 0.0, yaw))
        self._mean_accel_ned = self._mean_omega_frd = None

    def _advance_bench(self, dt_us: int) -> None:
        b = self.bench
        assert b is not None
        q = b.advance(dt_us * 1e-6)
        x = self.plant.x
        x[3:6] = [0.0, 0.0, 0.0]
        x[6:10] = list(q)
        x[10:13] = list(b.omega_frd)
        x[13:16] = [0.0, 0.0, 0.0]
        self.command = (0.0, 0.0, 0.0, 0.0)
        self.time_us += dt_us
        self._mean_accel_ned = (0.0, 0.0, 0.0)
        self._mean_omega_frd = b.omega_frd

    def advance(self, command: Command, dt_us: int) -> None:
        """Hold ``command`` (clamped to the hardware) for dt_us [µs] of physics; no sensor sampling."""
        if not self.battery_connected:  # no power: the ESCs cannot turn the rotors
            command = (0.0, 0.0, 0.0, command[3])
        if self.bench is not None:
            self._advance_bench(dt_us)
            return
        plant = self.plant
        cmd = plant.clamp_command(command)
        f = self.faults
        if f.motors_off or f.servo_stuck:
            c = list(cmd)
            for i in f.motors_off:
                c[i] = 0.0
            if f.servo_stuck:
                c[3] = plant.x[16]
            cmd = (c[0], c[1], c[2], c[3])
        b = self.battery
        b.extra_resistance_ohm, b.drain_factor = (0.5, 20.0) if f.battery_degraded else (0.0, 1.0)
        self.command = cmd
        v0 = (plant.x[3], plant.x[4], plant.x[5])
        q0 = (plant.x[6], plant.x[7], plant.x[8], plant.x[9])
        h_us = self.physics_dt_us
        remaining = dt_us
        # gusts (correlation time ~seconds) are updated once per call, not per RK4 step: same statistics, less cost
        plant.wind_ned = self.wind.update(dt_us * 1e-6)
        while remaining > 0:
            step_us = h_us if remaining >= h_us else remaining
            h_s = step_us * 1e-6
            plant.step(cmd, h_s, self.time_us * 1e-6)
            self.time_us += step_us
            remaining -= step_us
        x = plant.x
        if dt_us > 0:  # mean kinematic acceleration over the interval (captures ground-contact impulses)
            inv = 1e6 / dt_us
            self._mean_accel_ned = ((x[3] - v0[0]) * inv, (x[4] - v0[1]) * inv, (x[5] - v0[2]) * inv)
            th = rotation_vector_between(q0, (x[6], x[7], x[8], x[9]))
            self._mean_omega_frd = (th[0] * inv, th[1] * inv, th[2] * inv)
        kt = self.airframe.k_thrust
        self.battery.update((kt * x[13] * abs(x[13]), kt * x[14] * abs(x[14]), kt * x[15] * abs(x[15])), dt_us * 1e-6)

    def step(self, command: Command, dt_us: int) -> SensorFrame:
        """Advance dt_us [µs] under ``command``, then sample the sensors at the new time."""
        self.advance(command, dt_us)
        return self.sample_sensors()

    def sample_sensors(self) -> SensorFrame:
        t_us = self.time_us
        x = self.plant.x  # read the state directly: a TruthState snapshot costs a derivative evaluation
        q, omega = (x[6], x[7], x[8], x[9]), (x[10], x[11], x[12])
        pos, vel = (x[0], x[1], x[2]), (x[3], x[4], x[5])
        dt_imu = max(t_us - self._last_imu_us, 1) * 1e-6
        self._last_imu_us = t_us
        w_mean = self._mean_omega_frd if self._mean_omega_frd is not None else omega
        imu = self.imu.measure(t_us, self._imu_specific_force(q), w_mean, dt_imu)
        mag = baro = None
        if t_us >= self._next_mag_us:
            mag = self.mag.measure(t_us, q, max(t_us - self._last_mag_us, 1) * 1e-6)
            self._last_mag_us = t_us
            self._next_mag_us += self._mag_period_us * max(1, (t_us - self._next_mag_us) // self._mag_period_us + 1)
        if t_us >= self._next_baro_us:
            baro = self.baro.measure(t_us, pos[2], max(t_us - self._last_baro_us, 1) * 1e-6)
            self._last_baro_us = t_us
            self._next_baro_us += self._baro_period_us * max(1, (t_us - self._next_baro_us) // self._baro_period_us + 1)
        gps = self.gps.update(t_us, pos, vel)
        err = self.errors
        if err is not None:
            a, g = err.imu(imu.accel_frd, imu.gyro_frd)
            imu = ImuSample(t_us, a, g)
            if mag is not None:
                mag = MagSample(t_us, err.mag(mag.field_frd_gauss))
        f = self.faults
        if f.imu_stuck and self._last_imu is not None:
            imu = ImuSample(t_us, self._last_imu.accel_frd, self._last_imu.gyro_frd)
        elif f.imu_garbage:
            nan = float("nan")
            imu = ImuSample(t_us, (nan, nan, nan), imu.gyro_frd)
        self._last_imu = imu
        if mag is not None:
            if f.mag_stuck and self._last_mag is not None:
                mag = MagSample(t_us, self._last_mag.field_frd_gauss)
            self._last_mag = mag
        if baro is not None:
            if f.baro_stuck and self._last_baro is not None:
                lb = self._last_baro
                baro = BaroSample(t_us, lb.pressure_hpa, lb.temperature_degc, lb.pressure_alt_m)
            self._last_baro = baro
        if f.mag_off:
            mag = None
        if f.baro_off:
            baro = None
        if f.gps_off:
            gps = None
        elif gps is not None and f.gps_glitch_m:
            gps = gps._replace(lat_deg=gps.lat_deg + f.gps_glitch_m / 111_132.0)
        return SensorFrame(imu, mag, baro, gps)

    def _imu_specific_force(self, q: Quat) -> Vec3:
        """What the accelerometer reports: the specific force averaged over the sample interval, R^T (ā − g e3)
        (a real IMU integrates between samples: delta velocity / dt), so a touchdown impulse shows as a spike
        instead of vanishing between two samples."""
        a = self._mean_accel_ned
        if a is None:  # no interval yet (t = 0): the instantaneous value
            return self.truth().specific_force_frd
        qw, qx, qy, qz = q
        an, ae, ad = a[0], a[1], a[2] - self.env.gravity
        return ((1 - 2 * (qy * qy + qz * qz)) * an + 2 * (qx * qy + qw * qz) * ae + 2 * (qx * qz - qw * qy) * ad,
                2 * (qx * qy - qw * qz) * an + (1 - 2 * (qx * qx + qz * qz)) * ae + 2 * (qy * qz + qw * qx) * ad,
                2 * (qx * qz + qw * qy) * an + 2 * (qy * qz - qw * qx) * ae + (1 - 2 * (qx * qx + qy * qy)) * ad)

    def disturbance_torque(self) -> Vec3:
        """[N m, FRD] the paper's disturbance torque acting now (zero when off): for the truth log only."""
        a = self.airframe
        return disturbance_torque_frd(self.env.disturbance, self.time_us * 1e-6, (a.ixx, a.iyy, a.izz))

    def truth(self) -> TruthState:
        """The true state now. For logs, tests and HIL_STATE_QUATERNION only."""
        return self.plant.truth(self.time_us, self.command)


class LandedWatch:
    """When a scripted run is over (``--end-after-landed``): the vehicle armed once, then disarmed with the plant on
    the ground for ``after_s`` [s] of simulated time. ``on_ground`` is asked only once disarmed (truth costs)."""

    def __init__(self, after_s: float) -> None:
        self.after_us = after_s * 1e6
        self.disarmed_at_us: int | None = None  # [µs] when the disarmed vehicle was first seen on the ground
        self._was_armed = False

    def over(self, time_us: int, armed: bool, on_ground: Callable[[], bool]) -> bool:
        if armed:
            self._was_armed, self.disarmed_at_us = True, None
            return False
        if not self._was_armed:
            return False
        if self.disarmed_at_us is None:
            if not on_ground():
                return False
            self.disarmed_at_us = time_us
        return time_us - self.disarmed_at_us >= self.after_us
