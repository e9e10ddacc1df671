"""The scripted flight (GIVEN / WHEN / THEN): arm and take off once the checks pass, land after the hold time;
the pre-arm checks are asked only while the script still waits to take off."""
from __future__ import annotations

import pytest

from autopilot.commander.script import FlightScript, ScriptRequest
from autopilot.core.topics import Mode


def test_takeoff_waits_for_the_checks_then_lands_after_the_hold_time():
    s = FlightScript(2.0, land_after_s=5.0)
    # GIVEN checks that fail: nothing is asked
    assert s.next_request(0, lambda: False, Mode.HOLD) is None
    # WHEN they pass: arm and take off, accepted at t = 1 s
    assert s.next_request(1_000_000, lambda: True, Mode.HOLD) is ScriptRequest.ARM_AND_TAKEOFF
    s.done(ScriptRequest.ARM_AND_TAKEOFF, 1_000_000, True)
    # THEN land comes only after 5 s in HOLD, and only once
    assert s.next_request(5_900_000, lambda: True, Mode.HOLD) is None
    assert s.next_request(6_100_000, lambda: True, Mode.TAKEOFF) is None
    assert s.next_request(6_100_000, lambda: True, Mode.HOLD) is ScriptRequest.LAND
    s.done(ScriptRequest.LAND, 6_100_000, True)
    assert s.next_request(7_000_000, lambda: True, Mode.HOLD) is None


def test_the_checks_are_not_evaluated_once_the_takeoff_was_accepted():
    s = FlightScript(1.0)
    s.done(ScriptRequest.ARM_AND_TAKEOFF, 0, True)

    def checks() -> bool:
        raise AssertionError("pre-arm checks evaluated after takeoff")

    for t in range(0, 10_000_000, 4_000):
        assert s.next_request(t, checks, Mode.HOLD) is None


def test_a_refused_takeoff_is_asked_again():
    s = FlightScript(1.0)
    s.done(ScriptRequest.ARM_AND_TAKEOFF, 0, False)
    assert s.next_request(4_000, lambda: True, Mode.HOLD) is ScriptRequest.ARM_AND_TAKEOFF


@pytest.mark.parametrize("alt, land", [(0.0, 0.0), (-1.0, 0.0), (1.0, -1.0), (float("nan"), 0.0)])
def test_bad_script_arguments_are_refused(alt, land):
    with pytest.raises(ValueError):
        FlightScript(alt, land)


# ---------------------------------------------------------------------------------------------- offboard script
import json  # noqa: E402
import math  # noqa: E402
from pathlib import Path  # noqa: E402

from autopilot.commander.offboard_script import OffboardScript  # noqa: E402

BOX = Path(__file__).resolve().parents[3] / "examples" / "offboard" / "box.json"


def test_the_example_offboard_script_holds_each_entry_until_the_next():
    s = OffboardScript.parse(json.loads(BOX.read_text()))
    assert s.end_s == 20.0 and s.then == "land" and len(s.entries) == 5
    # an entry holds from its t_s until the next one's (the last until end_s); what it omits is NaN
    sp = s.setpoint(2.999, 7)
    assert sp.time_us == 7 and sp.pos_ned == (0.0, 0.0, -2.0) and sp.yaw == 0.0
    assert all(math.isnan(v) for v in (*sp.vel_ned, *sp.accel_ned, sp.yaw_rate))
    assert s.setpoint(3.0, 0).pos_ned == (4.0, 0.0, -2.0)
    v = s.setpoint(8.0, 0)
    assert v.vel_ned == (0.0, 1.0, 0.0) and all(math.isnan(x) for x in v.pos_ned)
    assert v.yaw == pytest.approx(math.pi / 2)
    pv = s.setpoint(12.0, 0)
    assert pv.pos_ned == (4.0, 3.0, -3.0) and pv.vel_ned == (0.0, 0.0, 0.0)
    last = s.setpoint(19.9, 0)
    assert last.yaw_rate == pytest.approx(math.radians(30)) and math.isnan(last.yaw)


