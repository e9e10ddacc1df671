"""Estimator end to end: accuracy against the simulator's truth and GPS latency compensation (GIVEN / WHEN / THEN).

The simulator only generates sensor data here; the estimator sees the samples, never the truth. Bad input, gates,
resets and timeouts end to end: test_estimator_faults.py.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.estimation import Estimator, EstimatorParams
from simulator.core import SimCore
from tests.unit.autopilot.estimation.scenarios import (G, IMU_DT_US, Synthetic, attitude_error, feed, params_for,
                                                      run_synthetic)


# ---------------------------------------------------------------------------------------------------- accuracy
def test_resting_on_ground_attitude_bias_health_position_height():
    # GIVEN the default vehicle resting on the ground, motors off, default sensor noise, and an estimator that
    # knows only the local declination
    core = SimCore(seed=3)
    est = Estimator(params_for(core.env))
    att_err, pos_err, vel_err, h_err = [], [], [], []
    health_ok_from_5s = True
    # WHEN it runs 20 s at 250 Hz on the simulated sensor data
    for _ in range(20 * 250):
        feed(est, core.step((0.0, 0.0, 0.0, 0.0), IMU_DT_US))
        st, tr = est.estimate(core.time_us), core.truth()
        t = core.time_us * 1e-6
        if t >= 5.0:
            att_err.append(attitude_error(st.q_ned_frd, tr.q_ned_frd))
            pos_err.append([st.pos_ned[i] - tr.pos_ned[i] for i in (0, 1)])
            vel_err.append([st.vel_ned[i] - tr.vel_ned[i] for i in (0, 1, 2)])
            h_err.append(st.pos_ned[2] - tr.pos_ned[2])
            health_ok_from_5s &= st.health.all_ok
    # THEN after 5 s the attitude error is < 1° RMS on every axis
    rms = np.degrees(np.sqrt(np.mean(np.square(att_err), axis=0)))
    assert np.all(rms < 1.0), rms
    # AND the gyro bias estimate is within 0.003 rad/s of the simulator's true bias on every axis
    bias_err = np.subtract(st.gyro_bias_frd, core.imu.gyro_bias_frd)
    assert np.all(np.abs(bias_err) < 0.003), bias_err
    # AND the health is all_ok from 5 s on
    assert health_ok_from_5s
    # AND the horizontal position error stays < 0.5 m (its floor is the GPS bias wander since the origin fix:
    # σ ≈ 0.23 m per axis after 20 s with the default 0.3 m / 60 s Gauss–Markov bias) and the velocity error
    # < 0.15 m/s
    assert np.max(np.hypot(*np.transpose(pos_err))) < 0.5
    assert np.max(np.linalg.norm(vel_err, axis=1)) < 0.15
    # AND the height error stays < 0.1 m
    assert np.max(np.abs(h_err)) < 0.1
    assert all(v == 0 for v in est.rejected.values()), est.rejected


def test_hover_at_trim_attitude_and_vertical_velocity():
    # GIVEN the trirotor started in hover at 1 m at its trim (roll φ* ≈ −0.124 rad from the tail side force),
    # actuators held at trim, no controller (the trim is an exact equilibrium of the model: it barely moves),
    # and an estimator started in the air
    core = SimCore(seed=1)
    core.reset_hover(1.0)
    assert core.trim.roll == pytest.approx(-0.124, abs=0.002)
    est = Estimator(params_for(core.env))
    z0 = core.truth().pos_ned[2]
    att_err, vz_err, z_err = [], [], []
    # WHEN it runs 10 s
    for _ in range(10 * 250):
        feed(est, core.step(core.command, IMU_DT_US))
        st, tr = est.estimate(core.time_us), core.truth()
        t = core.time_us * 1e-6
        if t >= 1.0:
            att_err.append(attitude_error(st.q_ned_frd, tr.q_ned_frd))
        if t >= 2.0:
            vz_err.append(st.vel_ned[2] - tr.vel_ned[2])
            z_err.append(st.pos_ned[2] - (tr.pos_ned[2] - z0))  # local z = 0 is where the estimator started
    # THEN the attitude error (from 1 s on) is < 1° RMS per axis, the vertical velocity error < 0.1 m/s, and
    # the relative height error < 0.1 m
    rms = np.degrees(np.sqrt(np.mean(np.square(att_err), axis=0)))
    assert np.all(rms < 1.0), rms
    assert np.max(np.abs(vz_err)) < 0.1
    assert np.max(np.abs(z_err)) < 0.1
    assert st.health.attitude_ok and st.health.height_ok and st.health.position_ok


# ---------------------------------------------------------------------------------------------------- GPS latency
def steady_position_error(gps_delay_s: float, vel_ne: tuple[float, float]) -> float:
    est = Estimator(EstimatorParams(gravity=G, gps_delay_s=gps_delay_s))
    syn = Synthetic(vel_ne, latency_s=0.12)
    run_synthetic(est, syn, 20.0)
    st = est.estimate(syn.t_us)
    truth = syn.local_truth(syn.t_us)
    assert st.health.position_ok
    return math.hypot(st.pos_ned[0] - truth[0], st.pos_ned[1] - truth[1])


def test_gps_latency_is_compensated_by_the_delayed_innovation():
    # GIVEN level flight at a constant 2.24 m/s with exact sensors and GPS fixes delivered 120 ms late
    vel = (2.0, 1.0)
    lag = math.hypot(*vel) * 0.12
    # WHEN the estimator knows the delay (default gps_delay_s = 0.12) / ignores it (gps_delay_s = 0)
    err_comp = steady_position_error(0.12, vel)
    err_naive = steady_position_error(0.0, vel)
    # THEN with compensation the steady position error is < 0.05 m; without, it is the distance flown in the
    # latency, v · 0.12 s ≈ 0.27 m
    assert err_comp < 0.05
    assert err_naive == pytest.approx(lag, rel=0.1)
    assert err_naive > 5.0 * err_comp
