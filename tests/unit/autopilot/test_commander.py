"""Commander (pure): the mode table, arming, takeoff/land tasks, land detector and auto-disarm with injected time."""
from __future__ import annotations

import pytest

from autopilot.commander.commander import Commander, CommanderParams
from autopilot.commander.modes import Mode, transition
from autopilot.core.topics import EstimatorHealth, FlightSetpoint, VehicleEstimate

OK = EstimatorHealth(True, True, True, True, True, True, True)


def est(t_us: int, h: float = 0.0, climb: float = 0.0) -> VehicleEstimate:
    return VehicleEstimate(t_us, (0.0, 0.0, -h), (0.0, 0.0, -climb), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                         (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 47.0, 8.0, 488.0, OK)


@pytest.mark.parametrize("current,requested,armed,landed,expected,refused", [
    (Mode.IDLE, Mode.HOLD, False, True, Mode.IDLE, False),  # MAVSDK's HOLD before arming is accepted
    (Mode.IDLE, Mode.TAKEOFF, False, True, Mode.IDLE, True),  # takeoff while disarmed
    (Mode.IDLE, Mode.TAKEOFF, True, True, Mode.TAKEOFF, False),
    (Mode.IDLE, Mode.OFFBOARD, False, True, Mode.IDLE, True),
    (Mode.IDLE, Mode.POSCTL, True, True, Mode.IDLE, True),  # on the ground: take off first
    (Mode.IDLE, Mode.LAND, True, True, Mode.IDLE, False),  # land on the ground: nothing to do, accepted
    (Mode.HOLD, Mode.LAND, True, False, Mode.LAND, False),
    (Mode.HOLD, Mode.RTL, True, False, Mode.RTL, False),
    (Mode.TAKEOFF, Mode.HOLD, True, False, Mode.HOLD, False),
    (Mode.RTL, Mode.OFFBOARD, True, False, Mode.RTL, True),  # not in the table
    (Mode.LAND, Mode.TAKEOFF, True, False, Mode.TAKEOFF, False),  # abort a landing by taking off again
])
def test_mode_transition_table(current, requested, armed, landed, expected, refused):
    new, why = transition(current, requested, armed, landed)
    assert new is expected and bool(why) is refused


def texts(c: Commander) -> list[str]:
    """The commander's events for people, without their severities."""
    return [t for _, t in c.events]


def test_arming_refused_with_reasons_then_accepted():
    c = Commander()
    assert c.arm(0, ["battery low: 10% < 20%"]) == "arming refused: battery low: 10% < 20%" and not c.armed
    assert c.arm(0, []) == "" and c.armed


def test_auto_disarm_without_takeoff_after_the_configured_time():
    # GIVEN an armed vehicle on the ground, COM_DISARM_PRFLT = 10 s
    c = Commander(CommanderParams(disarm_no_takeoff_s=10.0))
    c.arm(0, [])
    # WHEN no takeoff follows THEN it is still armed at 9.99 s and disarmed at 10 s
    c.update(9_990_000, est(9_990_000))
    assert c.armed
    c.update(10_000_000, est(10_000_000))
    assert not c.armed and "auto-disarmed: no takeoff" in texts(c)


def test_takeoff_ramps_to_the_target_then_holds():
    c = Commander(CommanderParams(climb_rate=1.0))
    c.arm(0, [])
    assert c.request_mode(Mode.TAKEOFF, est(0), altitude=1.0) == ""
    # the altitude setpoint ramps at the climb rate
    out = c.update(0, est(0))
    out = c.update(500_000, est(500_000, h=0.3, climb=0.8))
    assert out.setpoint.pos_ned[2] == pytest.approx(-0.5) and out.mode is Mode.TAKEOFF
    # once at the target within the band, the task ends in HOLD
    c.update(1_000_000, est(1_000_000, h=0.9, climb=0.3))
    out = c.update(1_200_000, est(1_200_000, h=0.98, climb=0.0))
    assert out.mode is Mode.HOLD and out.setpoint.pos_ned[2] == pytest.approx(-1.0)


def test_land_detection_and_disarm_count_from_touchdown():
    # GIVEN a landing vehicle: trigger 1 s, disarm 1.5 s after touchdown
    p = CommanderParams(land_time_s=1.0, disarm_after_land_s=1.5)
    c = Commander(p)
    c.arm(0, [])
    c.request_mode(Mode.TAKEOFF, est(0), altitude=1.0)
    c.update(0, est(0))
    c.update(2_000_000, est(2_000_000, h=1.0))  # airborne
    c.request_mode(Mode.HOLD, est(2_000_000, h=1.0))
    c.request_mode(Mode.LAND, est(2_000_000, h=1.0))
    t = 2_000_000
    for h in (0.8, 0.5, 0.2):  # descending at 0.5 m/s: not landed
        t += 500_000
        c.update(t, est(t, h=h, climb=-0.5))
    assert not c.landed
    touchdown = t + 500_000
    # WHEN it is low and slow from the touchdown on
    for k in range(0, 1_600_001, 100_000):
        c.update(touchdown + k, est(touchdown + k))
        if k == 900_000:
            assert not c.landed  # not yet 1 s
        if k == 1_000_000:
            assert c.landed and c.armed and c.mode is Mode.IDLE
    # THEN it disarms 1.5 s after the touchdown (< 2 s)
    assert not c.armed and "auto-disarmed after landing" in texts(c)


def test_disarm_in_the_air_needs_force():
    c = Commander()
    c.arm(0, [])
    c.request_mode(Mode.TAKEOFF, est(0), altitude=1.0)
    c.update(0, est(0))
    c.update(1_000_000, est(1_000_000, h=0.5, climb=0.5))
    assert "in the air" in c.disarm()
    assert c.armed
    assert c.disarm(force=True) == "" and not c.armed


def test_offboard_needs_a_recent_setpoint_and_falls_back_to_hold():
    c = Commander()
    c.arm(0, [])
    c.request_mode(Mode.TAKEOFF, est(0), altitude=1.0)
    c.update(0, est(0))
    c.update(2_000_000, est(2_000_000, h=1.0))
    assert "setpoint stream" in c.request_mode(Mode.OFFBOARD, est(2_000_000, h=1.0))
    c.offboard_setpoint(FlightSetpoint(pos_ned=(1.0, 0.0, -1.0)), 2_100_000)
    assert c.request_mode(Mode.OFFBOARD, est(2_200_000, h=1.0)) == ""
    out = c.update(2_300_000, est(2_300_000, h=1.0))
    assert out.mode is Mode.OFFBOARD and out.setpoint.pos_ned == (1.0, 0.0, -1.0)
    out = c.update(3_200_000, est(3_200_000, h=1.0))  # 1.1 s after the last setpoint
    assert out.mode is Mode.HOLD