@pytest.mark.parametrize("doc, needle", [
    ([], "JSON object"),
    ({"setpoints": [], "end_s": 3}, "setpoints: must be a list"),
    ({"setpoints": [{"t_s": 1, "pos_ned": [0, 0, -1]}], "end_s": 3}, "first entry starts at 0"),
    ({"setpoints": [{"t_s": 0, "pos_ned": [0, 0, -1]}, {"t_s": 0, "pos_ned": [1, 0, -1]}], "end_s": 3}, "increase"),
    ({"setpoints": [{"t_s": 0, "pos_ned": [0, 0]}], "end_s": 3}, r"setpoints\[0\].pos_ned"),
    ({"setpoints": [{"t_s": 0, "pos_ned": [0, float("nan"), 0]}], "end_s": 3}, "finite"),
    ({"setpoints": [{"t_s": 0, "yaw_deg": 0}], "end_s": 3}, "sets none"),
    ({"setpoints": [{"t_s": 0, "vel_ned": [0, 0, 0], "yaw_deg": 0, "yaw_rate_deg_s": 1}], "end_s": 3}, "both"),
    ({"setpoints": [{"t_s": 0, "vel_ned": [0, 0, 0], "thrust": 1}], "end_s": 3}, "unknown keys"),
    ({"setpoints": [{"t_s": 0, "vel_ned": [0, 0, 0]}, {"t_s": 4, "vel_ned": [0, 0, 0]}], "end_s": 4}, "end_s"),
    ({"setpoints": [{"t_s": 0, "vel_ned": [0, 0, 0]}], "end_s": 3, "then": "flip"}, "then"),
    ({"setpoints": [{"t_s": 0, "vel_ned": [0, 0, 0]}], "end_s": 3, "loop": True}, "unknown keys"),
])
def test_a_bad_offboard_script_is_refused_naming_the_field(doc, needle):
    with pytest.raises(ValueError, match=needle):
        OffboardScript.parse(doc)


def test_the_script_streams_first_then_switches_to_offboard_and_ends_with_its_then_mode():
    ob = OffboardScript.parse({"setpoints": [{"t_s": 0, "pos_ned": [0, 0, -2]}, {"t_s": 2, "pos_ned": [3, 0, -2]}],
                               "end_s": 5, "then": "rtl"})
    s = FlightScript(2.0, offboard=ob)
    assert s.offboard_setpoint(0) is None  # nothing before the takeoff
    assert s.next_request(0, lambda: True, Mode.HOLD) is ScriptRequest.ARM_AND_TAKEOFF
    s.done(ScriptRequest.ARM_AND_TAKEOFF, 0, True)
    # GIVEN the takeoff climbing: the stream already runs (entry 0), no switch yet
    assert s.next_request(1_000_000, lambda: True, Mode.TAKEOFF) is None
    assert s.offboard_setpoint(1_000_000).pos_ned == (0.0, 0.0, -2.0)
    # WHEN the takeoff completes (HOLD): OFFBOARD; a refusal is asked again only after a second
    assert s.next_request(3_000_000, lambda: True, Mode.HOLD) is ScriptRequest.OFFBOARD
    s.done(ScriptRequest.OFFBOARD, 3_000_000, False)
    assert s.next_request(3_004_000, lambda: True, Mode.HOLD) is None
    assert s.next_request(4_000_000, lambda: True, Mode.HOLD) is ScriptRequest.OFFBOARD
    s.done(ScriptRequest.OFFBOARD, 4_000_000, True)
    # THEN the entries count from the switch, and at end_s the then-mode is asked once, only if still in OFFBOARD
    assert s.offboard_setpoint(5_999_000).pos_ned == (0.0, 0.0, -2.0)
    assert s.offboard_setpoint(6_000_000).pos_ned == (3.0, 0.0, -2.0)
    assert s.next_request(8_900_000, lambda: True, Mode.OFFBOARD) is None
    assert s.next_request(9_000_000, lambda: True, Mode.OFFBOARD) is ScriptRequest.RTL
    assert s.next_request(9_004_000, lambda: True, Mode.RTL) is None and s.offboard_setpoint(9_004_000) is None
    taken_over = FlightScript(2.0, offboard=ob)
    taken_over.done(ScriptRequest.ARM_AND_TAKEOFF, 0, True)
    taken_over.done(ScriptRequest.OFFBOARD, 1_000_000, True)
    assert taken_over.next_request(7_000_000, lambda: True, Mode.POSCTL) is None  # a pilot took over: left alone


def test_an_offboard_script_with_a_mission_or_a_land_after_is_refused():
    ob = OffboardScript.parse({"setpoints": [{"t_s": 0, "pos_ned": [0, 0, -2]}], "end_s": 5})
    with pytest.raises(ValueError, match="own 'then'"):
        FlightScript(2.0, land_after_s=3.0, offboard=ob)
