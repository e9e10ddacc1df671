"""Physics invariants of the simulator core (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from simulator.airframe import ConfigError, table1, realistic_c
from simulator.dynamics import Trirotor
from simulator.environment import Disturbance, DisturbanceMode, Environment
from simulator.rotation import c_be_from_euler, dcm_from_quat, quat_from_euler
from simulator.trim import hover_trim

G = 9.8


def _airborne(plant: Trirotor, **kw) -> None:
    plant.reset(**kw)
    plant.on_ground = False


@pytest.mark.parametrize("make", [table1, realistic_c])
def test_hover_trim_is_an_equilibrium(make):
    # GIVEN an airframe and its computed hover trim
    airframe = make()
    trim = hover_trim(airframe, G)
    plant = Trirotor(airframe, Environment())
    _airborne(plant, pos_ned=(0, 0, -5), q_ned_frd=quat_from_euler(trim.roll, 0, 0),
              rotor_speed=trim.rotor_speed, tilt=trim.tilt)
    # WHEN the full nonlinear derivative is evaluated at the trim with the trim command
    d = plant.derivative(plant.x, (*trim.rotor_speed, trim.tilt), 0.0)
    # THEN every acceleration (linear, angular, actuator) vanishes
    assert max(abs(v) for v in d[3:]) < 1e-9
    # AND the trim matches the closed-form values of the spec for Table 1
    if airframe.name == "table1":
        assert trim.tilt == pytest.approx(0.26644, abs=1e-5)
        assert trim.roll == pytest.approx(-0.12443, abs=1e-5)
        assert trim.rotor_speed[0] == pytest.approx(15.487, abs=1e-3)
        assert trim.rotor_speed[1] == pytest.approx(11.695, abs=1e-3)
        assert trim.thrust == pytest.approx(7.8766, abs=1e-4)


def test_free_fall_accelerometer_reads_zero():
    # GIVEN a vehicle high up with its rotors stopped, tumbling slowly
    plant = Trirotor(table1(), Environment())
    _airborne(plant, pos_ned=(0, 0, -1000), q_ned_frd=quat_from_euler(0.3, -0.2, 1.0), omega_frd=(0.2, -0.1, 0.3))
    # WHEN it falls for 2 s
    for i in range(2000):
        plant.step((0, 0, 0, 0), 1e-3, i * 1e-3)
    truth = plant.truth(2_000_000, (0, 0, 0, 0))
    # THEN the ideal accelerometer reads zero and the fall follows z = z0 + g t²/2
    assert max(abs(v) for v in truth.specific_force_frd) < 1e-9
    assert truth.pos_ned[2] == pytest.approx(-1000 + 0.5 * G * 4.0, abs=1e-9)
    assert truth.vel_ned[2] == pytest.approx(G * 2.0, abs=1e-9)


def test_resting_on_ground_with_motors_off_stays_put():
    # GIVEN the vehicle resting on the ground, motors off
    plant = Trirotor(table1(), Environment())
    plant.reset(q_ned_frd=quat_from_euler(0, 0, 0.7))
    # WHEN 5 s pass
    for i in range(5000):
        plant.step((0, 0, 0, 0), 1e-3, i * 1e-3)
    truth = plant.truth(5_000_000, (0, 0, 0, 0))
    # THEN it has not moved and the accelerometer reads -g on body z
    assert truth.pos_ned == (0.0, 0.0, 0.0) and truth.vel_ned == (0.0, 0.0, 0.0)
    assert truth.on_ground and not truth.crashed
    assert truth.specific_force_frd[0] == pytest.approx(0, abs=1e-12)
    assert truth.specific_force_frd[1] == pytest.approx(0, abs=1e-12)
    assert truth.specific_force_frd[2] == pytest.approx(-G, abs=1e-12)


@pytest.mark.parametrize("izz", [0.027, 0.020])
def test_torque_free_rotation_conserves_angular_momentum(izz):
    # GIVEN a body with rotors off (gravity exerts no torque), spinning about all three axes
    airframe = dataclasses.replace(table1(), izz=izz, iyy=0.015)
    plant = Trirotor(airframe, Environment())
    _airborne(plant, pos_ned=(0, 0, -1e6), omega_frd=(1.0, -0.5, 2.0))
    J = np.diag([airframe.ixx, airframe.iyy, airframe.izz])

    def momentum_ned(x):
        R = np.array(dcm_from_quat(tuple(x[6:10])))
        return R @ J @ np.array(x[10:13])

    h0 = momentum_ned(plant.x)
    e0 = 0.5 * np.array(plant.x[10:13]) @ J @ np.array(plant.x[10:13])
    # WHEN it tumbles for 100 s at 1 kHz
    qnorm_err = 0.0
    for i in range(100_000):
        plant.step((0, 0, 0, 0), 1e-3, i * 1e-3)
        if i % 1000 == 0:
            qnorm_err = max(qnorm_err, abs(math.sqrt(sum(v * v for v in plant.x[6:10])) - 1.0))
    # THEN the world-frame angular momentum and the rotational energy are conserved and |q| stays 1
    h1 = momentum_ned(plant.x)
    e1 = 0.5 * np.array(plant.x[10:13]) @ J @ np.array(plant.x[10:13])
    assert np.linalg.norm(h1 - h0) / np.linalg.norm(h0) < 1e-6
    assert abs(e1 - e0) / e0 < 1e-6
    assert qnorm_err < 1e-12


def test_corrected_eq01_equals_quaternion_dcm(rng):
    # GIVEN random Euler angles away from the pitch singularity
    for _ in range(500):
        roll, yaw = rng.uniform(-math.pi, math.pi, 2)
        pitch = rng.uniform(-1.5, 1.5)
        # WHEN both the corrected eq. 01 and the quaternion DCM are formed
        c_be = np.array(c_be_from_euler(roll, pitch, yaw))
        r_ned_frd = np.array(dcm_from_quat(quat_from_euler(roll, pitch, yaw)))
        # THEN C_be is the transpose of R_ned_frd
        assert np.max(np.abs(c_be - r_ned_frd.T)) < 1e-14


@pytest.mark.parametrize("up", [True, False])
def test_rotor_step_follows_first_order_lag(up):
    # GIVEN rotors at 10 rad/s on the ground with an asymmetric motor (20 ms up, 40 ms down)
    airframe = dataclasses.replace(table1(), tau_motor_up=0.02, tau_motor_down=0.04)
    plant = Trirotor(airframe, Environment())
    w0, wc = (10.0, 5.0) if not up else (10.0, 15.0)
    plant.reset(rotor_speed=(w0, w0, w0))
    tau = airframe.tau_motor_up if up else airframe.tau_motor_down
    # WHEN the command steps and the model runs for one time constant and for three
    for i in range(round(3 * tau * 1e4)):
        plant.step((wc, wc, wc, 0.0), 1e-4, i * 1e-4)
        if i + 1 == round(tau * 1e4):
            at_tau = plant.x[13]
    # THEN ω(t) = ωc + (ω0 − ωc) e^(−t/τ)
    assert at_tau == pytest.approx(wc + (w0 - wc) * math.exp(-1.0), abs=1e-8)
    assert plant.x[13] == pytest.approx(wc + (w0 - wc) * math.exp(-3.0), abs=1e-8)


def test_servo_is_rate_limited():
    # GIVEN the tail servo at 0 and a command of 40°
    airframe = table1()
    plant = Trirotor(airframe, Environment())
    plant.reset()
    # WHEN 20 ms pass
    for i in range(20):
        plant.step((0, 0, 0, airframe.tilt_max), 1e-3, i * 1e-3)
    # THEN it has moved exactly at the slew limit (the first-order demand 35 rad/s exceeds 10 rad/s all along)
    assert plant.x[16] == pytest.approx(airframe.servo_rate_max * 0.02, rel=1e-9)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("mode", [DisturbanceMode.TORQUE, DisturbanceMode.ACCEL])
def test_disturbance_appears_as_specified_torque(mode, axis):
    # GIVEN a vehicle in free fall, rotors off, not rotating, with the eq. 34 disturbance on one body axis
    # (one axis at a time, so the gyroscopic coupling ω × Jω is exactly zero and the expected rate is analytic)
    weights = tuple(1.0 if i == axis else 0.0 for i in range(3))
    env = Environment(disturbance=Disturbance(mode=mode, axes=weights))
    airframe = table1()
    plant = Trirotor(airframe, env)
    _airborne(plant, pos_ned=(0, 0, -1000))
    # WHEN 1.5 s pass
    T = 1.5
    for i in range(1500):
        plant.step((0, 0, 0, 0), 1e-3, i * 1e-3)
    # THEN that body rate is the integral of d(t)/I (torque) or of d(t) (accel), the others stay zero
    integral = 0.15 * (1 - math.cos(math.pi * T)) / math.pi + 0.15 * (1 - math.cos(math.pi * T / 10)) / (math.pi / 10)
    inertia = (airframe.ixx, airframe.iyy, airframe.izz)
    expected = integral / inertia[axis] if mode is DisturbanceMode.TORQUE else integral
    assert plant.x[10 + axis] == pytest.approx(expected, rel=1e-9)
    assert all(plant.x[10 + i] == 0.0 for i in range(3) if i != axis)


def test_take_off_and_soft_landing_then_hard_landing_crashes():
    # GIVEN the vehicle on the ground at trim roll 0 (level on its legs)
    airframe = table1()
    trim = hover_trim(airframe, G)
    plant = Trirotor(airframe, Environment())
    plant.reset()
    up = tuple(1.1 * w for w in trim.rotor_speed)
    # WHEN the rotors spin above hover speed
    for i in range(300):
        plant.step((*up, trim.tilt), 1e-3, i * 1e-3)
    # THEN it lifts off
    assert not plant.on_ground and plant.x[2] < 0.0
    # WHEN the rotors stop from a small height
    plant.reset(pos_ned=(0, 0, -0.05), vel_ned=(0, 0, 0.5))
    plant.on_ground = False
    for i in range(300):
        plant.step((0, 0, 0, 0), 1e-3, i * 1e-3)
    # THEN it lands softly, survives, and rests level at z = 0
    assert plant.on_ground and not plant.crashed and plant.x[2] == 0.0
    assert 0.5 < plant.touchdown_speed < 2.0
    # WHEN it falls from 2 m (6.3 m/s at contact)
    plant.reset(pos_ned=(0, 0, -2.0), vel_ned=(0, 0, 0.0))
    plant.on_ground = False
    for i in range(1000):
        plant.step((0, 0, 0, 0), 1e-3, i * 1e-3)
    # THEN the touchdown is a crash, detected, and the vehicle stays on (not under) the ground
    assert plant.crashed and plant.x[2] == 0.0
    assert plant.touchdown_speed == pytest.approx(math.sqrt(2 * G * 2.0), rel=0.01)


def test_tipped_touchdown_is_a_crash():
    # GIVEN a vehicle descending slowly but rolled 80°
    plant = Trirotor(table1(), Environment())
    plant.reset(pos_ned=(0, 0, -0.01), vel_ned=(0, 0, 0.3), q_ned_frd=quat_from_euler(math.radians(80), 0, 0))
    plant.on_ground = False
    # WHEN it reaches the ground
    for i in range(100):
        plant.step((0, 0, 0, 0), 1e-3, i * 1e-3)
    # THEN it has tipped over
    assert plant.crashed


@pytest.mark.parametrize("field,value,needle", [
    ("mass", -0.81, "mass"), ("ixx", 0.0, "ixx"), ("k_thrust", float("nan"), "k_thrust"),
    ("tilt_max", math.radians(10), "tilt_max"), ("omega_max", float("inf"), "omega_max"),
])
def test_impossible_airframe_is_refused_with_field_name(field, value, needle):
    # GIVEN an airframe with one impossible value WHEN it is validated THEN the error names the field
    with pytest.raises(ConfigError, match=needle):
        dataclasses.replace(table1(), **{field: value}).validate()


def test_impossible_environment_is_refused_with_field_name():
    with pytest.raises(ConfigError, match="gravity"):
        Environment(gravity=-9.8).validate()
    with pytest.raises(ConfigError, match="home_lat_deg"):
        Environment(home_lat_deg=float("nan")).validate()


@pytest.mark.parametrize("mode", [DisturbanceMode.OFF, DisturbanceMode.TORQUE])
def test_unrolled_rk4_step_equals_rk4_on_the_vector_derivative(rng, mode):
    # GIVEN an airborne vehicle in a random state, wind, and (optionally) the eq. 34 torque
    env = Environment(disturbance=Disturbance(mode=mode))
    plant = Trirotor(table1(), env)
    plant.wind_ned = (1.0, -0.5, 0.2)
    for _ in range(50):
        q = rng.normal(size=4)
        _airborne(plant, pos_ned=tuple(rng.normal(size=3)), vel_ned=tuple(rng.normal(size=3)),
                  q_ned_frd=tuple(q / np.linalg.norm(q)), omega_frd=tuple(rng.normal(size=3)),
                  rotor_speed=tuple(rng.uniform(5, 20, 3)), tilt=float(rng.uniform(-0.3, 0.3)))
        plant.x[2] = -10.0
        cmd = (*rng.uniform(0, 22, 3), float(rng.uniform(-0.5, 0.5)))
        x0, h, t = list(plant.x), 4e-3, float(rng.uniform(0, 30))
        # WHEN one unrolled step is taken, and one classic RK4 step on derivative() (the model in vector form)
        plant.step(cmd, h, t)
        f = plant.derivative
        k1 = f(x0, cmd, t)
        k2 = f([a + h / 2 * b for a, b in zip(x0, k1)], cmd, t + h / 2)
        k3 = f([a + h / 2 * b for a, b in zip(x0, k2)], cmd, t + h / 2)
        k4 = f([a + h * b for a, b in zip(x0, k3)], cmd, t + h)
        ref = np.array([a + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(x0, k1, k2, k3, k4)])
        ref[6:10] /= np.linalg.norm(ref[6:10])
        # THEN they agree to rounding
        assert np.max(np.abs(np.array(plant.x) - ref)) < 1e-12
