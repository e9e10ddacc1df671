"""Flying with the RC radio, the whole stack in one process (the simulator's radio → RC_CHANNELS → the autopilot's
radio path), judged on truth (GIVEN / WHEN / THEN): arm by switch, Position mode from the mode switch, a throttle
take-off, the sticks taking a mission over, the kill switch mid-hover, and RC loss → NAV_RCL_ACT."""
from __future__ import annotations

import math

import pytest

from autopilot.core.geo import FlatEarth
from autopilot.core.topics import MissionItem, Mode
from autopilot.navigation.plan import make_plan
from simulator.rc import RcRadio
from trirotor_sitl.inprocess import STEP_US, InProcessSitl

KILL_CH, ARM_CH, MODE_CH = 5, 6, 7
RADIO = {"RC_MAP_ROLL": 1, "RC_MAP_PITCH": 2, "RC_MAP_THROTTLE": 3, "RC_MAP_YAW": 4, "RC_MAP_KILL_SW": KILL_CH,
         "RC_MAP_ARM_SW": ARM_CH, "RC_MAP_FLTMODE": MODE_CH, "COM_FLTMODE1": 2, "COM_FLTMODE6": 5, "RC3_TRIM": 1000,
         "RC_CHAN_CNT": 16}
RC_FRAME_US = 8000  # the simulated receiver's frame period (125 Hz)


def airborne_in_position_mode(seed: int, **params) -> tuple[InProcessSitl, RcRadio]:
    """A vehicle armed by its arm switch in Position mode (mode switch slot 1) and climbed on the throttle to
    about 3 m, sticks centred."""
    radio = RcRadio()
    s = InProcessSitl(seed=seed, params=RADIO | params, radio=radio)
    v = s.vehicle
    assert s.run_until(lambda s: v.time_us > 0 and not v.prearm_failures(), 30.0), v.prearm_failures()
    assert v.snapshot().mode is Mode.POSCTL and not v.snapshot().armed
    radio.set_pulse(ARM_CH, 2000)
    assert s.run_until(lambda s: v.snapshot().armed, 0.1)
    radio.set_stick("throttle", 0.8)
    assert s.run_until(lambda s: -s.core.truth().pos_ned[2] > 3.0, 10.0)
    radio.set_stick("throttle", 0.5)
    s.run(3.0)
    return s, radio


@pytest.mark.slow
def test_arm_switch_throttle_takeoff_sticks_over_a_mission_and_the_kill_switch():
    # GIVEN a vehicle armed by switch, climbed on the throttle and hovering in Position mode
    s, radio = airborne_in_position_mode(seed=4)
    v = s.vehicle
    assert any(e.text == "armed in posctl" for e in s.events)
    h = -s.core.truth().pos_ned[2]
    assert 2.5 < h < 4.5, h
    # WHEN a ground station starts a mission 40 m north and the pilot pulls the pitch stick back after 3 s
    home = v.snapshot().home
    lat, lon = FlatEarth(home[0], home[1]).to_geodetic(40.0, 0.0)
    wp = MissionItem(0, 6, 16, 1, 1, 0.0, 1.0, 0.0, math.nan, round(lat * 1e7), round(lon * 1e7), 4.0, 0)
    assert v.requests.commit_plan(make_plan(0, [wp])) == (0, "") and v.requests.mission_start(0).result == 0
    s.run(3.0)
    assert v.snapshot().mode is Mode.MISSION
    north_then = s.core.truth().pos_ned[0]
    radio.set_stick("pitch", -1.0)
    s.run(0.5)
    radio.set_stick("pitch", 0.0)
    # THEN the pilot has it, in Position mode, and the vehicle stops short of the waypoint
    assert v.snapshot().mode is Mode.POSCTL and any("pilot took over using sticks" in e.text for e in s.events)
    s.run(5.0)
    assert s.core.truth().pos_ned[0] < north_then + 8.0 < 40.0
    # WHEN the kill switch is flipped mid-hover
    radio.set_pulse(KILL_CH, 2000)
    flipped_us = s.time_us
    first_zero_us = None
    while s.time_us - flipped_us < 100_000:
        r = s.step()
        if r is not None and first_zero_us is None and r.actuators.rotor_speed_cmd == (0.0, 0.0, 0.0):
            first_zero_us = r.actuators.time_us
        elif first_zero_us is not None:
            assert r is not None and r.actuators.rotor_speed_cmd == (0.0, 0.0, 0.0)  # and they stay at zero
    # THEN the motors are commanded to zero in the first cycle after the frame that confirms the switch: two
    # frames (PX4's debounce) at 8 ms plus one 4 ms cycle
    assert first_zero_us is not None and first_zero_us - flipped_us <= 2 * RC_FRAME_US + STEP_US, \
        (first_zero_us, flipped_us)
    assert any(e.text == "Kill-switch engaged" and e.severity == 2 for e in s.events)
    # AND the rotors spin down (truth) and the vehicle, still armed, falls
    s.run(1.0)
    assert max(s.core.truth().rotor_speed) < 0.2 * s.model.omega_max and v.snapshot().armed
    # AND it disarms COM_KILL_DISARM (5 s) after the switch, not before
    assert s.run_until(lambda s: not v.snapshot().armed, 5.0)
    took_s = (s.time_us - first_zero_us) * 1e-6
    assert 5.0 - 1e-6 <= took_s <= 5.0 + 2 * STEP_US * 1e-6, took_s
    assert "kill switch engaged" in v.prearm_failures()


