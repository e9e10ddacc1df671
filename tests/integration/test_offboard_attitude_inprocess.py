"""Offboard attitude steps flown by the whole stack in one process, judged against truth (GIVEN / WHEN / THEN):
the attitude reference shaping (ATT_REF_2DOF) and the GPS-aided tilt estimate under a sustained acceleration."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.core.rotation import euler_from_quat, quat_from_euler
from autopilot.core.topics import Mode, OffboardSetpoint
from trirotor_sitl.inprocess import InProcessSitl

ROLL = math.radians(30.0)


def _hover(**params) -> InProcessSitl:
    s = InProcessSitl(seed=5, params=params)
    assert s.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    v = s.vehicle
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(5.0).result == 0
    assert s.run_until(lambda s: v.snapshot().mode is Mode.HOLD and s.time_us > 25e6, 40.0)
    return s


def _roll_step(s: InProcessSitl, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Offboard attitude: roll 30°, heading held, thrust 0.5/cos 30° (level flight), for `seconds`; returns the
    true roll and the estimated roll [deg] at every step."""
    v = s.vehicle
    yaw = euler_from_quat(s.core.truth().q_ned_frd)[2]
    q = quat_from_euler(ROLL, 0.0, yaw)
    thrust = 0.5 / math.cos(ROLL)

    def send() -> None:
        v.offboard_setpoint(OffboardSetpoint(time_us=v.time_us, q_ned_frd=q, thrust=thrust), needs_position=False)

    send()
    assert v.requests.set_mode(Mode.OFFBOARD).result == 0
    truth, est = [], []
    t_end = s.time_us + seconds * 1e6
    while s.time_us < t_end:
        if s.time_us % 50_000 < 4000:  # a 20 Hz stream, as MAVSDK sends
            send()
        s.step()
        truth.append(math.degrees(euler_from_quat(s.core.truth().q_ned_frd)[0]))
        est.append(math.degrees(euler_from_quat(v.snapshot().estimate.q_ned_frd)[0]))
    return np.array(truth), np.array(est)


@pytest.mark.slow
def test_a_30_degree_roll_step_settles_without_overshoot_and_the_estimate_stays_true():
    # GIVEN a vehicle hovering at 5 m with the default reference shaping
    s = _hover()
    # WHEN an offboard attitude setpoint asks for 30° of roll for 1.5 s (it accelerates sideways at g tan 30°)
    truth, est = _roll_step(s, 1.5)
    # THEN the roll rises without overshoot (the designed ω_n = 6 rad/s, ζ = 1 response: 98 % after 0.97 s) and
    # holds within 2° of 30° over the last 0.5 s
    assert truth.max() <= 31.5, truth.max()
    assert np.abs(truth[-125:] - 30.0).max() <= 2.0, (truth[-125:].min(), truth[-125:].max())
    # AND the estimate followed truth within 1° all along, although the vehicle reached about 8 m/s sideways: the
    # tilt correction compares the accelerometer with the GPS velocity change at the GPS measurement time
    assert np.abs(est - truth).max() <= 1.0, np.abs(est - truth).max()


@pytest.mark.slow
def test_the_papers_pid_on_the_error_overshoots_the_same_step():
    # GIVEN the paper's law (no reference shaping) WHEN the same step is flown
    s = _hover(ATT_REF_2DOF=0)
    truth, _ = _roll_step(s, 1.5)
    # THEN the integral zero (at −K_I/K_P = −1.2 rad/s, slower than every pole) overshoots it by more than 15 %
    assert truth.max() > 34.5, truth.max()
