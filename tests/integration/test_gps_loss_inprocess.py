"""GPS lost in a hover, the whole stack in one process, judged on truth (GIVEN / WHEN / THEN): the position
failsafe lands, and without a position it descends level as PX4's Descend does. Before (issue 22), the landing kept
a horizontal loop on the unaided velocity estimate: the vehicle accelerated steadily and touched down 19.4 m from
where the GPS was lost (seed 2; 39.6 m in a 0.6 m/s wind over MAVLink)."""
from __future__ import annotations

import math

import pytest

from autopilot.core.rotation import euler_from_quat
from autopilot.core.topics import Mode
from simulator.airframe import table1
from simulator.faults import TYPE_OFF, UNIT_GPS
from trirotor_sitl.inprocess import DRAG, InProcessSitl

ALT_M = 20.0


@pytest.mark.slow
def test_gps_lost_in_a_hover_lands_level_near_where_it_was():
    # GIVEN a vehicle holding 20 m on GPS (seed 2)
    s = InProcessSitl(seed=2)
    assert s.run_until(lambda s: s.vehicle.time_us > 0 and not s.vehicle.prearm_failures(), 30.0)
    v = s.vehicle
    assert v.requests.arm(False).result == 0 and v.requests.takeoff(ALT_M).result == 0
    assert s.run_until(lambda s: v.snapshot().mode is Mode.HOLD, 60.0)
    s.run(5.0)
    tr = s.core.truth()
    p0 = tr.pos_ned
    est_eta, true_eta = euler_from_quat(v.snapshot().estimate.q_ned_frd), euler_from_quat(tr.q_ned_frd)
    tilt_err = math.hypot(est_eta[0] - true_eta[0], est_eta[1] - true_eta[1])  # [rad] what "level" will be off by
    # WHEN the GPS is lost
    s.core.inject_fault(UNIT_GPS, TYPE_OFF, 0)
    speed, t_end = [], s.time_us + 90e6
    while v.snapshot().armed and s.time_us < t_end:
        s.step()
        tr = s.core.truth()
        speed.append(math.hypot(tr.vel_ned[0], tr.vel_ned[1]))
    # THEN it lands and disarms (the position failsafe: COM_POS_FS_ACT land)
    assert not v.snapshot().armed and abs(tr.pos_ned[2]) < 0.1
    assert any("position lost" in e.text for e in s.events)
    # AND it drifts only as a level vehicle does (no wind here): a body tilted by the estimator's tilt error ε
    # settles at m g ε / c relative to the air (linear drag c [N s/m]); 1.5 × that allows for ε wandering on the
    # way down. Before the fix the speed grew without bound (2.4 m/s at touchdown, still accelerating).
    m = table1().mass
    v_level = m * 9.81 * tilt_err / DRAG
    descent_s = len(speed) * 0.004
    assert max(speed) <= 1.5 * v_level + 0.1, (max(speed), v_level)
    drift = math.hypot(tr.pos_ned[0] - p0[0], tr.pos_ned[1] - p0[1])
    assert drift <= 1.5 * v_level * descent_s, (drift, v_level, descent_s)