@pytest.mark.slow
@pytest.mark.parametrize("action,mode", [(2, Mode.RTL), (3, Mode.LAND)], ids=["return", "land"])
def test_rc_signal_loss_takes_nav_rcl_act(action, mode):
    # GIVEN a vehicle hovering in Position mode on the radio
    s, radio = airborne_in_position_mode(seed=6, NAV_RCL_ACT=action)
    v = s.vehicle
    # WHEN the radio link is lost (the receiver falls silent)
    radio.link = False
    lost_us = s.time_us
    # THEN after COM_RC_LOSS_T (0.5 s) and not before, the vehicle takes NAV_RCL_ACT's mode and says why
    assert s.run_until(lambda s: v.snapshot().mode is not Mode.POSCTL, 10.0)
    took_s = (s.time_us - lost_us) * 1e-6
    assert v.snapshot().mode is mode and 0.5 <= took_s, took_s
    assert any("manual control lost" in e.text for e in s.events)
    assert took_s < 0.5 + 0.1, took_s


@pytest.mark.slow
def test_the_example_radio_script_flies_as_its_readme_says():
    # GIVEN examples/rc/arm_climb_kill.json and the mapping its README gives
    from pathlib import Path

    from simulator.rc import load_script
    script = load_script(Path(__file__).resolve().parents[2] / "examples" / "rc" / "arm_climb_kill.json")
    params = {"RC_MAP_ROLL": 1, "RC_MAP_PITCH": 2, "RC_MAP_THROTTLE": 3, "RC_MAP_YAW": 4, "RC3_TRIM": 1000,
              "RC_MAP_KILL_SW": 5, "RC_MAP_ARM_SW": 6, "RC_MAP_FLTMODE": 7, "COM_FLTMODE1": 2}
    s = InProcessSitl(seed=1, params=params, radio=RcRadio(script))
    peak = 0.0
    for _ in range(40 * 250):
        s.step()
        peak = max(peak, -s.core.truth().pos_ned[2])
    texts = [e.text for e in s.events]
    # THEN it arms in Position mode, climbs to about 3 m, is killed at 28 s and disarms 5 s later, on the ground
    assert "armed in posctl" in texts and "airborne" in texts and "Kill-switch engaged" in texts
    assert "disarmed: kill switch engaged for 5 s" in texts and not s.vehicle.snapshot().armed
    assert 2.0 < peak < 5.0, peak
    assert s.core.truth().pos_ned[2] > -0.1
