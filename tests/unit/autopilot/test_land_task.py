"""The landing task (autopilot/navigation/tasks/auto.py LandTask): PX4's AUTO.LAND with a position, PX4's Descend
without one (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

from autopilot.core.cycle import HEALTH_ALL_OK, VehicleEstimate
from autopilot.navigation.params import NavParams
from autopilot.navigation.tasks.auto import LandTask
from autopilot.navigation.tasks.base import TaskContext


def ctx(position_ok: bool, height_m: float = 20.0) -> TaskContext:
    health = HEALTH_ALL_OK._replace(position_ok=position_ok)
    est = VehicleEstimate(time_us=1_000_000, pos_ned=(3.0, -4.0, -height_m), vel_ned=(0.0, 0.0, 0.0),
                          q_ned_frd=(1.0, 0.0, 0.0, 0.0), omega_frd=(0.0, 0.0, 0.0), gyro_bias_frd=(0.0, 0.0, 0.0),
                          accel_ned=(0.0, 0.0, 0.0), origin_lat_deg=47.0, origin_lon_deg=8.0, origin_alt_m=488.0,
                          health=health)
    return TaskContext(now_us=1_000_000, dt_s=0.004, est=est, landed=False, home_ned=(0.0, 0.0, 0.0),
                       nav=NavParams())


def test_with_a_position_it_holds_the_landing_point_and_descends():
    # GIVEN a landing at (3, −4) m begun with a valid position, 20 m up
    task = LandTask((3.0, -4.0))
    task.activate(ctx(True), None)
    # WHEN updated THEN the horizontal loops hold the point and the vertical loop descends at MPC_Z_V_AUTO_DN
    sp = task.update(ctx(True)).setpoint
    assert sp.pos_ned[:2] == (3.0, -4.0) and math.isnan(sp.pos_ned[2]) and not sp.attitude_only
    assert sp.vel_ned == (0.0, 0.0, NavParams().v_down)


def test_without_a_position_it_descends_level_as_px4_descend():
    # GIVEN the same landing WHEN the horizontal position is no longer valid (GPS lost)
    task = LandTask((3.0, -4.0))
    task.activate(ctx(True), None)
    sp = task.update(ctx(False)).setpoint
    # THEN no horizontal loop runs (nothing to hold: a loop on an unaided velocity estimate flew away before):
    # the trim attitude, the heading kept, and the same descent speed
    assert sp.attitude_only and all(math.isnan(x) for x in sp.pos_ned)
    assert sp.vel_ned == (0.0, 0.0, NavParams().v_down) and sp.tilt is None
    # AND near the ground the landing speed, as with a position
    assert task.update(ctx(False, height_m=2.0)).setpoint.vel_ned[2] == NavParams().land_speed
