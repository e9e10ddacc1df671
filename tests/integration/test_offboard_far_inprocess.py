"""An offboard position setpoint far away, flown by the whole stack in one process and judged on truth (GIVEN /
WHEN / THEN): PX4's position loop limits its velocity demand by MPC_XY_VEL_MAX alone, so a far setpoint is flown
at that speed (issue 22: 400 m north was still 120 m away after 60 s, at POS_V_MAX = 2 m/s)."""
from __future__ import annotations


import numpy as np
import pytest

from autopilot.core.topics import Mode, OffboardSetpoint
from trirotor_sitl.inprocess import InProcessSitl

NORTH_M, ALT_M = 400.0, 5.0


def _fly_far(seconds: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(time [s] since the switch, true north [m], MPC_XY_VEL_MAX) of an offboard flight to 400 m north."""
    s = InProcessSitl(seed=3)
    assert s.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    v = s.vehicle
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(ALT_M).result == 0
    assert s.run_until(lambda s: v.snapshot().mode is Mode.HOLD and s.time_us > 20e6, 40.0)
    n0, e0 = s.core.truth().pos_ned[:2]
    target = (n0 + NORTH_M, e0, -ALT_M)

    def send() -> None:
        v.offboard_setpoint(OffboardSetpoint(time_us=v.time_us, pos_ned=target), needs_position=True)

    send()
    assert v.requests.set_mode(Mode.OFFBOARD).result == 0
    t0, t, north = s.time_us, [], []
    while s.time_us < t0 + seconds * 1e6:
        if s.time_us % 50_000 < 4000:  # a 20 Hz stream, as MAVSDK sends
            send()
        s.step()
        t.append((s.time_us - t0) * 1e-6)
        north.append(s.core.truth().pos_ned[0] - n0)
    return np.array(t), np.array(north), v.params["MPC_XY_VEL_MAX"]


@pytest.mark.slow
def test_a_far_offboard_position_is_flown_at_mpc_xy_vel_max_and_reached_without_overshoot():
    # WHEN an offboard position 400 m north is streamed for 60 s
    t, north, v_max = _fly_far(60.0)
    speed = np.gradient(north, t)
    # THEN the vehicle cruises at MPC_XY_VEL_MAX (12 m/s by default) within 5 %, never above it by more
    assert v_max == 12.0
    assert 0.95 * v_max <= speed.max() <= 1.05 * v_max, speed.max()
    # AND it arrives (within 0.5 m) in the time a 12 m/s cruise with 3 m/s² (MPC_ACC_HOR) braking takes plus the
    # acceleration and the final position-loop approach: under 45 s (at POS_V_MAX it was 200 s)
    arrived = np.flatnonzero(np.abs(north - NORTH_M) <= 0.5)
    assert arrived.size and t[arrived[0]] <= 45.0, (t[arrived[0]] if arrived.size else None, north[-1])
    # AND it does not overshoot by more than 0.5 m, and holds there
    assert north.max() <= NORTH_M + 0.5, north.max()
    assert abs(north[-1] - NORTH_M) <= 0.2, north[-1]
