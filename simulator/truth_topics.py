"""The simulator's truth as ULog records (pure), with the topic names PX4's SITL uses for ground truth, so that
Flight Review, PlotJuggler and ``trirotor-report`` draw estimate and truth together: ``vehicle_attitude_groundtruth``,
``vehicle_local_position_groundtruth``, ``vehicle_global_position_groundtruth``,
``vehicle_angular_velocity_groundtruth``, and this project's ``disturbance_groundtruth`` (the paper's applied
disturbance torque, the wind) and ``actuator_groundtruth`` (the rotor speeds and the servo angle the plant has).
Layouts follow PX4's messages for the fields that exist (msg/VehicleAttitude.msg etc.); frames NED / body FRD."""
from __future__ import annotations

import math

from ulogio.format import Topic

from simulator.dynamics import TruthState
from simulator.environment import ned_to_geodetic

ATTITUDE = Topic("vehicle_attitude_groundtruth", [
    ("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"), ("float[4]", "q"), ("float[4]", "delta_q_reset"),
    ("uint8_t", "quat_reset_counter")])
LOCAL = Topic("vehicle_local_position_groundtruth", [
    ("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"), ("bool", "xy_valid"), ("bool", "z_valid"),
    ("bool", "v_xy_valid"), ("bool", "v_z_valid"), ("float", "x"), ("float", "y"), ("float", "z"), ("float", "vx"),
    ("float", "vy"), ("float", "vz"), ("float", "ax"), ("float", "ay"), ("float", "az"), ("float", "heading"),
    ("double", "ref_lat"), ("double", "ref_lon"), ("float", "ref_alt")])
GLOBAL = Topic("vehicle_global_position_groundtruth", [
    ("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"), ("double", "lat"), ("double", "lon"),
    ("float", "alt"), ("bool", "lat_lon_valid"), ("bool", "alt_valid")])
RATES = Topic("vehicle_angular_velocity_groundtruth", [
    ("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"), ("float[3]", "xyz")])
DISTURBANCE = Topic("disturbance_groundtruth", [
    ("uint64_t", "timestamp"), ("float[3]", "torque_frd"), ("float[3]", "wind_ned")])
ACTUATORS = Topic("actuator_groundtruth", [
    ("uint64_t", "timestamp"), ("float[3]", "rotor_speed"), ("float", "tilt"), ("bool", "on_ground"),
    ("bool", "crashed"), ("bool", "armed")])
TOPICS = (ATTITUDE, LOCAL, GLOBAL, RATES, DISTURBANCE, ACTUATORS)


def _heading(q) -> float:
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def records(t: TruthState, home: tuple[float, float, float], torque_frd, wind_ned, armed: bool) -> list:
    """(topic, timestamp [µs], flat values) for one truth sample; home = (lat [deg], lon [deg], alt AMSL [m])."""
    ts = t.time_us
    p, v, a, q = t.pos_ned, t.vel_ned, t.accel_ned, t.q_ned_frd
    lat, lon, alt = ned_to_geodetic(p, *home)
    return [
        (ATTITUDE, ts, (ts, *q, 0.0, 0.0, 0.0, 0.0, 0)),
        (LOCAL, ts, (ts, True, True, True, True, *p, *v, *a, _heading(q), home[0], home[1], home[2])),
        (GLOBAL, ts, (ts, lat, lon, alt, True, True)),
        (RATES, ts, (ts, *t.omega_frd)),
        (DISTURBANCE, ts, (*torque_frd, *wind_ned)),
        (ACTUATORS, ts, (*t.rotor_speed, t.tilt, t.on_ground, t.crashed, armed)),
    ]
